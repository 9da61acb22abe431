"""Target times of an event's finishing activities: chosen at initialisation, re-timed.

The dispatcher's step 2 and the re-timing of step 3 (:mod:`chekhov_run.dispatch.dispatcher`): the
candidate ticks of an event's window, their joint score over the finishing activities'
sections (:func:`chekhov_run.core.timing.joint_score`), the choice
(:func:`chekhov_run.core.timing.choose_target`), and what a new target changes in the running
activities (their tubes, the setpoints to solve again, the :class:`Retiming` record).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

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
from chekhov_run.dispatch.records import Retiming

if TYPE_CHECKING:
    from chekhov_run.dispatch.dispatcher import Dispatcher

__all__ = ["schedule", "score_ticks"]


def schedule(
    d: Dispatcher,
    finish: str,
    states: dict[str, np.ndarray],
    *,
    reason: str,
    cause: str,
    avoid: int | None = None,
) -> bool:
    """Choose the target tick of ``finish`` and each finishing activity's tube.

    Keeps the current target when every member's state lies in a section for it;
    otherwise :func:`chekhov_run.core.timing.choose_target`. Returns False (after
    aborting) when no tick of the window works.
    """
    members = [m for m in d.finishing[finish] if d._act[m].active]
    now = d.tick
    tolerance = d.config.tolerance
    window = d._window(finish)
    # The event cannot fire at this tick any more (transitions ran): the earliest
    # target is the next one.
    horizon = min(d._act[m].plan.n_steps for m in members)
    ticks = candidate_ticks(now, window, horizon, d.dt)
    if not len(ticks):
        lb, ub = window
        return d._fail(
            finish,
            members,
            states,
            -math.inf,
            f"the window [{lb:g}, {ub:g}] s of {finish} leaves no tick after {d.now:g} s",
        )
    joint = score_ticks(d, members, states, ticks)
    if avoid is not None:
        joint.score[ticks == avoid] = -np.inf
    if np.max(joint.score) < -tolerance:
        # Keeping a successor's finish target is a preference: drop it rather than fail.
        joint = score_ticks(d, members, states, ticks, free=True)
        if avoid is not None:
            joint.score[ticks == avoid] = -np.inf
    old = d.target.get(finish)
    choice = choose_target(
        ticks,
        joint,
        old,
        tolerance,
        d.dt,
        edges=window_edges(window, d.dt),
        edge_ticks=d.config.edge_ticks,
    )
    if isinstance(choice, NoTarget):
        states_of = "the state of" if len(members) == 1 else "the states of"
        return d._fail(
            finish,
            [choice.culprit],
            states,
            choice.margin,
            f"no finish time of {finish} in [{ticks[0] * d.dt:g}, "
            f"{ticks[-1] * d.dt:g}] s has cross sections containing {states_of} "
            f"{', '.join(members)} ({choice.detail})",
        )
    target = int(ticks[choice])
    for m in members:
        r = d._act[m]
        tube = int(joint.tubes[m][choice])
        if tube != r.tube:
            r.v = math.nan  # a new tube goal: solve the QP again
            r.unreachable = False
        r.tube = tube
    d.target[finish] = target
    if old is not None and old != target:
        c = d._act.get(cause)
        # The old target may lie past the cause's sections (a target another group
        # chose): no margin then.
        margin = (
            c.sections.margin(c.tube, max(old - now, 0), states[c.plan.system])
            if c is not None and old - now <= c.plan.n_steps
            else math.nan
        )
        d.retimings.append(
            Retiming(d.now, finish, old * d.dt, target * d.dt, cause, reason, margin)
        )
        for m in members:
            d._act[m].retimings += 1
            d._act[m].v = math.nan  # new remaining time: solve again
            d._act[m].unreachable = False
    return True


def score_ticks(
    d: Dispatcher,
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
    steps = ticks - d.tick
    scored = []
    longest: dict[str, int] = {}  # per successor finish: the longest duration served
    for m in members:
        r = d._act[m]
        margins = r.sections.margins(states[r.plan.system], steps)  # (tubes, n)
        scored.append(Member(m, margins, r.fanout))
        if r.fanout is not None:
            sf, j = r.fanout.successor_finish, r.fanout.serve.shape[1] - 1
            longest[sf] = max(longest.get(sf, 0), j)
    successors = {
        sf: successor_ticks(
            ticks,
            j,
            d._window(sf),
            d.dt,
            None if free else d.target.get(sf),
        )
        for sf, j in longest.items()
    }
    return joint_score(scored, ticks, d.dt, successors)
