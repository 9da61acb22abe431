"""Setpoints in closed form: the scalar input ``v`` that keeps a predicted state in a polygon.

Both setpoints act on a SISO system only through ``v = kp·y_set + kd·yd_set``, and a state
predicted ``d`` ahead is affine in it: ``x(d) = p + g v`` with ``p = Φ(d) x``,
``g = γ(d)``. So every question the dispatcher asks of its setpoints is one-dimensional:

- **Admissible inputs** (:func:`chekhov_run.core.siso.feasible_inputs`):
  ``{v ∈ [v_lo, v_hi] : N (p + g v) ≤ h}`` is an interval — the rows with ``N_i·g > 0``
  bound ``v`` from above, those with ``N_i·g < 0`` from below.
- **The deepest input** (:func:`deepest_input`): ``argmax_v min_i (h_i − N_i (p + g v))``,
  a concave piecewise-linear maximum, attained at an end of ``V`` or where a decreasing row
  meets an increasing one.
- **The paper's constant setpoint** (:func:`paper_input`, Fig. 9): the prediction over the
  whole remaining time closest to the goal's centre ``c`` subject to staying in the goal,
  ``v* = clip(g·(c − p) / g·g, interval)`` — the setpoint QP of :mod:`chekhov_run.core.setpoint`
  solved exactly, without a solver.
- **The setpoints** (:func:`split_input`): the ``(y_set, yd_set)`` in their box with
  ``kp·y_set + kd·yd_set = v`` nearest the box's middle (the QP's regulariser's choice).

Microseconds, numpy only: the ideal-plant path needs no QP solver.
"""

from __future__ import annotations

import math

import numpy as np

from chekhov_run.core.siso import feasible_inputs

__all__ = [
    "SectionRows",
    "StepRows",
    "deepest_input",
    "deepest_on_interval",
    "paper_input",
    "split_input",
]

_FLAT = 1e-14  # |N_i·g| below this (relative to |g|) does not move row i with v


