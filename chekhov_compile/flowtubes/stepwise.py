"""Viable (stepwise) cross sections: the states a setpoint re-chosen every tick brings home.

The paper's cross section ``CS(d)`` holds the states from which *one constant* setpoint
reaches the goal in ``d``. The dispatcher holds a setpoint for one control period ``Δ``
and may change it at every tick, so the states it can still bring home in ``k`` ticks are
the backward reachable set under piecewise-constant setpoints (``../shared/DESIGN.md``
§4b):

    S_0 = G,   S_k = Φ(Δ)⁻¹ (S_{k−1} ⊕ (−γ(Δ) V)),   V = [v_lo, v_hi].

Each step is a convex polygon ⊕ a segment (:func:`.cross_sections.sum_with_segments`, the
same code as the constant sections), then a 2×2 linear map: exact, at most two new
vertices. ``S_k ⊇ CS(kΔ)`` (a constant setpoint is one sequence). Sound: from any
``x ∈ S_k`` some ``v ∈ V`` keeps ``Φ(Δ) x + γ(Δ) v`` in ``S_{k−1}``. Exact: outside
``S_k`` no sequence of ``k`` admissible setpoints reaches ``G``.

Most new vertices are nearly collinear, so each ``S_{k−1}`` is simplified before the next
step by removing vertices *inward only* (a vertex of a convex polygon removed replaces
two edges by their chord: a subset), which keeps every later section sound; the share of
area lost is recorded. With path constraints the scalar input (or the two setpoints) is
eliminated exactly at every step.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from chekhov_compile.flowtubes import polygon
from chekhov_compile.flowtubes.cross_sections import (
    CrossSections,
    PathConstraints,
    _check_goal,
    _check_v,
    _eliminate_scalar,
    _inverse,
    _project_polytope,
    sections_from_polygons,
    sum_with_segments,
)
from chekhov_run.siso import transition

__all__ = [
    "DEFAULT_TOLERANCE",
    "MAX_VERTICES",
    "simplify_inward",
    "stepwise_cross_sections",
]

#: Share of a section's area a removed vertex may cut off (see :func:`simplify_inward`).
DEFAULT_TOLERANCE = 1e-4
#: Most vertices a section keeps: beyond, the vertices cutting the least area go.
MAX_VERTICES = 48

# Vertices within this (relative) distance of their neighbours' chord are collinear.
_COLLINEAR = 1e-12


def _neighbours(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return each vertex's previous and next vertex, shape ``(k, 2)`` each."""
    return np.concatenate((q[-1:], q[:-1])), np.concatenate((q[1:], q[:1]))


