"""Kick campaigns: the walk-and-kick plan on the MuJoCo biped with the real ball, seeded.

Trial ``i`` of campaign seed ``s`` draws from ``SeedSequence([s, i])`` (the *inside* set)
or ``SeedSequence([s, i, 1])`` (the *outside* set), in this order: a fraction ``u``
uniform in [0, 1), a ball lateral offset uniform in ±:data:`LATERAL_OFFSET` (3 cm;
``build_ball_plant(lateral_offset=)``), and, with model errors, a
:class:`~chekhov_run.plants.biped.model_errors.ModelError` (``ModelError.draw``, as the biped
push campaign draws it). The ball's arrival at the kick point is ``lo + u (hi − lo)``
inside the contingent window ``[lo, hi]`` of ``ball_arrives`` (read from the artifact's
contingent link: ``start ⇒ [2.352, 3.248] s`` in ``plans/walk-and-kick.yaml``); outside,
``u < ½`` maps to ``[lo − m, lo)`` and ``u ≥ ½`` to ``(hi, hi + m]``, ``m`` =
:data:`OUTSIDE_MARGIN` (0.4 s). Every executor meets the same ball on the same robot.

Executors (:data:`~chekhov_campaign.biped.BIPED_EXECUTORS`):

- ``retiming``: the dispatcher as ``qcp-run run --plant biped --ball-arrival T`` runs it
  (target firing, re-timing, the ball's predictions), then
  :func:`~chekhov_run.wiring.finish_run` (``--on-abort stand``: the recovery after an
  abort).
- ``no_retiming``: the paper's dispatcher (``--no-retime``), the same end of run.
- ``fixed``: :func:`~chekhov_campaign.fixed.execute_fixed_schedule`, every event
  (``ball_arrives`` included, which it only records) at the tick of the undisturbed run
  of the nominal robot with the ball at the window's middle (:func:`kick_reference_of`).
  It does not see the ball: it kicks where the nominal ball would be.

The judge (:func:`~chekhov_campaign.biped.classify`) sees what happened: the fixed
schedule's ``ball_arrives`` is the ball's actual crossing, not the tick it wrote down, so
a kick 20 ms off the ball is a violation there too. A run's ball outcome is
:class:`~chekhov_run.plants.biped.ball.BallWorld`'s: ``kicked`` when the ball left the foot at
≥ 1 m/s within ±30° of +x, measured through the 3 s after an abort as well.

Modules: this one (the spec, the draws, the runs); :mod:`.kick_campaign` (the campaign
into a folder, resumed); :mod:`.kick_summary` (rates per executor and arrival bin with
Wilson intervals, the table, ``kick_campaign.png``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, ClassVar, Literal

import numpy as np

from chekhov_campaign.biped import (
    BIPED_EXECUTORS,
    check_robot_options,
    classify,
    executor_config,
)
from chekhov_campaign.fixed import FixedSchedule, execute_fixed_schedule, fixed_schedule
from chekhov_campaign.judge import Outcome, outcome_of_report
from chekhov_campaign.traces import TraceKeeping
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.records import RunReport
from chekhov_run.exceptions import CampaignError
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.wiring import KICK_EVENT, build_ball_plant, default_config, finish_run

if TYPE_CHECKING:
    from chekhov_run.plants.biped.model_errors import ModelError

__all__ = [
    "BALL_EVENT",
    "LATERAL_OFFSET",
    "OUTSIDE_MARGIN",
    "SETS",
    "KickReference",
    "KickRunResult",
    "KickSpec",
    "KickTrial",
    "arrival_window",
    "kick_reference_of",
    "kick_trials",
    "run_kick_batch",
    "run_kick_trial",
]

#: The plan's contingent event: the ball at the kick point.
BALL_EVENT = "ball_arrives"
#: The ball's path is offset from the kick point by up to this, uniformly [m].
LATERAL_OFFSET = 0.03
#: Outside arrivals lie within this of the window, on either side [s].
OUTSIDE_MARGIN = 0.4
#: The two sets of trials: arrivals inside the contingent window, and outside it.
SETS: tuple[str, ...] = ("inside", "outside")
Set = Literal["inside", "outside"]


def arrival_window(qcp: QualitativeControlPlan) -> tuple[float, float]:
    """Return the contingent window ``[lo, hi]`` of the ball's arrival [s after the start].

    Raises:
        CampaignError: the plan has no contingent link to ``ball_arrives`` from its first
            event (the ball is launched at the plan's start).
    """
    for link in qcp.contingent:
        if link.to_event == BALL_EVENT and link.from_event == qcp.events[0]:
            return float(link.lo), float(link.hi)
    links = ", ".join(f"{c.from_event} ⇒ {c.to_event}" for c in qcp.contingent) or "none"
    raise CampaignError(
        f"plan {qcp.plan_name!r} has no contingent link {qcp.events[0]} ⇒ {BALL_EVENT} "
        f"(its links: {links}); a kick campaign needs a kick plan (qsp-compile gait --kick)"
    )


@dataclass(frozen=True)
class KickTrial:
    """One seeded draw: when the ball comes, how far off its path, on which robot.

    Attributes:
        index: the trial's number in its set.
        set: ``inside`` or ``outside`` the contingent window.
        arrival: when the ball's centre crosses the kick point's plane [s].
        lateral_offset: the ball's path off the kick point [m].
        model_error: the robot's model error, None for the nominal robot.
    """

    index: int
    set: Set
    arrival: float
    lateral_offset: float
    model_error: ModelError | None = None


def kick_trials(
    runs: int,
    seed: int,
    window: tuple[float, float],
    which: Set = "inside",
    *,
    model_errors: bool = True,
    margin: float = OUTSIDE_MARGIN,
    offset: float = LATERAL_OFFSET,
) -> list[KickTrial]:
    """Draw a set's trials: arrival, lateral offset, then (optionally) a model error.

    Args:
        runs: number of trials.
        seed: the campaign seed; trial ``i`` draws from ``SeedSequence([seed, i])``
            inside, ``SeedSequence([seed, i, 1])`` outside.
        window: the contingent window ``[lo, hi]`` [s] (:func:`arrival_window`).
        which: ``inside`` (uniform over the window) or ``outside`` (uniform over
            ``[lo − margin, lo) ∪ (hi, hi + margin]``).
        model_errors: draw a :class:`ModelError` for each trial (else the nominal robot).
        margin: the outside band's width [s].
        offset: the lateral offset's bound [m].

    Returns:
        The trials.

    Raises:
        ValueError: an unknown set, or an outside band that reaches t ≤ 0.
    """
    if which not in SETS:
        raise ValueError(f"the set must be inside or outside; got {which!r}")
    lo, hi = window
    if which == "outside" and not lo - margin > 0.0:
        raise ValueError(f"the outside band [{lo - margin:g}, {lo:g}) s must start after 0")
    if model_errors:
        from chekhov_run.plants.biped.model_errors import ModelError
    out = []
    for i in range(runs):
        key = [seed, i] if which == "inside" else [seed, i, 1]
        rng = np.random.default_rng(np.random.SeedSequence(key))
        u = float(rng.uniform(0.0, 1.0))
        if which == "inside":
            arrival = lo + u * (hi - lo)
        else:  # [lo − m, lo) for u < ½; (hi, hi + m] for u ≥ ½
            arrival = lo - margin + 2.0 * margin * u if u < 0.5 else hi + 2.0 * margin * (1.0 - u)
        lateral = float(rng.uniform(-offset, offset))
        error = ModelError.draw(rng) if model_errors else None
        out.append(KickTrial(i, which, round(arrival, 6), round(lateral, 6), error))
    return out


@dataclass(frozen=True)
class KickReference:
    """The undisturbed run of the nominal robot with the ball at the window's middle.

    Attributes:
        arrival: the nominal arrival [s].
        schedule: the fixed executor's schedule (its event ticks and tubes).
        duration: how long it ran [s].
    """

    arrival: float
    schedule: FixedSchedule
    duration: float


def kick_reference_of(qcp: QualitativeControlPlan, robot: str | None = None) -> KickReference:
    """Run the nominal robot, ball at the window's middle, target firing; return its schedule.

    ``robot``: a described robot (``PlantOptions.robot``), None for the home biped.

    Raises:
        CampaignError: no ball window, or the undisturbed run aborted (nothing to fix).
    """
    lo, hi = arrival_window(qcp)
    nominal = round((lo + hi) / 2, 6)
    ball = build_ball_plant(qcp, None, nominal, robot=robot)
    report = Dispatcher(qcp, ball.plant, default_config("biped"), origin=ball.origin).run()
    try:
        schedule = fixed_schedule(qcp, report)
    except ValueError as exc:
        raise CampaignError(
            f"{qcp.plan_name}: the undisturbed walk and kick with the ball at {nominal:g} s "
            f"does not succeed, so there is no fixed schedule: {exc}"
        ) from exc
    return KickReference(nominal, schedule, report.time)


@dataclass(frozen=True)
class KickRunResult:
    """One run of one executor in one trial.

    Attributes:
        trial: the trial's index in its set.
        set: ``inside`` or ``outside``.
        executor: ``retiming``, ``no_retiming`` or ``fixed``.
        arrival: the drawn arrival [s].
        lateral_offset: the ball's path off the kick point [m].
        outcome: one of :data:`~chekhov_campaign.biped.BIPED_OUTCOMES`.
        reason: the abort's message, the first violation or the fall ("" on success).
        kicked: the ball left the foot at ≥ 1 m/s within ±30° of +x.
        ball_speed: its speed after the foot [m/s], NaN if the foot never touched it.
        ball_direction: its direction then [deg] from +x, NaN likewise.
        ball_arrival: its actual crossing [s], NaN if it did not cross during the run.
        kick_time: when the ``kick`` event fired [s], NaN if it did not.
        fell: the robot fell (during the run, or within 3 s after an abort).
        fall_time: when [s], NaN if it did not.
        abort_time: when the run aborted [s], NaN if it did not.
        abort_lead: ``fall_time − abort_time`` [s], NaN without both.
        retimings: re-timings of the run.
        events: events fired.
        model_error: the trial's model error as JSON ("" for the nominal robot).
    """

    trial: int
    set: str
    executor: str
    arrival: float
    lateral_offset: float
    outcome: str
    reason: str
    kicked: bool
    ball_speed: float
    ball_direction: float
    ball_arrival: float
    kick_time: float
    fell: bool
    fall_time: float
    abort_time: float
    abort_lead: float
    retimings: int
    events: int
    model_error: str = ""


def _nan(value: float | None) -> float:
    return math.nan if value is None else float(value)


def _run(
    qcp: QualitativeControlPlan,
    reference: KickReference,
    trial: KickTrial,
    executor: str,
    on_abort: str,
    robot: str | None = None,
    traces: TraceKeeping | None = None,
) -> KickRunResult:
    """One executor's run with the trial's ball and robot, judged (its trace kept if wanted)."""
    ball = build_ball_plant(
        qcp,
        None,
        trial.arrival,
        lateral_offset=trial.lateral_offset,
        model_error=trial.model_error,
        robot=robot,
    )
    plant, world = ball.plant, ball.world
    retimings = 0
    outcome: Outcome
    ran: list[Dispatcher] = []
    report: RunReport | None = None
    if executor == "fixed":
        fixed = execute_fixed_schedule(
            qcp,
            plant,
            reference.schedule,
            config=default_config("biped"),
            origin=ball.origin,
            ran=ran.append,
        )
        # Judge what happened: the ball's crossing, not the tick the schedule wrote down.
        times = {e: t for e, t in fixed.event_times.items() if e != BALL_EVENT}
        if world.arrival is not None:
            times[BALL_EVENT] = float(world.arrival)
        outcome = Outcome(
            executor="fixed",
            aborted=False,
            abort_time=math.inf,
            abort_message=fixed.abort_message,
            event_times=times,
            end_states=fixed.end_states,
            infeasible_ticks=fixed.infeasible_ticks,
        )
        fall = plant.fall_time
        lead = math.nan
    else:
        dispatcher = Dispatcher(qcp, plant, executor_config(executor), origin=ball.origin)
        ran.append(dispatcher)
        report = finish_run(dispatcher.run(), plant, on_abort)  # type: ignore[arg-type]
        outcome = outcome_of_report(executor, report)
        fall = report.fall_time
        lead = _nan(report.abort_lead)
        retimings = len(report.retimings)
    verdict, reason = classify(qcp, outcome, fall)
    if traces is not None:  # the table's key: set, run, executor
        traces.save((trial.set, trial.index, executor), verdict, ran[0], report)
    seen = world.report()
    return KickRunResult(
        trial=trial.index,
        set=trial.set,
        executor=executor,
        arrival=trial.arrival,
        lateral_offset=trial.lateral_offset,
        outcome=verdict,
        reason=reason,
        kicked=seen.kicked,
        ball_speed=_nan(seen.ball_speed_after),
        ball_direction=_nan(seen.direction_after),
        ball_arrival=_nan(seen.arrival),
        kick_time=_nan(outcome.event_times.get(KICK_EVENT)),
        fell=fall is not None,
        fall_time=_nan(fall),
        abort_time=outcome.abort_time if outcome.aborted else math.nan,
        abort_lead=lead,
        retimings=retimings,
        events=len(outcome.event_times),
        model_error=""
        if trial.model_error is None
        else json.dumps(asdict(trial.model_error), sort_keys=True),
    )


def run_kick_trial(
    qcp: QualitativeControlPlan,
    reference: KickReference,
    trial: KickTrial,
    executors: Sequence[str],
    on_abort: str = "step",
    robot: str | None = None,
    traces: TraceKeeping | None = None,
) -> list[KickRunResult]:
    """Run one trial with every executor (in the order given; traces: :mod:`.traces`).

    ``robot``: a described robot (:attr:`KickSpec.robot`), None for the home biped.
    """
    return [_run(qcp, reference, trial, e, on_abort, robot, traces) for e in executors]


def run_kick_batch(
    qcp: QualitativeControlPlan,
    reference: KickReference,
    batch: Sequence[KickTrial],
    executors: Sequence[str],
    on_abort: str = "step",
    robot: str | None = None,
    traces: TraceKeeping | None = None,
) -> list[KickRunResult]:
    """Run a batch of trials one after another (:func:`run_kick_trial` each)."""
    return [
        r
        for t in batch
        for r in run_kick_trial(qcp, reference, t, executors, on_abort, robot, traces)
    ]


@dataclass(frozen=True)
class KickSpec:
    """The options that define a kick campaign (hashed: all but the counts and ``bins``).

    Attributes:
        runs: trials with the arrival inside the window (not hashed: :mod:`.campaign`).
        outside_runs: trials with the arrival outside it (0: none; not hashed).
        seed: the campaign seed.
        executors: which of :data:`~chekhov_campaign.biped.BIPED_EXECUTORS`.
        model_errors: draw a model error per trial (else the nominal robot).
        on_abort: ``step``, ``stand`` or ``none``: what runs for 3 s after an abort.
        lateral_offset: the ball path's offset bound [m].
        outside_margin: the outside bands' width [s].
        bins: arrival bins over the window in the summary (not hashed: the summary's only).
        robot: the robot (``qcp-run run --robot``: a shipped description's name or a
            description file), None for the home biped. Hashed by the campaign when given
            (:meth:`~.kick_campaign.KickCampaign.plan_key`), so that a campaign on the
            home biped keeps the hash it always had.
    """

    NOT_HASHED: ClassVar[frozenset[str]] = frozenset({"runs", "outside_runs", "bins", "robot"})

    runs: int
    outside_runs: int
    seed: int
    executors: tuple[str, ...] = BIPED_EXECUTORS
    model_errors: bool = True
    on_abort: str = "step"
    lateral_offset: float = LATERAL_OFFSET
    outside_margin: float = OUTSIDE_MARGIN
    bins: int = 5
    robot: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "lateral_offset", float(self.lateral_offset))
        object.__setattr__(self, "outside_margin", float(self.outside_margin))

    def check(self) -> None:
        """Check the options.

        Raises:
            ValueError: fewer than 1 inside run or a negative outside count, a seed outside
                [0, 2^63), an unknown or repeated executor, an unknown ``on_abort``, an
                offset or margin not finite and ≥ 0 (margin > 0), fewer than 1 bin.
        """
        if self.runs < 1 or self.outside_runs < 0:
            raise ValueError(
                f"runs must be at least 1 and outside runs at least 0; got {self.runs} and "
                f"{self.outside_runs}"
            )
        check_robot_options(self.seed, self.executors, self.on_abort, "kick")
        if not (math.isfinite(self.lateral_offset) and self.lateral_offset >= 0.0):
            raise ValueError(f"lateral_offset must be ≥ 0 [m]; got {self.lateral_offset}")
        if not (math.isfinite(self.outside_margin) and self.outside_margin > 0.0):
            raise ValueError(f"outside_margin must be > 0 [s]; got {self.outside_margin}")
        if self.bins < 1:
            raise ValueError(f"bins must be at least 1; got {self.bins}")
