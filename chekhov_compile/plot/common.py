"""What every figure of ``qsp-compile plot`` shares: names, sizes, regions, files."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from chekhov_compile.flowtubes import polygon
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan

if TYPE_CHECKING:
    # matplotlib is imported when drawing, not when the CLI imports this package.
    from matplotlib.figure import Figure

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


class Overlay(NamedTuple):
    """The other tube kind's sections drawn over a tube (``compare=True``).

    Attributes:
        kind: ``"stepwise"`` or ``"constant"``.
        polygons: per drawn step ``k``, the section ``(m, 2)`` (empty ones left out).
    """

    kind: str
    polygons: dict[int, np.ndarray]

    @property
    def label(self) -> str:
        """The legend entry of the dashed outlines."""
        return f"{self.kind} sections (computed here), dashed"
