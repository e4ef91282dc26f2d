"""The ``gapjax`` command line (contract in the README, "Command line").

Bad input ends with exit status 2 and one line ``gapjax: error: ...``; no traceback and no
partial output file.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys

import numpy as np

from gapjax.io import MapFormatError, load_map

EXIT_BAD_INPUT = 2


class CliError(Exception):
    """A user error reported as ``gapjax: error: <message>`` with exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        raise CliError(message)


def parse_cell(text: str) -> tuple[int, int]:
    """Parses ``x,y`` (x = column, y = row) into a (row, col) tuple."""
    parts = text.split(",")
    try:
        x, y = (int(p) for p in parts[:2])
    except ValueError:
        raise CliError(f"expected a cell as X,Y integers, got {text!r}") from None
    if len(parts) != 2:
        raise CliError(f"expected a cell as X,Y, got {text!r}")
    return y, x


def _map_stats(occupied: np.ndarray) -> dict:
    import scipy.ndimage as ndi

    free = ~occupied
    _, free_components = ndi.label(free)  # 4-connected == 8-connected without corner cutting
    _, obstacle_components = ndi.label(occupied, structure=np.ones((3, 3)))
    return {
        "height": int(occupied.shape[0]),
        "width": int(occupied.shape[1]),
        "free_fraction": round(float(free.mean()), 6),
        "free_components": int(free_components),
        "obstacle_components": int(obstacle_components),
    }


def cmd_info(args) -> None:
    grid = load_map(args.map)
    stats = _map_stats(np.asarray(grid.occupied))
    stats["resolution_m"] = float(grid.resolution)
    stats["origin_xy"] = [float(v) for v in np.asarray(grid.origin_xy)]
    if args.json:
        print(json.dumps({"map": str(args.map), **stats}))
        return
    for key, value in stats.items():
        print(f"{key:20s} {value}")


def cmd_demo(args) -> None:
    from gapjax import demo

    demo.run_demo(pathlib.Path(args.out))


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="gapjax", description="Gap-feature path planning (Wang et al. 2025).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    info = sub.add_parser("info", help="map size, free fraction, connected components")
    info.add_argument("map", type=pathlib.Path)
    info.add_argument("--json", action="store_true")
    info.set_defaults(func=cmd_info)
    demo = sub.add_parser("demo", help="the embedded narrow-gap scenario end to end")
    demo.add_argument("--out", default="demo_out", help="folder for the figure (default demo_out)")
    demo.set_defaults(func=cmd_demo)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``gapjax`` command; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        args.func(args)
    except (CliError, MapFormatError, ValueError) as err:
        print(f"gapjax: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


if __name__ == "__main__":
    sys.exit(main())
