"""The flow tube of one activity: its sections overlaid in the (y, y') plane (Fig. 10).

:func:`plot_tube` and :func:`draw_tube`; the 3-D view is :mod:`.view3d`. With
``compare=True`` the other tube kind's sections, computed around the same tube goals
(:func:`chekhov_compile.tube_kinds.kind_sections`), are drawn over them as dashed outlines.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from chekhov_compile.flowtubes import polygon
from chekhov_compile.plot.common import (
    _CMAP,
    _DEFAULT_DPI,
    _DEFAULT_FIGSIZE,
    _FILL_ALPHA,
    _GOAL_COLOUR,
    _START_COLOUR,
    _ZOOM,
    VIEWS,
    Overlay,
    _activity,
    _check_output,
    _choose_tube,
    _every_nth,
    _extent,
    _figure,
    _nonempty_steps,
    _padded,
    _save,
    _served,
    _span,
    _start_region,
)
from chekhov_compile.plot.view3d import _draw_3d
from chekhov_compile.tube_kinds import kind_sections, other_kind
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


def _tube_caption(a: ActivityPlan, tube: int) -> str:
    """Return which tube this is and which successor durations it serves."""
    if a.n_tubes == 1:
        return "its flow tube"
    served = _served(a, tube)
    if not served:
        return f"tube {tube} of {a.n_tubes} (serves no successor duration)"
    if len(served) == 1:
        durations = f"{served[0]:g} s"
    else:
        durations = f"{served[0]:g}–{served[-1]:g} s"
    return f"tube {tube} of {a.n_tubes}, for {a.successor} lasting {durations}"


def _view_steps(a: ActivityPlan, tube: int, reference: Sequence[np.ndarray]) -> list[int]:
    """Return the non-empty steps up to where a section spans ``_ZOOM`` reference extents.

    At least the first two non-empty steps are kept, so a tube that grows fast still shows
    its goal and one section.

    Raises:
        ValueError: every section of the tube is empty.
    """
    steps = _nonempty_steps(a, tube)
    if not steps:
        raise ValueError(
            f"activity {a.name}: tube {tube} is empty (no cross section has 3 or more "
            f"vertices at any remaining time up to {a.durations[-1]:g} s); nothing to draw"
        )
    limit = _ZOOM * _span(*_extent(reference))  # (2,)
    # Stop at the first section too large: beyond it the view would be set by the sections
    # the eye cannot compare any more, even if a later one shrinks again (underdamped).
    too_large = [k for k in steps if np.any(np.ptp(a.section(tube, k), axis=0) > limit)]
    keep = max(2, steps.index(too_large[0])) if too_large else len(steps)
    return steps[:keep]


def _range_caption(a: ActivityPlan, steps: Sequence[int]) -> str:
    """Return the caption saying which remaining times are drawn, of which there are."""
    shown, total = a.durations[steps[-1]], a.durations[-1]
    every = _stride(steps) * a.control_period
    if steps[-1] == a.n_steps:
        return f"remaining times 0–{total:g} s, one section every {every:g} s"
    return (
        f"remaining times 0–{shown:g} s of 0–{total:g} s, one every {every:g} s: "
        f"longer ones grow beyond {_ZOOM:g}× the goal/start extent"
    )


def _stride(steps: Sequence[int]) -> int:
    """Return the step between consecutive drawn sections (1 when one is drawn)."""
    return int(steps[1] - steps[0]) if len(steps) > 1 else 1


def plot_tube(
    qcp: QualitativeControlPlan,
    activity: str,
    out: Path,
    *,
    tube: int | None = None,
    successor_duration: float | None = None,
    view: str = "phase",
    compare: bool = False,
    figsize: tuple[float, float] = _DEFAULT_FIGSIZE,
    dpi: int = _DEFAULT_DPI,
) -> Path:
    """Draw the cross sections of one flow tube and write the figure to ``out``.

    View ``"phase"`` (like the paper's Fig. 10) overlays about 20 sections in the (y, y')
    plane, coloured by remaining time, with the goal and the start region. View ``"3d"``
    stacks the same sections along a remaining-time axis. Both draw the remaining times
    from 0 up to where a section spans ``_ZOOM`` times the goal/start extent, since the
    sections grow exponentially with the remaining time; the title says which range.
    With ``compare``, the other tube kind's sections at the same steps, computed around
    the same tube goal (:func:`chekhov_compile.tube_kinds.kind_sections`), are drawn as
    dashed outlines in the same colours, with a legend entry.

    Args:
        qcp: the compiled plan (:func:`chekhov_run.load`).
        activity: the activity's name.
        out: the file to write; its suffix (.png, .svg, .pdf) picks the format.
        tube: the tube to draw (0-based). Default: the tube serving the successor's
            median served duration (tube 0 when the activity does not fan out).
        successor_duration: pick the tube serving this successor duration [s] instead.
        view: ``"phase"`` or ``"3d"``.
        compare: also draw the other tube kind's sections (dashed).
        figsize: (width, height) of the figure [in].
        dpi: resolution [pixel/in]; a PNG is figsize·dpi pixels.

    Returns:
        ``out``.

    Raises:
        ValueError: unknown activity (the message lists them), bad view or file suffix, a
            tube out of range or not serving ``successor_duration``, or an empty tube.
    """
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; expected one of: " + ", ".join(VIEWS))
    out = _check_output(out)
    fig = draw_tube(
        qcp,
        activity,
        tube=tube,
        successor_duration=successor_duration,
        view=view,
        compare=compare,
        figsize=figsize,
        dpi=dpi,
    )
    return _save(fig, out, dpi)


def draw_tube(
    qcp: QualitativeControlPlan,
    activity: str,
    *,
    tube: int | None = None,
    successor_duration: float | None = None,
    view: str = "phase",
    compare: bool = False,
    figsize: tuple[float, float] = _DEFAULT_FIGSIZE,
    dpi: int = _DEFAULT_DPI,
) -> Figure:
    """Draw the cross sections of one flow tube, as :func:`plot_tube` does, in a figure.

    Args:
        qcp: the compiled plan (:func:`chekhov_run.load`).
        activity: the activity's name.
        tube: the tube to draw (0-based); default as in :func:`plot_tube`.
        successor_duration: pick the tube serving this successor duration [s] instead.
        view: ``"phase"`` or ``"3d"``.
        compare: also draw the other tube kind's sections (dashed, ``gid`` "compare").
        figsize: (width, height) of the figure [in].
        dpi: resolution [pixel/in].

    Returns:
        The figure: the tube's axes first, then the colour bar's.

    Raises:
        ValueError: as :func:`plot_tube`, but for the file suffix.
    """
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; expected one of: " + ", ".join(VIEWS))
    a = _activity(qcp, activity)
    t = _choose_tube(a, tube, successor_duration)
    start = _start_region(qcp, a)
    reference = [a.goal, a.tube_goals[t]] + ([start[0]] if start else [])
    steps = _every_nth(_view_steps(a, t, reference))

    overlay = None
    kinds = f"{qcp.tube_kind} sections (the artifact's)"
    if compare:
        other = other_kind(qcp.tube_kind)
        computed = kind_sections(qcp, a.name, other, [t]).get(t)
        polygons = {}
        if computed is not None:
            polygons = {k: computed.polygon(k) for k in steps if len(computed.polygon(k)) >= 3}
        overlay = Overlay(other, polygons)
        kinds += f"; {other} around the same tube goal, dashed"

    fig = _figure(figsize, dpi)
    title = (
        f"{qcp.plan_name}: {a.name} on {a.system} — {_tube_caption(a, t)}\n"
        f"{_range_caption(a, steps)}\n{kinds}"
    )
    if view == "phase":
        _draw_phase(fig, a, t, steps, start, overlay)
    else:
        _draw_3d(fig, a, t, steps, start, overlay)
    fig.suptitle(title, fontsize="medium")
    return fig


def _draw_phase(
    fig: Figure,
    a: ActivityPlan,
    tube: int,
    steps: Sequence[int],
    start: tuple[np.ndarray, str] | None,
    overlay: Overlay | None = None,
) -> None:
    """Draw the sections of ``tube`` at ``steps`` in the (y, y') plane of ``fig``."""
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Polygon

    ax = fig.add_subplot()
    cmap = plt.get_cmap(_CMAP)
    norm = Normalize(0.0, max(float(a.durations[steps[-1]]), a.control_period))
    alpha = min(0.08, _FILL_ALPHA / len(steps))
    # Largest first, so the small sections near the goal stay visible on top.
    for k in reversed(steps):
        colour = cmap(norm(a.durations[k]))
        ax.add_patch(
            Polygon(
                a.section(tube, k),
                closed=True,
                facecolor=(*colour[:3], alpha),
                edgecolor=colour,
                linewidth=1.2,
            )
        )
    _draw_regions(ax, a, tube, start)
    sections = [a.section(tube, k) for k in steps]
    if overlay is not None:
        label = overlay.label
        for k in reversed(steps):
            if k not in overlay.polygons:
                continue
            ax.add_patch(
                Polygon(
                    overlay.polygons[k],
                    closed=True,
                    fill=False,
                    edgecolor=cmap(norm(a.durations[k])),
                    linestyle="--",
                    linewidth=1.0,
                    gid="compare",
                    label=label,
                )
            )
            label = "_nolegend_"
        sections += list(overlay.polygons.values())
    lo, hi = _padded(*_extent(sections + [a.goal] + ([start[0]] if start else [])))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("y [m]")
    ax.set_ylabel("y' [m/s]")
    ax.grid(True, linewidth=0.3, alpha=0.5)
    ax.legend(loc="best", fontsize="small")
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="remaining time [s]")


def _draw_regions(
    ax: Axes, a: ActivityPlan, tube: int, start: tuple[np.ndarray, str] | None
) -> None:
    """Draw the goal, the tube's goal (when it differs) and the start region on ``ax``."""
    from matplotlib.patches import Polygon

    ax.add_patch(
        Polygon(
            a.goal,
            closed=True,
            facecolor=_GOAL_COLOUR,
            edgecolor=_GOAL_COLOUR,
            alpha=0.45,
            linewidth=1.5,
            label="goal region",
        )
    )
    goal = a.tube_goals[tube]
    if len(goal) >= 3 and not np.allclose(polygon.area(goal), polygon.area(a.goal)):
        ax.add_patch(
            Polygon(
                goal,
                closed=True,
                fill=False,
                edgecolor="black",
                linestyle="--",
                linewidth=1.2,
                label=f"tube goal (goal ∩ {a.successor}'s section)",
            )
        )
    if start is not None:
        region, label = start
        ax.add_patch(
            Polygon(
                region,
                closed=True,
                facecolor=_START_COLOUR,
                edgecolor="black",
                linewidth=1.0,
                label=label,
            )
        )
