"""Seeded robustness campaigns: the dispatcher against baselines under random state jumps.

A campaign (``docs/robustness.md``) runs ``runs`` seeded *trials* of one plan on the ideal
plant. Trial ``i`` draws, from ``SeedSequence([seed, i])``: a start state inside the init
regions (:func:`~chekhov_run.dispatcher.initial_states`), a CM system (``cm_*``), a sign
and a jump time uniform over the undisturbed greedy run of the dispatcher (the shortest
run of the executors, so that every one of them still runs when the jump hits). Each
magnitude bin applies one state jump of that magnitude (velocity [m/s] or position [m])
with the trial's system, sign and time, so the bins differ only in the magnitude (a
paired design). Every executor meets exactly the same disturbances:

- ``retiming``: our dispatcher (re-timing on, greedy firing, ``on_exit`` QP).
- ``retiming_target``: the same, firing each event not before its target
  (``early_margin=inf``, ``qcp-run run --fire target``): the handover rule of the fixed
  schedule, so that the comparison with it isolates the temporal flexibility.
- ``no_retiming``: the paper's dispatcher (``retime=False``): aborts when a state leaves
  its tube.
- ``fixed``: a fixed-schedule executor (:func:`run_fixed_schedule`): each event at the
  time the dispatcher fired it in the trial's *undisturbed* run with ``early_margin=inf``
  (at its initialisation target, the largest-margin time), each fan-out on the tube that
  run ended in; setpoints from the tube's QP for the fixed remaining time; no re-timing,
  no monitoring, no abort.

Every run is judged by one checker (:func:`judge`) from what happened, not from what the
executor says: each fired event against the plan's temporal network (the distance
matrix) and each finished activity's end state against its goal region. A run is a
``success`` (all events fired, nothing violated), a ``clean abort`` (aborted, nothing
violated before the abort) or a ``silent failure`` (a goal or window violated before any
abort was raised, or without one).

Pure numpy plus the dispatcher: no MuJoCo, no ``chekhov_compile``, no pydantic.
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from chekhov_run.artifact import ActivityPlan, QualitativeControlPlan
from chekhov_run.dispatcher import (
    Dispatcher,
    RunReport,
    StateJump,
    initial_states,
    jump_schedule,
)
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.setpoint import DEFAULT_SOLVER, choose_setpoint, polygon_halfplanes
from chekhov_run.siso import transition

__all__ = [
    "EXECUTORS",
    "OUTCOMES",
    "Kind",
    "CampaignResult",
    "FixedSchedule",
    "Outcome",
    "Rates",
    "RunResult",
    "Trial",
    "fixed_schedule",
    "judge",
    "outcome_of_report",
    "run_campaign",
    "run_event_jumps",
    "run_executor",
    "run_fixed_schedule",
    "trials",
]

Executor = Literal["retiming", "retiming_target", "no_retiming", "fixed"]
Kind = Literal["velocity", "position"]
EXECUTORS: tuple[Executor, ...] = ("retiming", "retiming_target", "no_retiming", "fixed")
OUTCOMES = ("success", "clean abort", "silent failure")
TOLERANCE = 1e-7  # [m], [m/s] slack of goal containment: float rounding, as the dispatcher's
TIME_TOLERANCE = 1e-6  # [s] slack of window checks (event times are multiples of Δ)
AIM_MARGIN = 1e-6  # [m] the fixed executor's QP aims this far inside the goal (the dispatcher's)


# -- the disturbances ---------------------------------------------------------------------


@dataclass(frozen=True)
class Trial:
    """One seeded draw: the start state and where and when the jump hits.

    Attributes:
        index: the trial's number in its campaign.
        start_seed: seed of the start state (``initial_states(qcp, start_seed)``).
        system: the CM system jumped.
        time: when [s] (applied at the first tick at or after it).
        sign: +1 or −1, the jump's direction.
    """

    index: int
    start_seed: int
    system: str
    time: float
    sign: float

    def jump(self, magnitude: float, kind: Kind) -> StateJump:
        """Return this trial's jump of ``magnitude`` ([m/s] velocity or [m] position)."""
        size = self.sign * float(magnitude)
        if kind == "velocity":
            return StateJump(self.system, self.time, 0.0, size)
        return StateJump(self.system, self.time, size, 0.0)


