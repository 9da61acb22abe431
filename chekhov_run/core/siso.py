"""Closed-form transition of the SISO system y'' = kp (y_set - y) + kd (yd_set - y')."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

__all__ = [
    "feasible_inputs",
    "input_interval",
    "predict",
    "transition",
]

# Taylor series are used inside the "small" region |mu t| <= 1, |delta^2 t^2| <= 1, where
# every scaled eigenvalue a = (mu + delta) t, b = (mu - delta) t has modulus <= 2. There the
# closed forms cancel (e.g. 1 - cosh) and the series converge fast: at most ~26 terms of
# h_n(a, b) / (n + 2)!, fewer for small arguments (the count adapts to the largest one).
_INV_FACT = [1.0 / math.factorial(k) for k in range(64)]


def _n_terms(rho: float, power: int, shift: int) -> int:
    """Return the first ``N`` with ``(N + 1) rho^(power N) / (power N + shift)! < 1e-18``."""
    n = 0
    while power * n + shift < len(_INV_FACT) - 1:
        if (n + 1) * rho ** (power * n) * _INV_FACT[power * n + shift] < 1e-18:
            break
        n += 1
    return n


def _cs_series(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return C(q) = sum q^n/(2n)!, S(q) = sum q^n/(2n+1)! (Horner, |q| <= 1)."""
    c = np.zeros_like(q)
    s = np.zeros_like(q)
    if not q.size:
        return c, s
    # C >= cos 1 and S >= sin 1 on |q| <= 1: an absolute tail below 1e-18 is relative.
    top = _n_terms(math.sqrt(float(np.max(np.abs(q)))), 2, 0)
    for n in range(top, -1, -1):
        c = c * q + _INV_FACT[2 * n]
        s = s * q + _INV_FACT[2 * n + 1]
    return c, s


