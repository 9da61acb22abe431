"""Convex polygons in the (y, y') phase plane: halfplanes, clipping, area, membership."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from chekhov_run.core import geometry
from chekhov_run.core.geometry import halfplanes

__all__ = [
    "EMPTY",
    "area",
    "box",
    "canonical_order",
    "clip_convex",
    "contains",
    "convex_hull",
    "halfplane_intersection",
    "halfplanes",
    "is_ccw",
    "is_convex",
    "signed_area",
    "simplify",
    "width",
]

#: The empty polygon, shape (0, 2).
EMPTY = np.zeros((0, 2))
EMPTY.setflags(write=False)

# Relative tolerance (times the coordinates' scale) under which two vertices are one and
# three vertices are collinear: a few hundred ulps, far below any physical resolution.
_REL_TOL = 1e-12


def _as_vertices(vertices: npt.ArrayLike) -> np.ndarray:
    v = np.asarray(vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2:
        raise ValueError(f"expected vertices of shape (m, 2), got {v.shape}")
    return v


def _scale(*arrays: np.ndarray) -> float:
    """Return 1 + the largest absolute coordinate (the unit of the tolerances)."""
    big = max((float(np.max(np.abs(a))) for a in arrays if a.size), default=0.0)
    return 1.0 + big


def signed_area(vertices: npt.ArrayLike) -> float:
    """Return the signed area ``1/2 sum x_i y_{i+1} - x_{i+1} y_i`` (> 0 for CCW).

    Args:
        vertices: polygon vertices in order, shape ``(m, 2)`` [m, m/s].

    Returns:
        The signed area [m^2/s]; 0 for fewer than three vertices.
    """
    v = _as_vertices(vertices)
    if len(v) < 3:
        return 0.0
    # Shoelace about the first vertex: less cancellation far from the origin.
    d = v - v[0]
    x, y = d[:, 0], d[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def area(vertices: npt.ArrayLike) -> float:
    """Return the (unsigned) area of a simple polygon [m^2/s].

    Args:
        vertices: polygon vertices in order, shape ``(m, 2)``.

    Returns:
        ``|signed_area(vertices)|``.
    """
    return abs(signed_area(vertices))


def width(vertices: npt.ArrayLike) -> float:
    """Return the thinnest width of a convex CCW polygon (its smallest caliper distance).

    The minimum over directions of the polygon's extent is attained across an edge: it is
    ``min_i max_j (h_i - n_i . v_j)`` over the unit edge normals ``n_i``.

    Args:
        vertices: convex polygon, CCW, shape ``(m, 2)`` [m, m/s].

    Returns:
        The width, in the coordinates' units (0 without interior).
    """
    v = _as_vertices(vertices)
    if len(v) < 3:
        return 0.0
    normals, offsets = halfplanes(v)
    if not np.all(np.isfinite(offsets)):
        return 0.0
    return float(np.min(np.max(offsets[:, None] - normals @ v.T, axis=1)))


def is_ccw(vertices: npt.ArrayLike) -> bool:
    """Return whether the vertices run counter-clockwise (positive signed area).

    Args:
        vertices: polygon vertices in order, shape ``(m, 2)``.

    Returns:
        True if the signed area is positive.
    """
    return signed_area(vertices) > 0.0


def is_convex(vertices: npt.ArrayLike, tol: float = _REL_TOL) -> bool:
    """Return whether the vertices form a convex polygon in counter-clockwise order.

    Every turn ``cross(e_i, e_{i+1})`` must be non-negative (within ``tol`` times the edge
    lengths) and the edge directions must turn once around (total turning ``2 pi``), which
    rules out star-shaped windings.

    Args:
        vertices: polygon vertices in order, shape ``(m, 2)``, ``m >= 3``.
        tol: relative tolerance of the turn test.

    Returns:
        True for a convex CCW polygon with positive area.
    """
    v = _as_vertices(vertices)
    if len(v) < 3 or signed_area(v) <= 0.0:
        return False
    # Plain Python: goals have a handful of vertices, where numpy's call overhead dominates.
    pts = v.tolist()
    m = len(pts)
    edges = [(pts[(i + 1) % m][0] - pts[i][0], pts[(i + 1) % m][1] - pts[i][1]) for i in range(m)]
    turning = 0.0
    for i in range(m):
        (ax, ay), (bx, by) = edges[i], edges[(i + 1) % m]
        cross = ax * by - ay * bx
        if cross < -tol * math.hypot(ax, ay) * math.hypot(bx, by):
            return False
        turning += math.atan2(cross, ax * bx + ay * by)
    return abs(turning - 2.0 * math.pi) < 1e-6


def canonical_order(vertices: npt.ArrayLike) -> np.ndarray:
    """Return the cyclic rotation that starts at the lowest ``y``, then the lowest ``y'``.

    Args:
        vertices: polygon vertices in order, shape ``(m, 2)``.

    Returns:
        A new array of shape ``(m, 2)``, same cyclic order.
    """
    v = _as_vertices(vertices)
    if len(v) == 0:
        return v.copy()
    start = int(np.lexsort((v[:, 1], v[:, 0]))[0])
    return np.roll(v, -start, axis=0)


def simplify(vertices: npt.ArrayLike, tol: float = _REL_TOL) -> np.ndarray:
    """Drop repeated and collinear vertices of a convex polygon; keep the cyclic order.

    Args:
        vertices: convex polygon vertices in CCW order, shape ``(m, 2)``.
        tol: relative tolerance (times ``1 + max |coordinate|``) on distances.

    Returns:
        The vertices that are corners, canonically ordered, shape ``(k, 2)``; ``EMPTY``
        when fewer than three corners remain (no interior).
    """
    v = _as_vertices(vertices)
    eps = tol * _scale(v)
    pts: list[tuple[float, float]] = []
    for x, y in v.tolist():
        if not pts or math.hypot(x - pts[-1][0], y - pts[-1][1]) > eps:
            pts.append((x, y))
    while len(pts) > 1 and math.hypot(pts[0][0] - pts[-1][0], pts[0][1] - pts[-1][1]) <= eps:
        pts.pop()
    changed = True
    while changed and len(pts) >= 3:
        changed = False
        i = 0
        while len(pts) >= 3 and i < len(pts):
            (px, py), (x, y), (nx, ny) = pts[i - 1], pts[i], pts[(i + 1) % len(pts)]
            cx, cy = nx - px, ny - py
            lc = math.hypot(cx, cy)
            # A corner lies strictly right of the chord of its neighbours (CCW); spikes and
            # points on a straight edge do not. After a removal, re-test the previous one.
            if lc <= eps or (cx * (y - py) - cy * (x - px)) / lc > -eps:
                del pts[i]
                i = max(i - 1, 0)
                changed = True
            else:
                i += 1
    if len(pts) < 3:
        return EMPTY.copy()
    return canonical_order(np.array(pts))


def convex_hull(points: npt.ArrayLike, tol: float = _REL_TOL) -> np.ndarray:
    """Return the convex hull of points, CCW and canonically ordered (Andrew's chain).

    Args:
        points: points, shape ``(k, 2)``.
        tol: relative tolerance for dropping collinear points.

    Returns:
        Hull vertices, shape ``(m, 2)``; ``EMPTY`` if the hull has no interior.
    """
    p = _as_vertices(points)
    if len(p) < 3:
        return EMPTY.copy()
    return simplify(geometry.convex_hull(p), tol)


def sum_with_segment(vertices: npt.ArrayLike, lo: float, hi: float) -> np.ndarray:
    """Return the Minkowski sum ``P ⊕ {(d, 0) : lo ≤ d ≤ hi}`` of a convex polygon, exactly.

    A Minkowski sum of convex polygons is the hull of the sums of their vertices, so this
    is the hull of ``P + (lo, 0)`` and ``P + (hi, 0)``: a goal widened by a foothold
    region along the position axis.

    Args:
        vertices: convex polygon, CCW, shape ``(m, 2)``.
        lo: the segment's lower end along the position axis [m], ``lo ≤ hi``.
        hi: its upper end [m].

    Returns:
        The sum's vertices, CCW and canonically ordered, shape ``(k, 2)``.
    """
    v = _as_vertices(vertices)
    if lo == hi == 0.0:
        return simplify(v)
    return convex_hull(np.concatenate([v + np.array([lo, 0.0]), v + np.array([hi, 0.0])]))


def inside(vertices: npt.ArrayLike, region: npt.ArrayLike, rel_tol: float) -> bool:
    """Whether every vertex lies in the convex CCW ``region``, within a relative tolerance.

    Args:
        vertices: points, shape ``(k, 2)``.
        region: convex polygon, CCW, shape ``(m, 2)``; fewer than three vertices hold nothing.
        rel_tol: slack on each edge, times ``1 + max |coordinate|`` of both.
    """
    v, r = _as_vertices(vertices), _as_vertices(region)
    if len(r) < 3:
        return False
    scale = 1.0 + float(np.max(np.abs(np.concatenate([v, r]))))
    return bool(contains(r, v, tol=rel_tol * scale).all())


def contains(vertices: npt.ArrayLike, points: npt.ArrayLike, tol: float = 0.0) -> np.ndarray:
    """Return which points lie in the convex CCW polygon, within distance ``tol``.

    Args:
        vertices: convex polygon, CCW, shape ``(m, 2)``.
        points: query points, shape ``(k, 2)`` or ``(2,)``.
        tol: absolute tolerance [same units as the coordinates]; positive accepts points
            up to ``tol`` outside each edge line.

    Returns:
        Boolean array of shape ``(k,)`` (all False for an empty polygon).
    """
    v = _as_vertices(vertices)
    q = np.atleast_2d(np.asarray(points, dtype=float))  # (k, 2)
    if len(v) < 3:
        return np.zeros(len(q), dtype=bool)
    normals, offsets = halfplanes(v)
    return np.all(q @ normals.T - offsets <= tol, axis=1)


def _clip(
    poly: list[tuple[float, float]], nx: float, ny: float, c: float, eps: float
) -> list[tuple[float, float]]:
    """Clip a convex polygon by ``nx x + ny y <= c`` (Sutherland-Hodgman, unit normal)."""
    n = len(poly)
    if n == 0:
        return poly
    vals = [nx * x + ny * y - c for x, y in poly]
    if max(vals) <= eps:
        return poly
    out: list[tuple[float, float]] = []
    for i in range(n):
        j = (i + 1) % n
        vi, vj = vals[i], vals[j]
        if vi <= eps:
            out.append(poly[i])
        # A strict crossing: points within eps of the line count as on it, so that no
        # near-duplicate intersection point is created next to them.
        if (vi < -eps and vj > eps) or (vi > eps and vj < -eps):
            (xi, yi), (xj, yj) = poly[i], poly[j]
            s = vi / (vi - vj)
            out.append((xi + s * (xj - xi), yi + s * (yj - yi)))
    return out


def clip_halfplane(
    vertices: npt.ArrayLike, normal: npt.ArrayLike, offset: float, eps: float = 0.0
) -> np.ndarray:
    """Return the convex polygon ``vertices`` cut by ``normal . x <= offset`` (unit normal).

    Args:
        vertices: convex CCW polygon, shape ``(k, 2)``.
        normal: unit normal, shape ``(2,)``.
        offset: the halfplane's offset.
        eps: points within ``eps`` of the line count as on it.

    Returns:
        The clipped polygon, CCW, shape ``(m, 2)`` (``m < 3``: nothing is left).
    """
    n = np.asarray(normal, dtype=float)
    poly = [(float(x), float(y)) for x, y in np.asarray(vertices, dtype=float)]
    out = _clip(poly, float(n[0]), float(n[1]), float(offset), eps)
    return np.array(out, dtype=float).reshape(-1, 2)


def clip_convex(a: npt.ArrayLike, b: npt.ArrayLike, tol: float = _REL_TOL) -> np.ndarray:
    """Return the intersection of two convex CCW polygons, ``O(|a| |b|)``.

    Args:
        a: first polygon, CCW, shape ``(m, 2)``.
        b: second polygon, CCW, shape ``(k, 2)``.
        tol: relative tolerance for points on an edge and for simplification.

    Returns:
        The intersection, CCW and canonically ordered, shape ``(l, 2)``; ``EMPTY`` when it
        has no interior.
    """
    va, vb = _as_vertices(a), _as_vertices(b)
    if len(va) < 3 or len(vb) < 3:
        return EMPTY.copy()
    eps = tol * _scale(va, vb)
    normals, offsets = halfplanes(vb)
    poly = [tuple(p) for p in va]
    for (nx, ny), c in zip(normals.tolist(), offsets.tolist(), strict=True):
        poly = _clip(poly, nx, ny, c, eps)
        if len(poly) < 3:
            return EMPTY.copy()
    return simplify(np.array(poly), tol)


def halfplane_intersection(
    normals: npt.ArrayLike, offsets: npt.ArrayLike, tol: float = _REL_TOL
) -> np.ndarray:
    """Return the polygon ``{x : N x <= h}``, CCW and canonically ordered.

    Rows with a zero normal are kept as the constant test ``0 <= h`` (a negative ``h``
    makes the set empty). The rows are normalised, then a box is clipped twice: first a
    huge box, to find the extent, then a box slightly larger than that extent, so the
    result's rounding error is relative to its own size. ``O(r k)`` for ``r`` rows and
    ``k`` vertices.

    Args:
        normals: ``N``, shape ``(r, 2)``.
        offsets: ``h``, shape ``(r,)``.
        tol: relative tolerance for points on an edge and for simplification.

    Returns:
        Vertices, shape ``(m, 2)``; ``EMPTY`` when the set has no interior.

    Raises:
        ValueError: if the set is unbounded.
    """
    n = np.asarray(normals, dtype=float).reshape(-1, 2)
    h = np.asarray(offsets, dtype=float).ravel()
    if len(h) != len(n):
        raise ValueError(f"{len(n)} normals but {len(h)} offsets")
    norms = np.linalg.norm(n, axis=1)
    zero = norms == 0.0
    if np.any(h[zero] < 0.0):
        return EMPTY.copy()
    n, h, norms = n[~zero], h[~zero], norms[~zero]
    n = n / norms[:, None]
    h = h / norms
    rows = list(zip(n[:, 0].tolist(), n[:, 1].tolist(), h.tolist(), strict=True))

    def clip_box(lo: np.ndarray, hi: np.ndarray, eps: float) -> list[tuple[float, float]]:
        poly = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
        for nx, ny, c in rows:
            poly = _clip(poly, nx, ny, c, eps)
            if len(poly) < 3:
                return []
        return poly

    big = 1e6 * (1.0 + (float(np.max(np.abs(h))) if len(h) else 0.0))
    # No tolerance in the first pass: a tolerance relative to the huge box could swallow a
    # thin polygon, and this pass only measures the extent.
    first = clip_box(np.array([-big, -big]), np.array([big, big]), 0.0)
    if not first:
        return EMPTY.copy()
    p = np.array(first)
    if np.any(np.abs(p) >= 0.5 * big):
        raise ValueError("the halfplanes do not bound a polygon (unbounded intersection)")
    lo, hi = p.min(axis=0), p.max(axis=0)
    pad = 0.01 * (hi - lo) + 1e-9 * _scale(p)
    second = clip_box(lo - pad, hi + pad, tol * _scale(lo, hi))
    if not second:
        return EMPTY.copy()
    return simplify(np.array(second), tol)


def box(y_limits: tuple[float, float], yd_limits: tuple[float, float]) -> np.ndarray:
    """Return the box ``[y_lo, y_hi] x [yd_lo, yd_hi]`` as a CCW polygon.

    Args:
        y_limits: ``(lo, hi)`` of the position [m].
        yd_limits: ``(lo, hi)`` of the velocity [m/s].

    Returns:
        Vertices, shape ``(4, 2)``, starting at the lower-left corner.

    Raises:
        ValueError: if a range is empty or not finite.
    """
    a, b = float(y_limits[0]), float(y_limits[1])
    c, d = float(yd_limits[0]), float(yd_limits[1])
    if not (math.isfinite(a + b + c + d) and a < b and c < d):
        raise ValueError(f"a box needs finite lo < hi, got y {y_limits}, y' {yd_limits}")
    return np.array([[a, c], [b, c], [b, d], [a, d]])
