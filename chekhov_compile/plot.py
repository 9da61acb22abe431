"""``qsp-compile plot``: draw the flow tubes of a compiled plan (the paper's Figs. 10, 11).

A flow tube is a sequence of cross sections in the (y, y') phase plane, one per remaining
time k·Δ. :func:`plot_tube` draws one tube, either as sections overlaid in the plane
(view ``"phase"``) or stacked along a remaining-time axis (view ``"3d"``);
:func:`plot_initial_sections` draws the sections an activity may start in, one per
successor duration (fan-out) or per allowed duration (one tube), next to the region the
activity starts from. Both write a file; :func:`draw_tube` and
:func:`draw_initial_sections` return the matplotlib ``Figure`` instead, to inspect.

The sections of a stable system grow exponentially with the remaining time (Φ(d)⁻¹ expands
like e^{|λ| d}), so no linear view shows a whole tube. The phase and 3-D views therefore
draw the remaining times from 0 up to where a section is ``_ZOOM`` times the goal/start
extent, and say so in the title. The initial-sections figure pairs an overview with a
zoom on the start region, where Theorem 1's containment is decided, and a chart of the
total durations whose start section contains the start region, per tube.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from chekhov_compile.flowtubes import polygon
from chekhov_run.artifact import ActivityPlan, QualitativeControlPlan

if TYPE_CHECKING:
    # matplotlib is imported when drawing, not when the CLI imports this module.
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "SUFFIXES",
    "VIEWS",
    "draw_initial_sections",
    "draw_tube",
    "plot_initial_sections",
    "plot_tube",
    "render_examples",
]

#: The views :func:`plot_tube` draws.
VIEWS = ("phase", "3d")
#: The file suffixes matplotlib writes here.
SUFFIXES = (".png", ".svg", ".pdf")

_TARGET_SECTIONS = 20  # drawn per figure: enough to see the shape, few enough to read
_ZOOM = 25.0  # the phase/3-D views stop where a section spans this many goal/start extents
_START_ZOOM = 2.0  # margin of the start-region zoom, in start-region extents per side
_CONTAINS_TOL = 1e-7  # relative slack of "start region inside section", as qsp-compile check
_FILL_ALPHA = 0.6  # total opacity of the section fills, shared among the sections drawn
_CMAP = "viridis"
_GOAL_COLOUR = "crimson"
_START_COLOUR = "darkorange"
_DEFAULT_FIGSIZE = (8.0, 6.0)  # [in]
_DEFAULT_DPI = 100  # [pixel/in]


def _activity(qcp: QualitativeControlPlan, name: str) -> ActivityPlan:
    """Return the activity ``name`` of ``qcp``, or raise a ValueError listing the names."""
    try:
        return qcp.activities[name]
    except KeyError:
        names = ", ".join(qcp.activities) or "(none: the plan has no activities)"
        raise ValueError(
            f"no activity {name!r} in plan {qcp.plan_name!r}; activities are: {names}"
        ) from None


def _check_output(out: Path) -> Path:
    """Return ``out`` as a Path after checking its suffix is one matplotlib writes here."""
    out = Path(out)
    if out.suffix.lower() not in SUFFIXES:
        raise ValueError(
            f"cannot write {str(out)!r}: the file name must end in one of " + ", ".join(SUFFIXES)
        )
    return out


def _served(a: ActivityPlan, tube: int) -> list[float]:
    """Return the successor durations [s] that ``tube`` serves (empty without fan-out)."""
    if not a.serves.size:
        return []
    steps = sorted(set(a.serves[a.serves[:, 0] == tube, 2].tolist()))
    return [k * a.control_period for k in steps]


def _default_tube(a: ActivityPlan) -> int:
    """Return the tube serving the median served successor duration (0 without fan-out).

    The median over the ``serves`` rows, not over the tube indices: one tube often serves
    most of the successor's durations, and that is the typical case to show.
    """
    if a.n_tubes == 1 or not a.serves.size:
        return 0
    rows = a.serves[np.argsort(a.serves[:, 2], kind="stable")]
    return int(rows[len(rows) // 2, 0])


def _choose_tube(a: ActivityPlan, tube: int | None, successor_duration: float | None) -> int:
    """Return the tube to draw from the caller's ``tube`` or ``successor_duration``."""
    if tube is not None and successor_duration is not None:
        raise ValueError(
            f"activity {a.name}: give tube or successor_duration, not both "
            f"(tube={tube}, successor_duration={successor_duration:g} s)"
        )
    if tube is not None:
        if not 0 <= tube < a.n_tubes:
            raise ValueError(
                f"activity {a.name} has {a.n_tubes} tube(s), numbered 0 to {a.n_tubes - 1}; "
                f"got tube {tube}"
            )
        return tube
    if successor_duration is not None:
        return a.tube_for(successor_duration)
    return _default_tube(a)


