"""Whole-body QP controller: task accelerations in, joint torques out (feedback linearization).

Each control tick solves, over ``x = (q̈, f)`` with q̈ the joint accelerations (nv) and f
the world-frame forces at the sole corners of the stance feet (3 per corner),

    minimize    Σ_k w_k ‖A_k x − b_k‖² + ε_q ‖q̈‖² + ε_f ‖f‖²
    subject to  M_b q̈ + h_b = J_c,bᵀ f                 (floating-base rows, 6)
                J_s q̈ + J̇_s q̇ = −k_v J_s q̇            (stance soles do not move, 6 per foot)
                |f_x| + |f_y| ≤ μ f_z,  f_z ≥ f_min    (friction pyramids; CoP in the support)
                −τ_max ≤ M_a q̈ + h_a − J_c,aᵀ f ≤ τ_max  (torque limits)
                q + q̇ T + q̈ T²/2 inside the joint range   (only for joints near a limit)

with the tasks: CM horizontal acceleration through the total contact force
``m c̈ = Σ f + m g`` (this is where the SISO laws enter), CM height, pelvis orientation
(the floating base's; and the trunk's, when the trunk is another body: see
:meth:`WholeBodyController._trunk_task`), swing-sole position and orientation,
centroidal angular-momentum damping ``L̇ = Σ (p_i − c) × f_i = −k_L L``, and posture.
The torques are the actuated rows ``τ = M_a q̈ + h_a − J_c,aᵀ f``. A failed QP never
raises: the controller holds the last torques, counts the failure and says why.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import daqp
import mujoco
import numpy as np
import numpy.typing as npt
import qpsolvers
import scipy.sparse

from chekhov_run.plants.biped.model import FEET, BipedIndex
from chekhov_run.plants.biped.wbc_config import WbcConfig, WbcGains, WbcWeights

__all__ = [
    "GRAVITY",
    "WbcCommand",
    "WbcConfig",
    "WbcGains",
    "WbcProblem",
    "WbcSolution",
    "WbcWeights",
    "WholeBodyController",
    "rotation_error",
]

GRAVITY = 9.81  # [m/s²]
_J_ROWS = 6 * len(FEET)  # sole Jacobian rows J in the (J; J̇) stack; J̇ from this row on
_SPARSE_SOLVERS = frozenset({"clarabel", "osqp", "scs", "ecos", "piqp", "proxqp"})


@dataclass(frozen=True)
class WbcCommand:
    """What the plant asks of the controller this tick.

    Attributes:
        stance: feet whose corners may push on the ground (1 or 2 of ``left``, ``right``).
        cm_acc: desired CM horizontal acceleration (x, y) [m/s²], shape (2,).
        cm_height: desired CM height [m].
        swing_acc: desired sole linear acceleration per swing foot [m/s²], shape (3,).
        base_roll: the base's target roll about the world x axis [rad] (0: upright; > 0
            tips its top towards −y, the right): a trunk leaning over its stance leg.
    """

    stance: tuple[str, ...]
    cm_acc: np.ndarray
    cm_height: float
    swing_acc: dict[str, np.ndarray] = field(default_factory=dict)
    base_roll: float = 0.0


class WbcProblem(NamedTuple):
    """One tick's QP, in the two-sided form ``lower ≤ C x ≤ upper`` that DAQP takes.

    Rows of ``C``: the equalities (``lower = upper``, ``sense`` 5: the stance soles', then
    the floating base's), the torque limits ``−τ_lim − h_a ≤ (M_a, −J_c,aᵀ) x ≤ τ_lim −
    h_a`` (two-sided, one row per actuator), the friction pyramids (``lower = −∞``) and
    the joint-limit rows. The arrays are the
    controller's buffers, rewritten by the next :meth:`WholeBodyController.build` for the
    same stance: solve a problem before building the next. A NamedTuple, not a frozen
    dataclass, because one is built every tick and a NamedTuple is cheaper to build
    (docs/biped.md, "Cost per tick").

    Attributes:
        P: cost matrix, shape (nx, nx).
        q: cost vector, shape (nx,).
        C: constraint matrix, shape (m, nx).
        upper: shape (m,).
        lower: shape (m,).
        sense: DAQP constraint kinds (0 inequality, 5 equality), shape (m,).
        n_eq: number of equality rows (the first ones).
        tau_row: first torque row of ``C``; torques are
            ``C[tau_row : tau_row + nu] @ x + tau_offset``.
        tau_offset: ``h_a``, shape (nu,).
        nv: number of joint-acceleration variables.
        stance: feet in contact in this problem.
        build_time: time spent building [s].
    """

    P: np.ndarray
    q: np.ndarray
    C: np.ndarray
    upper: np.ndarray
    lower: np.ndarray
    sense: np.ndarray
    n_eq: int
    tau_row: int
    tau_offset: np.ndarray
    nv: int
    stance: tuple[str, ...]
    build_time: float

    @property
    def n_variables(self) -> int:
        """Number of QP variables (``nv + 3 × corners in contact``)."""
        return int(self.P.shape[0])

    @property
    def tau_map(self) -> np.ndarray:
        """Torques are ``tau_map @ x + tau_offset``, shape (nu, nx)."""
        return self.C[self.tau_row : self.tau_row + len(self.tau_offset)]

    @property
    def A(self) -> np.ndarray:
        """Equality matrix of the one-sided form ``A x = b``, shape (n_eq, nx)."""
        return self.C[: self.n_eq]

    @property
    def b(self) -> np.ndarray:
        """Equality vector, shape (n_eq,)."""
        return self.upper[: self.n_eq]

    @property
    def G(self) -> np.ndarray:
        """Inequalities of the one-sided form ``G x ≤ h`` (qpsolvers), shape (n_ineq, nx).

        Rows: torque upper, torque lower (negated), pyramids, joint rows.
        """
        t, nu = self.tau_row, len(self.tau_offset)
        return np.vstack((self.C[self.n_eq : t + nu], -self.C[t : t + nu], self.C[t + nu :]))

    @property
    def h(self) -> np.ndarray:
        """Bounds of :attr:`G`, shape (n_ineq,)."""
        t, nu = self.tau_row, len(self.tau_offset)
        return np.concatenate(
            (self.upper[self.n_eq : t + nu], -self.lower[t : t + nu], self.upper[t + nu :])
        )


class WbcSolution(NamedTuple):
    """Result of one control tick (a NamedTuple: built every tick, it must be cheap).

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


@dataclass
class _Template:
    """The QP's buffers for one support mode, with the entries it fixes filled once.

    Constraint rows ``C``: the stance soles' equalities (6 per foot), the floating-base
    equalities and the torque rows (one block: ``(M, −J_cᵀ)`` on the base and actuated
    dofs), the pyramids (constant), up to ``nu`` joint-limit rows; ``upper``/``lower``/
    ``sense`` alike. The cost's constant blocks and the views every tick writes through.
    """

    sites: tuple[int, ...]
    sites_ix: slice | np.ndarray  # (nc,) a slice when the site ids are consecutive
    swing: tuple[int, ...]  # rows 6 i of the sole Jacobians of the swing feet
    nc: int
    nx: int
    n_eq: int
    tau_row: int
    joint_row: int
    C: np.ndarray  # (n_eq + nu + 5 nc + nu, nx)
    upper: np.ndarray  # (m_max,)
    lower: np.ndarray  # (m_max,)
    sense: np.ndarray  # (m_max,) DAQP kinds
    P: np.ndarray  # (nx, nx); the q̈-f blocks stay zero
    P_q: np.ndarray  # (nv, nv) view of the q̈ block of P
    P_q_diag: np.ndarray  # (nv,) view of its diagonal
    P_f: np.ndarray  # (3 nc, 3 nc) view of the force block of P
    qq_diag: np.ndarray  # (nv,) the q̈ block's constant part (diagonal)
    P_ff: np.ndarray  # (3 nc, 3 nc) constant part of the force block
    q: np.ndarray  # (nx,)
    q_f: np.ndarray  # (3 nc,) view of the force part of q
    q_f3: np.ndarray  # (nc, 3) the same, per corner
    jc: np.ndarray  # (3 nc, nv) corner Jacobians
    jc_rows: list[np.ndarray]  # (3, nv) views of jc, one per corner
    stance: slice | np.ndarray  # rows of the stance soles in the controller's (24, nv) stack
    stance_rhs: np.ndarray  # (6 n_feet, 24): −k_v on their J q̇, −1 on their J̇ q̇
    cross: np.ndarray  # (9 nc, 3 nc): B (flattened) = cross @ arms (flattened), √w_L in
    arm: np.ndarray  # (nc, 3)
    arm_flat: np.ndarray  # (3 nc,) view of arm
    B: np.ndarray  # (3, 3 nc) √w_L [p_i − c]× per corner
    B_flat: np.ndarray  # (9 nc,) view of B
    jw: np.ndarray  # (6, nv) weighted swing-sole Jacobian
    tw: np.ndarray  # (6,) weighted swing-sole target
    views: tuple[np.ndarray, ...]  # C, upper, lower, sense without joint-limit rows
    w_cm: tuple[float, float]  # (x, y) weights of the CM's horizontal acceleration
    # Column of each joint-limit row written on the last tick (one nonzero per row).
    joint_cols: list[int] = field(default_factory=list)


def cm_weights(weights: WbcWeights, stance: tuple[str, ...]) -> tuple[float, float]:
    """Return the (x, y) weights of the CM's horizontal acceleration in a support mode.

    ``cm_xy`` on both axes, except forward in single support when ``cm_x_single`` is
    set (:class:`WbcWeights` says why).
    """
    single = weights.cm_x_single
    forward = single if single is not None and len(stance) == 1 else weights.cm_xy
    return forward, weights.cm_xy


def rotation_error(quat: npt.ArrayLike) -> np.ndarray:
    """Rotation vector of an orientation relative to the world frame [rad], shape (3,).

    For ``quat = (cos θ/2, sin θ/2 · n)`` this is ``θ n`` (with θ ∈ [0, π]).

    Args:
        quat: unit quaternion (w, x, y, z).

    Returns:
        The rotation vector.
    """
    return np.array(_rotation_vector(np.asarray(quat, dtype=float).tolist()))


def _rolled_error(quat: list[float], roll: float) -> tuple[float, float, float]:
    """The rotation vector of ``quat`` from a target rolled by ``roll`` about world x [rad].

    ``q_e = q_t* ⊗ q`` with ``q_t = (cos φ/2, sin φ/2, 0, 0)``; its rotation vector is in
    the target's frame, turned into the world's by ``R_x(φ)``.
    """
    c, s = math.cos(roll / 2.0), math.sin(roll / 2.0)
    w, x, y, z = quat
    ex, ey, ez = _rotation_vector([c * w + s * x, c * x - s * w, c * y + s * z, c * z - s * y])
    cr, sr = math.cos(roll), math.sin(roll)
    return ex, cr * ey - sr * ez, sr * ey + cr * ez


def _upright_error(quat: list[float], roll: float) -> tuple[float, float, float]:
    """A body's rotation vector from upright, or from upright rolled by ``roll`` [rad]."""
    return _rotation_vector(quat) if roll == 0.0 else _rolled_error(quat, roll)


def _rotation_vector(quat: list[float]) -> tuple[float, float, float]:
    """:func:`rotation_error` on Python floats (the controller's tick needs no array)."""
    w, x, y, z = quat
    if w < 0.0:  # same rotation, shorter way round
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    k = 2.0 if s < 1e-12 else 2.0 * math.atan2(s, w) / s
    return k * x, k * y, k * z


class WholeBodyController:
    """Builds and solves the whole-body QP each tick; holds the last torques on failure.

    Args:
        model: the biped model.
        index: its named parts.
        config: solver, friction and task settings.

    Attributes:
        fallbacks: number of ticks on which the QP failed and the last torques were held.
        last_status: the status of the last tick.
        mass_scale: k, the robot's estimated mass over the model's: every link's mass and
            inertia are taken k times the model's, so ``M`` and the bias forces scale by k
            and the CM rows ask ``Σ f = k m (c̈ − g)`` (1: the model as it is).
    """

    def __init__(
        self, model: mujoco.MjModel, index: BipedIndex, config: WbcConfig | None = None
    ) -> None:
        self.model = model
        self.index = index
        self.config = config or WbcConfig()
        nv, w = model.nv, self.config.weights
        self._M = np.zeros((nv, nv))  # (nv, nv)
        self._h = np.zeros(nv)  # (nv,) qfrc_bias − qfrc_passive
        act = np.asarray(index.actuated_dofs)  # (nu,)
        self._act = act
        # The actuated dofs are one contiguous run in this model: slicing beats indexing.
        contiguous = act.size > 0 and np.array_equal(act, np.arange(act[0], act[0] + act.size))
        self._act_ix: slice | np.ndarray = slice(act[0], act[0] + act.size) if contiguous else act
        self._tau_limit = self.config.torque_margin * index.tau_max  # (nu,)
        joints = model.dof_jntid[act]
        self._q_lo = model.jnt_range[joints, 0].copy()  # (nu,) [rad]
        self._q_hi = model.jnt_range[joints, 1].copy()  # (nu,) [rad]
        self._q_adr = model.jnt_qposadr[joints].copy()  # (nu,)
        self._nominal_q = index.nominal_qpos[self._q_adr].copy()  # (nu,) [rad]
        adr = self._q_adr
        contiguous_q = adr.size > 0 and np.array_equal(adr, np.arange(adr[0], adr[0] + adr.size))
        self._q_ix: slice | np.ndarray = slice(adr[0], adr[0] + adr.size) if contiguous_q else adr
        # Python floats: a comparison per joint, and the few rows near a limit written
        # entry by entry, cost less than numpy calls, fancy indexing and reductions.
        cfg = self.config
        self._zones = list(
            zip(
                (self._q_hi - cfg.joint_zone).tolist(),
                (self._q_lo + cfg.joint_zone).tolist(),
                strict=True,
            )
        )  # (hi, lo) per actuated joint [rad]
        # (q_max − margin, q_min + margin) per actuated joint [rad]: the rows' targets.
        self._limit_targets = list(
            zip(
                (self._q_hi - cfg.joint_margin).tolist(),
                (self._q_lo + cfg.joint_margin).tolist(),
                strict=True,
            )
        )
        self._act_cols = act.tolist()  # (nu,) column of each actuated dof in C
        self._abs_tau = np.zeros(len(act))  # (nu,)
        self._inv_tau_max = 1.0 / index.tau_max  # (nu,)
        # The rows of M on the base and actuated dofs, and their bounds: 0 (floating base,
        # equalities) and ±τ_lim (torques).
        mt = np.concatenate((np.arange(6), act))
        self._mt = slice(0, mt.size) if np.array_equal(mt, range(mt.size)) else mt
        self._mt_up = np.concatenate((np.zeros(6), self._tau_limit))
        self._mt_lo = np.concatenate((np.zeros(6), -self._tau_limit))
        # Sole Jacobians J_i (rows 6 i) and J̇_i (rows 12 + 6 i) of foot i, computed once
        # per tick for the equalities and the costs, and the views MuJoCo writes through.
        K = np.zeros((12 * len(FEET), nv))
        self._K, self._v = K, np.zeros(12 * len(FEET))  # (24, nv), (24,): (J q̇, J̇ q̇)
        self._sole_views = [
            (tuple(K[r : r + 3] for r in (6 * i, 6 * i + 3, 12 + 6 * i, 15 + 6 * i)), s, b)
            for i, (s, b) in enumerate((index.sole_site[f], index.foot_body[f]) for f in FEET)
        ]
        self._foot_bodies = [index.foot_body[f] for f in FEET]
        self._swing_scale = np.repeat(np.sqrt([w.swing_pos, w.swing_rot]), 3)[:, None]  # (6, 1)
        self._swing_w = self._swing_scale[:, 0].tolist()  # (6,) the same, Python floats
        self._post = np.zeros(len(act))  # (nu,)
        self._kd_w = np.zeros(nv)  # (nv,) w k_d of the pelvis' and the posture's rows
        self._kd_w[3:6] = w.pelvis * self.config.gains.pelvis[1]
        self._kd_w[act] = w.posture * self.config.gains.posture[1]
        self._kd_term = np.zeros(nv)  # (nv,)
        # The trunk's orientation rows, when the trunk is not the base (_trunk_task).
        self._trunk = None if index.trunk_body == index.root_body else index.trunk_body
        self._trunk_jac = np.zeros((3, nv))  # (3, nv) its angular Jacobian J_ω
        self._trunk_jac_dot = np.zeros((3, nv))  # (3, nv) J̇_ω
        self._cm_t = np.zeros(3)  # (3,) CM rows' weighted targets
        self.last_tau = np.zeros(model.nu)  # (nu,)
        self.fallbacks = 0
        self.last_status = "ok"
        self.mass_scale = 1.0
        self._forced_failures = 0
        self._templates: dict[tuple[str, ...], _Template] = {}
        mu = self.config.mu
        # Per corner (fx, fy, fz): ±fx ± fy − μfz ≤ 0 and −fz ≤ 0, the pyramid whose edges
        # are n ± μ t₁, n ± μ t₂: MuJoCo's pyramidal cone (condim 3), inscribed in the true
        # cone |f_t| ≤ μ f_z. On flat ground the world frame is the contact frame, so this is
        # constant.
        self._pyramid = np.array(
            [
                [1.0, 1.0, -mu],
                [1.0, -1.0, -mu],
                [-1.0, 1.0, -mu],
                [-1.0, -1.0, -mu],
                [0.0, 0.0, -1.0],
            ]
        )  # (5, 3)

    def _trunk_task(self, data: mujoco.MjData, command: WbcCommand, tpl: _Template) -> None:
        """Add the trunk's orientation rows to this tick's cost (the trunk is not the base).

        The pelvis task holds the floating base upright. On the home biped and the
        Booster T1 the base is the trunk (``BipedIndex.trunk_body``, the heaviest body);
        on a robot whose light pelvis carries a heavy torso on a waist (a G1, Heron in
        ``tests/robots``) only the posture task's small weight would hold the torso, and
        the QP throws it about for the CM: Heron's chest pitched 0.75, rolled 0.49 and
        yawed 0.80 rad (its stops) braking at the final stop. So the trunk gets the
        pelvis' task, weight and gains, on its world angular acceleration:

            w ‖J_ω q̈ + J̇_ω q̇ − α‖²,  α = −k_p e − k_d J_ω q̇,

        e the trunk's rotation vector from upright (rolled by ``base_roll`` as the
        base's), J_ω its angular Jacobian: ``P_q̈ += w J_ωᵀ J_ω``, ``q_q̈ −= w J_ωᵀ (α −
        J̇_ω q̇)``. Without a swing foot the q̈ block is the constant diagonal, rewritten
        here with the trunk's ``Jᵀ J`` on it.
        """
        m, trunk, jac, dot = self.model, self._trunk, self._trunk_jac, self._trunk_jac_dot
        w, (kp, kd) = self.config.weights.pelvis, self.config.gains.pelvis
        mujoco.mj_jacBody(m, data, None, jac, trunk)
        mujoco.mj_jacDot(m, data, None, dot, data.xipos[trunk], trunk)
        e = _upright_error(data.xquat[trunk].tolist(), command.base_roll)
        alpha = -kp * np.array(e) - kd * (jac @ data.qvel) - dot @ data.qvel  # α − J̇ q̇
        if tpl.swing:
            tpl.P_q += w * (jac.T @ jac)
        else:
            np.matmul(jac.T, jac, out=tpl.P_q)
            tpl.P_q *= w
            tpl.P_q_diag += tpl.qq_diag
        tpl.q[: m.nv] -= w * (jac.T @ alpha)

    def set_fz_min(self, newtons: float) -> None:
        """Set the least normal force per stance corner [N] (``WbcConfig.fz_min``)."""
        self.config = replace(self.config, fz_min=float(newtons))
        self._templates.clear()  # the pyramids' bounds are in the per-support templates

    def force_failures(self, n: int) -> None:
        """Make the next ``n`` solves (ticks) fail, to exercise the fallback path."""
        self._forced_failures = int(n)

    def build(
        self, data: mujoco.MjData, command: WbcCommand, com: np.ndarray, com_vel: np.ndarray
    ) -> WbcProblem:
        """Build this tick's QP from data whose kinematics and velocities are current.

        The cost ``Σ_k w_k ‖A_k x − b_k‖² + reg`` is assembled as ``P = Σ w_k A_kᵀ A_k +
        reg``, ``q = −Σ w_k A_kᵀ b_k`` block by block. No task couples q̈ and f, so ``P``
        is block diagonal. The CM rows (over the forces), the posture rows (unit rows on
        the actuated dofs) and the pelvis rows (``R`` on the angular dofs, ``RᵀR = I``)
        give constant blocks, cached with the support mode; only the swing soles' ``Jᵀ J``
        and the angular momentum's ``Bᵀ B`` change per tick. Since the pelvis' rotation
        vector e is the axis of its rotation R, ``Rᵀ e = e`` and the pelvis' cost vector
        ``−w Rᵀ α`` with ``α = −k_p e − k_d R q̇_ω`` is ``w (k_p e + k_d q̇_ω)``.

        Args:
            data: MuJoCo data after ``mj_step1``.
            command: task targets.
            com: CM position [m], shape (3,).
            com_vel: CM velocity [m/s], shape (3,).

        Returns:
            The problem (in the controller's buffers: solve it before the next build).
        """
        t0 = time.perf_counter()
        m, idx, cfg = self.model, self.index, self.config
        w, g = cfg.weights, cfg.gains
        qvel = data.qvel
        stance = command.stance
        tpl = self._template(stance)
        C, up, lo, s, nv = tpl.C, tpl.upper, tpl.lower, tpl.n_eq - 6, m.nv
        M, h, K, k_m = self._M, self._h, self._K, self.mass_scale
        mujoco.mj_fullM(m, data, M)
        if k_m != 1.0:  # links k times heavier: M (below) and the bias forces scale by k
            np.multiply(data.qfrc_bias, k_m, out=h)
            h -= data.qfrc_passive
        else:
            np.subtract(data.qfrc_bias, data.qfrc_passive, out=h)
        for row, site in zip(tpl.jc_rows, tpl.sites, strict=True):
            mujoco.mj_jacSite(m, data, row, None, site)
        # Sole Jacobians J (rows 6 i) and J̇ (rows 12 + 6 i) of foot i; v = (J q̇, J̇ q̇).
        for (jp, jr, dp, dr), site, body in self._sole_views:
            mujoco.mj_jacSite(m, data, jp, jr, site)
            mujoco.mj_jacDot(m, data, dp, dr, data.site_xpos[site], body)
        v = np.matmul(K, qvel, out=self._v)

        # Stance soles still: J_s q̈ = −J̇_s q̇ − k_v J_s q̇ (equalities, first).
        C[:s, :nv] = K[tpl.stance]
        np.matmul(tpl.stance_rhs, v, out=up[:s])  # −k_v (J q̇)_s − (J̇ q̇)_s in one product
        lo[:s] = up[:s]
        # One block of rows on the base and actuated dofs: (M, −J_cᵀ) x, with the bounds
        # −h_b (floating base, equalities) and ±τ_lim − h_a (torques, two-sided).
        r1 = s + len(self._mt_lo)
        if k_m != 1.0:
            np.multiply(M[self._mt], k_m, out=C[s:r1, :nv])
        else:
            C[s:r1, :nv] = M[self._mt]
        np.negative(tpl.jc[:, self._mt].T, out=C[s:r1, nv:])
        hb = h[self._mt]
        np.subtract(self._mt_up, hb, out=up[s:r1])
        np.subtract(self._mt_lo, hb, out=lo[s:r1])
        n_rows = self._joint_limit_rows(data, tpl)

        # Costs. The q̈ block: the swing soles' Jᵀ J (if any) on the constant part.
        P, q = tpl.P, tpl.q
        qq = q[:nv]
        for r in tpl.swing:
            jw = np.multiply(K[r : r + 6], self._swing_scale, out=tpl.jw)  # (6, nv): sqrt(w) J
            np.matmul(jw.T, jw, out=tpl.P_q)
            tpl.P_q_diag += tpl.qq_diag  # the constant part is diagonal
            # Target a − J̇ q̇ with a = (asked, −k_p e − k_d ω), weighted and negated:
            # −sqrt(w) (…), on Python floats (six entries: numpy calls cost more).
            foot = r // 6
            acc = command.swing_acc.get(FEET[foot])
            ax, ay, az = (0.0, 0.0, 0.0) if acc is None else (float(a) for a in acc)
            ex, ey, ez = _rotation_vector(data.xquat[self._foot_bodies[foot]].tolist())
            kp, kd = -g.foot_rot[0], g.foot_rot[1]
            om, jd, sw = v[r + 3 : r + 6].tolist(), v[12 + r : 18 + r].tolist(), self._swing_w
            tpl.tw[:] = (
                -((ax - jd[0]) * sw[0]),
                -((ay - jd[1]) * sw[1]),
                -((az - jd[2]) * sw[2]),
                -((kp * ex - kd * om[0] - jd[3]) * sw[3]),
                -((kp * ey - kd * om[1] - jd[4]) * sw[4]),
                -((kp * ez - kd * om[2] - jd[5]) * sw[5]),
            )
            np.matmul(tpl.tw, jw, out=qq)
        # Pelvis q = w (k_p e + k_d q̇_ω) (see above); posture towards the keyframe:
        # q = −w (k_p (q_0 − q) − k_d q̇) on the actuated dofs.
        # The k_d terms of both in one product with a weight per dof (0 on the base's
        # linear dofs).
        root = idx.root_body
        if tpl.swing:
            qq += np.multiply(qvel, self._kd_w, out=self._kd_term)
        else:
            np.multiply(qvel, self._kd_w, out=qq)
        kp = w.pelvis * g.pelvis[0]
        ex, ey, ez = _upright_error(data.xquat[root].tolist(), command.base_roll)
        qq[3] += kp * ex
        qq[4] += kp * ey
        qq[5] += kp * ez
        post = np.subtract(data.qpos[self._q_ix], self._nominal_q, out=self._post)
        post *= w.posture * g.posture[0]
        qq[self._act_ix] += post
        if self._trunk is not None:
            self._trunk_task(data, command, tpl)
        # The force block. m c̈ = Σ f + m g ⇒ Σ f / m = k (c̈ − g) for a mass k m: the SISO
        # channels enter here; q_f = −w_i t_i k / m on every corner's component i.
        # Centroidal angular momentum: L̇ = Σ (p_i − c) × f_i = B f, asked to be −k_L L.
        np.subtract(data.site_xpos[tpl.sites_ix], com, out=tpl.arm)  # (nc, 3) p_i − c
        B = tpl.B  # (3, 3 nc), scaled by sqrt(w_L)
        np.matmul(tpl.cross, tpl.arm_flat, out=tpl.B_flat)
        pff = np.matmul(B.T, B, out=tpl.P_f)
        pff += tpl.P_ff
        # L about the CM: MuJoCo's subtree angular momentum of the root, the product of
        # mj_angmomMat with q̇ at a fifth of its cost.
        mujoco.mj_subtreeVel(m, data)
        qf = np.matmul(data.subtree_angmom[root], B, out=tpl.q_f)
        qf *= g.angmom * math.sqrt(w.angmom) * k_m
        zdd = g.cm_z[0] * (command.cm_height - com[2]) - g.cm_z[1] * com_vel[2]
        cm_t, c = self._cm_t, -k_m / idx.mass
        cm_t[0] = c * tpl.w_cm[0] * command.cm_acc[0]
        cm_t[1] = c * tpl.w_cm[1] * command.cm_acc[1]
        cm_t[2] = c * w.cm_z * (zdd + GRAVITY)
        tpl.q_f3 += cm_t
        views = tpl.views
        if n_rows != tpl.joint_row:
            views = (C[:n_rows], up[:n_rows], lo[:n_rows], tpl.sense[:n_rows])
        return WbcProblem(
            P=P,
            q=q,
            C=views[0],
            upper=views[1],
            lower=views[2],
            sense=views[3],
            n_eq=tpl.n_eq,
            tau_row=tpl.tau_row,
            tau_offset=h[self._act_ix],
            nv=nv,
            stance=stance,
            build_time=time.perf_counter() - t0,
        )

    def _joint_limit_rows(self, data: mujoco.MjData, tpl: _Template) -> int:
        """Write ``q + q̇ T + q̈ T²/2 ≤ q_max − margin`` (and the lower twin) near limits.

        Solved for q̈: ``q̈ ≤ 2 (q_max − margin − q − q̇ T) / T²``, the bound capped at
        ``−joint_acc_cap`` so that it never asks for the impossible. Rows go after the
        pyramids in the template's buffers.

        Returns:
            The number of rows of the problem.
        """
        cfg = self.config
        T = cfg.joint_horizon
        j0 = tpl.joint_row
        C, bound = tpl.C, tpl.upper
        for r, col in enumerate(tpl.joint_cols):  # clear last tick's rows (one entry each)
            C[j0 + r, col] = 0.0
        q, qd = data.qpos[self._q_ix].tolist(), data.qvel[self._act_ix].tolist()
        upper: list[tuple[int, float]] = []
        lower: list[tuple[int, float]] = []
        for i, (hi, lo) in enumerate(self._zones):
            p = qd[i] * T + q[i]  # q + q̇ T [rad]
            if p > hi:
                upper.append((i, p))
            if p < lo:
                lower.append((i, p))
        cols: list[int] = []
        tpl.joint_cols = cols
        if not (upper or lower):
            return j0
        T2, cap, targets, act = T**2, -cfg.joint_acc_cap, self._limit_targets, self._act_cols
        row = j0
        for i, p in upper:  # q̈_i ≤ max(2 (q_max − margin − p) / T², −cap)
            col = act[i]
            C[row, col] = 1.0
            bound[row] = max(2.0 * (targets[i][0] - p) / T2, cap)
            cols.append(col)
            row += 1
        for i, p in lower:  # −q̈_i ≤ max(−2 (q_min + margin − p) / T², −cap)
            col = act[i]
            C[row, col] = -1.0
            bound[row] = max(-2.0 * (targets[i][1] - p) / T2, cap)
            cols.append(col)
            row += 1
        return row

    def _template(self, stance: tuple[str, ...]) -> _Template:
        """The QP's buffers for a support mode, with what it fixes filled (cached)."""
        tpl = self._templates.get(stance)
        if tpl is not None:
            return tpl
        idx, w = self.index, self.config.weights
        nv, nu = self.model.nv, len(self._act)
        sites = tuple(s for f in stance for s in idx.corner_sites[f])
        nc = len(sites)
        nx = nv + 3 * nc
        n_eq = 6 * len(stance) + 6
        fric = n_eq + nu
        joint_row = fric + 5 * nc
        m_max = joint_row + nu  # a joint is near one limit at a time
        C = np.zeros((m_max, nx))
        for k in range(nc):
            C[fric + 5 * k : fric + 5 * k + 5, nv + 3 * k : nv + 3 * k + 3] = self._pyramid
        upper = np.zeros(m_max)
        lower = np.full(m_max, -1e30)  # one-sided rows: no lower bound
        upper[fric + 4 : joint_row : 5] = -self.config.fz_min  # −fz ≤ −fz_min
        sense = np.zeros(m_max, dtype=np.intc)
        sense[:n_eq] = 5  # DAQP: active and immutable, an equality
        # Constant blocks of P: Σf/m rows (CM) and the force regularization; w·I on the
        # pelvis' angular dofs (RᵀR = I), w on the posture rows and the q̈ regularization.
        sum_f = np.tile(np.eye(3), nc) / idx.mass  # (3, 3 nc): Σ f / m
        w_cm = cm_weights(w, stance)
        wcm = np.array([*w_cm, w.cm_z])
        P_ff = sum_f.T @ (wcm[:, None] * sum_f) + w.force_reg * np.eye(3 * nc)
        diag = np.full(nv, w.qdd_reg)
        diag[3:6] += w.pelvis
        diag[self._act] += w.posture
        P = np.zeros((nx, nx))
        P[:nv, :nv] = np.diag(diag)
        rows = np.concatenate([np.arange(6) + 6 * FEET.index(f) for f in stance])  # of K
        contiguous = np.array_equal(rows, np.arange(rows[0], rows[0] + rows.size))
        stance_rhs = np.zeros((rows.size, 2 * _J_ROWS))
        stance_rhs[range(rows.size), rows] = -self.config.gains.stance_vel
        stance_rhs[range(rows.size), _J_ROWS + rows] = -1.0
        # [r]× as a map of r: ([r]×)_ab = −ε_abc r_c, per corner, times sqrt(w_L).
        cross = np.zeros((3, nc, 3, nc, 3))
        for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):  # ε_abc = 1, ε_acb = −1
            cross[a, range(nc), b, range(nc), c] = -1.0
            cross[a, range(nc), c, range(nc), b] = 1.0
        jc = np.zeros((3 * nc, nv))
        q = np.zeros(nx)
        arm, B = np.zeros((nc, 3)), np.zeros((3, 3 * nc))
        consecutive = sites == tuple(range(sites[0], sites[0] + nc))
        tpl = _Template(
            sites=sites,
            sites_ix=slice(sites[0], sites[0] + nc) if consecutive else np.array(sites, dtype=int),
            swing=tuple(6 * i for i, f in enumerate(FEET) if f not in stance),
            nc=nc,
            nx=nx,
            n_eq=n_eq,
            tau_row=n_eq,
            joint_row=joint_row,
            C=C,
            upper=upper,
            lower=lower,
            sense=sense,
            P=P,
            P_q=P[:nv, :nv],
            P_q_diag=P.reshape(-1)[: nv * (nx + 1) : nx + 1],
            P_f=P[nv:, nv:],
            qq_diag=diag,
            P_ff=P_ff,
            q=q,
            q_f=q[nv:],
            q_f3=q[nv:].reshape(nc, 3),
            jc=jc,
            jc_rows=[jc[3 * k : 3 * k + 3] for k in range(nc)],
            stance=slice(rows[0], rows[-1] + 1) if contiguous else rows,
            stance_rhs=stance_rhs,
            cross=math.sqrt(w.angmom) * cross.reshape(9 * nc, 3 * nc),
            arm=arm,
            arm_flat=arm.reshape(-1),
            B=B,
            B_flat=B.reshape(-1),
            jw=np.zeros((6, nv)),
            tw=np.zeros(6),
            views=(C[:joint_row], upper[:joint_row], lower[:joint_row], sense[:joint_row]),
            w_cm=w_cm,
        )
        self._templates[stance] = tpl
        return tpl

    def solve(self, problem: WbcProblem) -> WbcSolution:
        """Solve a built problem; on failure hold the last torques and count it.

        DAQP is called directly on the two-sided form; other backends get the one-sided
        form through qpsolvers (sparse matrices for the sparse ones).

        Args:
            problem: from :meth:`build`.

        Returns:
            The solution (``found`` is ``False`` on the fallback path).
        """
        t0 = time.perf_counter()
        reason = ""
        x: np.ndarray | None = None
        solver = self.config.solver
        if self._forced_failures > 0:
            self._forced_failures -= 1
            reason = "forced failure (test hook)"
        else:
            try:
                if solver == "daqp":
                    xd, _, flag, _ = daqp.solve(
                        problem.P, problem.q, problem.C, problem.upper, problem.lower, problem.sense
                    )
                    # x·x is finite only if every entry is (an overflow also counts).
                    if flag > 0 and math.isfinite(float(np.dot(xd, xd))):
                        x = xd
                else:
                    x = self._solve_qpsolvers(problem)
                if x is None:
                    reason = f"{solver} found no solution"
            # Any backend error (bad status, numerical trouble) must not stop the robot:
            # the fallback below is the defined behaviour, and the reason is reported.
            except Exception as exc:  # noqa: BLE001
                reason = f"{solver} raised {type(exc).__name__}: {exc}"
        solve_time = time.perf_counter() - t0
        tau_max = self.index.tau_max
        if x is None:
            self.fallbacks += 1
            self.last_status = reason
            return WbcSolution(
                found=False,
                tau=self.last_tau.copy(),
                qdd=np.zeros(problem.nv),
                forces=np.zeros((0, 3)),
                status=reason,
                torque_ratio=float(np.max(np.abs(self.last_tau) / tau_max)),
                build_time=problem.build_time,
                solve_time=solve_time,
            )
        t, nu = problem.tau_row, len(problem.tau_offset)
        tau = np.matmul(problem.C[t : t + nu], x)
        tau += problem.tau_offset
        abs_tau = np.abs(tau, out=self._abs_tau)
        abs_tau *= self._inv_tau_max
        ratio = max(abs_tau.tolist())  # a list's max beats a numpy reduction on 12 values
        # The QP keeps |τ| ≤ margin·τ_max; clipping only guards against solver tolerance.
        if ratio > 1.0:
            np.clip(tau, -tau_max, tau_max, out=tau)
        self.last_tau = tau
        self.last_status = "ok"
        return WbcSolution(
            found=True,
            tau=tau.copy(),
            qdd=x[: problem.nv],
            forces=x[problem.nv :].reshape(-1, 3),
            status="ok",
            torque_ratio=ratio,
            build_time=problem.build_time,
            solve_time=solve_time,
        )

    def _solve_qpsolvers(self, problem: WbcProblem) -> np.ndarray | None:
        """Solve the one-sided form through qpsolvers; None when no solution."""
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
            qp = qpsolvers.Problem(problem.P, problem.q, problem.G, problem.h, problem.A, problem.b)
        sol = qpsolvers.solve_problem(qp, solver=self.config.solver)
        if sol.found and sol.x is not None and np.all(np.isfinite(sol.x)):
            return np.asarray(sol.x)
        return None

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
