"""The Booster T1 walks to a rolling ball and kicks it with its own foot (issue 20)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import CompiledPlans
from typer.testing import CliRunner

from chekhov_run.cli import EXIT_ABORTED
from chekhov_run.cli import app as run_app

NAME = "t1-walk-and-kick"
runner = CliRunner()


def test_the_t1s_kick_point_is_its_foot_box_ahead_of_its_sole(
    menagerie_t1: Path, compiled_plans: CompiledPlans
) -> None:
    import mujoco

    from chekhov_run.plants.biped.ball import BALL_RADIUS, kick_point_of
    from chekhov_run.plants.biped.loading import sole_site
    from chekhov_run.plants.registry import kick_height_of, kick_of, load_described

    qcp = compiled_plans.load(NAME)
    foot, contact = kick_of(qcp)
    height = kick_height_of(qcp, foot)
    # The sole passing the stance foot (two 13 cm steps on), 8 cm up.
    assert (foot, contact, height) == ("right", pytest.approx(0.26), pytest.approx(0.08))
    robot = load_described("booster_t1")
    model = robot.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(robot.description.stance).id)
    mujoco.mj_forward(model, data)
    sole = data.site_xpos[model.site(sole_site(foot)).id]
    # The ball's centre a radius ahead of the foot box's front, 11.15 cm ahead of the sole.
    x, y = kick_point_of(foot, contact, height, robot)
    assert x == pytest.approx(sole[0] + contact + 0.1115 + BALL_RADIUS)
    assert y == pytest.approx(sole[1])


def _run(artifact: Path, arrival: float, report: Path) -> tuple[int, dict[str, object], str]:
    args = ["run", str(artifact), "--plant", "biped", "--robot", "booster_t1"]
    result = runner.invoke(
        run_app, [*args, "--ball-arrival", f"{arrival:g}", "--report", str(report)]
    )
    return result.exit_code, json.loads(report.read_text()), result.output


@pytest.mark.slow
def test_the_t1_walks_to_the_ball_and_kicks_it_with_its_foot(
    menagerie_t1: Path, compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    code, data, output = _run(compiled_plans.artifact(NAME), 2.8, tmp_path / "kick.json")
    assert code == 0, output
    assert "plan 't1-walk-and-kick' on the BallBipedPlant: SUCCEEDED" in output
    assert data["kicked"], output
    assert data["ball_speed_after"] >= 1.0  # type: ignore[operator]
    assert abs(data["ball_direction_after"]) <= 30.0  # type: ignore[arg-type]
    assert not data["fell"]
    kick = next(e for e in data["events"] if e["name"] == "kick")  # type: ignore[attr-defined]
    assert abs(kick["time"] - data["ball_arrival"]) <= 0.03  # type: ignore[operator]
    # The foot box met it: its first contact with the kicking foot, at the kick.
    assert abs(data["ball_contact_time"] - kick["time"]) <= 0.02  # type: ignore[operator]


@pytest.mark.slow
def test_a_late_ball_is_a_clean_abort_and_the_t1_stands(
    menagerie_t1: Path, compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    code, data, output = _run(compiled_plans.artifact(NAME), 3.5, tmp_path / "late.json")
    assert code == EXIT_ABORTED, output
    assert "ball_arrives predicted at 3.5" in output
    assert not data["kicked"] and not data["fell"]
    assert data["recovered"]
