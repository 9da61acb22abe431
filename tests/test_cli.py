from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from chekhov_compile.cli import EXIT_USAGE, app, default_output, main
from chekhov_run import load

PLANS = Path(__file__).resolve().parent.parent / "plans"
runner = CliRunner()

INCONSISTENT = """\
name: impossible
control_period: 0.01
events: [a, b, c]
constraints:
  - {from: a, to: b, min: 1.0, max: 2.0}
  - {from: b, to: c, min: 1.0, max: 2.0}
  - {from: a, to: c, min: 0.0, max: 1.5}
"""


def test_compile_then_inspect(tmp_path: Path) -> None:
    out = tmp_path / "sway.qcp.h5"
    # The windows below are the paper's constant sections'.
    args = ["compile", str(PLANS / "sway.yaml"), "--tubes", "constant", "-o", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert f"-> {out}: 3 events" in result.output
    assert load(out).events == ["start", "shifted", "finish"]

    result = runner.invoke(app, ["inspect", str(out)])
    assert result.exit_code == 0, result.output
    assert "plan 'sway'" in result.output
    assert "finish   [1.69, 3] s" in result.output
    assert "plan [0.5, 1.2] s, dynamics [0.7, 1.2] s, controllable [0.7, 1.2] s" in result.output
    assert "dispatchable edges:" in result.output


def test_plan_argument_alone_means_compile(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sway.qcp.h5"
    with pytest.raises(SystemExit) as info:
        main([str(PLANS / "sway.yaml"), "-o", str(out)])
    assert info.value.code == 0
    assert out.is_file()


def test_default_output_sits_beside_the_plan() -> None:
    assert default_output(Path("plans/sway.yaml")) == Path("plans/sway.qcp.h5")
    assert default_output(Path("walk.yml")) == Path("walk.qcp.h5")


def test_invalid_plan_exits_1_with_location_and_no_traceback(tmp_path: Path) -> None:
    plan = tmp_path / "bad.yaml"
    plan.write_text(
        "name: bad\ncontrol_period: 0.01\nevents: [a, b]\nconstraints:\n"
        "  - {from: a, to: zz, min: 0, max: 1}\n"
    )
    out = tmp_path / "bad.qcp.h5"
    result = runner.invoke(app, ["compile", str(plan), "-o", str(out)])
    assert result.exit_code == 1
    assert result.output.startswith(f"{plan}:5:")
    assert "constraints[0].to" in result.output
    assert "Traceback" not in result.output
    assert not out.exists()


def test_inconsistent_plan_names_the_cycle(tmp_path: Path) -> None:
    plan = tmp_path / "impossible.yaml"
    plan.write_text(INCONSISTENT)
    out = tmp_path / "impossible.qcp.h5"
    out.write_bytes(b"previous content")
    result = runner.invoke(app, ["compile", str(plan), "-o", str(out)])
    assert result.exit_code == 1
    for label in ("constraints[0]", "constraints[1]", "constraints[2]"):
        assert label in result.output
    assert "contradict by 0.5 s" in result.output
    assert "Traceback" not in result.output
    assert out.read_bytes() == b"previous content"


def test_inspect_of_a_foreign_file_is_one_line(tmp_path: Path) -> None:
    path = tmp_path / "x.qcp.h5"
    path.write_text("not hdf5")
    result = runner.invoke(app, ["inspect", str(path)])
    assert result.exit_code == 1
    assert len(result.output.strip().splitlines()) == 1
    assert "not a readable HDF5 file" in result.output


def test_unknown_method_is_refused(tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["compile", str(PLANS / "sway.yaml"), "--method", "fast", "-o", str(tmp_path / "x")]
    )
    assert result.exit_code == EXIT_USAGE
    assert result.output.strip() == "--method must be one of exact, lp, not 'fast'"


def test_the_tube_kind_is_chosen_with_one_flag(tmp_path: Path) -> None:
    plan = str(PLANS / "one-activity.yaml")
    for kind in ("stepwise", "constant"):
        out = tmp_path / f"{kind}.qcp.h5"
        args = ["compile", plan, "-o", str(out)] + ([] if kind == "stepwise" else ["--tubes", kind])
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
        assert load(out).tube_kind == kind
    lp = runner.invoke(
        app, ["compile", plan, "--tubes", "constant", "--method", "lp", "-o", str(tmp_path / "l")]
    )
    assert lp.exit_code == 0, lp.output


def test_stepwise_tubes_with_the_lp_method_are_one_line_error(tmp_path: Path) -> None:
    out = tmp_path / "x.qcp.h5"
    result = runner.invoke(
        app, ["compile", str(PLANS / "sway.yaml"), "--method", "lp", "-o", str(out)]
    )
    assert result.exit_code == EXIT_USAGE
    assert result.output.strip() == (
        "--method lp computes the paper's constant sections only: use --tubes constant --method lp"
    )
    assert not out.exists()
    bad = runner.invoke(app, ["compile", str(PLANS / "sway.yaml"), "--tubes", "viable"])
    assert bad.exit_code == EXIT_USAGE
    assert bad.output.strip() == "--tubes must be one of stepwise, constant, not 'viable'"


def test_plot_writes_an_image_and_names_a_missing_activity(
    sway_artifact_path: Path, tmp_path: Path
) -> None:
    art = sway_artifact_path
    png = tmp_path / "tube.png"
    result = runner.invoke(app, ["plot", str(art), "--activity", "shift_back", "-o", str(png)])
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    result = runner.invoke(app, ["plot", str(art), "-a", "nope", "-o", str(png)])
    assert result.exit_code == 1
    assert result.output.strip() == (
        f"{art}: no activity 'nope' in plan 'sway'; activities are: shift_left, shift_back"
    )


def test_gait_writes_the_generator_output(tmp_path: Path) -> None:
    from chekhov_compile.gait import GaitParameters, generate_gait

    out = tmp_path / "walk.yaml"
    result = runner.invoke(
        app, ["gait", "--steps", "3", "--step-length=0.15", "--name", "walk", "-o", str(out)]
    )
    assert result.exit_code == 0, result.output
    expected = generate_gait(GaitParameters(steps=3, step_length=0.15), "walk")
    assert out.read_text() == expected


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--steps", "two"], "qsp-compile gait: gait option --steps must be an integer, not 'two'"),
        (["--steps"], "qsp-compile gait: gait option --steps needs a value"),
        (["--stride", "1"], "qsp-compile gait: unknown gait option '--stride'; the options are: "),
    ],
)
def test_bad_gait_options_are_named(tmp_path: Path, args: list[str], message: str) -> None:
    out = tmp_path / "walk.yaml"
    result = runner.invoke(app, ["gait", *args, "-o", str(out)])
    assert result.exit_code == EXIT_USAGE
    assert result.output.startswith(message)
    assert not out.exists()