def _nonempty_steps(a: ActivityPlan, tube: int) -> list[int]:
    """Return the steps k whose section of ``tube`` is a polygon (3 or more vertices)."""
    return [k for k in range(a.n_steps + 1) if len(a.section(tube, k)) >= 3]


def _every_nth(items: Sequence[int], target: int = _TARGET_SECTIONS) -> list[int]:
    """Return every n-th item, n chosen so about ``target`` remain, keeping the first."""
    stride = max(1, math.ceil(len(items) / target))
    return list(items[::stride])


def _start_region(qcp: QualitativeControlPlan, a: ActivityPlan) -> tuple[np.ndarray, str] | None:
    """Return the region the activity starts from and its legend label, if one is known.

    The explicit init region; else the predecessor's goal, since the activity starts where
    its predecessor finished.
    """
    if a.init is not None and len(a.init) >= 3:
        return a.init, "init region"
    if a.predecessor is not None and a.predecessor in qcp.activities:
        return qcp.activities[a.predecessor].goal, f"goal of {a.predecessor} (its start)"
    return None


def _extent(regions: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Return the bounding box (lo, hi) of the non-empty ``regions``, each (2,)."""
    points = np.vstack([r for r in regions if len(r)])  # (n, 2)
    return points.min(axis=0), points.max(axis=0)


def _span(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Return the box's side lengths, never zero (a degenerate region still has a scale)."""
    side = hi - lo  # (2,)
    floor = 1e-3 * max(1.0, float(np.max(np.abs(np.concatenate([lo, hi])))))
    return np.maximum(side, max(floor, 0.05 * float(side.max())))


def _padded(lo: np.ndarray, hi: np.ndarray, frac: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Return the box grown by ``frac`` of its span on every side."""
    pad = frac * _span(lo, hi)
    return lo - pad, hi + pad


def _contains(section: np.ndarray, region: np.ndarray) -> bool:
    """Return whether every vertex of ``region`` lies in ``section`` (Theorem 1)."""
    scale = 1.0 + float(np.max(np.abs(section)))
    return bool(np.all(polygon.contains(section, region, tol=_CONTAINS_TOL * scale)))


def _fmt_window(window: tuple[float, float]) -> str:
    """Return ``[lo, hi] s``, or ``none`` when the window is NaN."""
    lo, hi = window
    if math.isnan(lo) or math.isnan(hi):
        return "none"
    return f"[{lo:g}, {hi:g}] s"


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


def _figure(figsize: tuple[float, float], dpi: int) -> Figure:
    """Return a new figure that pyplot does not track (nothing to close)."""
    import matplotlib

    # Agg before pyplot is first imported: no display is needed, and none is touched.
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, dpi=dpi, layout="constrained")


def _save(fig: Figure, out: Path, dpi: int) -> Path:
    """Write ``fig`` to ``out`` (its folder created if missing) and return ``out``."""
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    return out


def plot_tube(
    qcp: QualitativeControlPlan,
    activity: str,
    out: Path,
    *,
    tube: int | None = None,
    successor_duration: float | None = None,
    view: str = "phase",
    figsize: tuple[float, float] = _DEFAULT_FIGSIZE,
    dpi: int = _DEFAULT_DPI,
) -> Path:
    """Draw the cross sections of one flow tube and write the figure to ``out``.

    View ``"phase"`` (like the paper's Fig. 10) overlays about 20 sections in the (y, y')
    plane, coloured by remaining time, with the goal and the start region. View ``"3d"``
    stacks the same sections along a remaining-time axis. Both draw the remaining times
    from 0 up to where a section spans ``_ZOOM`` times the goal/start extent, since the
    sections grow exponentially with the remaining time; the title says which range.

    Args:
        qcp: the compiled plan (:func:`chekhov_run.load`).
        activity: the activity's name.
        out: the file to write; its suffix (.png, .svg, .pdf) picks the format.
        tube: the tube to draw (0-based). Default: the tube serving the successor's
            median served duration (tube 0 when the activity does not fan out).
        successor_duration: pick the tube serving this successor duration [s] instead.
        view: ``"phase"`` or ``"3d"``.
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

    fig = _figure(figsize, dpi)
    title = (
        f"{qcp.plan_name}: {a.name} on {a.system} — {_tube_caption(a, t)}\n"
        f"{_range_caption(a, steps)}"
    )
    if view == "phase":
        _draw_phase(fig, a, t, steps, start)
    else:
        _draw_3d(fig, a, t, steps, start)
    fig.suptitle(title, fontsize="medium")
    return fig


def _draw_phase(
    fig: Figure,
    a: ActivityPlan,
    tube: int,
    steps: Sequence[int],
    start: tuple[np.ndarray, str] | None,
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


def _draw_3d(
    fig: Figure,
    a: ActivityPlan,
    tube: int,
    steps: Sequence[int],
    start: tuple[np.ndarray, str] | None,
) -> None:
    """Draw the sections of ``tube`` at ``steps`` stacked over remaining time on ``fig``."""
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d import Axes3D
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    ax = cast(Axes3D, fig.add_subplot(projection="3d"))
    cmap = plt.get_cmap(_CMAP)
    d_max = max(float(a.durations[steps[-1]]), a.control_period)
    norm = Normalize(0.0, d_max)
    # Remaining time on the horizontal axis, as the paper draws a tube along time.
    verts, faces, edges = [], [], []
    for k in steps:
        d = float(a.durations[k])
        section = a.section(tube, k)  # (m, 2)
        verts.append(np.column_stack([np.full(len(section), d), section]))
        colour = cmap(norm(d))
        faces.append((*colour[:3], 0.18))
        edges.append(colour)
    ax.add_collection3d(Poly3DCollection(verts, facecolors=faces, edgecolors=edges))
    goal = np.column_stack([np.zeros(len(a.goal)), a.goal])
    ax.add_collection3d(
        Poly3DCollection(
            [goal], facecolors=_GOAL_COLOUR, edgecolors=_GOAL_COLOUR, alpha=0.6, linewidths=1.5
        )
    )
    handles = [Patch(facecolor=_GOAL_COLOUR, alpha=0.6, label="goal region (at 0 s)")]
    if start is not None and a.allowed.any():
        # The start region matters at the total durations the dynamics allow; draw it at
        # the shortest one when that lies in the drawn range.
        d_start = float(a.durations[np.flatnonzero(a.allowed)[0]])
        if d_start <= d_max:
            region = np.column_stack([np.full(len(start[0]), d_start), start[0]])
            ax.add_collection3d(
                Poly3DCollection([region], facecolors=_START_COLOUR, edgecolors="black")
            )
            handles.append(Patch(facecolor=_START_COLOUR, label=f"{start[1]} (at {d_start:g} s)"))
    lo, hi = _padded(*_extent([a.section(tube, k) for k in steps] + [a.goal]))
    ax.set_xlim(d_max, 0.0)
    ax.set_ylim(lo[0], hi[0])
    ax.set_zlim(lo[1], hi[1])
    ax.set_xlabel("remaining time [s]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("y' [m/s]")
    ax.view_init(elev=20.0, azim=-60.0)
    ax.legend(handles=handles, loc="upper left", fontsize="small")
    fig.colorbar(
        ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="remaining time [s]", shrink=0.7
    )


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


def render_examples(out_dir: Path) -> list[Path]:
    """Compile ``plans/sway.yaml`` and draw the example figures of ``docs/img/``.

    Args:
        out_dir: the directory to write into (created if missing).

    Returns:
        The files written.
    """
    import tempfile

    from chekhov_compile.artifact_writer import write_artifact
    from chekhov_compile.compiler import compile_file
    from chekhov_run import load

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plan = Path(__file__).resolve().parent.parent / "plans" / "sway.yaml"
    with tempfile.TemporaryDirectory() as tmp:
        artifact = Path(tmp) / "sway.qcp.h5"
        write_artifact(artifact, compile_file(plan))
        qcp = load(artifact)
    return [
        plot_tube(qcp, "shift_left", out_dir / "sway-shift_left-phase.png"),
        plot_initial_sections(qcp, "shift_left", out_dir / "sway-shift_left-initial.png"),
        plot_tube(qcp, "shift_back", out_dir / "sway-shift_back-3d.png", view="3d"),
    ]
