"""The waist: the joints between a robot's base and its legs' root, held by their own weight.

The T1's ``Waist`` yaw sits between its ``Trunk`` (the base) and the body both hips hang
from. At the legs' posture weight it is a free reaction wheel that the QP winds to the
hip yaws' range end (docs/robots.md, "The waist's twist"); ``WbcWeights.waist`` holds it.
The home biped's legs hang from its base: it has no waist, and its QP is unchanged.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import CompiledPlans

from chekhov_run.plants.biped.config import BipedConfig
from chekhov_run.plants.biped.loading import biped_index, load_robot, waist_actuators
from chekhov_run.plants.biped.model import BipedIndex, load_model
from chekhov_run.plants.biped.plant import BipedPlant
from chekhov_run.plants.biped.wbc import WbcCommand, WbcWeights, WholeBodyController


def _actuated_names(model: mujoco.MjModel, actuators: tuple[int, ...]) -> list[str]:
    return [model.joint(model.actuator_trnid[i, 0]).name for i in actuators]


def test_the_t1s_waist_is_its_waist_yaw_alone(menagerie_t1: Path) -> None:
    t1 = load_robot("booster_t1")
    index = biped_index(t1)
    assert _actuated_names(t1.model, index.waist_actuators) == ["Waist"]
    # Found from the model, not the name: both hips' root hangs from the trunk by it.
    hips = [t1.description.legs.left[0], t1.description.legs.right[0]]
    assert waist_actuators(t1.model, t1.model.body("Trunk").id, hips) == index.waist_actuators
    # Taking the waist's own body as the base leaves nothing in between.
    assert waist_actuators(t1.model, t1.model.body("Waist").id, hips) == ()


def test_the_home_biped_has_no_waist() -> None:
    assert BipedIndex.from_model(load_model()).waist_actuators == ()
    home = load_robot("biped")
    assert biped_index(home).waist_actuators == ()


def test_the_qp_weighs_the_waist_by_its_own_weight(menagerie_t1: Path) -> None:
    weights = WbcWeights()
    assert weights.waist > weights.posture
    t1 = BipedPlant(BipedConfig(), robot=load_robot("booster_t1"))
    ctl, index = t1.controller, t1.index
    data = t1.perception.view
    mujoco.mj_forward(ctl.model, data)
    com = data.subtree_com[index.root_body].copy()
    command = WbcCommand(("left", "right"), np.zeros(2), float(com[2]))
    problem = ctl.build(data, command, com, np.zeros(3))
    diag = np.diag(problem.P)[index.actuated_dofs]  # double support: q̈ block diagonal
    waist = list(index.waist_actuators)
    rest = np.setdiff1d(np.arange(len(index.actuated_dofs)), waist)
    assert diag[waist] == pytest.approx(weights.qdd_reg + weights.waist)
    assert diag[rest] == pytest.approx(weights.qdd_reg + weights.posture)


def test_the_home_bipeds_posture_rows_are_unchanged() -> None:
    model = load_model()
    index = BipedIndex.from_model(model)
    ctl = WholeBodyController(model, index)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    com = data.subtree_com[index.root_body].copy()
    problem = ctl.build(
        data, WbcCommand(("left", "right"), np.zeros(2), float(com[2])), com, np.zeros(3)
    )
    weights = WbcWeights()
    diag = np.diag(problem.P)[index.actuated_dofs]
    assert np.all(diag == weights.qdd_reg + weights.posture)


@pytest.mark.slow
def test_the_t1_walks_a_draw_whose_waist_wound_its_stance_hip_yaw_to_its_limit(
    menagerie_t1: Path, compiled_plans: CompiledPlans
) -> None:
    """Campaign seed 424242's run 61 (a tuning trial), its whole model error: at the
    legs' posture weight the waist wound to −0.95 rad and the stance hip yaw to its
    +1.0 rad stop in step 4's single support, and the run aborted at 4.07 s with the
    lateral CM off its tube (docs/robots.md, "The waist's twist"). Held, it walks."""
    from chekhov_campaign.biped import biped_trials, build_biped, executor_config
    from chekhov_run.dispatch.dispatcher import Dispatcher

    qcp = compiled_plans.load("t1-walk-10-steps")
    error = biped_trials(62, 424242)[61].model_error
    plant, origin = build_biped(qcp, error, "booster_t1")
    model = plant.model
    yaws = [model.jnt_qposadr[model.joint(f"{s}_Hip_Yaw").id] for s in ("Left", "Right")]
    widest: list[float] = [0.0]
    plant.observers.append(
        lambda p: widest.__setitem__(0, max(widest[0], float(np.max(np.abs(p.data.qpos[yaws])))))
    )
    report = Dispatcher(qcp, plant, executor_config("retiming"), origin=origin).run()
    assert report.succeeded, report
    assert widest[0] < 0.9  # [rad] of the ±1.0 rad range (it reached 1.0 unheld)
