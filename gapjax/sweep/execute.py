"""One task of a sweep, run: the global half of each of its cases, then its episodes through
one batch of slots with a weights set per episode, then its rows.

`stream_task` yields the rows as episodes end (the in-process backend writes them a chunk at
a time); `run_task` returns a whole task's rows (a Dask task). Both keep the cases they
generated or loaded and the global halves they planned in this process, so the next task of
the same cases reuses them.
"""

from __future__ import annotations

import collections
import time
from collections.abc import Iterator

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core.status import status_name
from gapjax.episode import Metrics, iter_batches, pipeline_weights, prepare_episode
from gapjax.episode.prepare import global_config
from gapjax.sweep.plan import Task
from gapjax.sweep.provenance import provenance
from gapjax.sweep.sources import source_cases
from gapjax.sweep.spec import Spec, episode_config
from gapjax.sweep.worker import pin_worker

BATCH_SLOTS = 16  # episodes stepped side by side (`gapjax.episode.run_in_batches`)
KEPT_PLANS = 512  # global halves kept per process
_CASES: dict = {}  # (spec digest, source, seed) -> its cases
_PLANS: collections.OrderedDict = collections.OrderedDict()  # (digest, case, ...) -> Prepared


def run_task(
    spec: Spec, task: Task, own_process: bool = False, task_slots: int = BATCH_SLOTS
) -> list[dict]:
    """The rows of ``task``'s episodes, in its order, run in min(`BATCH_SLOTS`,
    ``task_slots``) slots, a short task's extra slots idle (a Dask task: every task of a
    group one program). ``own_process``: `stream_task`'s."""
    slots = min(BATCH_SLOTS, task_slots)
    rows = []
    for part in stream_task(spec, task, slots, True, len(task.episodes), own_process):
        rows.extend(part)
    order = {ref.row_id: k for k, ref in enumerate(task.episodes)}
    return sorted(rows, key=lambda row: order[row["row_id"]])


def stream_task(
    spec: Spec,
    task: Task,
    slots: int = BATCH_SLOTS,
    full_batch: bool = False,
    rows_per_part: int = 64,
    own_process: bool = False,
) -> Iterator[list[dict]]:
    """Runs ``task``'s episodes through ``slots`` vmapped slots (`gapjax.episode.iter_batches`,
    a weights set per episode, worlds padded to bucketed sizes; ``full_batch``: fewer
    episodes than slots leave the extra slots idle) and yields their rows in parts of
    ``rows_per_part`` as the episodes end. ``own_process``: this process runs only sweep tasks
    (a Dask worker), so it may switch on 64-bit floats for a float64 spec; otherwise a float64
    spec needs ``jax_enable_x64`` set by the caller."""
    if own_process:
        pin_worker()
    if spec.dtype == "float64" and not jax.config.jax_enable_x64:
        if not own_process:
            raise ValueError("a float64 sweep needs jax_enable_x64 (gapjax sweep sets it)")
        jax.config.update("jax_enable_x64", True)
    dtype = jnp.float64 if spec.dtype == "float64" else jnp.float32
    group = task.group
    config = episode_config(spec, dict(group.static), group.radius_m)
    prepared, global_s = [], []
    for ref in task.episodes:
        one, seconds = prepared_case(spec, (ref.source, ref.seed, ref.case), group.pipeline, config)
        prepared.append(one)
        global_s.append(seconds)
    base = pipeline_weights(group.pipeline, dtype)._replace(
        **dict(spec.base_weights.get(group.pipeline, ()))
    )
    base = jax.tree.map(lambda x: np.asarray(x, dtype), base)
    weights = [
        base._replace(**{name: np.asarray(value, dtype) for name, value in ref.weights})
        for ref in task.episodes
    ]
    options = {"per_episode": True, "full_batch": full_batch, "bucketed": True}
    width = slots if full_batch else min(slots, len(prepared))
    ended = iter_batches(prepared, weights, width, **options)
    part, resumed = [], time.perf_counter()  # the time since resumed is this part's
    for k, episode in ended:
        part.append((k, episode))
        if len(part) == rows_per_part:
            local_s = (time.perf_counter() - resumed) / len(part)
            yield _rows(spec, task, part, prepared, weights, global_s, local_s)
            part, resumed = [], time.perf_counter()
    if part:
        local_s = (time.perf_counter() - resumed) / len(part)
        yield _rows(spec, task, part, prepared, weights, global_s, local_s)


def _rows(spec, task, part, prepared, weights, global_s, local_s) -> list[dict]:
    rows = []
    for k, episode in part:
        ref = task.episodes[k]
        case = _cases(spec, ref.source, ref.seed)[ref.case]
        rows.append(
            _row(spec, task, ref, case, prepared[k], episode, weights[k], global_s[k], local_s)
        )
    return rows


def clear_cache() -> None:
    """Forgets the cases and global halves this process kept."""
    _CASES.clear()
    _PLANS.clear()


def _cases(spec: Spec, source: int, seed: int):
    key = (spec.digest, source, seed)
    if key not in _CASES:
        _CASES[key] = source_cases(spec.sources[source], seed)
    return _CASES[key]


def prepared_case(spec: Spec, case_key: tuple, pipeline: str, config):
    """(the `Prepared` episode of a case, the global-half seconds it cost now, compiles
    excluded: 0 when this process had planned it already)."""
    # the global half's settings too: EpisodeConfig's equality leaves them out
    key = (spec.digest, case_key, pipeline, config, global_config(pipeline, config))
    key += (config.auto_budget,)  # the reference's step budget
    if key in _PLANS:
        _PLANS.move_to_end(key)
        return _PLANS[key], 0.0
    case = _cases(spec, case_key[0], case_key[1])[case_key[2]]
    start, goal = np.asarray(case.start_ij), np.asarray(case.goal_ij)
    one = prepare_episode(case.grid, start, goal, case.yaw, pipeline, config)
    _PLANS[key] = one
    if len(_PLANS) > KEPT_PLANS:
        _PLANS.popitem(last=False)
    return one, one.global_s


def _metric(name: str, value):
    if name in ("success", "collision", "disc_collision", "timeout"):
        return bool(value)
    if name in ("steps", "recoveries", "replans"):
        return int(value)
    return float(value)


def _row(spec, task, ref, case, one, episode, weights, global_s, local_s) -> dict:
    group = task.group
    row = {
        "row_id": ref.row_id,
        "source": ref.source,
        "source_kind": spec.sources[ref.source].kind,
        "seed": ref.seed,
        "case": ref.case,
        "label": case.label,
        "start_x": case.start_ij[1],
        "start_y": case.start_ij[0],
        "goal_x": case.goal_ij[1],
        "goal_y": case.goal_ij[0],
        "start_yaw": case.yaw,
        "pipeline": group.pipeline,
        "radius_m": one.config.robot.radius_m,
    }
    row.update(
        {f"w_{name}": float(value) for name, value in zip(weights._fields, weights, strict=True)}
    )
    row.update({f"s_{name}": value for name, value in group.static})
    row.update(
        {name: _metric(name, v) for name, v in zip(Metrics._fields, episode.metrics, strict=True)}
    )
    row["status"] = status_name(episode.status)
    row["reference_status"] = status_name(one.reference.status)
    row["max_steps"] = min(int(one.reference.max_steps), one.config.max_steps)  # its budget
    row["global_s"] = global_s
    row["qp_s"] = one.qp_s if global_s > 0 else 0.0
    row["local_s"] = local_s
    row.update(provenance())
    return row
