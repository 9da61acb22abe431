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

from chekhov_run.core.geometry import halfplanes
from chekhov_run.core.siso import transition
from chekhov_run.core.solvers import DEFAULT_SOLVER, GOAL_MARGIN
from chekhov_run.exceptions import SolverError

__all__ = [
    "DEFAULT_SOLVER",
    "SetpointChoice",
    "SetpointFailure",
    "SetpointQP",
    "aim_setpoint",
    "build_setpoint_qp",
    "choose_setpoint",
    "solve_setpoint_qp",
]

REGULARIZATION = 1e-6  # ε, relative to the prediction term's scale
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


@dataclass(frozen=True)
class SetpointFailure:
    """Why a setpoint QP gave no setpoints.

    Attributes:
        infeasible: the solver found no point (True), or its point left the goal (False).
        message: one line, with the amount when it is known.
    """

    infeasible: bool
    message: str


@dataclass(frozen=True)
class SetpointQP:
    """The setpoint QP of one state and remaining time, over the setpoints that are free.

    Attributes:
        problem: the QP over the free setpoints (``qpsolvers.Problem``: ``P``, ``q``,
            goal rows ``G u ≤ h``, box ``lb ≤ u ≤ ub``); None when no setpoint is free.
        free: indices (0: y_set, 1: yd_set) of the free setpoints.
        fixed: (2,) the setpoints, with the free ones at their box's middle.
        jacobian: (2, 2) ``d x(d) / d u = γ bᵀ``.
        p0: (2,) ``Φ(d) x0``: the prediction without input.
        normals: (k, 2) the goal's outward normals N.
        offsets: (k,) its offsets h (before any shrink).
    """

    problem: qpsolvers.Problem | None
    free: tuple[int, ...]
    fixed: np.ndarray
    jacobian: np.ndarray
    p0: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray

    def predict(self, u: np.ndarray) -> np.ndarray:
        """Return the predicted final state ``p0 + γ bᵀ u`` for setpoints ``u``, (2,)."""
        return self.p0 + self.jacobian @ u


