"""Biped campaigns: seeded pelvis pushes (and model errors) on the MuJoCo biped, judged.

Trial ``i`` of campaign seed ``s`` draws from ``SeedSequence([s, i])``, in this order: a
push heading uniform over the 8 headings 0°, 45°, …, 315° in the horizontal plane (0° =
forward, +x; 90° = left, +y), a time fraction uniform in [0, 1), and, with model errors,
a :class:`~chekhov_run.plants.biped.model_errors.ModelError` (``ModelError.draw``). The push time
is the fraction of the undisturbed run's length less :data:`PUSH_MARGIN` (the shortest of
the artifacts' reference runs, so every executor of every tube kind meets the same push
while its walk still runs). Each impulse bin [N·s] applies a 0.1 s pelvis push of that
impulse with the trial's heading and time; bin 0 is the model error alone. Every executor
of every artifact meets exactly the same disturbances (a paired design).

Executors (:data:`BIPED_EXECUTORS`), each run on each artifact given (tube kinds or
variants of one walk, :func:`artifact_labels`):

- ``retiming``: the dispatcher as ``qcp-run run --plant biped`` runs it (target firing,
  re-timing), then :func:`~chekhov_run.wiring.finish_run` (the recovery after an abort).
- ``no_retiming``: the paper's dispatcher (``--no-retime``), the same end of run.
- ``fixed``: :func:`~chekhov_campaign.fixed.execute_fixed_schedule` on the biped:
  every event at the tick the undisturbed target-firing run of the nominal robot (no
  push, no model error) fired it, setpoints as there; no re-timing, no abort, so it has
  nothing to recover from: its falls count as falls without an abort.

Outcomes (:data:`BIPED_OUTCOMES`), from :func:`~chekhov_campaign.judge.judge` and the
fall: ``success``; ``abort, recovered`` (aborted before any violation and any fall, then
stood for the 3 s after it); ``abort, fell`` (aborted first, fell within those 3 s);
``silent failure`` (a goal or window violated before any abort, no fall); ``fell, no
abort`` (a fall with no abort before it). The last two are both silent.

MuJoCo is imported only when a biped is built; the run functions are pure (a trial and
its reference in, results out) and picklable (module-level), for local processes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from chekhov_campaign.fixed import FixedSchedule, execute_fixed_schedule, fixed_schedule
from chekhov_campaign.judge import Outcome, judge, outcome_of_report
from chekhov_campaign.traces import TraceKeeping
from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.dispatch.records import RunReport
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.base import Plant
from chekhov_run.wiring import (
    biped_origin,
    build_plant,
    default_config,
    finish_run,
    schedule_biped_pushes,
)

if TYPE_CHECKING:
    from chekhov_run.plants.biped.model_errors import ModelError

__all__ = [
    "BIPED_EXECUTORS",
    "BIPED_OUTCOMES",
    "HEADINGS",
    "LEAD",
    "PUSH_MARGIN",
    "BipedReference",
    "BipedRunResult",
    "BipedSpec",
    "BipedTrial",
    "artifact_label",
    "artifact_labels",
    "biped_trials",
    "build_biped",
    "check_robot_options",
    "classify",
    "heading_jumps",
    "reference_of",
    "run_biped_batch",
    "run_biped_trial",
]

BIPED_EXECUTORS: tuple[str, ...] = ("retiming", "no_retiming", "fixed")
BIPED_OUTCOMES: tuple[str, ...] = (
    "success",
    "abort, recovered",
    "abort, fell",
    "silent failure",
    "fell, no abort",
)
#: The silent outcomes: something broke and no abort said so first.
SILENT: tuple[str, ...] = ("silent failure", "fell, no abort")
HEADINGS: tuple[float, ...] = tuple(45.0 * k for k in range(8))  # [deg], 0 = +x (forward)
#: The push ends this long before the undisturbed run does, at the latest [s].
PUSH_MARGIN = 0.5
#: An abort is "in time" when it comes this long before the fall, at least [s].
LEAD = 0.1


@dataclass(frozen=True)
class BipedSpec:
    """The options that define a biped push campaign (hashed: all but ``runs``).

    Attributes:
        impulses: the bins: pelvis push impulses [N·s], ≥ 0 (0: no push).
        runs: trials per bin (not hashed: :mod:`.campaign`).
        seed: the campaign seed.
        executors: which of :data:`BIPED_EXECUTORS`.
        model_errors: draw a model error per trial (else the nominal robot).
        on_abort: ``step``, ``stand`` or ``none``: what runs for 3 s after an abort.
        robot: the robot (``qcp-run run --robot``: a shipped description's name or a
            description file), None for the home biped. Hashed by the campaign when given
            (:meth:`~.biped_campaign.BipedCampaign.plan_key`), so that a campaign on the
            home biped keeps the hash it always had.
    """

    NOT_HASHED: ClassVar[frozenset[str]] = frozenset({"runs", "robot"})

    impulses: tuple[float, ...]
    runs: int
    seed: int
    executors: tuple[str, ...] = BIPED_EXECUTORS
    model_errors: bool = True
    on_abort: str = "step"
    robot: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "impulses", tuple(float(j) for j in self.impulses))

    def check(self) -> None:
        """Check the options.

        Raises:
            ValueError: no bin, a bin not finite or negative, bins repeated, fewer than 1
                run, a seed outside [0, 2^63), an unknown or repeated executor, an unknown
                ``on_abort``.
        """
        if not self.impulses or not all(math.isfinite(j) and j >= 0 for j in self.impulses):
            raise ValueError(f"impulses must be finite and ≥ 0 [N·s]; got {list(self.impulses)}")
        if len(set(self.impulses)) != len(self.impulses):
            raise ValueError(f"impulses must differ; got {list(self.impulses)}")
        if self.runs < 1:
            raise ValueError(f"runs must be at least 1; got {self.runs}")
        check_robot_options(self.seed, self.executors, self.on_abort, "biped")


def check_robot_options(seed: int, executors: Sequence[str], on_abort: str, campaign: str) -> None:
    """Check the options a biped and a kick campaign share.

    Args:
        seed: the campaign seed, in [0, 2^63).
        executors: distinct names of :data:`BIPED_EXECUTORS`, at least one.
        on_abort: ``step``, ``stand`` or ``none``.
        campaign: ``biped`` or ``kick``, for the messages.

    Raises:
        ValueError: naming the first option that is wrong.
    """
    if not 0 <= seed < 2**63:
        raise ValueError(f"seed must be in [0, 2^63); got {seed}")
    unknown = [e for e in executors if e not in BIPED_EXECUTORS]
    if unknown:
        raise ValueError(
            f"unknown {campaign} executors {unknown}; available: {', '.join(BIPED_EXECUTORS)}"
        )
    if not executors or len(set(executors)) != len(executors):
        raise ValueError(f"executors must be distinct and not none; got {executors}")
    if on_abort not in ("step", "stand", "none"):
        raise ValueError(f"on_abort must be step, stand or none; got {on_abort!r}")


@dataclass(frozen=True)
class BipedTrial:
    """One seeded draw: where, when and on which robot the push lands.

    Attributes:
        index: the trial's number in its campaign.
        heading: the push's direction in the horizontal plane [deg], 0 = +x, 90 = +y.
        fraction: its time as a fraction in [0, 1) of the run (see :func:`push_time`).
        model_error: the robot's model error, None for the nominal robot.
    """

    index: int
    heading: float
    fraction: float
    model_error: ModelError | None = None


def biped_trials(runs: int, seed: int, model_errors: bool = True) -> list[BipedTrial]:
    """Draw a campaign's trials: heading, time fraction, then (optionally) a model error.

    The heading and time are drawn first, so they are the same with and without model
    errors.

    Args:
        runs: number of trials.
        seed: the campaign seed; trial ``i`` draws from ``SeedSequence([seed, i])``.
        model_errors: draw a :class:`ModelError` for each trial (else the nominal robot).

    Returns:
        The trials.
    """
    if model_errors:
        from chekhov_run.plants.biped.model_errors import ModelError
    out = []
    for i in range(runs):
        rng = np.random.default_rng(np.random.SeedSequence([seed, i]))
        heading = HEADINGS[int(rng.integers(len(HEADINGS)))]
        fraction = float(rng.uniform(0.0, 1.0))
        error = ModelError.draw(rng) if model_errors else None
        out.append(BipedTrial(i, heading, fraction, error))
    return out


def push_time(trial: BipedTrial, span: float) -> float:
    """Return the trial's push time [s] in a run of ``span`` [s], ``PUSH_MARGIN`` before its end."""
    return round(trial.fraction * max(span - PUSH_MARGIN, 0.0), 3)


