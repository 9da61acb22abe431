"""The controller's torques equal a straightforward build of the QP, on recorded problems.

The problems are recorded from a short simulation of the biped standing, swaying over its
left foot, lifting the right one and swinging it forward (and a few with a knee near its
limit, so that joint-limit rows appear). The reference below writes the QP of the module
docstring term by term over ``x = (q̈, f)``, with the equalities as equalities, and solves
it with DAQP; the controller under test may build and solve it any way it likes.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import daqp
import mujoco
import numpy as np
import pytest

from chekhov_run.plants.biped.model import FEET
from chekhov_run.plants.biped.plant import BipedPlant
from chekhov_run.plants.biped.wbc import (
    GRAVITY,
    WbcCommand,
    WholeBodyController,
    rotation_error,
)

#: Torques must agree to this fraction of the problem's largest torque.
RTOL = 1e-6


class ReferenceQP(NamedTuple):
    """The QP written out plainly over ``x = (q̈, f)``, block by block.

    ``stance_eq``/``stance_rhs``: the still soles' rows, one (6, nx) block per stance foot;
    ``base_eq``/``base_rhs``: the floating base's; ``G x ≤ h`` with the rows pyramids,
    torques, negated torques, joint limits (``joint_rows`` of them, last).
    """

    P: np.ndarray
    q: np.ndarray
    stance_eq: list[np.ndarray]
    stance_rhs: list[np.ndarray]
    base_eq: np.ndarray
    base_rhs: np.ndarray
    G: np.ndarray
    h: np.ndarray
    joint_rows: int
    tau_rows: np.ndarray
    h_act: np.ndarray


def reference_tau(
    wbc: WholeBodyController,
    data: mujoco.MjData,
    cmd: WbcCommand,
    com: np.ndarray,
    com_vel: np.ndarray,
) -> np.ndarray:
    """The QP of the module docstring, written out plainly; its torques, clipped."""
    ref = reference_qp(wbc, data, cmd, com, com_vel)
    Aeq = np.vstack((ref.base_eq, *ref.stance_eq))
    beq = np.concatenate((ref.base_rhs, *ref.stance_rhs))
    C = np.vstack((Aeq, ref.G))
    upper = np.concatenate((beq, ref.h))
    lower = np.concatenate((beq, np.full(len(ref.h), -1e30)))
    sense = np.concatenate((np.full(len(beq), 5), np.zeros(len(ref.h)))).astype(np.intc)
    x, _, flag, _ = daqp.solve(ref.P, ref.q, C, upper, lower, sense)
    assert flag > 0
    tau = ref.tau_rows @ x + ref.h_act
    tau_max = wbc.index.tau_max
    return np.clip(tau, -tau_max, tau_max)


def reference_qp(
    wbc: WholeBodyController,
    data: mujoco.MjData,
    cmd: WbcCommand,
    com: np.ndarray,
    com_vel: np.ndarray,
) -> ReferenceQP:
    """The QP of the module docstring, term by term (base roll 0: upright target)."""
    assert cmd.base_roll == 0.0
    m, idx, cfg = wbc.model, wbc.index, wbc.config
    w, g = cfg.weights, cfg.gains
    k = wbc.mass_scale
    nv, qv = m.nv, data.qvel
    act = np.asarray(idx.actuated_dofs)
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(m, data, M)
    M *= k
    h = k * data.qfrc_bias - data.qfrc_passive
    sites = [s for f in cmd.stance for s in idx.corner_sites[f]]
    nc = len(sites)
    nx = nv + 3 * nc
    jc = np.zeros((3 * nc, nv))
    for i, s in enumerate(sites):
        mujoco.mj_jacSite(m, data, jc[3 * i : 3 * i + 3], None, s)
    jac, jdq = {}, {}
    for f in FEET:
        jp, jr, dp, dr = (np.zeros((3, nv)) for _ in range(4))
        site = idx.sole_site[f]
        mujoco.mj_jacSite(m, data, jp, jr, site)
        mujoco.mj_jacDot(m, data, dp, dr, data.site_xpos[site], idx.foot_body[f])
        jac[f], jdq[f] = np.vstack((jp, jr)), np.vstack((dp, dr)) @ qv

    # Equalities: floating base M_b q̈ + h_b = J_c,bᵀ f; still stance soles.
    base_eq, base_rhs = np.hstack((M[:6], -jc[:, :6].T)), -h[:6]
    stance_eq = [np.hstack((jac[f], np.zeros((6, 3 * nc)))) for f in cmd.stance]
    stance_rhs = [-jdq[f] - g.stance_vel * jac[f] @ qv for f in cmd.stance]
    # Inequalities G x ≤ h: pyramids, torque limits, joint-limit rows.
    mu = cfg.mu
    pyr = np.array([[1, 1, -mu], [1, -1, -mu], [-1, 1, -mu], [-1, -1, -mu], [0, 0, -1.0]])
    G = [np.hstack((np.zeros((5 * nc, nv)), np.kron(np.eye(nc), pyr)))]
    hh = [np.tile([0, 0, 0, 0, -cfg.fz_min], nc)]
    tau_rows = np.hstack((M[act], -jc[:, act].T))
    lim = cfg.torque_margin * idx.tau_max
    G += [tau_rows, -tau_rows]
    hh += [lim - h[act], lim + h[act]]
    T = cfg.joint_horizon
    jnt = m.dof_jntid[act]
    lo_q, hi_q = m.jnt_range[jnt, 0], m.jnt_range[jnt, 1]
    pred = data.qpos[m.jnt_qposadr[jnt]] + qv[act] * T
    for i, dof in enumerate(act):
        for sign, near, bound in (
            (1.0, pred[i] > hi_q[i] - cfg.joint_zone, hi_q[i] - cfg.joint_margin),
            (-1.0, pred[i] < lo_q[i] + cfg.joint_zone, lo_q[i] + cfg.joint_margin),
        ):
            if near:
                row = np.zeros(nx)
                row[dof] = sign
                G.append(row[None])
                hh.append([max(sign * 2.0 * (bound - pred[i]) / T**2, -cfg.joint_acc_cap)])

    # Costs Σ w_k ‖A_k x − b_k‖² as (weights, rows, targets).
    tasks = []
    sum_f = np.hstack((np.zeros((3, nv)), np.tile(np.eye(3), nc) / idx.mass))
    zdd = g.cm_z[0] * (cmd.cm_height - com[2]) - g.cm_z[1] * com_vel[2]
    cm_target = k * np.array([cmd.cm_acc[0], cmd.cm_acc[1], zdd + GRAVITY])
    single = len(cmd.stance) == 1 and w.cm_x_single is not None
    forward = w.cm_x_single if single else w.cm_xy  # single support: its own, when set
    tasks.append((np.array([forward, w.cm_xy, w.cm_z]), sum_f, cm_target))
    rot = data.xmat[idx.root_body].reshape(3, 3)
    pelvis = np.zeros((3, nx))
    pelvis[:, 3:6] = rot
    alpha = -g.pelvis[0] * rotation_error(data.xquat[idx.root_body]) - g.pelvis[1] * rot @ qv[3:6]
    tasks.append((np.full(3, w.pelvis), pelvis, alpha))
    posture = np.zeros((len(act), nx))
    posture[np.arange(len(act)), act] = 1.0
    q_nom = idx.nominal_qpos[m.jnt_qposadr[jnt]]
    post = g.posture[0] * (q_nom - data.qpos[m.jnt_qposadr[jnt]]) - g.posture[1] * qv[act]
    tasks.append((np.full(len(act), w.posture), posture, post))
    for f in FEET:
        if f in cmd.stance:
            continue
        acc = cmd.swing_acc.get(f, np.zeros(3))
        rot_err = rotation_error(data.xquat[idx.foot_body[f]])
        alpha_f = -g.foot_rot[0] * rot_err - g.foot_rot[1] * jac[f][3:] @ qv
        rows = np.hstack((jac[f], np.zeros((6, 3 * nc))))
        target = np.concatenate((acc, alpha_f)) - jdq[f]
        tasks.append((np.repeat([w.swing_pos, w.swing_rot], 3), rows, target))
    angmom = np.zeros((3, nv))
    mujoco.mj_angmomMat(m, data, angmom, idx.root_body)
    L = k * angmom @ qv
    B = np.zeros((3, nx))
    for i, s in enumerate(sites):
        r = data.site_xpos[s] - com
        B[:, nv + 3 * i : nv + 3 * i + 3] = [[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]]
    tasks.append((np.full(3, w.angmom), B, -g.angmom * L))
    P = np.diag(np.concatenate((np.full(nv, w.qdd_reg), np.full(3 * nc, w.force_reg))))
    q = np.zeros(nx)
    for wk, Ak, bk in tasks:
        P += Ak.T @ (wk[:, None] * Ak)
        q -= Ak.T @ (wk * bk)

    return ReferenceQP(
        P=P,
        q=q,
        stance_eq=stance_eq,
        stance_rhs=stance_rhs,
        base_eq=base_eq,
        base_rhs=base_rhs,
        G=np.vstack(G),
        h=np.concatenate(hh),
        joint_rows=len(G) - 3,
        tau_rows=tau_rows,
        h_act=h[act],
    )


@pytest.fixture(scope="module")
def recorded() -> list[tuple[np.ndarray, np.ndarray, WbcCommand, float]]:
    """(qpos, qvel, command, mass scale) every 7th tick of a sway, a lift and a swing."""
    plant = BipedPlant()
    ctrl = plant.controller
    build = ctrl.build
    out: list[tuple[np.ndarray, np.ndarray, WbcCommand, float]] = []
    ticks = [0]

    def recording(data, command, com, com_vel):  # type: ignore[no-untyped-def]
        ticks[0] += 1
        if ticks[0] % 7 == 0:
            out.append((data.qpos.copy(), data.qvel.copy(), command, ctrl.mass_scale))
        return build(data, command, com, com_vel)

    ctrl.build = recording  # type: ignore[method-assign]
    plant.set_setpoints("cm_y", plant.state("left_foot_y").y)
    plant.advance(0.6)
    x0 = plant.state("right_foot_x").y
    plant.set_support("left")
    plant.set_setpoints("right_foot_z", 0.05)
    plant.advance(0.2)
    plant.set_setpoints("right_foot_x", x0 + 0.2)
    plant.advance(0.2)
    assert not plant.fallen
    return out


def test_torques_equal_the_reference_on_recorded_problems(recorded) -> None:
    plant = BipedPlant()
    model, index = plant.model, plant.index
    wbc = WholeBodyController(model, index)
    ref = WholeBodyController(model, index)
    data = mujoco.MjData(model)
    knee = model.joint("l_knee")
    stances = set()
    worst = 0.0
    for i, (qpos, qvel, cmd, k) in enumerate(recorded):
        data.qpos[:], data.qvel[:] = qpos, qvel
        if i % 10 == 3:  # a knee near its straight limit: joint-limit rows
            data.qpos[knee.qposadr[0]] = 0.05
            data.qvel[knee.dofadr[0]] = -1.0
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        com = data.subtree_com[index.root_body].copy()
        com_vel = data.subtree_linvel[index.root_body].copy()
        wbc.mass_scale = ref.mass_scale = k
        sol = wbc.step(data, cmd, com, com_vel)
        assert sol.found, sol.status
        tau_ref = reference_tau(ref, data, cmd, com, com_vel)
        err = float(np.max(np.abs(sol.tau - tau_ref)) / np.max(np.abs(tau_ref)))
        worst = max(worst, err)
        assert err <= RTOL, (i, cmd.stance, err)
        stances.add(cmd.stance)
    assert stances == {("left", "right"), ("left",)}
    assert len(recorded) > 100
    assert any(k != 1.0 for *_, k in recorded)  # the mass estimate scaled the model
    print(f"worst relative torque difference {worst:.2e} over {len(recorded)} problems")


def _close(built: np.ndarray, ref: np.ndarray, what: str) -> None:
    """``built`` equals ``ref`` to 1e-12 of the block's largest entry (at least 1)."""
    assert built.shape == ref.shape, (what, built.shape, ref.shape)
    scale = max(1.0, float(np.max(np.abs(ref)))) if ref.size else 1.0
    err = float(np.max(np.abs(built - ref))) if ref.size else 0.0
    assert err <= 1e-12 * scale, (what, err, scale)


