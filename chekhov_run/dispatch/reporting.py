"""What a dispatch leaves behind, assembled: the per-tick trace rows and the run report.

Functions of the :class:`~chekhov_run.dispatch.dispatcher.Dispatcher` they read (its records, its
activities' bookkeeping, its timings); the loop itself stays in the dispatcher.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from chekhov_run.dispatch.records import RunReport, RunTrace

if TYPE_CHECKING:
    from chekhov_run.dispatch.dispatcher import Dispatcher

__all__ = ["record_tick", "report_of", "trace_of"]


def record_tick(d: Dispatcher, states: dict[str, np.ndarray], elapsed: float) -> None:
    """Append one tick to the trace: per system (y, y', y_set, yd_set, margin), wall time."""
    # Plain floats per tick (numpy arrays are built once, by trace_of): (y, y', y_set,
    # yd_set, margin) per system, the margin in the section in force (NaN: no activity).
    row: list[float] = []
    active: list[int] = []
    running = d.status == "running"
    for s in d.systems:
        x, u, name = states[s], d.setpoints[s], d.driver[s]
        margin = math.nan
        if name is not None and running:
            r = d.running(name)
            left = d.target.get(r.plan.finish, -1) - d.tick
            if 0 <= left <= r.plan.n_steps:
                margin = r.sections.margin(r.tube, left, x)
        row += [float(x[0]), float(x[1]), u[0], u[1], margin]
        active.append(d._act_index[name] if name is not None else -1)
    d._trace.append((d.now, row, elapsed, active))


def trace_of(d: Dispatcher) -> RunTrace:
    """Return the dispatcher's per-tick trace so far."""
    return RunTrace.from_rows(d._trace, d.systems, tuple(d.qcp.activities))


def report_of(d: Dispatcher) -> RunReport:
    """Return the report of the dispatcher's run so far."""
    ticks = np.array(d.tick_times) if d.tick_times else np.zeros(1)
    budget = d.config.tick_budget or d.dt  # [s]
    excess = ticks - budget  # (n,) [s], > 0: an overrun
    return RunReport(
        plan_name=d.qcp.plan_name,
        plant=type(d.plant).__name__,
        status=d.status if d.status != "running" else "aborted",
        time=d.now,
        control_period=d.dt,
        events=tuple(d.fired),
        activities=tuple(r.record(d.dt) for r in d._act.values()),
        retimings=tuple(d.retimings),
        qp_solves=len(d.qp_times),
        qp_time_total=float(sum(d.qp_times)),
        qp_time_max=float(max(d.qp_times, default=0.0)),
        qp_time_median=float(np.median(d.qp_times)) if d.qp_times else 0.0,
        ticks=len(d.tick_times),
        tick_time_mean=float(ticks.mean()),
        tick_time_max=float(ticks.max()),
        overruns=int(np.count_nonzero(excess > 0.0)),
        overrun_max=float(max(excess.max(), 0.0)),
        tick_budget=budget,
        plant_time_total=d.plant_time,
        abort=d.abort,
        observed=tuple(d.observed),
        origin=dict(d.origin),
        resolve=d.config.resolve,
        disturbances=tuple(d.disturbances),
        predictions=tuple(d.contingency.predictions) if d.contingency is not None else (),
    )
