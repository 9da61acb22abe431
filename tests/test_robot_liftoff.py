"""The T1's lift-off: the swing leg's reaction against the braking the plan counts on.

In the first 150 ms of every single support the plan's braking asks the T1's stance ankle
pitch for its whole torque (the ZMP boxes end at its reach, ``Robot.sole_reach``), and the
swing leg's lift-off reaction needs 10–16 N·m more. The QP's task weights decide which
task gives: ``Robot.controller_weights`` (docs/robustness.md, "The T1's lift-off").
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from conftest import CompiledPlans

from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.plants.biped.loading import load_robot
from chekhov_run.plants.biped.plant import BipedPlant
from chekhov_run.plants.biped.wbc_config import ANKLE_LIMITED_CM_SINGLE, WbcWeights
from chekhov_run.plants.registry import build_biped, preset

#: The lift-off's window after a switch to single support [s].
LIFT_OFF = 0.15


def test_the_t1s_ankle_bounds_its_cop_and_its_cm_weighs_more_on_one_foot(
    menagerie_t1: Path,
) -> None:
    t1 = load_robot("booster_t1")
    assert t1.ankle_limits_cop  # 5.1 cm ahead of an 11.15 cm half-sole
    weight = ANKLE_LIMITED_CM_SINGLE
    assert t1.controller_weights() == WbcWeights(cm_x_single=weight, cm_y_single=weight)
    home = load_robot("biped")
    assert not home.ankle_limits_cop  # its legs reach 21 and 27 cm
    assert home.controller_weights() == WbcWeights()


def test_a_t1_plant_gets_its_weights_and_the_home_biped_keeps_the_defaults(
    menagerie_t1: Path, compiled_plans: CompiledPlans
) -> None:
    qcp = compiled_plans.load("t1-walk-10-steps")
    t1, _ = build_biped(qcp, None, robot="booster_t1")
    weights = t1.controller.config.weights
    assert weights.cm_x_single == weights.cm_y_single == ANKLE_LIMITED_CM_SINGLE
    home, _ = build_biped(compiled_plans.load("walk-10-steps"), None)
    assert home.controller.config.weights == WbcWeights()


def _lift_off_braking(qcp: object, weights: WbcWeights | None) -> tuple[float, float]:
    """Walk the nominal T1; return (delivered, asked) forward CM acceleration [m/s²],
    summed over the ticks of the first :data:`LIFT_OFF` s of every single support."""
    plant, origin = build_biped(qcp, None, robot="booster_t1")  # type: ignore[arg-type]
    if weights is not None:  # the same plant with other weights
        config = dataclasses.replace(
            plant.config, wbc=dataclasses.replace(plant.config.wbc, weights=weights)
        )
        plant = BipedPlant(config, robot=load_robot("booster_t1"))
    asked: list[float] = []
    got: list[float] = []

    def record(p: BipedPlant) -> None:
        sol = p.last_solution
        if sol is None or not sol.found or len(p.footing.stance()) != 1:
            return
        if p.time - p.footing.swing_since < LIFT_OFF:
            asked.append(float(p.last_cm_acc[0]))
            mass = p.controller.mass_scale * p.index.mass
            got.append(float(sol.forces[:, 0].sum()) / mass)

    plant.observers.append(record)
    report = Dispatcher(qcp, plant, preset("biped"), origin=origin).run()  # type: ignore[arg-type]
    assert report.status == "succeeded"
    return float(np.sum(got)), float(np.sum(asked))


@pytest.mark.slow
def test_the_t1_brakes_as_asked_at_its_lift_offs(
    menagerie_t1: Path, compiled_plans: CompiledPlans
) -> None:
    qcp = compiled_plans.load("t1-walk-10-steps")
    got, asked = _lift_off_braking(qcp, None)
    assert asked < 0.0  # braking
    assert got / asked > 0.7  # measured 0.79
    # At the home biped's weights the swing leg's reaction comes out of the braking.
    got, asked = _lift_off_braking(qcp, WbcWeights())
    assert got / asked < 0.55  # measured 0.46
