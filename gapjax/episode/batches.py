"""Batches of prepared episodes: padded to one shape, stacked, vmapped.

`stack_episodes` pads worlds of different sizes to one shape (obstacle cells at the bottom and
right, the origin moved so that world coordinates are unchanged) and stacks everything for
`jax.vmap`; `run_episodes` is that vmapped, jitted call. `run_in_batches` runs any number of
episodes through a batch of slots and hands a slot to the next episode as soon as its episode
ends, so that no slot idles until the longest episode of a batch is over; between chunks it
also plans the global half again for the episodes that ask for it (`EpisodeConfig.max_replans`).
"""

from __future__ import annotations

import collections
import functools

import jax
import jax.numpy as jnp
import numpy as np

from gapjax.core import programs
from gapjax.core.status import Status
from gapjax.episode.config import EpisodeConfig
from gapjax.episode.prepare import replan_reference
from gapjax.episode.recovery import NONE
from gapjax.episode.reference import Reference
from gapjax.episode.rollout import (
    Episode,
    Trace,
    advance_episodes,
    begin_episode,
    finish_episode,
    replanned_carry,
    run_episode,
    wants_replan,
)
from gapjax.local.discs import make_discs, pad_discs
from gapjax.local.world import CellFloor, LocalWorld, cell_floor_of, corners_table


def pad_world(
    world: LocalWorld,
    shape: tuple[int, int],
    gaps: int,
    discs: int = 0,
    cell_floor: CellFloor | None = None,
) -> LocalWorld:
    """``world`` padded to ``shape`` cells (obstacles at the bottom and right, the origin
    moved down so that world coordinates are unchanged), to ``gaps`` gap slots and, when
    ``discs`` > 0, to that many disc slots (a world without discs gets padding discs), with
    ``cell_floor`` (default: ``world``'s; worlds stack only with equal floors)."""
    height, width = world.clearance_m.shape
    if height > shape[0] or width > shape[1] or world.gap_valid.shape[0] > gaps:
        raise ValueError(f"cannot pad a {height}x{width} world to the smaller {shape}")
    res = world.resolution
    if cell_floor is not None and not cell_floor.metres <= float(res):
        raise ValueError(f"{cell_floor} is above the world's resolution {float(res)} m")
    pad_rows, pad_cols = shape[0] - height, shape[1] - width
    clearance = jnp.pad(world.clearance_m, ((0, pad_rows), (0, pad_cols)), constant_values=-res)
    extra = gaps - world.gap_valid.shape[0]
    moving, time_s = world.discs, world.time_s
    if discs > 0:
        dtype = world.clearance_m.dtype
        moving = pad_discs(moving if moving is not None else make_discs([], dtype), discs)
        time_s = jnp.zeros((), dtype) if time_s is None else time_s
    return LocalWorld(
        clearance_m=clearance,
        corners=jax.jit(corners_table)(clearance, -res),
        resolution=res,
        origin_xy=world.origin_xy - jnp.stack([jnp.zeros_like(res), pad_rows * res]),
        gap_center_xy=jnp.pad(world.gap_center_xy, ((0, extra), (0, 0))),
        gap_width_m=jnp.pad(world.gap_width_m, (0, extra)),
        gap_valid=jnp.pad(world.gap_valid, (0, extra)),
        discs=moving,
        time_s=time_s,
        cell_floor=world.cell_floor if cell_floor is None else cell_floor,
    )


SIDE_BUCKET = 16  # with ``bucketed`` padding, map sides round up to a multiple of this


