"""Flow-tube cross sections: exact polygons, path constraints, shifts.

The paper's LP baseline is :mod:`chekhov_compile.flowtubes.lp_slicing`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from chekhov_compile.flowtubes import polygon
from chekhov_run.core.siso import transition

__all__ = [
    "CrossSections",
    "PathConstraints",
    "compute_cross_sections",
    "path_cross_sections",
    "sections_from_polygons",
    "sum_with_segments",
    "shift_sections",
]

# Relative tolerance (of the goal's extent) under which the input segment counts as a
# point and an edge of the goal as parallel to it. Dropping a vertex that sticks out by
# less than this keeps the section an inner approximation.
_REL_TOL = 1e-12


@dataclass(frozen=True, eq=False)
class CrossSections:
    """Cross sections of one flow tube at remaining durations ``d_0 < d_1 < ...``.

    V-form: polygon ``k`` is ``vertices[offsets[k]:offsets[k + 1]]``, counter-clockwise,
    starting at its lowest ``y`` (then lowest ``y'``): the ragged layout of the artifact.
    H-form: ``x0`` is in section ``k`` iff ``normals[k] @ x0 <= h[k]`` row by row. Rows are
    unit vectors, so ``h[k] - normals[k] @ x0`` is the distance to each edge line; padding
    rows repeat a real row, and an empty section has the single row ``0 . x0 <= -1``.

    Attributes:
        durations: remaining durations ``d`` [s], shape ``(n,)``.
        vertices: all polygons' vertices [m, m/s], shape ``(m, 2)``.
        offsets: start of each polygon in ``vertices``, shape ``(n + 1,)``, int64.
        normals: unit normals of the H-form in ``x0``, shape ``(n, r, 2)``.
        h: offsets of the H-form [m-ish: distance units], shape ``(n, r)``.
        area_loss: the largest share of a section's area that an inward simplification
            removed (stepwise sections, :mod:`.stepwise`); 0 for exact polygons.
    """

    durations: np.ndarray  # (n,) [s]
    vertices: np.ndarray  # (m, 2)
    offsets: np.ndarray  # (n + 1,)
    normals: np.ndarray  # (n, r, 2)
    h: np.ndarray  # (n, r)
    area_loss: float = 0.0

    def __len__(self) -> int:
        return len(self.durations)

    @property
    def counts(self) -> np.ndarray:
        """Number of vertices of each section, shape ``(n,)``."""
        return np.diff(self.offsets)

    def polygon(self, k: int) -> np.ndarray:
        """Return the vertices of section ``k`` (a view), shape ``(m_k, 2)``."""
        return self.vertices[self.offsets[k] : self.offsets[k + 1]]

    def polygons(self) -> list[np.ndarray]:
        """Return every section's vertices, in duration order."""
        return [self.polygon(k) for k in range(len(self))]

    def margins(self, x0: npt.ArrayLike) -> np.ndarray:
        """Return ``min_j (h_j - n_j . x0)`` per section: > 0 inside, < 0 outside.

        Args:
            x0: a state ``(y, y')`` [m, m/s], shape ``(2,)``.

        Returns:
            Shape ``(n,)``; inside a section this is the distance to its boundary.
        """
        x = np.asarray(x0, dtype=float)
        return np.min(self.h - self.normals @ x, axis=1)

    def contains(self, x0: npt.ArrayLike, tol: float = 0.0) -> np.ndarray:
        """Return which sections contain ``x0`` (within distance ``tol``), shape ``(n,)``."""
        return self.margins(x0) >= -tol

    def translated(self, delta: float, n: int | None = None) -> CrossSections:
        """Return the first ``n`` sections (all by default) moved by ``(delta, 0)``.

        ``vertices + (δ, 0)`` and ``h + N[:, 0] δ``: the H-form of the moved polygon
        (``N (x − (δ, 0)) ≤ h`` iff ``N x ≤ h + N (δ, 0)``). :mod:`.section_cache` says
        why a translated goal has exactly the translated sections.
        """
        n = len(self) if n is None else n
        end = int(self.offsets[n])
        vertices = self.vertices[:end].copy()
        vertices[:, 0] += delta
        normals = self.normals[:n]
        return CrossSections(
            durations=self.durations[:n].copy(),
            vertices=vertices,
            offsets=self.offsets[: n + 1].copy(),
            normals=normals.copy(),
            h=self.h[:n] + normals[..., 0] * delta,
            area_loss=self.area_loss,
        )


def _check_goal(goal: npt.ArrayLike) -> np.ndarray:
    g = np.asarray(goal, dtype=float)
    if g.ndim != 2 or g.shape[1] != 2 or len(g) < 3:
        raise ValueError(f"a goal is a polygon of shape (m >= 3, 2), got {g.shape}")
    if not polygon.is_convex(g):
        raise ValueError("the goal must be a convex polygon in counter-clockwise order")
    return g


def _check_v(v_limits: tuple[float, float]) -> tuple[float, float]:
    v_lo, v_hi = float(v_limits[0]), float(v_limits[1])
    if not (math.isfinite(v_lo) and math.isfinite(v_hi) and v_lo <= v_hi):
        raise ValueError(f"the input interval must be finite with lo <= hi, got {v_limits}")
    return v_lo, v_hi


def _ragged(points: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pack the masked rows of ``points`` ``(n, k, 2)`` into canonical CCW ragged form."""
    n, k = mask.shape
    counts = mask.sum(axis=1)  # (n,)
    y = np.where(mask, points[..., 0], np.inf)
    cand = mask & (y == y.min(axis=1, keepdims=True))
    start = np.argmin(np.where(cand, points[..., 1], np.inf), axis=1)  # (n,)
    # Valid slots first, in order; the start's rank among them; then rotate.
    compact = np.argsort(~mask, axis=1, kind="stable")  # (n, k)
    rank = np.cumsum(mask, axis=1)[np.arange(n), start] - 1  # (n,)
    j = np.arange(k)[None, :]
    safe = np.maximum(counts, 1)[:, None]
    idx = compact[np.arange(n)[:, None], (rank[:, None] + j) % safe]  # (n, k)
    ordered = points[np.arange(n)[:, None], idx]  # (n, k, 2)
    keep = j < counts[:, None]
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    return ordered[keep], offsets


def sum_with_segments(g: np.ndarray, p: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the Minkowski sums ``G + [p_i, p_i + s_i]``, one polygon or one per segment.

    The sum keeps the vertices on the back chain of ``G`` (edges whose outward normal has
    ``n . s < 0``) and translates the front chain by ``s``; the two vertices extreme along
    ``s``'s normal appear twice, which inserts the edges ``+-s``. A segment shorter than
    ``1e-12`` of ``G``'s extent counts as a point, an edge nearly parallel to it as
    parallel (its collinear end vertex is dropped). Repeated vertices (zero-length edges)
    are neither front nor back, so a batch of polygons can be padded by repeating a
    vertex.

    Args:
        g: the polygon ``G``, convex, CCW, shape ``(m, 2)``; or one polygon per segment,
            shape ``(n, m, 2)``.
        p: start of each segment, shape ``(n, 2)``.
        s: direction and length of each segment, shape ``(n, 2)``.

    Returns:
        ``(points, mask)``: candidate vertices, shape ``(n, 2m, 2)``, and which of them are
        vertices of each sum, shape ``(n, 2m)``; in CCW order along the second axis.
    """
    n, m = len(s), g.shape[-2]
    batch = g.ndim == 3
    s_norm = np.hypot(s[:, 0], s[:, 1])  # (n,)
    nrm = np.stack([-s[:, 1], s[:, 0]], axis=1)  # (n, 2) s turned by +90 degrees
    nxt = np.arange(1, m + 1) % m  # index of the next vertex (cheaper than np.roll)
    prv = np.arange(-1, m - 1) % m
    if batch:
        extent = np.max(np.ptp(g, axis=1), axis=1)  # (n,)
        z = np.einsum("nj,nmj->nm", nrm, g)  # (n, m) height of each vertex across s
        e = g[:, nxt] - g  # (n, m, 2) edge i from vertex i to i + 1
        e_len = np.hypot(e[..., 0], e[..., 1])  # (n, m)
    else:
        extent = float(np.max(np.ptp(g, axis=0)))
        z = nrm @ g.T  # (n, m)
        e = g[nxt] - g  # (m, 2)
        e_len = np.hypot(e[:, 0], e[:, 1])[None, :]
    point = s_norm <= _REL_TOL * extent  # (n,) the segment is a point
    dz = z[:, nxt] - z  # (n, m) = nrm . e_i
    tol_e = _REL_TOL * s_norm[:, None] * e_len
    front_e = (dz > tol_e) & ~point[:, None]  # (n, m) outward normal . s > 0
    back_e = (dz < -tol_e) | point[:, None]
    front_v = front_e | front_e[:, prv]  # (n, m) touches a front edge
    back_v = back_e | back_e[:, prv]
    bottom = back_e[:, prv] & front_e  # the chains meet: g_i, then g_i + s
    g_b = g if batch else np.broadcast_to(g, (n, m, 2))
    g_s = g_b + s[:, None, :]
    first = np.where((front_v & ~bottom)[..., None], g_s, g_b)
    second = np.where(bottom[..., None], g_s, g_b)
    pts = np.stack([first, second], axis=2).reshape(n, 2 * m, 2) + p[:, None, :]
    mask = np.stack([front_v | back_v, front_v & back_v], axis=2).reshape(n, 2 * m)
    return pts, mask


def compute_cross_sections(
    kp: float,
    kd: float,
    goal: npt.ArrayLike,
    v_limits: tuple[float, float],
    durations: npt.ArrayLike,
) -> CrossSections:
    """Return the exact cross sections of the flow tube into ``goal``, all durations at once.

    ``CS(d) = {x0 : exists v in [v_lo, v_hi], Phi(d) x0 + gamma(d) v in G}
    = Phi(d)^-1 (G + (-gamma(d) [v_lo, v_hi]))``. The Minkowski sum of the convex
    polygon ``G`` with the segment ``[p, p + s]``, ``p = -gamma v_lo``,
    ``s = -gamma (v_hi - v_lo)``, keeps the vertices on the back chain of ``G`` (edges
    whose outward normal has ``n . s < 0``) and translates the front chain by ``s``; the two
    vertices extreme along ``s``'s normal appear twice, which inserts the edges ``+-s``. So
    it has at most ``|G| + 2`` vertices, and ``det Phi = e^{-kd d} > 0`` keeps them CCW.
    The H-form is ``N Phi(d) x0 <= h_G(N) + max_v(-N gamma(d) v)`` over ``G``'s edge
    normals and ``+-gamma(d)`` turned by 90 degrees (support ``h_G``), normalised.

    ``gamma(0) = 0`` gives ``CS(0) = G``; ``v_lo = v_hi`` gives a translate of ``G``
    mapped back; neither creates repeated vertices. ``O(n |G|)`` numpy work.

    Args:
        kp: position gain [1/s^2].
        kd: velocity gain [1/s].
        goal: goal polygon ``G``, convex, CCW, shape ``(m, 2)`` [m, m/s].
        v_limits: ``(v_lo, v_hi)`` of ``v = kp y_set + kd yd_set`` [m/s^2], finite.
        durations: remaining durations ``d`` [s], shape ``(n,)``.

    Returns:
        The sections, ``|G| + 2`` H-rows each.

    Raises:
        ValueError: if the goal is not a convex CCW polygon, the inputs are unbounded, or
            a section overflows floating point (e.g. ``kd d`` beyond ~700).
    """
    g = _check_goal(goal)  # (m, 2)
    v_lo, v_hi = _check_v(v_limits)
    d = np.atleast_1d(np.asarray(durations, dtype=float)).ravel()  # (n,)
    phi, gamma = transition(kp, kd, d)  # (n, 2, 2), (n, 2)
    n, m = len(d), len(g)

    # V-form: the Minkowski sum G + [p, p + s], then Phi^-1.
    p = -gamma * v_lo  # (n, 2)
    s = -gamma * (v_hi - v_lo)  # (n, 2)
    pts, mask = sum_with_segments(g, p, s)  # (n, 2m, 2), (n, 2m)
    # Phi^-1 = adj(Phi) / det Phi with the exact det Phi = e^{-kd d} (no cancellation).
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported below
        pts = pts @ _inverse(phi, d, kd).transpose(0, 2, 1)  # (n, 2m, 2)
    vertices, offsets = _ragged(pts, mask)
    if not np.all(np.isfinite(vertices)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(pts), axis=(1, 2)))[0])
        raise ValueError(
            f"cross sections overflow from d = {d[bad]:g} s (e^(A d) beyond floating point); "
            "shorten the horizon"
        )

    # H-form in the goal's frame, then pulled back through Phi.
    gn, gh = polygon.halfplanes(g)  # (m, 2), (m,)
    ng = gn @ gamma.T  # (m, n) = n_i . gamma
    h_goal = gh[:, None] + np.maximum(-ng * v_lo, -ng * v_hi)  # (m, n)
    gam_norm = np.hypot(gamma[:, 0], gamma[:, 1])  # (n,)
    zero = gam_norm == 0.0
    perp = np.stack([-gamma[:, 1], gamma[:, 0]], axis=1) / np.where(zero, 1.0, gam_norm)[:, None]
    proj = perp @ g.T  # (n, m)
    rows = np.empty((n, m + 2, 2))
    rows[:, :m] = gn[None]
    rows[:, m] = perp
    rows[:, m + 1] = -perp
    h = np.empty((n, m + 2))
    h[:, :m] = h_goal.T
    h[:, m] = proj.max(axis=1)
    h[:, m + 1] = -proj.min(axis=1)
    # gamma = 0 (d = 0): the two extra rows are undefined; repeat the first goal row.
    rows[zero, m:] = gn[0]
    h[zero, m:] = h_goal[0, zero][:, None]
    normals = rows @ phi  # (n, r, 2) = N Phi
    scale = np.linalg.norm(normals, axis=2)  # (n, r)
    return CrossSections(
        durations=d.copy(),
        vertices=vertices,
        offsets=offsets,
        normals=normals / scale[..., None],
        h=h / scale,
    )


