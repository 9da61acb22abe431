"""Run logs of the dispatcher: the per-tick trace to HDF5, the report to JSON, a summary."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from chekhov_run.dispatch.records import RunReport, RunTrace
from chekhov_run.io.atomic import atomic_output
from chekhov_run.io.summary import format_seconds, format_window

__all__ = [
    "LOG_FORMAT",
    "LOG_FORMAT_VERSION",
    "read_log",
    "resources_line",
    "summarize",
    "write_log",
    "write_report",
]

LOG_FORMAT = "chekhov-run-log"
LOG_FORMAT_VERSION = 1


def _atomic(path: Path, write: Any) -> None:
    """Write through a temporary file in the same folder, then rename (no half files)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path) as tmp:
        write(tmp)


def write_report(path: str | Path, report: RunReport) -> None:
    """Write the report as JSON (NaN and inf as null).

    Args:
        path: the ``.json`` file.
        report: the run's report.
    """
    _atomic(Path(path), lambda tmp: write_json(tmp, report.to_dict()))


def write_json(path: Path, data: object) -> None:
    """Write ``data`` as indented JSON, streamed to ``path``.

    A long run's report (a thousand-step walk: 10 MB of text) is never held as one
    string, nor as the encoder's millions of pieces (36 MB of the peak at 1000 steps).
    """
    with path.open("w", encoding="utf-8") as out:
        json.dump(data, out, indent=2)
        out.write("\n")


