"""The generated walks dispatched on the MuJoCo biped, set up as ``qcp-run run --plant biped``.

Real physics (~3 s wall for the two-step walk, ~7 s for the ten-step one): the plan's
SISO channels drive the whole-body controller through ``chekhov_run.dispatch.dispatcher``, with the
CLI's wiring (``chekhov_run.wiring``: origin, touchdown gate, ``--fire target``), and with
``--fire earliest`` (the dispatcher's ``greedy``).
"""

from __future__ import annotations

import dataclasses

import pytest
from conftest import CompiledPlans

from chekhov_campaign.biped import heading_jumps
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.records import RunReport
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.biped.plant import BipedConfig, BipedPlant
from chekhov_run.plants.biped.wbc_config import WbcConfig, WbcWeights
from chekhov_run.testing.harness import LiftoffKick, LiftoffRecorder
from chekhov_run.wiring import biped_origin, build_plant, default_config, schedule_biped_pushes

pytestmark = pytest.mark.slow  # MuJoCo episodes of 3 to 10 s simulated

#: Slack on window bounds for float rounding of tick times [s].
EPS = 1e-9


@pytest.fixture(scope="module")
def plans(compiled_plans: CompiledPlans) -> dict[str, QualitativeControlPlan]:
    """The walks as compiled by default: stepwise sections."""
    return {name: compiled_plans.load(name) for name in ("walk-2-steps", "walk-10-steps")}


def walk(
    qcp: QualitativeControlPlan,
    seed: int | None = None,
    fire: str | None = None,
    recorder: LiftoffRecorder | None = None,
) -> tuple[RunReport, BipedPlant]:
    """Dispatch a plan on the biped as ``qcp-run run --plant biped`` does (``--fire auto``,
    or the dispatcher's ``fire`` rule)."""
    plant, origin = build_plant("biped", qcp, seed)
    assert isinstance(plant, BipedPlant)
    if recorder is not None:
        plant.observers.append(recorder)
    config = default_config("biped")
    if fire is not None:
        config = dataclasses.replace(config, fire=fire)
    dispatcher = Dispatcher(qcp, plant, config, origin=origin)
    return dispatcher.run(), plant


def assert_walked(qcp: QualitativeControlPlan, report: RunReport, plant: BipedPlant) -> None:
    """Success, every event once and inside its windows, none forced; a clean robot."""
    assert report.succeeded, report.abort
    assert sorted(e.name for e in report.events) == sorted(qcp.events)
    for e in report.events:
        lo, hi = e.window
        assert lo - EPS <= e.time <= hi + EPS, f"{e.name} at {e.time} s outside {e.window}"
        lo, hi = e.static_window
        assert lo - EPS <= e.time <= hi + EPS, f"{e.name} at {e.time} s outside {e.static_window}"
        assert not e.forced, f"{e.name} was forced at its window's end"
    assert not plant.fallen
    assert plant.non_foot_contacts == 0
    assert plant.fallbacks == 0
    assert plant.support == "double"
    # Each step lands its foot once, before the plan's touchdown event (the gate).
    steps = sum(1 for name in qcp.events if name.startswith("touchdown_"))
    downs = [o for o in report.observed if o.kind == "touchdown" and o.time > 0.01]
    assert [o.subject for o in downs] == [("right", "left")[k % 2] for k in range(steps)]
    for k, o in enumerate(downs, start=1):
        assert o.time <= report.event_time(f"touchdown_{k}") + EPS


@pytest.mark.parametrize("seed", [None, 0], ids=["standing", "seed-0"])
def test_two_step_walk_succeeds_on_the_biped(
    plans: dict[str, QualitativeControlPlan], seed: int | None
) -> None:
    qcp = plans["walk-2-steps"]
    report, plant = walk(qcp, seed)
    assert_walked(qcp, report, plant)
    origin = report.origin
    # The feet stand on their new footprints (plan goals: ±1 cm), the CM rests between them.
    right_x = plant.state("right_foot_x").y - origin["right_foot_x"]
    left_x = plant.state("left_foot_x").y - origin["left_foot_x"]
    assert right_x == pytest.approx(0.2, abs=0.01)
    assert left_x == pytest.approx(0.4, abs=0.01)
    cm_x = plant.state("cm_x").y - origin["cm_x"]
    assert cm_x == pytest.approx(0.3, abs=0.01)
    assert abs(plant.state("cm_y").y - origin["cm_y"]) < 0.01
    assert abs(plant.state("cm_x").yd) < 0.02 and abs(plant.state("cm_y").yd) < 0.02


