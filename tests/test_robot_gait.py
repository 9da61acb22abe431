"""Gaits sized to a described robot: ``qsp-compile gait --robot``."""

from __future__ import annotations

from pathlib import Path

import mujoco
import pytest
import yaml
from conftest import CompiledPlans
from typer.testing import CliRunner

from chekhov_compile.cli import EXIT_BAD_INPUT, EXIT_USAGE, app
from chekhov_compile.gait import GaitParameters, generate_gait, robot_gait_defaults
from chekhov_run.plants.biped.loading import load_robot
from chekhov_run.plants.registry import planned_cm_height

ROOT = Path(__file__).resolve().parent.parent
runner = CliRunner()


def test_the_home_biped_sized_is_the_default_walk(tmp_path: Path) -> None:
    out = tmp_path / "walk.yaml"
    args = ["gait", "--robot", "biped", "--steps", "10", "--name", "walk-10-steps", "-o", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    mine = out.read_text(encoding="utf-8").splitlines()
    committed = (ROOT / "plans" / "walk-10-steps.yaml").read_text(encoding="utf-8").splitlines()
    assert mine[1] == committed[1].replace("gait --steps", "gait --robot biped --steps")
    assert mine[:1] + mine[2:] == committed[:1] + committed[2:]
    assert robot_gait_defaults(load_robot("biped")) == {
        "foot_length": 0.2,
        "foot_width": 0.08,
        "step_width": 0.2,
        "step_length": 0.2,
        "foot_x_reach": 0.06,
        "cm_height": 0.735,
    }


def test_the_t1_walks_lower_than_it_stands_with_its_own_feet(menagerie_t1: Path) -> None:
    robot = load_robot("booster_t1")
    sizes = robot_gait_defaults(robot)
    assert sizes["foot_length"] == 0.223 and sizes["foot_width"] == 0.1
    assert sizes["step_width"] == 0.212  # the hips' width
    assert sizes["step_length"] == pytest.approx(0.13)  # 0.2 m × 0.558 / 0.86
    assert "swing_height" not in sizes  # the default 5 cm: docs/robots.md
    # Its stance leaves only 18 cm of straight-leg reach: the walk goes 1.7 cm lower.
    assert robot.max_step_length < 0.19
    assert sizes["cm_height"] == pytest.approx(0.566, abs=0.001)
    assert sizes["cm_height"] < robot.cm_height - 0.01
    # A shorter step needs less crouch; a step beyond the legs at any height is refused.
    assert robot.walking_cm_height(0.08) > robot.walking_cm_height(0.13)
    with pytest.raises(ValueError, match="needs legs longer"):
        robot.walking_cm_height(0.5)


def test_the_t1s_ankles_bound_its_cop_short_of_its_soles_toes(menagerie_t1: Path) -> None:
    robot = load_robot("booster_t1")
    m, data = robot.model, mujoco.MjData(robot.model)
    mujoco.mj_resetDataKeyframe(m, data, m.key("home").id)
    mujoco.mj_forward(m, data)
    # The ankle pitch (20 N·m) binds: |p_x − a_x| W ≤ 0.95 τ_max about its anchor a.
    ankle = data.xanchor[m.joint("Left_Ankle_Pitch").id]
    foot = m.body("left_foot_link").id
    centre = data.xpos[foot] + data.xmat[foot].reshape(3, 3) @ robot.sole_centre("left")
    lever = 0.95 * 20.0 / (robot.mass * 9.81)  # [m] 6.1 cm
    behind, ahead = robot.sole_reach["left"]
    assert ahead == pytest.approx(ankle[0] + lever - centre[0], abs=1e-6)
    assert behind == pytest.approx(centre[0] - ankle[0] + lever, abs=1e-6)
    assert robot.sole_reach["right"] == pytest.approx((behind, ahead))
    half = robot.sole_size("left")[0] / 2
    assert ahead < half / 2 < behind < half  # 5.1 cm ahead, 7.1 behind, of an 11.15 cm sole
    # The gait asks no more of them: every single support's ZMP box within the reach.
    sizes = robot_gait_defaults(robot)
    assert (sizes["stance_reach_behind"], sizes["stance_reach_ahead"]) == (0.071, 0.051)
    walk = GaitParameters(**sizes, steps=10)
    assert walk.zmp_reach_x(walk.single_support_zmp_margin) == (0.071, 0.051)
    assert walk.zmp_reach_x(0.05) == (0.0615, 0.051)  # the sole, where it is shorter
    plan = yaml.safe_load((ROOT / "plans" / "t1-walk-10-steps.yaml").read_text(encoding="utf-8"))
    boxes = {a["name"]: a["setpoint_limits"]["y"] for a in plan["activities"]}
    for k in range(1, 11):
        stance = 0.13 * (k - 1)  # the stance sole's centre, plan coordinates
        assert boxes[f"single_{k}_cm_x"] == pytest.approx([stance - 0.071, stance + 0.051])
        assert boxes[f"double_{k}_cm_x"] == pytest.approx([stance - 0.071, stance + 0.181])


def test_the_home_bipeds_legs_reach_past_its_soles() -> None:
    robot = load_robot("biped")
    half = robot.sole_size("left")[0] / 2
    assert min(min(r) for r in robot.sole_reach.values()) > half  # its walk stays the sole's
    assert GaitParameters().zmp_reach_x(0.01) == pytest.approx((0.09, 0.09))
    with pytest.raises(ValueError, match="stance_reach_ahead must be zero or positive"):
        GaitParameters(stance_reach_ahead=-0.01)


def test_the_committed_t1_walk_is_the_generators(menagerie_t1: Path) -> None:
    name = "t1-walk-10-steps"
    committed = (ROOT / "plans" / f"{name}.yaml").read_text(encoding="utf-8")
    robot = load_robot("booster_t1")
    sizes = robot_gait_defaults(robot)
    params = GaitParameters(**sizes, steps=10)
    assert committed == generate_gait(params, name, "booster_t1", GaitParameters(**sizes))
    assert "qsp-compile gait --robot booster_t1 --steps 10" in committed.splitlines()[1]


def test_an_option_still_overrides_the_robots_size(menagerie_t1: Path, tmp_path: Path) -> None:
    out = tmp_path / "t1.yaml"
    args = ["gait", "--robot", "booster_t1", "--step-length", "0.1", "--cm-height", "0.55"]
    result = runner.invoke(app, [*args, "--steps", "2", "-o", str(out)])
    assert result.exit_code == 0, result.output
    text = out.read_text(encoding="utf-8")
    assert "--robot booster_t1 --steps 2 --step-length 0.1 --cm-height 0.55" in text
    assert "of 0.1 m" in text
    assert "kp: -17.83636" in text  # -9.81 / 0.55


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["--robot", "bster"], EXIT_USAGE, "no robot named 'bster'"),
    ],
)
def test_a_bad_robot_is_one_line(args: list[str], code: int, message: str, tmp_path: Path) -> None:
    result = runner.invoke(app, ["gait", *args, "-o", str(tmp_path / "x.yaml")])
    assert result.exit_code == code, result.output
    assert message in result.output and "Traceback" not in result.output


