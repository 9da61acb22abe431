"""The robot weighs itself on its soles: the low pass, the force reading, the biped's scale."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.biped.mass_estimate import MassEstimator
from chekhov_run.plants.biped.model_errors import ModelError
from chekhov_run.plants.biped.plant import BipedConfig, BipedPlant
from chekhov_run.plants.biped.wbc import GRAVITY


def test_the_low_pass_converges_to_the_weighed_mass() -> None:
    est = MassEstimator(40.0, time_constant=0.25, period=0.005)
    assert est.enabled and est.scale == 1.0
    for _ in range(round(5 * 0.25 / 0.005)):  # five time constants
        est.update(36.0 * GRAVITY)
    # m̂ − m = (m̂₀ − m) (1 − T/τ)^n: 4 kg · e^−5 ≈ 27 g left.
    assert est.mass == pytest.approx(36.0 + 4.0 * (1 - 0.005 / 0.25) ** 250, rel=1e-12)
    assert est.scale == pytest.approx(0.9, abs=0.001)
    est.reset()
    assert est.mass == 40.0


def test_the_scale_is_bounded_and_zero_tau_switches_it_off() -> None:
    est = MassEstimator(40.0, time_constant=0.01, period=0.005)
    for _ in range(100):
        est.update(0.0)  # a foot off the floor read as no weight: no scale below 0.8
    assert est.scale == 0.8
    off = MassEstimator(40.0, time_constant=0.0, period=0.005)
    assert not off.enabled and off.update(0.0) == 1.0


@pytest.mark.parametrize(
    ("tau", "message"),
    [(-1.0, "must be a finite duration >= 0"), (math.nan, "finite"), (0.001, "shorter than")],
)
def test_bad_time_constants_are_refused(tau: float, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        MassEstimator(40.0, time_constant=tau, period=0.005)


def test_the_soles_weigh_the_standing_robot() -> None:
    plant = BipedPlant()
    plant.advance(0.3)
    m, d = plant.model, plant.data
    force = np.zeros(6)
    exact = 0.0
    for i in range(d.ncon):  # every contact is a sole corner's while standing
        mujoco.mj_contactForce(m, d, i, force)
        exact += force[0]
    reading = plant.sensor.sole_normal_force(d)
    assert reading == pytest.approx(exact, rel=1e-12)
    assert reading == pytest.approx(plant.index.mass * GRAVITY, rel=0.01)  # at rest


@pytest.mark.parametrize("mass_scale", [0.92, 1.08])
def test_the_controller_takes_the_weighed_mass(mass_scale: float) -> None:
    plant = BipedPlant(BipedConfig(model_error=ModelError(mass_scale=mass_scale)))
    assert plant.controller.mass_scale == 1.0
    plant.advance(1.5)
    assert plant.controller.mass_scale == pytest.approx(mass_scale, abs=0.005)
    off = BipedPlant(BipedConfig(model_error=ModelError(mass_scale=mass_scale), mass_estimate=0))
    off.advance(0.2)
    assert off.controller.mass_scale == 1.0


def test_a_bad_time_constant_in_the_plant_config_is_a_plant_error() -> None:
    with pytest.raises(PlantError, match="mass_estimate must be a finite time constant"):
        BipedConfig(mass_estimate=-0.1)
