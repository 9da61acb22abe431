"""The sections an activity may start in, per successor duration or total duration (Fig. 11)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from chekhov_compile.plot.common import (
    _CMAP,
    _DEFAULT_DPI,
    _FILL_ALPHA,
    _START_COLOUR,
    _START_ZOOM,
    _activity,
    _check_output,
    _contains,
    _every_nth,
    _extent,
    _figure,
    _fmt_window,
    _padded,
    _save,
    _served,
    _span,
    _start_region,
)
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


def _initial_items(a: ActivityPlan) -> tuple[list[tuple[int, int, float]], str, str]:
    """Return the start-of-activity sections to draw, the colour label and a caption.

    Each item is (tube, step, colour value). With fan-out: every tube's section at the
    shortest allowed total duration, coloured by the shortest successor duration the tube
    serves. With one tube: the sections at (every n-th of) the allowed total durations,
    coloured by that duration. Without allowed durations, the plan window stands in.
    """
    allowed = np.flatnonzero(a.allowed).tolist()
    if not allowed:
        lo, hi = a.plan_window
        allowed = [k for k in range(a.n_steps + 1) if lo - 1e-9 <= a.durations[k] <= hi + 1e-9]
        which = f"no duration is allowed by the dynamics; plan window {_fmt_window(a.plan_window)}"
    else:
        which = f"allowed durations {_fmt_window(a.controllable_window)}"
    if not allowed:
        raise ValueError(
            f"activity {a.name}: no total duration to draw (no allowed duration and the plan "
            f"window {_fmt_window(a.plan_window)} holds no multiple of "
            f"{a.control_period:g} s up to {a.durations[-1]:g} s)"
        )
    if a.n_tubes > 1:
        k = allowed[0]
        items = []
        for t in range(a.n_tubes):
            served = _served(a, t)
            items.append((t, k, served[0] if served else math.nan))
        caption = (
            f"start sections for a {a.durations[k]:g} s {a.name} (shortest of its {which}), "
            f"one per duration of {a.successor}"
        )
        return items, f"duration of {a.successor} [s] (shortest served)", caption
    items = [(0, k, float(a.durations[k])) for k in _every_nth(allowed)]
    caption = f"start sections over its {which}"
    return items, f"duration of {a.name} [s]", caption


def _controllable_steps(a: ActivityPlan, tube: int, region: np.ndarray) -> list[int]:
    """Return the steps whose section of ``tube`` contains ``region`` (Theorem 1)."""
    return [
        k
        for k in range(a.n_steps + 1)
        if len(a.section(tube, k)) >= 3 and _contains(a.section(tube, k), region)
    ]


def _runs(steps: Sequence[int]) -> list[tuple[int, int]]:
    """Return the maximal runs (first, last) of consecutive integers in sorted ``steps``."""
    runs: list[tuple[int, int]] = []
    for k in steps:
        if runs and k == runs[-1][1] + 1:
            runs[-1] = (runs[-1][0], k)
        else:
            runs.append((k, k))
    return runs


def _draw_durations(
    ax: Axes,
    a: ActivityPlan,
    region: np.ndarray,
    region_label: str,
    colour_of: Callable[[int, int], tuple[float, float, float, float]],
    marked: float | None,
) -> None:
    """Draw, per tube, the total durations whose start section contains ``region``."""
    half = 0.5 * a.control_period
    for t in range(a.n_tubes):
        steps = _controllable_steps(a, t, region)
        ax.broken_barh(
            [(a.durations[k] - half, a.control_period) for k in steps],
            (t - 0.4, 0.8),
            facecolors=[colour_of(t, k) for k in steps],
        )
    # The compiler's own result on top, to compare with the rows: it is the union over
    # the tubes, and for a chained start region it already accounts for the fan-out.
    ax.broken_barh(
        [
            (a.durations[first] - half, (last - first + 1) * a.control_period)
            for first, last in _runs(np.flatnonzero(a.allowed).tolist())
        ],
        (a.n_tubes - 0.2, 0.4),
        facecolors="black",
        label="allowed by the dynamics",
    )
    lo, hi = a.plan_window
    if math.isfinite(lo) and math.isfinite(hi):
        ax.axvspan(lo, hi, color="0.85", zorder=0, label=f"plan window [{lo:g}, {hi:g}] s")
    if marked is not None:
        ax.axvline(marked, color="black", linestyle=":", label=f"drawn at {marked:g} s")
    ax.set_xlim(0.0, float(a.durations[-1]) + a.control_period)
    ax.set_ylim(-0.6, a.n_tubes + 0.6 + 0.1 * a.n_tubes)  # room for the legend
    ax.set_xlabel(f"duration of {a.name} [s]")
    if a.n_tubes > 1:
        # One row per tube, labelled by the successor durations it serves.
        ticks = _every_nth(list(range(a.n_tubes)), 16)
        labels = []
        for t in ticks:
            served = _served(a, t)
            if not served:
                labels.append("none")
            elif len(served) == 1:
                labels.append(f"{served[0]:g}")
            else:
                labels.append(f"{served[0]:g}–{served[-1]:g}")
        ax.set_yticks([*ticks, a.n_tubes], [*labels, "allowed"], fontsize="small")
        ax.set_ylabel(f"tube, by the duration of {a.successor} it serves [s]")
    else:
        ax.set_yticks([0, 1], ["its tube", "allowed"])
    ax.set_title(f"durations that start in the {region_label}", fontsize="medium")
    ax.grid(True, axis="x", linewidth=0.3, alpha=0.5)
    ax.legend(loc="upper left", fontsize="small")


def plot_initial_sections(
    qcp: QualitativeControlPlan,
    activity: str,
    out: Path,
    *,
    figsize: tuple[float, float] = (16.0, 5.5),
    dpi: int = _DEFAULT_DPI,
) -> Path:
    """Draw the cross sections an activity may start in (like the paper's Fig. 11).

    For an activity that fans out, each tube's section at the activity's shortest
    allowed duration, coloured by the successor duration it serves; for an activity with
    one tube, its sections at the allowed total durations, coloured by that duration.
    Solid outlines contain the start region (Theorem 1: the duration is controllable from
    there), dashed ones do not. The left panel shows the sections whole, the middle one
    zooms on the start region (the init region, else the predecessor's goal, else the
    goal), the right one shows, per tube, every total duration whose start section
    contains the start region.

    Args:
        qcp: the compiled plan (:func:`chekhov_run.load`).
        activity: the activity's name.
        out: the file to write; its suffix (.png, .svg, .pdf) picks the format.
        figsize: (width, height) of the figure [in].
        dpi: resolution [pixel/in]; a PNG is figsize·dpi pixels.

    Returns:
        ``out``.

    Raises:
        ValueError: unknown activity (the message lists them), a bad file suffix, or no
            non-empty start-of-activity section.
    """
    out = _check_output(out)
    return _save(draw_initial_sections(qcp, activity, figsize=figsize, dpi=dpi), out, dpi)


def draw_initial_sections(
    qcp: QualitativeControlPlan,
    activity: str,
    *,
    figsize: tuple[float, float] = (16.0, 5.5),
    dpi: int = _DEFAULT_DPI,
) -> Figure:
    """Draw the cross sections an activity may start in, as :func:`plot_initial_sections`.

    Args:
        qcp: the compiled plan (:func:`chekhov_run.load`).
        activity: the activity's name.
        figsize: (width, height) of the figure [in].
        dpi: resolution [pixel/in].

    Returns:
        The figure: the overview, zoom and durations axes, then the colour bar's.

    Raises:
        ValueError: unknown activity (the message lists them), or no non-empty
            start-of-activity section.
    """
    a = _activity(qcp, activity)
    items, colour_label, caption = _initial_items(a)
    items = [(t, k, c) for t, k, c in items if len(a.section(t, k)) >= 3]
    if not items:
        raise ValueError(
            f"activity {a.name}: every start-of-activity cross section is empty; nothing to draw"
        )
    start = _start_region(qcp, a)
    region, region_label = start if start is not None else (a.goal, "goal region")

    fig = _figure(figsize, dpi)
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Polygon
    from matplotlib.ticker import MaxNLocator

    overview, zoom, durations = fig.subplots(1, 3, width_ratios=[1.0, 1.0, 1.1])
    cmap = plt.get_cmap(_CMAP)
    values = np.array([c for _, _, c in items], dtype=float)
    finite = values[np.isfinite(values)]
    lo_c, hi_c = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    norm = Normalize(lo_c, hi_c if hi_c > lo_c else lo_c + a.control_period)
    n_inside = 0
    alpha = min(0.06, _FILL_ALPHA / len(items))
    for ax in (overview, zoom):
        # Largest (last) first, so the smaller sections stay visible on top.
        for t, k, c in reversed(items):
            section = a.section(t, k)
            inside = _contains(section, region)
            n_inside += int(inside) if ax is overview else 0
            colour = cmap(norm(c)) if math.isfinite(c) else (0.5, 0.5, 0.5, 1.0)
            ax.add_patch(
                Polygon(
                    section,
                    closed=True,
                    facecolor=(*colour[:3], alpha),
                    edgecolor=colour,
                    linewidth=1.3,
                    linestyle="-" if inside else "--",
                )
            )
        ax.add_patch(
            Polygon(
                region,
                closed=True,
                facecolor=_START_COLOUR,
                edgecolor="black",
                linewidth=1.0,
                zorder=3,
            )
        )
        ax.set_xlabel("y [m]")
        ax.set_ylabel("y' [m/s]")
        ax.grid(True, linewidth=0.3, alpha=0.5)
        # Few ticks: the zoom's coordinates have many digits and would collide.
        ax.xaxis.set_major_locator(MaxNLocator(5))
    # The start region is tiny next to the sections: mark it so it can be found.
    centre = region.mean(axis=0)
    overview.plot(*centre, marker="x", color="black", markersize=9, zorder=4)
    smallest = a.section(items[0][0], items[0][1])
    lo, hi = _padded(*_extent([smallest, region]))
    overview.set_xlim(lo[0], hi[0])
    overview.set_ylim(lo[1], hi[1])
    overview.set_title("overview (larger sections clipped)", fontsize="medium")
    r_lo, r_hi = _extent([region])
    margin = _START_ZOOM * _span(r_lo, r_hi)
    zoom.set_xlim(r_lo[0] - margin[0], r_hi[0] + margin[0])
    zoom.set_ylim(r_lo[1] - margin[1], r_hi[1] + margin[1])
    zoom.set_title(f"near the {region_label}", fontsize="medium")
    handles = [
        Patch(facecolor=_START_COLOUR, edgecolor="black", label=region_label),
        Line2D([], [], color="black", linestyle="-", label="section contains it"),
        Line2D([], [], color="black", linestyle="--", label="section misses it"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize="small")
    if a.n_tubes > 1:
        tube_value = {t: c for t, _, c in items}

        def colour_of(t: int, k: int) -> tuple[float, float, float, float]:
            c = tube_value.get(t, math.nan)
            return cmap(norm(c)) if math.isfinite(c) else (0.5, 0.5, 0.5, 1.0)

        marked: float | None = float(a.durations[items[0][1]])
    else:

        def colour_of(t: int, k: int) -> tuple[float, float, float, float]:
            return cmap(norm(float(a.durations[k])))

        marked = None
    _draw_durations(durations, a, region, region_label, colour_of, marked)
    fig.colorbar(
        ScalarMappable(norm=norm, cmap=cmap), ax=[overview, zoom, durations], label=colour_label
    )
    fig.suptitle(
        f"{qcp.plan_name}: {a.name} on {a.system} — {caption}\n"
        f"{n_inside} of {len(items)} contain the {region_label}",
        fontsize="medium",
    )
    return fig