def test_a_bad_description_exits_1(tmp_path: Path) -> None:
    bad = tmp_path / "robot.yaml"
    bad.write_text("name: x\n")
    result = runner.invoke(app, ["gait", "--robot", str(bad), "-o", str(tmp_path / "x.yaml")])
    assert result.exit_code == EXIT_BAD_INPUT, result.output
    assert f"{bad}:1: model: missing key" in result.output


def test_the_plant_takes_a_walks_height_below_the_stance_only(
    menagerie_t1: Path, compiled_plans: CompiledPlans
) -> None:
    robot = load_robot("booster_t1")
    walk = compiled_plans.load("t1-walk-10-steps")
    assert planned_cm_height(walk, robot) == pytest.approx(9.81 / 17.33216, abs=1e-6)
    assert planned_cm_height(compiled_plans.load("sway"), robot) is None  # 0.735 m: above


def test_the_committed_t1_walk_and_kick_is_the_commands(menagerie_t1: Path, tmp_path: Path) -> None:
    name = "t1-walk-and-kick"
    committed = (ROOT / "plans" / f"{name}.yaml").read_text(encoding="utf-8")
    command = committed.splitlines()[1].removeprefix("#   qsp-compile ").split()
    assert command[:4] == ["gait", "--kick", "--robot", "booster_t1"]
    out = tmp_path / f"{name}.yaml"
    result = runner.invoke(app, [*command[:-1], str(out)])  # -o: here, not plans/
    assert result.exit_code == 0, result.output
    assert out.read_text(encoding="utf-8") == committed
    # Sized to the T1: its soles, steps and height, and a kick 8 cm up (its 3 cm foot box's
    # face then spans the ball's centre, 11 cm up).
    assert "ω² = g/z = 17.33216 1/s² at z = 0.566 m" in committed
    assert "{y: [0.07, 0.09]" in committed  # carry_3's goal: the kick height ± 1 cm


def test_the_home_biped_sized_kicks_as_the_default_kick(tmp_path: Path) -> None:
    out = tmp_path / "kick.yaml"
    args = ["gait", "--robot", "biped", "--kick", "--steps", "2", "--single-support-zmp-margin"]
    result = runner.invoke(app, [*args, "0.015", "--name", "walk-and-kick", "-o", str(out)])
    assert result.exit_code == 0, result.output
    mine = out.read_text(encoding="utf-8").splitlines()
    committed = (ROOT / "plans" / "walk-and-kick.yaml").read_text(encoding="utf-8").splitlines()
    assert mine[1] == committed[1].replace("--kick --steps", "--kick --robot biped --steps")
    assert mine[:1] + mine[2:] == committed[:1] + committed[2:]
