"""The ball meets the robot as it is: its contacts with every collision geom, on two robots."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.biped.ball import (
    BALL_RADIUS,
    BallConfig,
    Scene,
    ball_collision_bits,
    build_scene,
    kick_height_for,
    kick_reach,
)
from chekhov_run.plants.biped.model import BipedIndex, load_model
from chekhov_run.plants.biped.robot import Robot

KICK_POINT = (0.64, -0.1)  # [m]


@pytest.fixture(scope="module")
def t1(menagerie_t1: Path) -> Robot:
    from chekhov_run.plants.registry import load_described

    return load_described("booster_t1")


def _collides(model: mujoco.MjModel, a: int, b: int) -> bool:
    """MuJoCo's filter: ``contype_a & conaffinity_b`` or ``contype_b & conaffinity_a``."""
    ta, ca = int(model.geom_contype[a]), int(model.geom_conaffinity[a])
    tb, cb = int(model.geom_contype[b]), int(model.geom_conaffinity[b])
    return bool(ta & cb or tb & ca)


def _robot_geoms(model: mujoco.MjModel, scene: Scene) -> list[int]:
    ball = scene.model.body("ball").id
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] not in (0, ball)]


def _touches(scene: Scene, geom: int, offset: np.ndarray) -> bool:
    """Put the ball at the geom's centre + ``offset``, at rest; whether MuJoCo finds a contact."""
    m = scene.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    qa = int(m.joint("ball").qposadr[0])
    d.qpos[qa : qa + 3] = d.geom_xpos[geom] + offset
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    pairs = {tuple(sorted(p)) for p in d.contact.geom[: d.ncon].tolist()}
    return tuple(sorted((geom, scene.ball_geom))) in pairs


def test_the_ball_collides_with_every_collision_geom_of_the_home_biped() -> None:
    scene = build_scene(BallConfig(arrival=1.5, kick_point=KICK_POINT))
    m = scene.model
    colliding = [g for g in _robot_geoms(m, scene) if m.geom_contype[g] or m.geom_conaffinity[g]]
    assert len(colliding) > 20  # pelvis, torso, legs, corner spheres, the kick plates
    assert all(_collides(m, scene.ball_geom, g) for g in colliding)
    assert _collides(m, scene.ball_geom, m.geom("floor").id)
    # The visual foot boxes collide with nothing, the ball included.
    assert not _collides(m, scene.ball_geom, m.geom("l_foot").id)
    # MuJoCo finds the contact: the ball against the stance shank (it used to roll through).
    shank = m.geom("l_shank").id
    assert _touches(scene, shank, np.array([0.0, 0.04 + BALL_RADIUS - 0.005, 0.0]))


def test_the_home_biped_kicks_with_the_plate_of_its_foot() -> None:
    scene = build_scene(BallConfig(arrival=1.5, kick_point=KICK_POINT))
    m = scene.model
    plate = m.geom("r_kick_plate").id
    assert scene.kick_foot == "right" and scene.kick_body == m.body("r_foot").id
    assert plate in scene.kick_geoms
    assert set(scene.kick_geoms) == {m.geom(f"r_c{i}").id for i in range(4)} | {plate}
    assert m.geom_priority[plate] == 1  # its own contact
    assert m.body_mass[scene.kick_body] == pytest.approx(1.0 + 4 * 0.01)  # the plate: none
    assert _touches(scene, plate, np.array([0.01 + BALL_RADIUS - 0.005, 0.0, 0.0]))
    # The plate spans the ball's centre at the plan's 5 cm: the reach is 0.13 + 0.11 m.
    assert kick_reach("right", 0.05) == pytest.approx(0.13 + BALL_RADIUS)
    assert kick_height_for("right") == pytest.approx(BALL_RADIUS - 0.16)
    # The plates change nothing of the walking robot: massless, below the soles' reach.
    index = BipedIndex.from_model(load_model())
    assert index.mass == pytest.approx(40.08, abs=1e-9)


def test_the_t1_scene_is_the_t1_and_a_ball_colliding_with_all_of_it(t1: Robot) -> None:
    scene = build_scene(BallConfig(arrival=1.5, kick_point=KICK_POINT), robot=t1)
    m, own = scene.model, t1.model
    # Nothing added to the robot: one geom, one body and one joint more (the ball's), last.
    assert (m.ngeom, m.nbody, m.njnt) == (own.ngeom + 1, own.nbody + 1, own.njnt + 1)
    assert scene.ball_geom == own.ngeom and m.body("ball").id == own.nbody
    assert [m.geom(g).name for g in range(own.ngeom)] == [
        own.geom(g).name for g in range(own.ngeom)
    ]
    assert np.array_equal(m.geom_size[: own.ngeom], own.geom_size)
    assert np.array_equal(m.geom_contype[: own.ngeom], own.geom_contype)
    colliding = [g for g in _robot_geoms(m, scene) if m.geom_contype[g] or m.geom_conaffinity[g]]
    assert len(colliding) == 12  # trunk, head, arms, hips, shanks, feet: Menagerie's
    assert all(_collides(m, scene.ball_geom, g) for g in colliding)
    # The meshes are visual: no contact, the ball's neither.
    visual = [g for g in _robot_geoms(m, scene) if g not in colliding]
    assert visual and not any(_collides(m, scene.ball_geom, g) for g in visual)
    # It kicks with its own foot: the published box, no plate.
    foot = m.body("right_foot_link").id
    assert scene.kick_body == foot and len(scene.kick_geoms) == 1
    (box,) = scene.kick_geoms
    assert m.geom_bodyid[box] == foot and m.geom_type[box] == mujoco.mjtGeom.mjGEOM_BOX
    assert m.geom_priority[box] == 0 and np.allclose(m.geom_solref[box], [0.02, 1.0])
    assert _touches(scene, box, np.array([0.1115 + BALL_RADIUS - 0.005, 0.0, 0.0]))
    (shank,) = [g for g in colliding if m.body(m.geom_bodyid[g]).name == "Shank_Right"]
    assert m.geom_type[shank] == mujoco.mjtGeom.mjGEOM_CYLINDER  # r = 5 cm, the stance shin
    assert _touches(scene, shank, np.array([0.05 + BALL_RADIUS - 0.005, 0.0, 0.0]))
    # The launch is in the T1's stance keyframe: its reset rolls the ball.
    key = m.key(t1.description.stance).id
    qa = int(m.joint("ball").qposadr[0])
    assert np.allclose(m.key_qpos[key, qa : qa + 3], scene.launch.position)


def test_the_t1s_foot_meets_the_ball_where_its_box_is(t1: Robot) -> None:
    # The 3 cm box's top edge 3 cm below the ball's centre with the sole 5 cm up; its face
    # at the centre's height from 8 cm up (the T1 plan's kick height).
    assert kick_reach("right", 0.05, t1) == pytest.approx(0.1115 + math.sqrt(0.11**2 - 0.03**2))
    assert kick_reach("right", 0.08, t1) == pytest.approx(0.1115 + BALL_RADIUS)
    assert kick_height_for("right", t1) == pytest.approx(0.08)
    with pytest.raises(PlantError, match="passes the ball"):
        kick_reach("right", 0.3, t1)  # over it


def test_the_ball_only_collision_bits_are_the_union_of_the_models() -> None:
    model = load_model()
    contype, conaffinity = ball_collision_bits(model)
    assert (contype, conaffinity) == (1, 1)  # the floor 1/1, the robot 0/1
