"""The ``qcp-run run`` command: exit codes, messages, log files."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import pytest
from conftest import CompiledPlans
from typer.testing import CliRunner

from chekhov_run.cli import EXIT_ABORTED, EXIT_BAD_INPUT, EXIT_USAGE, app

runner = CliRunner()


@pytest.fixture(scope="module")
def sway(sway_artifact_path: Path) -> Path:
    return sway_artifact_path


@pytest.fixture(scope="module")
def paper_sway(constant_plans: CompiledPlans) -> Path:
    """The sway plan with the paper's constant sections: the pushes below leave them."""
    return constant_plans.artifact("sway")


def test_run_succeeds_and_writes_log_and_report(paper_sway: Path, tmp_path: Path) -> None:
    log, report = tmp_path / "run.h5", tmp_path / "run.json"
    result = runner.invoke(
        app,
        ["run", str(paper_sway), "--plant", "ideal", "--log", str(log), "--report", str(report)],
    )
    assert result.exit_code == 0, result.output
    assert "plan 'sway' on the IdealPlant: SUCCEEDED" in result.output
    assert "shifted" in result.output and "in [0.7, 1.2] s" in result.output
    data = json.loads(report.read_text())
    assert data["status"] == "succeeded"
    with h5py.File(log) as f:
        assert f.attrs["format"] == "chekhov-run-log"
        assert f["y"].shape == (data["ticks"], 1)


def test_retimed_push_is_reported(paper_sway: Path) -> None:
    result = runner.invoke(app, ["run", str(paper_sway), "--push", "cm_y:0.7:0:0.6"])
    assert result.exit_code == 0, result.output
    assert "re-timed shifted at 0.70 s: 1.20 -> " in result.output
    assert "1 re-timing(s)" in result.output


def test_abort_exits_3_with_the_reason(paper_sway: Path, tmp_path: Path) -> None:
    report = tmp_path / "abort.json"
    result = runner.invoke(
        app, ["run", str(paper_sway), "--push", "cm_y:0.3:0:-1", "--report", str(report)]
    )
    assert result.exit_code == EXIT_ABORTED == 3, result.output
    assert "ABORTED at t = 0.300 s" in result.output
    assert "abort at 0.300 s, activity shift_left" in result.output
    data = json.loads(report.read_text())
    assert data["abort"]["activity"] == "shift_left"
    assert "Traceback" not in result.output


@pytest.mark.parametrize(
    ("args", "message", "code"),
    [
        (["--push", "cm_y:0.3"], "error: push 'cm_y:0.3': expected SYSTEM:TIME:DY:DYD", EXIT_USAGE),
        (["--push", "cm_q:0.3:0:1"], "error: --push names cm_q, not a system of the plan", 1),
        (["--push", "cm_y:0.3:0.1:1", "--plant", "biped"], "error: --push on the biped", 2),
    ],
)
def test_bad_input_exits_1_and_bad_options_2_in_one_line(
    sway: Path, args: list[str], message: str, code: int
) -> None:
    # A --push that does not fit the plan is bad input; one wrong on its own, a usage error.
    result = runner.invoke(app, ["run", str(sway), *args])
    assert result.exit_code == code, result.output
    assert result.output.startswith(message), result.output
    assert len(result.output.strip().splitlines()) == 1
    assert "Traceback" not in result.output


def test_missing_artifact_exits_1(tmp_path: Path) -> None:
    result = runner.invoke(app, ["run", str(tmp_path / "nope.qcp.h5")])
    assert result.exit_code == EXIT_BAD_INPUT
    assert result.output == f"error: {tmp_path / 'nope.qcp.h5'}: no such file\n"


def test_info_is_still_a_command(sway: Path) -> None:
    result = runner.invoke(app, ["info", str(sway)])
    assert result.exit_code == 0, result.output
    assert result.output.startswith("plan 'sway'")