def sections_from_polygons(
    durations: npt.ArrayLike, polygons: Sequence[np.ndarray]
) -> CrossSections:
    """Return a ``CrossSections`` built from given convex CCW polygons (H-form from edges).

    Args:
        durations: remaining durations [s], shape ``(n,)``.
        polygons: one convex CCW polygon per duration, shape ``(m_k, 2)``; an empty
            polygon (shape ``(0, 2)``) is an empty section.

    Returns:
        The sections, canonically ordered, H-rows padded by repeating the first row.
    """
    d = np.atleast_1d(np.asarray(durations, dtype=float)).ravel()
    if len(polygons) != len(d):
        raise ValueError(f"{len(d)} durations but {len(polygons)} polygons")
    polys = [polygon.canonical_order(np.asarray(p, dtype=float).reshape(-1, 2)) for p in polygons]
    r = max([len(p) for p in polys] + [1])
    normals = np.zeros((len(d), r, 2))
    h = np.full((len(d), r), -1.0)
    for k, poly in enumerate(polys):
        if len(poly) >= 3:
            nk, hk = polygon.halfplanes(poly)
            normals[k, : len(poly)], h[k, : len(poly)] = nk, hk
            normals[k, len(poly) :], h[k, len(poly) :] = nk[0], hk[0]
    counts = np.array([len(p) for p in polys], dtype=np.int64)
    offsets = np.zeros(len(d) + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    vertices = np.concatenate(polys + [np.zeros((0, 2))], axis=0)
    return CrossSections(
        durations=d.copy(), vertices=vertices, offsets=offsets, normals=normals, h=h
    )


def _inverse(phi: np.ndarray, durations: np.ndarray, kd: float | None) -> np.ndarray:
    """Return ``Phi^-1 = adj(Phi) / det Phi``, with the exact ``det = e^{-kd d}`` if known."""
    adj = np.empty_like(phi)
    adj[:, 0, 0], adj[:, 1, 1] = phi[:, 1, 1], phi[:, 0, 0]
    adj[:, 0, 1], adj[:, 1, 0] = -phi[:, 0, 1], -phi[:, 1, 0]
    if kd is None:
        det = phi[:, 0, 0] * phi[:, 1, 1] - phi[:, 0, 1] * phi[:, 1, 0]
        return adj / det[:, None, None]
    return adj * np.exp(kd * durations)[:, None, None]


def shift_sections(
    sections: CrossSections,
    phi: npt.ArrayLike,
    delta: npt.ArrayLike,
    kd: float | None = None,
) -> CrossSections:
    """Return the sections of the goal translated by ``delta``: ``CS(d) + Phi(d)^-1 delta``.

    For a linear system, ``x(d) in G + delta`` iff ``x0 - Phi^-1 delta`` reaches ``G``; the
    paper's incremental shifting of flow tubes is exact here. The canonical vertex order
    survives a translation (up to a rounding tie in the lowest ``y``).

    Args:
        sections: the sections for goal ``G``.
        phi: ``Phi(d)`` for the same durations, shape ``(n, 2, 2)``.
        delta: translation of the goal [m, m/s], shape ``(2,)``.
        kd: the velocity gain [1/s], if known: then ``det Phi = e^{-kd d}`` is exact and
            ``Phi^-1`` is accurate elementwise; otherwise the error grows with the
            condition number of ``Phi``.

    Returns:
        The sections for goal ``G + delta``.
    """
    f = np.asarray(phi, dtype=float).reshape(-1, 2, 2)  # (n, 2, 2)
    dl = np.asarray(delta, dtype=float).reshape(2)
    shift = _inverse(f, sections.durations, kd) @ dl  # (n, 2)
    counts = sections.counts
    empty = np.all(sections.normals == 0.0, axis=2)  # (n, r) the rows "0 <= -1"
    h = sections.h + np.where(empty, 0.0, np.einsum("nrj,nj->nr", sections.normals, shift))
    return CrossSections(
        durations=sections.durations.copy(),
        vertices=sections.vertices + np.repeat(shift, counts, axis=0),
        offsets=sections.offsets.copy(),
        normals=sections.normals.copy(),
        h=h,
        area_loss=sections.area_loss,
    )


@dataclass(frozen=True, eq=False)
class PathConstraints:
    """Rows ``lo <= a1 y + a2 y' + a3 y_set + a4 yd_set <= hi`` held at every control step.

    Attributes:
        rows: coefficients ``(a1, a2, a3, a4)``, shape ``(r, 4)``.
        lo: lower bounds, shape ``(r,)`` (``-inf`` for none).
        hi: upper bounds, shape ``(r,)`` (``+inf`` for none).
    """

    rows: np.ndarray  # (r, 4)
    lo: np.ndarray  # (r,)
    hi: np.ndarray  # (r,)

    @classmethod
    def build(cls, rows: npt.ArrayLike, lo: npt.ArrayLike, hi: npt.ArrayLike) -> PathConstraints:
        """Return validated copies of the rows and bounds.

        Args:
            rows: shape ``(r, 4)``.
            lo: shape ``(r,)``.
            hi: shape ``(r,)``.

        Returns:
            The constraints.

        Raises:
            ValueError: on mismatched shapes or ``lo > hi``.
        """
        a = np.array(rows, dtype=float).reshape(-1, 4)
        lo_a = np.array(lo, dtype=float).reshape(-1)
        hi_a = np.array(hi, dtype=float).reshape(-1)
        if not len(a) == len(lo_a) == len(hi_a):
            raise ValueError(f"{len(a)} rows, {len(lo_a)} lower and {len(hi_a)} upper bounds")
        if np.any(lo_a > hi_a):
            raise ValueError("path constraints need lo <= hi on every row")
        return cls(rows=a, lo=lo_a, hi=hi_a)


def _project_polytope(
    m: np.ndarray, f: np.ndarray, scale: np.ndarray, centre: np.ndarray
) -> np.ndarray:
    """Return the projection onto the first two coordinates of ``{z : M z <= f}``.

    Vertex enumeration by qhull (dual convex hull about a Chebyshev centre from an LP),
    then the planar hull of the projected vertices: exact up to rounding. The variables are
    first scaled to ``z = centre + scale * w`` for conditioning.
    """
    from scipy.optimize import linprog
    from scipy.spatial import HalfspaceIntersection, QhullError

    ms = m * scale[None, :]
    fs = f - m @ centre
    norms = np.linalg.norm(ms, axis=1)
    keep = norms > 0.0
    if np.any(fs[~keep] < 0.0):
        return polygon.EMPTY.copy()
    ms, fs, norms = ms[keep] / norms[keep, None], fs[keep] / norms[keep], np.ones(keep.sum())
    dim = ms.shape[1]
    cost = np.zeros(dim + 1)
    cost[-1] = -1.0
    res = linprog(
        cost,
        A_ub=np.hstack([ms, norms[:, None]]),
        b_ub=fs,
        bounds=[(None, None)] * dim + [(0.0, 10.0)],
        method="highs",
    )
    if res.status != 0 or res.x[-1] <= 1e-10:
        return polygon.EMPTY.copy()  # empty, or no interior
    try:
        hs = HalfspaceIntersection(np.hstack([ms, -fs[:, None]]), res.x[:dim])
    except QhullError:  # pragma: no cover - qhull failing on a full-dimensional polytope
        return polygon.EMPTY.copy()
    w = hs.intersections[:, :2]
    return polygon.convex_hull(centre[:2] + scale[:2] * w)


def path_cross_sections(
    kp: float,
    kd: float,
    goal: npt.ArrayLike,
    y_set_limits: tuple[float, float],
    yd_set_limits: tuple[float, float],
    path: PathConstraints,
    control_period: float,
    n_steps: int,
) -> CrossSections:
    """Return exact cross sections under path constraints, for ``d = k Delta, k = 0..n_steps``.

    With the input ``u = (y_set, yd_set)`` held constant in its box, ``x(k Delta) =
    Phi_k x0 + gamma_k (kp y_set + kd yd_set)``. Section ``K`` is the projection onto
    ``x0`` of the polytope in ``(x0, u)``: goal rows at step ``K``, every path row at steps
    ``0..K``, the box on ``u``. A path row involves ``u`` itself, not only ``v``, so ``u``
    stays two-dimensional; setpoints whose limits are equal are substituted, and setpoints
    that appear nowhere (zero gain, zero path coefficients) dropped, leaving a polytope in
    ``R^2``, ``R^3`` or ``R^4``. Its vertices are enumerated exactly (qhull's dual hull,
    about a Chebyshev centre found by an LP) and projected; the planar hull of the
    projections is the section. Redundant rows vanish in the hull. Cost per section: one
    LP and one hull over ``R = 2 r (K + 1) + |G| + 4`` rows, ``O(R log R)`` in practice,
    so ``O(r n_steps^2)`` for the tube. Without path rows this equals
    ``compute_cross_sections`` (tested).

    Args:
        kp: position gain [1/s^2].
        kd: velocity gain [1/s].
        goal: goal polygon, convex, CCW, shape ``(m, 2)`` [m, m/s].
        y_set_limits: ``(lo, hi)`` of ``y_set`` [m], finite.
        yd_set_limits: ``(lo, hi)`` of ``yd_set`` [m/s], finite.
        path: the path constraints.
        control_period: ``Delta`` [s].
        n_steps: last step ``K`` (sections for ``K = 0..n_steps``).

    Returns:
        The sections (an empty polygon where no state works).
    """
    g = _check_goal(goal)
    boxes = np.array([y_set_limits, yd_set_limits], dtype=float)  # (2, 2)
    if not np.all(np.isfinite(boxes)) or np.any(boxes[:, 0] > boxes[:, 1]):
        raise ValueError(f"setpoint limits must be finite with lo <= hi, got {boxes.tolist()}")
    gn, gh = polygon.halfplanes(g)
    steps = np.arange(n_steps + 1)
    d = steps * float(control_period)
    phi, gamma = transition(kp, kd, d)  # (K + 1, 2, 2), (K + 1, 2)
    b = np.array([kp, kd])
    a_x, a_u = path.rows[:, :2], path.rows[:, 2:]  # (r, 2), (r, 2)
    free_idx, fixed_u = setpoint_split(b, a_u, boxes)
    exact = compute_cross_sections(
        kp,
        kd,
        g,
        (
            float(np.sum(np.minimum(b * boxes[:, 0], b * boxes[:, 1]))),
            float(np.sum(np.maximum(b * boxes[:, 0], b * boxes[:, 1]))),
        ),
        d,
    )
    # Path rows at every step: coefficient on x0 is a Phi_k, on u it is (a . gamma_k) b + c.
    px = np.einsum("rj,kji->kri", a_x, phi)  # (K + 1, r, 2)
    pu = np.einsum("rj,kj->kr", a_x, gamma)[..., None] * b + a_u[None]  # (K + 1, r, 2)
    finite_hi, finite_lo = np.isfinite(path.hi), np.isfinite(path.lo)
    polys: list[np.ndarray] = []
    for k in range(n_steps + 1):
        # Goal at step K: N (Phi_K x0 + gamma_K b . u) <= h.
        gx = gn @ phi[k]  # (m, 2)
        gu = (gn @ gamma[k])[:, None] * b[None, :]  # (m, 2)
        blocks_x = [
            gx,
            px[: k + 1, finite_hi].reshape(-1, 2),
            -px[: k + 1, finite_lo].reshape(-1, 2),
        ]
        blocks_u = [
            gu,
            pu[: k + 1, finite_hi].reshape(-1, 2),
            -pu[: k + 1, finite_lo].reshape(-1, 2),
        ]
        rhs = [
            gh,
            np.tile(path.hi[finite_hi], k + 1),
            np.tile(-path.lo[finite_lo], k + 1),
        ]
        mx = np.concatenate(blocks_x)
        mu = np.concatenate(blocks_u)
        f = np.concatenate(rhs) - mu @ fixed_u
        nf = len(free_idx)
        box_rows, box_rhs = box_rows_of(boxes, free_idx)
        mm = np.vstack([np.hstack([mx, mu[:, free_idx]]), box_rows])
        ff = np.concatenate([f, box_rhs])
        ex = exact.polygon(k)
        lo_x, hi_x = ex.min(axis=0), ex.max(axis=0)
        centre = np.concatenate([(lo_x + hi_x) / 2, boxes[free_idx].mean(axis=1)])
        scale = np.concatenate(
            [np.maximum((hi_x - lo_x) / 2, 1e-12), np.ptp(boxes[free_idx], axis=1) / 2]
        )
        if nf == 1:
            polys.append(_eliminate_scalar(mm, ff, ex))
        else:
            polys.append(_project_polytope(mm, ff, scale, centre))
    return sections_from_polygons(d, polys)


def setpoint_split(
    b: np.ndarray, a_u: np.ndarray, boxes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Split the setpoints ``u = (y_set, yd_set)`` into free ones and fixed values.

    A setpoint is used if its gain ``b`` or a path row's coefficient ``a_u`` involves it;
    it is free if used and its box is not a point. Fixed ones are substituted at their
    lower bound, unused ones at 0.

    Args:
        b: (2,) the gains ``(kp, kd)``.
        a_u: (r, 2) the path rows' coefficients on ``u``.
        boxes: (2, 2) rows ``(lo, hi)`` of ``y_set`` and ``yd_set``.

    Returns:
        ``(free indices, fixed values (2,))``; the fixed values are 0 at free indices.
    """
    used = (b != 0.0) | np.any(a_u != 0.0, axis=0)
    free = used & (boxes[:, 0] < boxes[:, 1])  # (2,)
    fixed_u = np.where(free, 0.0, boxes[:, 0])  # value of substituted / unused setpoints
    fixed_u[~used] = 0.0
    return np.flatnonzero(free), fixed_u


def box_rows_of(boxes: np.ndarray, free_idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the rows ``lo_j ≤ u_j ≤ hi_j`` of the free setpoints over ``(x, u_free)``.

    Args:
        boxes: (2, 2) rows ``(lo, hi)`` of ``y_set`` and ``yd_set``.
        free_idx: the free setpoints, in the order of ``u_free``.

    Returns:
        ``(rows (2 nf, 2 + nf), right-hand sides (2 nf,))``.
    """
    nf = len(free_idx)
    rows = np.zeros((2 * nf, 2 + nf))
    rhs = np.zeros(2 * nf)
    for i, j in enumerate(free_idx):
        rows[2 * i, 2 + i], rhs[2 * i] = 1.0, boxes[j, 1]
        rows[2 * i + 1, 2 + i], rhs[2 * i + 1] = -1.0, -boxes[j, 0]
    return rows, rhs


def _eliminate_scalar(m: np.ndarray, f: np.ndarray, outer: np.ndarray) -> np.ndarray:
    """Project ``{(x, u) : M (x, u) <= f}`` (one scalar ``u``) onto ``x`` by Fourier–Motzkin.

    A row ``a.x + b u <= f`` with ``b > 0`` bounds ``u`` from above by ``(f - a.x) / b``, one
    with ``b < 0`` from below. Some ``u`` exists iff every lower bound is at most every upper
    bound, so the projection is the rows with ``b = 0`` and, for each pair (p above, n
    below), ``(a_p / b_p - a_n / b_n) . x <= f_p / b_p - f_n / b_n``. Many of those rows are
    redundant: the polygon starts as ``outer`` (a convex polygon known to contain the
    projection) and is clipped by the most violated row until no row is violated, each
    step a vectorised test of all rows against the current vertices.

    Args:
        m: ``(R, 3)`` rows in ``(x0, x0', u)``.
        f: ``(R,)`` right-hand sides.
        outer: a convex CCW polygon containing the projection, ``(k, 2)``.

    Returns:
        The projection, CCW and canonically ordered (``EMPTY`` when it has no interior).
    """
    if len(outer) < 3:
        return polygon.EMPTY.copy()
    b = m[:, 2]
    scale = np.abs(m).max(axis=1) + 1e-300
    zero = np.abs(b) <= 1e-14 * scale
    above, below = (b > 0) & ~zero, (b < 0) & ~zero
    ap, fp = m[above, :2] / b[above, None], f[above] / b[above]  # u <= fp - ap . x
    an, fn = m[below, :2] / b[below, None], f[below] / b[below]  # u >= fn - an . x
    normals = np.concatenate(
        [m[zero, :2], (ap[:, None, :] - an[None, :, :]).reshape(-1, 2)]
    )  # (z + |P||N|, 2)
    offsets = np.concatenate([f[zero], (fp[:, None] - fn[None, :]).ravel()])
    length = np.linalg.norm(normals, axis=1)
    flat = length == 0.0
    if np.any(offsets[flat] < 0.0):
        return polygon.EMPTY.copy()
    normals, offsets = normals[~flat] / length[~flat, None], offsets[~flat] / length[~flat]
    poly = np.asarray(outer, dtype=float)
    tol = _REL_TOL * (1.0 + float(np.max(np.abs(poly))))
    while len(poly) >= 3:
        violation = np.max(poly @ normals.T, axis=0) - offsets  # (rows,)
        worst = int(np.argmax(violation))
        if violation[worst] <= tol:
            break
        poly = polygon.clip_halfplane(poly, normals[worst], offsets[worst], tol)
    if len(poly) < 3:
        return polygon.EMPTY.copy()
    return polygon.canonical_order(polygon.simplify(poly))