def _rows(
    normals: np.ndarray, offsets: np.ndarray, p: np.ndarray, g: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(a, c)`` with row ``i`` of the polygon at ``p + g v`` reading ``a_i v ≤ c_i``."""
    a = normals @ g  # (m,)
    with np.errstate(invalid="ignore"):  # padding rows 0·x ≤ inf
        c = offsets - normals @ p  # (m,)
    flat = np.abs(a) <= _FLAT * (1.0 + math.hypot(float(g[0]), float(g[1])))
    a = np.where(flat, 0.0, a)
    return a, c


def deepest_input(
    normals: np.ndarray,
    offsets: np.ndarray,
    p: np.ndarray,
    g: np.ndarray,
    v_limits: tuple[float, float],
) -> tuple[float, float]:
    """Return the ``v ∈ [v_lo, v_hi]`` whose prediction lies deepest in the polygon, and its depth.

    ``f(v) = min_i (c_i − a_i v)`` with ``a = N g``, ``c = h − N p`` is concave and
    piecewise linear (:func:`_deepest`).

    Args:
        normals: (m, 2) unit outward normals N.
        offsets: (m,) offsets h.
        p: (2,) the prediction with ``v = 0``.
        g: (2,) its derivative in ``v``.
        v_limits: ``(v_lo, v_hi)``.

    Returns:
        ``(v, depth)``: the depth is the prediction's margin in the polygon (negative: no
        input reaches it; then ``v`` is the least bad).
    """
    a, c = _rows(normals, offsets, p, g)
    c = np.clip(c, -1e300, 1e300)  # padding (+inf) and empty (−inf) rows stay finite
    return _deepest(a, c, float(v_limits[0]), float(v_limits[1]))


Pairs = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _pairs_of(a: np.ndarray) -> Pairs | None:
    """Return ``(falling rows, rising rows, their a as a column, 1 / (a_p − a_n))``.

    None when the rows do not include both a falling (``a > 0``) and a rising one.
    """
    up, down = np.flatnonzero(a > 0.0), np.flatnonzero(a < 0.0)
    if not (len(up) and len(down)):
        return None
    a_up = a[up][:, None]
    return up, down, a_up, 1.0 / (a_up - a[down][None, :])


def _deepest(
    a: np.ndarray, c: np.ndarray, lo: float, hi: float, pairs: Pairs | None = None
) -> tuple[float, float]:
    """Maximise ``f(v) = min_i (c_i − a_i v)`` over ``[lo, hi]``: ``(v*, f(v*))``, exactly.

    The rows with ``a_p > 0`` fall with ``v``, those with ``a_n < 0`` rise. For one such
    pair the best is their crossing, ``v_pn = (c_p − c_n) / (a_p − a_n)``, of value
    ``g_pn = c_p − a_p v_pn``; any ``f`` lies under every pair, and the optimum is set by
    one pair (LP duality in two variables), so ``max f = min_pn g_pn`` at that pair's
    crossing, lowered by the flat rows (``a = 0``). Outside ``[lo, hi]`` the optimum of
    the concave ``f`` is the nearer end. ``O(|P|·|N|)`` numbers, a few array operations;
    ``pairs`` (:func:`_pairs_of` of ``a``) may be prepared once for a fixed ``a``.
    """
    if pairs is None:
        pairs = _pairs_of(a)
    if pairs is not None:
        up, down, a_up, inv = pairs
        cu = c[up][:, None]
        v_pn = (cu - c[down][None, :]) * inv  # (P, N) crossings
        v = float(v_pn.flat[int(np.argmin(cu - a_up * v_pn))])
    elif np.any(a > 0.0):
        v = lo  # f only falls with v
    elif np.any(a < 0.0):
        v = hi  # f only rises
    else:
        v = 0.5 * (lo + hi)
    v = min(max(v, lo), hi)
    depth = float((c - a * v).min())
    return v, -math.inf if depth <= -1e299 else depth  # an empty section's −1e300 row


def deepest_on_interval(a: np.ndarray, c: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """Maximise ``f(v) = min_i (c_i − a_i v)`` over ``v ∈ [lo, hi]`` exactly: ``(v*, f(v*))``.

    The concave piecewise-linear maximum of :func:`deepest_input`, on rows given directly
    (``c`` finite or ``±inf``: padding and empty rows, clipped as there).
    """
    c = np.clip(c, -1e300, 1e300)
    return _deepest(np.asarray(a, dtype=np.float64), c, float(lo), float(hi))


def paper_input(
    normals: np.ndarray,
    offsets: np.ndarray,
    centre: np.ndarray,
    phi: np.ndarray,
    gamma: np.ndarray,
    x: np.ndarray,
    v_limits: tuple[float, float],
    centre_v: float,
    aims: tuple[float, ...] = (),
    tol: float = 1e-9,
) -> float | None:
    """Return the paper's constant input (Fig. 9), or None when none keeps the goal.

    ``min_v ‖p + g v − centre‖²`` (``p = Φ(d) x``, ``g = γ(d)``) subject to
    ``N (p + g v) ≤ h − aim`` and ``v ∈ V``: the unconstrained optimum
    ``g·(centre − p) / g·g`` clipped to the admissible interval
    (:func:`chekhov_run.core.siso.feasible_inputs`). Tries each of ``aims`` inside the goal in
    turn, then accepts the goal itself up to ``tol``.

    Args:
        normals: (m, 2) the goal's unit outward normals.
        offsets: (m,) its offsets.
        centre: (2,) the point the prediction is pulled toward.
        phi: (2, 2) ``Φ(d)`` for the remaining time ``d``.
        gamma: (2,) ``γ(d)``.
        x: (2,) the state now.
        v_limits: ``(v_lo, v_hi)``.
        centre_v: the input used when ``g = 0`` (no remaining time): ``v`` of the box's
            middle, as the QP's regulariser picks.
        aims: how far inside the goal to keep the prediction, in the order tried [m].
        tol: slack accepted on the goal's boundary.

    Returns:
        ``v``, or None.
    """
    p = phi @ x
    gg = float(gamma @ gamma)
    wanted = float(gamma @ (centre - p)) / gg if gg > 0.0 else centre_v
    for shrink in (*aims, -tol):
        lo, hi = feasible_inputs(phi, gamma, x, normals, offsets - shrink, v_limits)
        if lo <= hi:
            return min(max(wanted, lo), hi)
    return None


def split_input(
    v: float,
    kp: float,
    kd: float,
    y_set_limits: tuple[float, float],
    yd_set_limits: tuple[float, float],
) -> tuple[float, float]:
    """Return the setpoints ``(y_set, yd_set)`` of input ``v`` nearest their box's middle.

    They satisfy ``kp·y_set + kd·yd_set = v`` inside the box.

    A setpoint whose limits are equal or whose gain is zero is fixed (its lower limit, or
    0 clipped into the box for a zero gain); with two free setpoints, the point of the
    line ``bᵀu = v`` inside the box nearest the middle.

    Args:
        v: the input, inside ``[v_lo, v_hi]`` of the box.
        kp: stiffness gain [1/s²].
        kd: damping gain [1/s].
        y_set_limits: (lo, hi) of ``y_set``.
        yd_set_limits: (lo, hi) of ``yd_set``.

    Returns:
        The setpoints.
    """
    b = (float(kp), float(kd))
    lo = (float(y_set_limits[0]), float(yd_set_limits[0]))
    hi = (float(y_set_limits[1]), float(yd_set_limits[1]))
    u = [lo[i] if b[i] != 0.0 else min(max(0.0, lo[i]), hi[i]) for i in (0, 1)]
    free = [i for i in (0, 1) if hi[i] > lo[i] and b[i] != 0.0]
    if len(free) == 1:
        i, j = free[0], 1 - free[0]
        u[i] = min(max((v - b[j] * u[j]) / b[i], lo[i]), hi[i])
    elif len(free) == 2:
        mid = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])]
        bb = b[0] * b[0] + b[1] * b[1]
        shift = (v - b[0] * mid[0] - b[1] * mid[1]) / bb
        base = [mid[0] + b[0] * shift, mid[1] + b[1] * shift]  # nearest point of the line
        t = (-b[1], b[0])  # along the line
        s_lo, s_hi = -math.inf, math.inf
        for k in (0, 1):
            if t[k] != 0.0:
                a1, a2 = (lo[k] - base[k]) / t[k], (hi[k] - base[k]) / t[k]
                s_lo, s_hi = max(s_lo, min(a1, a2)), min(s_hi, max(a1, a2))
        s = min(max(0.0, s_lo), s_hi) if s_lo <= s_hi else 0.5 * (s_lo + s_hi)
        u = [min(max(base[k] + s * t[k], lo[k]), hi[k]) for k in (0, 1)]
    return u[0], u[1]


class StepRows:
    """Every section ``S_k`` as rows on the current state and input, for the per-tick law.

    The next state ``Φ(Δ) x + γ(Δ) v`` lies in ``S_k = {z : N z ≤ h}`` iff
    ``(N Φ(Δ)) x + (N γ(Δ)) v ≤ h``: with ``M = N Φ(Δ)`` and ``a = N γ(Δ)`` fixed per
    section, a tick costs one 2-column product (:meth:`at`); a margin then costs one
    reduction, the deepest input a few.

    Args:
        normals: (T, K + 1, r, 2) unit outward normals of every section (padding rows 0).
        offsets: (T, K + 1, r) offsets (padding ``+inf``; an empty section ``−inf``).
        phi: (2, 2) ``Φ(Δ)``.
        gamma: (2,) ``γ(Δ)``.
    """

    def __init__(
        self, normals: np.ndarray, offsets: np.ndarray, phi: np.ndarray, gamma: np.ndarray
    ) -> None:
        self.m = normals @ phi  # (T, K + 1, r, 2)
        a = normals @ gamma  # (T, K + 1, r)
        self.a = np.where(np.abs(a) <= _FLAT * (1.0 + float(np.hypot(*gamma))), 0.0, a)
        # ±1e300 instead of ±inf, so that 0 · c stays 0 in the reductions.
        self.h = np.clip(offsets, -1e300, 1e300)  # (T, K + 1, r)
        # Per visited section, its pair structure for the deepest input (_pairs_of).
        self._pairs: dict[tuple[int, int], Pairs | None] = {}

    def translated(self, offsets: np.ndarray) -> StepRows:
        """Return the rows of the sections moved along the position axis, with ``offsets``.

        ``M = N Φ`` and ``a = N γ`` depend on the normals only, which a move keeps: they
        (and the prepared pair structures) are shared; only ``h`` changes.
        """
        moved = object.__new__(StepRows)
        moved.m, moved.a, moved._pairs = self.m, self.a, self._pairs
        moved.h = np.clip(offsets, -1e300, 1e300)
        return moved

    def pairs(self, tube: int, step: int) -> Pairs | None:
        """Return a section's pair structure for the deepest input, prepared once and kept."""
        key = (tube, step)
        if key not in self._pairs:
            self._pairs[key] = _pairs_of(self.a[tube, step])
        return self._pairs[key]

    def at(self, tube: int, step: int, x: np.ndarray) -> SectionRows:
        """Return the rows ``a v ≤ c`` of ``S_step`` for the next state from ``x``."""
        return SectionRows(self, tube, step, self.h[tube, step] - self.m[tube, step] @ x)


class SectionRows:
    """One section's rows ``a v ≤ c`` for the next state from one state (``c = h − M x``).

    Computed once per tick and activity; a margin then costs one reduction.
    """

    __slots__ = ("c", "rows", "step", "tube")

    def __init__(self, rows: StepRows, tube: int, step: int, c: np.ndarray) -> None:
        self.rows, self.tube, self.step, self.c = rows, tube, step, c

    def margin(self, v: float) -> float:
        """Return the next state's margin in the section with input ``v``."""
        return float((self.c - self.rows.a[self.tube, self.step] * v).min())

    def deepest(self, v_limits: tuple[float, float]) -> tuple[float, float]:
        """Return the input whose next state lies deepest in the section, and that depth."""
        a = self.rows.a[self.tube, self.step]
        pairs = self.rows.pairs(self.tube, self.step)
        return _deepest(a, self.c, float(v_limits[0]), float(v_limits[1]), pairs)