def heading_jumps(impulse: float, heading: float, time: float, mass: float) -> list[StateJump]:
    """Split a pelvis push of ``impulse`` [N·s] at ``heading`` [deg] into CM velocity jumps.

    One jump per axis with a nonzero share, ``dyd = impulse · (cos, sin)(heading) / mass``
    [m/s]; :func:`~chekhov_run.wiring.schedule_biped_pushes` delivers each as a 0.1 s
    pelvis force ``mass · dyd / 0.1 s``: the two forces at once add up to the heading's.

    Args:
        impulse: [N·s], ≥ 0 (0: no jump).
        heading: [deg].
        time: when the push starts [s].
        mass: the robot's mass [kg] (the plant's, so that the force is ``impulse / 0.1 s``).

    Returns:
        Zero, one or two jumps.
    """
    angle = math.radians(heading)
    out = []
    for system, share in (("cm_x", math.cos(angle)), ("cm_y", math.sin(angle))):
        if abs(share) > 1e-12 and impulse != 0.0:
            out.append(StateJump(system, time, 0.0, impulse * share / mass))
    return out


@dataclass(frozen=True)
class BipedReference:
    """The undisturbed run of the nominal robot on one artifact.

    Attributes:
        tube_kind: the artifact's label in its campaign (:func:`artifact_labels`: its
            ``tube_kind``, ``+regions`` with footholds, ``:`` its plan's name if shared).
        schedule: the fixed executor's schedule (its event ticks and tubes).
        duration: how long it ran [s].
    """

    tube_kind: str
    schedule: FixedSchedule
    duration: float


