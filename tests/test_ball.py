"""The ball in the biped's scene: its rolling, its launch, its prediction, the kick test.

The ball meets every collision geom of the robot: ``tests/test_ball_scene.py``.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.biped.ball import (
    BALL_MASS,
    DECELERATION,
    Approach,
    BallConfig,
    BallWorld,
    attach,
    build_scene,
    measure_deceleration,
)
from chekhov_run.plants.biped.model import BipedIndex, load_model

KICK_POINT = (0.64, -0.1)  # [m]


class _Sim:
    """The scene stepped by MuJoCo alone (no controller: the robot sags, the ball rolls)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, self.data, model.key("stand").id)

    def run(self, world: BallWorld, duration: float) -> None:
        for _ in range(round(duration / self.model.opt.timestep)):
            mujoco.mj_step(self.model, self.data)
            world(self)


def test_the_rolling_deceleration_is_the_documented_constant() -> None:
    measured = measure_deceleration()
    assert measured == pytest.approx(DECELERATION, abs=0.005)
    assert 0.3 <= measured <= 0.6  # grass-like turf


def test_the_scene_leaves_the_biped_unchanged() -> None:
    scene = build_scene(BallConfig(arrival=2.0, kick_point=KICK_POINT))
    biped = load_model()
    a, b = BipedIndex.from_model(scene.model), BipedIndex.from_model(biped)
    assert a.mass == b.mass
    assert np.array_equal(a.actuated_dofs, b.actuated_dofs)
    assert np.array_equal(a.nominal_qpos[: biped.nq], b.nominal_qpos)
    ball = scene.model.body("ball").id
    assert scene.model.body_mass[ball] == pytest.approx(BALL_MASS)
    assert scene.model.nv == biped.nv + 6  # the ball's free joint, last


@pytest.mark.parametrize("arrival", [1.6, 2.4, 2.85, 3.3])
@pytest.mark.parametrize("approach", ["side", "ahead"])
def test_the_launch_reaches_the_kick_point_at_the_asked_time(
    arrival: float, approach: Approach
) -> None:
    scene = build_scene(BallConfig(arrival=arrival, kick_point=KICK_POINT, approach=approach))
    world = BallWorld(scene)
    _Sim(scene.model).run(world, arrival + 0.05)
    assert world.arrival is not None
    assert abs(world.arrival - arrival) <= 0.010  # [s]
    assert abs(world.arrival - arrival) <= 0.001  # measured: within 0.1 ms


def test_the_prediction_converges_and_keeps_its_accuracy() -> None:
    arrival = 2.85
    scene = build_scene(
        BallConfig(arrival=arrival, kick_point=KICK_POINT, observation_noise=0.005, seed=3)
    )
    world = BallWorld(scene)
    _Sim(scene.model).run(world, arrival + 0.05)
    late = [p for p in world.predictions if p.at > 1.0]
    assert late, "no prediction after 1 s"
    for p in late:
        assert abs(p.time - arrival) <= p.accuracy, p
    accuracies = [p.accuracy for p in late]
    assert accuracies[-1] < accuracies[0]
    assert accuracies[-1] < 0.01  # [s] a few samples before the arrival
    report = world.report()
    assert report.predicted == pytest.approx(arrival, abs=report.prediction_accuracy)


def test_without_noise_the_prediction_is_within_a_millisecond() -> None:
    arrival = 2.4
    scene = build_scene(BallConfig(arrival=arrival, kick_point=KICK_POINT))
    world = BallWorld(scene)
    _Sim(scene.model).run(world, arrival)
    assert all(abs(p.time - arrival) < 0.001 for p in world.predictions)
    assert all(abs(p.time - arrival) <= p.accuracy for p in world.predictions)


def test_a_ball_hit_by_nothing_is_not_kicked() -> None:
    scene = build_scene(BallConfig(arrival=1.0, kick_point=KICK_POINT, lateral_offset=0.5))
    world = BallWorld(scene)
    _Sim(scene.model).run(world, 2.0)
    report = world.report()
    assert report.arrival == pytest.approx(1.0, abs=0.001)
    assert not report.kicked
    assert report.ball_speed_after is None and report.contact_time is None


