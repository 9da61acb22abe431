"""Support of the feet: base-of-support polygons, and the support mode a plan's activities imply."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import numpy.typing as npt

from chekhov_run.geometry import halfplanes
from chekhov_run.plants.base import Support


def shrink_polygon(vertices: npt.ArrayLike, margin: float) -> np.ndarray:
    """Move every edge of a convex counter-clockwise polygon inward by ``margin`` [m].

    Each edge ``n·p ≤ c`` (outward unit normal n) becomes ``n·p ≤ c − margin``; the new
    vertices are the intersections of consecutive shifted edges. A margin larger than
    the polygon allows collapses it to its centroid.

    Args:
        vertices: counter-clockwise convex polygon, shape (k, 2) [m], k ≥ 3.
        margin: inward offset [m], ≥ 0.

    Returns:
        The shrunk polygon, shape (k, 2).
    """
    v = np.asarray(vertices, dtype=float)
    if margin <= 0.0 or len(v) < 3:
        return v.copy()
    normals, offsets = halfplanes(v)  # (k, 2), (k,) outward for CCW
    offsets = offsets - margin
    # Vertex i lies on edges i−1 and i: solve the 2×2 systems at once by Cramer's rule.
    n1, n2 = np.roll(normals, 1, axis=0), normals
    c1, c2 = np.roll(offsets, 1), offsets
    det = n1[:, 0] * n2[:, 1] - n1[:, 1] * n2[:, 0]  # (k,), > 0 for a convex CCW polygon
    out = np.stack(
        ((c1 * n2[:, 1] - c2 * n1[:, 1]) / det, (n1[:, 0] * c2 - n2[:, 0] * c1) / det), axis=1
    )  # (k, 2)
    centroid = v.mean(axis=0)
    # If the margin inverted the polygon, collapse it rather than return a flipped shape.
    inside = normals @ out.T <= offsets[:, None] + 1e-9  # (k, k): vertex j in half-plane i
    if not np.all(inside) or _area(out) <= 0.0:
        return np.repeat(centroid[None, :], len(v), axis=0)
    return out


def _area(v: np.ndarray) -> float:
    """Signed area of a polygon (positive when counter-clockwise) [m²]."""
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def project_to_polygon(point: npt.ArrayLike, vertices: npt.ArrayLike) -> np.ndarray:
    """Closest point of a convex counter-clockwise polygon to ``point`` [m].

    Args:
        point: shape (2,) [m].
        vertices: counter-clockwise convex polygon, shape (k, 2) [m].

    Returns:
        ``point`` itself when inside, else its projection on the boundary, shape (2,).
    """
    p = np.asarray(point, dtype=float)
    v = np.asarray(vertices, dtype=float)
    if len(v) == 0:
        return p.copy()
    if len(v) == 1:
        return v[0].copy()
    a = v
    b = np.concatenate((v[1:], v[:1]))
    e = b - a  # (k, 2)
    cross = e[:, 0] * (p[1] - a[:, 1]) - e[:, 1] * (p[0] - a[:, 0])
    if len(v) >= 3 and bool((cross >= 0.0).all()):
        return p.copy()
    length2 = np.einsum("ij,ij->i", e, e)
    length2[length2 == 0.0] = 1.0
    s = np.clip(np.einsum("ij,ij->i", p - a, e) / length2, 0.0, 1.0)
    candidates = a + s[:, None] * e  # (k, 2)
    best = int(np.argmin(np.einsum("ij,ij->i", candidates - p, candidates - p)))
    return candidates[best].copy()


#: Channel-name prefixes of the two feet: ``left_foot_z`` is the left foot's height.
FOOT_PREFIXES = ("left_foot_", "right_foot_")


def foot_of(channel: str) -> str:
    """Return ``left``/``right`` for a foot channel (``left_foot_z``), else ""."""
    for prefix in FOOT_PREFIXES:
        if channel.startswith(prefix):
            return prefix.split("_")[0]
    return ""


def support_for(active_channels: Iterable[str]) -> Support:
    """Return the support mode implied by the channels that have a running activity.

    A foot channel (``left_foot_*``, ``right_foot_*``) with an activity is swinging, so
    the robot stands on the other foot; with no foot, or both feet, driven: ``double``.

    Args:
        active_channels: channels with a running activity.

    Returns:
        ``left``, ``right`` or ``double``.
    """
    feet = {foot_of(c) for c in active_channels}
    left, right = "left" in feet, "right" in feet
    if left and not right:
        return "right"
    if right and not left:
        return "left"
    return "double"


class SwingClock:
    """The support mode and the touchdown gate that a plan's foot activities imply.

    At each event the executive says which channels a running activity drives
    (:meth:`activities`): a foot whose channels become driven starts a swing, and the
    support mode follows (:func:`support_for`). An activity ending a foot's swing may
    finish only once that foot has touched down since its swing began (:meth:`may_finish`):
    a sole a few mm above the floor is in its goal region but carries no weight yet.
    """

    def __init__(self) -> None:
        self.commanded: Support | None = None  # the last support mode commanded
        self.swing_start: dict[str, float] = {}  # foot -> when its swing began [s]
        self.touchdown: dict[str, float] = {}  # foot -> its last observed touchdown [s]

    def activities(
        self, active: Iterable[str], started: Iterable[str], now: float
    ) -> Support | None:
        """Record an event's activity changes; return the new support mode, or None if unchanged.

        Args:
            active: channels with a running activity after the event.
            started: channels whose activity starts at the event.
            now: the event's time [s].
        """
        active, started = frozenset(active), frozenset(started)
        busy = {foot_of(c) for c in active - started}  # feet that were already swinging
        for foot in {foot_of(c) for c in started} - busy - {""}:
            self.swing_start[foot] = now
        support = support_for(active)
        if support == self.commanded:
            return None
        self.commanded = support
        return support

    def touched_down(self, foot: str, time: float) -> None:
        """Record an observed touchdown of ``foot`` at ``time`` [s]."""
        self.touchdown[foot] = time

    def may_finish(self, ending: Iterable[str], starting: Iterable[str]) -> bool:
        """Whether activities ending on ``ending`` (and starting on ``starting``) may finish now.

        Each foot whose swing ends (a channel of it in ``ending``, none in ``starting``)
        must have touched down since its swing began.
        """
        feet = {foot_of(c) for c in ending} - {foot_of(c) for c in starting} - {""}
        return all(
            self.touchdown.get(f, -math.inf) >= self.swing_start.get(f, math.inf) for f in feet
        )