def write_log(path: str | Path, report: RunReport, trace: RunTrace) -> None:
    """Write the per-tick trace and the report to HDF5.

    Layout: attributes ``format`` (``chekhov-run-log``), ``format_version``, ``plan_name``,
    ``status``, ``plant``, ``control_period`` [s], ``fell`` (bool), ``fall_time`` and
    ``abort_lead`` [s] (NaN: did not fall, or no abort), ``recovered`` (only after an
    abort), ``overruns``, ``overrun_max`` and ``tick_budget`` [s] (ticks whose dispatcher
    work exceeded the budget, the largest excess, the budget), ``startup_time`` [s] (the
    dispatcher's construction to its first tick), ``peak_rss`` [MB] (the process's peak
    resident memory), ``tick_time_mean`` and ``tick_time_max`` [s], and ``report`` (the
    JSON report);
    datasets ``time`` (n,) [s], ``y``, ``yd``, ``y_set``, ``yd_set`` (n, m) in plan
    coordinates [m], [m/s], ``margin`` (n, m) the section margin [m], ``active`` (n, m)
    (index into ``activities``, −1: none),
    ``tick_time`` (n,) [s], ``systems`` (m,), ``activities``, ``origin`` (m,) [m],
    ``tube`` and ``step`` (n, m) the section ``margin`` is measured in (tube index and
    ticks left, −1: none; absent in logs of older runtimes), attribute ``artifact`` (the
    dispatched artifact's path, when known); group
    ``events`` with ``name``, ``time``, ``lb``, ``ub`` [s], ``forced``, ``contingent``
    (the world's events, observed, not fired); group ``predictions`` (plans with
    predicted contingent events) with ``event``, ``time`` (its prediction event),
    ``noticed``, ``made``, ``predicted``, ``accuracy``, ``actual`` [s] (NaN: not yet);
    group ``landings`` (plans with foothold regions) with ``foothold``, ``event``,
    ``time`` [s], ``offset``, ``measured``, ``total``, ``tolerance`` (k, 2) [m] along
    (x, y) and ``inside`` (:class:`~chekhov_run.dispatch.records.LandingRecord`).

    Args:
        path: the ``.h5`` file.
        report: the run's report.
        trace: the run's trace.
    """
    text = json.dumps(report.to_dict())

    def write(tmp: Path) -> None:
        import h5py  # only when a log is written: `qcp-run --help` stays fast

        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = LOG_FORMAT
            f.attrs["format_version"] = LOG_FORMAT_VERSION
            f.attrs["plan_name"] = report.plan_name
            f.attrs["status"] = report.status
            f.attrs["plant"] = report.plant
            f.attrs["control_period"] = report.control_period
            f.attrs["fell"] = report.fell
            for name in ("fall_time", "abort_lead"):
                value = getattr(report, name)
                f.attrs[name] = math.nan if value is None else value
            if report.recovered is not None:
                f.attrs["recovered"] = report.recovered
            f.attrs["overruns"] = report.overruns
            f.attrs["overrun_max"] = report.overrun_max
            f.attrs["tick_budget"] = report.tick_budget
            for name in ("startup_time", "peak_rss", "tick_time_mean", "tick_time_max"):
                f.attrs[name] = getattr(report, name)
            f.attrs["report"] = text
            strings = h5py.string_dtype()
            f.create_dataset("time", data=trace.time)
            for name in ("y", "yd", "y_set", "yd_set", "margin", "active", "tube", "step"):
                if getattr(trace, name) is not None:
                    f.create_dataset(name, data=getattr(trace, name), compression="gzip")
            if trace.artifact:
                f.attrs["artifact"] = str(Path(trace.artifact).resolve())
            f.create_dataset("tick_time", data=trace.tick_time)
            f.create_dataset("systems", data=list(trace.systems), dtype=strings)
            f.create_dataset("activities", data=list(trace.activities), dtype=strings)
            f.create_dataset(
                "origin", data=np.array([report.origin.get(s, 0.0) for s in trace.systems])
            )
            g = f.create_group("events")
            g.create_dataset("name", data=[e.name for e in report.events], dtype=strings)
            g.create_dataset("time", data=np.array([e.time for e in report.events]))
            g.create_dataset("lb", data=np.array([e.window[0] for e in report.events]))
            g.create_dataset("ub", data=np.array([e.window[1] for e in report.events]))
            g.create_dataset("forced", data=np.array([e.forced for e in report.events]))
            g.create_dataset("contingent", data=np.array([e.contingent for e in report.events]))
            if report.landings:
                lg = f.create_group("landings")
                lg.create_dataset(
                    "foothold", data=[r.foothold for r in report.landings], dtype=strings
                )
                lg.create_dataset("event", data=[r.event for r in report.landings], dtype=strings)
                lg.create_dataset("time", data=np.array([r.time for r in report.landings]))
                for field in ("offset", "measured", "total", "tolerance"):
                    values = [getattr(r, field) for r in report.landings]
                    lg.create_dataset(field, data=np.array(values, dtype=np.float64))
                lg.create_dataset("inside", data=np.array([r.inside for r in report.landings]))
            if report.predictions:
                p = f.create_group("predictions")
                p.create_dataset("event", data=[r.event for r in report.predictions], dtype=strings)
                for field in ("time", "noticed", "made", "predicted", "accuracy", "actual"):
                    values = [getattr(r, field) for r in report.predictions]
                    p.create_dataset(field, data=np.array(values, dtype=np.float64))

    _atomic(Path(path), write)


def read_log(path: str | Path) -> tuple[dict[str, Any], RunTrace]:
    """Read a run log written by :func:`write_log`.

    Args:
        path: the ``.h5`` file.

    Returns:
        The JSON report as a dict, and the trace.
    """
    import h5py

    with h5py.File(path, "r") as f:
        report = json.loads(str(f.attrs["report"]))
        trace = RunTrace(
            time=np.array(f["time"]),
            systems=tuple(f["systems"].asstr()[:]),
            y=np.array(f["y"]),
            yd=np.array(f["yd"]),
            y_set=np.array(f["y_set"]),
            yd_set=np.array(f["yd_set"]),
            margin=np.array(f["margin"]),
            active=np.array(f["active"]),
            activities=tuple(f["activities"].asstr()[:]),
            tick_time=np.array(f["tick_time"]),
            tube=np.array(f["tube"]) if "tube" in f else None,
            step=np.array(f["step"]) if "step" in f else None,
            artifact=str(f.attrs.get("artifact", "")),
        )
    return report, trace


MAX_EVENTS = 12  # lines of events in the summary before eliding the middle
MAX_ACTIVITIES = 12


