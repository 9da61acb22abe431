"""Model errors on the MuJoCo biped: each field changes what it should, the walk survives one."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from conftest import CompiledPlans

from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.exceptions import PlantError
from chekhov_run.plants.biped.model import FEET
from chekhov_run.plants.biped.model_errors import DRAWN_STATE_NOISE, ModelError
from chekhov_run.plants.biped.plant import BipedConfig, BipedPlant
from chekhov_run.testing import scenarios
from chekhov_run.wiring import biped_origin, default_config


def plant_with(**fields: object) -> BipedPlant:
    return BipedPlant(BipedConfig(model_error=ModelError(**fields)))  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"mass_scale": 0.0}, "ModelError.mass_scale must be a finite factor in [0.5, 2]; got 0.0"),
        (
            {"inertia_scale": float("nan")},
            "ModelError.inertia_scale must be a finite factor in [0.5, 2]; got nan",
        ),
        (
            {"cm_offset": (0.0, 0.1, 0.0)},
            "ModelError.cm_offset must be three finite offsets within ±0.05 [m]; "
            "got (0.0, 0.1, 0.0)",
        ),
        (
            {"cm_offset": (0.0, 0.0)},
            "ModelError.cm_offset must be three finite offsets within ±0.05 [m]; got (0.0, 0.0)",
        ),
        (
            {"friction": -1.0},
            "ModelError.friction must be None or a coefficient in [0.05, 5]; got -1.0",
        ),
        (
            {"state_noise": -0.001},
            "ModelError.state_noise must be a standard deviation in [0, 0.05] [m]; got -0.001",
        ),
        ({"sensing_delay_ticks": 2}, "ModelError.sensing_delay_ticks must be 0 or 1; got 2"),
        ({"seed": -3}, "ModelError.seed must be an int >= 0; got -3"),
    ],
)
def test_bad_fields_are_named(fields: dict[str, object], message: str) -> None:
    with pytest.raises(PlantError) as err:
        ModelError(**fields)  # type: ignore[arg-type]
    assert str(err.value) == message


def test_config_refuses_a_non_model_error() -> None:
    with pytest.raises(PlantError, match="model_error must be a ModelError or None; got dict"):
        BipedConfig(model_error={"mass_scale": 1.1})  # type: ignore[arg-type]


def test_draw_is_in_the_issue_ranges_reproducible_and_picklable() -> None:
    errors = [ModelError.draw(np.random.default_rng(s)) for s in range(50)]
    for e in errors:
        assert 0.9 <= e.mass_scale <= 1.1 and 0.9 <= e.inertia_scale <= 1.1
        assert all(abs(v) <= 0.01 for v in e.cm_offset)
        assert e.friction is not None and 0.5 <= e.friction <= 1.2
        assert e.state_noise == DRAWN_STATE_NOISE and e.velocity_noise == 10 * DRAWN_STATE_NOISE
        assert e.sensing_delay_ticks == 1
    assert len({e.seed for e in errors}) == 50
    assert ModelError.draw(np.random.default_rng(7)) == ModelError.draw(np.random.default_rng(7))
    config = BipedConfig(model_error=errors[0])
    assert pickle.loads(pickle.dumps(config)) == config


def test_mass_and_inertia_scale_the_simulated_links_not_the_controllers() -> None:
    nominal = BipedPlant()
    plant = plant_with(mass_scale=1.1, inertia_scale=0.9)
    root = plant.index.root_body
    assert plant.model.body_subtreemass[root] == pytest.approx(1.1 * 40.08, rel=1e-9)
    np.testing.assert_allclose(
        plant.model.body_inertia[1:], 0.9 * nominal.model.body_inertia[1:], rtol=1e-12
    )
    # The controller, the plan and the plant's own bookkeeping keep the nominal robot.
    assert plant.controller.model is not plant.model
    assert plant.controller.model.body_subtreemass[root] == pytest.approx(40.08)
    assert plant.index.mass == pytest.approx(40.08)
    # Standing: the QP plans forces for the nominal 40.08 kg; the heavier robot sinks until
    # the CM height PD asks for more (the nominal robot's plan is its weight).
    ratios = []
    for p in (nominal, plant):
        p.advance(0.5)
        assert p.last_solution is not None
        ratios.append(float(p.last_solution.forces[:, 2].sum()) / (40.08 * 9.81))
    assert ratios[0] == pytest.approx(1.0, abs=0.005)
    assert 1.02 < ratios[1] < 1.1
    assert not plant.fallen


def test_cm_offset_moves_the_true_cm_but_not_the_measured_one() -> None:
    plant = plant_with(cm_offset=(0.01, -0.01, 0.0))
    nominal = BipedPlant()
    share = 21.4 / 40.08  # the pelvis body's mass over the robot's
    for ch, dv in (("cm_x", 0.01), ("cm_y", -0.01)):
        true, measured = plant.true_state(ch).y, plant.state(ch).y
        assert measured == pytest.approx(nominal.state(ch).y, abs=1e-12)
        assert true - measured == pytest.approx(share * dv, abs=2e-4)  # pelvis nearly level


def test_friction_sets_the_sole_contacts_and_none_keeps_the_models() -> None:
    for friction, expected in ((0.5, 0.5), (None, 1.0)):
        plant = plant_with(friction=friction)
        plant.advance(0.01)
        d, idx = plant.data, plant.index
        corners = {g for f in FEET for g in idx.corner_geoms[f]}
        mus = [
            d.contact.friction[i][0]
            for i in range(d.ncon)
            if {int(d.contact.geom1[i]), int(d.contact.geom2[i])} & corners
        ]
        assert len(mus) == 8
        assert mus == pytest.approx([expected] * 8)


def test_a_delayed_measurement_lags_the_true_state_by_one_tick() -> None:
    plant = plant_with(sensing_delay_ticks=1)
    plant.set_setpoints("cm_y", plant.state("cm_y").y + 0.05)  # the default PD sways it
    true: list[float] = []
    measured: list[float] = []
    for _ in range(200):
        plant.advance(0.001)
        true.append(plant.true_state("cm_y").yd)
        measured.append(plant.state("cm_y").yd)
    assert max(abs(v) for v in true) > 0.05  # [m/s]: it moves, so a lag shows
    np.testing.assert_allclose(measured[1:], true[:-1], rtol=0, atol=1e-12)
    assert max(abs(m - t) for m, t in zip(measured, true, strict=True)) > 1e-4


def test_a_zero_model_error_reproduces_the_plant_without_one() -> None:
    """The nominal copy the controller works on gives exactly the direct measurement."""
    runs = []
    for config in (BipedConfig(), BipedConfig(model_error=ModelError())):
        plant = BipedPlant(config)
        plant.set_setpoints("cm_y", plant.state("cm_y").y + 0.03)
        plant.advance(0.3)
        runs.append(plant.data.qpos.copy())
    np.testing.assert_array_equal(runs[0], runs[1])


def test_state_noise_has_the_stated_deviation_and_is_seeded() -> None:
    sigma = 0.001

    def samples(seed: int) -> np.ndarray:
        plant = plant_with(state_noise=sigma, seed=seed)
        out = []
        for _ in range(400):
            plant.advance(0.001)
            for ch in ("cm_x", "cm_y"):
                s, t = plant.state(ch), plant.true_state(ch)
                out.append((s.y - t.y, s.yd - t.yd))
        return np.array(out)  # (800, 2)

    a = samples(3)
    std = a.std(axis=0)
    assert std[0] == pytest.approx(sigma, rel=0.15)
    assert std[1] == pytest.approx(10 * sigma, rel=0.15)
    np.testing.assert_array_equal(a, samples(3))
    assert not np.array_equal(a, samples(4))


@pytest.mark.slow
def test_one_step_with_a_drawn_error_lands() -> None:
    plant = BipedPlant(BipedConfig(model_error=ModelError.draw(np.random.default_rng(0))))
    result = scenarios.step(plant)
    assert not result.fallen and plant.fallbacks == 0
    assert result.step_length == pytest.approx(0.2, abs=0.01)
    assert result.cm_error < 0.02


@pytest.mark.slow
def test_the_ten_step_walk_survives_a_drawn_error(compiled_plans: CompiledPlans) -> None:
    """Draw 1 of the issue's ranges (mass ×1.002, inertia ×1.09, trunk CM (−7, 9, −4) mm,
    friction 0.80, 0.3 mm noise, one tick late): the plan, compiled for the nominal
    robot, still walks (the campaigns measure how often that holds)."""
    qcp = compiled_plans.load("walk-10-steps")
    error = ModelError.draw(np.random.default_rng(1))
    plant = BipedPlant(BipedConfig(model_error=error))
    report = Dispatcher(qcp, plant, default_config("biped"), origin=biped_origin(plant)).run()
    assert report.succeeded, report.abort
    assert not plant.fallen and plant.fallbacks == 0
    assert plant.true_state("cm_x").y - report.origin["cm_x"] == pytest.approx(1.9, abs=0.02)
