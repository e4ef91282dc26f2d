"""The ``gapjax`` command line (contract in docs/command_line.md).

Bad input ends with exit status 2 and one line ``gapjax: error: ...``; no traceback and no
partial output file.
"""

from __future__ import annotations

import argparse
import functools
import json
import pathlib
import sys

import numpy as np

from gapjax.app.compile_cache import CACHE_ENV, default_cache_dir, enable_compilation_cache
from gapjax.app.profile import Profile
from gapjax.core import programs
from gapjax.core.xla import NO_YNN_FUSION, add_xla_flag
from gapjax.maps.loaders import MapFormatError, load_map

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


def _load(args):
    """The map of ``args.map``, with ``--resolution`` applied (not to ROS maps: their YAML
    carries the resolution); its time counts as ``--profile``'s load time."""
    from gapjax.maps.grid import make_grid

    with args.profiler.phase():
        grid = load_map(args.map)
        if args.resolution is None:
            return grid
        if args.map.suffix.lower() in (".yaml", ".yml"):
            raise CliError(f"--resolution does not apply to ROS maps ({args.map} carries its own)")
        return make_grid(grid.occupied, args.resolution, np.asarray(grid.origin_xy))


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
    grid = _load(args)
    stats = _map_stats(np.asarray(grid.occupied))
    stats["resolution_m"] = float(grid.resolution)
    stats["origin_xy"] = [float(v) for v in np.asarray(grid.origin_xy)]
    if args.json:
        print(json.dumps({"map": str(args.map), **stats}))
        return
    for key, value in stats.items():
        print(f"{key:20s} {value}")


def _robot(args):
    """The `RobotConfig` of the robot flags (the flags a command does not have keep their
    defaults)."""
    from gapjax.local import RobotConfig

    fields = {"radius_m": "robot_radius", "v_max": "v_max", "a_max": "a_max"}
    fields.update({"w_max": "w_max", "alpha_max": "alpha_max", "dt": "dt"})
    given = {field: getattr(args, flag) for field, flag in fields.items() if hasattr(args, flag)}
    return RobotConfig(**given)


def cmd_gaps(args) -> None:
    from gapjax.gaps import GapConfig, gap_map, regions_to_records

    grid = _load(args)
    shape, resolution = grid.shape, float(grid.resolution)
    config = GapConfig.from_metres(
        shape,
        resolution,
        2 * args.robot_radius,
        max_gap_m=args.max_gap,
        min_passable_m=args.min_passable,
        reading=args.reading,
        max_regions=args.max_regions,
    )
    result = gap_map(grid.occupied, config)
    records = regions_to_records(result)
    if args.json:
        for record in records:
            print(json.dumps(record))
        return
    from tabulate import tabulate

    table = [[r["center"], r["width"], r["cells"], r["orientation"]] for r in records]
    print(
        tabulate(table, headers=["center [x, y]", "width", "cells", "orientation"], floatfmt=".3g")
    )
    overflow = (
        " (more than --max-regions: the rest are not listed)" if bool(result.overflow) else ""
    )
    print(f"{int(result.region_count)} gap regions{overflow}")