def _elide(items: list[Any], limit: int, keep: Any) -> list[Any]:
    """Return ``items``, or its first and last few plus those ``keep`` marks.

    A None stands where some were left out (a ten-step walk stays on one screen).
    """
    if len(items) <= limit:
        return items
    head, tail = limit // 2, limit // 4
    out: list[Any] = []
    for i, item in enumerate(items):
        if i < head or i >= len(items) - tail or keep(item):
            out.append(item)
        elif out and out[-1] is not None:
            out.append(None)
    return out


def resources_line(report: RunReport) -> str:
    """Return the run's costs in one line: start-up, peak memory, ticks and overruns."""
    prefetch = (
        f", {report.prefetch_time_max * 1e3:.2f} ms at most preparing between ticks"
        if report.prefetch_time_max > 0
        else ""
    )
    return (
        f"resources: start-up {report.startup_time:.3f} s, peak RSS {report.peak_rss:.0f} MB, "
        f"tick {report.tick_time_mean * 1e6:.0f} us mean / {report.tick_time_max * 1e6:.0f} us "
        f"max, {report.overruns} overrun(s) of the {report.tick_budget * 1e3:g} ms "
        f"budget{prefetch}"
    )


def landings_line(report: RunReport) -> str:
    """Return the landings of foothold regions in one line: how many in their regions.

    ``landings: 10 in their regions, largest offset 3.1 cm y at foothold_4`` (the
    offsets the dispatcher chose; the swing foot landed within its goal's tolerance of
    them), then any landing outside its region, how often the choice moved and how many
    double-support ticks the dispatcher coupled into the two soles.
    """
    inside = [r for r in report.landings if r.inside]
    largest = max(
        (
            (abs(v), axis, r)
            for r in report.landings
            for v, axis in zip(r.offset, "xy", strict=True)
        ),
        key=lambda item: item[0],
        default=None,
    )
    text = f"landings: {len(inside)} in their regions"
    if len(inside) != len(report.landings):
        outside = [r.foothold for r in report.landings if not r.inside]
        text += f", {len(outside)} outside ({', '.join(outside)})"
    if largest is not None and largest[0] > 0.0:
        value, axis, record = largest
        signed = record.offset["xy".index(axis)]
        text += f", largest offset {signed * 100:+.1f} cm {axis} at {record.foothold}"
    elif largest is not None:
        text += ", every one at its nominal point"
    moved = sum(r.moves for r in report.landings)
    if moved:
        text += f"; the choice moved {moved} time(s)"
    if report.stance_couplings:
        text += f"; {report.stance_couplings} double-support tick(s) coupled into the soles"
    return text


