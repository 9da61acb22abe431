"""The CM offset estimate: a bias between the true and the model's CM, read off the soles' CoP."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import CompiledPlans

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.biped.config import BipedConfig
from chekhov_run.plants.biped.mass_estimate import CmOffsetEstimator
from chekhov_run.plants.biped.wbc import GRAVITY
from chekhov_run.plants.registry import DESCRIBED_CM_OFFSET_ESTIMATE, _biped_config


def _swaying_lipm(bias: np.ndarray, seconds: float, period: float) -> list[tuple]:
    """A CM swaying ±3 cm at 1 Hz at 0.58 m: (CoP, model CM, CM velocity) per update."""
    z, w = 0.58, 2 * math.pi
    out = []
    for k in range(int(seconds / period)):
        t = k * period
        c = np.array([0.01 * t, 0.03 * math.sin(w * t), z])  # the true CM
        v = np.array([0.01, 0.03 * w * math.cos(w * t), 0.0])
        a = np.array([0.0, -0.03 * w * w * math.sin(w * t)])
        cop = c[:2] - (z / GRAVITY) * a  # c̈ = (g / z)(c − p)
        out.append((cop, c - np.array([*bias, 0.0]), v))
    return out


def test_the_estimate_converges_to_the_bias_while_the_cm_sways() -> None:
    bias = np.array([0.0025, -0.003])
    est = CmOffsetEstimator(1.0, 0.001, axes=(0, 1))
    for cop, model_com, vel in _swaying_lipm(bias, 6.0, 0.001):
        est.update(cop, model_com + est.bias, vel)
    # 6 τ: within 2 % of a 3 mm bias, though the sway is ten times larger.
    assert np.allclose(est.bias[:2], bias, atol=0.06e-3)
    assert est.bias[2] == 0.0


def test_by_default_only_the_lateral_offset_is_estimated() -> None:
    bias = np.array([0.0025, -0.003])
    est = CmOffsetEstimator(1.0, 0.001)
    for cop, model_com, vel in _swaying_lipm(bias, 6.0, 0.001):
        est.update(cop, model_com + est.bias, vel)
    assert est.bias[1] == pytest.approx(bias[1], abs=0.06e-3)
    assert est.bias[0] == 0.0  # the forward reading is left out (docs/robots.md)
    with pytest.raises(ValueError, match="axes must be 0"):
        CmOffsetEstimator(1.0, 0.001, axes=(2,))


def test_without_the_acceleration_term_the_sway_would_leak_in() -> None:
    """The (z / g) c̈ term is what keeps the ±3 cm sway out of the estimate."""
    est = CmOffsetEstimator(1.0, 0.001)
    samples = _swaying_lipm(np.zeros(2), 6.0, 0.001)
    ripple = 0.0
    for cop, model_com, vel in samples:
        est.update(cop, model_com + est.bias, vel)
        ripple = max(ripple, float(np.abs(est.bias[1])))
    assert ripple < 0.2e-3  # the sway's CoP swings ±5 cm; the estimate stays < 0.2 mm


def test_off_clipped_and_reset() -> None:
    off = CmOffsetEstimator(0.0, 0.001)
    assert not off.enabled
    assert np.all(off.update(np.array([0.1, 0.1]), np.zeros(3), np.zeros(3)) == 0.0)
    est = CmOffsetEstimator(0.002, 0.001, bound=0.01, axes=(0, 1))
    for _ in range(10):
        est.update(np.array([0.5, -0.5]), np.array([0.0, 0.0, 0.6]), np.zeros(3))
    assert np.allclose(est.bias[:2], [0.01, -0.01])
    est.reset()
    assert np.all(est.bias == 0.0)
    with pytest.raises(ValueError, match="shorter than its update period"):
        CmOffsetEstimator(0.0005, 0.001)


def test_the_home_biped_keeps_it_off_a_described_robot_gets_it() -> None:
    assert BipedConfig().cm_offset_estimate == 0.0
    assert _biped_config(None).cm_offset_estimate == 0.0
    assert DESCRIBED_CM_OFFSET_ESTIMATE > 0.0
    with pytest.raises(PlantError, match="cm_offset_estimate"):
        BipedConfig(cm_offset_estimate=-1.0)


@pytest.mark.slow
def test_the_t1_walks_under_a_trunk_cm_offset_it_aborted_on(
    menagerie_t1: Path, compiled_plans: CompiledPlans
) -> None:
    """Campaign seed 1's run 3, its trunk CM offset alone (6.7, −8.1, 0.05 mm): aborted
    at 7.06 s without the estimate (docs/robots.md), walks all ten steps with it."""
    from chekhov_campaign.biped import biped_trials, build_biped
    from chekhov_run.dispatch.config import PRESETS
    from chekhov_run.dispatch.dispatcher import Dispatcher
    from chekhov_run.plants.biped.model_errors import ModelError

    qcp = compiled_plans.load("t1-walk-10-steps")
    drawn = biped_trials(4, 1)[3].model_error
    assert drawn is not None
    plant, origin = build_biped(qcp, ModelError(cm_offset=drawn.cm_offset), "booster_t1")
    report = Dispatcher(qcp, plant, PRESETS["biped"], origin=origin).run()
    assert report.succeeded, report
    bias = plant.cm_offset_estimator.bias  # type: ignore[attr-defined]
    assert bias[1] < -0.001  # the trunk's −8 mm is −3 mm of the robot's CM: seen, its sign right