def _cs_closed(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return C(q), S(q) from cosh/sinh (q > 0) or cos/sin (q < 0), for |q| > 1."""
    r = np.sqrt(np.abs(q))
    with np.errstate(over="ignore", invalid="ignore"):
        c = np.where(q > 0.0, np.cosh(r), np.cos(r))
        s = np.where(q > 0.0, np.sinh(r), np.sin(r)) / r
    return c, s


def _phi1(z: np.ndarray) -> np.ndarray:
    """Return phi_1(z) = (e^z - 1) / z, entire, with phi_1(0) = 1 (real z)."""
    z_safe = np.where(z == 0.0, 1.0, z)
    return np.where(z == 0.0, 1.0, np.expm1(z) / z_safe)


def transition(kp: float, kd: float, durations: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Return the transition matrix and input vector of the SISO system over each duration.

    The system ``y'' = kp (y_set - y) + kd (yd_set - y')`` with state ``x = (y, y')`` and
    the scalar input ``v = kp y_set + kd yd_set`` held constant reads ``x' = A x + e2 v``,
    ``A = [[0, 1], [-kp, -kd]]``, so ``x(d) = Phi(d) x0 + gamma(d) v`` with
    ``Phi(d) = e^{A d}`` and ``gamma(d) = int_0^d e^{A s} e2 ds``.

    Closed form (Bernstein & So 1993): with ``mu = -kd/2``, ``delta^2 = kd^2/4 - kp``,
    ``q = delta^2 d^2``, ``e^{A d} = e^{mu d} [C(q) I + d S(q) (A - mu I)]``, where
    ``C(q) = cosh sqrt(q)`` and ``S(q) = sinh(sqrt q)/sqrt q`` continue through ``q = 0``
    to ``cos``/``sin`` (underdamped), ``C = S = 1`` at critical damping. Then
    ``gamma_2 = Phi_12`` and ``gamma_1 = d^2 exp[0, a, b]``, the second divided
    difference of ``exp`` at ``0`` and the scaled eigenvalues ``a, b = (mu +- delta) d``:
    an entire function of ``(mu d, q)``, evaluated by series where ``a, b`` are small,
    by ``(1 - Phi_22 - kd Phi_12) / kp`` where ``kp d^2`` dominates, and by
    ``(phi1(a) - phi1(b)) / (a - b)`` where the eigenvalues are well separated (this
    covers ``kp = 0``). Every regime (overdamped, underdamped, critical, unstable
    ``kp < 0``, singular ``kp = 0``) uses the same code path, without cancellation.

    Args:
        kp: position gain [1/s^2] (any sign; the LIPM has ``kp = -g/z``).
        kd: velocity gain [1/s] (any sign).
        durations: durations ``d`` [s], shape ``(n,)`` or scalar.

    Returns:
        ``(phi, gamma)``: ``phi`` of shape ``(n, 2, 2)`` [1, s; 1/s, 1] and ``gamma`` of
        shape ``(n, 2)`` [s^2, s]; a scalar duration gives ``n = 1``.
    """
    t = np.atleast_1d(np.asarray(durations, dtype=float)).ravel()  # (n,) [s]
    kp = float(kp)
    kd = float(kd)
    mu = -0.5 * kd  # [1/s]
    delta2 = 0.25 * kd * kd - kp  # [1/s^2]
    m = mu * t  # (n,) scaled mean eigenvalue
    q = delta2 * t * t  # (n,) scaled squared half-difference
    p = kp * t * t  # (n,) = a b = m^2 - q

    small = (np.abs(m) <= 1.0) & (np.abs(q) <= 1.0)  # series region
    # Well separated real eigenvalues (|delta| > |mu|/2): eigenvector form, where
    # e^m (C +- m S) would subtract cosh from sinh of large arguments.
    separated = ~small & (q > 0.25 * m * m)
    rest = ~small & ~separated

    c = np.empty_like(t)
    s = np.empty_like(t)
    near = np.abs(q) <= 1.0  # includes exact critical damping, q = 0
    c[near], s[near] = _cs_series(q[near])
    c[~near], s[~near] = _cs_closed(q[~near])
    with np.errstate(over="ignore", invalid="ignore"):
        em = np.exp(m)  # (n,)
        phi12 = em * t * s  # [s]
        phi11 = em * (c - m * s)
        phi22 = em * (c + m * s)
        phi21 = -kp * phi12  # [1/s]

        g = np.empty_like(t)  # exp[0, a, b]
        # Series: exp[0, a, b] = sum_n h_n(a, b) / (n + 2)!, h_n the complete homogeneous
        # symmetric polynomials, h_n = (a + b) h_{n-1} - a b h_{n-2}: real even when a, b
        # are complex conjugates (underdamped).
        ms, ps = 2.0 * m[small], p[small]
        h_prev = np.zeros_like(ms)
        h_cur = np.ones_like(ms)
        acc = h_cur * _INV_FACT[2]
        # |h_n| <= (n + 1) rho^n with rho = max(|a|, |b|) <= 2, and exp[0, a, b] >= e^-2 / 2
        # here, so stopping when the bound on the next term is below 1e-18 is exact to ulps.
        rho = float(np.max(np.abs(m[small]) + np.sqrt(np.abs(q[small])))) if ms.size else 0.0
        for n in range(1, _n_terms(rho, 1, 2) + 1):
            h_prev, h_cur = h_cur, ms * h_cur - ps * h_prev
            acc = acc + h_cur * _INV_FACT[n + 2]
        g[small] = acc

        if np.any(separated):
            delta = math.sqrt(max(delta2, 0.0))
            a = (mu + delta) * t[separated]
            b = (mu - delta) * t[separated]
            g[separated] = (_phi1(a) - _phi1(b)) / (a - b)
            # Eigenvector form of e^{At}: no cancellation between exponentials of
            # different magnitudes (e.g. kp -> 0 with large kd t).
            ea, eb = np.exp(a), np.exp(b)
            phi11[separated] = (a * eb - b * ea) / (a - b)
            phi22[separated] = (a * ea - b * eb) / (a - b)

        # kp d^2 = m^2 - q >= 3/4 here, and 1 - e^m (C - m S) does not cancel.
        g[rest] = (1.0 - phi11[rest]) / p[rest]

        gamma1 = t * t * g  # [s^2]
    phi = np.stack([np.stack([phi11, phi12], -1), np.stack([phi21, phi22], -1)], -2)
    gamma = np.stack([gamma1, phi12], -1)  # gamma_2 = Phi_12 since gamma' = Phi e2
    return phi, gamma


def input_interval(
    kp: float,
    kd: float,
    y_set_limits: tuple[float, float],
    yd_set_limits: tuple[float, float],
) -> tuple[float, float]:
    """Return the range ``[v_lo, v_hi]`` of ``v = kp y_set + kd yd_set`` over the box.

    Interval arithmetic: ``kp [a, b] = [kp a, kp b]`` if ``kp >= 0`` else ``[kp b, kp a]``;
    a zero gain contributes ``0`` whatever its (possibly infinite) limits.

    Args:
        kp: position gain [1/s^2].
        kd: velocity gain [1/s].
        y_set_limits: ``(lo, hi)`` of the position setpoint [m].
        yd_set_limits: ``(lo, hi)`` of the velocity setpoint [m/s].

    Returns:
        ``(v_lo, v_hi)`` [m/s^2]; infinite when a nonzero gain meets an infinite limit.

    Raises:
        ValueError: if a limit has ``lo > hi`` or is NaN.
    """
    lo = hi = 0.0
    for gain, (a, b), name in (
        (kp, y_set_limits, "y_set"),
        (kd, yd_set_limits, "yd_set"),
    ):
        a, b = float(a), float(b)
        if not a <= b:
            raise ValueError(f"{name} limits must satisfy lo <= hi, got [{a}, {b}]")
        if gain == 0.0:
            continue
        ends = (gain * a, gain * b) if gain > 0.0 else (gain * b, gain * a)
        lo += ends[0]
        hi += ends[1]
    return lo, hi


def predict(
    kp: float,
    kd: float,
    x0: npt.ArrayLike,
    v: npt.ArrayLike,
    durations: npt.ArrayLike,
) -> np.ndarray:
    """Return the states ``x(d) = Phi(d) x0 + gamma(d) v`` with the input held constant.

    Args:
        kp: position gain [1/s^2].
        kd: velocity gain [1/s].
        x0: initial state ``(y, y')`` [m, m/s], shape ``(2,)`` or ``(n, 2)``.
        v: input ``kp y_set + kd yd_set`` [m/s^2], scalar or shape ``(n,)``.
        durations: durations [s], scalar or shape ``(n,)``.

    Returns:
        The predicted states, shape ``(n, 2)`` [m, m/s].
    """
    phi, gamma = transition(kp, kd, durations)  # (n, 2, 2), (n, 2)
    n = phi.shape[0]
    x = np.broadcast_to(np.asarray(x0, dtype=float), (n, 2))  # (n, 2)
    vv = np.broadcast_to(np.asarray(v, dtype=float).ravel(), (n,))  # (n,)
    return np.einsum("nij,nj->ni", phi, x) + gamma * vv[:, None]


def feasible_inputs(
    phi: npt.ArrayLike,
    gamma: npt.ArrayLike,
    x0: npt.ArrayLike,
    goal_normals: npt.ArrayLike,
    goal_offsets: npt.ArrayLike,
    v_limits: tuple[float, float],
) -> tuple[float, float]:
    """Return the interval of inputs ``v`` that bring ``x0`` into the goal after one duration.

    ``{v in [v_lo, v_hi] : N (Phi x0 + gamma v) <= h}``: each goal row
    ``n . gamma v <= h - n . Phi x0`` bounds ``v`` from one side.

    Args:
        phi: transition matrix ``Phi(d)``, shape ``(2, 2)``.
        gamma: input vector ``gamma(d)``, shape ``(2,)``.
        x0: initial state [m, m/s], shape ``(2,)``.
        goal_normals: goal halfplane normals ``N``, shape ``(r, 2)``.
        goal_offsets: goal halfplane offsets ``h``, shape ``(r,)``.
        v_limits: ``(v_lo, v_hi)`` [m/s^2].

    Returns:
        ``(lo, hi)`` [m/s^2]; ``lo > hi`` when no input works.
    """
    normals = np.asarray(goal_normals, dtype=float)  # (r, 2)
    slack = np.asarray(goal_offsets, dtype=float) - normals @ (
        np.asarray(phi, dtype=float) @ np.asarray(x0, dtype=float)
    )  # (r,)
    coef = normals @ np.asarray(gamma, dtype=float)  # (r,)
    lo, hi = float(v_limits[0]), float(v_limits[1])
    scale = np.abs(normals).sum(axis=1) * (np.abs(np.asarray(gamma, dtype=float)).sum() + 1e-300)
    zero = np.abs(coef) <= 1e-15 * scale
    if np.any(slack[zero] < 0.0):
        return 1.0, 0.0
    pos, neg = (coef > 0.0) & ~zero, (coef < 0.0) & ~zero
    if np.any(pos):
        hi = min(hi, float(np.min(slack[pos] / coef[pos])))
    if np.any(neg):
        lo = max(lo, float(np.max(slack[neg] / coef[neg])))
    return lo, hi
