"""Summary of a compiled plan: text for people, JSON for scripts.

``qsp-compile inspect`` and ``qcp-run info`` print it. :func:`describe` is the text;
:func:`summary` the JSON document of ``qsp-compile inspect --format json``, whose schema is
``schemas/inspect.schema.json``. Both give each event's requirement window and, for a plan
with contingent links, the window its dynamically controllable network leaves and its
waits (:meth:`~chekhov_run.io.artifact.QualitativeControlPlan.dc_windows`).
"""

from __future__ import annotations

import math
from typing import Any

from chekhov_run.core.dcnetwork import DCWindow
from chekhov_run.io.artifact import QualitativeControlPlan

MAX_EDGES_SHOWN = 40

#: ``schema`` of the JSON summary; a new number when a field changes meaning or goes.
SUMMARY_SCHEMA = "chekhov-inspect/1"


def format_seconds(value: float) -> str:
    """Format a time bound [s] compactly: ``1.2``, ``-0.5``, ``inf``, ``-inf``."""
    if math.isnan(value):
        return "none"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return f"{value + 0.0:.6g}"  # + 0.0 turns -0.0 into 0.0


def format_window(lo: float, hi: float) -> str:
    """Format a window [s] as ``[lo, hi] s``."""
    return f"[{format_seconds(lo)}, {format_seconds(hi)}] s"


def describe(qcp: QualitativeControlPlan, *, all_edges: bool = False) -> str:
    """Return the summary printed by ``qsp-compile inspect``.

    Args:
        qcp: the loaded plan.
        all_edges: list every dispatchable edge instead of the first
            :data:`MAX_EDGES_SHOWN`.
    """
    n = len(qcp.events)
    windows = qcp.dc_windows()
    start = qcp.events[0]
    if qcp.contingent:
        heading = (
            f"events: {n} (window of each relative to {start!r} from the requirements; DC: "
            "the window dynamic controllability leaves, where the dispatcher runs it)"
        )
    else:
        heading = f"events: {n} (window of each relative to {start!r})"
    lines = [
        f"plan {qcp.plan_name!r} (format {qcp.format_version}, sha256 {qcp.plan_sha256[:12]})",
        f"control period: {format_seconds(qcp.control_period)} s",
        heading,
    ]
    width = max(len(name) for name in qcp.events)
    for index, name in enumerate(qcp.events):
        window = windows[name]
        rigid = ""
        leader = int(qcp.leaders[index])
        if leader != index:
            rigid = f"  rigid: {qcp.events[leader]} {qcp.offsets[index]:+.6g} s"
        dc = f"  DC {_dc_text(window)}" if qcp.contingent else ""
        lines.append(f"  {name:<{width}}  {format_window(*window.requirement)}{dc}{rigid}")
    m = len(qcp.dispatchable_edges)
    lines.append(f"dispatchable edges: {m} (the minimal network)")
    shown = qcp.dispatchable_edges if all_edges else qcp.dispatchable_edges[:MAX_EDGES_SHOWN]
    for a, b, w in shown:
        lines.append(f"  t({b}) - t({a}) <= {format_seconds(w)} s")
    if len(shown) < m:
        lines.append(f"  ... {m - len(shown)} more (--all lists them)")
    lines += _contingency_lines(qcp)
    if qcp.activities:
        shapes = len({act.shape for act in qcp.activities.values()})
        lines.append(
            f"activities: {len(qcp.activities)}, {qcp.tube_kind} {qcp.tube_method} cross sections "
            f"in {shapes} stored tube shape{'' if shapes == 1 else 's'} "
            "(durations t(finish) - t(start): the plan's window, what the dynamics allow, "
            "the window after propagating both; shape: the stored tubes, moved by the shift)"
        )
        width = max(len(name) for name in qcp.activities)
        for name, act in qcp.activities.items():
            sections = act.n_tubes * (act.n_steps + 1)
            chain = f" -> {act.successor}" if act.successor else ""
            lines.append(
                f"  {name:<{width}}  {act.system}: {act.start} -> {act.finish}{chain}; "
                f"plan {format_window(*act.plan_window)}, dynamics "
                f"{format_window(*act.dynamics_window)}, controllable "
                f"{format_window(*act.controllable_window)}; {act.n_tubes} tube(s), "
                f"{sections} cross sections, shape {act.shape}"
                + (f" shifted {act.shift:+.6g} m" if act.shift else "")
            )
            if not math.isnan(act.joint_window[0]):
                lines.append(
                    f"  {'':<{width}}  with {act.successor}: together "
                    f"{format_window(*act.joint_window)}"
                )
            if act.note:
                lines.append(f"  {'':<{width}}  note: {act.note}")
    return "\n".join(lines)


