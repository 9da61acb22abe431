"""The whole plan: every chain's tubes, their durations fed back into the temporal network.

For every activity the compiler needs its cross sections ``CS(d)`` at every remaining
duration ``d = 0, Δ, 2Δ, …`` up to the latest duration the temporal network allows
(``D[start, finish]``), chained through successor activities (fan-out), and the set of
durations that the dynamics can really achieve from the activity's start region
(Theorem 1 of the paper). Those durations become temporal constraints
``lo ≤ t(finish) − t(start) ≤ hi``; the network is compiled again with them, which can
narrow the windows of other activities, so the two steps repeat until nothing changes.

Chains are cut at every activity that has an explicit ``init`` region: the predecessor's
goal becomes its own goal ∩ that init region (one tube, no fan-out), and the successor's
durations are those that are controllable from the whole init region. Along a chain
without explicit init regions, the predecessor's goal is its goal ∩ ``CS_succ(d2)`` for
every admissible successor duration ``d2`` (the fan-out of
:func:`chekhov_compile.flowtubes.controllability.chain_tubes`).

A temporal network holds one interval per activity, so when the durations the dynamics
allow are not one interval, the compiler keeps the longest contiguous run (the earliest
on ties) — a sound choice: every duration it keeps is controllable — and reports the
durations it left out in the activity's ``note``.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from chekhov_compile.exceptions import (
    DynamicsError,
    UnboundedActivityError,
    UncontrollableActivityError,
)
from chekhov_compile.flowtubes import polygon
from chekhov_compile.flowtubes.controllability import (
    TUBE_KINDS,
    ActivityTubeSet,
    ChainActivity,
    ChainTubes,
    DurationWindow,
    ShiftedTubes,
    activity_sections,
    chain_tubes,
    controllable_durations,
    duration_window,
    uncontrollable_message,
)
from chekhov_compile.flowtubes.cross_sections import PathConstraints
from chekhov_compile.flowtubes.section_cache import ChainCache, ChainOutcome, SectionCache
from chekhov_compile.plan import (
    Activity,
    Plan,
    path_constraint_rows,
    region_vertices,
    setpoint_bounds,
)
from chekhov_compile.temporal import (
    TICKS_PER_SECOND,
    TemporalConstraint,
    TemporalNetwork,
    compile_network,
    seconds_to_ticks,
)
from chekhov_run.core.siso import input_interval

MAX_STEPS_PER_ACTIVITY = 100_000  # most control steps one activity's tube may span
MAX_CONTROLLABILITY_ROUNDS = 10  # network ↔ dynamics fixpoint iterations
METHODS = ("exact", "lp")  # cross-section methods: exact polygons, or the paper's LP slicing
__all__ = [
    "METHODS",
    "TUBE_KINDS",
    "ActivityTubes",
    "Widening",
    "compile_tubes",
    "dynamics_constraints",
]

#: Called after each chain of each round with (round, chains done, chains in all).
ProgressCallback = Callable[[int, int, int], None]


@dataclass(frozen=True, eq=False)
class ActivityTubes:
    """What the compiler found for one activity.

    Attributes:
        activity: the plan's activity.
        start_index: index of its start event.
        finish_index: index of its finish event.
        kp: position gain [1/s²].
        kd: velocity gain [1/s].
        y_set_limits: (lo, hi) of y_set.
        yd_set_limits: (lo, hi) of yd_set.
        v_limits: (lo, hi) of v = kp·y_set + kd·yd_set [m/s²].
        predecessor: name of the predecessor activity, if any.
        goal: (k, 2) the plan's goal region, CCW.
        init: (k, 2) the region the start state is known to lie in (Theorem 1 uses it):
            the explicit ``init``, else None (the chain's head with no init region, or a
            successor whose start region is its predecessor's fan-out goal).
        durations: (K + 1,) [s] remaining durations k·Δ of the cross sections.
        plan_window: (lo, hi) [s] of t(finish) − t(start) from the plan's own constraints.
        allowed: (K + 1,) which durations the dynamics allow (inside the plan window).
        dynamics: the window spanned by ``allowed``, with its gaps.
        kept: (lo, hi) [s] the interval added to the temporal network.
        tubes: the activity's flow tubes (one per fan-out goal), or another activity's
            translated (:class:`ShiftedTubes`).
        note: what was done when the allowed durations were not one interval.
        joint: when not every pair of durations in this activity's and its successor's
            kept windows is controllable together: ``(successor, finish_index, lo, hi)``,
            the bounds [s] on t(successor's finish) − t(this start) added to the network.
    """

    activity: Activity
    start_index: int
    finish_index: int
    kp: float
    kd: float
    y_set_limits: tuple[float, float]
    yd_set_limits: tuple[float, float]
    v_limits: tuple[float, float]
    predecessor: str | None
    goal: np.ndarray
    init: np.ndarray | None
    durations: np.ndarray
    plan_window: tuple[float, float]
    allowed: np.ndarray
    dynamics: DurationWindow
    kept: tuple[float, float]
    tubes: ActivityTubeSet
    note: str | None
    joint: tuple[str, int, float, float] | None = None

    @property
    def name(self) -> str:
        """The activity's name."""
        return self.activity.name


@dataclass(frozen=True, eq=False)
class _Grid:
    """The duration grid of one activity in one round."""

    durations: np.ndarray  # (K + 1,) [s]
    admissible: np.ndarray  # (K + 1,) inside the current network window
    window_ticks: tuple[int, int]


def _chains(plan: Plan) -> list[list[Activity]]:
    """Split the plan's activities into chains along ``next``, cut at explicit inits."""
    by_name = {a.name: a for a in plan.activities}
    has_predecessor = {a.next for a in plan.activities if a.next is not None}
    chains: list[list[Activity]] = []
    for head in plan.activities:
        if head.name in has_predecessor:
            continue
        chain = [head]
        while chain[-1].next is not None:
            successor = by_name[chain[-1].next]
            if successor.init is not None:
                chains.append(chain)
                chain = [successor]
            else:
                chain.append(successor)
        chains.append(chain)
    return chains


def _grid(
    activity: Activity, network: TemporalNetwork, index: dict[str, int], period_ticks: int
) -> _Grid:
    """Return the duration grid of ``activity`` inside the network's current window."""
    lo, hi = network.window_ticks(index[activity.start], index[activity.finish])
    if not np.isfinite(hi):
        raise UnboundedActivityError(
            f"activity {activity.name}: its finish has no finite latest time after its "
            f"start; bound it with a constraint such as {{from: {activity.start}, to: "
            f"{activity.finish}, max: 2.0}}"
        )
    steps = int(hi) // period_ticks
    if steps + 1 > MAX_STEPS_PER_ACTIVITY:
        raise DynamicsError(
            f"activity {activity.name}: its latest duration {hi / TICKS_PER_SECOND:g} s "
            f"spans {steps + 1} control steps, over the limit of {MAX_STEPS_PER_ACTIVITY}; "
            "tighten its upper bound or use a longer control_period"
        )
    k = np.arange(steps + 1, dtype=np.int64)
    ticks = k * period_ticks
    admissible = (ticks >= lo) & (ticks <= hi)
    if not np.any(admissible):
        raise DynamicsError(
            f"activity {activity.name}: its window [{lo / TICKS_PER_SECOND:g}, "
            f"{hi / TICKS_PER_SECOND:g}] s holds no multiple of the control period "
            f"{period_ticks / TICKS_PER_SECOND:g} s"
        )
    return _Grid(ticks / TICKS_PER_SECOND, admissible, (int(lo), int(hi)))


@dataclass(frozen=True)
class Widening:
    """The goals a plan's foothold regions widen (:mod:`chekhov_compile.footholds`).

    Attributes:
        offsets: activity name -> ``(lo, hi)`` [m]: its goals become ``G ⊕ [lo, hi] × {0}``.
        swings: the activities among them that are swings (every landing reachable).
    """

    offsets: Mapping[str, tuple[float, float]] = dataclasses.field(default_factory=dict)
    swings: frozenset[str] = frozenset()


def _chain_activity(
    plan: Plan,
    activity: Activity,
    grid: _Grid,
    goal: np.ndarray,
    method: str,
    kind: str,
    widening: Widening | None = None,
) -> ChainActivity:
    system = plan.systems[activity.system]
    lower, upper = setpoint_bounds(activity)
    path = None
    if activity.path_constraints:
        rows, lo, hi = path_constraint_rows(activity)
        path = PathConstraints.build(rows, lo, hi)
    return ChainActivity(
        name=activity.name,
        goal=goal,
        kp=float(system.kp),
        kd=float(system.kd),
        v_limits=input_interval(system.kp, system.kd, (lower[0], upper[0]), (lower[1], upper[1])),
        durations=grid.durations,
        admissible=grid.admissible,
        y_set_limits=(float(lower[0]), float(upper[0])),
        yd_set_limits=(float(lower[1]), float(upper[1])),
        path=path,
        control_period=float(plan.control_period),
        method=method,
        kind=kind,
        widen=None if widening is None else widening.offsets.get(activity.name),
        every_landing=widening is not None and activity.name in widening.swings,
    )


def _true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Return the maximal runs of True in ``mask`` as (first, last) indices, in order."""
    edges = np.diff(np.concatenate([[0], np.asarray(mask, dtype=np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(int(a), int(b)) for a, b in zip(starts, ends, strict=True)]


def _longest_run(mask: np.ndarray) -> tuple[int, int]:
    """Return (first, last) of the longest run of True in ``mask`` (the earliest on ties)."""
    return max(_true_runs(mask), key=lambda run: (run[1] - run[0], -run[0]))


def _head_failure(
    chain: Sequence[ChainActivity], tubes: Sequence[ChainTubes], init: np.ndarray
) -> UncontrollableActivityError:
    """Build the error for a chain head that no admissible duration makes controllable."""
    head = chain[0]
    requested_d = head.durations[head.admissible]
    requested = (float(requested_d[0]), float(requested_d[-1]))
    # Look past the plan's window so that the message can say what the dynamics allow.
    assert head.control_period is not None  # _chain_activity always sets it
    period = float(head.control_period)
    horizon = max(2.0 * float(head.durations[-1]) + 1.0, float(head.durations[-1]))
    longer = np.arange(int(round(horizon / period)) + 1) * period
    extended = dataclasses.replace(
        head, durations=longer, admissible=np.ones(len(longer), dtype=bool)
    )
    mask = np.zeros(len(longer), dtype=bool)
    for tube in tubes[0].tubes:
        mask |= controllable_durations(init, activity_sections(extended, tube.goal))
    window = duration_window(longer, mask)
    in_window = mask & (longer >= requested[0] - period / 2) & (longer <= requested[1] + period / 2)
    if np.any(in_window) and len(chain) > 1:
        # The head alone could make it: its successors' windows are what fails.
        own = duration_window(longer, in_window)
        message = (
            f"activity {head.name}: from its init region it can reach its goal in "
            f"[{own.first:g}, {own.last:g}] s, but from none of those goal states can "
            f"{chain[1].name} then finish in its window "
            f"[{chain[1].durations[chain[1].admissible][0]:g}, "
            f"{chain[1].durations[chain[1].admissible][-1]:g}] s; widen the goal of "
            f"{head.name}, the duration bounds of {chain[1].name}, or give "
            f"{chain[1].name} an explicit init region"
        )
    else:
        message = uncontrollable_message(head.name, requested, window, float(longer[-1]))
        if window.last is not None and window.last >= longer[-1]:
            message += f" (and maybe longer: durations were examined up to {longer[-1]:g} s)"
    return UncontrollableActivityError(
        message,
        activity=head.name,
        requested=requested,
        allowed=None if window.first is None else (window.first, window.last),  # type: ignore[arg-type]
    )


def _round(
    plan: Plan,
    network: TemporalNetwork,
    plan_network: TemporalNetwork,
    index: dict[str, int],
    period_ticks: int,
    method: str,
    kind: str,
    progress: Callable[[int, int], None] | None,
    cache: SectionCache,
    chains_cache: ChainCache,
    widening: Widening,
) -> dict[str, tuple[ActivityTubes, _Grid]]:
    """Compute every chain's tubes and allowed durations in the current network."""
    out: dict[str, tuple[ActivityTubes, _Grid]] = {}
    by_name = {a.name: a for a in plan.activities}
    predecessor_of = {a.next: a.name for a in plan.activities if a.next is not None}
    chains = _chains(plan)
    for done, chain in enumerate(chains):
        if progress is not None:
            progress(done, len(chains))
        grids = [_grid(a, network, index, period_ticks) for a in chain]
        acts = []
        for position, (activity, grid) in enumerate(zip(chain, grids, strict=True)):
            goal = region_vertices(activity.goal)
            if position == len(chain) - 1 and activity.next is not None:
                # The chain was cut here: the successor's init region is explicit.
                cut_init = region_vertices(by_name[activity.next].init)  # type: ignore[arg-type]
                goal = polygon.clip_convex(goal, cut_init)
                if len(goal) < 3:
                    raise UncontrollableActivityError(
                        f"activity {activity.name}: its goal region does not overlap the "
                        f"init region of its successor {activity.next}",
                        activity=activity.name,
                        requested=(float("nan"), float("nan")),
                        allowed=None,
                    )
            acts.append(_chain_activity(plan, activity, grid, goal, method, kind, widening))
        init = None if chain[0].init is None else region_vertices(chain[0].init)
        key, delta = chains_cache.key(acts, init)
        outcome = chains_cache.get(key)
        if outcome is None:
            outcome = _solve_chain(acts, init, delta, period_ticks, cache)
            chains_cache.put(key, outcome)
        shift = delta - outcome.reference
        for position, (activity, grid) in enumerate(zip(chain, grids, strict=True)):
            mask = outcome.allowed[position]
            first, last = outcome.kept_steps[position]
            window = duration_window(grid.durations, mask)
            couplings = [chain[at].name for at in outcome.couplings[position]]
            note = None
            if couplings:
                note = (
                    f"kept [{grid.durations[first]:g}, {grid.durations[last]:g}] s so that "
                    "every duration left is controllable together with any duration left "
                    "to " + ", ".join(couplings)
                )
            elif not window.contiguous:
                left_out = [
                    (float(grid.durations[a]), float(grid.durations[b]))
                    for a, b in _true_runs(mask)
                    if (a, b) != (first, last)
                ]
                note = (
                    "the dynamics allow durations that are not one interval; kept the "
                    f"longest run [{grid.durations[first]:g}, {grid.durations[last]:g}] s, "
                    "left out " + ", ".join(f"[{a:g}, {b:g}] s" for a, b in left_out)
                )
            joint = None
            sum_steps = outcome.sum_steps[position]
            if sum_steps is not None:
                step = period_ticks / TICKS_PER_SECOND
                successor = chain[position + 1]
                joint = (
                    successor.name,
                    index[successor.finish],
                    sum_steps[0] * step,
                    sum_steps[1] * step,
                )
            base = outcome.tubes[position]
            tubes: ActivityTubeSet = (
                base if shift == 0.0 else ShiftedTubes(activity.name, base, shift)
            )
            system = plan.systems[activity.system]
            lower, upper = setpoint_bounds(activity)
            out[activity.name] = (
                ActivityTubes(
                    activity=activity,
                    start_index=index[activity.start],
                    finish_index=index[activity.finish],
                    kp=float(system.kp),
                    kd=float(system.kd),
                    y_set_limits=(float(lower[0]), float(upper[0])),
                    yd_set_limits=(float(lower[1]), float(upper[1])),
                    v_limits=acts[position].v_limits,
                    predecessor=predecessor_of.get(activity.name),
                    goal=region_vertices(activity.goal),
                    init=init if position == 0 else None,
                    durations=grid.durations,
                    plan_window=plan_network.window_seconds(
                        index[activity.start], index[activity.finish]
                    ),
                    allowed=mask,
                    dynamics=window,
                    kept=(float(grid.durations[first]), float(grid.durations[last])),
                    tubes=tubes,
                    note=note,
                    joint=joint,
                ),
                grid,
            )
    if progress is not None:
        progress(len(chains), len(chains))
    return out


def _solve_chain(
    acts: Sequence[ChainActivity],
    init: np.ndarray | None,
    reference: float,
    period_ticks: int,
    cache: SectionCache,
) -> ChainOutcome:
    """Compute one chain's tubes, the durations they allow and the windows to keep.

    Raises:
        UncontrollableActivityError: no pair of neighbours' durations is controllable
            together, the head can meet none of its durations from its start region, or
            an activity has no controllable admissible duration.
    """
    tubes = chain_tubes(acts, sections=cache.sections_many)
    allowed, pairs = _levels(acts, tubes, init)
    if init is not None and acts[0].every_landing:
        every = _every_landing(acts[0], tubes[0], init, cache)
        if np.any(allowed[0]) and not np.any(allowed[0] & every):
            head = acts[0]
            assert head.widen is not None
            admissible = head.durations[head.admissible]
            requested = (float(admissible[0]), float(admissible[-1]))
            raise UncontrollableActivityError(
                f"activity {head.name}: from its init region no duration in "
                f"[{requested[0]:g}, {requested[1]:g}] s reaches every landing of its "
                f"foothold region (its goal moved by {head.widen[0]:g} and by "
                f"{head.widen[1]:g} m)",
                activity=head.name,
                requested=requested,
                allowed=None,
            )
        allowed[0] &= every
        if pairs:
            pair = pairs[0]
            assert pair is not None  # the head's start region is known
            pair &= every[:, None]
    kept_steps = [_longest_run(mask) if np.any(mask) else (-1, -1) for mask in allowed]
    sum_steps: list[tuple[int, int] | None] = [None] * len(acts)
    couplings: list[list[int]] = [[] for _ in acts]  # neighbours that cut a window
    for position, pair in enumerate(pairs):
        if pair is None or min(kept_steps[position] + kept_steps[position + 1]) < 0:
            continue
        try:
            fit_first, fit_second, sums = _fit_pair(
                pair, kept_steps[position], kept_steps[position + 1]
            )
        except ValueError:
            raise UncontrollableActivityError(
                f"activity {acts[position].name}: with {acts[position + 1].name} after it, "
                "no pair of their durations is controllable from the chain's start region",
                activity=acts[position].name,
                requested=(float("nan"), float("nan")),
                allowed=None,
            ) from None
        for at, fitted in ((position, fit_first), (position + 1, fit_second)):
            if fitted != kept_steps[at]:
                couplings[at].append(2 * position + 1 - at)
                kept_steps[at] = fitted
        sum_steps[position] = sums
    for position, act in enumerate(acts):
        if init is not None and position == 0 and not np.any(allowed[0]):
            raise _head_failure(acts, tubes, init)
        if not np.any(allowed[position]):
            raise UncontrollableActivityError(
                f"activity {act.name}: no admissible duration is controllable "
                f"in the chain that starts at {acts[0].name}",
                activity=act.name,
                requested=(
                    float(act.durations[act.admissible][0]),
                    float(act.durations[act.admissible][-1]),
                ),
                allowed=None,
            )
    return ChainOutcome(
        reference=reference,
        tubes=tuple(tubes),
        allowed=tuple(allowed),
        kept_steps=tuple(kept_steps),
        sum_steps=tuple(sum_steps),
        couplings=tuple(tuple(c) for c in couplings),
    )


def _every_landing(
    act: ChainActivity, tubes: ChainTubes, init: np.ndarray, cache: SectionCache
) -> np.ndarray:
    """Return the durations from which a swing reaches its nominal goal moved by every d.

    For each nominal tube, the goal moved by ``(lo, 0)`` and by ``(hi, 0)`` (the region's
    ends, same setpoint limits): a duration counts when the whole start region is inside
    both sections of one tube (convexity gives every d between, see
    :attr:`ChainActivity.every_landing`).
    """
    assert act.widen is not None and tubes.nominal is not None
    ok = np.zeros(len(act.durations), dtype=bool)
    for tube in tubes.nominal.tubes:
        both = np.ones(len(act.durations), dtype=bool)
        for d in act.widen:
            moved = tube.goal + np.array([d, 0.0])
            both &= controllable_durations(init, cache.sections(act, moved))
        ok |= both
    return ok


def _levels(
    acts: Sequence[ChainActivity], tubes: Sequence[ChainTubes], init: np.ndarray | None
) -> tuple[list[np.ndarray], list[np.ndarray | None]]:
    """Return the durations each activity of a chain may take, and which adjacent pairs.

    A sequence of durations (d_1, …, d_L) is controllable from the head's start region r
    iff some path of tubes t_1 → … → t_L has r ⊆ CS_{t_1}(d_1) and (t_{l+1}, d_{l+1})
    among the pairs t_l serves. Walking the chain level by level (enumerating sequences
    would grow exponentially with its length) gives, per activity, the durations some
    controllable sequence uses and, per adjacent pair, the pairs (d_l, d_{l+1}) some
    controllable sequence uses. Every tube serves some successor tube, so every path
    reached can be completed to the chain's end.

    Returns:
        ``(masks, pairs)``: ``masks[l]`` (n_l,) bool; ``pairs[l]`` (n_l, n_{l+1}) bool for
        ``l < L − 1``, or None when the head's start region is unknown.
    """
    masks = [np.zeros(len(a.durations), dtype=bool) for a in acts]
    pairs: list[np.ndarray | None] = [None] * (len(acts) - 1)
    if init is None:
        # No start region is known for the head: every admissible duration with a
        # non-empty section of some tube may be used, and successors may use what their
        # predecessors' tubes serve.
        for tube in tubes[0].tubes:
            masks[0] |= (tube.sections.counts >= 3) & acts[0].admissible
        for position in range(1, len(acts)):
            for tube in tubes[position - 1].tubes:
                for _, j in tube.successors:
                    masks[position][j] = True
            masks[position] &= acts[position].admissible
        return masks, pairs
    # durations[t]: the durations with which tube t of the current level can be used.
    durations: dict[int, np.ndarray] = {}
    for t, tube in enumerate(tubes[0].tubes):
        ok = controllable_durations(init, tube.sections) & acts[0].admissible
        if np.any(ok):
            durations[t] = ok
    for position in range(len(acts)):
        for ok in durations.values():
            masks[position] |= ok
        if position == len(acts) - 1:
            break
        n_next = len(acts[position + 1].durations)
        pair = np.zeros((len(acts[position].durations), n_next), dtype=bool)
        following: dict[int, np.ndarray] = {}
        for t, ok in durations.items():
            served = np.zeros(n_next, dtype=bool)
            for s, j in tubes[position].tubes[t].successors:
                served[j] = True
                following.setdefault(s, np.zeros(n_next, dtype=bool))[j] = True
            pair |= np.outer(ok, served)
        pairs[position] = pair
        durations = following
    return masks, pairs


def _best_sum_run(box: np.ndarray) -> tuple[int, tuple[int, int] | None]:
    """Return (pairs kept, sum bounds) of the best sum window inside ``box`` (steps from 0).

    Every sum that some uncontrollable pair of ``box`` has is excluded; of the runs of sums
    left, the one holding the most pairs is kept. ``None`` bounds: every pair is fine.
    """
    if box.all():
        return box.size, None
    i, j = np.indices(box.shape)
    sums = (i + j).ravel()
    count = np.bincount(sums, minlength=box.shape[0] + box.shape[1] - 1)
    bad = np.bincount(sums, weights=~box.ravel(), minlength=len(count)) > 0
    runs = _true_runs(~bad)
    if not runs:
        return 0, None
    lo, hi = max(runs, key=lambda run: (int(count[run[0] : run[1] + 1].sum()), -run[0]))
    return int(count[lo : hi + 1].sum()), (lo, hi)


def _fit_pair(
    pair: np.ndarray, first: tuple[int, int], second: tuple[int, int]
) -> tuple[tuple[int, int], tuple[int, int], tuple[int, int] | None]:
    """Fit temporal constraints inside the pairs of durations that are controllable together.

    A temporal network can bound each duration and their sum (a constraint from the first
    activity's start to the second's finish). Candidates: the kept windows with one of
    their four bounds moved inward, each with the best bound on the sum; the candidate
    that keeps the most pairs wins (fewer constraints, then earlier bounds, on ties).
    Every pair it keeps is controllable together: the choice is sound.

    Args:
        pair: (n_1, n_2) which pairs of steps are controllable together.
        first: kept window (first, last) of the first activity, in steps.
        second: kept window of the second activity, in steps.

    Returns:
        The two windows (steps) and the sum bounds (steps) or None.

    Raises:
        ValueError: no pair is controllable.
    """
    (a0, b0), (a1, b1) = first, second
    candidates = [(a0, b0, a1, b1)]
    candidates += [(x, b0, a1, b1) for x in range(a0 + 1, b0 + 1)]
    candidates += [(a0, x, a1, b1) for x in range(a0, b0)]
    candidates += [(a0, b0, x, b1) for x in range(a1 + 1, b1 + 1)]
    candidates += [(a0, b0, a1, x) for x in range(a1, b1)]
    best: tuple[tuple[int, int, int], tuple[int, int, int, int], tuple[int, int] | None] | None
    best = None
    for lo0, hi0, lo1, hi1 in candidates:
        kept, sums = _best_sum_run(pair[lo0 : hi0 + 1, lo1 : hi1 + 1])
        if kept == 0:
            continue
        rank = (kept, int(sums is None), -(lo0 + lo1))
        if best is None or rank > best[0]:
            shifted = None if sums is None else (sums[0] + lo0 + lo1, sums[1] + lo0 + lo1)
            best = (rank, (lo0, hi0, lo1, hi1), shifted)
    if best is None:
        raise ValueError("no pair of durations is controllable together")
    lo0, hi0, lo1, hi1 = best[1]
    return (lo0, hi0), (lo1, hi1), best[2]


def dynamics_constraints(
    results: Sequence[ActivityTubes],
) -> list[TemporalConstraint]:
    """Return the temporal constraints the dynamics add.

    One per activity (its kept duration window), and one per pair of chained activities
    whose durations are not all controllable together (bounds on their sum).
    """
    constraints = [
        TemporalConstraint(
            from_event=r.start_index,
            to_event=r.finish_index,
            lo=r.kept[0],
            hi=r.kept[1],
            label=f"activity {r.name} ({r.activity.start} -> {r.activity.finish}, dynamics)",
        )
        for r in results
    ]
    for r in results:
        if r.joint is not None:
            successor, finish_index, lo, hi = r.joint
            constraints.append(
                TemporalConstraint(
                    from_event=r.start_index,
                    to_event=finish_index,
                    lo=lo,
                    hi=hi,
                    label=f"activities {r.name} + {successor} (dynamics together)",
                )
            )
    return constraints


def compile_tubes(
    plan: Plan,
    plan_constraints: Sequence[TemporalConstraint],
    network: TemporalNetwork,
    *,
    method: str = "exact",
    kind: str = "stepwise",
    progress: ProgressCallback | None = None,
    widening: Widening | None = None,
) -> tuple[list[ActivityTubes], TemporalNetwork]:
    """Compute every activity's tubes and the network with the dynamics' constraints added.

    Args:
        plan: the validated plan.
        plan_constraints: the plan's own temporal constraints (as compiled).
        network: the network compiled from ``plan_constraints`` alone.
        method: ``"exact"`` cross sections, or ``"lp"``: the paper's LP slicing (an inner
            approximation of constant sections, a baseline to compare against).
        kind: ``"stepwise"`` (viable sections under a setpoint re-chosen every control
            period) or ``"constant"`` (the paper's sections under one constant setpoint).
        progress: called with (round, chains done, chains in all) as the work advances.
        widening: the goals foothold regions widen (default none).

    Returns:
        The per-activity results in plan order, and the final network.

    Raises:
        UnboundedActivityError: an activity has no finite latest finish.
        UncontrollableActivityError: the dynamics cannot meet an activity's timing.
        FanOutError: a chain's fan-out exceeds its budget.
        NegativeCycleError: the dynamics' durations contradict the plan's timing.
    """
    if method not in METHODS:
        raise ValueError(f"unknown cross-section method {method!r}; choose one of {METHODS}")
    if kind not in TUBE_KINDS:
        raise ValueError(f"unknown tube kind {kind!r}; choose one of {TUBE_KINDS}")
    if kind == "stepwise" and method == "lp":
        raise ValueError(
            "the LP method computes constant sections only: use kind 'constant' with it"
        )
    if not plan.activities:
        return [], network
    period_ticks = seconds_to_ticks(float(plan.control_period))
    if not float(period_ticks).is_integer() or period_ticks <= 0:
        raise DynamicsError(
            f"control_period {plan.control_period} s is not a whole number of "
            f"{1e6 / TICKS_PER_SECOND:g} µs ticks"
        )
    period = int(period_ticks)
    index = {name: i for i, name in enumerate(plan.events)}
    current = network
    previous: np.ndarray | None = None  # the last round's APSP matrix [ticks]
    previous_bounds: list[tuple[int, int, float, float]] | None = None  # and its dynamics
    first_round: dict[str, ActivityTubes] | None = None
    cache = SectionCache()  # tubes shared by translation, within and across rounds
    chains_cache = ChainCache()  # whole chains shared by translation, likewise
    for round_number in range(MAX_CONTROLLABILITY_ROUNDS):
        report = None if progress is None else functools.partial(progress, round_number)
        found = _round(
            plan,
            current,
            network,
            index,
            period,
            method,
            kind,
            report,
            cache,
            chains_cache,
            widening or Widening(),
        )
        results = [found[a.name][0] for a in plan.activities]
        if first_round is None:
            first_round = {r.name: r for r in results}
        added = dynamics_constraints(results)
        bounds = [(c.from_event, c.to_event, c.lo, c.hi) for c in added]
        if bounds == previous_bounds:
            break  # the same constraints give the same network: converged
        current = compile_network(list(plan.events), [*plan_constraints, *added])
        if previous is not None and np.array_equal(previous, current.distance_ticks):
            break
        previous, previous_bounds = current.distance_ticks, bounds
    # The last round's tubes were computed in the network before the last compile; when
    # the loop converged, that network's windows equal the final ones. What the dynamics
    # allow, and what was left out, is what the first round saw inside the plan's window.
    assert first_round is not None
    results = [
        dataclasses.replace(
            r, dynamics=first_round[r.name].dynamics, note=first_round[r.name].note or r.note
        )
        for r in results
    ]
    return results, current
