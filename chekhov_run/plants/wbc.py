"""Whole-body QP controller: task accelerations in, joint torques out (feedback linearization).

Each control tick solves, over ``x = (q̈, f)`` with q̈ the joint accelerations (nv) and f
the world-frame forces at the sole corners of the stance feet (3 per corner),

    minimize    Σ_k w_k ‖A_k x − b_k‖² + ε_q ‖q̈‖² + ε_f ‖f‖²
    subject to  M_b q̈ + h_b = J_c,bᵀ f                 (floating-base rows, 6)
                J_s q̈ + J̇_s q̇ = −k_v J_s q̇            (stance soles do not move, 6 per foot)
                |f_x|, |f_y| ≤ μ f_z,  f_z ≥ f_min      (friction pyramids; CoP in the support)
                −τ_max ≤ M_a q̈ + h_a − J_c,aᵀ f ≤ τ_max  (torque limits)
                q + q̇ T + q̈ T²/2 inside the joint range   (only for joints near a limit)

with the tasks: CM horizontal acceleration through the total contact force
``m c̈ = Σ f + m g`` (this is where the SISO laws enter), CM height, pelvis orientation,
swing-sole position and orientation, centroidal angular-momentum damping
``L̇ = Σ (p_i − c) × f_i = −k_L L``, and posture. The torques are the actuated rows
``τ = M_a q̈ + h_a − J_c,aᵀ f``. A failed QP never raises: the controller holds the last
torques, counts the failure and says why.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np
import numpy.typing as npt
import qpsolvers
import scipy.sparse

from chekhov_run.plants.biped_model import FEET, BipedIndex

GRAVITY = 9.81  # [m/s²]
_SPARSE_SOLVERS = frozenset({"clarabel", "osqp", "scs", "ecos", "piqp", "proxqp"})


@dataclass(frozen=True)
class WbcWeights:
    """Cost weights of the tasks (dimensionless; tasks are in [m/s²] or [rad/s²]).

    Attributes:
        cm_xy: CM horizontal acceleration (the SISO channels).
        cm_z: CM vertical acceleration (height regulation).
        pelvis: pelvis angular acceleration (keep upright).
        swing_pos: swing-sole linear acceleration (the swing channels).
        swing_rot: swing-sole angular acceleration (keep flat).
        angmom: centroidal angular-momentum rate [N·m] (damping).
        posture: actuated joint accelerations towards the standing pose.
        qdd_reg: regularization of q̈.
        force_reg: regularization of the corner forces [N⁻² scale].
    """

    cm_xy: float = 100.0
    cm_z: float = 100.0
    pelvis: float = 30.0
    swing_pos: float = 50.0
    swing_rot: float = 50.0
    angmom: float = 0.02
    posture: float = 0.005
    qdd_reg: float = 1e-4
    force_reg: float = 1e-6


@dataclass(frozen=True)
class WbcGains:
    """PD gains of the internal tasks (the SISO channels bring their own).

    Attributes:
        cm_z: (kp [1/s²], kd [1/s]) of the CM height.
        pelvis: (kp, kd) of the pelvis orientation.
        foot_rot: (kp, kd) of the swing-sole orientation.
        posture: (kp, kd) of the joints towards the standing pose.
        angmom: damping rate of the centroidal angular momentum [1/s].
        stance_vel: velocity feedback keeping stance soles still [1/s].
    """

    cm_z: tuple[float, float] = (100.0, 20.0)
    pelvis: tuple[float, float] = (200.0, 28.0)
    foot_rot: tuple[float, float] = (400.0, 40.0)
    posture: tuple[float, float] = (40.0, 12.0)
    angmom: float = 5.0
    stance_vel: float = 20.0


@dataclass(frozen=True)
class WbcConfig:
    """Controller configuration.

    Attributes:
        solver: qpsolvers backend name (``daqp``, ``quadprog``, ``clarabel``, ...).
        mu: friction coefficient used in the pyramids (below the model's 1.0, for margin).
        fz_min: least normal force per stance corner [N]; keeps a stance foot loaded so
            that a CoP on the far edge does not unload (and lift) it.
        torque_margin: fraction of the model's torque limit the QP may use.
        joint_horizon: look-ahead T of the joint-limit rows [s].
        joint_zone: a joint gets a limit row when ``q + q̇ T`` comes this close to a
            limit [rad]; far from its limits it adds nothing to the QP.
        joint_margin: the row keeps ``q + q̇ T + q̈ T²/2`` this far inside the limit [rad].
        joint_acc_cap: the row never asks for more than this deceleration [rad/s²], so
            that a joint already past its margin cannot make the QP infeasible.
        weights: task weights.
        gains: internal task gains.
    """

    solver: str = "daqp"
    mu: float = 0.7
    fz_min: float = 5.0
    torque_margin: float = 0.95
    joint_horizon: float = 0.1
    joint_zone: float = 0.15
    joint_margin: float = 0.02
    joint_acc_cap: float = 50.0
    weights: WbcWeights = field(default_factory=WbcWeights)
    gains: WbcGains = field(default_factory=WbcGains)


@dataclass(frozen=True)
class WbcCommand:
    """What the plant asks of the controller this tick.

    Attributes:
        stance: feet whose corners may push on the ground (1 or 2 of ``left``, ``right``).
        cm_acc: desired CM horizontal acceleration (x, y) [m/s²], shape (2,).
        cm_height: desired CM height [m].
        swing_acc: desired sole linear acceleration per swing foot [m/s²], shape (3,).
    """

    stance: tuple[str, ...]
    cm_acc: np.ndarray
    cm_height: float
    swing_acc: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class WbcProblem:
    """One tick's QP in qpsolvers form, with what turns its solution into torques.

    Attributes:
        P: cost matrix, shape (nx, nx).
        q: cost vector, shape (nx,).
        G: inequality matrix, shape (n_ineq, nx).
        h: inequality bound, shape (n_ineq,).
        A: equality matrix, shape (n_eq, nx).
        b: equality vector, shape (n_eq,).
        tau_map: torques are ``tau_map @ x + tau_offset``, shape (nu, nx).
        tau_offset: shape (nu,).
        nv: number of joint-acceleration variables.
        stance: feet in contact in this problem.
        build_time: time spent building [s].
    """

    P: np.ndarray
    q: np.ndarray
    G: np.ndarray
    h: np.ndarray
    A: np.ndarray
    b: np.ndarray
    tau_map: np.ndarray
    tau_offset: np.ndarray
    nv: int
    stance: tuple[str, ...]
    build_time: float

    @property
    def n_variables(self) -> int:
        """Number of QP variables (``nv + 3 × corners in contact``)."""
        return int(self.P.shape[0])


@dataclass(frozen=True)
class WbcSolution:
    """Result of one control tick.

    Attributes:
        found: whether the QP was solved (``False`` means the fallback torques are held).
        tau: torques to apply, in actuator order [N·m], shape (nu,).
        qdd: planned joint accelerations, shape (nv,) (zeros on fallback).
        forces: planned corner forces [N], shape (n_corners, 3) (empty on fallback).
        status: ``ok`` or the reason of the fallback.
        torque_ratio: largest ``|τ_i| / τ_max,i`` of the QP's torques before clipping.
        build_time: [s].
        solve_time: [s].
    """

    found: bool
    tau: np.ndarray
    qdd: np.ndarray
    forces: np.ndarray
    status: str
    torque_ratio: float
    build_time: float
    solve_time: float


@dataclass(frozen=True)
class _Template:
    """QP parts fixed by the support mode: variable layout, pyramids, constant cost rows."""

    sites: tuple[int, ...]
    swing: tuple[str, ...]
    nc: int
    nx: int
    G: np.ndarray  # (5 nc + 2 nu, nx), friction rows filled
    h: np.ndarray  # (5 nc + 2 nu,), friction rows filled
    cost_rows: np.ndarray  # (n_rows, nx), constant entries filled
    reg: np.ndarray  # (nx, nx)


def rotation_error(quat: npt.ArrayLike) -> np.ndarray:
    """Rotation vector of an orientation relative to the world frame [rad], shape (3,).

    For ``quat = (cos θ/2, sin θ/2 · n)`` this is ``θ n`` (with θ ∈ [0, π]).

    Args:
        quat: unit quaternion (w, x, y, z).

    Returns:
        The rotation vector.
    """
    qv = np.asarray(quat, dtype=float)
    w, v = qv[0], qv[1:]
    if w < 0.0:  # same rotation, shorter way round
        w, v = -w, -v
    s = math.sqrt(float(v @ v))
    if s < 1e-12:
        return 2.0 * v
    return (2.0 * np.arctan2(s, w) / s) * v


class WholeBodyController:
    """Builds and solves the whole-body QP each tick; holds the last torques on failure.

    Args:
        model: the biped model.
        index: its named parts.
        config: solver, friction and task settings.

    Attributes:
        fallbacks: number of ticks on which the QP failed and the last torques were held.
        last_status: the status of the last tick.
    """

    def __init__(
        self, model: mujoco.MjModel, index: BipedIndex, config: WbcConfig | None = None
    ) -> None:
        self.model = model
        self.index = index
        self.config = config or WbcConfig()
        nv = model.nv
        self._M = np.zeros((nv, nv))  # (nv, nv)
        self._angmom = np.zeros((3, nv))  # (3, nv)
        self._act = index.actuated_dofs  # (nu,)
        self._tau_limit = self.config.torque_margin * index.tau_max  # (nu,)
        joints = model.dof_jntid[self._act]
        self._q_lo = model.jnt_range[joints, 0].copy()  # (nu,) [rad]
        self._q_hi = model.jnt_range[joints, 1].copy()  # (nu,) [rad]
        self._q_adr = model.jnt_qposadr[joints].copy()  # (nu,)
        self.last_tau = np.zeros(model.nu)  # (nu,)
        self.fallbacks = 0
        self.last_status = "ok"
        self._forced_failures = 0
        self._templates: dict[tuple[str, ...], _Template] = {}
        mu = self.config.mu
        # Per corner (fx, fy, fz): fx − μfz ≤ 0, −fx − μfz ≤ 0, fy − μfz ≤ 0, −fy − μfz ≤ 0,
        # −fz ≤ 0. On flat ground the world frame is the contact frame, so this is constant.
        self._pyramid = np.array(
            [[1.0, 0.0, -mu], [-1.0, 0.0, -mu], [0.0, 1.0, -mu], [0.0, -1.0, -mu], [0.0, 0.0, -1.0]]
        )  # (5, 3)

    def force_failures(self, n: int) -> None:
        """Make the next ``n`` solves fail, to exercise the fallback path.

        Args:
            n: number of ticks to fail.
        """
        self._forced_failures = int(n)

    def _sole_jacobians(self, data: mujoco.MjData, foot: str) -> tuple[np.ndarray, np.ndarray]:
        """6-D Jacobian of a sole centre and ``J̇ q̇``, shapes (6, nv), (6,)."""
        m, idx = self.model, self.index
        site = idx.sole_site[foot]
        jac = np.empty((6, m.nv))  # (6, nv): rows of a C-contiguous array are contiguous
        jdot = np.empty((6, m.nv))  # (6, nv)
        mujoco.mj_jacSite(m, data, jac[:3], jac[3:], site)
        mujoco.mj_jacDot(m, data, jdot[:3], jdot[3:], data.site_xpos[site], idx.foot_body[foot])
        return jac, jdot @ data.qvel

    def build(
        self, data: mujoco.MjData, command: WbcCommand, com: np.ndarray, com_vel: np.ndarray
    ) -> WbcProblem:
        """Build this tick's QP from data whose kinematics and velocities are current.

        Args:
            data: MuJoCo data after ``mj_step1``.
            command: task targets.
            com: CM position [m], shape (3,).
            com_vel: CM velocity [m/s], shape (3,).

        Returns:
            The problem.
        """
        t0 = time.perf_counter()
        m, idx, cfg = self.model, self.index, self.config
        w, g = cfg.weights, cfg.gains
        nv = m.nv
        qvel = data.qvel
        stance = command.stance
        tpl = self._template(stance)
        nc, nx, nu = tpl.nc, tpl.nx, len(self._act)
        act = self._act

        mujoco.mj_fullM(m, data, self._M)
        M = self._M
        hvec = data.qfrc_bias - data.qfrc_passive  # (nv,)

        jc = np.empty((3 * nc, nv))  # (3nc, nv)
        for k, site in enumerate(tpl.sites):
            mujoco.mj_jacSite(m, data, jc[3 * k : 3 * k + 3], None, site)
        points = data.site_xpos[list(tpl.sites)]  # (nc, 3)

        # Equalities: floating-base rows and still stance soles.
        A = np.zeros((6 + 6 * len(stance), nx))  # (n_eq, nx)
        b = np.empty(A.shape[0])
        A[:6, :nv] = M[:6]
        A[:6, nv:] = -jc[:, :6].T
        b[:6] = -hvec[:6]
        for k, foot in enumerate(stance):
            jac, bias = self._sole_jacobians(data, foot)
            eq = slice(6 + 6 * k, 12 + 6 * k)
            A[eq, :nv] = jac
            b[eq] = -bias - g.stance_vel * (jac @ qvel)

        # Inequalities: friction pyramids (constant, from the template), then torque limits.
        tau_map = np.empty((nu, nx))  # (nu, nx)
        tau_map[:, :nv] = M[act]
        tau_map[:, nv:] = -jc[:, act].T
        tau_offset = hvec[act]  # (nu,)
        n_fric = 5 * nc
        G = tpl.G.copy()  # (n_ineq, nx)
        G[n_fric : n_fric + nu] = tau_map
        G[n_fric + nu :] = -tau_map
        hh = tpl.h.copy()  # friction rows: 0, or −fz_min on the normal-force rows
        hh[n_fric : n_fric + nu] = self._tau_limit - tau_offset
        hh[n_fric + nu :] = self._tau_limit + tau_offset
        G, hh = self._joint_limit_rows(data, G, hh, nx)

        # Costs, stacked as rows of sqrt(w) (A_k x − b_k); the row layout is in the template.
        rows = tpl.cost_rows.copy()  # (n_rows, nx)
        target = np.empty(rows.shape[0])
        r = 0
        # m c̈ = Σ f + m g  ⇒  Σ f / m = c̈ − g: the SISO channels enter here.
        target[0:2] = np.sqrt(w.cm_xy) * np.asarray(command.cm_acc, dtype=float)
        zdd = g.cm_z[0] * (command.cm_height - com[2]) - g.cm_z[1] * com_vel[2]
        target[2] = np.sqrt(w.cm_z) * (zdd + GRAVITY)
        r = 3
        # Pelvis: the free joint's angular dofs are in the body frame, so the world angular
        # acceleration is R q̈[3:6] exactly (no J̇ q̇ term).
        root = idx.root_body
        rot = data.xmat[root].reshape(3, 3)
        omega = rot @ qvel[3:6]
        alpha = -g.pelvis[0] * rotation_error(data.xquat[root]) - g.pelvis[1] * omega
        rows[r : r + 3, 3:6] = np.sqrt(w.pelvis) * rot
        target[r : r + 3] = np.sqrt(w.pelvis) * alpha
        r += 3
        for foot in tpl.swing:
            jac, bias = self._sole_jacobians(data, foot)
            acc = np.asarray(command.swing_acc.get(foot, np.zeros(3)), dtype=float)
            omega_f = jac[3:] @ qvel
            alpha_f = (
                -g.foot_rot[0] * rotation_error(data.xquat[idx.foot_body[foot]])
                - g.foot_rot[1] * omega_f
            )
            sp, sr = np.sqrt(w.swing_pos), np.sqrt(w.swing_rot)
            rows[r : r + 3, :nv] = sp * jac[:3]
            target[r : r + 3] = sp * (acc - bias[:3])
            rows[r + 3 : r + 6, :nv] = sr * jac[3:]
            target[r + 3 : r + 6] = sr * (alpha_f - bias[3:])
            r += 6
        # Centroidal angular momentum: L̇ = Σ (p_i − c) × f_i, asked to be −k_L L.
        mujoco.mj_angmomMat(m, data, self._angmom, root)
        ang = self._angmom @ qvel  # (3,)
        arm = points - com  # (nc, 3)
        sl = np.sqrt(w.angmom)
        # [arm]× f = (arm_y f_z − arm_z f_y, arm_z f_x − arm_x f_z, arm_x f_y − arm_y f_x)
        blk = rows[r : r + 3, nv:].reshape(3, nc, 3)  # view: (row, corner, component)
        blk[0, :, 1], blk[0, :, 2] = -sl * arm[:, 2], sl * arm[:, 1]
        blk[1, :, 0], blk[1, :, 2] = sl * arm[:, 2], -sl * arm[:, 0]
        blk[2, :, 0], blk[2, :, 1] = -sl * arm[:, 1], sl * arm[:, 0]
        target[r : r + 3] = -sl * g.angmom * ang
        r += 3
        q_err = idx.nominal_qpos[7:] - data.qpos[7:]  # hinge joints: qpos and dofs align
        post = g.posture[0] * q_err[act - 6] - g.posture[1] * qvel[act]
        target[r : r + nu] = np.sqrt(w.posture) * post

        P = rows.T @ rows + tpl.reg
        q = -rows.T @ target
        return WbcProblem(
            P=P,
            q=q,
            G=G,
            h=hh,
            A=A,
            b=b,
            tau_map=tau_map,
            tau_offset=tau_offset,
            nv=nv,
            stance=stance,
            build_time=time.perf_counter() - t0,
        )

    def _joint_limit_rows(
        self, data: mujoco.MjData, G: np.ndarray, h: np.ndarray, nx: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Append ``q + q̇ T + q̈ T²/2 ≤ q_max − margin`` (and the lower twin) near limits.

        Solved for q̈: ``q̈ ≤ 2 (q_max − margin − q − q̇ T) / T²``, the bound capped at
        ``−joint_acc_cap`` so that it never asks for the impossible.
        """
        cfg = self.config
        T = cfg.joint_horizon
        q = data.qpos[self._q_adr]
        pred = q + data.qvel[self._act] * T  # (nu,)
        upper = np.flatnonzero(pred > self._q_hi - cfg.joint_zone)
        lower = np.flatnonzero(pred < self._q_lo + cfg.joint_zone)
        if upper.size == 0 and lower.size == 0:
            return G, h
        rows = np.zeros((upper.size + lower.size, nx))
        bound = np.empty(upper.size + lower.size)
        rows[np.arange(upper.size), self._act[upper]] = 1.0
        bound[: upper.size] = np.maximum(
            2.0 * (self._q_hi[upper] - cfg.joint_margin - pred[upper]) / T**2, -cfg.joint_acc_cap
        )
        rows[upper.size + np.arange(lower.size), self._act[lower]] = -1.0
        bound[upper.size :] = np.maximum(
            -2.0 * (self._q_lo[lower] + cfg.joint_margin - pred[lower]) / T**2, -cfg.joint_acc_cap
        )
        return np.vstack((G, rows)), np.concatenate((h, bound))

    def _template(self, stance: tuple[str, ...]) -> _Template:
        """The parts of the QP that depend only on which feet are in stance (cached)."""
        tpl = self._templates.get(stance)
        if tpl is not None:
            return tpl
        idx, w = self.index, self.config.weights
        nv, nu = self.model.nv, len(self._act)
        swing = tuple(f for f in FEET if f not in stance)
        sites = tuple(s for f in stance for s in idx.corner_sites[f])
        nc = len(sites)
        nx = nv + 3 * nc
        G = np.zeros((5 * nc + 2 * nu, nx))
        for k in range(nc):
            G[5 * k : 5 * k + 5, nv + 3 * k : nv + 3 * k + 3] = self._pyramid
        n_rows = 3 + 3 + 6 * len(swing) + 3 + nu
        rows = np.zeros((n_rows, nx))
        sum_f = np.tile(np.eye(3), nc) / idx.mass  # (3, 3nc): Σ f / m
        rows[0:2, nv:] = np.sqrt(w.cm_xy) * sum_f[:2]
        rows[2, nv:] = np.sqrt(w.cm_z) * sum_f[2]
        r_post = n_rows - nu
        rows[r_post + np.arange(nu), self._act] = np.sqrt(w.posture)
        h = np.zeros(5 * nc + 2 * nu)
        h[4 : 5 * nc : 5] = -self.config.fz_min  # −fz ≤ −fz_min
        reg = np.diag(np.concatenate((np.full(nv, w.qdd_reg), np.full(3 * nc, w.force_reg))))
        tpl = _Template(sites=sites, swing=swing, nc=nc, nx=nx, G=G, h=h, cost_rows=rows, reg=reg)
        self._templates[stance] = tpl
        return tpl

    def solve(self, problem: WbcProblem) -> WbcSolution:
        """Solve a built problem; on failure hold the last torques and count it.

        Args:
            problem: from :meth:`build`.

        Returns:
            The solution (``found`` is ``False`` on the fallback path).
        """
        t0 = time.perf_counter()
        reason = ""
        x: np.ndarray | None = None
        if self._forced_failures > 0:
            self._forced_failures -= 1
            reason = "forced failure (test hook)"
        else:
            try:
                if self.config.solver in _SPARSE_SOLVERS:
                    # These backends take CSC matrices; converting here avoids qpsolvers'
                    # conversion warning on every tick.
                    qp = qpsolvers.Problem(
                        scipy.sparse.csc_matrix(problem.P),
                        problem.q,
                        scipy.sparse.csc_matrix(problem.G),
                        problem.h,
                        scipy.sparse.csc_matrix(problem.A),
                        problem.b,
                    )
                else:
                    qp = qpsolvers.Problem(
                        problem.P, problem.q, problem.G, problem.h, problem.A, problem.b
                    )
                sol = qpsolvers.solve_problem(qp, solver=self.config.solver)
                if sol.found and sol.x is not None and np.all(np.isfinite(sol.x)):
                    x = sol.x
                else:
                    reason = f"{self.config.solver} found no solution"
            # Any backend error (bad status, numerical trouble) must not stop the robot:
            # the fallback below is the defined behaviour, and the reason is reported.
            except Exception as exc:  # noqa: BLE001
                reason = f"{self.config.solver} raised {type(exc).__name__}: {exc}"
        solve_time = time.perf_counter() - t0
        if x is None:
            self.fallbacks += 1
            self.last_status = reason
            return WbcSolution(
                found=False,
                tau=self.last_tau.copy(),
                qdd=np.zeros(problem.nv),
                forces=np.zeros((0, 3)),
                status=reason,
                torque_ratio=float(np.max(np.abs(self.last_tau) / self.index.tau_max)),
                build_time=problem.build_time,
                solve_time=solve_time,
            )
        tau = problem.tau_map @ x + problem.tau_offset
        ratio = float(np.max(np.abs(tau) / self.index.tau_max))
        # The QP keeps |τ| ≤ margin·τ_max; clipping only guards against solver tolerance.
        tau = np.clip(tau, -self.index.tau_max, self.index.tau_max)
        self.last_tau = tau
        self.last_status = "ok"
        return WbcSolution(
            found=True,
            tau=tau.copy(),
            qdd=x[: problem.nv].copy(),
            forces=x[problem.nv :].reshape(-1, 3).copy(),
            status="ok",
            torque_ratio=ratio,
            build_time=problem.build_time,
            solve_time=solve_time,
        )

    def step(
        self, data: mujoco.MjData, command: WbcCommand, com: np.ndarray, com_vel: np.ndarray
    ) -> WbcSolution:
        """Build and solve one tick.

        Args:
            data: MuJoCo data after ``mj_step1``.
            command: task targets.
            com: CM position [m], shape (3,).
            com_vel: CM velocity [m/s], shape (3,).

        Returns:
            The solution; its torques are what to write to ``data.ctrl``.
        """
        return self.solve(self.build(data, command, com, com_vel))