def trials(qcp: QualitativeControlPlan, runs: int, seed: int) -> list[Trial]:
    """Draw the campaign's trials (without their jump times, see :func:`_timed`).

    The jump time is drawn as a fraction here and scaled by the trial's undisturbed run
    length in :func:`_timed`, so a jump always lands while the plan runs.

    Args:
        qcp: the plan; its ``cm_*`` systems are the ones jumped.
        runs: number of trials.
        seed: the campaign seed.

    Returns:
        The trials, ``time`` holding the fraction in [0, 1) of the run.

    Raises:
        ValueError: the plan has no ``cm_*`` system.
    """
    systems = sorted({a.system for a in qcp.activities.values() if a.system.startswith("cm_")})
    if not systems:
        raise ValueError(f"plan {qcp.plan_name!r} has no cm_* system to disturb")
    out = []
    for i in range(runs):
        rng = np.random.default_rng(np.random.SeedSequence([seed, i]))
        start_seed = int(rng.integers(2**31))
        system = systems[int(rng.integers(len(systems)))]
        fraction = float(rng.uniform(0.0, 1.0))
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        out.append(Trial(i, start_seed, system, fraction, sign))
    return out


# -- outcomes and the checker -------------------------------------------------------------


@dataclass(frozen=True)
class Outcome:
    """What an executor did, in the terms the checker needs.

    Attributes:
        executor: which executor ran.
        aborted: it raised an abort.
        abort_time: when [s] (inf when it did not).
        abort_message: its one-line reason ("" when it did not).
        event_times: when each fired event fired [s].
        end_states: per finished activity, (finish time [s], (y [m], y' [m/s])).
        retimings: re-timings of the run (0 for the fixed executor).
        infeasible_ticks: ticks at which the fixed executor's QP had no solution (its only
            sign of trouble; it does not act on it). 0 for the dispatchers.
    """

    executor: str
    aborted: bool
    abort_time: float
    abort_message: str
    event_times: Mapping[str, float]
    end_states: Mapping[str, tuple[float, tuple[float, float]]]
    retimings: int = 0
    infeasible_ticks: int = 0


def outcome_of_report(executor: str, report: RunReport) -> Outcome:
    """Return the :class:`Outcome` of a dispatcher run."""
    aborted = report.status != "succeeded"
    return Outcome(
        executor=executor,
        aborted=aborted,
        abort_time=report.abort.time if report.abort is not None else math.inf,
        abort_message=report.abort.message if report.abort is not None else "",
        event_times={e.name: e.time for e in report.events},
        end_states={
            a.name: (a.finish_time, a.end_state)
            for a in report.activities
            if math.isfinite(a.finish_time)
        },
        retimings=len(report.retimings),
    )


