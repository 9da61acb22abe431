"""Campaigns: every trial in every bin with every executor, judged, tabulated, in parallel."""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace

from chekhov_campaign.executors import EXECUTORS, reference_run, run_executor
from chekhov_campaign.fixed import FixedSchedule, fixed_schedule
from chekhov_campaign.judge import OUTCOMES, judge
from chekhov_campaign.oracle import viable_after
from chekhov_campaign.traces import TraceKeeping
from chekhov_campaign.trials import Kind, Trial, trials
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.wiring import initial_states

__all__ = [
    "CampaignResult",
    "Rates",
    "RunResult",
    "check_options",
    "run_batch",
    "run_campaign",
    "run_event_jumps",
    "wilson_interval",
]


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
        viable: whether, right after the jump, the jumped activity could still finish in
            some section (:func:`~chekhov_campaign.oracle.viable_after`, in the
            re-timing dispatcher's run); None without stepwise sections.
    """

    trial: int
    magnitude: float
    executor: str
    jump: StateJump
    outcome: str
    reason: str
    retimings: int
    viable: bool | None = None


def _run_trial(
    qcp: QualitativeControlPlan,
    trial: Trial,
    magnitudes: Sequence[float],
    kind: Kind,
    executors: Sequence[str],
    traces: TraceKeeping | None = None,
) -> list[RunResult]:
    start = initial_states(qcp, trial.start_seed)
    schedule = fixed_schedule(qcp, reference_run(qcp, start))
    # The jump lands while every executor still runs: the fraction drawn scales the length
    # of the undisturbed greedy run, the shortest (the fixed schedule fires later).
    span = Dispatcher(qcp, IdealPlant(start)).run().time  # [s]
    timed = Trial(trial.index, trial.start_seed, trial.system, trial.time * span, trial.sign)
    out = []
    for magnitude in magnitudes:
        jump = timed.jump(magnitude, kind)
        viable = viable_after(qcp, start, jump)
        for executor in executors:
            run = _judged_run(qcp, executor, start, jump, schedule, timed.index, magnitude, traces)
            out.append(replace(run, viable=viable))
    return out


def run_batch(
    qcp: QualitativeControlPlan,
    batch: Sequence[Trial],
    magnitudes: Sequence[float],
    kind: Kind,
    executors: Sequence[str],
    traces: TraceKeeping | None = None,
) -> list[RunResult]:
    """Run a batch of trials one after another: one task of a distributed campaign.

    Args:
        qcp: the plan.
        batch: the trials (from :func:`~chekhov_campaign.trials.trials`).
        magnitudes: the bins ([m/s] or [m]).
        kind: ``velocity`` or ``position``.
        executors: which executors.
        traces: which runs' traces to keep, and where (:mod:`.traces`; None: none).

    Returns:
        The results in (trial, bin, executor) order, as :func:`run_campaign` orders them.
    """
    return [r for t in batch for r in _run_trial(qcp, t, magnitudes, kind, executors, traces)]


def check_options(kind: str, executors: Sequence[str]) -> None:
    """Check a campaign's jump kind and executors.

    Raises:
        ValueError: an unknown kind or executor.
    """
    if kind not in ("velocity", "position"):
        raise ValueError(f"kind must be 'velocity' or 'position'; got {kind!r}")
    unknown = [e for e in executors if e not in EXECUTORS]
    if unknown:
        raise ValueError(f"unknown executors {unknown}; available: {', '.join(EXECUTORS)}")


def _judged_run(
    qcp: QualitativeControlPlan,
    executor: str,
    start: Mapping[str, tuple[float, float]],
    jump: StateJump,
    schedule: FixedSchedule,
    trial: int,
    magnitude: float,
    traces: TraceKeeping | None = None,
) -> RunResult:
    """Run one executor with one jump and judge what happened (its trace kept if wanted)."""
    ran: list[Dispatcher] = []
    outcome = run_executor(qcp, executor, start, [jump], schedule, ran=ran.append)
    verdict, reason = judge(qcp, outcome)
    if traces is not None:
        traces.save((trial, float(magnitude), executor), verdict, ran[0])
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
    schedule = fixed_schedule(qcp, reference_run(qcp, start))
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


def json_number(value: float) -> float | None:
    """Return ``value``, or None when it is not finite (JSON has no NaN: unknown is null)."""
    return value if math.isfinite(value) else None


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Return the Wilson score interval of a success rate (95 % by default).

    ``(p + z²/2n ± z √(p(1−p)/n + z²/4n²)) / (1 + z²/n)`` with ``p = successes / n``;
    unlike the normal approximation it stays inside [0, 1] and is honest at 0 % and 100 %.

    Args:
        successes: runs that succeeded.
        n: runs.
        z: the normal quantile (1.96: 95 %).

    Returns:
        ``(lo, hi)``; ``(nan, nan)`` for ``n = 0``.
    """
    if n <= 0:
        return math.nan, math.nan
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class Rates:
    """Outcome rates of one executor in one bin.

    Attributes:
        n: runs.
        success: fraction that succeeded.
        clean_abort: fraction aborted before any violation.
        silent_failure: fraction with a violation before (or without) an abort.
        retimed: fraction with at least one re-timing.
        success_interval: the Wilson 95 % interval of ``success``.
    """

    n: int
    success: float
    clean_abort: float
    silent_failure: float
    retimed: float
    success_interval: tuple[float, float] = (math.nan, math.nan)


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
            success_interval=wilson_interval(count["success"], n),
        )

    def viable_share(self, magnitude: float) -> float:
        """Return the share of the bin's trials still viable right after the jump (NaN: unknown).

        Exact with stepwise sections: an upper bound on any executor's success rate.
        """
        flags = {r.trial: r.viable for r in self.results if r.magnitude == magnitude}
        known = [v for v in flags.values() if v is not None]
        return sum(known) / len(known) if known and len(known) == len(flags) else math.nan

    def table(self) -> str:
        """Return the campaign as a text table: success / clean abort / silent failure.

        With stepwise sections, a last column: the share of trials that some setpoint
        sequence and timing could still save right after the jump.
        """
        unit = "m/s" if self.kind == "velocity" else "mm"
        scale = 1.0 if self.kind == "velocity" else 1e3
        head = f"{'|jump| [' + unit + ']':>14}"
        for e in self.executors:
            head += f" | {e + ' ok/abort/silent':>28}"
        oracle = any(r.viable is not None for r in self.results)
        if oracle:
            head += f" | {'viable at jump':>14}"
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
            if oracle:
                line += f" | {self.viable_share(m):>14.2f}"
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
    check_options(kind, executors)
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
