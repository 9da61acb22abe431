"""A third robot written only as a description: Heron (``tests/robots/heron/``).

Heron differs from the home biped and the Booster T1 in what a real robot may: its hips
turn roll, yaw, pitch; some axes are negative; a light pelvis carries the legs and, on a
three-joint waist, a heavy chest; its feet touch the floor through four capsules each;
its actuators are position servos with force ranges (gear 2 on the hip pitches), motors
with gear and control ranges, and joints with only an ``actuatorfrcrange``; its geoms
default to ``contype="2"``; its heaviest body, the trunk, is the chest, not the base. The
expected values below are read off ``heron.xml`` (its masses and lengths by hand, its
CM with MuJoCo on the file as published), not from the loader.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

from chekhov_run.exceptions import RobotDescriptionError
from chekhov_run.plants.biped.loading import biped_index, load_robot
from chekhov_run.plants.biped.standing import stand
from chekhov_run.plants.biped.wbc import WbcConfig

HERON = Path(__file__).resolve().parent / "robots" / "heron"
DESCRIPTION = HERON / "heron.yaml"
XML = HERON / "heron.xml"
G = 9.81  # [m/s²] the model's gravity (MuJoCo's default)


def _body_masses(xml: Path) -> float:
    """Σ over bodies: its ``<inertial>`` mass if it has one, else its geoms' ``mass``."""
    total = 0.0
    for body in ET.parse(xml).getroot().iter("body"):
        inertial = body.find("inertial")
        if inertial is not None:
            total += float(inertial.get("mass", "0"))
        else:
            total += sum(float(g.get("mass", "nan")) for g in body.findall("geom"))
    return total


def test_heron_loads_and_its_sizes_are_the_files() -> None:
    robot = load_robot(DESCRIPTION)
    # Mass: the file's bodies, 3 + 0.3 + 0.3 + 6 + 2 × 1.2 (arms) + 2 × 5.3 (legs) kg.
    assert _body_masses(XML) == pytest.approx(22.6)
    assert robot.mass == pytest.approx(22.6, abs=1e-9)
    # Sole: the four capsules' ends, x from −0.075 to 0.115, y ±0.045, 0.035 + 0.015 below
    # the ankle roll: a 0.19 × 0.09 rectangle, each corner once (two capsules meet there).
    for foot in ("left", "right"):
        sole = robot.sole[foot]
        assert len(sole) == 4
        corners = {(round(x, 9), round(y, 9)) for x, y in sole[:, :2]}
        assert corners == {(-0.075, -0.045), (0.115, -0.045), (0.115, 0.045), (-0.075, 0.045)}
        assert sole[:, 2] == pytest.approx(-0.05, abs=1e-9)
        assert robot.sole_size(foot) == pytest.approx((0.19, 0.09), abs=1e-9)
        assert robot.sole_centre(foot) == pytest.approx([0.02, 0.0, -0.05], abs=1e-9)
        # Legs, straight: hip roll → yaw 0.05, yaw → pitch 0.05, thigh 0.32 to the knee;
        # shank 0.30; ankle 0.05 above the sole.
        leg = robot.legs[foot]
        assert leg.thigh == pytest.approx(0.42, abs=1e-9)
        assert leg.shank == pytest.approx(0.30, abs=1e-9)
        assert leg.ankle_height == pytest.approx(0.05, abs=1e-9)
        assert leg.length == pytest.approx(0.77, abs=1e-9)
    assert robot.hip_width == pytest.approx(0.17, abs=1e-9)
    assert robot.step_width == pytest.approx(0.17, abs=1e-9)
    # CM height: MuJoCo on the published file at "ready" (soles at z = 0 by construction).
    published = mujoco.MjModel.from_xml_path(str(XML))
    data = mujoco.MjData(published)
    mujoco.mj_resetDataKeyframe(published, data, published.key("ready").id)
    mujoco.mj_forward(published, data)
    z = float(data.subtree_com[published.body("pelvis").id][2])
    assert z == pytest.approx(0.7057, abs=1e-4)
    assert robot.cm_height == pytest.approx(z, abs=1e-4)
    assert robot.omega == pytest.approx(math.sqrt(G / z), rel=1e-4)
    assert robot.trunk_lean == 0.0  # 70 N·m hip rolls hold one leg upright (0.27 of it)