def _query_cells(args, grid) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(starts_xy, goals_xy, optimal or None) from --start/--goal or --scen."""
    from gapjax.maps.loaders import load_scen

    if args.scen is not None:
        if args.start or args.goal:
            raise CliError("give either --scen or --start/--goal, not both")
        scen = load_scen(args.scen, map_shape=grid.shape)
        n = len(scen.optimal) if args.limit is None else args.limit
        return scen.start_xy[:n], scen.goal_xy[:n], scen.optimal[:n]
    if not (args.start and args.goal):
        raise CliError("plan needs --start X,Y and --goal X,Y, or --scen FILE")
    start = _cell_arg(grid, args.start, args.world, "start")
    goal = _cell_arg(grid, args.goal, args.world, "goal")
    return np.array([start]), np.array([goal]), None


def _cell_arg(grid, text: str, world: bool, name: str) -> tuple[int, int]:
    """One --start/--goal value as cell (x, y), from cells or (with --world) metres."""
    from gapjax.maps.grid import world_to_cell

    if not world:
        row, col = parse_cell(text)
        return col, row
    parts = text.split(",")
    try:
        x, y = (float(v) for v in parts)
    except ValueError:
        raise CliError(f"--{name}: expected X,Y in metres, got {text!r}") from None
    if not (np.isfinite(x) and np.isfinite(y)):
        raise CliError(f"--{name}: expected finite X,Y in metres, got {text!r}")
    row, col = (int(v) for v in np.asarray(world_to_cell(grid, np.array([x, y]))))
    return col, row


def _check_free(grid, starts_xy, goals_xy) -> None:
    occupied = np.asarray(grid.occupied)
    height, width = occupied.shape
    for name, cells in (("start", starts_xy), ("goal", goals_xy)):
        for k, (x, y) in enumerate(np.asarray(cells)):
            which = f"{name} {x},{y}" + (f" (query {k})" if len(cells) > 1 else "")
            if not (0 <= x < width and 0 <= y < height):
                raise CliError(f"{which} is outside the {width}x{height} map")
            if occupied[y, x]:
                raise CliError(f"{which} is on an obstacle cell")


def cmd_plan(args) -> None:
    import jax

    from gapjax.app.queries import BUCKET_MAX_QUERIES, pruned_clearances, solve_queries
    from gapjax.app.rows import finite_or_none, path_row, trajectory_row
    from gapjax.episode import PipelineConfig, fit_waypoints

    grid = _load(args)
    starts, goals, optimal = _query_cells(args, grid)
    _check_free(grid, starts, goals)
    radius_cells = args.robot_radius / float(grid.resolution)
    bucket = len(starts) <= BUCKET_MAX_QUERIES
    paths, per_query = solve_queries(
        grid.occupied,
        starts,
        goals,
        args.planner,
        inflate_cells=radius_cells,
        bucket=bucket,
        count_expanded=args.count_expanded,
    )
    clearance = pruned_clearances(grid.occupied, paths, radius_cells, bucket)
    config = PipelineConfig(robot=_robot(args))
    rows = []
    for k in range(len(starts)):
        path = jax.tree.map(lambda x, k=k: x[k], paths)
        row = path_row(path, per_query)
        row["pruned_min_clearance"] = finite_or_none(clearance[k])
        if optimal is not None:
            row["optimal"] = float(optimal[k])
        if args.trajectory and row["status"] == "OK":
            waypoints_ij = np.asarray(path.pruned.waypoints_ij)[: int(path.pruned.count)]
            result = fit_waypoints(grid, waypoints_ij, config)
            if result is not None:
                row.update(trajectory_row(result))
        rows.append(row)
    _print_rows(rows, args.json)


def _print_rows(rows: list[dict], as_json: bool) -> None:
    if as_json:
        for row in rows:
            print(json.dumps(row))
        return
    from tabulate import tabulate

    keys = [k for k in rows[0] if k not in ("pruned_xy", "pruned_status", "iterations")]
    print(tabulate([[row.get(k) for k in keys] for row in rows], headers=keys, floatfmt=".4g"))


def _parse_numbers(text: str, count: int, flag: str) -> tuple[float, ...]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise CliError(
            f"{flag}: expected {count} numbers separated by commas, got {text!r}"
        ) from None
    if len(values) != count or not all(np.isfinite(values)):
        raise CliError(f"{flag}: expected {count} finite numbers, got {text!r}")
    return values


def _position_m(grid, x: float, y: float, world: bool, flag: str) -> np.ndarray:
    """A --pose / --subgoal position as world metres: cells x,y (the cell's centre) unless
    ``world``; must lie on the map."""
    from gapjax.maps.grid import cell_to_world, world_to_cell

    height, width = grid.shape
    if world:
        point = np.array([x, y])
        row, col = (int(v) for v in np.asarray(world_to_cell(grid, point)))
    else:
        if x != round(x) or y != round(y):
            raise CliError(f"{flag}: cells are integers x,y, got {x:g},{y:g} (--world for metres)")
        col, row = int(x), int(y)
        point = cell_to_world(grid, np.array([row, col], float))
    if not (0 <= row < height and 0 <= col < width):
        raise CliError(f"{flag} {x:g},{y:g} is outside the {width}x{height} map")
    return np.asarray(point, float)


def _weights(args):
    """The pipeline's default `DWAWeights`, or those of ``--weights`` (for that pipeline)."""
    from gapjax.app.local_step import default_weights
    from gapjax.episode.weights_file import load_weights

    if args.weights is None:
        return default_weights(args.pipeline)
    pipeline, weights = load_weights(args.weights)
    if pipeline != args.pipeline:
        raise CliError(
            f"{args.weights} holds {pipeline!r} weights, --pipeline is {args.pipeline!r}"
        )
    return weights


def cmd_dwa(args) -> None:
    from gapjax.app.local_step import dwa_report
    from gapjax.local import RobotState
    from gapjax.maps.grid import world_to_cell

    grid = _load(args)
    x, y, yaw = _parse_numbers(args.pose, 3, "--pose")
    v, w = _parse_numbers(args.velocity, 2, "--velocity")
    sx, sy = _parse_numbers(args.subgoal, 2, "--subgoal")
    xy = _position_m(grid, x, y, args.world, "--pose")
    subgoal = _position_m(grid, sx, sy, args.world, "--subgoal")
    if bool(np.asarray(grid.occupied)[tuple(np.asarray(world_to_cell(grid, xy)))]):
        raise CliError(f"--pose {x:g},{y:g} is on an obstacle cell")
    weights = _weights(args)
    robot = _robot(args)
    state = RobotState.make(xy, yaw, v, w)
    report = dwa_report(grid, state, subgoal, args.pipeline, weights, robot, args.samples)
    if args.plot is not None:
        _write_dwa_plot(args.plot, grid, report, subgoal)
    if args.json:
        print(json.dumps(report.row))
        return
    for key, value in report.row.items():
        print(f"{key:14s} {value}")


def _write_dwa_plot(path: pathlib.Path, grid, report, subgoal) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gapjax.plot.dwa import plot_dwa_step
    from gapjax.plot.grid import save_figure

    chosen = int(report.result.index) if report.row["status"] == "OK" else None
    fig, ax = plt.subplots(figsize=(7, 7))
    title = f"DWA step: v = {report.row['v']:.2f} m/s, w = {report.row['w']:.2f} rad/s"
    plot_dwa_step(ax, grid, report, subgoal, chosen, title=title)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def _run_start(grid, text: str, world: bool) -> tuple[np.ndarray, float]:
    """--start X,Y[,YAW] as (cell (row, col), yaw [rad]; 0 when not given)."""
    from gapjax.maps.grid import world_to_cell

    parts = text.split(",")
    if len(parts) not in (2, 3):
        raise CliError(f"--start: expected X,Y or X,Y,YAW, got {text!r}")
    values = _parse_numbers(text, len(parts), "--start")
    point = _position_m(grid, values[0], values[1], world, "--start")
    yaw = values[2] if len(values) == 3 else 0.0
    return np.asarray(world_to_cell(grid, point)), yaw


def _run_goal(grid, text: str, world: bool) -> np.ndarray:
    from gapjax.maps.grid import world_to_cell

    x, y = _parse_numbers(text, 2, "--goal")
    return np.asarray(world_to_cell(grid, _position_m(grid, x, y, world, "--goal")))


def _check_room(grid, cell_ij, robot, flag: str, text: str, margin_m: float = 0.0) -> None:
    """The robot fits at the cell: not on an obstacle, not within its radius (plus the
    local planner's margin) of one."""
    from gapjax.maps.grid import inflate

    occupied = np.asarray(grid.occupied)
    if occupied[tuple(cell_ij)]:
        raise CliError(f"{flag} {text} is on an obstacle cell")
    resolution = float(grid.resolution)
    keep_m = robot.radius_m + margin_m
    if np.asarray(inflate(occupied, keep_m / resolution))[tuple(cell_ij)]:
        margin = f" plus the DWA's {margin_m:g} m margin" if margin_m > 0 else ""
        raise CliError(
            f"{flag} {text} is within the robot radius ({robot.radius_m:g} m){margin} of an "
            f"obstacle (the distance from the cell's centre to the nearest obstacle cell is "
            f"less than {keep_m:g} m)"
        )


def _discs(texts: list[str]):
    """`Discs` of the ``--disc X0,Y0,X1,Y1,SPEED,RADIUS`` flags (metres, world frame), or
    None without any."""
    if not texts:
        return None
    from gapjax.local.discs import make_discs

    rows = []
    for text in texts:
        try:
            row = [float(part) for part in text.split(",")]
        except ValueError:
            row = []
        if len(row) != 6:
            raise CliError(f"--disc {text}: expected X0,Y0,X1,Y1,SPEED,RADIUS (6 numbers)")
        rows.append(row)
    try:
        return make_discs(rows)
    except ValueError as error:
        raise CliError(f"--disc: {error}") from None


def cmd_run(args) -> None:
    from gapjax.app.episode_run import episode_config, run_report

    grid = _load(args)
    robot = _robot(args)
    start_ij, yaw = _run_start(grid, args.start, args.world)
    goal_ij = _run_goal(grid, args.goal, args.world)
    config = episode_config(robot, args.samples, args.max_steps)
    _check_room(grid, start_ij, robot, "--start", args.start, config.dwa.margin_m)
    _check_room(grid, goal_ij, robot, "--goal", args.goal, config.dwa.margin_m)
    weights = _weights(args)
    discs = _discs(args.disc or [])
    report = run_report(
        grid,
        start_ij,
        goal_ij,
        yaw,
        args.pipeline,
        weights,
        config,
        args.max_steps is None,
        discs=discs,
    )
    if args.plot is not None:
        from gapjax.plot.episode import episode_figure
        from gapjax.plot.grid import save_figure

        label = f"{args.pipeline}: {report.row['status']}"
        figure = episode_figure(grid, {label: (report.prepared, report.episode)})
        save_figure(figure, args.plot)
    if args.gif is not None:
        from gapjax.plot.episode import save_animation

        save_animation(grid, report.prepared, report.episode, args.gif, robot.radius_m)
    if args.json:
        print(json.dumps(report.row))
        return
    for key, value in report.row.items():
        print(f"{key:20s} {value}")


def cmd_sweep(args) -> None:
    """``gapjax sweep SPEC --out DIR`` runs a sweep (resuming one that stopped);
    ``gapjax sweep --summary DIR`` prints its tables and writes DIR/summary.png and
    DIR/summary.json."""
    from gapjax.sweep import load_spec, read_rows, run_sweep
    from gapjax.sweep.summary import summarize

    if args.summary is not None:
        if args.spec is not None or args.out is not None:
            raise CliError("--summary DIR takes no SPEC and no --out")
        by = tuple(name for name in (args.by or "").split(",") if name)
        _write_summary(args.summary, summarize(read_rows(args.summary), by=by), args.json)
        return
    if args.spec is None or args.out is None:
        raise CliError("give SPEC --out DIR (or --summary DIR)")
    if args.workers is not None and args.scheduler is not None:
        raise CliError("--workers and --scheduler exclude each other")
    spec = load_spec(args.spec)
    result = run_sweep(
        spec,
        args.out,
        chunk_size=args.chunk,
        workers=args.workers or 0,
        scheduler=args.scheduler,
        quiet=args.quiet,
    )
    done = f"{result.ran} episodes run, {result.episodes - result.ran} already there"
    print(f"{args.out}: {result.episodes} rows ({done}) in {result.wall_s:.1f} s")


def cmd_tune(args) -> None:
    """``gapjax tune SPEC --out W.json``: runs the spec's tuner and writes the weights file,
    its learning curve (W.curve.json) and the curve's figure (W.png)."""
    from gapjax.plot.tuning import learning_curves
    from gapjax.tuning import curve_path, load_tune_spec, prepare_batches, run_tune, write_result

    if args.out.suffix != ".json":
        raise CliError(f"--out must name a .json file, got {args.out}")
    spec = load_tune_spec(args.spec, args.method, args.budget)
    _check_method_installed(spec.settings.method)
    batches = prepare_batches(spec)
    bar = _EpisodeBar(spec.settings.budget, args.quiet)
    result = run_tune(spec, bar.update_to, batches)
    bar.close()
    write_result(args.out, spec, result)
    figure = args.out.with_suffix(".png")
    learning_curves({result.method: result.curve}, figure, f"{spec.path.name}: {result.method}")
    best = min(result.curve, key=lambda p: (p.validate_objective, p.episodes))
    print(
        f"{args.out}: {result.method}, {result.episodes:.0f} episodes; validation success "
        f"{best.validate_success:.2f}, motion time {best.validate_motion_time_s:.1f} s "
        f"(curve: {curve_path(args.out)}, figure: {figure})"
    )


def _check_method_installed(method: str) -> None:
    import importlib.util

    module = {"cma": "cma", "tpe": "optuna"}.get(method)
    if module is not None and importlib.util.find_spec(module) is None:
        raise CliError(f"--method {method} needs {module}: pip install 'gapjax[tune]'")


class _EpisodeBar:
    """A tqdm bar over simulated episodes (stderr), or nothing when quiet."""

    def __init__(self, total: int, quiet: bool):
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="ep", disable=quiet, file=sys.stderr)

    def update_to(self, episodes: float) -> None:
        self.bar.n = min(int(episodes), self.bar.total)
        self.bar.refresh()

    def close(self) -> None:
        self.bar.close()


