"""Status codes shared by every pipeline stage.

Every `*Result` carries an int32 ``status`` field holding one of these codes instead of raising
on traced values or returning NaN. Later stages may extend the table with new codes (append,
never renumber): scripts and JSON rows store the names, numerical code stores the ints.
"""

from __future__ import annotations

import enum


class Status(enum.IntEnum):
    """Outcome of a planning / optimization stage.

    Attributes:
      OK: the stage produced a valid result.
      NO_PATH: the goal is unreachable (or start/goal lie on an obstacle).
      BUDGET_EXHAUSTED: the iteration budget ran out before the search finished.
      INFEASIBLE: an optimization problem (e.g. the trajectory QP) has no feasible point.
      PATH_OVERFLOW: a path was found but does not fit the fixed path buffer.
      COLLISION: a returned path or trajectory crosses an occupied cell.
      NOT_CONVERGED: an iterative solver stopped at its iteration cap.
      CORRIDOR_FAILED: no collision-free corridor of boxes covers the path (trajectory).
      REGION_OVERFLOW: more gap regions than the static capacity (the extra ones unlabelled).
      NO_ADMISSIBLE: no DWA sample is admissible (all collide); the command is a recovery
        rotation toward the sub-goal.
      TIMEOUT: a closed-loop episode used its step budget without arriving.
      STUCK: a closed-loop episode stopped moving (less than its stuck distance over its stuck
        window of steps).
      RUNNING: a closed-loop episode has not ended yet (the per-step status of a trace).
    """

    OK = 0
    NO_PATH = 1
    BUDGET_EXHAUSTED = 2
    INFEASIBLE = 3
    PATH_OVERFLOW = 4
    COLLISION = 5
    NOT_CONVERGED = 6
    CORRIDOR_FAILED = 7
    REGION_OVERFLOW = 8
    NO_ADMISSIBLE = 9
    TIMEOUT = 10
    STUCK = 11
    RUNNING = 12


def status_name(code) -> str:
    """Name of a status code (e.g. ``"OK"``); ``"UNKNOWN_<n>"`` for codes not in the table."""
    try:
        return Status(int(code)).name
    except ValueError:
        return f"UNKNOWN_{int(code)}"
