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

import dataclasses
from collections.abc import Sequence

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
    _ragged,
    box_rows_of,
    sections_from_polygons,
    setpoint_split,
    sum_with_segments,
)
from chekhov_run.core.siso import transition

__all__ = [
    "DEFAULT_TOLERANCE",
    "MAX_VERTICES",
    "simplify_inward",
    "stepwise_batch",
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
    free_idx, fixed_u = setpoint_split(b, a_u, boxes)
    finite_hi, finite_lo = np.isfinite(path.hi), np.isfinite(path.lo)
    mx = np.concatenate([n_x, a_x[finite_hi], -a_x[finite_lo]])
    mu = np.concatenate([n_v[:, None] * b[None, :], a_u[finite_hi], -a_u[finite_lo]])
    f = np.concatenate([h, path.hi[finite_hi], -path.lo[finite_lo]]) - mu @ fixed_u
    nf = len(free_idx)
    box_rows, box_rhs = box_rows_of(boxes, free_idx)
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


def _pad(points: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Compact the kept rows of ``points`` (n, k, 2), padding each with its last vertex."""
    counts = keep.sum(axis=1)  # (n,)
    width = max(int(counts.max()), 1)
    order = np.argsort(~keep, axis=1, kind="stable")  # kept slots first, in order
    j = np.minimum(np.arange(width)[None, :], np.maximum(counts, 1)[:, None] - 1)
    rows = np.arange(len(keep))[:, None]
    return points[rows, order[rows, j]], counts


def _areas(v: np.ndarray) -> np.ndarray:
    """Signed areas of padded polygons (n, k, 2): repeated vertices add nothing."""
    d = v - v[:, :1]
    x, y = d[..., 0], d[..., 1]
    return 0.5 * np.sum(x[:, :-1] * y[:, 1:] - x[:, 1:] * y[:, :-1], axis=1)


def _simplify_batch(
    v: np.ndarray, counts: np.ndarray, tol: float, max_vertices: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One round of :func:`simplify_inward` on padded polygons, then the hard cap.

    Every step adds at most two vertices, and the removable ones left by this round stay
    removable, so one round per step keeps the polygons small; the cap is enforced in full.

    Returns:
        ``(vertices, counts, area_before, area_after)``.
    """
    rows = np.arange(len(counts))[:, None]
    before = after = _areas(v)  # (n,)
    cap_only = False
    while True:
        k = v.shape[1]
        j = np.arange(k)[None, :]
        valid = j < counts[:, None]
        prv = np.where(j == 0, counts[:, None] - 1, j - 1)
        nxt = np.where(j + 1 >= counts[:, None], 0, j + 1)
        ok = after > 0.0
        q = (v - v[:, :1]) / np.sqrt(np.where(ok, after, 1.0))[:, None, None]  # unit area
        qp = q[rows, prv]
        c, w = q[rows, nxt] - qp, q - qp
        cross = c[..., 0] * w[..., 1] - c[..., 1] * w[..., 0]  # < 0 at a corner
        tri = -0.5 * cross
        over = ok & (counts > max_vertices)
        if cap_only:
            candidate = valid & over[:, None]
            room = np.where(over, counts - max_vertices, 0)
        else:
            dist = -cross / np.maximum(np.hypot(c[..., 0], c[..., 1]), 1e-300)
            small = (tri <= tol) | (dist <= _COLLINEAR)
            candidate = valid & small & (ok & (counts > 3))[:, None]
            stuck = over & ~np.any(candidate, axis=1)
            candidate |= valid & stuck[:, None]
            room = np.where(stuck, counts - max_vertices, counts - 3)
        if not np.any(candidate):
            return v, counts, before, after
        key = np.where(candidate, tri, np.inf)
        rank = np.argsort(np.argsort(key, axis=1, kind="stable"), axis=1)
        pick = (
            candidate
            & (~candidate[rows, prv] | (rank < rank[rows, prv]))
            & (~candidate[rows, nxt] | (rank < rank[rows, nxt]))
        )
        if np.any(pick.sum(axis=1) > room):  # at most ``room``, the smallest triangles first
            position = np.argsort(np.argsort(np.where(pick, rank, k), axis=1), axis=1)
            pick &= position < room[:, None]
        v, counts = _pad(v, valid & ~pick)
        after = _areas(v)
        cap_only = True
        if not np.any((after > 0.0) & (counts > max_vertices)):
            return v, counts, before, after


def _hform(points: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return the H-form of padded CCW polygons (n, k, 2): rows padded by the first row."""
    n, k = counts.shape[0], points.shape[1]
    j = np.arange(k)[None, :]
    nxt = np.where(j + 1 >= counts[:, None], 0, j + 1)
    e = points[np.arange(n)[:, None], nxt] - points
    length = np.hypot(e[..., 0], e[..., 1])
    good = (j < counts[:, None]) & (length > 0.0)
    normals = np.stack([e[..., 1], -e[..., 0]], axis=2) / np.where(good, length, 1.0)[..., None]
    h = np.einsum("nkj,nkj->nk", normals, points)
    first = np.argmax(good, axis=1)  # (n,) the first real row
    fill = ~good
    normals = np.where(fill[..., None], normals[np.arange(n), first][:, None, :], normals)
    h = np.where(fill, h[np.arange(n), first][:, None], h)
    empty = counts < 3
    normals[empty], h[empty] = 0.0, -1.0
    return normals, h


def stepwise_batch(
    kp: float,
    kd: float,
    goals: Sequence[npt.ArrayLike],
    v_limits: tuple[float, float],
    control_period: float,
    n_steps: int,
    *,
    tol: float = DEFAULT_TOLERANCE,
    max_vertices: int = MAX_VERTICES,
) -> list[CrossSections]:
    """Return the viable sections of several goals of one system, computed together.

    The goals share ``Φ(Δ)``, ``γ(Δ)`` and ``V``, so every step of the recursion is one
    vectorised operation over all of them (polygons padded by repeating a vertex). Each
    step: the Minkowski sum (:func:`.cross_sections.sum_with_segments`), the map
    ``Φ(Δ)⁻¹``, one round of inward simplification and the vertex cap. Without path
    constraints; see :func:`stepwise_cross_sections`.

    Args:
        kp: position gain [1/s^2].
        kd: velocity gain [1/s].
        goals: goal polygons, convex, CCW, shape ``(m_i, 2)`` each [m, m/s].
        v_limits: ``(v_lo, v_hi)`` [m/s^2], finite.
        control_period: ``Δ`` [s].
        n_steps: last step ``K``.
        tol: simplification tolerance (share of the area one removed vertex may cut).
        max_vertices: most vertices a section keeps.

    Returns:
        One ``CrossSections`` per goal, for ``d = k Δ``, ``k = 0..K``.

    Raises:
        ValueError: a goal is not convex CCW, the inputs are unbounded, or a section
            overflows floating point.
    """
    checked = [_check_goal(g) for g in goals]
    if not checked:
        return []
    v_lo, v_hi = _check_v(v_limits)
    dt = float(control_period)
    phi1, gamma1 = transition(kp, kd, np.array([dt]))
    inv = _inverse(phi1, np.array([dt]), kd)[0]  # (2, 2)
    n = len(checked)
    p = np.broadcast_to(-gamma1[0] * v_lo, (n, 2))
    s = np.broadcast_to(-gamma1[0] * (v_hi - v_lo), (n, 2))
    width = max(len(g) for g in checked)
    keep0 = np.arange(width)[None, :] < np.array([len(g) for g in checked])[:, None]
    raw = np.zeros((n, width, 2))
    for i, g in enumerate(checked):
        raw[i, : len(g)] = g
    v, counts = _pad(raw, keep0)
    v, counts, _, _ = _simplify_batch(v, counts, 0.0, max(max_vertices, width))
    steps: list[tuple[np.ndarray, np.ndarray]] = [(v, counts)]
    loss = np.zeros(n)
    for k in range(1, n_steps + 1):
        pts, mask = sum_with_segments(v, p, s)
        pts = pts @ inv.T
        if not np.all(np.isfinite(pts[mask])):
            raise ValueError(
                f"stepwise sections overflow from d = {k * dt:g} s (e^(A d) beyond "
                "floating point); shorten the horizon"
            )
        v, counts = _pad(pts, mask)
        v, counts, before, after = _simplify_batch(v, counts, tol, max_vertices)
        shrunk = np.where(before > 0.0, 1.0 - after / np.where(before > 0.0, before, 1.0), 0.0)
        loss = np.maximum(loss, shrunk)
        steps.append((v, counts))
    # Pack: every (goal, step) polygon canonically ordered, then the H-form.
    big = max(int(c.max()) for _, c in steps)
    allv = np.zeros((n, n_steps + 1, big, 2))
    allc = np.zeros((n, n_steps + 1), dtype=np.int64)
    for k, (vk, ck) in enumerate(steps):
        allv[:, k, : vk.shape[1]] = vk
        allc[:, k] = ck
    flat_v = allv.reshape(n * (n_steps + 1), big, 2)
    flat_c = allc.reshape(-1)
    mask_all = np.arange(big)[None, :] < flat_c[:, None]
    vertices, offsets = _ragged(flat_v, mask_all)
    ordered, _ = _pad(
        np.zeros_like(flat_v) if len(vertices) == 0 else _unpack(vertices, offsets, big),
        mask_all,
    )
    normals, h = _hform(ordered, flat_c)
    normals = normals.reshape(n, n_steps + 1, big, 2)
    h = h.reshape(n, n_steps + 1, big)
    d = np.arange(n_steps + 1) * dt
    out = []
    per = n_steps + 1
    for i in range(n):
        o = offsets[i * per : (i + 1) * per + 1]
        out.append(
            CrossSections(
                durations=d.copy(),
                vertices=vertices[o[0] : o[-1]].copy(),
                offsets=o - o[0],
                normals=normals[i],
                h=h[i],
                area_loss=float(max(loss[i], 0.0)),
            )
        )
    return out


def _unpack(vertices: np.ndarray, offsets: np.ndarray, width: int) -> np.ndarray:
    """Return ragged polygons as a padded array (n, width, 2) (zeros beyond each count)."""
    counts = np.diff(offsets)
    out = np.zeros((len(counts), width, 2))
    rows = np.repeat(np.arange(len(counts)), counts)
    cols = np.arange(len(vertices)) - np.repeat(offsets[:-1], counts)
    out[rows, cols] = vertices
    return out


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
    has_path = path is not None and len(path.rows) > 0
    if not has_path:
        return stepwise_batch(
            kp, kd, [goal], v_limits, control_period, n_steps, tol=tol, max_vertices=max_vertices
        )[0]
    g = _check_goal(goal)
    v_lo, v_hi = _check_v(v_limits)
    dt = float(control_period)
    phi1, gamma1 = transition(kp, kd, np.array([dt]))  # (1, 2, 2), (1, 2)
    phi, gamma = phi1[0], gamma1[0]
    inv = _inverse(phi1, np.array([dt]), kd)[0]  # (2, 2)
    p = (-gamma * v_lo)[None, :]  # (1, 2)
    s = (-gamma * (v_hi - v_lo))[None, :]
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
    return dataclasses.replace(sections, area_loss=float(max(loss, 0.0)))