def _write_summary(folder: pathlib.Path, summary: dict, as_json: bool) -> None:
    from gapjax.plot.sweeps import summary_figure
    from gapjax.sweep.summary import format_summary

    text = json.dumps(summary, indent=1)
    temporary = folder / "summary.json.tmp"
    temporary.write_text(text + "\n")
    temporary.replace(folder / "summary.json")
    summary_figure(summary, folder / "summary.png")
    print(text if as_json else format_summary(summary))


def cmd_demo(args) -> None:
    from gapjax.app import demo

    demo.run_demo(pathlib.Path(args.out), args.samples)


def _positive_int(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return int(text)


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _positive_float(text: str) -> float:
    value = _finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def _map_argument(parser) -> None:
    """MAP and ``--resolution M``, for every command that reads a map."""
    parser.add_argument("map", type=pathlib.Path)
    parser.add_argument(
        "--resolution",
        type=_positive_float,
        default=None,
        help="metres per cell of a .npy/.png map (their files carry none; .map default 1)",
    )


def _robot_flags(parser, radius_default: float, rates: bool = False) -> None:
    """--robot-radius, --v-max, --a-max; with ``rates`` also --w-max, --alpha-max, --dt."""
    from gapjax.local import RobotConfig

    robot = RobotConfig()
    flags = (
        ("--robot-radius", radius_default, "robot radius [m]"),
        ("--v-max", robot.v_max, "speed limit [m/s]"),
        ("--a-max", robot.a_max, "acceleration limit [m/s^2]"),
    )
    if rates:
        flags += (
            ("--w-max", robot.w_max, "yaw-rate limit [rad/s]"),
            ("--alpha-max", robot.alpha_max, "yaw acceleration limit [rad/s^2]"),
            ("--dt", robot.dt, "control period [s]"),
        )
    for flag, default, text in flags:
        parser.add_argument(
            flag, type=_finite_float, default=default, help=f"{text} (default {default})"
        )


def _common_flags() -> argparse.ArgumentParser:
    """--profile and --no-cache, which every command takes."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--profile",
        action="store_true",
        help="print the time split (import, load, compile, run) to stderr",
    )
    common.add_argument(
        "--no-cache",
        action="store_true",
        help=f"do not use JAX's persistent compilation cache (folder: ${CACHE_ENV}, "
        "default ~/.cache/gapjax/jax)",
    )
    return common


def build_parser() -> argparse.ArgumentParser:
    from gapjax.local import RobotConfig

    parser = _Parser(prog="gapjax", description="Gap-feature path planning (Wang et al. 2025).")
    common = _common_flags()
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    command = functools.partial(sub.add_parser, parents=[common])
    info = command("info", help="map size, free fraction, connected components")
    _map_argument(info)
    info.add_argument("--json", action="store_true")
    info.set_defaults(func=cmd_info)
    gaps = command("gaps", help="gap regions of a map (Sec 2.1)")
    _map_argument(gaps)
    gaps.add_argument("--json", action="store_true", help="one JSON object per region")
    gaps.add_argument("--robot-radius", type=float, default=0.25, help="[m] (default 0.25)")
    gaps.add_argument(
        "--max-gap", type=float, default=None, help="widest gap [m] (default: 1/6 of the map size)"
    )
    gaps.add_argument(
        "--min-passable",
        type=float,
        default=None,
        help="narrowest gap [m] (default: 1.5 x robot width)",
    )
    gaps.add_argument("--reading", choices=("passage", "literal"), default="passage")
    gaps.add_argument("--max-regions", type=int, default=256)
    gaps.set_defaults(func=cmd_gaps)
    plan = command("plan", help="global plans: A*, pruning, optional trajectory")
    _map_argument(plan)
    plan.add_argument("--start", help="start cell X,Y (x = column, y = row from the top)")
    plan.add_argument("--goal", help="goal cell X,Y")
    plan.add_argument("--world", action="store_true", help="--start/--goal are metres")
    plan.add_argument("--scen", type=pathlib.Path, help="MovingAI .scen file of queries")
    plan.add_argument("--limit", type=_positive_int, help="first N rows of --scen")
    plan.add_argument("--planner", choices=("classical", "gap"), default="classical")
    plan.add_argument("--json", action="store_true", help="one JSON object per query")
    plan.add_argument("--trajectory", action="store_true", help="fit the quintic trajectory")
    plan.add_argument(
        "--count-expanded",
        action="store_true",
        help="report `expanded` (a best-first count after the search; null otherwise)",
    )
    _robot_flags(plan, radius_default=0.0)
    plan.set_defaults(func=cmd_plan)
    dwa = command("dwa", help="one DWA control step (Sec 2.2, Eq 7-16)")
    _map_argument(dwa)
    dwa.add_argument(
        "--pose", required=True, help="X,Y,YAW: cell x,y (or metres with --world), yaw [rad]"
    )
    dwa.add_argument(
        "--velocity", required=True, help="V,W: current speed [m/s] and yaw rate [rad/s]"
    )
    dwa.add_argument(
        "--subgoal", required=True, help="X,Y: the sub-goal cell (or metres with --world)"
    )
    dwa.add_argument("--world", action="store_true", help="--pose/--subgoal positions are metres")
    dwa.add_argument("--pipeline", choices=("gap", "conventional"), default="gap")
    dwa.add_argument(
        "--weights", type=pathlib.Path, help="weights file (JSON, see docs/command_line.md)"
    )
    dwa.add_argument(
        "--samples", type=_positive_int, default=4097, help="arcs scored (default 4097)"
    )
    dwa.add_argument("--json", action="store_true", help="one JSON object")
    dwa.add_argument("--plot", type=pathlib.Path, help="figure of the sample fan (PNG)")
    _robot_flags(dwa, radius_default=RobotConfig().radius_m)
    dwa.set_defaults(func=cmd_dwa)
    run = command("run", help="one closed-loop episode (global plan, trajectory, DWA)")
    _map_argument(run)
    run.add_argument(
        "--start", required=True, help="X,Y[,YAW]: start cell x,y (or metres with --world)"
    )
    run.add_argument("--goal", required=True, help="X,Y: goal cell (or metres with --world)")
    run.add_argument("--world", action="store_true", help="--start/--goal positions are metres")
    run.add_argument("--pipeline", choices=("gap", "conventional"), default="gap")
    run.add_argument(
        "--weights", type=pathlib.Path, help="weights file (JSON, see docs/command_line.md)"
    )
    run.add_argument(
        "--samples", type=_positive_int, default=4097, help="DWA arcs per step (default 4097)"
    )
    run.add_argument(
        "--max-steps",
        type=_positive_int,
        default=None,
        help="control steps (default: 3x the reference at full speed, plus 200)",
    )
    run.add_argument(
        "--disc",
        action="append",
        metavar="X0,Y0,X1,Y1,SPEED,RADIUS",
        help="a scripted moving disc [m, m/s, world frame]: it shuttles between the two points"
        " from time 0; repeat for more (the global plan ignores them)",
    )
    run.add_argument("--json", action="store_true", help="one JSON object")
    run.add_argument("--plot", type=pathlib.Path, help="figure of the episode (PNG)")
    run.add_argument("--gif", type=pathlib.Path, help="animation of the episode (GIF)")
    _robot_flags(run, radius_default=RobotConfig().radius_m, rates=True)
    run.set_defaults(func=cmd_run)
    sweep = command("sweep", help="a sweep of closed-loop episodes over a spec (docs/sweeps.md)")
    sweep.add_argument("spec", nargs="?", type=pathlib.Path, help="the spec (YAML)")
    sweep.add_argument("--out", type=pathlib.Path, help="the sweep's folder (rows, manifest)")
    sweep.add_argument(
        "--summary", type=pathlib.Path, metavar="DIR", help="summarize the sweep in DIR"
    )
    sweep.add_argument(
        "--chunk", type=_positive_int, default=64, help="episodes per chunk (default 64)"
    )
    sweep.add_argument(
        "--workers", type=_positive_int, help="run on a local Dask cluster of N processes"
    )
    sweep.add_argument("--scheduler", help="run on the Dask cluster at this address")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.add_argument("--json", action="store_true", help="--summary as JSON")
    sweep.add_argument(
        "--by", metavar="COLUMNS", help="--summary: more columns that split the groups"
    )
    sweep.set_defaults(func=cmd_sweep)
    tune = command("tune", help="tune the DWA weights over a tune spec (docs/tuning.md)")
    tune.add_argument("spec", type=pathlib.Path, help="the tune spec (YAML)")
    tune.add_argument("--out", type=pathlib.Path, required=True, help="the weights file (JSON)")
    tune.add_argument("--method", choices=("adam", "cma", "tpe", "random"), help="the tuner")
    tune.add_argument("--budget", type=_positive_int, help="simulated episodes to spend")
    tune.add_argument("--quiet", action="store_true", help="no progress bar")
    tune.set_defaults(func=cmd_tune)
    demo = command("demo", help="the embedded narrow-gap scenario end to end")
    demo.add_argument("--out", default="demo_out", help="folder for the figure (default demo_out)")
    demo.add_argument(
        "--samples", type=_positive_int, default=4097, help="DWA arcs per step (default 4097)"
    )
    demo.set_defaults(func=cmd_demo)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``gapjax`` command; returns the exit status.

    The command computes in float64 (exact path lengths; the library itself leaves the
    ``jax_enable_x64`` flag to its user) and keeps its compiled programs in JAX's persistent
    compilation cache (`gapjax.app.compile_cache`) unless ``--no-cache`` is given.
    """
    import jax

    profiler = Profile()
    profiler.start()
    jax.config.update("jax_enable_x64", True)
    try:
        args = build_parser().parse_args(argv)
        args.profiler = profiler
        if args.command in ("dwa", "run", "demo", "sweep", "tune"):  # before JAX starts its backend
            add_xla_flag(NO_YNN_FUSION)
        folder = None if args.no_cache else default_cache_dir()
        if folder is not None:  # before the first compile
            enable_compilation_cache(folder)
            programs.open_store(folder / "programs")
        args.func(args)
    except (CliError, MapFormatError, ValueError) as err:
        print(f"gapjax: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        programs.open_store(None)  # a caller of main() in this process gets plain jax.jit
    if args.profile:
        profiler.report()
    return 0


if __name__ == "__main__":
    sys.exit(main())