def _removable(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return each vertex's distance to its neighbours' chord and the triangle's area.

    ``q``: convex CCW polygon (k, 2). A corner lies right of the chord (distance and area
    > 0); a collinear or spiked vertex has distance <= 0.
    """
    prv, nxt = _neighbours(q)
    c = nxt - prv  # (k, 2)
    w = q - prv
    cross = c[:, 0] * w[:, 1] - c[:, 1] * w[:, 0]  # < 0 for a corner of a CCW polygon
    length = np.hypot(c[:, 0], c[:, 1])
    dist = -cross / np.maximum(length, 1e-300)
    return dist, -0.5 * cross


def _area(v: np.ndarray) -> float:
    """Signed area of the polygon ``v`` (k, 2), shoelace about its first vertex."""
    d = v - v[0]
    return 0.5 * float(np.dot(d[:-1, 0], d[1:, 1]) - np.dot(d[1:, 0], d[:-1, 1]))


def _independent(key: np.ndarray, candidate: np.ndarray, limit: int) -> np.ndarray:
    """Return candidates beating both neighbours on ``key`` (none adjacent), at most ``limit``."""
    k = len(key)
    rank = np.empty(k, dtype=np.int64)
    rank[np.argsort(key, kind="stable")] = np.arange(k)
    c_prv, c_nxt = np.roll(candidate, 1), np.roll(candidate, -1)
    r_prv, r_nxt = np.roll(rank, 1), np.roll(rank, -1)
    pick = candidate & (~c_prv | (rank < r_prv)) & (~c_nxt | (rank < r_nxt))
    idx = np.flatnonzero(pick)
    if len(idx) > limit:
        idx = idx[np.argsort(rank[idx])[:limit]]
    out = np.zeros(k, dtype=bool)
    out[idx] = True
    return out


def simplify_inward(
    vertices: npt.ArrayLike, tol: float = DEFAULT_TOLERANCE, max_vertices: int = MAX_VERTICES
) -> np.ndarray:
    """Return a convex polygon inside ``vertices`` with its least useful vertices removed.

    Removing vertex ``i`` of a convex polygon replaces its two edges by the chord of its
    neighbours: the result is a subset (inward only) and loses the triangle
    ``(i - 1, i, i + 1)``. Greedy: vertices whose triangle is at most ``tol`` times the
    polygon's area go, the smallest first (non-adjacent ones together), until none is
    left; then, while more than ``max_vertices`` remain, the smallest triangles go.
    Repeated and collinear vertices always go. The criterion is a ratio of areas, so it
    depends neither on units, nor on position, nor on how thin the section is; a
    tolerance ``tol`` is a distance of ``2 tol A / c`` from the chord ``c``.

    Args:
        vertices: convex CCW polygon, shape ``(m, 2)``.
        tol: relative area tolerance per removed vertex (0 drops only collinear ones).
        max_vertices: most vertices to keep (``>= 3``).

    Returns:
        The simplified polygon, CCW (``EMPTY`` when it has no interior).
    """
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    if len(v) < 3:
        return polygon.EMPTY.copy()
    whole = _area(v)
    if not whole > 0.0:
        return polygon.EMPTY.copy()
    q = (v - v.mean(axis=0)) / np.sqrt(whole)  # unit area
    keep = np.ones(len(v), dtype=bool)
    while keep.sum() > 3:
        idx = np.flatnonzero(keep)
        dist, tri = _removable(q[idx])
        candidate = (tri <= tol) | (dist <= _COLLINEAR)
        if np.any(candidate):
            drop = _independent(tri, candidate, len(idx) - 3)
        elif len(idx) > max_vertices:
            drop = _independent(tri, np.ones(len(idx), dtype=bool), len(idx) - max_vertices)
        else:
            break
        keep[idx[drop]] = False
    out = v[keep]
    return out if _area(out) > 0.0 else polygon.EMPTY.copy()


def _step_rows(
    n_x: np.ndarray,
    n_v: np.ndarray,
    h: np.ndarray,
    b: np.ndarray,
    path: PathConstraints,
    boxes: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Return ``{(x, u_free) : M (x, u_free) <= f}`` for one step under path constraints.

    The target rows are ``n_x x + n_v (b . u) <= h``; the path rows hold at ``(x, u)``;
    the box bounds the free setpoints, fixed and unused ones are substituted (as in
    :func:`.cross_sections.path_cross_sections`).
    """
    a_x, a_u = path.rows[:, :2], path.rows[:, 2:]  # (r, 2), (r, 2)
    used = (b != 0.0) | np.any(a_u != 0.0, axis=0)
    free = used & (boxes[:, 0] < boxes[:, 1])  # (2,)
    fixed_u = np.where(free, 0.0, boxes[:, 0])
    fixed_u[~used] = 0.0
    free_idx = np.flatnonzero(free)
    finite_hi, finite_lo = np.isfinite(path.hi), np.isfinite(path.lo)
    mx = np.concatenate([n_x, a_x[finite_hi], -a_x[finite_lo]])
    mu = np.concatenate([n_v[:, None] * b[None, :], a_u[finite_hi], -a_u[finite_lo]])
    f = np.concatenate([h, path.hi[finite_hi], -path.lo[finite_lo]]) - mu @ fixed_u
    nf = len(free_idx)
    box_rows = np.zeros((2 * nf, 2 + nf))
    box_rhs = np.zeros(2 * nf)
    for i, j in enumerate(free_idx):
        box_rows[2 * i, 2 + i], box_rhs[2 * i] = 1.0, boxes[j, 1]
        box_rows[2 * i + 1, 2 + i], box_rhs[2 * i + 1] = -1.0, -boxes[j, 0]
    m = np.vstack([np.hstack([mx, mu[:, free_idx]]), box_rows])
    return m, np.concatenate([f, box_rhs]), nf


def _project(
    m: np.ndarray, f: np.ndarray, nf: int, outer: np.ndarray, boxes: np.ndarray, free: np.ndarray
) -> np.ndarray:
    """Project one step's polytope onto ``x``: Fourier–Motzkin for one free setpoint."""
    if len(outer) < 3:
        return polygon.EMPTY.copy()
    if nf == 1:
        return _eliminate_scalar(m, f, outer)
    lo_x, hi_x = outer.min(axis=0), outer.max(axis=0)
    centre = np.concatenate([(lo_x + hi_x) / 2, boxes[free].mean(axis=1)])
    scale = np.concatenate([np.maximum((hi_x - lo_x) / 2, 1e-12), np.ptp(boxes[free], axis=1) / 2])
    return _project_polytope(m, f, scale, centre)


def stepwise_cross_sections(
    kp: float,
    kd: float,
    goal: npt.ArrayLike,
    v_limits: tuple[float, float],
    control_period: float,
    n_steps: int,
    *,
    tol: float = DEFAULT_TOLERANCE,
    max_vertices: int = MAX_VERTICES,
    path: PathConstraints | None = None,
    y_set_limits: tuple[float, float] | None = None,
    yd_set_limits: tuple[float, float] | None = None,
) -> CrossSections:
    """Return the viable sections ``S_k`` for ``d = k Δ``, ``k = 0..n_steps``.

    ``S_0 = G``, ``S_k = Φ(Δ)⁻¹ (S_{k−1} ⊕ (−γ(Δ) V))``; each ``S_{k−1}`` is simplified
    inward (:func:`simplify_inward`) before the next step, so every section is a subset
    of the exact one and the recursion stays sound. ``area_loss`` of the result is the
    largest share of a section's area one simplification removed.

    With path constraints (rows in ``(y, y', y_set, yd_set)``, held at every control step,
    the final state included): ``S_0 = {x ∈ G : ∃ u in the box, rows at (x, u)}`` and
    ``S_k = {x : ∃ u in the box, rows at (x, u), Φ(Δ) x + γ(Δ) (kp y_set + kd yd_set) ∈
    S_{k−1}}``, projected exactly at every step: Fourier–Motzkin when one setpoint is
    free (as :func:`.cross_sections._eliminate_scalar`), vertex enumeration otherwise.
    The compiler's sections are exact there; the runtime does not enforce path rows (its
    stepwise law keeps the next state in ``S_{k−1}`` only), so a plan with path
    constraints relies on the setpoint the dispatcher picks satisfying them.

    Args:
        kp: position gain [1/s^2].
        kd: velocity gain [1/s].
        goal: goal polygon ``G``, convex, CCW, shape ``(m, 2)`` [m, m/s].
        v_limits: ``(v_lo, v_hi)`` of ``v = kp y_set + kd yd_set`` [m/s^2], finite.
        control_period: ``Δ`` [s].
        n_steps: last step ``K``.
        tol: simplification tolerance, relative to each section's bounding box.
        max_vertices: most vertices a section keeps.
        path: path constraints, or None.
        y_set_limits: ``(lo, hi)`` of ``y_set`` [m]; needed with ``path``.
        yd_set_limits: ``(lo, hi)`` of ``yd_set`` [m/s]; needed with ``path``.

    Returns:
        The sections, canonically ordered (an empty polygon where no state works).

    Raises:
        ValueError: the goal is not a convex CCW polygon, the inputs are unbounded, a
            section overflows floating point, or path constraints come without limits.
    """
    g = _check_goal(goal)
    v_lo, v_hi = _check_v(v_limits)
    dt = float(control_period)
    phi1, gamma1 = transition(kp, kd, np.array([dt]))  # (1, 2, 2), (1, 2)
    phi, gamma = phi1[0], gamma1[0]
    inv = _inverse(phi1, np.array([dt]), kd)[0]  # (2, 2)
    p = (-gamma * v_lo)[None, :]  # (1, 2)
    s = (-gamma * (v_hi - v_lo))[None, :]
    has_path = path is not None and len(path.rows) > 0
    if has_path:
        if y_set_limits is None or yd_set_limits is None:
            raise ValueError("path constraints need y_set_limits and yd_set_limits")
        boxes = np.array([y_set_limits, yd_set_limits], dtype=float)  # (2, 2)
        if not np.all(np.isfinite(boxes)) or np.any(boxes[:, 0] > boxes[:, 1]):
            raise ValueError(f"setpoint limits must be finite with lo <= hi, got {boxes.tolist()}")
        b = np.array([kp, kd])
        used = (b != 0.0) | np.any(path.rows[:, 2:] != 0.0, axis=0)  # type: ignore[union-attr]
        free = np.flatnonzero(used & (boxes[:, 0] < boxes[:, 1]))
    polys: list[np.ndarray] = []
    loss = 0.0
    current = g
    if has_path:
        gn, gh = polygon.halfplanes(g)
        m, f, nf = _step_rows(gn, np.zeros(len(gn)), gh, b, path, boxes)  # type: ignore[arg-type]
        current = _project(m, f, nf, g, boxes, free)
    for k in range(n_steps + 1):
        if k > 0 and len(current) >= 3:
            pts, mask = sum_with_segments(current, p, s)
            nxt = pts[0][mask[0]] @ inv.T
            if not np.all(np.isfinite(nxt)):
                raise ValueError(
                    f"stepwise sections overflow from d = {k * dt:g} s (e^(A d) beyond "
                    "floating point); shorten the horizon"
                )
            if has_path:
                nx_, h_ = polygon.halfplanes(current)
                m, f, nf = _step_rows(nx_ @ phi, nx_ @ gamma, h_, b, path, boxes)  # type: ignore[arg-type]
                nxt = _project(m, f, nf, polygon.simplify(nxt), boxes, free)
            current = nxt
        exact = current
        current = simplify_inward(current, tol, max_vertices)
        if len(exact) >= 3 and len(current) < len(exact):
            before = _area(exact)
            if before > 0.0:
                loss = max(loss, 1.0 - _area(current) / before)
        polys.append(current)
    sections = sections_from_polygons(np.arange(n_steps + 1) * dt, polys)
    return CrossSections(
        durations=sections.durations,
        vertices=sections.vertices,
        offsets=sections.offsets,
        normals=sections.normals,
        h=sections.h,
        area_loss=float(max(loss, 0.0)),
    )