def build_setpoint_qp(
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
    shrink: float = 0.0,
) -> SetpointQP:
    """Build the setpoint QP; its goal rows are the goal shrunk by ``shrink``.

    A setpoint with equal limits, or whose gain is zero, is not a decision: it is fixed
    and left out of the QP (daqp was seen to fail on ``lb == ub`` rows).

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
        shrink: the rows are ``N x(d) ≤ h − shrink`` (negative: a slack) [m].

    Returns:
        The QP, inspectable matrix by matrix.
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
    free = [i for i in (0, 1) if hi[i] > lo[i] and b[i] != 0.0]
    u = np.where(b != 0.0, lo, np.clip(0.0, lo, hi))  # (2,) the fixed values
    u[free] = mid[free]
    jac = np.outer(g, b)  # (2, 2): d prediction / d u
    problem = None
    if free:
        p_fixed = p0 + jac @ u - jac[:, free] @ u[free]  # prediction without the free part
        jf = jac[:, free]  # (2, f)
        scale = max(float(np.sum(jf * jf)), 1e-12)
        eps = REGULARIZATION * scale
        problem = qpsolvers.Problem(
            P=2.0 * (jf.T @ jf + eps * np.eye(len(free))),
            q=2.0 * (jf.T @ (p_fixed - centre) - eps * mid[free]),
            G=normals @ jf,  # (k, f)
            h=offsets - normals @ p_fixed - shrink,  # (k,)
            lb=lo[free],
            ub=hi[free],
        )
    return SetpointQP(problem, tuple(free), u, jac, p0, normals, offsets)


def solve_setpoint_qp(
    qp: SetpointQP, *, solver: str = DEFAULT_SOLVER, tolerance: float = 1e-9
) -> SetpointChoice | SetpointFailure:
    """Solve a setpoint QP; return the setpoints, or why there are none.

    Args:
        qp: from :func:`build_setpoint_qp`.
        solver: a qpsolvers backend name (daqp, quadprog, clarabel, ...).
        tolerance: how far the prediction may leave the (unshrunk) goal's rows before the
            solution is refused: ``10 · tolerance + 1e-9`` (absolute, in the rows' units).

    Returns:
        The choice, or the failure.

    Raises:
        SolverError: the solver raised (an unknown or broken backend, numerical trouble)
            or returned a non-finite point: a fault, not an infeasible goal.
    """
    u = qp.fixed.copy()
    started = time.perf_counter()
    if qp.problem is not None:
        try:
            solution = qpsolvers.solve_problem(qp.problem, solver, **SOLVER_OPTIONS.get(solver, {}))
        # Backends raise their own types (qpsolvers' SolverError, ValueError, their C
        # extensions' errors): whatever it is, the dispatcher must get one it can abort on.
        except Exception as exc:  # noqa: BLE001
            raise SolverError(
                f"the {solver} solver raised {type(exc).__name__}: {exc}", solver
            ) from exc
        if not solution.found or solution.x is None:
            return SetpointFailure(
                True, f"the {solver} solver found no setpoint keeping the prediction in the goal"
            )
        if not np.all(np.isfinite(solution.x)):
            raise SolverError(
                f"the {solver} solver returned a non-finite setpoint {solution.x.tolist()}", solver
            )
        free = list(qp.free)
        u[free] = np.clip(solution.x, qp.problem.lb, qp.problem.ub)
    elapsed = time.perf_counter() - started
    predicted = qp.predict(u)
    excess = float(np.max(qp.normals @ predicted - qp.offsets))
    if excess > 10 * tolerance + 1e-9:
        return SetpointFailure(
            False, f"the solver's setpoints leave the goal by {excess:.3g} (rows' units)"
        )
    return SetpointChoice(float(u[0]), float(u[1]), predicted, elapsed)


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
    """Solve the setpoint QP, ``margin`` inside the goal first, then on its boundary.

    Where the centre is out of reach the optimum sits on the goal's boundary, and
    rounding would leave it just outside (a successor's section starts exactly there):
    so aim ``margin`` inside first; only if that is infeasible, accept the boundary
    itself, up to ``tolerance``.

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
        The setpoints and the prediction, or None if no admissible setpoint reaches the goal.

    Raises:
        SolverError: the solver raised or returned a non-finite point.
    """
    for shrink in (margin, -tolerance):
        qp = build_setpoint_qp(
            kp,
            kd,
            x0,
            remaining,
            goal_normals,
            goal_offsets,
            goal_centre,
            y_set_limits,
            yd_set_limits,
            shrink=shrink,
        )
        result = solve_setpoint_qp(qp, solver=solver, tolerance=tolerance)
        if isinstance(result, SetpointChoice):
            return result
        if not result.infeasible:
            return None  # the solver's own point is off: relaxing would not help
    return None


def aim_setpoint(
    kp: float,
    kd: float,
    x0: npt.ArrayLike,
    remaining: float,
    goal: npt.ArrayLike,
    y_set_limits: tuple[float, float],
    yd_set_limits: tuple[float, float],
    *,
    aim_margin: float,
    solver: str = DEFAULT_SOLVER,
) -> SetpointChoice | None:
    """Setpoints that reach the goal polygon, aimed ``aim_margin`` inside it, then relaxed.

    The aim is at most half the goal's depth (its centre's margin), so a thin goal is
    not over-asked; if no setpoint reaches the goal shrunk by the aim, the goal itself.
    Pulled toward the goal's centre (the vertex mean).

    Args:
        kp: stiffness gain [1/s²].
        kd: damping gain [1/s].
        x0: (2,) current state (y, y').
        remaining: time left [s].
        goal: (k, 2) the goal polygon, CCW.
        y_set_limits: (lo, hi) bounds on y_set.
        yd_set_limits: (lo, hi) bounds on yd_set.
        aim_margin: how far inside the goal to aim [m].
        solver: qpsolvers backend.

    Returns:
        The choice, or None when no admissible setpoint reaches the goal.

    Raises:
        SolverError: the solver raised or returned a non-finite point.
    """
    vertices = np.asarray(goal, dtype=np.float64)
    normals, offsets = halfplanes(vertices)
    centre = np.mean(vertices, axis=0)
    depth = float(np.min(offsets - normals @ centre))
    for aim in (min(aim_margin, 0.5 * max(depth, 0.0)), 0.0):
        choice = choose_setpoint(
            kp,
            kd,
            x0,
            remaining,
            normals,
            offsets - aim,
            centre,
            y_set_limits,
            yd_set_limits,
            solver=solver,
        )
        if choice is not None:
            return choice
    return None
