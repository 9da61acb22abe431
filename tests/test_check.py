"""``qsp-compile check`` passes sound artifacts and names what is wrong in damaged ones."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import CompiledPlans
from typer.testing import CliRunner

from chekhov_compile.check import check_artifact
from chekhov_compile.cli import app
from chekhov_compile.exceptions import ArtifactCheckError
from chekhov_run import load
from chekhov_run.io import layout


@pytest.fixture(scope="module")
def sway(sway_artifact_path: Path) -> Path:
    return sway_artifact_path  # shared: the tests that damage it copy it first


@pytest.fixture(scope="module")
def constant_sway(constant_plans: CompiledPlans) -> Path:
    return constant_plans.artifact("sway")  # the paper's sections; copied before changes


def _copy(src: Path, tmp_path: Path) -> Path:
    dst = tmp_path / src.name
    dst.write_bytes(src.read_bytes())
    return dst


@pytest.mark.slow
def test_sway_passes_every_check(sway: Path, constant_sway: Path) -> None:
    report = check_artifact(sway, samples=60)
    assert report.samples == 60 and report.lp_vertices > 0  # the per-tick law, the LP
    assert report.chain_links > 0 and report.init_checks > 0 and report.polygons > 1000
    report = check_artifact(constant_sway, samples=60)
    assert report.samples == 60 and report.lp_vertices == 0  # the setpoint QP
    assert report.chain_links > 0 and report.init_checks > 0 and report.polygons > 1900


def test_cli_check_exits_0_and_summarises(sway: Path) -> None:
    result = CliRunner().invoke(app, ["check", str(sway), "--samples", "20"])
    assert result.exit_code == 0, result.output
    assert "ok:" in result.output and "20 simulated states reached their goal" in result.output


def test_a_flipped_section_is_reported(sway: Path, tmp_path: Path) -> None:
    path = _copy(sway, tmp_path)
    with h5py.File(path, "a") as f:
        group = f[f"{layout.SHAPES}/0001"]  # shift_back's shape: one tube
        offsets = group[layout.TUBE_SECTION_OFFSETS][:]
        vertices = group[layout.TUBE_SECTION_VERTICES][:]
        k = 50
        a, b = offsets[k], offsets[k + 1]
        vertices[a:b] = vertices[a:b][::-1]  # clockwise now
        group[layout.TUBE_SECTION_VERTICES][...] = vertices
    with pytest.raises(ArtifactCheckError) as info:
        check_artifact(path, samples=0)
    assert "activity shift_back: tube 0 cross section at 0.5 s is not a convex CCW polygon" in str(
        info.value
    )


@pytest.mark.slow
def test_an_enlarged_section_fails_the_soundness_sample(sway: Path, tmp_path: Path) -> None:
    path = _copy(sway, tmp_path)
    with h5py.File(path, "a") as f:
        group = f[f"{layout.SHAPES}/0001"]  # shift_back's shape
        vertices = group[layout.TUBE_SECTION_VERTICES][:]
        centre = vertices.mean(axis=0)
        group[layout.TUBE_SECTION_VERTICES][...] = centre + 3.0 * (vertices - centre)
    with pytest.raises(ArtifactCheckError) as info:
        check_artifact(path, samples=40)
    message = str(info.value)
    assert "activity shift_back: tube 0: the state" in message
    assert "did not reach the goal" in message


def test_a_chained_goal_outside_the_successor_is_reported(sway: Path, tmp_path: Path) -> None:
    path = _copy(sway, tmp_path)
    with h5py.File(path, "a") as f:
        group = f[f"{layout.SHAPES}/0000"]  # shift_left's shape: fans out
        goals = group[layout.TUBE_GOAL_VERTICES][:]
        group[layout.TUBE_GOAL_VERTICES][...] = goals + np.array([0.0, 0.5])
    result = CliRunner().invoke(app, ["check", str(path), "--samples", "0"])
    assert result.exit_code == 1
    assert "goal is not inside shift_back's tube 0 cross section" in result.output
    assert "Traceback" not in result.output


def test_pairs_of_durations_the_network_allows_are_checked_together(
    constant_sway: Path, tmp_path: Path
) -> None:
    # Each window on its own (shift_back >= 0.88 s) but not the pair: after a 0.7 s
    # shift_left, shift_back needs 0.92 s (constant sections). Widen the network as an
    # unsound compiler would.
    path = _copy(constant_sway, tmp_path)
    with h5py.File(path, "a") as f:
        f[layout.FROM_START][2, 0] = 1.58  # t(finish) - t(start) >= 1.58 s
        edges = list(
            zip(f[layout.EDGES_FROM][:].tolist(), f[layout.EDGES_TO][:].tolist(), strict=True)
        )
        for (i, j), weight in {(2, 1): -0.88, (2, 0): -1.58}.items():
            f[layout.EDGES_WEIGHT][edges.index((i, j))] = weight  # t(i) - t(j) >= -weight
            f[layout.EDGES_WEIGHT_TICKS][edges.index((i, j))] = round(weight * 1e6)
    assert load(path).window("shifted", "finish") == pytest.approx((0.88, 2.3))
    with pytest.raises(ArtifactCheckError) as info:
        check_artifact(path, samples=0)
    assert (
        "activity shift_left: the network allows 0.7 s followed by 0.88 s of shift_back, "
        "which is not controllable together from its init region" in str(info.value)
    )


def test_cli_check_with_plan_checks_freshness_then_the_artifact(sway: Path, tmp_path: Path) -> None:
    plan = Path(__file__).resolve().parent.parent / "plans" / "sway.yaml"
    result = CliRunner().invoke(app, ["check", str(sway), "--plan", str(plan), "--samples", "20"])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[0].startswith(f"{sway}: fresh: compiled from {plan}")
    assert "20 simulated states reached their goal" in lines[1]
    edited = tmp_path / "sway.yaml"
    edited.write_text(plan.read_text(encoding="utf-8").replace("kp: ", "kp: 1", 1))
    result = CliRunner().invoke(app, ["check", str(sway), "--plan", str(edited)])
    assert result.exit_code == 1 and "simulated" not in result.output  # stopped at freshness
    assert f"{edited}:" in result.output and ".kp is now 1" in result.output


@pytest.mark.slow
def test_a_translate_that_does_not_fit_its_activity_is_reported(
    compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    # The ten-step walk's third swing is the second's tube shape moved by 0.2 m; moved by
    # 0.25 m instead its tubes no longer belong to its setpoint limits.
    path = _copy(compiled_plans.artifact("walk-10-steps"), tmp_path)
    with h5py.File(path, "a") as f:
        names = f[layout.ACT_NAME].asstr()[:].tolist()
        row = names.index("swing_3_x")
        shape = f[layout.ACT_SHAPE][row]
        assert f[layout.ACT_SHAPE][names.index("swing_2_x")] == shape
        assert f[layout.ACT_SHIFT][row] == pytest.approx(0.2)
        f[layout.ACT_SHIFT][row] = 0.25
    with pytest.raises(ArtifactCheckError) as info:
        check_artifact(path, samples=0)
    assert (
        "activity swing_3_x: its tubes are swing_2_x's moved by 0.25 m, but its gains, "
        "setpoint limits or durations are not that activity's translated" in str(info.value)
    )
