"""Validation of a polygon region's vertices: convex, of positive area, corners CCW."""

from __future__ import annotations

import math

from pydantic_core import PydanticCustomError

from chekhov_compile.plan.text import show
from chekhov_run.core import geometry

# Relative tolerance (of the polygon's extent) under which a point counts as lying on
# the hull boundary: user-typed collinear points are accepted, a real dent is not.
_HULL_TOL = 1e-9


def _distance_to_segment(
    p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]
) -> float:
    ab = (b[0] - a[0], b[1] - a[1])
    length2 = ab[0] ** 2 + ab[1] ** 2
    t = 0.0 if length2 == 0 else ((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / length2
    t = min(1.0, max(0.0, t))
    return math.hypot(p[0] - a[0] - t * ab[0], p[1] - a[1] - t * ab[1])


def _distance_to_boundary(p: tuple[float, float], hull: list[tuple[float, float]]) -> float:
    return min(
        _distance_to_segment(p, a, b) for a, b in zip(hull, hull[1:] + hull[:1], strict=True)
    )


def convex_vertices(vertices: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Check that points are the vertices of a convex polygon; return its corners CCW.

    Args:
        vertices: the points as written, at least three.

    Returns:
        The hull's corners, counter-clockwise from the lowest y (then the lowest y').

    Raises:
        PydanticCustomError: the polygon has zero area, or a point lies inside the others.
    """
    points = [(float(y), float(v)) for y, v in vertices]
    ys = [p[0] for p in points]
    vs = [p[1] for p in points]
    tol = _HULL_TOL * max(max(ys) - min(ys), max(vs) - min(vs))
    hull = [(float(y), float(v)) for y, v in geometry.convex_hull(points)]
    # Drop corners that are only rounding away from their neighbours' edge: a point
    # typed on an edge (0.1 + 0.2 ...) must not become a vertex with a 180° angle.
    removed = True
    while removed and len(hull) >= 3:
        removed = False
        for i in range(len(hull)):
            if _distance_to_segment(hull[i], hull[i - 1], hull[(i + 1) % len(hull)]) <= tol:
                del hull[i]
                removed = True
                break
    if len(hull) < 3:
        raise PydanticCustomError(
            "chekhov_degenerate",
            "polygon has zero area: its vertices are repeated or collinear",
        )
    start = hull.index(min(hull))
    hull = hull[start:] + hull[:start]  # from the lowest y, then the lowest y'
    corners = set(hull)
    for index, p in enumerate(points):
        if p not in corners and _distance_to_boundary(p, hull) > tol:
            raise PydanticCustomError(
                "chekhov_not_convex",
                "polygon is not convex: vertices[{index}] {point} lies inside the others",
                {"index": index, "point": f"[{show(p[0])}, {show(p[1])}]"},
            )
    return hull