def _joint_rows_sorted(G: np.ndarray, h: np.ndarray, first: int) -> tuple[np.ndarray, np.ndarray]:
    """``(G, h)`` with the joint-limit rows (from ``first`` on) sorted by (column, sign)."""
    rows = G[first:]
    key = [(int(np.argmax(np.abs(r))), float(r[np.argmax(np.abs(r))])) for r in rows]
    order = first + np.array(sorted(range(len(rows)), key=key.__getitem__), dtype=int)
    keep = np.r_[0:first, order]
    return G[keep], h[keep]


def test_the_t1s_qp_is_the_plain_assembly_to_1e_12(menagerie_t1: Path) -> None:
    """On the T1's own model (23 joints, its limits), the controller's matrices and bounds
    equal the term-by-term assembly within 1e-12: both support modes, a swing sole with and
    without a target, joint-limit rows at upper and lower limits, then none, then rows at
    other joints (the rows of the ticks before must be cleared)."""
    from chekhov_run.plants.biped.loading import load_robot

    plant = BipedPlant(robot=load_robot("booster_t1"))
    model, index = plant.model, plant.index
    wbc = WholeBodyController(model, index, plant.controller.config)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(20)
    act = np.asarray(index.actuated_dofs)
    joints = model.dof_jntid[act]
    adr = model.jnt_qposadr[joints]
    lo, hi = model.jnt_range[joints, 0], model.jnt_range[joints, 1]
    near = {"upper": [], "lower": []}
    cases = [
        (("left", "right"), {}, True),
        (("left",), {"right": np.array([0.5, -0.2, 1.0])}, True),
        (("right",), {}, True),
        (("left", "right"), {}, False),  # no joint near a limit
        (("left",), {"right": np.array([-0.3, 0.1, -2.0])}, False),
        (("left", "right"), {}, True),  # other joints in the rows the first case wrote
        (("left",), {"right": np.array([0.2, 0.0, 0.3])}, True),
    ]
    for stance, swing_acc, at_limits in cases:
        data.qpos[:] = index.nominal_qpos
        data.qvel[:] = 0.3 * rng.standard_normal(model.nv)
        if at_limits:  # two joints at their upper limit, two at their lower one
            pick = rng.choice(len(act), 4, replace=False)
            data.qpos[adr[pick[:2]]] = hi[pick[:2]] - 0.01
            data.qpos[adr[pick[2:]]] = lo[pick[2:]] + 0.01
            data.qvel[act[pick]] = 0.0
        mujoco.mj_forward(model, data)
        mujoco.mj_subtreeVel(model, data)
        com = data.subtree_com[index.root_body].copy()
        com_vel = data.subtree_linvel[index.root_body].copy()
        wbc.mass_scale = 1.04
        cmd = WbcCommand(stance, np.array([0.3, -0.2]), com[2] + 0.01, swing_acc)
        problem = wbc.build(data, cmd, com, com_vel)
        ref = reference_qp(wbc, data, cmd, com, com_vel)
        _close(problem.P, ref.P, "P")
        _close(problem.q, ref.q, "q")
        n_stance = 6 * len(stance)
        _close(problem.A, np.vstack((*ref.stance_eq, ref.base_eq)), "equalities")
        _close(problem.b, np.concatenate((*ref.stance_rhs, ref.base_rhs)), "their bounds")
        # G x ≤ h: the controller's rows are torques, negated torques, pyramids, joints;
        # the reference's pyramids, torques, negated torques, joints. Joint rows (one ±1
        # each) in any order: sorted by (column, sign).
        nu, n_pyr = len(act), len(ref.h) - 2 * len(act) - ref.joint_rows
        built = _joint_rows_sorted(problem.G, problem.h, 2 * nu + n_pyr)
        order = np.r_[n_pyr : n_pyr + 2 * nu, 0:n_pyr]
        reference = _joint_rows_sorted(
            ref.G[np.r_[order, n_pyr + 2 * nu : len(ref.h)]],
            ref.h[np.r_[order, n_pyr + 2 * nu : len(ref.h)]],
            2 * nu + n_pyr,
        )
        _close(built[0], reference[0], "inequalities")
        _close(built[1], reference[1], "their bounds")
        assert (ref.joint_rows > 0) == at_limits
        assert problem.A.shape[0] == n_stance + 6
        for side, sign in (("upper", 1.0), ("lower", -1.0)):
            near[side].append(int(np.sum(problem.G[2 * nu + n_pyr :] == sign)))
    assert min(near["upper"][:3] + near["upper"][5:]) >= 2
    assert min(near["lower"][:3] + near["lower"][5:]) >= 2
