"""The figures of ``qcp-run plot`` (matplotlib, Agg): phase planes, the timeline, margins.

Each ``draw_*`` returns the figure (its axes' transforms map data to the saved PNG's
pixels: figures are saved at :data:`DPI` without cropping).
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from chekhov_run.runplot.data import PhaseData, RunData, event_rows  # noqa: E402

__all__ = [
    "ABORT_COLOUR",
    "DPI",
    "TRAJECTORY_COLOUR",
    "draw_margins",
    "draw_phase",
    "draw_timeline",
]

DPI = 100  # [dots per inch] of every PNG
TRAJECTORY_COLOUR = "#d62728"  # the executed state (red)
ABORT_COLOUR = "#000000"  # the abort's marker and line (black)
SECTION_MAP = "viridis"  # sections coloured by time left
SECTION_ALPHA = 0.35
RETIMING_COLOUR = "#9467bd"  # re-timing arrows (purple)
LABELS = 4  # at most this many goals and events named in a phase plane (a walk has dozens)


def draw_phase(phase: PhaseData) -> Figure:
    """Draw one channel's executed (y, y') over the sections it was steered through."""
    fig = plt.figure(figsize=(7.0, 5.5), dpi=DPI)
    ax = fig.add_axes((0.11, 0.1, 0.72, 0.8))
    cax = fig.add_axes((0.86, 0.1, 0.03, 0.8))
    lefts = [s.left for s in phase.sections] or [0.0]
    norm = matplotlib.colors.Normalize(0.0, max(max(lefts), 1e-9))
    cmap = matplotlib.colormaps[SECTION_MAP]
    # Longest time left first: the sections near the goal are drawn on top.
    shown = sorted(phase.sections, key=lambda s: -s.left)
    polys = [s.polygon for s in shown if len(s.polygon) >= 3]
    colours = [cmap(norm(s.left)) for s in shown if len(s.polygon) >= 3]
    if polys:
        ax.add_collection(
            PolyCollection(
                polys, facecolors=colours, edgecolors=colours, alpha=SECTION_ALPHA, linewidths=1
            )
        )
    for name, goal in phase.goals.items():
        if len(goal) >= 3:
            closed = np.vstack([goal, goal[:1]])
            ax.plot(closed[:, 0], closed[:, 1], "k--", lw=1.2)
            if len(phase.goals) <= LABELS:
                ax.annotate(f"goal {name}", closed[0], fontsize=7)
    ax.plot(phase.y, phase.yd, "-", color=TRAJECTORY_COLOUR, lw=1.8, label="executed (y, y')")
    for s in shown:
        ax.plot(*s.state, "o", color=cmap(norm(s.left)), mec=TRAJECTORY_COLOUR, ms=6)
    for name, _, state in phase.fired:
        ax.plot(*state, "*", color="#ff7f0e", mec="k", ms=13)
        if len(phase.fired) <= LABELS:
            ax.annotate(
                name, (state[0], state[1]), xytext=(5, 5), textcoords="offset points", fontsize=8
            )
    if phase.abort is not None:
        t, state = phase.abort
        ax.plot(*state, "X", color=ABORT_COLOUR, ms=12, label=f"abort at {t:.2f} s")
    if not len(phase.time):
        ax.text(
            0.5,
            0.5,
            f"no activity drove {phase.system} in this run\n(it ended before the first one began)",
            transform=ax.transAxes,
            ha="center",
            va="center",
        )
    lo, hi = phase_view(phase)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel(f"{phase.system}: y [m]")
    ax.set_ylabel("y' [m/s]")
    ax.set_title(
        f"{phase.system}: the executed state over the sections it was steered through\n"
        "(filled: the section of the tick at the dots, coloured by time left; stars: events)",
        fontsize=9,
    )
    if len(phase.time) or phase.abort is not None:
        ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    if phase.sections:
        bar = fig.colorbar(matplotlib.cm.ScalarMappable(norm, cmap), cax=cax)
        bar.set_label("time left to the activity's finish [s]")
    else:  # no section drawn: a scale of nothing would read 0 to 1e-9 s
        cax.set_visible(False)
    return fig


def phase_view(phase: PhaseData, pad: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """Return the phase plane's view (lower, upper corner): the trajectory and the goals.

    Sections can reach far beyond where the state went; the view is the executed states,
    the goals and the abort's state, padded by ``pad`` of the span on each side; a channel
    with none of them (no activity drove it before the run ended) gets the unit view,
    y ∈ [−1, 1] m, y' ∈ [−1, 1] m/s.
    """
    points = [np.column_stack([phase.y, phase.yd])]
    points += [g for g in phase.goals.values() if len(g)]
    if phase.abort is not None:
        points.append(phase.abort[1][None, :])
    every = np.vstack(points)
    every = every[np.all(np.isfinite(every), axis=1)]
    if not len(every):
        return np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    lo, hi = every.min(axis=0), every.max(axis=0)
    span = np.maximum(hi - lo, 1e-3)
    return lo - pad * span, hi + pad * span


def timeline_limits(run: RunData) -> tuple[float, float]:
    """Return the timeline's time axis [s]: the start to past the run and finite windows."""
    ends = [run.report["time"]]
    for row in event_rows(run):
        ends += [w for w in row.plan_window if math.isfinite(w)]
    return -0.05 * max(ends), 1.05 * max(ends)


