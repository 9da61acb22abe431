"""What a dispatch leaves behind, assembled: the per-tick trace rows and the run report.

Functions of the run's :class:`~chekhov_run.dispatch.state.DispatchState` (its records, its
activities' bookkeeping, its timings); the loop itself is the dispatcher's.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.records import RunReport, RunTrace
from chekhov_run.dispatch.state import DispatchPlan, DispatchState

__all__ = ["peak_rss", "record_tick", "report_of", "trace_of"]


def record_tick(
    plan: DispatchPlan, state: DispatchState, states: dict[str, np.ndarray], elapsed: float
) -> None:
    """Append one tick to the trace: per system (y, y', y_set, yd_set, margin), wall time."""
    # Plain floats per tick (numpy arrays are built once, by trace_of): (y, y', y_set,
    # yd_set, margin) per system, the margin in the section in force (NaN: no activity).
    row: list[float] = []
    active: list[int] = []
    section: list[tuple[int, int]] = []  # (tube, step) of the margin's section; -1: none
    running = state.running
    for s in plan.systems:
        x, u, name = states[s], state.setpoints[s], state.driver[s]
        margin = math.nan
        where = (-1, -1)
        if name is not None and running:
            r = state.activities[name]
            left = state.target.get(r.plan.finish, -1) - state.tick
            if 0 <= left <= r.plan.n_steps:
                margin = r.sections.margin(r.tube, left, x)
                where = (r.tube, left)
        row += [float(x[0]), float(x[1]), u[0], u[1], margin]
        active.append(plan.activity_index[name] if name is not None else -1)
        section.append(where)
    state.rows.append(state.now, row, elapsed, active, section)


def peak_rss() -> float:
    """Return this process's peak resident memory so far [MB] (NaN where unknown).

    ``getrusage(RUSAGE_SELF).ru_maxrss``: kilobytes on Linux, bytes on macOS.
    """
    try:
        import resource
    except ImportError:  # not a POSIX system
        return math.nan
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10


def trace_of(plan: DispatchPlan, state: DispatchState) -> RunTrace:
    """Return the run's per-tick trace so far."""
    return state.rows.trace(tuple(plan.qcp.activities), artifact=str(plan.qcp.path))


def report_of(
    plan: DispatchPlan, config: DispatchConfig, state: DispatchState, plant: str
) -> RunReport:
    """Return the report of the run so far on the plant of class name ``plant``."""
    ticks = np.array(state.tick_times) if state.tick_times else np.zeros(1)
    budget = config.tick_budget or plan.dt  # [s]
    excess = ticks - budget  # (n,) [s], > 0: an overrun
    qp_times = state.qp_times
    return RunReport(
        plan_name=plan.qcp.plan_name,
        plant=plant,
        status=state.status if state.status != "running" else "aborted",
        time=state.now,
        control_period=plan.dt,
        events=tuple(state.fired),
        activities=tuple(r.record(plan.dt) for r in state.activities.values()),
        retimings=tuple(state.retimings),
        qp_solves=len(qp_times),
        qp_time_total=float(sum(qp_times)),
        qp_time_max=float(max(qp_times, default=0.0)),
        qp_time_median=float(np.median(qp_times)) if qp_times else 0.0,
        ticks=len(state.tick_times),
        tick_time_mean=float(ticks.mean()),
        tick_time_max=float(ticks.max()),
        overruns=int(np.count_nonzero(excess > 0.0)),
        overrun_max=float(max(excess.max(), 0.0)),
        tick_budget=budget,
        tick_time_median=float(np.median(ticks)),
        startup_time=state.startup_time,
        prefetch_time_max=state.prefetch_time_max,
        peak_rss=peak_rss(),
        plant_time_total=state.plant_time,
        abort=state.abort,
        observed=tuple(state.observed),
        origin=dict(plan.origin),
        resolve=config.resolve,
        disturbances=tuple(state.disturbances),
        predictions=tuple(state.contingency.predictions) if state.contingency is not None else (),
        landings=tuple(state.landings.records) if state.landings is not None else (),
        stance_couplings=state.stance_couplings,
    )
