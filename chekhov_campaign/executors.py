"""The executors a campaign compares, and how one of them runs one trial."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from enum import StrEnum

from chekhov_campaign.fixed import FixedSchedule, fixed_schedule, run_fixed_schedule
from chekhov_campaign.judge import Outcome, outcome_of_report
from chekhov_run.dispatch.config import PRESETS, DispatchConfig
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump, jump_schedule
from chekhov_run.dispatch.records import RunReport
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.ideal import IdealPlant

__all__ = [
    "EXECUTORS",
    "Executor",
    "as_executor",
    "dispatcher_config",
    "reference_run",
    "run_executor",
]


class Executor(StrEnum):
    """The executors of a campaign (the package docstring says what each does)."""

    retiming = "retiming"
    retiming_target = "retiming_target"
    no_retiming = "no_retiming"
    fixed = "fixed"


EXECUTORS: tuple[Executor, ...] = tuple(Executor)

#: The dispatcher options of each dispatching executor.
_CONFIGS: dict[Executor, DispatchConfig] = {
    Executor.retiming: PRESETS["greedy"],
    # Firing at the target hands over where the QP aimed, as the fixed schedule does.
    Executor.retiming_target: PRESETS["target"],
    Executor.no_retiming: PRESETS["paper"],
}


def dispatcher_config(executor: Executor) -> DispatchConfig:
    """Return the dispatcher options of a dispatching executor.

    Raises:
        ValueError: the fixed executor does not dispatch.
    """
    if executor not in _CONFIGS:
        raise ValueError(f"the {executor} executor does not run the dispatcher")
    return _CONFIGS[executor]


def reference_run(
    qcp: QualitativeControlPlan, start: Mapping[str, tuple[float, float]]
) -> RunReport:
    """The undisturbed run that fixes the schedule: every event at its target time."""
    return Dispatcher(qcp, IdealPlant(start), PRESETS["target"]).run()


def run_executor(
    qcp: QualitativeControlPlan,
    executor: Executor | str,
    start: Mapping[str, tuple[float, float]],
    jumps: Sequence[StateJump],
    schedule: FixedSchedule | None = None,
    ran: Callable[[Dispatcher], None] | None = None,
) -> Outcome:
    """Run one executor from ``start`` under ``jumps`` on the ideal plant.

    Args:
        qcp: the plan.
        executor: one of :data:`EXECUTORS` (or its name).
        start: start state per system.
        jumps: the disturbances.
        schedule: the fixed executor's schedule (default: from the undisturbed run).
        ran: receives the finished dispatcher (its report and trace), if given.

    Returns:
        The outcome.

    Raises:
        ValueError: an unknown executor.
    """
    executor = as_executor(executor)
    if executor is Executor.fixed:
        if schedule is None:
            schedule = fixed_schedule(qcp, reference_run(qcp, start))
        return run_fixed_schedule(qcp, start, schedule, jumps, ran=ran)
    dispatcher = Dispatcher(qcp, IdealPlant(start), dispatcher_config(executor))
    report = dispatcher.run(before_tick=jump_schedule(jumps))
    if ran is not None:
        ran(dispatcher)
    return outcome_of_report(executor, report)


def as_executor(name: Executor | str) -> Executor:
    """Return the executor called ``name``.

    Raises:
        ValueError: no such executor.
    """
    try:
        return Executor(name)
    except ValueError:
        raise ValueError(f"unknown executor {name!r}; available: {', '.join(EXECUTORS)}") from None