def draw_timeline(run: RunData) -> Figure:
    """Draw every event: plan window, window when fired, fire time, re-timings, the abort."""
    rows = event_rows(run)
    lo, hi = timeline_limits(run)
    tall = 1.2 + 0.32 * len(rows)  # [in]: 0.7 below the rows, 0.5 above
    fig = plt.figure(figsize=(10.0, tall), dpi=DPI)
    ax = fig.add_axes((0.2, 0.7 / tall, 0.77, 0.32 * len(rows) / tall))
    y_of = {row.name: i for i, row in enumerate(rows)}

    def clip(a: float, b: float) -> tuple[float, float]:
        return max(a, lo), min(b, hi)

    for i, row in enumerate(rows):
        a, b = clip(*row.plan_window)
        ax.barh(
            i, b - a, left=a, height=0.7, color="#c7c7c7", label="plan window" if i == 0 else None
        )
        if i == 0:  # the legend's entries, whatever the first rows hold
            ax.barh(0, 0, color="#1f77b4", label="window when it fired")
            ax.plot([], [], "o", color="#ff7f0e", mec="k", label="fired (v: forced)")
        if row.window is not None and not all(math.isinf(w) for w in row.window):
            a, b = clip(*row.window)
            ax.barh(
                i,
                b - a,
                left=a,
                height=0.35,
                color="#1f77b4",
            )
        if row.time is not None:
            marker = "v" if row.forced else "D" if row.contingent else "o"
            ax.plot(row.time, i, marker, color="#ff7f0e", mec="k", ms=7)
            note = " forced" if row.forced else " (the world's)" if row.contingent else ""
            ax.annotate(
                f"{row.time:.2f} s{note}",
                (row.time, i),
                xytext=(6, -3),
                textcoords="offset points",
                fontsize=7,
            )
    by_event: dict[str, list[dict[str, Any]]] = {}
    for r in run.report["retimings"]:
        if r["event"] in y_of:
            by_event.setdefault(r["event"], []).append(r)
    for event, retimings in by_event.items():
        i = y_of[event]
        for r in retimings:
            ax.annotate(
                "",
                (r["new"], i + 0.3),
                (r["old"], i + 0.3),
                arrowprops={"arrowstyle": "->", "color": RETIMING_COLOUR, "lw": 1.5},
            )
        r = retimings[-1]  # one label per event: the last re-timing, and how many
        many = f"{len(retimings)} re-timings, the last " if len(retimings) > 1 else "re-timed "
        ax.annotate(
            f"{many}at {r['time']:.2f} s: {r['old']:.2f} -> {r['new']:.2f} s, "
            f"{r['reason']} ({r['margin'] * 1e3:.3g} mm)",
            (max(r["old"], r["new"]), i + 0.3),
            xytext=(6, -2),
            textcoords="offset points",
            fontsize=7,
            color=RETIMING_COLOUR,
        )
    for p in run.report.get("predictions") or []:
        if p["event"] in y_of and p["predicted"] is not None:
            i = y_of[p["event"]]
            ax.errorbar(
                p["predicted"],
                i - 0.3,
                xerr=p["accuracy"] or 0.0,
                fmt="s",
                color="#2ca02c",
                ms=4,
                capsize=3,
            )
            ax.annotate(
                f"predicted {p['predicted']:.2f} ± {p['accuracy'] * 1e3:g} ms at {p['made']:.2f} s",
                (p["predicted"], i - 0.3),
                xytext=(-8, -3),
                textcoords="offset points",
                ha="right",
                fontsize=6,
                color="#2ca02c",
            )
    ab = run.report.get("abort")
    if ab is not None:
        where = ab.get("activity") or ab.get("event") or ""
        margin = ab.get("margin")
        text = f"abort {ab['time']:.2f} s {where}"
        if margin is not None and math.isfinite(margin):
            text += f", margin {margin * 1e3:.3g} mm"
        ax.axvline(ab["time"], color=ABORT_COLOUR, lw=2.0, label=text)
    ax.set_yticks(range(len(rows)), [row.name for row in rows], fontsize=8)
    ax.set_ylim(len(rows) - 0.4, -0.6)
    ax.set_xlim(lo, hi)
    ax.set_xlabel("time from the start [s]")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(loc="lower right", fontsize=7)
    ax.set_title(
        f"plan {run.report['plan_name']!r} on the {run.report['plant']}: "
        f"{run.report['status']} at {run.report['time']:.2f} s",
        fontsize=9,
    )
    return fig


def draw_margins(run: RunData) -> Figure:
    """Draw each channel's section margin over time [mm], zero marked."""
    trace = run.trace
    m = len(trace.systems)
    if m == 0:  # a timing-only plan: no channel, no margin
        fig = plt.figure(figsize=(9.0, 1.5), dpi=DPI)
        fig.text(0.5, 0.5, "no channels: the plan has no activities", ha="center")
        return fig
    fig, axes = plt.subplots(
        m, 1, figsize=(9.0, 1.0 + 1.6 * m), dpi=DPI, sharex=True, squeeze=False
    )
    ab = run.report.get("abort")
    for col, (ax, system) in enumerate(zip(axes[:, 0], trace.systems, strict=True)):
        ax.plot(trace.time, trace.margin[:, col] * 1e3, color=TRAJECTORY_COLOUR, lw=1.2)
        ax.axhline(0.0, color="k", lw=1.0)
        if ab is not None:
            ax.axvline(ab["time"], color=ABORT_COLOUR, lw=1.5, ls="--")
        ax.set_ylabel(f"{system}\nmargin [mm]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title(
        "each channel's margin in the section in force (< 0: outside; dashed: the abort)",
        fontsize=9,
    )
    tall = 1.0 + 1.6 * m  # [in]
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.6 / tall, top=1 - 0.4 / tall, hspace=0.15)
    return fig
