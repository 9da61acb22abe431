"""The fixed-schedule executor: every event at a time chosen before the run, no re-timing.

The executor itself is :class:`chekhov_run.dispatch.fixed.FixedExecutor`, a strategy of the
dispatcher's one loop; these are the campaigns' callers of it, returning an
:class:`~chekhov_campaign.judge.Outcome`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

from chekhov_campaign.judge import Outcome
from chekhov_run.dispatch.config import PRESETS, DispatchConfig
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump, jump_schedule
from chekhov_run.dispatch.fixed import FixedExecutor, FixedSchedule, fixed_schedule
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.base import Plant
from chekhov_run.plants.ideal import IdealPlant

__all__ = ["FixedSchedule", "execute_fixed_schedule", "fixed_schedule", "run_fixed_schedule"]


def run_fixed_schedule(
    qcp: QualitativeControlPlan,
    start: Mapping[str, tuple[float, float]],
    schedule: FixedSchedule,
    jumps: Sequence[StateJump] = (),
    *,
    config: DispatchConfig = PRESETS["greedy"],
    ran: Callable[[Dispatcher], None] | None = None,
) -> Outcome:
    """Execute a plan on the ideal plant with every event at its fixed tick.

    See :func:`execute_fixed_schedule`, which this runs on ``IdealPlant(start)``.

    Args:
        qcp: the plan.
        start: the ideal plant's start state per system, ``(y [m], y' [m/s])``.
        schedule: the event ticks and tubes.
        jumps: disturbances, applied at the first tick at or after their time.
        config: the setpoint options (``solver``, ``aim_margin``), as the dispatcher's.
        ran: receives the finished dispatcher (its report and trace), if given.

    Returns:
        The outcome (never aborted).
    """
    return execute_fixed_schedule(qcp, IdealPlant(start), schedule, jumps, config=config, ran=ran)


def execute_fixed_schedule(
    qcp: QualitativeControlPlan,
    plant: Plant,
    schedule: FixedSchedule,
    jumps: Sequence[StateJump] = (),
    *,
    config: DispatchConfig = PRESETS["greedy"],
    origin: Mapping[str, float] | None = None,
    ran: Callable[[Dispatcher], None] | None = None,
) -> Outcome:
    """Execute a plan on any plant with every event at its fixed tick.

    The dispatcher's loop with the fixed-schedule executor
    (:class:`~chekhov_run.dispatch.fixed.FixedExecutor`: no re-timing, no monitoring, no
    abort). The run stops early when the plant falls, reports a fault or refuses a
    command; the events not fired then are missing from the outcome.

    Args:
        qcp: the plan.
        plant: the plant, at its start state.
        schedule: the event ticks and tubes.
        jumps: state jumps (:meth:`~chekhov_run.plants.base.Plant.jump`), applied at the
            first tick at or after their time; pushes are the plant's own business.
        config: the setpoint options (``solver``, ``aim_margin``), as the dispatcher's.
        origin: plant position of each system's plan origin [m] (default 0), as the
            dispatcher's.
        ran: receives the finished dispatcher (its report and trace: what a campaign
            keeps), if given; it reads, it changes nothing.

    Returns:
        The outcome (never aborted; ``abort_message`` says why a run stopped early).
    """
    dispatcher = Dispatcher(qcp, plant, config, origin=origin, schedule=schedule)
    report = dispatcher.run(before_tick=jump_schedule(jumps))
    if ran is not None:
        ran(dispatcher)
    executor = dispatcher.executor
    assert isinstance(executor, FixedExecutor)
    return Outcome(
        executor="fixed",
        aborted=False,
        abort_time=math.inf,
        abort_message=report.abort.message if report.abort is not None else "",
        event_times={e.name: e.time for e in report.events},
        end_states=executor.end_states,
        infeasible_ticks=executor.infeasible,
    )
