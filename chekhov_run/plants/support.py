"""Base-of-support polygons: convex hull, inward margin, projection of a ZMP onto them."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def convex_hull(points: npt.ArrayLike) -> np.ndarray:
    """Counter-clockwise convex hull of planar points (Andrew's monotone chain).

    Args:
        points: shape (n, 2) [m].

    Returns:
        Hull vertices, counter-clockwise, without repetition, shape (k, 2).
    """
    # Plain Python floats: for the handful of points of a base of support this is several
    # times faster than numpy scalar arithmetic.
    pts = sorted(set(map(tuple, np.asarray(points, dtype=float).reshape(-1, 2).tolist())))
    if len(pts) <= 2:
        return np.array(pts, dtype=float).reshape(-1, 2)

    def cross(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0.0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, ...]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0.0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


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
    edges = np.roll(v, -1, axis=0) - v  # (k, 2)
    normals = np.stack((edges[:, 1], -edges[:, 0]), axis=1)  # outward for CCW, (k, 2)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    offsets = np.einsum("ij,ij->i", normals, v) - margin  # (k,)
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


def halfplanes(vertices: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """H-form ``N p ≤ c`` of a convex counter-clockwise polygon with unit outward normals.

    Args:
        vertices: shape (k, 2) [m], k ≥ 3.

    Returns:
        ``N`` shape (k, 2) and ``c`` shape (k,) [m]; for an inside point,
        ``min(c − N p)`` is its distance to the boundary.
    """
    v = np.asarray(vertices, dtype=float)
    edges = np.roll(v, -1, axis=0) - v  # (k, 2)
    normals = np.stack((edges[:, 1], -edges[:, 0]), axis=1)  # (k, 2)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.einsum("ij,ij->i", normals, v)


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
