"""What ``qcp-run plot`` draws, as arrays: a run log and its artifact read, per channel.

Pure functions of the log (:mod:`chekhov_run.io.runlog`) and the artifact
(:mod:`chekhov_run.io.artifact`); no matplotlib, so the tests check the data drawn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from chekhov_run.dispatch.records import RunTrace
from chekhov_run.exceptions import ChekhovRunError
from chekhov_run.io.artifact import QualitativeControlPlan, load
from chekhov_run.io.runlog import LOG_FORMAT, read_log

__all__ = [
    "SECTIONS_PER_ACTIVITY",
    "EventRow",
    "PhaseData",
    "RunData",
    "RunPlotError",
    "SectionShown",
    "event_rows",
    "phase_data",
    "read_run",
]

#: Sections drawn per activity in the phase plane (evenly spaced over the ticks it drove).
SECTIONS_PER_ACTIVITY = 5


class RunPlotError(ChekhovRunError):
    """A run log (or its artifact) that cannot be drawn; the message names the file."""


@dataclass(frozen=True)
class RunData:
    """A run log read with the artifact it dispatched.

    Attributes:
        log: the log's path.
        report: the JSON report (:meth:`RunReport.to_dict`).
        trace: the per-tick trace (plan coordinates).
        qcp: the artifact.
    """

    log: Path
    report: dict[str, Any]
    trace: RunTrace
    qcp: QualitativeControlPlan


def read_run(log: str | Path, artifact: str | Path | None = None) -> RunData:
    """Read a run log and its artifact (``artifact``, else the path the log records).

    Raises:
        RunPlotError: the log is missing or not a run log, it records no per-tick sections
            (an older runtime's log), or the artifact is missing or is another plan's.
    """
    import h5py

    log = Path(log)
    if not log.is_file():
        raise RunPlotError(f"{log}: no such run log")
    try:
        with h5py.File(log, "r") as f:
            fmt = f.attrs.get("format")
            recorded = str(f.attrs.get("artifact", ""))
        if fmt != LOG_FORMAT:
            raise RunPlotError(f"{log}: not a run log (attribute format is {fmt!r})")
        report, trace = read_log(log)
    except (OSError, KeyError) as exc:
        raise RunPlotError(f"{log}: not a readable run log ({exc})") from None
    if trace.tube is None or trace.step is None:
        raise RunPlotError(
            f"{log}: no datasets tube and step (a log of an older runtime): run it again"
        )
    path = Path(artifact) if artifact is not None else Path(recorded) if recorded else None
    if path is None:
        raise RunPlotError(f"{log}: records no artifact; pass --artifact")
    if not path.is_file():
        raise RunPlotError(f"{log}: its artifact {path} is missing; pass --artifact")
    qcp = load(path)
    if qcp.plan_name != report["plan_name"]:
        raise RunPlotError(
            f"{path}: plan {qcp.plan_name!r}, but the log {log} ran {report['plan_name']!r}"
        )
    _check_fit(log, path, trace, qcp)
    return RunData(log, report, trace, qcp)


def _check_fit(log: Path, path: Path, trace: RunTrace, qcp: QualitativeControlPlan) -> None:
    """Raise unless every (tube, step) the log records is a section of the artifact."""
    assert trace.tube is not None and trace.step is not None
    for col, system in enumerate(trace.systems):
        for index in np.unique(trace.active[:, col]):
            if index < 0:
                continue
            name = trace.activities[int(index)]
            if name not in qcp.activities:
                raise RunPlotError(f"{path}: no activity {name!r}, which the log {log} ran")
            plan = qcp.activities[name]
            rows = (trace.active[:, col] == index) & (trace.tube[:, col] >= 0)
            tubes, steps = trace.tube[rows, col], trace.step[rows, col]
            if len(tubes) and (tubes.max() >= plan.n_tubes or steps.max() > plan.n_steps):
                raise RunPlotError(
                    f"{path}: not the artifact the log {log} ran (activity {name} has "
                    f"{plan.n_tubes} tube(s) and steps 0..{plan.n_steps}; the log uses tube "
                    f"{tubes.max()}, step {steps.max()}, system {system})"
                )


@dataclass(frozen=True)
class SectionShown:
    """One section drawn: the one a tick's margin was measured in.

    Attributes:
        activity: the activity's name.
        tick: the tick's row in the trace.
        time: its time [s].
        left: the time left to the activity's finish [s] (step · Δ).
        polygon: (k, 2) vertices, CCW, plan coordinates [m], [m/s].
        state: (2,) the tick's state (y, y').
        margin: the logged margin of the state in it [m].
    """

    activity: str
    tick: int
    time: float
    left: float
    polygon: np.ndarray
    state: np.ndarray
    margin: float


@dataclass(frozen=True)
class PhaseData:
    """One channel's phase plane.

    Attributes:
        system: the channel.
        time: (n,) tick times [s] where an activity drove it.
        y, yd: (n,) the executed state [m], [m/s].
        margin: (n,) its logged section margin [m] (NaN: none).
        sections: the sections drawn.
        goals: activity name → its plan goal (k, 2).
        fired: (event, time [s], state (2,)) of each fired event that finishes an
            activity of the channel.
        abort: (time [s], state (2,)) when the run aborted on this channel, else None.
    """

    system: str
    time: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    margin: np.ndarray
    sections: tuple[SectionShown, ...]
    goals: dict[str, np.ndarray]
    fired: tuple[tuple[str, float, np.ndarray], ...]
    abort: tuple[float, np.ndarray] | None


def phase_data(run: RunData, system: str, per_activity: int = SECTIONS_PER_ACTIVITY) -> PhaseData:
    """Return what the phase plane of ``system`` shows (``per_activity`` sections each)."""
    trace, qcp = run.trace, run.qcp
    assert trace.tube is not None and trace.step is not None
    col = trace.systems.index(system)
    driven = trace.active[:, col] >= 0
    rows = np.flatnonzero(driven)
    sections: list[SectionShown] = []
    goals: dict[str, np.ndarray] = {}
    dt = qcp.control_period
    for index in np.unique(trace.active[rows, col]):
        name = trace.activities[int(index)]
        plan = qcp.activities[name]
        goals[name] = plan.goal
        ticks = rows[
            (trace.active[rows, col] == index)
            & (trace.tube[rows, col] >= 0)
            & np.isfinite(trace.margin[rows, col])
        ]
        if len(ticks) == 0:
            continue
        chosen = np.unique(np.linspace(0, len(ticks) - 1, per_activity).round().astype(int))
        for i in ticks[chosen]:
            tube, step = int(trace.tube[i, col]), int(trace.step[i, col])
            sections.append(
                SectionShown(
                    activity=name,
                    tick=int(i),
                    time=float(trace.time[i]),
                    left=step * dt,
                    polygon=plan.section(tube, step),
                    state=np.array([trace.y[i, col], trace.yd[i, col]]),
                    margin=float(trace.margin[i, col]),
                )
            )
    finishes = {a.finish: a.name for a in qcp.activities.values() if a.system == system}
    fired = []
    for event in run.report["events"]:
        if event["name"] in finishes and event["time"] is not None:
            i = int(np.argmin(np.abs(trace.time - event["time"])))
            fired.append((event["name"], float(event["time"]), _state(trace, i, col)))
    abort = None
    ab = run.report.get("abort")
    if ab is not None and ab.get("activity") and qcp.activities[ab["activity"]].system == system:
        state = ab.get("state") or [None, None]
        if state[0] is None:
            i = int(np.argmin(np.abs(trace.time - ab["time"])))
            point = _state(trace, i, col)
        else:
            point = np.array(state, dtype=np.float64)
        abort = (float(ab["time"]), point)
    return PhaseData(
        system=system,
        time=trace.time[rows],
        y=trace.y[rows, col],
        yd=trace.yd[rows, col],
        margin=trace.margin[rows, col],
        sections=tuple(sections),
        goals=goals,
        fired=tuple(fired),
        abort=abort,
    )


def _state(trace: RunTrace, i: int, col: int) -> np.ndarray:
    return np.array([trace.y[i, col], trace.yd[i, col]])


def _finite(value: Any, default: float) -> float:
    return default if value is None or not math.isfinite(value) else float(value)


@dataclass(frozen=True)
class EventRow:
    """One event on the timeline (every event of the plan, fired or not).

    Attributes:
        name: the event.
        plan_window: its window in the compiled plan, from the start [s] (±inf: open).
        window: its window when it fired [s] (None: not fired).
        time: when it fired [s] (None: not fired).
        forced, contingent: as in the report.
    """

    name: str
    plan_window: tuple[float, float]
    window: tuple[float, float] | None
    time: float | None
    forced: bool
    contingent: bool


def event_rows(run: RunData) -> list[EventRow]:
    """Return the timeline's rows: every event of the plan in the artifact's order."""
    qcp = run.qcp
    fired = {e["name"]: e for e in run.report["events"]}
    start = qcp.events[0]
    rows = []
    for name in qcp.events:
        e = fired.get(name)
        plan_window = qcp.window(start, name)
        if e is None:
            rows.append(EventRow(name, plan_window, None, None, False, False))
            continue
        lo, hi = e["window"]
        window = (_finite(lo, -math.inf), _finite(hi, math.inf))
        rows.append(
            EventRow(name, plan_window, window, float(e["time"]), e["forced"], e["contingent"])
        )
    return rows