def test_herons_torque_limits_come_from_whichever_its_file_gives() -> None:
    robot = load_robot(DESCRIPTION)
    expected = {
        # position servos: forcerange (× gear 2 on the hip pitches: τ = gear · f)
        "waist_yaw": 30.0,
        "waist_roll": 40.0,
        "waist_pitch": 40.0,
        "left_hip_roll": 70.0,
        "left_hip_yaw": 35.0,
        "left_hip_pitch": 90.0,
        # motors: ctrlrange × gear
        "left_knee": 120.0,  # 40 × 3
        "left_ankle_pitch": 45.0,  # 1.5 × 30
        "right_hip_roll": 70.0,
        "right_hip_yaw": 35.0,
        "right_hip_pitch": 90.0,
        "right_knee": 120.0,
        "right_ankle_pitch": 45.0,
        # no actuator, only the joint's actuatorfrcrange: the arms, then the ankle rolls
        "left_shoulder_pitch": 15.0,
        "left_shoulder_roll": 15.0,
        "left_shoulder_yaw": 8.0,
        "left_elbow": 10.0,
        "right_shoulder_pitch": 15.0,
        "right_shoulder_roll": 15.0,
        "right_shoulder_yaw": 8.0,
        "right_elbow": 10.0,
        "left_ankle_roll": 25.0,
        "right_ankle_roll": 25.0,
    }
    assert robot.torque_limit == expected
    assert list(robot.actuated_joints) == list(expected)
    # Every hinge of the file is driven: nothing hangs limp.
    assert robot.model.nu == robot.model.njnt - 1 == 23


def test_herons_feet_meet_the_loaders_floor() -> None:
    # Its geoms default to contype 2, conaffinity 1; the loader's floor takes MuJoCo's own
    # defaults (1, 1), not the file's <default>, so the capsules touch it.
    robot = load_robot(DESCRIPTION)
    m = robot.model
    data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, data, m.key("ready").id)
    data.qpos[2] -= 0.001  # [m] 1 mm into the floor
    mujoco.mj_forward(m, data)
    index = biped_index(robot)
    floor = index.floor_geom
    assert (m.geom_contype[floor], m.geom_conaffinity[floor]) == (1, 1)
    feet = {g for f in ("left", "right") for g in index.corner_geoms[f]}
    assert len(feet) == 8  # four capsules a foot
    touching = {int(g) for c in data.contact[: data.ncon] for g in (c.geom1, c.geom2)}
    assert feet <= touching


def test_herons_trunk_is_its_chest_and_a_trunk_cm_offset_moves_the_chest() -> None:
    # The model error's CM offset is the trunk's (the heaviest body): Heron's 6 kg chest,
    # not its 3 kg floating pelvis. The robot's CM moves 6 / 22.6 of the offset.
    from chekhov_run.plants.biped.model_errors import ModelError

    robot = load_robot(DESCRIPTION)
    index = biped_index(robot)
    assert robot.model.body(index.trunk_body).name == "chest"
    assert index.root_body == robot.model.body("pelvis").id
    model = robot.model.__copy__()
    ModelError(cm_offset=(0.01, 0.0, 0.0)).apply(model, index)
    moved = model.body_ipos - robot.model.body_ipos
    assert np.flatnonzero(np.abs(moved).sum(axis=1)).tolist() == [index.trunk_body]
    assert moved[index.trunk_body] == pytest.approx([0.01, 0.0, 0.0])


@pytest.mark.parametrize("name", ["biped", "booster_t1"])
def test_the_shipped_robots_trunks_are_their_bases(
    name: str, request: pytest.FixtureRequest
) -> None:
    # So the trunk's CM offset and the trunk task change nothing on them: the pelvis task
    # already holds their trunk, and the offset moves the body it moved before.
    if name == "booster_t1":
        request.getfixturevalue("menagerie_t1")
    index = biped_index(load_robot(name))
    assert index.trunk_body == index.root_body


def _refusal(tmp_path: Path, xml_text: str) -> str:
    """Load Heron's description beside ``xml_text`` in ``tmp_path``: the error's message."""
    (tmp_path / "heron.xml").write_text(xml_text, encoding="utf-8")
    (tmp_path / "heron.yaml").write_text(DESCRIPTION.read_text(encoding="utf-8"), "utf-8")
    with pytest.raises(RobotDescriptionError) as caught:
        load_robot(tmp_path / "heron.yaml")
    return str(caught.value)


def test_heron_without_its_keyframe_is_refused_at_stance(tmp_path: Path) -> None:
    text = XML.read_text(encoding="utf-8")
    start, end = text.index("  <keyframe>"), text.index("</keyframe>") + len("</keyframe>")
    assert _refusal(tmp_path, text[:start] + text[end:]) == (
        f"{tmp_path / 'heron.yaml'}:10: stance: the model has no keyframe 'ready'; keyframes: none"
    )


