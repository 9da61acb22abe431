"""Convex polygons shared by the runtime and the compiler: the one hull and the one H-form.

A polygon is an ``(m, 2)`` array of vertices, counter-clockwise. Its H-form is
``{x : N x ≤ h}`` with unit outward normals, so ``min(h − N x)`` is the distance of an
inside point to the boundary (its *margin*) and is negative outside. A degenerate polygon
(fewer than three distinct vertices) contains nothing: its H-form is the single row
``0 · x ≤ −inf``, whose margin is −inf everywhere, so callers need no special case.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["EDGE_EPS", "Sections", "convex_hull", "halfplanes", "margin"]

EDGE_EPS = 1e-12  # edges shorter than this (in the coordinates' units) carry no direction


def convex_hull(points: npt.ArrayLike) -> np.ndarray:
    """Return the convex hull of planar points (Andrew's monotone chain), CCW.

    Strict corners only (collinear points dropped), no repetition, starting from the
    lexicographically smallest point.

    Args:
        points: shape ``(n, 2)``.

    Returns:
        Hull vertices, shape ``(k, 2)``; ``k < 3`` when the points span no area.
    """
    # Plain Python floats: for the handful of points of a base of support or a plan's
    # region this is several times faster than numpy scalar arithmetic.
    pts = sorted(set(map(tuple, np.asarray(points, dtype=np.float64).reshape(-1, 2).tolist())))
    if len(pts) <= 2:
        return np.array(pts, dtype=np.float64).reshape(-1, 2)

    def chain(seq: list[tuple[float, ...]]) -> list[tuple[float, ...]]:
        out: list[tuple[float, ...]] = []
        for p in seq:
            while len(out) >= 2:
                (ax, ay), (bx, by) = out[-2], out[-1]
                if (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax) > 0.0:
                    break
                out.pop()
            out.append(p)
        return out

    lower = chain(pts)
    upper = chain(pts[::-1])
    return np.array(lower[:-1] + upper[:-1], dtype=np.float64)


def halfplanes(vertices: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Return the H-form ``N x ≤ h`` of a convex CCW polygon, with unit outward normals.

    Edge ``i`` runs from vertex ``i`` to ``i + 1``; its outward normal is the edge turned
    by −90°, so ``N x − h`` is the signed distance to each edge's line. Zero-length edges
    (repeated vertices) are dropped; a polygon left with fewer than three vertices gives
    the one row ``0 · x ≤ −inf`` (contains nothing).

    Args:
        vertices: convex polygon, CCW, shape ``(m, 2)``.

    Returns:
        ``(normals, offsets)`` of shapes ``(k, 2)`` and ``(k,)``, ``k ≤ m``.

    Raises:
        ValueError: ``vertices`` is not of shape (m, 2).
    """
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 2:
        raise ValueError(f"expected vertices of shape (m, 2), got {v.shape}")
    if len(v) >= 2:
        e = np.roll(v, -1, axis=0) - v  # (m, 2)
        length = np.hypot(e[:, 0], e[:, 1])  # (m,)
        keep = length > EDGE_EPS
        v, e, length = v[keep], e[keep], length[keep]
    if len(v) < 3:
        return np.zeros((1, 2)), np.array([-np.inf])
    normals = np.stack([e[:, 1], -e[:, 0]], axis=1) / length[:, None]  # (k, 2)
    offsets = np.einsum("ij,ij->i", normals, v)  # (k,)
    return normals, offsets


def margin(normals: np.ndarray, offsets: np.ndarray, x: npt.ArrayLike) -> float:
    """Return ``min_i (h_i − N_i · x)``: the distance of ``x`` inside the polygon (< 0 outside).

    Args:
        normals: (k, 2) unit outward normals N.
        offsets: (k,) offsets h.
        x: (2,) the point.

    Returns:
        The margin, in the coordinates' units (−inf for a degenerate polygon).
    """
    return float((offsets - normals @ np.asarray(x, dtype=np.float64)).min())


class Sections:
    """H-forms of a grid of polygons (an activity's sections), padded for vectorised margins.

    ``margins(x)[t, k] = min_i (h[t, k, i] − N[t, k, i] · x)``; an empty or degenerate
    section has margin −inf.

    Args:
        vertices: (V, 2) every polygon's vertices, CCW, one after the other.
        offsets: (n_t · n_k + 1,) where each polygon starts in ``vertices``, row-major
            over ``(tube, step)``.
        shape: ``(n_t, n_k)``: tubes and steps (remaining ticks 0 … K).
    """

    def __init__(self, vertices: np.ndarray, offsets: np.ndarray, shape: tuple[int, int]) -> None:
        n_t, n_k = shape
        # All polygons at once from packed arrays (one vertex array plus offsets): one
        # H-form per polygon costs seconds on the ten-step walk's 50 000 sections.
        counts = np.diff(offsets)  # (P,)
        n_poly = len(counts)
        rows = max(3, int(counts.max(initial=0)))
        poly = np.repeat(np.arange(n_poly), counts)  # (V,) polygon of each vertex
        slot = np.arange(len(vertices)) - offsets[:-1][poly]  # (V,) its index in it
        following = np.arange(len(vertices)) + 1
        last = offsets[1:][counts > 0] - 1
        following[last] = offsets[:-1][counts > 0]  # close each polygon
        edges = vertices[following] - vertices  # (V, 2)
        length = np.linalg.norm(edges, axis=1)
        ok = length > EDGE_EPS  # zero-length edges say nothing
        normals = np.zeros_like(edges)
        normals[ok] = np.stack([edges[ok, 1], -edges[ok, 0]], axis=1) / length[ok, None]
        h = np.where(ok, np.einsum("ij,ij->i", normals, vertices), np.inf)
        packed_n = np.zeros((n_poly, rows, 2))  # padded rows: 0 · x ≤ inf
        packed_h = np.full((n_poly, rows), np.inf)
        packed_n[poly, slot] = normals
        packed_h[poly, slot] = h
        packed_h[counts < 3, 0] = -np.inf  # empty or degenerate: contains nothing
        self.normals: np.ndarray = packed_n.reshape(n_t, n_k, rows, 2)
        self.offsets: np.ndarray = packed_h.reshape(n_t, n_k, rows)

    def translated(self, delta: float) -> Sections:
        """Return these sections moved by ``(δ, 0)``: ``N x ≤ h + N_y δ``, the same normals.

        Padding rows (``0 · x ≤ +inf``) and empty sections (``−inf``) stay as they are.
        """
        moved = object.__new__(Sections)
        moved.normals = self.normals
        moved.offsets = self.offsets + self.normals[..., 0] * delta
        return moved

    def margins(self, x: np.ndarray, steps: np.ndarray | None = None) -> np.ndarray:
        """Return (n_tubes, n) margins of ``x`` in the sections of ``steps`` (all: K + 1) [m]."""
        if steps is None:
            return (self.offsets - self.normals @ x).min(axis=-1)
        return (self.offsets[:, steps] - self.normals[:, steps] @ x).min(axis=-1)

    def margin(self, tube: int, step: int, x: np.ndarray) -> float:
        """Return the margin of ``x`` in one section [m]."""
        return float((self.offsets[tube, step] - self.normals[tube, step] @ x).min())
