"""A described robot on the biped plant: it stands, and its CM follows its channels."""

from __future__ import annotations

from pathlib import Path

import mujoco
import pytest

from chekhov_run.plants.biped.loading import load_robot
from chekhov_run.plants.biped.plant import BipedPlant
from chekhov_run.plants.biped.standing import stand
from chekhov_run.plants.biped.wbc import WbcConfig


@pytest.mark.parametrize("name", ["biped", "booster_t1"])
def test_a_described_robot_stands_a_moment_under_the_whole_body_qp(
    name: str, request: pytest.FixtureRequest
) -> None:
    if name == "booster_t1":
        request.getfixturevalue("menagerie_t1")
    robot = load_robot(name)
    run = stand(robot, 0.3)
    assert run.fall_time is None and run.qp_failures == 0 and run.fault == ""
    start = run.base_height[0]
    assert abs(run.base_height - start).max() < 0.002  # [m]
    assert run.cm_drift < 0.002  # [m]


def test_the_t1s_cm_follows_its_channel_on_the_biped_plant(menagerie_t1: Path) -> None:
    plant = BipedPlant(robot=load_robot("booster_t1"))
    assert plant.channels[:2] == ("cm_x", "cm_y") and plant.support == "double"
    assert plant.mass == pytest.approx(31.614, abs=1e-3)
    y0 = plant.state("cm_y").y
    plant.set_setpoints("cm_y", y0 + 0.03)  # [m] 3 cm to the left, the default PD
    events = plant.advance(1.5)
    assert [e.kind for e in events if e.kind in ("touchdown", "liftoff")] == []
    assert plant.state("cm_y").y - y0 == pytest.approx(0.03, abs=0.003)
    assert not plant.fallen and plant.fault == ""


@pytest.mark.slow
def test_the_t1_stands_ten_seconds_from_home_under_torque_control(menagerie_t1: Path) -> None:
    robot = load_robot("booster_t1")
    run = stand(robot, 10.0)
    assert run.duration == pytest.approx(10.0)
    assert run.fall_time is None and run.fault == ""
    assert run.qp_failures == 0
    assert abs(run.base_height - run.base_height[0]).max() < 0.03  # [m]: within a few cm
    assert run.cm_drift < 0.01  # [m]
    assert run.max_torque_ratio < WbcConfig().torque_margin


def test_under_its_own_position_servos_the_t1_falls_from_home(menagerie_t1: Path) -> None:
    # The scene as Menagerie publishes it: its position servos, its 2 ms step, the
    # keyframe's servo targets. Measured: the base is 15 cm down at 2.17 s (the issue says
    # "within 2 s"; it starts to tip at about 1.5 s).
    import mujoco_menagerie

    model = mujoco_menagerie.get("booster_t1").model("scene")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    start = float(data.qpos[2])
    fell = None
    while data.time < 3.0 and fell is None:
        mujoco.mj_step(model, data)
        if data.qpos[2] < start - 0.15:  # [m]
            fell = float(data.time)
    assert fell is not None and 1.0 < fell < 2.5, fell
