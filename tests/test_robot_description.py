"""Robot descriptions: the YAML, its names against the model, each error at its line."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from chekhov_run.exceptions import RobotDescriptionError
from chekhov_run.plants.biped.description import main as schema_main
from chekhov_run.plants.biped.description import read_description, render_schema
from chekhov_run.plants.biped.loading import (
    corner_site,
    description_path,
    load_robot,
    shipped_descriptions,
    sole_site,
)
from chekhov_run.plants.biped.model import load_model

ROOT = Path(__file__).resolve().parent.parent
BIPED_XML = ROOT / "chekhov_run" / "plants" / "biped" / "biped.xml"
SCHEMA = ROOT / "schemas" / "robot.schema.json"

HOME = """\
name: test
model: {path: biped.xml}
base: pelvis
feet: {left: l_foot, right: r_foot}
legs:
  left: [l_hip_yaw, l_hip_roll, l_hip_pitch, l_knee, l_ankle_pitch, l_ankle_roll]
  right: [r_hip_yaw, r_hip_roll, r_hip_pitch, r_knee, r_ankle_pitch, r_ankle_roll]
stance: stand
"""


def _write(tmp_path: Path, text: str, xml: str | None = None) -> Path:
    (tmp_path / "biped.xml").write_text(BIPED_XML.read_text() if xml is None else xml)
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    return path


def _error(path: Path) -> RobotDescriptionError:
    with pytest.raises(RobotDescriptionError) as caught:
        load_robot(path)
    return caught.value


def test_a_description_in_a_temporary_folder_loads(tmp_path: Path) -> None:
    robot = load_robot(_write(tmp_path, HOME))
    assert robot.name == "test" and robot.model.nu == 12


@pytest.mark.parametrize(
    ("old", "new", "line", "message"),
    [
        (
            "base: pelvis",
            "base: pelvsi",
            3,
            "base: the model has no body 'pelvsi' (did you mean 'pelvis'?)",
        ),
        (
            "base: pelvis",
            "base: l_thigh",
            3,
            "base: 'l_thigh' has no free joint: the base is the floating body",
        ),
        (
            "right: r_foot}",
            "right: r_toe}",
            4,
            "feet.right: the model has no body 'r_toe'",
        ),
        (
            "l_knee, l_ankle_pitch",
            "l_kne, l_ankle_pitch",
            6,
            "legs.left[3]: the model has no joint 'l_kne' (did you mean 'l_knee'?)",
        ),
        (
            "[l_hip_yaw, l_hip_roll, l_hip_pitch, l_knee,",
            "[l_hip_yaw, l_hip_roll, l_knee, l_hip_pitch,",
            6,
            "legs.left[3]: 'l_hip_pitch' is not below 'l_knee' (a leg goes hip to ankle)",
        ),
        (
            "l_ankle_pitch, l_ankle_roll]",
            "l_ankle_pitch]",
            6,
            "legs.left: a leg has 6 joints, hip to ankle (three hip joints, the knee, two "
            "ankle joints); got 5",
        ),
        (
            "left: [l_hip_yaw, l_hip_roll, l_hip_pitch, l_knee, l_ankle_pitch, l_ankle_roll]",
            "left: [r_hip_yaw, r_hip_roll, r_hip_pitch, r_knee, r_ankle_pitch, r_ankle_roll]",
            4,
            "feet.left: 'l_foot' is not below its leg's last joint 'r_ankle_roll'",
        ),
        (
            "stance: stand",
            "stance: home",
            8,
            "stance: the model has no keyframe 'home'; keyframes: 'stand'",
        ),
        (
            "model: {path: biped.xml}",
            "model: {path: robots/biped.xml}",
            2,
            "model.path: model file not found: {tmp}/robots/biped.xml",
        ),
        (
            "stance: stand",
            "stance: stand\nstanse: stand",
            9,
            "stanse: unknown key (did you mean 'stance'?); the keys here: name, model, base, "
            "feet, legs, stance, timestep",
        ),
        (
            "feet: {left: l_foot, right: r_foot}",
            "feet: {left: l_foot, right: r_foot",
            5,
            "invalid YAML: expected ',' or '}', but got ':'",
        ),
    ],
)
def test_a_bad_description_names_the_key_and_its_line(
    tmp_path: Path, old: str, new: str, line: int, message: str
) -> None:
    assert old in HOME
    path = _write(tmp_path, HOME.replace(old, new))
    error = _error(path)
    expected = message.replace("{tmp}", str(tmp_path.resolve()))
    assert str(error) == f"{path}:{line}: {expected}"


def test_every_shape_problem_is_reported_at_once(tmp_path: Path) -> None:
    text = HOME.replace("stance: stand", "stance: [stand]").replace("base: pelvis\n", "")
    path = _write(tmp_path, text + "timestep: -1\n")
    assert str(_error(path)).splitlines() == [
        f"{path}:1: base: missing key",
        f"{path}:7: stance: Input should be a valid string",
        f"{path}:8: timestep: Input should be greater than 0",
    ]


def test_a_foot_without_collision_geoms_is_named(tmp_path: Path) -> None:
    # The right foot's corner spheres and kick plate made non-colliding: the foot box never
    # collided.
    xml = (
        BIPED_XML.read_text()
        .replace('<geom name="r_c', '<geom contype="0" conaffinity="0" name="r_c')
        .replace('<geom name="r_kick', '<geom contype="0" conaffinity="0" name="r_kick')
    )
    path = _write(tmp_path, HOME, xml)
    assert str(_error(path)) == (
        f"{path}:4: feet.right: 'r_foot': the foot has no collision geom "
        "(contype or conaffinity set)"
    )


def test_a_joint_without_a_torque_limit_is_named(tmp_path: Path) -> None:
    xml = BIPED_XML.read_text().replace(
        '<motor name="r_knee" joint="r_knee" ctrlrange="-200 200"/>', ""
    )
    path = _write(tmp_path, HOME, xml)
    assert str(_error(path)) == (
        f"{path}:7: legs.right[3]: 'r_knee' has no actuator and no actuatorfrcrange: its "
        "torque limit is unknown"
    )


def test_an_unknown_menagerie_robot_and_file_are_named(tmp_path: Path) -> None:
    path = tmp_path / "robot.yaml"
    path.write_text(HOME.replace("{path: biped.xml}", "{menagerie: booster_t2}"))
    assert str(_error(path)) == (
        f"{path}:2: model.menagerie: Unknown robot 'booster_t2'. Did you mean 'booster_t1'? "
        "(MENAGERIE_ROOT names a checkout)"
    )


def test_a_missing_menagerie_file_is_named(tmp_path: Path, menagerie_t1: Path) -> None:
    path = tmp_path / "robot.yaml"
    path.write_text(HOME.replace("{path: biped.xml}", "{menagerie: booster_t1, file: t2.xml}"))
    assert str(_error(path)) == (
        f"{path}:2: model.file: no t2.xml in {menagerie_t1}; there: scene.xml, t1.xml"
    )


def test_a_robot_missing_from_the_menagerie_root_is_named(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path / "empty"))
    path = tmp_path / "robot.yaml"
    path.write_text(HOME.replace("{path: biped.xml}", "{menagerie: booster_t1}"))
    assert str(_error(path)) == (
        f"{path}:2: model.menagerie: 'booster_t1' not found under "
        f"MENAGERIE_ROOT={tmp_path / 'empty'} (MENAGERIE_ROOT names a checkout)"
    )


def test_an_unknown_robot_name_lists_the_shipped_ones() -> None:
    with pytest.raises(RobotDescriptionError) as caught:
        description_path("booster")
    assert str(caught.value) == (
        "booster: no robot named 'booster' (did you mean 'booster_t1'?); shipped: biped, "
        "booster_t1; or give a description file (.yaml)"
    )


def test_the_check_command_exits_1_with_the_problem_and_no_traceback(tmp_path: Path) -> None:
    path = _write(tmp_path, HOME.replace("stance: stand", "stance: home"))
    done = subprocess.run(
        [sys.executable, "-m", "chekhov_run.plants.biped.loading", str(path)],
        capture_output=True,
        text=True,
        check=False,
        env={**os.environ},
    )
    assert done.returncode == 1
    assert (
        done.stderr == f"{path}:8: stance: the model has no keyframe 'home'; keyframes: 'stand'\n"
    )
    assert done.stdout == ""


# -- the shipped descriptions -----------------------------------------------------------


def test_the_shipped_descriptions_are_the_home_biped_and_the_t1() -> None:
    assert sorted(shipped_descriptions()) == ["biped", "booster_t1"]
    for path in shipped_descriptions().values():
        assert read_description(path).description.name == path.stem


def test_the_home_biped_derived_from_its_description_is_the_biped_the_code_knows() -> None:
    from chekhov_compile.gait import GaitParameters

    robot = load_robot("biped")
    gait = GaitParameters()
    home = load_model()
    data = mujoco.MjData(home)
    mujoco.mj_resetDataKeyframe(home, data, home.key("stand").id)
    mujoco.mj_forward(home, data)
    for foot in ("left", "right"):
        assert robot.sole_size(foot) == pytest.approx((gait.foot_length, gait.foot_width))
    assert robot.mass == pytest.approx(float(home.body_subtreemass[home.body("pelvis").id]))
    assert robot.mass == pytest.approx(40.08)
    assert robot.cm_height == pytest.approx(gait.cm_height, abs=2e-4)
    assert robot.omega == pytest.approx(gait.omega, rel=2e-4)
    assert robot.hip_width == pytest.approx(0.2) and robot.step_width == pytest.approx(0.2)
    assert robot.step_width == pytest.approx(gait.step_width)
    leg = robot.legs["left"]
    assert (leg.thigh, leg.shank, leg.ankle_height) == pytest.approx((0.4, 0.4, 0.06))
    # The loader's contact points are the model's own corner sites, in the same places.
    loaded = mujoco.MjData(robot.model)
    mujoco.mj_resetDataKeyframe(robot.model, loaded, robot.model.key("stand").id)
    mujoco.mj_forward(robot.model, loaded)
    for foot, p in (("left", "l"), ("right", "r")):
        ours = {tuple(np.round(loaded.site(corner_site(foot, i)).xpos, 9)) for i in range(4)}
        theirs = {tuple(np.round(data.site(f"{p}_c{i}").xpos, 9)) for i in range(4)}
        assert ours == theirs
        np.testing.assert_allclose(
            loaded.site(sole_site(foot)).xpos, data.site(f"{p}_sole").xpos, atol=1e-12
        )
    # The motors: the same joints, order and limits as biped.xml's.
    np.testing.assert_array_equal(robot.model.actuator_trnid, home.actuator_trnid)
    np.testing.assert_array_equal(robot.model.actuator_ctrlrange, home.actuator_ctrlrange)
    assert robot.model.opt.timestep == home.opt.timestep


def test_the_t1_is_derived_from_its_published_file_which_stays_as_published(
    menagerie_t1: Path,
) -> None:
    t1_xml = menagerie_t1 / "t1.xml"
    before = hashlib.sha256(t1_xml.read_bytes()).hexdigest()
    robot = load_robot("booster_t1")
    assert hashlib.sha256(t1_xml.read_bytes()).hexdigest() == before
    assert robot.model_file == t1_xml
    m = robot.model
    published = mujoco.MjModel.from_xml_path(str(t1_xml))
    # 23 torque motors, one per joint but the free one, limited by actuatorfrcrange.
    assert m.nu == 23 == published.nu
    assert (m.actuator_gaintype == mujoco.mjtGain.mjGAIN_FIXED).all()
    assert (m.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE).all()
    np.testing.assert_array_equal(m.actuator_gainprm[:, 0], 1.0)
    joints = m.actuator_trnid[:, 0]
    np.testing.assert_array_equal(m.actuator_ctrlrange, published.jnt_actfrcrange[joints])
    assert robot.torque_limit["Left_Knee_Pitch"] == 60.0
    assert robot.torque_limit["Left_Ankle_Roll"] == 15.0
    np.testing.assert_array_equal(m.key_ctrl, 0.0)
    assert m.opt.timestep == 0.001
    assert m.geom("chekhov/floor").type == mujoco.mjtGeom.mjGEOM_PLANE
    # The box feet, 22.3 x 10 cm, their bottom face 3 cm below the foot's origin.
    for foot in ("left", "right"):
        assert robot.sole_size(foot) == pytest.approx((0.223, 0.1))
        np.testing.assert_allclose(robot.sole[foot][:, 2], -0.03, atol=1e-9)
        np.testing.assert_allclose(robot.sole_centre(foot), [0.01, 0.0, -0.03], atol=1e-9)
    assert robot.mass == pytest.approx(31.614, abs=1e-3)
    assert robot.hip_width == pytest.approx(0.212)
    assert robot.cm_height == pytest.approx(0.5824, abs=1e-4)
    assert robot.omega == pytest.approx(np.sqrt(9.81 / robot.cm_height))
    leg = robot.legs["right"]
    assert (leg.thigh, leg.shank) == pytest.approx((np.hypot(0.014, 0.235854), 0.28))
    assert 0.1 < robot.max_step_length < leg.length


# -- the schema ------------------------------------------------------------------------


def test_the_committed_schema_matches_the_models(tmp_path: Path) -> None:
    assert SCHEMA.read_text(encoding="utf-8") == render_schema(), "run `make schemas`"
    assert schema_main([str(tmp_path / "s.json")]) == 0
    schema = json.loads((tmp_path / "s.json").read_text())
    assert schema["title"] == "Chekhov robot description"
    assert schema["required"] == ["name", "model", "base", "feet", "legs", "stance"]
    assert schema["$defs"]["Legs"]["properties"]["left"]["minItems"] == 6


def test_a_duplicate_key_and_a_python_tag_are_refused_at_their_line(tmp_path: Path) -> None:
    path = _write(tmp_path, HOME + "base: torso\n")
    assert str(_error(path)) == (f"{path}:9: duplicate key 'base' (first given at line 3)")
    path = _write(tmp_path, HOME.replace("name: test", "name: !!python/name:os.system"))
    assert str(_error(path)).startswith(
        f"{path}:1: invalid YAML: could not determine a constructor"
    )


@pytest.mark.slow
@pytest.mark.parametrize(("ci", "outcome"), [("true", "1 error"), ("", "1 skipped")])
def test_a_t1_test_without_the_menagerie_fails_under_ci_and_skips_elsewhere(
    tmp_path: Path, ci: str, outcome: str
) -> None:
    test = "tests/test_robot_description.py::test_a_missing_menagerie_file_is_named"
    env = {**os.environ, "CI": ci, "MENAGERIE_ROOT": str(tmp_path / "none")}
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", test],
        capture_output=True,
        text=True,
        check=False,
        cwd=ROOT,
        env=env,
    )
    assert outcome in done.stdout, done.stdout
    assert done.returncode == (1 if ci else 0)
    if ci:
        assert "CI=true: a robot test never skips there" in done.stdout


def test_an_unreadable_or_huge_description_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(RobotDescriptionError) as caught:
        read_description(tmp_path / "none.yaml")
    assert (
        str(caught.value) == f"{tmp_path / 'none.yaml'}: cannot read it: No such file or directory"
    )
    huge = tmp_path / "huge.yaml"
    huge.write_text("#" * 70_000)
    with pytest.raises(RobotDescriptionError) as caught:
        read_description(huge)
    assert str(caught.value) == f"{huge}: larger than 64000 bytes: not a description"
