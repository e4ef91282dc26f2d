image: tiny.pgm
origin: [0.0, 0.0, 0.0]
negate: 0
