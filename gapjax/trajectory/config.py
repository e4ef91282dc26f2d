"""Settings and result types of the trajectory stage (Eq 17-19)."""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import numpy as np

from gapjax.core import validate as check


@dataclasses.dataclass(frozen=True)
class TrajectoryConfig:
    """Static settings of the trajectory stage (hashable; pass as a static argument).

    Attributes:
      v_max: cruise speed [m/s] of the trapezoidal time allocation.
      a_max: acceleration [m/s^2] of the trapezoidal time allocation.
      time_scale: factor applied to every allocated duration (> 1 = slower).
      allocation: "path" (one trapezoid along the whole polyline; the robot does not stop at
        waypoints) or "segment" (one rest-to-rest trapezoid per segment, the classic choice).
      continuity: highest derivative continuous at joints in the QP path (2..4).
      boundary: "rest" (zero velocity and acceleration at both ends) or "start_velocity"
        (given start velocity, zero start acceleration, rest at the goal).
      min_piece_s: the shortest duration a corridor piece is given [s]: the corridor splits
        segments at box corners into pieces of a few centimetres, whose allocated durations
        (hundredths of a second beside pieces of seconds) leave the QP too ill-conditioned to
        converge (``docs/decisions.md``, "A floor on the pieces' durations"). 0: none.
      eps_abs: ProxQP absolute tolerance.
      max_iter: ProxQP iteration cap.
      retry_eps_abs: a QP that ends NOT_CONVERGED at ``eps_abs`` is solved once more at this
        looser tolerance (None: not). Corridors split into pieces of a few centimetres beside
        pieces of seconds (fine maps, 0.05 m cells) make the QP so ill-conditioned that
        ProxQP cannot reach 1e-9 (``docs/decisions.md``, "The corridor QP's retry").
      corridor: use corridor boxes when `fit_trajectory` gets a grid.
      qp_form: "hermite" (joint velocities/accelerations as variables, `build_hermite_qp`)
        or "control_points" (all Bernstein control points, `build_qp`); same minimizer.
      qp_interface: `gapjax.trajectory.qp.QPConfig.interface`: "proxsuite" (direct,
        two-sided rows native; the default) or "qpsolvers".
      qp_preconditioner: `gapjax.trajectory.qp.QPConfig.preconditioner`.
      tracking_time_s: the corridor QP's objective is ``int |jerk|^2 dt + tracking_time_s^-6
        int |p(t) - chord(t)|^2 dt`` with ``chord`` each piece's straight line between its
        joints at uniform speed (exact integrals, `gapjax.trajectory.assemble`): deviations
        from the pieces' chords that last longer than about ``tracking_time_s`` cost more
        than the jerk they save (2 s: chosen by `sweeps/trajectory_study.py`). None: Eq 19's
        jerk alone, whose minimizer on long corridors is ill-determined
        (``docs/decisions.md``). Not used by the corridor-free banded
        solve, where every joint is a fixed waypoint.
      qp_row_generation: `gapjax.trajectory.qp.QPConfig.row_generation` (solve with the
        violated box rows only, added round by round; same minimizer).
      max_box_growth: growth rounds (cells per side) of each corridor box.
      samples_per_segment: dense samples per segment for clearance and curvature checks.
      curvature_min_speed: speeds below this fraction of ``v_max`` are left out of
        ``max_curvature`` (curvature blows up where a rest-to-rest trajectory starts/stops).
    """

    v_max: float = 1.0
    a_max: float = 1.0
    time_scale: float = 1.0
    allocation: str = "path"
    continuity: int = 2
    boundary: str = "rest"
    min_piece_s: float = 0.1
    eps_abs: float = 1e-9
    max_iter: int = 1_000
    retry_eps_abs: float | None = 1e-7
    corridor: bool = True
    qp_form: str = "hermite"
    qp_interface: str = "proxsuite"
    qp_preconditioner: bool = False
    tracking_time_s: float | None = 2.0
    qp_row_generation: bool = True
    max_box_growth: int = 8
    samples_per_segment: int = 64
    curvature_min_speed: float = 0.05

    def __post_init__(self):
        for name in ("v_max", "a_max", "time_scale", "eps_abs"):
            check.number(self, name, positive=True)
        check.number(self, "curvature_min_speed", low=0)
        check.number(self, "min_piece_s", low=0)
        if self.retry_eps_abs is not None:
            check.number(self, "retry_eps_abs", positive=True)
        if self.tracking_time_s is not None:
            check.number(self, "tracking_time_s", positive=True)
        check.one_of(self, "allocation", ("path", "segment"))
        check.one_of(self, "boundary", ("rest", "start_velocity"))
        check.one_of(self, "qp_form", ("hermite", "control_points"))
        check.one_of(self, "qp_interface", ("proxsuite", "qpsolvers"))
        check.one_of(self, "continuity", (2, 3, 4))
        check.integer(self, "max_box_growth", low=0)
        check.integer(self, "samples_per_segment", low=2)
        check.integer(self, "max_iter", low=1)


class Trajectory(NamedTuple):
    """A piecewise quintic (a pytree).

    Attributes:
      control_points: (N, 6, 2) Bernstein control points per segment, world metres (x, y).
      durations: (N,) segment durations [s], positive.
    """

    control_points: jax.Array
    durations: jax.Array


class TrajectoryResult(NamedTuple):
    """Eager outcome of `fit_trajectory`.

    Attributes:
      status: int `gapjax.core.Status` code: OK, INFEASIBLE, NOT_CONVERGED or CORRIDOR_FAILED.
      trajectory: the fitted `Trajectory` (on failure: the corridor-free min-jerk fallback).
      min_clearance: min over dense samples of the distance from the sample to the nearest
        obstacle cell's square (`gapjax.maps.clearance.point_clearance`, exact up to the
        robot radius + 3 cells) minus the robot radius [cells] (> 0 = collision-free at the
        samples); +inf without a grid.
      max_curvature: max |kappa| [1/m] over samples moving faster than the speed cut-off.
      max_speed: max speed [m/s] over the samples (the allocation uses ``v_max`` along the
        polyline; the smooth curve can exceed it, nothing bounds it in the QP).
      duration: total time [s].
      qp_time_s: solver wall time [s] (the banded solve when no QP was needed).
      message: human-readable status.
      box_lo_world, box_hi_world: (K, 2) corridor boxes [m] per piece (K = 0 without grid).
    """

    status: int
    trajectory: Trajectory
    min_clearance: float
    max_curvature: float
    max_speed: float
    duration: float
    qp_time_s: float
    message: str
    box_lo_world: np.ndarray
    box_hi_world: np.ndarray
