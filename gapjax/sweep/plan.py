"""The episodes of a sweep, their identities, and the chunks they run in.

An episode is (scenario source, seed, case, pipeline, weights point, static point); its row
id is a stable hash of that identity (`row_id`), so a sweep started again knows which rows
it has. Episodes are grouped by what fixes a compiled program (pipeline, static point, robot
radius) and cut into chunks of consecutive episodes of one group (`chunks`); the weight
points of a case follow each other, so a chunk plans each case's global half once.
"""

from __future__ import annotations

import hashlib
import json
from typing import NamedTuple

from gapjax.sweep.sources import is_seeded, source_cases
from gapjax.sweep.spec import Spec, static_points, weight_points


class EpisodeRef(NamedTuple):
    """One episode of a sweep.

    Attributes:
      row_id: the stable hash of its identity.
      source, seed, case: which case (source index in the spec, seed, index in the source).
      weights: the weights point, as ((field, value), ...).
    """

    row_id: str
    source: int
    seed: int
    case: int
    weights: tuple


class Group(NamedTuple):
    """What one compiled program serves: a pipeline, a static point, a robot radius
    (None: the spec's)."""

    pipeline: str
    static: tuple
    radius_m: float | None


class Task(NamedTuple):
    """A chunk of episodes of one group: the unit a backend runs and the rows file holds."""

    group: Group
    episodes: tuple[EpisodeRef, ...]


def row_id(identity: dict) -> str:
    """A stable 16-hex-digit hash of an episode's identity (a JSON-able dict)."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def identity(spec: Spec, group: Group, source: int, seed: int, case: int, weights) -> dict:
    """The identity of an episode: what the spec says it is, nothing measured."""
    return {
        "source": source,
        "kind": spec.sources[source].kind,
        "seed": seed,
        "case": case,
        "pipeline": group.pipeline,
        "radius_m": group.radius_m,
        "weights": dict(weights),
        "static": dict(group.static),
        "robot": spec.robot,
        "dtype": spec.dtype,
    }


def case_table(spec: Spec) -> list[tuple[int, int, int, float | None]]:
    """(source, seed, case, radius_m) of every case of the spec, in order."""
    out = []
    for k, source in enumerate(spec.sources):
        for seed in range(spec.seeds if is_seeded(source) else 1):
            for case in source_cases(source, seed):
                out.append((k, seed, case.index, case.radius_m))
    return out


def episodes(spec: Spec, cases=None) -> dict[Group, list[EpisodeRef]]:
    """Every episode of ``spec`` by group, in a fixed order (``cases``: `case_table`'s rows,
    computed when not given)."""
    cases = case_table(spec) if cases is None else cases
    points = [tuple(p.items()) for p in weight_points(spec)]
    groups: dict[Group, list[EpisodeRef]] = {}
    for static in static_points(spec):
        for pipeline in spec.pipelines:
            for source, seed, case, radius in cases:
                group = Group(pipeline, tuple(static.items()), radius)
                rows = groups.setdefault(group, [])
                for weights in points:
                    key = row_id(identity(spec, group, source, seed, case, weights))
                    rows.append(EpisodeRef(key, source, seed, case, weights))
    return groups


def chunks(groups: dict[Group, list[EpisodeRef]], size: int, done=frozenset()) -> list[Task]:
    """The episodes not in ``done`` (row ids), as tasks of at most ``size`` episodes."""
    if size < 1:
        raise ValueError(f"the chunk size must be >= 1, got {size}")
    tasks = []
    for group, refs in groups.items():
        pending = [ref for ref in refs if ref.row_id not in done]
        for start in range(0, len(pending), size):
            tasks.append(Task(group, tuple(pending[start : start + size])))
    return tasks