def artifact_label(qcp: QualitativeControlPlan) -> str:
    """The artifact's name in a campaign's columns: its tube kind, ``+regions`` with footholds.

    ``stepwise`` for the fixed-foothold walk, ``stepwise+regions`` for the same walk with
    foothold regions (``qsp-compile gait --foothold-region``): one campaign compares them.
    """
    return qcp.tube_kind + ("+regions" if qcp.footholds else "")


def artifact_labels(artifacts: Sequence[QualitativeControlPlan]) -> list[str]:
    """Each artifact's column in one campaign: :func:`artifact_label`, made unique by plan name.

    A label that two or more artifacts share gets ``:`` and the plan's name on each of them
    (``stepwise:walk-ahead``, ``stepwise:walk-together``: two variants of one walk); a
    label met once stays as it is, so a campaign of one plan's tube kinds keeps its
    columns. The result may still repeat (one plan given twice):
    :func:`~.biped_campaign.check_artifacts` refuses that.
    """
    base = [artifact_label(q) for q in artifacts]
    return [
        f"{label}:{q.plan_name}" if base.count(label) > 1 else label
        for label, q in zip(base, artifacts, strict=True)
    ]


def build_biped(
    qcp: QualitativeControlPlan, model_error: ModelError | None = None, robot: str | None = None
) -> tuple[Plant, dict[str, float]]:
    """Return the biped standing still and its plan origin, with a model error if given.

    The nominal robot is :func:`~chekhov_run.wiring.build_plant`'s (no seed: no joint
    noise); with a model error, the same with ``BipedConfig(model_error=...)``.
    ``robot``: a described robot (``PlantOptions.robot``), None for the home biped.
    """
    if robot is not None:  # the registry's (its walking height from the plan)
        from chekhov_run.plants.registry import build_biped as build_described

        return build_described(qcp, None, model_error, robot)
    if model_error is None:
        return build_plant("biped", qcp, None)
    from chekhov_run.plants.biped.plant import BipedConfig, BipedPlant

    plant = BipedPlant(BipedConfig(model_error=model_error))
    return plant, biped_origin(plant)


