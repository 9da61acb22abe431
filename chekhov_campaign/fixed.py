"""The fixed-schedule executor: every event at a time chosen before the run, no re-timing."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from chekhov_campaign.judge import TOLERANCE, Outcome
from chekhov_run.core.geometry import margin
from chekhov_run.dispatch.config import PRESETS, DispatchConfig
from chekhov_run.dispatch.disturbances import StateJump, jump_schedule
from chekhov_run.dispatch.records import RunReport
from chekhov_run.dispatch.running import RunningActivity
from chekhov_run.exceptions import PlantError
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan
from chekhov_run.plants.base import Plant
from chekhov_run.plants.ideal import IdealPlant

__all__ = ["FixedSchedule", "execute_fixed_schedule", "fixed_schedule", "run_fixed_schedule"]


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


class _Fixed:
    """Bookkeeping of one activity under the fixed executor."""

    def __init__(
        self, a: ActivityPlan, finish: int, candidates: list[int], initial: int | None = None
    ) -> None:
        self.plan = a
        self.finish = finish  # its finish tick
        self.candidates = candidates  # tubes serving the fixed successor duration
        self.running = RunningActivity(a)  # its geometry, and the per-tick law
        self.phi, self.gamma = self.running.phi, self.running.gamma
        self.tube = candidates[0]
        # Stepwise: steer first in the tube the reference run steered in (its goal led to
        # the reference's end), then in a candidate when the state leaves its section.
        self.running.tube = candidates[0] if initial is None else initial
        self.v = math.nan  # kp·y_set + kd·yd_set in force; NaN: solve at the next tick

    def goal(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the H-form of the goal of the tube in force (one −inf row: degenerate)."""
        return self.running.goals[self.tube]


class _Disturber:
    """The fixed executor's side of :func:`~chekhov_run.dispatch.disturbances.jump_schedule`."""

    def __init__(self, plant: Plant) -> None:
        self.plant = plant
        self.now = 0.0  # [s]

    def disturb(self, system: str, dy: float = 0.0, dyd: float = 0.0) -> None:
        """Jump a system's state now."""
        self.plant.jump(system, dy, dyd)


class _Channels:
    """A plant seen in plan coordinates: plan value = plant value − ``origin[system]``."""

    def __init__(self, plant: Plant, origin: Mapping[str, float]) -> None:
        self.plant = plant
        self.origin = {s: float(v) for s, v in origin.items()}

    def state(self, system: str) -> tuple[float, float]:
        """Return ``(y [m], y' [m/s])`` of a system in plan coordinates."""
        s = self.plant.state(system)
        return s.y - self.origin.get(system, 0.0), s.yd

    def set_setpoints(self, system: str, y_set: float, yd_set: float) -> None:
        """Send plan-coordinate setpoints to the plant."""
        self.plant.set_setpoints(system, y_set + self.origin.get(system, 0.0), yd_set)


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


def run_fixed_schedule(
    qcp: QualitativeControlPlan,
    start: Mapping[str, tuple[float, float]],
    schedule: FixedSchedule,
    jumps: Sequence[StateJump] = (),
    *,
    config: DispatchConfig = PRESETS["greedy"],
) -> Outcome:
    """Execute a plan on the ideal plant with every event at its fixed tick.

    See :func:`execute_fixed_schedule`, which this runs on ``IdealPlant(start)``.

    Args:
        qcp: the plan.
        start: the ideal plant's start state per system, ``(y [m], y' [m/s])``.
        schedule: the event ticks and tubes.
        jumps: disturbances, applied at the first tick at or after their time.
        config: the setpoint options (``solver``, ``aim_margin``), as the dispatcher's.

    Returns:
        The outcome (never aborted).
    """
    return execute_fixed_schedule(qcp, IdealPlant(start), schedule, jumps, config=config)


