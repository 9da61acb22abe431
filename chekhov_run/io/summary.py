"""Human-readable summary of a compiled plan (`qsp-compile inspect`, `qcp-run info`)."""

from __future__ import annotations

import math

import numpy as np

from chekhov_run.io.artifact import QualitativeControlPlan

MAX_EDGES_SHOWN = 40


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
    lines = [
        f"plan {qcp.plan_name!r} (format {qcp.format_version}, sha256 {qcp.plan_sha256[:12]})",
        f"control period: {format_seconds(qcp.control_period)} s",
        f"events: {n} (window of each relative to {qcp.events[0]!r})",
    ]
    width = max(len(name) for name in qcp.events)
    start = qcp.events[0]
    for index, name in enumerate(qcp.events):
        lo, hi = qcp.window(start, name)
        rigid = ""
        leader = int(qcp.leaders[index])
        if leader != index:
            rigid = f"  rigid: {qcp.events[leader]} {qcp.offsets[index]:+.6g} s"
        lines.append(f"  {name:<{width}}  {format_window(lo, hi)}{rigid}")
    m = len(qcp.dispatchable_edges)
    finite = int(np.isfinite(qcp.distance).sum()) - n
    lines.append(f"dispatchable edges: {m} kept of {finite} finite bounds in the minimal network")
    shown = qcp.dispatchable_edges if all_edges else qcp.dispatchable_edges[:MAX_EDGES_SHOWN]
    for a, b, w in shown:
        lines.append(f"  t({b}) - t({a}) <= {format_seconds(w)} s")
    if len(shown) < m:
        lines.append(f"  ... {m - len(shown)} more (--all lists them)")
    lines += _contingency_lines(qcp)
    if qcp.activities:
        lines.append(
            f"activities: {len(qcp.activities)}, {qcp.tube_kind} {qcp.tube_method} cross sections "
            "(durations t(finish) - t(start): the plan's window, what the dynamics allow, "
            "the window after propagating both)"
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
                f"{sections} cross sections"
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