def test_heron_floating_above_the_floor_at_its_keyframe_is_refused(tmp_path: Path) -> None:
    text = XML.read_text(encoding="utf-8").replace('qpos="0 0 0.7624 ', 'qpos="0 0 0.7824 ')
    assert _refusal(tmp_path, text) == (
        f"{tmp_path / 'heron.yaml'}:10: stance: at 'ready' the left sole is 20.0 mm above the "
        "floor (z = 0 m): a stance keyframe stands on it (within 5 mm)"
    )


def test_heron_behind_another_free_body_is_refused_at_base(tmp_path: Path) -> None:
    # The whole-body QP's base rows are dofs 0–5: the robot's free joint comes first.
    prop = '<body name="prop" pos="1 0 0.1"><freejoint/><geom size="0.05" mass="0.1"/></body>'
    text = XML.read_text(encoding="utf-8")
    text = text.replace('    <body name="pelvis"', f'    {prop}\n    <body name="pelvis"', 1)
    text = text.replace('qpos="0 0 0.7624 ', 'qpos="1 0 0.1 1 0 0 0 0 0 0.7624 ', 1)
    assert _refusal(tmp_path, text) == (
        f"{tmp_path / 'heron.yaml'}:5: base: 'pelvis''s free joint is not the model's first "
        "joint (its dofs start at 6): the robot comes first in the file"
    )


def test_a_gait_sized_to_heron_from_the_command_line(tmp_path: Path) -> None:
    from chekhov_compile.cli import app

    out = tmp_path / "walk.yaml"
    args = ["gait", "--robot", str(DESCRIPTION), "--steps", "10", "-o", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    text = out.read_text(encoding="utf-8")
    assert "10 step(s) of 0.179 m" in text  # 0.2 m × 0.77 / 0.86
    assert "z = 0.706 m" in text  # its stance CM height: its knees are bent enough


@pytest.mark.slow
def test_heron_stands_ten_seconds_from_ready_under_torque_control() -> None:
    run = stand(load_robot(DESCRIPTION), 10.0)
    assert run.duration == pytest.approx(10.0)
    assert run.fall_time is None and run.fault == "" and run.qp_failures == 0
    assert abs(run.base_height - run.base_height[0]).max() < 0.002  # [m]
    assert run.cm_drift < 0.002  # [m]
    assert run.max_torque_ratio < WbcConfig().torque_margin


@pytest.mark.slow
def test_heron_walks_its_gaits_ten_steps(tmp_path: Path) -> None:
    # What a user runs: qsp-compile gait --robot heron.yaml, qsp-compile, qcp-run run.
    from chekhov_compile.artifact_writer import write_artifact
    from chekhov_compile.cli import app
    from chekhov_compile.compiler import compile_file
    from chekhov_run import load
    from chekhov_run.dispatch.config import PRESETS
    from chekhov_run.dispatch.dispatcher import Dispatcher
    from chekhov_run.plants.registry import PlantOptions, build

    plan = tmp_path / "walk.yaml"
    args = ["gait", "--robot", str(DESCRIPTION), "--steps", "10", "-o", str(plan)]
    assert CliRunner().invoke(app, args).exit_code == 0
    write_artifact(tmp_path / "walk.qcp.h5", compile_file(plan))
    qcp = load(tmp_path / "walk.qcp.h5")
    built = build("biped", qcp, None, PlantOptions(robot=str(DESCRIPTION)))
    plant = built.plant
    model = plant.model  # type: ignore[attr-defined]
    waist = [model.jnt_qposadr[model.joint(f"waist_{a}").id] for a in ("yaw", "roll", "pitch")]
    peak = np.zeros(3)  # [rad] the waist's largest |q| per joint

    def watch(p: object) -> None:
        np.maximum(peak, np.abs(p.data.qpos[waist]), out=peak)  # type: ignore[attr-defined]

    plant.observers.append(watch)  # type: ignore[attr-defined]
    report = Dispatcher(qcp, plant, PRESETS["biped"], origin=built.origin).run()
    assert report.succeeded, report
    assert plant.fall_time is None  # type: ignore[attr-defined]
    # The chest held upright (the trunk task): measured within 0.022 rad all walk; with
    # the pelvis held alone it was thrown to (0.80, 0.49, 0.75) rad at the final stop.
    assert peak.max() < 0.05, peak