def summarize(report: RunReport) -> str:
    """Return a one-screen summary: outcome, event times against their windows, costs."""
    lines = [
        f"plan {report.plan_name!r} on the {report.plant}: {report.status.upper()} at "
        f"t = {report.time:.3f} s ({report.ticks} ticks of {report.control_period * 1e3:g} ms)",
    ]
    if report.abort is not None:
        ab = report.abort
        where = (
            f"activity {ab.activity}" if ab.activity else f"event {ab.event}" if ab.event else ""
        )
        state = ""
        if not math.isnan(ab.state[0]):
            state = f", state (y, y') = ({ab.state[0]:+.4f} m, {ab.state[1]:+.4f} m/s)"
        at = f", {where}{state}" if where else state
        lines.append(f"abort at {ab.time:.3f} s{at}: {ab.message}")
    rec = report.recovery
    if rec is not None and not rec.support:
        lines.append(
            f"after the abort: {rec.duration:.2f} s with the last setpoints held (the plant "
            "has no feet to stand on)"
        )
    elif rec is not None:
        outcome = "stood (recovered)" if rec.recovered else "did not stand"
        lines.append(
            f"after the abort (--on-abort {rec.policy}): {rec.duration:.2f} s, {outcome}; "
            f"{rec.support or 'no'} support, CM speed {rec.cm_speed * 1e3:.0f} mm/s at the end"
        )
        for k, st in enumerate(rec.steps, 1):
            landed = (
                "did not land"
                if st.touchdown is None or st.landed is None
                else f"landed at {st.touchdown:.3f} s at "
                f"({st.landed[0]:+.3f}, {st.landed[1]:+.3f}) m"
            )
            kind = {0: "", 1: ", crossing in front", -1: ", crossing behind"}[st.cross]
            lines.append(
                f"  capture step {k}: {st.foot} foot lifted at {st.lift_off:.3f} s{kind} for "
                f"{st.duration:.2f} s, capture point ({st.capture_point[0]:+.3f}, "
                f"{st.capture_point[1]:+.3f}) m, sent to ({st.target[0]:+.3f}, "
                f"{st.target[1]:+.3f}) m, {landed}"
            )
    if report.fall_time is not None:
        lead = ""
        if report.abort_lead is not None:
            lead = f", {report.abort_lead:+.3f} s after the abort (abort lead)"
        lines.append(f"FELL at {report.fall_time:.3f} s{lead}")
    lines.append("events (time, window when it fired, window in the compiled plan):")
    width = max((len(e.name) for e in report.events), default=5)
    shown = _elide(list(report.events), MAX_EVENTS, keep=lambda e: e.forced)
    for e in shown:
        if e is None:
            lines.append(f"  ... {len(report.events) - len(shown) + 1} more, none forced")
            continue
        mark = "  FORCED" if e.forced else "  (the world's: observed)" if e.contingent else ""
        lines.append(
            f"  {e.name:<{width}}  {format_seconds(e.time):>6} s  in {format_window(*e.window)}"
            f"  (plan {format_window(*e.static_window)}){mark}"
        )
    for guess in report.predictions:
        actual = (
            "not yet"
            if math.isnan(guess.actual)
            else f"{guess.actual:.3f} s ({guess.error * 1e3:+.1f} ms)"
        )
        lines.append(
            f"predicted {guess.event} at {guess.predicted:.3f} s ± {guess.accuracy * 1e3:g} ms "
            f"(made at {guess.made:.3f} s, counted from {guess.time:.3f} s); happened {actual}"
        )
    if report.landings:
        lines.append(landings_line(report))
    ran = [a for a in report.activities if not math.isnan(a.start_time)]
    if ran:
        lines.append("activities (duration: chosen at start -> actual; tube; QPs):")
        width = max(len(a.name) for a in ran)
        listed = _elide(ran, MAX_ACTIVITIES, keep=lambda a: bool(a.retimings))
        for a in listed:
            if a is None:
                lines.append(f"  ... {len(ran) - len(listed) + 1} more, not re-timed")
                continue
            actual = "running" if math.isnan(a.duration) else f"{a.duration:.2f} s"
            retimed = f", {a.retimings} re-timing(s)" if a.retimings else ""
            lines.append(
                f"  {a.name:<{width}}  {a.initial_duration:.2f} s -> {actual}; tube "
                f"{a.initial_tube}->{a.tube}; {a.qp_solves} QP(s){retimed}"
            )
    for r in report.retimings:
        lines.append(
            f"re-timed {r.event} at {r.time:.2f} s: {r.old:.2f} -> {r.new:.2f} s "
            f"({r.cause}: {r.reason}, margin {r.margin * 1e3:.3g} mm)"
        )
    lines.append(
        f"dispatcher: {report.tick_time_mean * 1e6:.0f} us/tick mean, "
        f"{report.tick_time_max * 1e3:.2f} ms max; {report.qp_solves} QP solves, "
        f"{report.qp_time_median * 1e6:.0f} us median; {len(report.retimings)} re-timing(s)"
    )
    if report.overruns:
        lines.append(
            f"overruns: {report.overruns} tick(s) over the {report.tick_budget * 1e3:g} ms "
            f"budget, the worst by {report.overrun_max * 1e3:.2f} ms (counted: the ticks "
            "kept their times)"
        )
    lines.append(resources_line(report))
    if report.plant_time_total > 0:
        simulated = report.ticks * report.control_period
        wall = report.plant_time_total + report.tick_time_mean * report.ticks
        lines.append(
            f"plant: {report.plant_time_total:.2f} s wall for {simulated:.2f} s simulated; "
            f"real-time factor {simulated / wall:.2f} (dispatcher included)"
        )
    return "\n".join(lines)
