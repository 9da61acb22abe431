"""The dispatcher's intake of the world's events: observations in, targets chosen again.

At each tick, the plant's contingent events and predictions since the last tick go into
the run's :class:`~chekhov_run.dispatch.contingency.ContingentWindows` (the reaction slack
of :mod:`chekhov_run.dispatch.contingency`: the dispatcher acts at the tick after an
observation); an observed event hands its successors over
(:func:`~chekhov_run.dispatch.targets.hand_over`), and a target an observation put outside
its event's window is chosen again (:func:`~chekhov_run.dispatch.targets.schedule`).
"""

from __future__ import annotations

import math

import numpy as np

from chekhov_run.dispatch.channels import PlantView
from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.records import EventRecord
from chekhov_run.dispatch.state import DispatchPlan, DispatchState
from chekhov_run.dispatch.targets import hand_over, schedule

__all__ = ["retarget", "take_in"]


def take_in(
    plan: DispatchPlan,
    config: DispatchConfig,
    state: DispatchState,
    view: PlantView,
    states: dict[str, np.ndarray],
) -> None:
    """Take in the plant's contingent events and predictions since the last tick.

    Predictions first (those due count now), then the events, in the plant's order;
    then the events and predictions overdue. An observation the plan cannot meet
    aborts; one that moves a window past an activity's target re-times it.
    """
    c = state.contingency
    assert c is not None
    new, state.seen = state.observed[state.seen :], len(state.observed)
    t0 = state.plant_t0
    for ob in new:
        if ob.kind == "prediction":
            c.predict(ob.subject, ob.time - t0, ob.predicted - t0, ob.accuracy)
    counted = len(c.predictions)
    if (message := c.update(state.now)) is not None:
        state.stop("", "", None, math.nan, message)
        return
    moved = len(c.predictions) > counted
    for ob in new:
        i = plan.index.get(ob.subject, -1)
        if ob.kind != "contingent" or not c.is_contingent(i) or c.is_executed(i):
            continue
        window = c.window(i)
        if (message := c.observe(ob.subject, ob.time - t0, state.now)) is not None:
            state.stop("", ob.subject, None, math.nan, message)
            return
        at = c.executed_time(i)
        assert at is not None
        state.fired.append(
            EventRecord(ob.subject, at, window, plan.static_window[ob.subject], contingent=True)
        )
        if plan.starting[ob.subject]:
            hand_over(plan, config, state, view, ob.subject, states)
            if not state.running:
                return
        moved = True
    if (message := c.overdue(state.now)) is not None:
        state.stop("", "", None, math.nan, message)
        return
    if moved:
        retarget(plan, config, state, states)


def retarget(
    plan: DispatchPlan,
    config: DispatchConfig,
    state: DispatchState,
    states: dict[str, np.ndarray],
) -> None:
    """Choose again the targets an observation has put outside their event's window."""
    for finish, target in list(state.target.items()):
        lb, ub = state.windows.planning_window(plan.index[finish])
        at = target * plan.dt
        if lb - 1e-9 <= at <= ub + 1e-9:
            continue
        members = [m for m in plan.finishing[finish] if state.activities[m].active]
        if members and not schedule(
            plan, config, state, finish, states, reason="contingent", cause=members[0]
        ):
            return
