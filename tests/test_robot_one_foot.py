"""A described robot on one foot: the T1's hip roll and the trunk lean derived for it."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from conftest import CompiledPlans

from chekhov_run.plants.biped.config import BipedConfig
from chekhov_run.plants.biped.loading import load_robot
from chekhov_run.plants.biped.robot import HIP_ROLL_LOAD
from chekhov_run.plants.biped.standing import stand_on_one_foot
from chekhov_run.plants.biped.wbc import _rolled_error


def test_the_t1s_hip_roll_cannot_hold_its_upright_trunk_on_one_leg(menagerie_t1: Path) -> None:
    # Everything above the stance hip roll (26.6 kg) has its CM 12.6 cm inboard of the
    # joint: 32.3 N·m against a 30 N·m motor. The home biped: 39 of 150 N·m.
    t1, home = load_robot("booster_t1"), load_robot("biped")
    assert t1.hip_roll_torque == pytest.approx(1.076, abs=0.005)
    assert home.hip_roll_torque == pytest.approx(0.262, abs=0.005)
    assert home.trunk_lean == 0.0  # the home biped stays upright
    assert t1.trunk_lean == pytest.approx(0.227, abs=0.005)  # [rad], 13°
    assert HIP_ROLL_LOAD < t1.hip_roll_torque


@pytest.mark.parametrize("roll", [0.0, 0.2, -0.3])
def test_the_base_error_is_zero_at_its_rolled_target(roll: float) -> None:
    at = [math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0]
    assert _rolled_error(at, roll) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    upright = _rolled_error([1.0, 0.0, 0.0, 0.0], roll)  # the target seen from upright
    assert upright == pytest.approx((-roll, 0.0, 0.0), abs=1e-12)
    # A small yaw off the target is a yaw about the target's (rolled) z axis, in the world.
    yaw = 0.01
    q = [
        math.cos(roll / 2) * math.cos(yaw / 2),
        math.sin(roll / 2) * math.cos(yaw / 2),
        -math.sin(roll / 2) * math.sin(yaw / 2),
        math.cos(roll / 2) * math.sin(yaw / 2),
    ]  # q_t ⊗ q_z(yaw)
    ex, ey, ez = _rolled_error(q, roll)
    assert (ex, ey, ez) == pytest.approx(
        (0.0, -math.sin(roll) * yaw, math.cos(roll) * yaw), abs=1e-9
    )


@pytest.mark.slow
def test_the_t1_holds_one_foot_a_second_with_its_trunk_leaned(menagerie_t1: Path) -> None:
    run = stand_on_one_foot(load_robot("booster_t1"), lift=0.035, hold=1.0)
    assert run.fall_time is None and run.fault == "" and run.qp_failures == 0
    assert run.lift == pytest.approx(0.035, abs=0.003)  # no overshoot
    assert run.lift_end == pytest.approx(0.035, abs=0.003)
    assert run.stance_motion < 0.001  # [m] the stance sole stays put
    assert run.shift_error < 0.008  # [m]


@pytest.mark.slow
def test_upright_the_t1_loses_its_stance_foot(menagerie_t1: Path) -> None:
    # The same with the home biped's upright trunk: the hip roll saturates, the QP fails
    # and the stance sole slides (measured: 2.1 cm, 12 failed ticks in 1 s).
    run = stand_on_one_foot(load_robot("booster_t1"), lift=0.035, hold=1.0, config=BipedConfig())
    assert run.qp_failures > 0 or run.fall_time is not None
    assert run.stance_motion > 0.005  # [m]


@pytest.mark.slow
def test_the_t1_walks_its_ten_steps(menagerie_t1: Path, compiled_plans: CompiledPlans) -> None:
    # plans/t1-walk-10-steps.yaml (qsp-compile gait --robot booster_t1), the registry's
    # T1: its walking height from the plan (0.566 m) and its trunk lean. Measured: every
    # event fired at 10.37 s, one re-timing, no fall.
    from chekhov_run.dispatch.config import PRESETS
    from chekhov_run.dispatch.dispatcher import Dispatcher
    from chekhov_run.plants.registry import PlantOptions, build

    qcp = compiled_plans.load("t1-walk-10-steps")
    built = build("biped", qcp, None, PlantOptions(robot="booster_t1"))
    assert built.plant.cm_height == pytest.approx(0.566, abs=1e-3)  # type: ignore[attr-defined]
    report = Dispatcher(qcp, built.plant, PRESETS["biped"], origin=built.origin).run()
    assert report.succeeded, report
    assert built.plant.fall_time is None  # type: ignore[attr-defined]
