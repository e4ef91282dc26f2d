image: tiny.pgm
resolution: fine
origin: [0.0, 0.0, 0.0]
