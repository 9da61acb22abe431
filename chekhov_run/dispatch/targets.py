"""Target times of an event's finishing activities: chosen at initialisation, re-timed.

The dispatcher's step 2 and the re-timing of step 3 (:mod:`chekhov_run.dispatch.adaptive`): at
an event, the activities finishing there stop and those starting there begin
(:func:`hand_over`); the candidate ticks of an event's window, their joint score over the
finishing activities' sections (:func:`chekhov_run.core.timing.joint_score`), the choice
(:func:`chekhov_run.core.timing.choose_target`), and what a new target changes in the running
activities (their tubes, the setpoints to solve again, the :class:`Retiming` record). Every
function works on the run's :class:`~chekhov_run.dispatch.state.DispatchState`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from chekhov_run.core.timing import (
    JointScore,
    Member,
    NoTarget,
    candidate_ticks,
    choose_target,
    joint_score,
    successor_ticks,
    window_edges,
)
from chekhov_run.dispatch.channels import PlantView
from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.records import Retiming
from chekhov_run.dispatch.state import DispatchPlan, DispatchState, pair

__all__ = ["hand_over", "schedule", "score_ticks"]


def hand_over(
    plan: DispatchPlan,
    config: DispatchConfig,
    state: DispatchState,
    view: PlantView,
    event: str,
    states: dict[str, np.ndarray],
) -> None:
    """At ``event``: stop the activities finishing there, start and initialise the next.

    The plant gets the new activities' gains and which systems are driven; each group of
    new activities sharing a finish event gets its target (:func:`schedule`), latest
    finish first (a fan-out's tube choice may depend on a later event's target).
    """
    for name in plan.finishing[event]:
        r = state.end(name)
        r.end_state = pair(states[r.plan.system])
        if state.driver[r.plan.system] == name:
            state.driver[r.plan.system] = None
    new = plan.starting[event]
    for name in new:
        r = state.begin(name)
        if state.landings is not None:  # its frame's landing has happened: move with it
            r.move_to(state.landings.frame_offset(name))
            r.prepare()  # held from now on (a re-preparation queued may not have run yet)
        r.start_state = pair(states[r.plan.system])
        state.driver[r.plan.system] = name
        view.set_gains(r.plan.system, r.plan.kp, r.plan.kd)
    view.set_activities(
        [s for s, d in state.driver.items() if d is not None], plan.starting_systems[event]
    )
    for name in new:  # what starts when these finish: prepared between the ticks to come
        state.expect(plan.starting[state.activities[name].plan.finish])
    groups = sorted(
        {state.activities[n].plan.finish for n in new},
        key=lambda e: -state.windows.planning_window(plan.index[e])[1],
    )
    for finish in groups:
        joining = [n for n in new if state.activities[n].plan.finish == finish]
        if not schedule(plan, config, state, finish, states, reason="init", cause=joining[0]):
            return
        for name in plan.finishing[finish]:
            r = state.activities[name]
            if name in new:
                r.initial_tube = r.tube
                r.initial_steps = state.target[finish] - r.start_tick
                r.initial_margin = r.sections.margin(
                    r.tube, state.target[finish] - state.tick, states[r.plan.system]
                )
                r.v = math.nan  # monitoring solves the QP this very tick
                r.unreachable = False


def schedule(
    plan: DispatchPlan,
    config: DispatchConfig,
    state: DispatchState,
    finish: str,
    states: dict[str, np.ndarray],
    *,
    reason: str,
    cause: str,
    avoid: int | None = None,
    latest: int | None = None,
) -> bool:
    """Choose the target tick of ``finish`` and each finishing activity's tube.

    Keeps the current target when every member's state lies in a section for it;
    otherwise :func:`chekhov_run.core.timing.choose_target`. Returns False (after
    aborting) when no tick of the window works. ``latest``: no target after this tick
    (an event that must come before a landing re-timed earlier; None: the window's).
    """
    members = [m for m in plan.finishing[finish] if state.activities[m].active]
    now = state.tick
    dt = plan.dt
    tolerance = config.tolerance
    window = state.windows.planning_window(plan.index[finish])
    # The event cannot fire at this tick any more (transitions ran): the earliest
    # target is the next one.
    horizon = min(state.activities[m].plan.n_steps for m in members)
    ticks = candidate_ticks(now, window, horizon, dt)
    if latest is not None:
        ticks = ticks[ticks <= latest]
    if not len(ticks):
        lb, ub = window
        return state.fail(
            finish,
            members,
            states,
            -math.inf,
            f"the window [{lb:g}, {ub:g}] s of {finish} leaves no tick after {state.now:g} s",
        )
    joint = score_ticks(plan, state, members, states, ticks)
    if avoid is not None:
        joint.score[ticks == avoid] = -np.inf
    if np.max(joint.score) < -tolerance:
        # Keeping a successor's finish target is a preference: drop it rather than fail.
        joint = score_ticks(plan, state, members, states, ticks, free=True)
        if avoid is not None:
            joint.score[ticks == avoid] = -np.inf
    old = state.target.get(finish)
    choice = choose_target(
        ticks,
        joint,
        old,
        tolerance,
        dt,
        edges=window_edges(window, dt),
        edge_ticks=config.edge_ticks,
    )
    if isinstance(choice, NoTarget):
        states_of = "the state of" if len(members) == 1 else "the states of"
        return state.fail(
            finish,
            [choice.culprit],
            states,
            choice.margin,
            f"no finish time of {finish} in [{ticks[0] * dt:g}, "
            f"{ticks[-1] * dt:g}] s has cross sections containing {states_of} "
            f"{', '.join(members)} ({choice.detail})",
        )
    tubes = {m: int(joint.tubes[m][choice]) for m in members}
    _retarget(state, finish, int(ticks[choice]), tubes, states, reason=reason, cause=cause)
    return True


def _retarget(
    state: DispatchState,
    finish: str,
    target: int,
    tubes: dict[str, int],
    states: dict[str, np.ndarray],
    *,
    reason: str,
    cause: str,
) -> None:
    """Give ``finish`` its new ``target`` tick and each member its tube; record a change.

    A member whose tube or remaining time changes solves its setpoint again; a changed
    target is a :class:`Retiming`, with the margin of ``cause`` at the old target.
    """
    now, dt = state.tick, state.dt
    for m, tube in tubes.items():
        r = state.activities[m]
        if tube != r.tube:
            r.v = math.nan  # a new tube goal: solve the QP again
            r.unreachable = False
        r.tube = tube
    old = state.target.get(finish)
    state.target[finish] = target
    if old is None or old == target:
        return
    c = state.activities.get(cause)
    # The old target may lie past the cause's sections (a target another group chose):
    # no margin then.
    margin = (
        c.sections.margin(c.tube, max(old - now, 0), states[c.plan.system])
        if c is not None and old - now <= c.plan.n_steps
        else math.nan
    )
    retiming = Retiming(state.now, finish, old * dt, target * dt, cause, reason, margin)
    state.retimings.append(retiming)
    for m in tubes:
        r = state.activities[m]
        r.retimings += 1
        r.v = math.nan  # new remaining time: solve again
        r.unreachable = False


def score_ticks(
    plan: DispatchPlan,
    state: DispatchState,
    members: Sequence[str],
    states: dict[str, np.ndarray],
    ticks: np.ndarray,
    *,
    free: bool = False,
) -> JointScore:
    """Score the candidate ``ticks`` for all ``members`` (:func:`~.timing.joint_score`).

    A successor finish that already has a target (another running activity finishes
    there) keeps it unless ``free``: then it may be re-timed later.
    """
    steps = ticks - state.tick
    scored = []
    longest: dict[str, int] = {}  # per successor finish: the longest duration served
    for m in members:
        r = state.activities[m]
        margins = r.sections.margins(states[r.plan.system], steps)  # (tubes, n)
        scored.append(Member(m, margins, r.fanout))
        if r.fanout is not None:
            sf, j = r.fanout.successor_finish, r.fanout.serve.shape[1] - 1
            longest[sf] = max(longest.get(sf, 0), j)
    successors = {
        sf: successor_ticks(
            ticks,
            j,
            state.windows.planning_window(plan.index[sf]),
            plan.dt,
            None if free else state.target.get(sf),
        )
        for sf, j in longest.items()
    }
    return joint_score(scored, ticks, plan.dt, successors)
