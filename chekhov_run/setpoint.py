"""The dispatcher's setpoint QP (the paper's Fig. 9): constant setpoints that reach the goal.

For a SISO system ``y'' = kp (y_set − y) + kd (yd_set − y')`` in state x0 with ``d`` seconds
left, the setpoints u = (y_set, yd_set), held constant, give the predicted final state

    x(d) = Φ(d) x0 + γ(d) (kp·y_set + kd·yd_set) = p0 + γ bᵀu,   b = (kp, kd).

The QP keeps the prediction inside the goal polygon {x : N x ≤ h}, keeps u inside its box
limits, and minimises the distance from the prediction to the goal's centre c:

    minimise  ‖p0 + γ bᵀu − c‖² + ε ‖u − u_mid‖²
    s.t.      N γ bᵀ u ≤ h − N p0,   u_lo ≤ u ≤ u_hi.

The ε term (tiny) makes the Hessian positive definite: both setpoints act through the one
scalar bᵀu, so the first term alone is only rank one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import qpsolvers

from chekhov_run.geometry import halfplanes
from chekhov_run.siso import transition

DEFAULT_SOLVER = "daqp"
REGULARIZATION = 1e-6  # ε, relative to the prediction term's scale
GOAL_MARGIN = 1e-7  # [m, m/s] the prediction is kept this far inside the goal when it can be
# daqp's default primal tolerance (1e-6) lets the prediction leave the goal by ~1e-6,
# which a flow tube's thin corners do not forgive; ask it for a feasible point.
SOLVER_OPTIONS: dict[str, dict[str, Any]] = {"daqp": {"primal_tol": 1e-12}}


@dataclass(frozen=True)
class SetpointChoice:
    """The solved setpoint QP.

    Attributes:
        y_set: position setpoint [m] (or the channel's unit).
        yd_set: velocity setpoint [m/s].
        predicted: (2,) the predicted state at the end of the remaining time.
        solve_time: wall time of the QP solve [s].
    """

    y_set: float
    yd_set: float
    predicted: np.ndarray
    solve_time: float


def choose_setpoint(
    kp: float,
    kd: float,
    x0: npt.ArrayLike,
    remaining: float,
    goal_normals: npt.ArrayLike,
    goal_offsets: npt.ArrayLike,
    goal_centre: npt.ArrayLike,
    y_set_limits: tuple[float, float],
    yd_set_limits: tuple[float, float],
    *,
    solver: str = DEFAULT_SOLVER,
    tolerance: float = 1e-9,
    margin: float = GOAL_MARGIN,
) -> SetpointChoice | None:
    """Solve the setpoint QP; return None when no admissible setpoint reaches the goal.

    Args:
        kp: stiffness gain [1/s²].
        kd: damping gain [1/s].
        x0: (2,) current state (y, y').
        remaining: time left until the activity's finish [s], ≥ 0.
        goal_normals: (k, 2) outward normals N of the goal polygon.
        goal_offsets: (k,) offsets h: the goal is {x : N x ≤ h}.
        goal_centre: (2,) the point c the prediction is pulled toward.
        y_set_limits: (lo, hi) bounds on y_set.
        yd_set_limits: (lo, hi) bounds on yd_set.
        solver: a qpsolvers backend name (daqp, quadprog, clarabel, ...).
        tolerance: slack allowed on the goal rows (absolute, in the rows' units).
        margin: how far inside the goal the prediction is kept when it can be (absolute).

    Returns:
        The setpoints and the prediction, or None if the QP is infeasible.
    """
    x0 = np.asarray(x0, dtype=np.float64)
    normals = np.asarray(goal_normals, dtype=np.float64)
    offsets = np.asarray(goal_offsets, dtype=np.float64)
    centre = np.asarray(goal_centre, dtype=np.float64)
    phi, gamma = transition(kp, kd, np.array([remaining]))
    p0 = phi[0] @ x0  # (2,)
    g = gamma[0]  # (2,)
    b = np.array([kp, kd], dtype=np.float64)
    lo = np.array([y_set_limits[0], yd_set_limits[0]], dtype=np.float64)
    hi = np.array([y_set_limits[1], yd_set_limits[1]], dtype=np.float64)
    mid = 0.5 * (lo + hi)  # (2,)

    # A setpoint with equal limits, or one whose gain is zero, is not a decision: fix it
    # and leave it out of the QP (daqp was seen to fail on lb == ub rows).
    free = [i for i in (0, 1) if hi[i] > lo[i] and b[i] != 0.0]
    u = np.where(b != 0.0, lo, np.clip(0.0, lo, hi))  # (2,) the fixed values
    u[free] = mid[free]
    jac = np.outer(g, b)  # (2, 2): d prediction / d u
    p_fixed = p0 + jac @ u - jac[:, free] @ u[free]  # prediction without the free part
    rows = normals @ jac[:, free]  # (k, f)
    started = time.perf_counter()
    if free:
        jf = jac[:, free]  # (2, f)
        scale = max(float(np.sum(jf * jf)), 1e-12)
        eps = REGULARIZATION * scale
        hessian = 2.0 * (jf.T @ jf + eps * np.eye(len(free)))
        linear = 2.0 * (jf.T @ (p_fixed - centre) - eps * mid[free])
        base = offsets - normals @ p_fixed  # (k,)
        # Aim ``margin`` inside the goal first: where the centre is out of reach the
        # optimum sits on the goal's boundary, and rounding would leave it just outside
        # (a successor's section starts exactly there). Only if that is infeasible, accept
        # the boundary itself, up to ``tolerance``.
        solution = None
        for rhs in (base - margin, base + tolerance):
            solution = qpsolvers.solve_qp(
                hessian,
                linear,
                G=rows,
                h=rhs,
                lb=lo[free],
                ub=hi[free],
                solver=solver,
                **SOLVER_OPTIONS.get(solver, {}),
            )
            if solution is not None:
                break
        if solution is None:
            return None
        u[free] = np.clip(solution, lo[free], hi[free])
    elapsed = time.perf_counter() - started
    predicted = p0 + jac @ u
    if np.any(normals @ predicted - offsets > 10 * tolerance + 1e-9):
        return None
    return SetpointChoice(float(u[0]), float(u[1]), predicted, elapsed)


def polygon_halfplanes(vertices: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (N, h, centre) of a counter-clockwise convex polygon: {x : N x ≤ h}.

    Args:
        vertices: (k, 2) counter-clockwise vertices.

    Returns:
        N (k, 2) unit outward normals, h (k,) offsets, centre (2,) the vertex mean.
    """
    v = np.asarray(vertices, dtype=np.float64)
    normals, offsets = halfplanes(v)
    return normals, offsets, v.mean(axis=0)
