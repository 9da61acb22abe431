"""An independent reference for viability: an LP over setpoint sequences (scipy's HiGHS).

From a state ``x0``, ``k`` control periods of piecewise-constant inputs ``v_0 … v_{k−1}``
in ``[v_lo, v_hi]`` reach ``x_k = Φ(Δ)^k x0 + Σ_i Φ(Δ)^{k−1−i} γ(Δ) v_i``. The goal
``{x : N x ≤ h}`` is reachable iff the LP ``max t  s.t.  N x_k + t ≤ h`` has ``t ≥ 0``.
It knows nothing of the compiler's polygons: it checks them.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

from chekhov_run.core.geometry import halfplanes
from chekhov_run.core.siso import transition


def reach_margin(
    kp: float,
    kd: float,
    dt: float,
    v_limits: tuple[float, float],
    goal: np.ndarray,
    x0: np.ndarray,
    k: int,
) -> float:
    """Return the largest margin ``t`` in the goal any ``k``-step input sequence achieves.

    Args:
        kp: stiffness gain [1/s²].
        kd: damping gain [1/s].
        dt: the control period Δ [s].
        v_limits: ``(v_lo, v_hi)``.
        goal: (m, 2) the goal polygon, CCW.
        x0: (2,) the start state.
        k: steps, ≥ 0.

    Returns:
        ``t*`` (negative: the goal is out of reach by that much).
    """
    normals, offsets = halfplanes(goal)
    phi, gamma = transition(kp, kd, np.arange(k + 1) * dt)  # Φ(jΔ), γ(jΔ)
    g = transition(kp, kd, np.array([dt]))[1][0]  # γ(Δ)
    free = normals @ (phi[k] @ np.asarray(x0, dtype=float))  # (m,)
    if k == 0:
        return float(np.min(offsets - free))
    columns = np.stack([phi[k - 1 - i] @ g for i in range(k)], axis=1)  # (2, k)
    a_ub = np.hstack([normals @ columns, np.ones((len(normals), 1))])  # (m, k + 1)
    cost = np.zeros(k + 1)
    cost[-1] = -1.0
    res = linprog(
        cost,
        A_ub=a_ub,
        b_ub=offsets - free,
        bounds=[tuple(v_limits)] * k + [(None, 1.0)],
        method="highs",
    )
    assert res.status == 0, res.message
    return float(res.x[-1])
