"""The ideal plant behind the same interface: exact laws, so the harness measures no error."""

from __future__ import annotations

import numpy as np
import pytest
from protocols import assert_implements, lacks

from chekhov_run.plants import Gains, Legged, Plant
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.testing.harness import ChannelDrive, measure_tracking


def _plant() -> IdealPlant:
    return IdealPlant({"cm_x": (0.0, 0.0), "cm_y": (0.0, 0.0)}, {"cm_y": Gains(-13.35, 0.0)})


def test_ideal_plant_is_a_plant_without_feet() -> None:
    assert_implements(IdealPlant, Plant)
    assert not isinstance(_plant(), Legged)
    # set_support it has (it records the support modes the foot channels imply).
    assert lacks(IdealPlant, Legged) == [
        "base_body",
        "body_position",
        "fall_time",
        "lipm_kp",
        "mass",
        "push",
        "set_least_corner_force",
        "support",
        "zmp",
    ]


def test_a_plant_whose_method_takes_other_parameters_is_not_a_plant() -> None:
    class Swapped(IdealPlant):
        def set_gains(self, channel: str, kd: float, kp: float) -> None:  # type: ignore[override]
            super().set_gains(channel, kp, kd)

    assert isinstance(Swapped({}), Plant)  # what isinstance on a Protocol cannot see
    with pytest.raises(AssertionError, match=r"^Swapped\.set_gains\(self, channel: str, kd:"):
        assert_implements(Swapped, Plant)


def test_harness_finds_no_error_on_the_ideal_plant() -> None:
    plant = _plant()
    reports = measure_tracking(
        plant,
        {"cm_x": ChannelDrive(12.0, 7.0, 0.1), "cm_y": ChannelDrive(-13.35, 0.0, -0.01)},
        1.0,
    )
    for rep in reports.values():
        assert rep.max_pos_error < 1e-9
        assert rep.rms_horizon_error < 1e-9
        # Central differences of an exact trajectory: O(Δ²) only.
        assert rep.rms_acc_error < 1e-3
    # kp = 12, kd = 7: poles −3 and −4, y(t) = 0.1 (1 − 4 e^{−3t} + 3 e^{−4t}).
    expected = 0.1 * (1.0 - 4.0 * np.exp(-3.0) + 3.0 * np.exp(-4.0))
    assert reports["cm_x"].y[-1] == pytest.approx(expected, abs=1e-9)


def test_lipm_diverges_exactly_as_cosh() -> None:
    plant = _plant()
    plant.jump("cm_y", dy=0.01)
    plant.set_setpoints("cm_y", 0.0)
    plant.advance(0.5)
    omega = np.sqrt(13.35)
    assert plant.state("cm_y").y == pytest.approx(0.01 * np.cosh(omega * 0.5), rel=1e-12)
