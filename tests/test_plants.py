"""The plant interfaces and the registry: ``Plant`` is what the loop uses, plants by name."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from conftest import CompiledPlans
from protocols import protocol_attributes, protocol_members

import chekhov_run.dispatch
from chekhov_run.dispatch.config import PRESETS
from chekhov_run.exceptions import DispatchError
from chekhov_run.plants import Legged, Plant
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.plants.registry import PLANTS, PlantOptions, build, initial_states, preset
from chekhov_run.wiring import build_plant, default_config


def _plant_uses(folder: Path) -> set[str]:
    """The attributes the code in ``folder`` reads of ``plant`` / ``self.plant``."""
    used: set[str] = set()
    for path in folder.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Attribute):
                continue
            owner = node.value
            if (isinstance(owner, ast.Name) and owner.id == "plant") or (
                isinstance(owner, ast.Attribute) and owner.attr == "plant"
            ):
                used.add(node.attr)
    return used


def test_plant_is_exactly_what_the_dispatch_loop_uses() -> None:
    folder = Path(chekhov_run.dispatch.__file__).parent
    assert set(protocol_members(Plant)) == _plant_uses(folder)
    assert len(protocol_members(Plant)) == 11


def test_legged_adds_feet_pushes_and_falls_to_plant() -> None:
    own = set(protocol_members(Legged)) - set(protocol_members(Plant))
    assert own == {
        "support",
        "mass",
        "base_body",
        "set_support",
        "lipm_kp",
        "set_least_corner_force",
        "body_position",
        "push",
        "zmp",
    }
    assert protocol_attributes(Legged) == ("fall_time",)


def test_the_registry_names_each_plant_with_its_preset() -> None:
    assert list(PLANTS) == ["ideal", "biped", "ball"]
    assert preset("ideal") is PRESETS["greedy"]
    assert preset("biped") is preset("ball") is PRESETS["biped"]
    assert default_config("biped") is PRESETS["biped"]


def test_an_unknown_plant_is_named_with_the_available_ones(
    compiled_plans: CompiledPlans,
) -> None:
    with pytest.raises(
        DispatchError, match=r"^unknown plant 'robot'; available: ideal, biped, ball$"
    ):
        preset("robot")
    with pytest.raises(DispatchError, match=r"^unknown plant 'robot'"):
        build("robot", compiled_plans.load("sway"))


def test_a_plant_refuses_the_options_of_another(compiled_plans: CompiledPlans) -> None:
    qcp = compiled_plans.load("sway")
    with pytest.raises(
        DispatchError,
        match=r"^the ideal plant does not take ball_arrival \(only ball\)$",
    ):
        build("ideal", qcp, options=PlantOptions(ball_arrival=1.0))
    with pytest.raises(
        DispatchError, match=r"^the biped plant does not take arrivals \(only ideal\)$"
    ):
        build_plant("biped", qcp, None, {"ball_arrives": 1.0})


def test_the_ideal_plant_starts_inside_the_init_regions(compiled_plans: CompiledPlans) -> None:
    qcp = compiled_plans.load("sway")
    built = build("ideal", qcp, seed=4)
    assert isinstance(built.plant, IdealPlant) and built.origin == {} and built.world is None
    start = initial_states(qcp, 4)
    assert {ch: (built.plant.state(ch).y, built.plant.state(ch).yd) for ch in start} == start
    assert set(built.plant.channels) == {a.system for a in qcp.activities.values()}


def test_the_biped_is_built_standing_with_its_plan_origin(compiled_plans: CompiledPlans) -> None:
    built = build("biped", compiled_plans.load("sway"))
    assert isinstance(built.plant, Legged) and built.plant.support == "double"
    # The plan's CM origin is the midpoint of the standing soles: the CM starts near it.
    assert built.plant.state("cm_y").y - built.origin["cm_y"] == pytest.approx(0.0, abs=0.01)


def test_the_ball_plant_needs_an_arrival(compiled_plans: CompiledPlans) -> None:
    with pytest.raises(DispatchError, match=r"^the ball plant needs a ball arrival \[s\]"):
        build("ball", compiled_plans.load("walk-and-kick"))
