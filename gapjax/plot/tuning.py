"""Learning curves of tuning runs (`gapjax.tuning.TuneResult` curves)."""

from __future__ import annotations

import pathlib


def learning_curves(curves: dict, path, title: str = "") -> pathlib.Path:
    """Validation success and mean motion time of the arrivals against the training episodes
    simulated, one line per run (``curves``: label -> list of `CurvePoint` dicts or
    NamedTuples); written as PNG to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gapjax.plot.grid import save_figure

    figure, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 6.0), sharex=True)
    for label, curve in curves.items():
        points = [p if isinstance(p, dict) else p._asdict() for p in curve]
        episodes = [p["episodes"] for p in points]
        top.plot(episodes, [p["validate_success"] for p in points], marker="o", label=label)
        times = [p["validate_motion_time_s"] for p in points]
        bottom.plot(episodes, times, marker="o", label=label)
    top.set_ylabel("validation success")
    bottom.set_ylabel("validation motion time [s]\n(mean of arrivals)")
    bottom.set_xlabel("training episodes simulated")
    bottom.set_xscale("symlog", linthresh=10)
    top.legend(fontsize=8)
    if title:
        top.set_title(title)
    save_figure(figure, path)
    return pathlib.Path(path)
