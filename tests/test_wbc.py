"""Tests of the whole-body QP: its structure, the physics its solution obeys, the fallback."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from chekhov_run.plants.biped.model import BipedIndex, Sensor, load_model
from chekhov_run.plants.biped.wbc import (
    GRAVITY,
    WbcCommand,
    WbcConfig,
    WholeBodyController,
    rotation_error,
)


@pytest.fixture
def standing() -> tuple[mujoco.MjModel, mujoco.MjData, BipedIndex]:
    model = load_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    return model, data, BipedIndex.from_model(model)


def _command(stance: tuple[str, ...], acc: tuple[float, float], height: float) -> WbcCommand:
    return WbcCommand(stance=stance, cm_acc=np.array(acc), cm_height=height)


def test_model_is_a_40_kg_biped_with_12_torque_motors(standing) -> None:
    model, data, index = standing
    assert index.mass == pytest.approx(40.0, abs=0.5)
    assert (model.nq, model.nv, model.nu) == (19, 18, 12)
    assert model.opt.timestep == 0.001
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    hip = data.xpos[model.body("l_thigh").id]
    ankle = data.xpos[model.body("l_ankle").id]
    assert np.linalg.norm(hip - ankle) == pytest.approx(0.8 * np.cos(0.35), abs=1e-6)
    assert np.all(index.tau_max >= 60.0)
    assert np.all(model.dof_damping[6:] > 0.0) and np.all(model.dof_armature[6:] > 0.0)


def test_double_support_qp_has_42_variables_18_equalities_64_inequalities(standing) -> None:
    model, data, index = standing
    wbc = WholeBodyController(model, index)
    sensor = Sensor(model, index)
    meas = sensor.measure(data)
    problem = wbc.build(
        data, _command(("left", "right"), (0.0, 0.0), meas.com[2]), meas.com, meas.com_vel
    )
    assert problem.n_variables == 42
    assert problem.A.shape == (18, 42)
    assert problem.G.shape == (64, 42)
    single = wbc.build(data, _command(("left",), (0.0, 0.0), meas.com[2]), meas.com, meas.com_vel)
    assert (single.n_variables, single.A.shape[0], single.G.shape[0]) == (30, 12, 44)


@pytest.mark.parametrize("solver", ["daqp", "quadprog", "clarabel"])
def test_solution_obeys_dynamics_friction_and_torque_limits(standing, solver: str) -> None:
    model, data, index = standing
    wbc = WholeBodyController(model, index, WbcConfig(solver=solver))
    meas = Sensor(model, index).measure(data)
    acc = (0.3, -0.5)
    sol = wbc.step(data, _command(("left", "right"), acc, meas.com[2]), meas.com, meas.com_vel)
    assert sol.found, sol.status
    forces = sol.forces  # (8, 3)
    mu = wbc.config.mu
    assert np.all(forces[:, 2] >= wbc.config.fz_min - 1e-6)
    assert np.all(np.abs(forces[:, :2]) <= mu * forces[:, 2:3] + 1e-6)
    # m c̈ = Σ f + m g: the horizontal CM acceleration asked for is delivered by the forces.
    total = forces.sum(axis=0)
    # A weighted task, traded against the others: delivered to within 2 %.
    assert total[:2] / index.mass == pytest.approx(acc, rel=0.02)
    assert total[2] == pytest.approx(index.mass * GRAVITY, rel=1e-3)
    assert np.all(np.abs(sol.tau) <= wbc.config.torque_margin * index.tau_max + 1e-6)
    # Apply q̈ and τ to the full dynamics: M q̈ + h = S τ + J_cᵀ f holds row by row.
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    h = data.qfrc_bias - data.qfrc_passive
    jc = np.zeros((3, model.nv))
    contact = np.zeros(model.nv)
    sites = [s for f in ("left", "right") for s in index.corner_sites[f]]
    for k, site in enumerate(sites):
        mujoco.mj_jacSite(model, data, jc, None, site)
        contact += jc.T @ forces[k]
    actuated = np.zeros(model.nv)
    actuated[index.actuated_dofs] = sol.tau
    assert M @ sol.qdd + h == pytest.approx(actuated + contact, abs=1e-4)


def test_an_infeasible_qp_falls_back_without_raising(standing) -> None:
    model, data, index = standing
    # A negative friction coefficient contradicts f_z ≥ f_min: no force is admissible.
    wbc = WholeBodyController(model, index, WbcConfig(mu=-1.0))
    wbc.last_tau = np.full(model.nu, 1.5)
    meas = Sensor(model, index).measure(data)
    sol = wbc.step(
        data, _command(("left", "right"), (0.0, 0.0), meas.com[2]), meas.com, meas.com_vel
    )
    assert not sol.found
    assert sol.status == "daqp found no solution"
    assert np.array_equal(sol.tau, np.full(model.nu, 1.5))
    assert wbc.fallbacks == 1


def test_an_unknown_backend_is_a_fallback_with_the_reason(standing) -> None:
    model, data, index = standing
    wbc = WholeBodyController(model, index, WbcConfig(solver="nosuchsolver"))
    meas = Sensor(model, index).measure(data)
    sol = wbc.step(
        data, _command(("left", "right"), (0.0, 0.0), meas.com[2]), meas.com, meas.com_vel
    )
    assert not sol.found
    assert sol.status.startswith("nosuchsolver raised SolverNotFound")


def test_rotation_error_is_angle_times_axis() -> None:
    angle, axis = 0.3, np.array([0.0, 0.6, 0.8])
    quat = np.concatenate(([np.cos(angle / 2)], np.sin(angle / 2) * axis))
    assert rotation_error(quat) == pytest.approx(angle * axis)
    assert rotation_error(-quat) == pytest.approx(angle * axis)
    assert rotation_error([1.0, 0.0, 0.0, 0.0]) == pytest.approx(np.zeros(3))


def test_joint_limit_rows_appear_only_near_a_limit(standing) -> None:
    model, data, index = standing
    wbc = WholeBodyController(model, index)
    sensor = Sensor(model, index)
    knee = model.joint("l_knee")
    data.qpos[knee.qposadr[0]] = 0.05  # 0.05 [rad] from the straight-knee limit
    mujoco.mj_forward(model, data)
    meas = sensor.measure(data)
    command = _command(("left", "right"), (0.0, 0.0), meas.com[2])
    problem = wbc.build(data, command, meas.com, meas.com_vel)
    assert problem.G.shape == (65, 42)
    row = problem.G[-1]
    assert row[knee.dofadr[0]] == -1.0 and np.count_nonzero(row) == 1
    # −q̈ ≤ −2 (q_min + margin − q − q̇ T) / T² = −2 (0 + 0.02 − 0.05) / 0.1² = 6.
    assert problem.h[-1] == pytest.approx(6.0)
    # Rushing at the limit (q̇ = −5 [rad/s]) would ask for 94 [rad/s²]: capped at 50.
    data.qvel[knee.dofadr[0]] = -5.0
    mujoco.mj_forward(model, data)
    meas = sensor.measure(data)
    problem = wbc.build(data, command, meas.com, meas.com_vel)
    assert problem.h[-1] == pytest.approx(-50.0)
    sol = wbc.solve(problem)
    assert sol.found, sol.status
    assert sol.qdd[knee.dofadr[0]] >= 50.0 - 1e-6
