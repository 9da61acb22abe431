"""The campaign's one checker: what a run did, judged against the plan, not the executor."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from chekhov_run.core import geometry
from chekhov_run.core.geometry import halfplanes
from chekhov_run.dispatch.records import RunReport
from chekhov_run.io.artifact import QualitativeControlPlan

__all__ = ["OUTCOMES", "TIME_TOLERANCE", "TOLERANCE", "Outcome", "judge", "outcome_of_report"]

OUTCOMES = ("success", "clean abort", "silent failure")
TOLERANCE = 1e-7  # [m], [m/s] slack of goal containment: float rounding, as the dispatcher's
TIME_TOLERANCE = 1e-6  # [s] slack of window checks (event times are multiples of Δ)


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
        goal_offsets: per finished activity of a plan with foothold regions, how far
            along its position axis its goal had moved with the landings [m]
            (``ActivityRecord.offset + landing``); absent: 0.
    """

    executor: str
    aborted: bool
    abort_time: float
    abort_message: str
    event_times: Mapping[str, float]
    end_states: Mapping[str, tuple[float, tuple[float, float]]]
    retimings: int = 0
    infeasible_ticks: int = 0
    goal_offsets: Mapping[str, float] = field(default_factory=dict)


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
        goal_offsets={
            a.name: a.offset + a.landing
            for a in report.activities
            if math.isfinite(a.finish_time) and (a.offset or a.landing)
        },
    )


def judge(qcp: QualitativeControlPlan, outcome: Outcome) -> tuple[str, str]:
    """Classify a run: ``success``, ``clean abort`` or ``silent failure``.

    Violations: a pair of fired events breaking the temporal network
    (``t_j − t_i > distance[i, j]``, which covers every window relative to the start),
    and a finished activity whose end state lies outside its goal region (moved with the
    landings of a plan with foothold regions, ``Outcome.goal_offsets``). A violation at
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
    qcp.prepare_windows(list(times))
    for a_name, ta in times.items():
        i = qcp.event_index(a_name)
        for b_name, tb in times.items():
            j = qcp.event_index(b_name)
            bound = qcp.window(a_name, b_name)[1]
            if i != j and tb - ta > bound + TIME_TOLERANCE:
                violations.append(
                    (
                        max(ta, tb),
                        f"{b_name} at {tb:g} s is {tb - ta - bound:.3g} s late relative to "
                        f"{a_name} (bound {bound:g} s)",
                    )
                )
    for name, (t, state) in outcome.end_states.items():
        moved = (state[0] - outcome.goal_offsets.get(name, 0.0), state[1])
        margin = geometry.margin(*halfplanes(qcp.activities[name].goal), moved)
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