def test_ten_step_walk_succeeds_on_the_biped(plans: dict[str, QualitativeControlPlan]) -> None:
    qcp = plans["walk-10-steps"]
    report, plant = walk(qcp)
    assert_walked(qcp, report, plant)
    assert plant.state("cm_x").y - report.origin["cm_x"] == pytest.approx(1.9, abs=0.01)


def test_the_two_step_walk_on_the_paper_sections(constant_plans: CompiledPlans) -> None:
    """The paper's constant sections walk too (the baseline of docs/robustness.md).

    On the paper's ±1 cm lift-off regions: from the shipped walk's wider ones the constant
    setpoint misses a lift-off goal by 0.04 mm on the biped.
    """
    qcp = constant_plans.load("walk-2-steps-paper")
    assert qcp.tube_kind == "constant"
    report, plant = walk(qcp)
    assert_walked(qcp, report, plant)


#: Bound on the CM velocity error right after a lift-off [m/s] (issue 9).
LIFTOFF_ERROR = 0.02


@pytest.mark.parametrize("fire", ["greedy", "target"], ids=["earliest", "target"])
def test_two_step_walk_lifts_off_without_a_cm_kick(
    plans: dict[str, QualitativeControlPlan], fire: str
) -> None:
    """|ċ − ċ_law| ≤ 20 mm/s over the 50 ms after each lift-off, on both CM channels.

    Before the swing ramp (BipedConfig.swing_ramp = 0: the sole's 20 resp. 40 m/s² step
    demand at once) it was 71 and 151 mm/s on cm_x with target firing.
    """
    qcp = plans["walk-2-steps"]
    recorder = LiftoffRecorder(window=0.05)
    report, plant = walk(qcp, fire=fire, recorder=recorder)
    assert_walked(qcp, report, plant)
    kicks: list[LiftoffKick] = recorder.kicks()
    assert [k.stance for k in kicks] == ["left", "right"]
    for k in kicks:
        assert k.worst <= LIFTOFF_ERROR, k


def test_ten_step_walk_succeeds_with_earliest_firing(
    plans: dict[str, QualitativeControlPlan],
) -> None:
    qcp = plans["walk-10-steps"]
    report, plant = walk(qcp, fire="greedy")
    assert_walked(qcp, report, plant)
    assert plant.state("cm_x").y - report.origin["cm_x"] == pytest.approx(1.9, abs=0.01)


def _pushed_walk(
    qcp: QualitativeControlPlan,
    weights: WbcWeights,
    heading: float,
    impulse: float,
    when: float,
    edge_ticks: int | None = None,
) -> RunReport:
    """The walk under one 0.1 s pelvis push, on a biped whose QP has ``weights``.

    ``edge_ticks`` None: the biped preset's.
    """
    plant = BipedPlant(BipedConfig(wbc=WbcConfig(weights=weights)))
    jumps = heading_jumps(impulse, heading, when, plant.index.mass)
    schedule_biped_pushes(plant, jumps)
    config = default_config("biped")
    if edge_ticks is not None:
        config = config.but(edge_ticks=edge_ticks)
    dispatcher = Dispatcher(qcp, plant, config, origin=biped_origin(plant))
    dispatcher.disturbances.extend(jumps)
    return dispatcher.run()


@pytest.mark.slow
def test_a_lateral_push_at_a_lift_off_needs_the_soles_friction_for_the_lateral(
    plans: dict[str, QualitativeControlPlan],
) -> None:
    """5 N·s to the left at 2.551 s, 30 ms before the third swing starts on the left sole.

    The single support must put the CoP on the sole's outer edge while the CM brakes
    forward on its front edge. With the forward CM acceleration weighed as the lateral
    (the default), the swing leg's yaw reaction takes every corner's friction: the QP
    delivers 55–62 % of the lateral acceleration asked, its CoP 1.5 mm from the sole's
    centre, and the walk aborts in that single support at 2.71 s. With the forward
    weight at a tenth (``cm_x_single = 10``) the sole takes it and the walk finishes.
    Traced with every first target at its largest margin (``edge_ticks = 0``): the biped
    preset's targets off their windows' ends time this walk differently, and it aborts
    later, at 3.39 s in the next double support.
    """
    qcp = plans["walk-10-steps"]
    push = (90.0, 5.0, 2.551, 0)  # heading [deg], impulse [N·s], start [s], edge ticks
    even = _pushed_walk(qcp, WbcWeights(), *push)
    assert even.abort is not None and even.abort.activity == "single_3_cm_y", even.abort
    assert "touchdown_3" not in {e.name for e in even.events}
    report = _pushed_walk(qcp, WbcWeights(cm_x_single=10.0), *push)
    assert report.succeeded, report.abort
