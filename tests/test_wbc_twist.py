"""The twist rows: a waist's yaw wound against the hip yaws is braked before their stops.

docs/robots.md, "The waist's twist": the T1's QP winds its ``Waist`` yaw while both hip
yaws turn back, to the hip yaws' stops within one step. The twist ``z = (a_h h − a_w w)/2``
of each leg gets a predictive limit row over both joints (``Twist``, ``twists``).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import CompiledPlans

from chekhov_run.plants.biped.model import BipedIndex, load_model
from chekhov_run.plants.biped.plant import BipedPlant
from chekhov_run.plants.biped.wbc import WbcCommand, WholeBodyController, twists


@pytest.fixture(scope="module")
def t1(menagerie_t1: Path) -> BipedPlant:
    from chekhov_run.plants.biped.loading import load_robot

    return BipedPlant(robot=load_robot("booster_t1"))


def _actuator_names(model: mujoco.MjModel, index: BipedIndex, joints: tuple[int, ...]) -> list:
    return [model.joint(int(model.dof_jntid[index.actuated_dofs[i]])).name for i in joints]


def test_the_t1_has_one_twist_per_leg_its_hip_yaw_against_the_waist(t1: BipedPlant) -> None:
    model, index = t1.model, t1.index
    found = twists(model, index)
    assert [t.leg for t in found] == ["left", "right"]
    for twist, side in zip(found, ("Left", "Right"), strict=True):
        assert _actuator_names(model, index, twist.joints) == [f"{side}_Hip_Yaw", "Waist"]
        # Both axes along +z at `home`: z = (h − w) / 2, the hip yaw's range (±1 rad).
        assert twist.coefficients == (0.5, -0.5)
        assert (twist.lower, twist.upper) == pytest.approx((-1.0, 1.0))


def test_the_home_biped_has_no_waist_so_no_twist() -> None:
    model = load_model()
    index = BipedIndex.from_model(model)
    assert twists(model, index) == ()
    assert WholeBodyController(model, index).twists == ()


def _wound(plant: BipedPlant, twist: float, rate: float) -> mujoco.MjData:
    """The T1 at `home` with its waist turned by −twist and both hip yaws by +twist,
    winding on at ``rate`` [rad/s] each (the twist of both legs ``twist``, ``ż = rate``)."""
    model, index = plant.model, plant.index
    data = mujoco.MjData(model)
    data.qpos[:] = index.nominal_qpos
    for name, sign in (("Waist", -1.0), ("Left_Hip_Yaw", 1.0), ("Right_Hip_Yaw", 1.0)):
        joint = model.joint(name)
        data.qpos[joint.qposadr[0]] = sign * twist
        data.qvel[joint.dofadr[0]] = sign * rate
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)
    return data


def _left_twist_acc(
    plant: BipedPlant,
    wbc: WholeBodyController,
    data: mujoco.MjData,
    stance: tuple[str, ...] = ("left",),
) -> tuple[float, int, float]:
    """Solve one tick (on the left foot); return (the left twist's z̈, its rows, the bound)."""
    index = plant.index
    com = data.subtree_com[index.root_body].copy()
    vel = data.subtree_linvel[index.root_body].copy()
    problem = wbc.build(data, WbcCommand(stance, np.zeros(2), com[2]), com, vel)
    solution = wbc.solve(problem)
    assert solution.found
    left = wbc.twists[0]
    dofs = np.asarray(index.actuated_dofs)[list(left.joints)]
    zdd = float(np.dot(left.coefficients, solution.qdd[dofs]))
    row = np.zeros(problem.C.shape[1])
    row[dofs] = left.coefficients
    hits = [r for r in range(len(problem.C)) if np.allclose(problem.C[r], row)]
    bound = problem.upper[hits[0]] if hits else np.inf
    return zdd, len(hits), bound


def test_a_twist_winding_towards_the_hip_yaws_stop_gets_a_row_that_brakes_it(
    t1: BipedPlant,
) -> None:
    """Twist 0.7 rad winding at 2 rad/s, on the left foot, with a posture target past the
    stop (the waist at −1.5, the hip yaws at +1.5 rad) that winds it on as the walk's
    tasks do: its prediction 0.7 + 2 T is past the zone, so the row over the hip yaw and
    the waist appears and binds: the QP's z̈ is the row's bound, which keeps
    z + ż T + z̈ T²/2 at the hip yaw's stop less the margin. Without it (a zone past the
    stop: the row never appears; no joint row either) the same tick winds harder."""
    model, index = t1.model, t1.index
    target = index.nominal_qpos.copy()
    for name, sign in (("Waist", -1.0), ("Left_Hip_Yaw", 1.0), ("Right_Hip_Yaw", 1.0)):
        target[model.joint(name).qposadr[0]] = sign * 1.5
    winding = replace(index, nominal_qpos=target)
    cfg = t1.controller.config
    data = _wound(t1, 0.7, 2.0)
    zdd, rows, bound = _left_twist_acc(t1, WholeBodyController(model, winding, cfg), data)
    T = cfg.twist_horizon
    assert rows == 1
    assert bound == pytest.approx(max(2 * (1.0 - cfg.twist_margin - 0.7 - 2.0 * T) / T**2, -50))
    assert zdd == pytest.approx(bound, abs=1e-6)  # the row binds
    assert 0.7 + 2.0 * T + zdd * T**2 / 2 == pytest.approx(1.0 - cfg.twist_margin)
    unbraked = WholeBodyController(model, winding, replace(cfg, twist_zone=-1.0, joint_zone=0.0))
    free_zdd, free_rows, _ = _left_twist_acc(t1, unbraked, data)
    assert free_rows == 0
    assert free_zdd > bound + 1.0


def test_far_from_the_stops_or_on_the_swing_leg_there_is_no_twist_row(t1: BipedPlant) -> None:
    wbc = WholeBodyController(t1.model, t1.index, t1.controller.config)
    _, rows, _ = _left_twist_acc(t1, wbc, _wound(t1, 0.1, 0.0))
    assert rows == 0
    _, rows, _ = _left_twist_acc(t1, wbc, _wound(t1, 0.7, 2.0), stance=("right",))
    assert rows == 0  # the left leg swings: its twist is the waist carrying its hip


@pytest.mark.slow
def test_the_t1_walks_a_trial_its_waist_twist_aborted(
    menagerie_t1: Path, compiled_plans: CompiledPlans
) -> None:
    """Campaign seed 424242's run 61 (mass ×1.001, trunk CM offset (−9.4, −8.8, −6.5) mm,
    friction 0.85), undisturbed: without the twist rows the waist winds the stance hip yaw
    onto its stop and the walk aborts at 4.07 s, `single_4_cm_y` (docs/robots.md, "The
    waist's twist"); with them it walks all ten steps."""
    from chekhov_campaign.biped import biped_trials, build_biped
    from chekhov_run.dispatch.config import PRESETS
    from chekhov_run.dispatch.dispatcher import Dispatcher

    qcp = compiled_plans.load("t1-walk-10-steps")
    trial = biped_trials(62, 424242)[61]
    assert trial.model_error is not None
    plant, origin = build_biped(qcp, trial.model_error, "booster_t1")
    report = Dispatcher(qcp, plant, PRESETS["biped"], origin=origin).run()
    assert report.succeeded, report.abort