def execute_fixed_schedule(
    qcp: QualitativeControlPlan,
    plant: Plant,
    schedule: FixedSchedule,
    jumps: Sequence[StateJump] = (),
    *,
    config: DispatchConfig = PRESETS["greedy"],
    origin: Mapping[str, float] | None = None,
) -> Outcome:
    """Execute a plan on any plant with every event at its fixed tick.

    At an event's tick the activities finishing there stop (their end states are
    recorded, whatever they are) and those starting there get their gains. Each running
    activity's setpoints come from the setpoint QP (Fig. 9) for its fixed remaining time,
    solved when the prediction with the held setpoints leaves its tube goal (the
    dispatcher's ``on_exit`` rule), on the candidate tube (serving the successor's fixed
    duration) whose section holds the state with the largest margin. When the QP has no
    solution the setpoints are held and the QP is tried again at the next tick; nothing
    else happens: no re-timing, no abort. The plant is told which channels are driven at
    each event (``set_activities``: the biped's support modes follow) but never asked
    whether an activity may finish (a swing foot's touchdown): the schedule fires anyway.
    The run stops early when the plant falls, reports a fault or refuses a command; the
    events not fired then are missing from the outcome.

    Args:
        qcp: the plan.
        plant: the plant, at its start state.
        schedule: the event ticks and tubes.
        jumps: state jumps (:meth:`~chekhov_run.plants.base.Plant.jump`), applied at the
            first tick at or after their time; pushes are the plant's own business.
        config: the setpoint options (``solver``, ``aim_margin``), as the dispatcher's.
        origin: plant position of each system's plan origin [m] (default 0), as the
            dispatcher's.

    Returns:
        The outcome (never aborted; ``abort_message`` says why a run stopped early).
    """
    channels = _Channels(plant, origin or {})
    dt = qcp.control_period
    disturber = _Disturber(plant)
    apply_jumps = jump_schedule(jumps)
    by_tick: dict[int, list[str]] = {}
    for name in qcp.events:  # plan order at equal ticks
        by_tick.setdefault(schedule.ticks[name], []).append(name)
    running: dict[str, _Fixed] = {}
    stopped = ""  # why the run ended before its last event ("" when it did not)
    event_times: dict[str, float] = {}
    end_states: dict[str, tuple[float, tuple[float, float]]] = {}
    infeasible = 0
    last = max(schedule.ticks.values())
    for tick in range(last + 1):
        now = round(tick * dt, 9)
        disturber.now = now
        apply_jumps(disturber)
        for event in by_tick.get(tick, []):
            event_times[event] = now
            for name in [n for n, r in running.items() if r.plan.finish == event]:
                end_states[name] = (now, channels.state(running.pop(name).plan.system))
            started = []
            for name, a in qcp.activities.items():
                if a.start == event:
                    running[name] = _Fixed(
                        a,
                        schedule.ticks[a.finish],
                        _candidates(qcp, a, schedule),
                        schedule.initial_tubes.get(name),
                    )
                    plant.set_gains(a.system, a.kp, a.kd)
                    started.append(a.system)
            try:
                plant.set_activities([r.plan.system for r in running.values()], started)
            except PlantError as exc:
                stopped = f"the plant refused a command at {now:g} s: {exc}"
                break
        if stopped or tick == last:
            break
        for r in running.values():
            a = r.plan
            x = np.array(channels.state(a.system))
            left = r.finish - tick
            if not 0 < left <= a.n_steps:
                continue  # outside its sections: nothing the QP could aim for
            if r.running.stepwise:
                if not _steer_fixed(r, x, left, dt, channels, config):
                    infeasible += 1
                continue
            need = not math.isfinite(r.v)
            if not need:
                predicted = r.phi[left] @ x + r.gamma[left] * r.v
                need = margin(*r.goal(), predicted) < -TOLERANCE
            if need and not _solve_fixed(r, x, left, dt, channels, config):
                infeasible += 1
        plant.advance(dt)
        if plant.fallen:
            stopped = f"the plant fell at {plant.time:g} s"
        elif plant.fault:
            stopped = f"the plant reports a fault at {plant.time:g} s: {plant.fault}"
        if stopped:
            break
    return Outcome(
        executor="fixed",
        aborted=False,
        abort_time=math.inf,
        abort_message=stopped,
        event_times=event_times,
        end_states=end_states,
        infeasible_ticks=infeasible,
    )


def _solve_fixed(
    r: _Fixed, x: np.ndarray, left: int, dt: float, plant: _Channels, config: DispatchConfig
) -> bool:
    """Pick the best candidate tube for ``x`` at ``left`` steps, solve its QP, set it."""
    a = r.plan
    run = r.running
    if len(r.candidates) > 1:
        margins = [run.sections.margin(t, left, x) for t in r.candidates]
        r.tube = r.candidates[int(np.argmax(margins))]
    if run.geometry.empty[r.tube]:
        return False  # a degenerate goal: nothing to aim for
    choice = run.paper_setpoint(r.tube, x, left, dt, config)
    if choice is None:
        r.v = math.nan  # try again next tick
        return False
    r.v, (y_set, yd_set) = choice
    plant.set_setpoints(a.system, y_set, yd_set)
    return True


def _steer_fixed(
    r: _Fixed, x: np.ndarray, left: int, dt: float, plant: _Channels, config: DispatchConfig
) -> bool:
    """Stepwise sections: the dispatcher's per-tick law for the fixed remaining time.

    The tube in force while its section holds ``x`` (the reference run's, at first, as
    the dispatcher keeps its tube), else the candidate tube whose section holds ``x``
    deepest; then :meth:`~chekhov_run.dispatch.running.RunningActivity.steer`. Returns False when
    ``x`` is outside every candidate's section (the law then takes the least bad input).
    """
    run = r.running
    inside = run.sections.margin(run.tube, left, x) >= -TOLERANCE
    if not inside and len(r.candidates) > 1:
        margins = [run.sections.margin(t, left, x) for t in r.candidates]
        best = r.candidates[int(np.argmax(margins))]
        run.tube, run.v, run.unreachable = best, math.nan, False
        inside = max(margins) >= -TOLERANCE
    choice = run.steer(x, left, dt, config, [])
    if choice is not None:
        v, (y_set, yd_set) = choice
        run.v_applied = v
        plant.set_setpoints(r.plan.system, y_set, yd_set)
    return inside