def _halfplanes(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Return (N, h) of a CCW polygon {x : N x ≤ h}, or None if it is degenerate."""
    if len(poly) >= 2:
        # Zero-length edges have no normal; drop them (as the dispatcher does).
        keep = np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1) > 1e-12
        poly = poly[keep]
    if len(poly) < 3:
        return None
    normals, offsets, _ = polygon_halfplanes(poly)
    return normals, offsets


def _margin(poly: np.ndarray, x: np.ndarray) -> float:
    """Return ``min_i (h_i − N_i x)`` of ``x`` in a polygon [m] (−inf when degenerate)."""
    h = _halfplanes(poly)
    if h is None:
        return -math.inf
    return float(np.min(h[1] - h[0] @ x))


def judge(qcp: QualitativeControlPlan, outcome: Outcome) -> tuple[str, str]:
    """Classify a run: ``success``, ``clean abort`` or ``silent failure``.

    Violations: a pair of fired events breaking the temporal network
    (``t_j − t_i > distance[i, j]``, which covers every window relative to the start),
    and a finished activity whose end state lies outside its goal region. A violation at
    or before the abort time (or with no abort) is a silent failure: the executor let the
    plan break without saying so first.

    Args:
        qcp: the plan.
        outcome: the run.

    Returns:
        The class and a one-line reason (the first violation, or the abort's message).
    """
    violations: list[tuple[float, str]] = []
    times = outcome.event_times
    for a_name, ta in times.items():
        i = qcp.event_index(a_name)
        for b_name, tb in times.items():
            j = qcp.event_index(b_name)
            bound = float(qcp.distance[i, j])
            if i != j and tb - ta > bound + TIME_TOLERANCE:
                violations.append(
                    (
                        max(ta, tb),
                        f"{b_name} at {tb:g} s is {tb - ta - bound:.3g} s late relative to "
                        f"{a_name} (bound {bound:g} s)",
                    )
                )
    for name, (t, state) in outcome.end_states.items():
        margin = _margin(qcp.activities[name].goal, np.asarray(state, dtype=float))
        if margin < -TOLERANCE:
            violations.append(
                (t, f"{name} ended at {t:g} s {-margin * 1e3:.3g} mm outside its goal")
            )
    violations.sort(key=lambda v: v[0])
    if violations and violations[0][0] <= outcome.abort_time + TIME_TOLERANCE:
        return "silent failure", violations[0][1]
    if outcome.aborted:
        return "clean abort", outcome.abort_message
    missing = [e for e in qcp.events if e not in times]
    if missing:
        # Not aborted yet unfinished: nothing the executors here do, but say it.
        return "silent failure", f"events never fired: {', '.join(missing)}"
    return "success", ""


# -- the fixed-schedule executor ----------------------------------------------------------


@dataclass(frozen=True)
class FixedSchedule:
    """Event times and fan-out tubes fixed before a run.

    Attributes:
        ticks: the tick of each event (time / Δ).
        tubes: per activity, the tube of the reference run at its finish.
    """

    ticks: Mapping[str, int]
    tubes: Mapping[str, int]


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
    )


class _Fixed:
    """Bookkeeping of one activity under the fixed executor."""

    def __init__(self, a: ActivityPlan, finish: int, candidates: list[int]) -> None:
        self.plan = a
        self.finish = finish  # its finish tick
        self.candidates = candidates  # tubes serving the fixed successor duration
        self.phi, self.gamma = transition(a.kp, a.kd, a.durations)
        self.tube = candidates[0]
        self.v = math.nan  # kp·y_set + kd·yd_set in force; NaN: solve at the next tick

    def goal(self) -> tuple[np.ndarray, np.ndarray] | None:
        return _halfplanes(self.plan.tube_goals[self.tube])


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
    solver: str = DEFAULT_SOLVER,
) -> Outcome:
    """Execute a plan on the ideal plant with every event at its fixed tick.

    At an event's tick the activities finishing there stop (their end states are
    recorded, whatever they are) and those starting there get their gains. Each running
    activity's setpoints come from the setpoint QP (Fig. 9) for its fixed remaining time,
    solved when the prediction with the held setpoints leaves its tube goal (the
    dispatcher's ``on_exit`` rule), on the candidate tube (serving the successor's fixed
    duration) whose section holds the state with the largest margin. When the QP has no
    solution the setpoints are held and the QP is tried again at the next tick; nothing
    else happens: no re-timing, no abort.

    Args:
        qcp: the plan.
        start: the ideal plant's start state per system, ``(y [m], y' [m/s])``.
        schedule: the event ticks and tubes.
        jumps: disturbances, applied at the first tick at or after their time.
        solver: qpsolvers backend.

    Returns:
        The outcome (never aborted).
    """
    plant = IdealPlant(start)
    dt = qcp.control_period
    pending = sorted(jumps, key=lambda j: j.time)
    by_tick: dict[int, list[str]] = {}
    for name in qcp.events:  # plan order at equal ticks
        by_tick.setdefault(schedule.ticks[name], []).append(name)
    running: dict[str, _Fixed] = {}
    event_times: dict[str, float] = {}
    end_states: dict[str, tuple[float, tuple[float, float]]] = {}
    infeasible = 0
    last = max(schedule.ticks.values())
    for tick in range(last + 1):
        now = round(tick * dt, 9)
        while pending and pending[0].time <= now + 1e-9:
            j = pending.pop(0)
            plant.jump(j.system, j.dy, j.dyd)
        for event in by_tick.get(tick, []):
            event_times[event] = now
            for name in [n for n, r in running.items() if r.plan.finish == event]:
                s = plant.state(running.pop(name).plan.system)
                end_states[name] = (now, (s.y, s.yd))
            for name, a in qcp.activities.items():
                if a.start == event:
                    running[name] = _Fixed(
                        a, schedule.ticks[a.finish], _candidates(qcp, a, schedule)
                    )
                    plant.set_gains(a.system, a.kp, a.kd)
        if tick == last:
            break
        for r in running.values():
            a = r.plan
            s = plant.state(a.system)
            x = np.array([s.y, s.yd])
            left = r.finish - tick
            if not 0 < left <= a.n_steps:
                continue  # outside its sections: nothing the QP could aim for
            goal = r.goal()
            need = not math.isfinite(r.v) or goal is None
            if not need and goal is not None:
                predicted = r.phi[left] @ x + r.gamma[left] * r.v
                need = float(np.min(goal[1] - goal[0] @ predicted)) < -TOLERANCE
            if need:
                if not _solve_fixed(r, x, left, dt, plant, solver):
                    infeasible += 1
        plant.advance(dt)
    return Outcome(
        executor="fixed",
        aborted=False,
        abort_time=math.inf,
        abort_message="",
        event_times=event_times,
        end_states=end_states,
        infeasible_ticks=infeasible,
    )


def _solve_fixed(
    r: _Fixed, x: np.ndarray, left: int, dt: float, plant: IdealPlant, solver: str
) -> bool:
    """Pick the best candidate tube for ``x`` at ``left`` steps, solve its QP, set it."""
    a = r.plan
    if len(r.candidates) > 1:
        margins = [_margin(a.section(t, left), x) for t in r.candidates]
        r.tube = r.candidates[int(np.argmax(margins))]
    goal = r.goal()
    if goal is None:
        return False
    normals, offsets = goal
    centre = np.mean(a.tube_goals[r.tube], axis=0)
    depth = float(np.min(offsets - normals @ centre))
    for aim in (min(AIM_MARGIN, 0.5 * max(depth, 0.0)), 0.0):
        choice = choose_setpoint(
            a.kp,
            a.kd,
            x,
            left * dt,
            normals,
            offsets - aim,
            centre,
            a.y_set_limits,
            a.yd_set_limits,
            solver=solver,
        )
        if choice is not None:
            r.v = a.kp * choice.y_set + a.kd * choice.yd_set
            plant.set_setpoints(a.system, choice.y_set, choice.yd_set)
            return True
    r.v = math.nan  # try again next tick
    return False


# -- running a campaign -------------------------------------------------------------------


def _reference(qcp: QualitativeControlPlan, start: Mapping[str, tuple[float, float]]) -> RunReport:
    """The undisturbed run that fixes the schedule: every event at its target time."""
    return Dispatcher(qcp, IdealPlant(start), early_margin=math.inf).run()


def run_executor(
    qcp: QualitativeControlPlan,
    executor: str,
    start: Mapping[str, tuple[float, float]],
    jumps: Sequence[StateJump],
    schedule: FixedSchedule | None = None,
) -> Outcome:
    """Run one executor from ``start`` under ``jumps`` on the ideal plant.

    Args:
        qcp: the plan.
        executor: one of :data:`EXECUTORS`.
        start: start state per system.
        jumps: the disturbances.
        schedule: the fixed executor's schedule (default: from the undisturbed run).

    Returns:
        The outcome.

    Raises:
        ValueError: an unknown executor.
    """
    if executor == "fixed":
        if schedule is None:
            schedule = fixed_schedule(qcp, _reference(qcp, start))
        return run_fixed_schedule(qcp, start, schedule, jumps)
    if executor not in EXECUTORS:
        raise ValueError(f"unknown executor {executor!r}; available: {', '.join(EXECUTORS)}")
    dispatcher = Dispatcher(
        qcp,
        IdealPlant(start),
        retime=executor != "no_retiming",
        # Firing at the target hands over where the QP aimed, as the fixed schedule does.
        early_margin=math.inf if executor == "retiming_target" else -TOLERANCE,
    )
    return outcome_of_report(executor, dispatcher.run(before_tick=jump_schedule(jumps)))


@dataclass(frozen=True)
class RunResult:
    """One run of one executor in one bin.

    Attributes:
        trial: the trial's index.
        magnitude: the bin's jump magnitude ([m/s] or [m]).
        executor: which executor.
        jump: the disturbance applied.
        outcome: ``success``, ``clean abort`` or ``silent failure``.
        reason: the abort message or the first violation ("" on success).
        retimings: re-timings in the run.
    """

    trial: int
    magnitude: float
    executor: str
    jump: StateJump
    outcome: str
    reason: str
    retimings: int


def _run_trial(
    qcp: QualitativeControlPlan,
    trial: Trial,
    magnitudes: Sequence[float],
    kind: Kind,
    executors: Sequence[str],
) -> list[RunResult]:
    start = initial_states(qcp, trial.start_seed)
    schedule = fixed_schedule(qcp, _reference(qcp, start))
    # The jump lands while every executor still runs: the fraction drawn scales the length
    # of the undisturbed greedy run, the shortest (the fixed schedule fires later).
    span = Dispatcher(qcp, IdealPlant(start)).run().time  # [s]
    timed = Trial(trial.index, trial.start_seed, trial.system, trial.time * span, trial.sign)
    out = []
    for magnitude in magnitudes:
        jump = timed.jump(magnitude, kind)
        for executor in executors:
            out.append(_judged_run(qcp, executor, start, jump, schedule, timed.index, magnitude))
    return out


def _judged_run(
    qcp: QualitativeControlPlan,
    executor: str,
    start: Mapping[str, tuple[float, float]],
    jump: StateJump,
    schedule: FixedSchedule,
    trial: int,
    magnitude: float,
) -> RunResult:
    """Run one executor with one jump and judge what happened."""
    outcome = run_executor(qcp, executor, start, [jump], schedule)
    verdict, reason = judge(qcp, outcome)
    return RunResult(trial, float(magnitude), executor, jump, verdict, reason, outcome.retimings)


def _undisturbed_times(
    qcp: QualitativeControlPlan,
    executor: str,
    start: Mapping[str, tuple[float, float]],
    schedule: FixedSchedule,
) -> dict[str, float]:
    """When each event fires in ``executor``'s undisturbed run [s]."""
    if executor == "fixed":
        return {e: t * qcp.control_period for e, t in schedule.ticks.items()}
    return dict(run_executor(qcp, executor, start, []).event_times)


