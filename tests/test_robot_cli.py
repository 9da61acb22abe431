"""A robot chosen on the command line: ``qcp-run run --robot``, ``qcp-run campaign --robot``."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from chekhov_campaign.biped import BipedSpec
from chekhov_campaign.biped_campaign import BipedCampaign
from chekhov_campaign.campaign import campaign_hash
from chekhov_run.cli import EXIT_BAD_INPUT, EXIT_USAGE, app
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.registry import PlantOptions, build

runner = CliRunner()


def test_the_registry_builds_the_described_robot_and_its_base_takes_the_pushes(
    sway_qcp: QualitativeControlPlan, menagerie_t1: Path
) -> None:
    built = build("biped", sway_qcp, None, PlantOptions(robot="booster_t1"))
    plant = built.plant
    assert plant.base_body == "Trunk"  # type: ignore[attr-defined]
    assert plant.mass == pytest.approx(31.614, abs=1e-3)  # type: ignore[attr-defined]
    home = build("biped", sway_qcp).plant
    assert home.base_body == "pelvis"  # type: ignore[attr-defined]
    assert home.mass == pytest.approx(40.08, abs=1e-2)  # type: ignore[attr-defined]


def test_the_ball_plant_takes_a_robot_and_still_needs_a_kick(
    sway_qcp: QualitativeControlPlan,
) -> None:
    from chekhov_run.exceptions import DispatchError
    from chekhov_run.plants.registry import entry

    assert "robot" in entry("ball").options
    with pytest.raises(DispatchError, match="plan 'sway' has no kick"):
        build("ball", sway_qcp, None, PlantOptions(ball_arrival=1.0, robot="booster_t1"))


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["--robot", "booster_t1"], EXIT_USAGE, "--robot needs --plant biped"),
        (["--plant", "biped", "--robot", "bosster_t1"], EXIT_USAGE, "did you mean 'booster_t1'"),
        (
            ["--plant", "biped", "--robot", "booster_t1", "--ball-arrival", "1"],
            EXIT_BAD_INPUT,
            "plan 'sway' has no kick",
        ),
    ],
)
def test_a_bad_robot_option_is_a_usage_error(
    sway_artifact_path: Path, args: list[str], code: int, message: str
) -> None:
    result = runner.invoke(app, ["run", str(sway_artifact_path), *args])
    assert result.exit_code == code, result.output
    assert message in result.output
    assert "Traceback" not in result.output


def test_a_bad_description_exits_1_at_its_key_and_line(
    sway_artifact_path: Path, tmp_path: Path
) -> None:
    bad = tmp_path / "robot.yaml"
    bad.write_text("name: x\nmodel: {path: nowhere.xml}\nbase: b\nfeet: {left: a, right: b}\n")
    result = runner.invoke(
        app, ["run", str(sway_artifact_path), "--plant", "biped", "--robot", str(bad)]
    )
    assert result.exit_code == EXIT_BAD_INPUT, result.output
    assert f"{bad}:1: legs: missing key" in result.output
    assert "Traceback" not in result.output


def test_a_campaigns_robot_is_hashed_and_the_home_biped_keeps_its_hash(
    sway_qcp: QualitativeControlPlan, menagerie_t1: Path
) -> None:
    home = BipedSpec((0.0,), 1, 1)
    hashes = {
        campaign_hash(BipedCampaign((sway_qcp,), BipedSpec((0.0,), 1, 1, robot=robot)))
        for robot in (None, "booster_t1", "biped")
    }
    assert len(hashes) == 3
    assert campaign_hash(BipedCampaign((sway_qcp,), home)) in hashes
    assert "robot" not in BipedCampaign((sway_qcp,), home).plan_key()


def test_a_kick_campaigns_robot_is_hashed_and_the_home_biped_keeps_its_hash(
    sway_qcp: QualitativeControlPlan, menagerie_t1: Path
) -> None:
    from chekhov_campaign.kick import KickSpec
    from chekhov_campaign.kick_campaign import KickCampaign

    home = KickSpec(1, 1, 1)
    hashes = {
        campaign_hash(KickCampaign(sway_qcp, KickSpec(1, 1, 1, robot=robot)))
        for robot in (None, "booster_t1", "biped")
    }
    assert len(hashes) == 3
    assert campaign_hash(KickCampaign(sway_qcp, home)) in hashes
    assert KickCampaign(sway_qcp, home).plan_key() == {
        "artifact": [sway_qcp.plan_sha256, sway_qcp.tube_kind]
    }


def test_the_campaign_refuses_an_unknown_robot_for_the_pushes_and_the_kick(
    sway_artifact_path: Path, tmp_path: Path
) -> None:
    base = ["campaign", str(sway_artifact_path), "--runs", "1", "--seed", "1", "-o", str(tmp_path)]
    for plant in (["--plant", "biped"], ["--plant", "biped", "--ball"]):
        unknown = runner.invoke(app, [*base, *plant, "--robot", "bster"])
        assert unknown.exit_code == EXIT_USAGE, unknown.output
        assert "--robot: bster: no robot named 'bster'" in unknown.output
    ideal = runner.invoke(app, [*base, "--plant", "ideal", "--robot", "booster_t1"])
    assert ideal.exit_code == EXIT_USAGE, ideal.output
    assert "--robot is for the biped's push campaign (--plant biped) and the kick" in ideal.output


@pytest.mark.slow
def test_the_t1_sways_through_the_command_line(
    sway_artifact_path: Path, menagerie_t1: Path
) -> None:
    result = runner.invoke(
        app, ["run", str(sway_artifact_path), "--plant", "biped", "--robot", "booster_t1"]
    )
    assert result.exit_code == 0, result.output
    assert "plan 'sway' on the BipedPlant: SUCCEEDED" in result.output