@pytest.mark.slow
def test_sway_runs_on_the_biped_through_a_push(sway: Path, tmp_path: Path) -> None:
    report = tmp_path / "biped.json"
    result = runner.invoke(
        app,
        ["run", str(sway), "--plant", "biped", "--report", str(report)]
        + ["--push", "cm_y:0.3:0:0.1"],
    )
    assert result.exit_code == 0, result.output
    assert "plan 'sway' on the BipedPlant: SUCCEEDED" in result.output
    data = json.loads(report.read_text())
    assert data["disturbances"] == [{"system": "cm_y", "time": 0.3, "dy": 0.0, "dyd": 0.1}]
    for event in data["events"][1:]:
        lb, ub = event["window"]
        assert lb - 1e-9 <= event["time"] <= ub + 1e-9
    # The CM's lateral origin is the midpoint of the standing soles (y = 0 in the world).
    assert data["origin"]["cm_y"] == pytest.approx(0.0, abs=1e-9)
    end = data["activities"][1]["end_state"]
    assert abs(end[0]) <= 0.01 and abs(end[1]) <= 0.02


def test_fire_target_and_no_retime_options(paper_sway: Path) -> None:
    result = runner.invoke(app, ["run", str(paper_sway), "--fire", "target"])
    assert result.exit_code == 0, result.output
    assert "shift_left  1.20 s -> 1.20 s" in result.output
    result = runner.invoke(app, ["run", str(paper_sway), "--push", "cm_y:0.7:0:0.6", "--no-retime"])
    assert result.exit_code == EXIT_ABORTED, result.output
    assert "left its flow tube" in result.output


@pytest.mark.slow
def test_summary_of_a_ten_step_walk_fits_a_screen(compiled_plans: CompiledPlans) -> None:
    walk = compiled_plans.artifact("walk-10-steps")
    result = runner.invoke(app, ["run", str(walk)])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert len(lines) <= 30, result.output
    assert "  ... 23 more, none forced" in lines
    assert any(line.startswith("  stop ") for line in lines)


@pytest.mark.slow
@pytest.mark.render
def test_sway_on_the_biped_with_a_video(sway: Path, tmp_path: Path) -> None:
    import os
    import subprocess
    import sys

    from chekhov_run.plants.biped.render import find_backend

    backend = find_backend()
    if backend is None:
        pytest.skip("no OpenGL backend (EGL or OSMesa) renders here; run `make gl`")
    out = tmp_path / "video"
    # MuJoCo reads MUJOCO_GL when it is imported: run in a fresh process.
    done = subprocess.run(
        [sys.executable, "-m", "chekhov_run", "run", str(sway), "--plant", "biped"]
        + ["--video", str(out)],
        env=dict(os.environ, MUJOCO_GL=backend),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "SUCCEEDED" in done.stdout
    frames = sorted(out.glob("frame_*.png"))
    assert len(frames) >= 40  # 1.8 s at 25 frames per second
    assert (out / "biped.gif").stat().st_size > 10_000


def test_video_needs_the_biped(sway: Path, tmp_path: Path) -> None:
    result = runner.invoke(app, ["run", str(sway), "--video", str(tmp_path / "v")])
    assert result.exit_code == EXIT_USAGE
    assert result.output.strip() == "error: --video needs --plant biped"


def test_a_jump_on_the_last_tick_of_a_window_aborts_instead_of_forcing(sway: Path) -> None:
    # With target firing, `shifted` is due at 1.2 s, the end of its window; a jump on that
    # very tick leaves shift_left outside its goal: the run must not report success.
    result = runner.invoke(app, ["run", str(sway), "--fire", "target", "--push", "cm_y:1.2:0.05:0"])
    assert result.exit_code == EXIT_ABORTED, result.output
    assert "event shifted is due at 1.2 s but activity shift_left is outside its goal" in (
        result.output
    )


def test_the_runtime_is_lean_no_qp_solver_on_the_ideal_plant(sway: Path) -> None:
    import subprocess
    import sys

    code = (
        "import sys; import chekhov_run.cli; "
        "heavy = ('h5py', 'qpsolvers', 'scipy', 'mujoco', 'pydantic', 'chekhov_compile', "
        "'dask', 'distributed'); "
        "loaded = [m for m in heavy if m in sys.modules]; assert not loaded, loaded; "
        "from chekhov_run import load; from chekhov_run.dispatch.dispatcher import Dispatcher; "
        "from chekhov_run.plants.ideal import IdealPlant; "
        "from chekhov_run.wiring import initial_states; "
        "qcp = load(sys.argv[1]); "
        "assert Dispatcher(qcp, IdealPlant(initial_states(qcp))).run().succeeded; "
        "loaded = [m for m in heavy[1:] if m in sys.modules]; assert not loaded, loaded"
    )
    result = subprocess.run([sys.executable, "-c", code, str(sway)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