def test_a_ball_struck_by_the_plate_is_kicked() -> None:
    # The ball rolls from ahead into the right foot's plate, held still: a bounce back,
    # not a kick (wrong way); then the plate pushed forward through it: a kick.
    scene = build_scene(BallConfig(arrival=0.5, kick_point=KICK_POINT, approach="ahead"))
    sim = _Sim(scene.model)
    world = BallWorld(scene)
    m, d = sim.model, sim.data
    plate = scene.model.geom("r_kick_plate").id  # the right foot's, part of biped.xml
    # Park the ball just ahead of the plate, still, and drive the plate into it by moving
    # the whole robot forward (its free joint) at 2 m/s.
    mujoco.mj_forward(m, d)
    front = d.geom_xpos[plate].copy()
    j = m.joint("ball")
    qa, va = int(j.qposadr[0]), int(j.dofadr[0])
    d.qpos[qa : qa + 3] = [front[0] + 0.01 + 0.115, front[1], 0.11]
    d.qvel[va : va + 6] = 0.0
    m.opt.gravity[:] = 0.0  # the robot floats: only the push matters
    for _ in range(300):
        d.qvel[:6] = [2.0, 0, 0, 0, 0, 0]
        mujoco.mj_step(m, d)
        world(sim)
    report = world.report()
    assert report.contact_time is not None
    assert report.kicked, report
    assert report.ball_speed_after is not None and report.ball_speed_after >= 1.0
    assert abs(report.direction_after or 0.0) <= 30.0


def test_attach_refuses_a_plant_of_another_scene() -> None:
    scene = build_scene(BallConfig(arrival=1.0, kick_point=KICK_POINT))

    class Other:
        model = load_model()

    with pytest.raises(PlantError, match=r"does not simulate the ball's scene"):
        attach(Other(), scene)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"arrival": 0.0}, "ball arrival must be a time > 0 [s]; got 0.0"),
        ({"arrival": 1.0, "approach": "above"}, "ball approach must be side or ahead"),
        ({"arrival": 1.0, "arrival_speed": -1.0}, "ball arrival_speed must be > 0 [m/s]"),
        ({"arrival": 1.0, "observation_noise": -0.1}, "ball observation_noise must be >= 0"),
    ],
)
def test_bad_ball_configs_are_refused(options: dict[str, object], message: str) -> None:
    with pytest.raises(PlantError) as info:
        BallConfig(kick_point=KICK_POINT, **options)  # type: ignore[arg-type]
    assert str(info.value).startswith(message)


def test_the_sensor_counts_the_robots_contacts_with_the_world_and_not_the_balls() -> None:
    from chekhov_run.plants.biped.model import FEET, Sensor

    scene = build_scene(BallConfig(arrival=1.5, kick_point=KICK_POINT))
    model = scene.model
    index = BipedIndex.from_model(model)
    pair = Sensor(model, index).pair_kind
    floor, ball = index.floor_geom, scene.ball_geom
    plate = model.geom("r_kick_plate").id
    for k, foot in enumerate(FEET):
        assert all(pair[g, floor] == k == pair[floor, g] for g in index.corner_geoms[foot])
    pelvis = [g for g in range(model.ngeom) if model.geom_bodyid[g] == index.root_body]
    assert pelvis and all(pair[g, floor] == 2 for g in pelvis)  # a fall
    assert pair[ball, floor] == pair[floor, ball] == 3  # not the robot's
    assert pair[plate, ball] == pair[ball, plate] == 3  # the kick, no fall
    corner = index.corner_geoms["left"][0]
    assert pair[corner, ball] == 3
    assert all(pair[g, ball] == pair[ball, g] == 3 for g in pelvis)  # the ball against it
    assert pair[plate, floor] == 2  # the plate is part of the foot: on the floor, a fall


@pytest.mark.slow
def test_the_standing_biped_sees_the_ball_pass_without_falling() -> None:
    from chekhov_run.plants.biped.plant import BipedPlant

    arrival = 1.5
    scene = build_scene(BallConfig(arrival=arrival, kick_point=(0.64, 0.0)))
    plant = BipedPlant(model=scene.model)
    world = attach(plant, scene)
    plant.advance(arrival + 0.3)
    assert not plant.fallen
    assert plant.non_foot_contacts == 0
    assert world.arrival is not None and abs(world.arrival - arrival) <= 0.010
    assert not world.kicked
    assert math.isfinite(world.report().predicted or math.nan)


@pytest.mark.slow
def test_the_ball_plant_reports_the_arrival_and_its_predictions() -> None:
    from chekhov_run.plants.biped.ball import BallBipedPlant

    arrival = 0.6
    plant = BallBipedPlant(build_scene(BallConfig(arrival=arrival, kick_point=(0.64, 0.0))))
    seen = []
    for _ in range(70):
        seen += [e for e in plant.advance(0.01) if e.subject == "ball_arrives"]
    predictions = [e for e in seen if e.kind == "prediction"]
    arrivals = [e for e in seen if e.kind == "contingent"]
    assert predictions and all(e.time <= arrival + 0.001 for e in predictions)
    assert all(abs(e.predicted - arrival) <= e.accuracy for e in predictions)
    assert len(arrivals) == 1 and arrivals[0].time == pytest.approx(arrival, abs=0.001)
    assert not plant.fallen