def _contingency_lines(qcp: QualitativeControlPlan) -> list[str]:
    """The contingent links and the waits in words (nothing when the plan has no link)."""
    if not qcp.contingent:
        return []
    lines = [
        f"contingent links: {len(qcp.contingent)} (the world picks when; dynamically "
        f"controllable with {len(qcp.waits)} wait(s) and {len(qcp.dc_edges)} edges)"
    ]
    for link in qcp.contingent:
        if link.prediction is None:
            seen = "observed when it happens"
        else:
            seen = (
                f"predicted {format_seconds(link.lead)} s ahead within "
                f"±{format_seconds(link.accuracy)} s ({link.prediction!r})"
            )
        lines.append(
            f"  {link.to_event} happens {format_seconds(link.lo)} to "
            f"{format_seconds(link.hi)} s after {link.from_event} "
            f"(constraints[{link.constraint}]), {seen}"
        )
    for wait in qcp.waits:
        lines.append(f"  wait: {wait.describe()}")
    return lines


def _dc_text(w: DCWindow) -> str:
    """``[5, 8] s``, ``[1.5, 2.5] s, the world picks``, ``[1.5, 2.9] s; waits for ...``."""
    text = format_window(*w.dc)
    if w.contingent:
        return text + ", the world picks"
    if w.waits:
        text += "; " + "; ".join(wait.describe() for wait in w.waits)
    return text


def _bound(value: float) -> float | None:
    """A bound [s] for JSON: None where unbounded or undefined (JSON has no inf, NaN)."""
    return value + 0.0 if math.isfinite(value) else None


def _pair(window: tuple[float, float]) -> list[float | None]:
    return [_bound(window[0]), _bound(window[1])]


def _foothold_name(qcp: QualitativeControlPlan, index: int) -> str | None:
    """The name of foothold ``index`` (a row of ``footholds/``), ``None`` for -1."""
    return None if index < 0 else qcp.footholds[index].name


def summary(qcp: QualitativeControlPlan) -> dict[str, Any]:
    """Return the machine-readable summary (``qsp-compile inspect --format json``).

    The document ``schemas/inspect.schema.json`` describes: the plan, its events with their
    requirement and DC windows [s from ``events[0]``, ``null`` where unbounded] and waits,
    its contingent links, its activities with their duration windows and foothold frames,
    its foothold regions [m, offsets from the nominal landing]. Keys and order are
    fixed; the same artifact gives the same document.
    """
    windows = qcp.dc_windows()
    events = []
    for index, name in enumerate(qcp.events):
        w = windows[name]
        leader = int(qcp.leaders[index])
        events.append(
            {
                "name": name,
                "requirement": _pair(w.requirement),
                "dc": _pair(w.dc),
                "contingent": w.contingent,
                "waits": [
                    {
                        "release": wait.release,
                        "anchor": wait.anchor,
                        "delay": wait.delay,
                        "until": _bound(wait.until),
                    }
                    for wait in w.waits
                ],
                "rigid": None
                if leader == index
                else {"leader": qcp.events[leader], "offset": float(qcp.offsets[index])},
            }
        )
    links = [
        {
            "constraint": link.constraint,
            "from": link.from_event,
            "to": link.to_event,
            "min": link.lo,
            "max": link.hi,
            "lead": _bound(link.lead),
            "accuracy": _bound(link.accuracy),
            "prediction": link.prediction,
        }
        for link in qcp.contingent
    ]
    activities = [
        {
            "name": name,
            "system": act.system,
            "start": act.start,
            "finish": act.finish,
            "successor": act.successor,
            "plan_window": _pair(act.plan_window),
            "dynamics_window": _pair(act.dynamics_window),
            "controllable_window": _pair(act.controllable_window),
            "joint_window": None if math.isnan(act.joint_window[0]) else _pair(act.joint_window),
            "tubes": act.n_tubes,
            "cross_sections": act.n_tubes * (act.n_steps + 1),
            "shape": act.shape,
            "shift": act.shift,
            "foothold": _foothold_name(qcp, act.foothold),
            "widened_by": _foothold_name(qcp, act.region_of),
            "note": act.note or None,
        }
        for name, act in qcp.activities.items()
    ]
    footholds = [
        {
            "name": f.name,
            "landing": f.landing,
            "region": {"x": list(f.region[0]), "y": list(f.region[1])},
            "region_asked": {"x": list(f.region_asked[0]), "y": list(f.region_asked[1])},
            "nominal": [None if math.isnan(v) else v for v in f.nominal],
            "swing": list(f.swing),
            "note": f.note or None,
        }
        for f in qcp.footholds
    ]
    return {
        "schema": SUMMARY_SCHEMA,
        "plan": qcp.plan_name,
        "format_version": qcp.format_version,
        "plan_sha256": qcp.plan_sha256,
        "control_period": qcp.control_period,
        "start": qcp.events[0],
        "events": events,
        "dispatchable_edges": len(qcp.dispatchable_edges),
        "contingent_links": links,
        "activities": activities,
        "footholds": footholds,
        "tube_kind": qcp.tube_kind,
        "tube_method": qcp.tube_method,
    }
