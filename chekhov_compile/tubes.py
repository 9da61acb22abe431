"""Flow tubes of a whole plan, and temporal controllability fed back into the network.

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
:func:`chekhov_compile.controllability.chain_tubes`).

A temporal network holds one interval per activity, so when the durations the dynamics
allow are not one interval, the compiler keeps the longest contiguous run (the earliest
on ties) — a sound choice: every duration it keeps is controllable — and reports the
durations it left out in the activity's ``note``.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from chekhov_compile import polygon
from chekhov_compile.controllability import (
    ChainActivity,
    ChainTubes,
    DurationWindow,
    activity_sections,
    chain_tubes,
    controllable_durations,
    duration_window,
    uncontrollable_message,
)
from chekhov_compile.cross_sections import PathConstraints
from chekhov_compile.exceptions import DynamicsError, UncontrollableActivityError
from chekhov_compile.plan import (
    Activity,
    Plan,
    path_constraint_rows,
    region_vertices,
    setpoint_bounds,
)
from chekhov_compile.section_cache import SectionCache
from chekhov_compile.temporal import (
    TICKS_PER_SECOND,
    TemporalConstraint,
    TemporalNetwork,
    compile_network,
    seconds_to_ticks,
)
from chekhov_run.siso import input_interval

MAX_STEPS_PER_ACTIVITY = 100_000  # most control steps one activity's tube may span
MAX_CONTROLLABILITY_ROUNDS = 10  # network ↔ dynamics fixpoint iterations
METHODS = ("exact", "lp")  # cross-section methods: exact polygons, or the paper's LP slicing

#: Called after each chain of each round with (round, chains done, chains in all).
ProgressCallback = Callable[[int, int, int], None]


class UnboundedActivityError(DynamicsError):
    """An activity has no finite latest finish, so its flow tube has no horizon."""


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
        tubes: the activity's flow tubes (one per fan-out goal).
        note: what was done when the allowed durations were not one interval.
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
    tubes: ChainTubes
    note: str | None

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


def _chain_activity(
    plan: Plan, activity: Activity, grid: _Grid, goal: np.ndarray, method: str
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
    period = float(head.durations[1] - head.durations[0]) if len(head.durations) > 1 else 0.01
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
    progress: Callable[[int, int], None] | None,
    cache: SectionCache,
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
            acts.append(_chain_activity(plan, activity, grid, goal, method))
        tubes = chain_tubes(acts, sections=cache.sections)
        init = None if chain[0].init is None else region_vertices(chain[0].init)
        allowed = _allowed(acts, tubes, init)
        for position, (activity, grid) in enumerate(zip(chain, grids, strict=True)):
            if init is not None and position == 0 and not np.any(allowed[0]):
                raise _head_failure(acts, tubes, init)
            mask = allowed[position]
            if not np.any(mask):
                raise UncontrollableActivityError(
                    f"activity {activity.name}: no admissible duration is controllable "
                    f"in the chain that starts at {chain[0].name}",
                    activity=activity.name,
                    requested=(
                        float(grid.durations[grid.admissible][0]),
                        float(grid.durations[grid.admissible][-1]),
                    ),
                    allowed=None,
                )
            first, last = _longest_run(mask)
            window = duration_window(grid.durations, mask)
            note = None
            if not window.contiguous:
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
                    tubes=tubes[position],
                    note=note,
                ),
                grid,
            )
    if progress is not None:
        progress(len(chains), len(chains))
    return out


def _allowed(
    acts: Sequence[ChainActivity], tubes: Sequence[ChainTubes], init: np.ndarray | None
) -> list[np.ndarray]:
    """Return, per activity of a chain, the durations some controllable sequence uses."""
    masks = [np.zeros(len(a.durations), dtype=bool) for a in acts]
    if init is not None:
        # The projections of every controllable sequence of durations onto each activity,
        # level by level (enumerating the sequences themselves grows exponentially with
        # the chain's length). Every tube serves some successor tube, so every tube
        # reached can be completed to the chain's end.
        reached: set[int] = set()
        for t, tube in enumerate(tubes[0].tubes):
            ok = controllable_durations(init, tube.sections) & acts[0].admissible
            if np.any(ok):
                masks[0] |= ok
                reached.add(t)
        for position in range(1, len(acts)):
            following: set[int] = set()
            for t in reached:
                for s, j in tubes[position - 1].tubes[t].successors:
                    masks[position][j] = True
                    following.add(s)
            reached = following
        return masks
    # No start region is known for the head: every admissible duration with a non-empty
    # section of some tube may be used, and successors may use what their predecessors'
    # tubes serve.
    head = acts[0]
    for tube in tubes[0].tubes:
        masks[0] |= (tube.sections.counts >= 3) & head.admissible
    for position in range(1, len(acts)):
        for tube in tubes[position - 1].tubes:
            for _, j in tube.successors:
                masks[position][j] = True
        masks[position] &= acts[position].admissible
    return masks


def dynamics_constraints(
    results: Sequence[ActivityTubes],
) -> list[TemporalConstraint]:
    """Return the temporal constraints the dynamics add: one per activity."""
    return [
        TemporalConstraint(
            from_event=r.start_index,
            to_event=r.finish_index,
            lo=r.kept[0],
            hi=r.kept[1],
            label=f"activity {r.name} ({r.activity.start} -> {r.activity.finish}, dynamics)",
        )
        for r in results
    ]


def compile_tubes(
    plan: Plan,
    plan_constraints: Sequence[TemporalConstraint],
    network: TemporalNetwork,
    *,
    method: str = "exact",
    progress: ProgressCallback | None = None,
) -> tuple[list[ActivityTubes], TemporalNetwork]:
    """Compute every activity's tubes and the network with the dynamics' constraints added.

    Args:
        plan: the validated plan.
        plan_constraints: the plan's own temporal constraints (as compiled).
        network: the network compiled from ``plan_constraints`` alone.
        method: ``"exact"`` cross sections, or ``"lp"``: the paper's LP slicing (an inner
            approximation, a baseline to compare against).
        progress: called with (round, chains done, chains in all) as the work advances.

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
    previous_windows: dict[str, tuple[int, int]] | None = None
    first_round: dict[str, ActivityTubes] | None = None
    cache = SectionCache()  # tubes shared by translation, within and across rounds
    for round_number in range(MAX_CONTROLLABILITY_ROUNDS):
        report = None if progress is None else functools.partial(progress, round_number)
        found = _round(plan, current, network, index, period, method, report, cache)
        results = [found[a.name][0] for a in plan.activities]
        if first_round is None:
            first_round = {r.name: r for r in results}
        current = compile_network(
            list(plan.events), [*plan_constraints, *dynamics_constraints(results)]
        )
        windows = {
            r.name: tuple(int(x) for x in current.window_ticks(r.start_index, r.finish_index))
            for r in results
        }
        if windows == previous_windows:
            break
        previous_windows = windows  # type: ignore[assignment]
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
