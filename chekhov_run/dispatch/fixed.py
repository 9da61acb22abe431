"""The fixed-schedule executor: every event at a tick chosen before the run, no re-timing.

A baseline for the dispatcher, run by the same loop
(:class:`~chekhov_run.dispatch.dispatcher.Dispatcher` with ``schedule=``). At an event's
tick the activities finishing there stop (their end states are recorded, whatever they
are) and those starting there get their gains. Each running activity's setpoints come from
the setpoint QP (Fig. 9) for its fixed remaining time, solved when the prediction with the
held setpoints leaves its tube goal (the dispatcher's ``on_exit`` rule), on the candidate
tube (serving the successor's fixed duration) whose section holds the state with the
largest margin; stepwise sections steer with the dispatcher's per-tick law. When the QP
has no solution the setpoints are held and the QP is tried again at the next tick; nothing
else happens: no re-timing, no monitoring, no abort. The plant is told which channels are
driven at each event (``set_activities``: the biped's support modes follow) but never
asked whether an activity may finish (a swing foot's touchdown), nor told that an event
fired: the schedule fires anyway. The run stops early when the plant falls, reports a
fault or refuses a command.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from chekhov_run.dispatch.channels import PlantView
from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.records import EventRecord, RunReport
from chekhov_run.dispatch.running import RunningActivity
from chekhov_run.dispatch.state import DispatchPlan, DispatchState, StopWords, pair
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan

__all__ = ["FIXED_WORDS", "FixedExecutor", "FixedSchedule", "fixed_schedule"]

#: How a fixed-schedule run that the plant ends is reported.
FIXED_WORDS = StopWords(
    refused="the plant refused a command at {now:g} s: {detail}",
    fell="the plant fell at {plant_time:g} s",
    faulted="the plant reports a fault at {plant_time:g} s: {detail}",
)


@dataclass(frozen=True)
class FixedSchedule:
    """Event times and fan-out tubes fixed before a run.

    Attributes:
        ticks: the tick of each event (time / Δ).
        tubes: per activity, the tube of the reference run at its finish.
        initial_tubes: per activity, the tube the reference run started it in (stepwise
            sections steer in it while it holds the state, as the dispatcher does).
    """

    ticks: Mapping[str, int]
    tubes: Mapping[str, int]
    initial_tubes: Mapping[str, int] = field(default_factory=dict)


def fixed_schedule(qcp: QualitativeControlPlan, report: RunReport) -> FixedSchedule:
    """Return the schedule of a (successful, undisturbed) dispatcher run.

    Raises:
        ValueError: the run did not fire every event.
    """
    if not report.succeeded:
        raise ValueError(
            f"the reference run of {qcp.plan_name!r} aborted: "
            f"{report.abort.message if report.abort else '?'}"
        )
    dt = qcp.control_period
    return FixedSchedule(
        ticks={e.name: int(round(e.time / dt)) for e in report.events},
        tubes={a.name: a.tube for a in report.activities},
        initial_tubes={a.name: a.initial_tube for a in report.activities},
    )


class FixedExecutor:
    """Fire every event at its fixed tick; steer each activity to its fixed finish.

    Args:
        schedule: the event ticks and tubes.
        plan: the plan's tables.
        config: the setpoint options (``solver``, ``aim_margin``, ``tolerance``,
            ``keep_margin``), as the dispatcher's.
        state: the run's state (updated in place; ``target`` holds the fixed finish ticks).
        view: the plant, by plan system.

    Attributes:
        end_states: per finished activity, (finish time [s], (y [m], y' [m/s])).
        infeasible: ticks at which an activity's setpoint had no solution (stepwise: its
            state outside every candidate's section), summed over activities.
    """

    stop_words = FIXED_WORDS

    def __init__(
        self,
        schedule: FixedSchedule,
        plan: DispatchPlan,
        config: DispatchConfig,
        state: DispatchState,
        view: PlantView,
    ) -> None:
        self.schedule = schedule
        self.plan = plan
        self.config = config
        self.state = state
        self.view = view
        self.by_tick: dict[int, list[str]] = {}
        for name in plan.qcp.events:  # plan order at equal ticks
            self.by_tick.setdefault(schedule.ticks[name], []).append(name)
        self.last = max(schedule.ticks.values())
        self.max_time = self.last * plan.dt + 1.0  # [s] the loop never stops it before
        self.candidates: dict[str, list[int]] = {}  # per started activity
        self.running: dict[str, RunningActivity] = {}  # started, not finished: start order
        self.end_states: dict[str, tuple[float, tuple[float, float]]] = {}
        self.infeasible = 0

    def tick(self, states: dict[str, np.ndarray]) -> None:
        """One tick: the events of this tick, then every running activity's setpoints."""
        state = self.state
        for event in self.by_tick.get(state.tick, []):
            self._fire(event, states)
        if state.tick == self.last:
            state.status = "succeeded"
            return
        for name, r in self.running.items():
            left = state.target[r.plan.finish] - state.tick
            if not 0 < left <= r.plan.n_steps:
                continue  # outside its sections: nothing the QP could aim for
            x = states[r.plan.system]
            if r.stepwise:
                if not self._steer(name, r, x, left):
                    self.infeasible += 1
                continue
            need = not math.isfinite(r.v)
            if not need:
                predicted = r.phi[left] @ x + r.gamma[left] * r.v
                need = r.goal_margin(predicted) < -self.config.tolerance
            if need and not self._solve(name, r, x, left):
                self.infeasible += 1

    def _fire(self, event: str, states: dict[str, np.ndarray]) -> None:
        """At ``event``'s tick: stop what finishes there, start what starts there."""
        plan, state = self.plan, self.state
        now = state.now
        static = plan.static_window[event]
        state.fired.append(EventRecord(event, now, static, static))
        for name in [n for n, r in self.running.items() if r.plan.finish == event]:
            r = state.end(self.running.pop(name).plan.name)
            r.end_state = pair(states[r.plan.system])
            self.end_states[name] = (now, r.end_state)
            if state.driver[r.plan.system] == name:
                state.driver[r.plan.system] = None
        for name in plan.starting[event]:
            r = state.activities[name]
            a = r.plan
            candidates = self.candidates[name] = _candidates(plan.qcp, a, self.schedule)
            initial = self.schedule.initial_tubes.get(name)
            # Stepwise: steer first in the tube the reference run steered in (its goal led
            # to the reference's end), then in a candidate when the state leaves its section.
            r.tube = initial if r.stepwise and initial is not None else candidates[0]
            state.begin(name)
            self.running[name] = r
            r.start_state = pair(states[a.system])
            r.initial_tube = r.tube
            state.target[a.finish] = self.schedule.ticks[a.finish]
            r.initial_steps = state.target[a.finish] - state.tick
            state.driver[a.system] = name
            self.view.set_gains(a.system, a.kp, a.kd)
        self.view.set_activities(
            [s for s, d in state.driver.items() if d is not None],
            plan.starting_systems[event],
        )

    def _solve(self, name: str, r: RunningActivity, x: np.ndarray, left: int) -> bool:
        """Pick the best candidate tube for ``x`` at ``left`` steps, solve its QP, set it."""
        candidates = self.candidates[name]
        if len(candidates) > 1:
            margins = [r.sections.margin(t, left, x) for t in candidates]
            r.tube = candidates[int(np.argmax(margins))]
        if r.geometry.empty[r.tube]:
            return False  # a degenerate goal: nothing to aim for
        r.qp_solves += 1
        choice = r.paper_setpoint(r.tube, x, left, self.plan.dt, self.config)
        if choice is None:
            r.v = math.nan  # try again next tick
            return False
        r.v, u = choice
        self._apply(r, r.v, u)
        return True

    def _steer(self, name: str, r: RunningActivity, x: np.ndarray, left: int) -> bool:
        """Stepwise sections: the dispatcher's per-tick law for the fixed remaining time.

        The tube in force while its section holds ``x`` (the reference run's, at first, as
        the dispatcher keeps its tube), else the candidate tube whose section holds ``x``
        deepest; then :meth:`RunningActivity.steer`. Returns False when ``x`` is outside
        every candidate's section (the law then takes the least bad input).
        """
        tolerance = self.config.tolerance
        candidates = self.candidates[name]
        inside = r.sections.margin(r.tube, left, x) >= -tolerance
        if not inside and len(candidates) > 1:
            margins = [r.sections.margin(t, left, x) for t in candidates]
            r.tube, r.v, r.unreachable = candidates[int(np.argmax(margins))], math.nan, False
            inside = max(margins) >= -tolerance
        choice = r.steer(x, left, self.plan.dt, self.config, self.state.qp_times)
        if choice is not None:
            self._apply(r, *choice)
        return inside

    def _apply(self, r: RunningActivity, v: float, u: tuple[float, float]) -> None:
        """Send the setpoints ``u = (y_set, yd_set)`` of input ``v`` to the plant."""
        r.v_applied = v
        self.state.setpoints[r.plan.system] = u
        self.view.set_setpoints(r.plan.system, u[0], u[1])


def _candidates(qcp: QualitativeControlPlan, a: ActivityPlan, schedule: FixedSchedule) -> list[int]:
    """Tubes of ``a`` that serve its successor's fixed duration and tube."""
    own = schedule.tubes.get(a.name, 0)
    if a.n_tubes == 1 or a.successor is None or not a.serves.size:
        return [own]
    successor = qcp.activities[a.successor]
    j = schedule.ticks[successor.finish] - schedule.ticks[a.finish]
    rows = a.serves[(a.serves[:, 2] == j) & (a.serves[:, 1] == schedule.tubes[a.successor])]
    tubes = sorted(set(rows[:, 0].tolist()))
    # The reference tube serves these by construction; keep it first (ties go to it).
    return [own] + [t for t in tubes if t != own]