def run_event_jumps(
    qcp: QualitativeControlPlan,
    magnitude: float,
    *,
    kind: Kind = "velocity",
    executors: Sequence[str] = EXECUTORS,
) -> list[RunResult]:
    """Jump at the very tick each event fires in the executor's own undisturbed run.

    From the centres of the init regions, for every event but the start, every ``cm_*``
    system and both signs: the worst timing for an event due at its window's end, which
    then fires forced (the dispatcher's rule) whatever the state. Deterministic, no seed.

    Args:
        qcp: the plan.
        magnitude: the jump ([m/s] or [m]).
        kind: ``velocity`` or ``position``.
        executors: which executors.

    Returns:
        One result per (executor, event, system, sign); ``trial`` numbers the scenario.
    """
    start = initial_states(qcp)
    schedule = fixed_schedule(qcp, _reference(qcp, start))
    systems = sorted({a.system for a in qcp.activities.values() if a.system.startswith("cm_")})
    out = []
    for executor in executors:
        times = _undisturbed_times(qcp, executor, start, schedule)
        index = 0
        for event in qcp.events[1:]:
            for system in systems:
                for sign in (1.0, -1.0):
                    jump = Trial(index, 0, system, times[event], sign).jump(magnitude, kind)
                    out.append(_judged_run(qcp, executor, start, jump, schedule, index, magnitude))
                    index += 1
    return out