def reference_of(
    qcp: QualitativeControlPlan, robot: str | None = None, label: str | None = None
) -> BipedReference:
    """Run the nominal robot undisturbed with target firing; return its schedule and length.

    ``label`` names the artifact's runs in the campaign (:func:`artifact_labels`; None:
    :func:`artifact_label`).

    Raises:
        ValueError: the undisturbed run aborted (no schedule to fix).
    """
    plant, origin = build_biped(qcp, robot=robot)
    report = Dispatcher(qcp, plant, default_config("biped"), origin=origin).run()
    name = artifact_label(qcp) if label is None else label
    return BipedReference(name, fixed_schedule(qcp, report), report.time)


def executor_config(executor: str) -> DispatchConfig:
    """Return a dispatching executor's options: the biped's preset, ``--no-retime`` or not.

    Raises:
        ValueError: an unknown executor, or ``fixed`` (it does not dispatch).
    """
    if executor == "retiming":
        return default_config("biped")
    if executor == "no_retiming":
        return default_config("biped").but(retime=False)
    raise ValueError(
        f"{executor!r} is not a dispatching biped executor; available: retiming, no_retiming"
    )


@dataclass(frozen=True)
class BipedRunResult:
    """One run of one executor on one artifact in one impulse bin of one trial.

    Attributes:
        trial: the trial's index.
        impulse: the bin [N·s].
        executor: ``retiming``, ``no_retiming`` or ``fixed``.
        tubes: the artifact's label (:func:`artifact_labels`: its tube kind, ...).
        heading: the push's heading [deg].
        push_time: when the push started [s].
        outcome: one of :data:`BIPED_OUTCOMES`.
        reason: the abort's message, the first violation or the fall ("" on success).
        fell: the robot fell (during the run, or within 3 s after an abort).
        fall_time: when [s], NaN if it did not.
        abort_time: when the run aborted [s], NaN if it did not.
        abort_lead: ``fall_time − abort_time`` [s], NaN without both.
        retimings: re-timings of the run.
        events: events fired (all of the plan's: the walk was carried through).
        model_error: the trial's model error as JSON ("" for the nominal robot).
    """

    trial: int
    impulse: float
    executor: str
    tubes: str
    heading: float
    push_time: float
    outcome: str
    reason: str
    fell: bool
    fall_time: float
    abort_time: float
    abort_lead: float
    retimings: int
    events: int = 0
    model_error: str = ""


def classify(qcp: QualitativeControlPlan, outcome: Outcome, fall: float | None) -> tuple[str, str]:
    """Return a biped run's outcome (:data:`BIPED_OUTCOMES`) and its one-line reason.

    Args:
        qcp: the plan.
        outcome: what the executor did (events, end states, abort).
        fall: when the robot fell [s], None if it did not.

    Returns:
        The outcome and its reason.
    """
    verdict, reason = judge(qcp, outcome)
    if not outcome.aborted and outcome.abort_message:  # why the fixed schedule stopped
        reason = f"{reason}; {outcome.abort_message}" if reason else outcome.abort_message
    if fall is not None and not (outcome.aborted and outcome.abort_time < fall):
        why = f"fell at {fall:.3f} s with no abort before"
        return "fell, no abort", f"{why} ({reason})" if reason else why
    if verdict == "clean abort":
        return ("abort, fell" if fall is not None else "abort, recovered"), reason
    return verdict, reason


def _model_error_text(error: ModelError | None) -> str:
    return "" if error is None else json.dumps(asdict(error), sort_keys=True)