def _common_padding(
    prepared, bucketed: bool = False
) -> tuple[tuple[int, int], int, int, CellFloor]:
    """(map shape, gap slots, disc slots, cell floor) that every world of ``prepared`` pads
    to: the largest of each, and the floor of the smallest resolution; ``bucketed``: the
    sides rounded up to a multiple of `SIDE_BUCKET` and the slot counts to a power of two,
    so that batches of similar worlds share one shape."""
    height = max(p.world.clearance_m.shape[0] for p in prepared)
    width = max(p.world.clearance_m.shape[1] for p in prepared)
    gaps = max(p.world.gap_valid.shape[0] for p in prepared)
    discs = max(0 if p.world.discs is None else p.world.discs.radius_m.shape[0] for p in prepared)
    if any(p.world.discs is not None for p in prepared):
        discs = max(discs, 1)
    if bucketed:
        height, width = (-(-side // SIDE_BUCKET) * SIDE_BUCKET for side in (height, width))
        gaps = programs.bucket(gaps)
        discs = programs.bucket(discs) if discs else 0
    floor = cell_floor_of(min(float(p.world.resolution) for p in prepared))
    return (height, width), gaps, discs, floor


_stack = functools.partial(jax.tree.map, lambda *leaves: jnp.stack(leaves))


def stack_episodes(prepared) -> tuple[LocalWorld, Reference]:
    """(worlds, references) of ``prepared`` episodes stacked on a leading axis, worlds padded
    to the largest map, gap count and disc count."""
    prepared = list(prepared)
    if not prepared:
        raise ValueError("stack_episodes needs at least one episode")
    padding = _common_padding(prepared)
    worlds = [pad_world(p.world, *padding) for p in prepared]
    return _stack(*worlds), _stack(*(p.reference for p in prepared))


@programs.jit(static_argnames=("config", "batched_weights"))
def run_episodes(
    worlds, references, config: EpisodeConfig, weights, batched_weights: bool = False
) -> Episode:
    """`run_episode` over a leading batch axis of worlds and references (one weights pytree
    for all, or one per episode with ``batched_weights``)."""
    axes = (0, 0, None, 0 if batched_weights else None)
    return jax.vmap(run_episode, in_axes=axes)(worlds, references, config, weights)


class _Slots:
    """A batch of episode slots on the host: the padded worlds, references and carries that
    `advance_episodes` steps, and which episode each slot holds (None: idle)."""

    def __init__(self, first, padding, config: EpisodeConfig, weights_of=None):
        self.padding, self.config = padding, config
        self.weights_of = weights_of  # episode -> its weights, or None (one set for all)
        self.start_clearance: dict[int, np.ndarray] = {}  # episode -> its start clearance
        loaded = [self._inputs(k, p) for k, p in first]
        self.worlds, self.references, self.carries, self.weights = (
            jax.tree.map(lambda *leaves: np.stack([np.asarray(x) for x in leaves]), *part)
            for part in zip(*loaded, strict=True)
        )
        self.episode = [k for k, _ in first]

    def _inputs(self, k: int, one):
        world = pad_world(one.world, *self.padding)
        carry, self.start_clearance[k] = begin_episode(world, one.reference, self.config)
        weights = () if self.weights_of is None else self.weights_of(k)
        return world, one.reference, carry, weights

    def replan(self, slot: int, one) -> bool:
        """Plans the episode in ``slot`` (`Prepared` ``one``) again from where its robot stands
        (`gapjax.episode.prepare.replan_reference`) and resumes it on the new reference;
        False (the slot unchanged) when there is no new plan."""
        carry = jax.tree.map(lambda c: c[slot], self.carries)
        time_s = float(carry.step) * self.config.robot.dt
        xy, yaw = np.asarray(carry.robot.xy), float(carry.robot.yaw)
        reference = replan_reference(one, xy, yaw, time_s) if one.query is not None else None
        if reference is None:
            return False
        resumed = replanned_carry(carry, reference)
        for batch, leaves in ((self.references, reference), (self.carries, resumed)):
            for target, leaf in zip(jax.tree.leaves(batch), jax.tree.leaves(leaves), strict=True):
                target[slot] = np.asarray(leaf)
        return True

    def load(self, slot: int, k: int | None, one) -> None:
        """Puts episode ``k`` (`Prepared` ``one``) into ``slot``; None leaves it idle (its
        ended episode stays in it, frozen)."""
        self.episode[slot] = k
        if k is None:
            return
        for batch, leaves in zip(
            (self.worlds, self.references, self.carries, self.weights),
            self._inputs(k, one),
            strict=True,
        ):
            for target, leaf in zip(jax.tree.leaves(batch), jax.tree.leaves(leaves), strict=True):
                target[slot] = np.asarray(leaf)


def _whole_trace(pieces, frozen, max_steps: int) -> Trace:
    """A slot's trace rows (chunks of it) and its done-masked row -> ``max_steps`` rows."""
    rows = jax.tree.map(lambda *chunks: np.concatenate(chunks), *pieces)
    taken = len(rows.active)
    if taken < max_steps:
        rest = jax.tree.map(lambda f: np.repeat(f[None], max_steps - taken, axis=0), frozen)
        rows = jax.tree.map(lambda a, b: np.concatenate([a, b]), rows, rest)
    return jax.tree.map(lambda r: r[:max_steps], rows)


def run_in_batches(
    prepared,
    weights,
    batch_size: int = 16,
    chunk_steps: int | None = None,
    per_episode: bool = False,
    full_batch: bool = False,
    bucketed: bool = False,
) -> list[Episode]:
    """Runs ``prepared`` episodes (one `EpisodeConfig`) through a vmapped batch of
    ``batch_size`` slots and returns their `Episode`s (numpy leaves) in the order given.
    ``weights``: one `DWAWeights` for all, or with ``per_episode`` a sequence of one per
    episode (traced: any number of weight sets run through one compiled program).

    Every ``chunk_steps`` control steps (default: the config's ``chunk_steps``) each slot
    whose episode has ended is given the next episode, longest reference first (the batch
    ends with the short ones, so that the last slots to finish end close together). Every
    world is padded to the largest map, gap and disc count of ``prepared`` (one shape, one
    compile). Fewer episodes than ``batch_size`` run in a batch of their number, or with
    ``full_batch`` in ``batch_size`` slots, the extra ones idle; ``bucketed`` pads the worlds
    to bucketed sizes (`_common_padding`): with both, calls on similar worlds share one
    program.

    With ``config.max_replans`` > 0 (and recoveries, the hard choice) an episode whose
    recovery behaviours are spent waits at rest for the chunk's end; its global half is then
    planned again from where the robot stands (`gapjax.episode.prepare.replan_reference`,
    on the map with the moving discs where they are then) and it resumes on the new
    reference, or ends STUCK when there is none. Otherwise (and for every episode that never
    asks) its result equals `run_episode`'s: its trace after the end repeats the
    done-masked row.
    """
    prepared = list(prepared)
    results: list[Episode | None] = [None] * len(prepared)
    options = (batch_size, chunk_steps, per_episode, full_batch, bucketed)
    for k, episode in iter_batches(prepared, weights, *options):
        results[k] = episode
    return results


def iter_batches(
    prepared,
    weights,
    batch_size: int = 16,
    chunk_steps: int | None = None,
    per_episode: bool = False,
    full_batch: bool = False,
    bucketed: bool = False,
):
    """`run_in_batches` as a generator: yields (index into ``prepared``, `Episode`) as each
    episode ends, so a caller can keep the results of the finished episodes while the
    others run."""
    prepared = list(prepared)
    if not prepared:
        return
    config, chunk = _checked(prepared, batch_size, chunk_steps)
    weights_of = None
    if per_episode:
        weights = list(weights)
        if len(weights) != len(prepared):
            raise ValueError(f"{len(weights)} weight sets for {len(prepared)} episodes")
        weights_of = weights.__getitem__
    replanning = config.max_replans > 0 and config.max_recoveries > 0 and not config.soft
    length = [-float(np.asarray(p.reference.arc_m)[-1]) for p in prepared]
    queue = collections.deque(int(k) for k in np.argsort(length, kind="stable"))  # longest first
    size = min(batch_size, len(prepared))
    first = [queue.popleft() for _ in range(size)]
    padding = _common_padding(prepared, bucketed)
    idle = batch_size - size if full_batch else 0  # slots that hold a copy, idle
    loaded = [(k, prepared[k]) for k in first] + [(first[0], prepared[first[0]])] * idle
    slots = _Slots(loaded, padding, config, weights_of)
    slots.episode[size:] = [None] * idle
    pieces: dict[int, list] = {k: [] for k in first}  # episode -> its trace rows so far
    while any(k is not None for k in slots.episode):
        batch = (slots.worlds, slots.references, slots.carries)
        batch_weights = weights if weights_of is None else slots.weights
        carries, rows, frozen = jax.device_get(
            advance_episodes(*batch, config, batch_weights, chunk, replanning, per_episode)
        )
        slots.carries = jax.tree.map(np.array, carries)  # writable: slots get reloaded
        for slot, k in enumerate(slots.episode):
            if k is None:
                continue
            pieces[k].append(jax.tree.map(lambda r, s=slot: r[s], rows))
            last = jax.tree.map(lambda f, s=slot: f[s], frozen)
            if wants_replan(jax.tree.map(lambda c, s=slot: c[s], slots.carries)):
                if slots.replan(slot, prepared[k]):
                    continue
                slots.carries.status[slot] = Status.STUCK  # no new plan: the stall stands
                last = _ended_row(last)
            if slots.carries.status[slot] == Status.RUNNING:
                continue
            yield (
                k,
                _ended(
                    slots, slot, prepared[k], _whole_trace(pieces.pop(k), last, config.max_steps)
                ),
            )
            nxt = queue.popleft() if queue else None
            slots.load(slot, nxt, None if nxt is None else prepared[nxt])
            if nxt is not None:
                pieces[nxt] = []


def _ended_row(row: Trace) -> Trace:
    """A done-masked trace row of an episode that ended STUCK where ``row`` stands."""
    return row._replace(
        v=np.zeros_like(row.v),
        w=np.zeros_like(row.w),
        dwa_status=np.int32(Status.OK),
        status=np.int32(Status.STUCK),
        active=np.asarray(False),
        recovery=np.int32(NONE),
    )


def _checked(prepared, batch_size: int, chunk_steps: int | None):
    """(the episodes' one `EpisodeConfig`, the steps between checks), or ValueError."""
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    config = prepared[0].config
    if any(p.config != config for p in prepared):
        raise ValueError("run_in_batches needs episodes of one EpisodeConfig")
    chunk = config.chunk_steps if chunk_steps is None else chunk_steps
    if chunk < 1:
        raise ValueError(f"chunk_steps must be >= 1, got {chunk}")
    return config, chunk


def _ended(slots: _Slots, slot: int, one, trace: Trace) -> Episode:
    """The `Episode` (numpy leaves) of the ended episode in ``slot`` (`Prepared` ``one``)."""
    k = slots.episode[slot]
    final = jax.tree.map(lambda c: c[slot], slots.carries)
    start_clearance = slots.start_clearance.pop(k)
    episode = finish_episode(one.reference, start_clearance, final, trace, slots.config)
    return jax.device_get(episode)