_WORKER: dict[str, object] = {}


def _init_worker(qcp: QualitativeControlPlan) -> None:
    _WORKER["qcp"] = qcp


def _worker_trial(
    args: tuple[Trial, tuple[float, ...], Kind, tuple[str, ...]],
) -> list[RunResult]:
    qcp = _WORKER["qcp"]
    assert isinstance(qcp, QualitativeControlPlan)
    return _run_trial(qcp, *args)


@dataclass(frozen=True)
class Rates:
    """Outcome rates of one executor in one bin.

    Attributes:
        n: runs.
        success: fraction that succeeded.
        clean_abort: fraction aborted before any violation.
        silent_failure: fraction with a violation before (or without) an abort.
        retimed: fraction with at least one re-timing.
    """

    n: int
    success: float
    clean_abort: float
    silent_failure: float
    retimed: float


@dataclass(frozen=True)
class CampaignResult:
    """All runs of a campaign, with its parameters.

    Attributes:
        plan_name: the plan.
        seed: the campaign seed.
        kind: ``velocity`` or ``position`` jumps.
        magnitudes: the bins ([m/s] or [m]).
        runs: trials per bin.
        executors: the executors compared.
        results: every run, in (trial, bin, executor) order.
    """

    plan_name: str
    seed: int
    kind: str
    magnitudes: tuple[float, ...]
    runs: int
    executors: tuple[str, ...]
    results: tuple[RunResult, ...] = field(repr=False)

    def rates(self, executor: str, magnitude: float) -> Rates:
        """Return the rates of ``executor`` in the bin ``magnitude``."""
        rows = [r for r in self.results if r.executor == executor and r.magnitude == magnitude]
        n = len(rows)
        count = {o: sum(r.outcome == o for r in rows) for o in OUTCOMES}
        return Rates(
            n=n,
            success=count["success"] / n if n else math.nan,
            clean_abort=count["clean abort"] / n if n else math.nan,
            silent_failure=count["silent failure"] / n if n else math.nan,
            retimed=sum(r.retimings > 0 for r in rows) / n if n else math.nan,
        )

    def table(self) -> str:
        """Return the campaign as a text table: success / clean abort / silent failure."""
        unit = "m/s" if self.kind == "velocity" else "mm"
        scale = 1.0 if self.kind == "velocity" else 1e3
        head = f"{'|jump| [' + unit + ']':>14}"
        for e in self.executors:
            head += f" | {e + ' ok/abort/silent':>28}"
        lines = [
            f"{self.plan_name}: {self.kind} jumps on a random cm_* system at a random time, "
            f"{self.runs} runs per bin, seed {self.seed}",
            head,
        ]
        for m in self.magnitudes:
            line = f"{m * scale:>14.3g}"
            for e in self.executors:
                r = self.rates(e, m)
                cell = f"{r.success:.2f} / {r.clean_abort:.2f} / {r.silent_failure:.2f}"
                line += f" | {cell:>28}"
            lines.append(line)
        return "\n".join(lines)

    def dominance(self, better: str, worse: str) -> int:
        """Return how many (trial, bin) pairs ``better`` failed where ``worse`` succeeded."""
        flags = {(r.executor, r.trial, r.magnitude): r.outcome == "success" for r in self.results}
        return sum(
            1
            for (e, t, m), success in flags.items()
            if e == worse and success and not flags.get((better, t, m), True)
        )


