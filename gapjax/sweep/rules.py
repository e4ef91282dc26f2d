"""Rules that choose a default from a study's measured summaries (the studies under
`sweeps/` apply them to their choice sets, and report the choice on other sets)."""

from __future__ import annotations

import math


def fewest_within_goal(
    rows: dict, value: str = "expanded_ratio_median", eligible: str = "lengths_within_goal"
) -> str | None:
    """The name of the row with the lowest ``value`` among the rows whose ``eligible`` is
    true (None when none is). The gap search study's rule: the fewest cells expanded among
    the candidates whose lengths stay within the goal."""
    within = {name: row for name, row in rows.items() if row[eligible]}
    if not within:
        return None
    return min(within, key=lambda name: within[name][value])


def tracking_time_choice(summaries: dict, taus, goal_ms: float = 5.0) -> tuple:
    """(tracking_time_s, row generation) chosen from per-variant summaries: the largest
    ``tracking_time_s`` in ``taus`` (the closest to Eq 19; None, Eq 19 alone, when that one
    meets the rule itself) for which, with or without row generation, every QP converged
    and the median QP time is <= ``goal_ms``; with the faster of the two row modes. When no
    value meets it: the smallest ``tracking_time_s``, in its faster mode.

    ``summaries`` maps ``tau_{tau}`` (row generation) and ``tau_{tau}_all_rows`` to dicts
    with ``queries``, ``converged`` and ``median_qp_ms`` (the trajectory study's)."""

    def median(tau, generation: bool) -> float:
        s = summaries[f"tau_{tau}" if generation else f"tau_{tau}_all_rows"]
        return s["median_qp_ms"] if s["converged"] == s["queries"] else math.inf

    def best(tau) -> tuple:
        return min((median(tau, g), g) for g in (True, False))

    meets = [tau for tau in taus if best(tau)[0] <= goal_ms]
    timed = [tau for tau in taus if tau is not None]
    tau = None if None in meets else max((t for t in meets if t is not None), default=min(timed))
    return tau, best(tau)[1]