def run_biped_trial(
    artifacts: Sequence[QualitativeControlPlan],
    references: Sequence[BipedReference],
    trial: BipedTrial,
    impulses: Sequence[float],
    executors: Sequence[str],
    on_abort: str = "step",
    robot: str | None = None,
    traces: TraceKeeping | None = None,
) -> list[BipedRunResult]:
    """Run one trial in every bin with every executor on every artifact.

    Args:
        artifacts: the plans (:func:`~.biped_campaign.check_artifacts`).
        references: their undisturbed runs (:func:`reference_of`), in the same order.
        trial: the draw.
        impulses: the bins [N·s].
        executors: which of :data:`BIPED_EXECUTORS`.
        on_abort: ``step``, ``stand`` or ``none`` (:func:`~chekhov_run.wiring.finish_run`).
        robot: the described robot (:attr:`BipedSpec.robot`), None for the home biped.
        traces: which runs' traces to keep, and where (:mod:`.traces`; None: none).

    Returns:
        The results in (bin, artifact, executor) order.
    """
    span = min(r.duration for r in references)
    when = push_time(trial, span)
    out = []
    for impulse in impulses:
        for qcp, reference in zip(artifacts, references, strict=True):
            for executor in executors:
                run = _run(
                    qcp, reference, trial, float(impulse), when, executor, on_abort, robot, traces
                )
                out.append(run)
    return out


def _run(
    qcp: QualitativeControlPlan,
    reference: BipedReference,
    trial: BipedTrial,
    impulse: float,
    when: float,
    executor: str,
    on_abort: str,
    robot: str | None = None,
    traces: TraceKeeping | None = None,
) -> BipedRunResult:
    """One executor's run under one push, judged (the CLI's sequence for the dispatchers)."""
    plant, origin = build_biped(qcp, trial.model_error, robot)
    from chekhov_run.plants.biped.plant import BipedPlant

    assert isinstance(plant, BipedPlant)
    jumps = heading_jumps(impulse, trial.heading, when, plant.index.mass)
    schedule_biped_pushes(plant, jumps)
    retimings = 0
    ran: list[Dispatcher] = []
    report: RunReport | None = None
    if executor == "fixed":
        outcome = execute_fixed_schedule(
            qcp,
            plant,
            reference.schedule,
            config=default_config("biped"),
            origin=origin,
            ran=ran.append,
        )
        fall = plant.fall_time
        lead = math.nan
    else:
        dispatcher = Dispatcher(qcp, plant, executor_config(executor), origin=origin)
        ran.append(dispatcher)
        dispatcher.disturbances.extend(jumps)
        report = finish_run(dispatcher.run(), plant, on_abort)  # type: ignore[arg-type]
        outcome = outcome_of_report(executor, report)
        fall = report.fall_time
        lead = math.nan if report.abort_lead is None else report.abort_lead
        retimings = len(report.retimings)
    verdict, reason = classify(qcp, outcome, fall)
    if traces is not None:  # the table's key: run, impulse, tubes, executor
        traces.save((trial.index, impulse, reference.tube_kind, executor), verdict, ran[0], report)
    return BipedRunResult(
        trial=trial.index,
        impulse=impulse,
        executor=executor,
        tubes=reference.tube_kind,
        heading=trial.heading,
        push_time=when,
        outcome=verdict,
        reason=reason,
        fell=fall is not None,
        fall_time=math.nan if fall is None else float(fall),
        abort_time=outcome.abort_time if outcome.aborted else math.nan,
        abort_lead=lead,
        retimings=retimings,
        events=len(outcome.event_times),
        model_error=_model_error_text(trial.model_error),
    )


def run_biped_batch(
    artifacts: Sequence[QualitativeControlPlan],
    references: Sequence[BipedReference],
    batch: Sequence[BipedTrial],
    impulses: Sequence[float],
    executors: Sequence[str],
    on_abort: str = "step",
    robot: str | None = None,
    traces: TraceKeeping | None = None,
) -> list[BipedRunResult]:
    """Run a batch of trials one after another (:func:`run_biped_trial` each)."""
    return [
        r
        for t in batch
        for r in run_biped_trial(
            artifacts, references, t, impulses, executors, on_abort, robot, traces
        )
    ]