def run_campaign(
    qcp: QualitativeControlPlan,
    magnitudes: Sequence[float],
    runs: int,
    seed: int = 0,
    *,
    kind: Kind = "velocity",
    executors: Sequence[str] = EXECUTORS,
    workers: int = 1,
) -> CampaignResult:
    """Run a seeded campaign: ``runs`` trials, each in every bin with every executor.

    Args:
        qcp: the plan.
        magnitudes: the bins: jump magnitudes, [m/s] (``velocity``) or [m] (``position``).
        runs: trials per bin.
        seed: the campaign seed; the same seed gives the same results.
        kind: ``velocity`` or ``position`` jumps.
        executors: which executors to compare.
        workers: local processes (trials are independent; results do not depend on it).

    Returns:
        The campaign.

    Raises:
        ValueError: an unknown kind or executor, or a plan without a ``cm_*`` system.
    """
    if kind not in ("velocity", "position"):
        raise ValueError(f"kind must be 'velocity' or 'position'; got {kind!r}")
    unknown = [e for e in executors if e not in EXECUTORS]
    if unknown:
        raise ValueError(f"unknown executors {unknown}; available: {', '.join(EXECUTORS)}")
    drawn = trials(qcp, runs, seed)
    bins, chosen = tuple(float(m) for m in magnitudes), tuple(executors)
    if workers > 1 and runs > 1:
        # fork: the workers inherit the loaded plan instead of reading it again.
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(
            max_workers=workers, mp_context=context, initializer=_init_worker, initargs=(qcp,)
        ) as pool:
            parts = list(pool.map(_worker_trial, [(t, bins, kind, chosen) for t in drawn]))
    else:
        parts = [_run_trial(qcp, t, bins, kind, chosen) for t in drawn]
    return CampaignResult(
        plan_name=qcp.plan_name,
        seed=seed,
        kind=kind,
        magnitudes=bins,
        runs=runs,
        executors=chosen,
        results=tuple(r for part in parts for r in part),
    )
