"""Exit codes a script can trust: one per outcome, the same for every command of both CLIs.

0 done, 1 bad input, 2 usage error, 3 a clean abort (``qcp-run run``), 4 internal error.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from conftest import PLANS, CompiledPlans
from typer.testing import CliRunner

import chekhov_compile.cli as compile_cli
import chekhov_run.cli as run_cli

runner = CliRunner()


def test_the_codes_are_one_per_outcome_and_agree_between_the_tools() -> None:
    assert (compile_cli.EXIT_OK, compile_cli.EXIT_BAD_INPUT, compile_cli.EXIT_USAGE) == (0, 1, 2)
    assert (run_cli.EXIT_OK, run_cli.EXIT_BAD_INPUT, run_cli.EXIT_USAGE) == (0, 1, 2)
    assert (run_cli.EXIT_ABORTED, run_cli.EXIT_INTERNAL, compile_cli.EXIT_INTERNAL) == (3, 4, 4)


@pytest.fixture(scope="module")
def artifact(compiled_plans: CompiledPlans) -> Path:
    return compiled_plans.artifact("one-activity")


@pytest.fixture(scope="module")
def paper_sway(constant_plans: CompiledPlans) -> Path:
    """The sway plan with the paper's constant sections, which a push can leave."""
    return constant_plans.artifact("sway")


@pytest.fixture(scope="module")
def foreign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("foreign") / "notes.qcp.h5"
    path.write_text("not HDF5\n")
    return path


def compile_cases(
    artifact: Path, foreign: Path, tmp: Path
) -> dict[str, list[tuple[list[str], int]]]:
    """Per qsp-compile command: (arguments, the exit code they must give)."""
    plan, bad_plan = str(PLANS / "one-activity.yaml"), tmp / "bad.yaml"
    bad_plan.write_text("name: x\nevents: []\n")
    out, png = str(tmp / "out.qcp.h5"), str(tmp / "tube.png")
    return {
        "compile": [
            (["compile", plan, "-o", out], 0),
            (["compile", str(bad_plan), "-o", out], 1),
            (["compile", str(tmp / "missing.yaml"), "-o", out], 1),
            (["compile", plan, "-o", str(tmp / "no" / "such" / "dir.qcp.h5")], 1),
            (["compile", plan, "--method", "fast"], 2),
            (["compile", plan, "--tubes", "viable"], 2),
            (["compile", plan, "--frobnicate"], 2),
        ],
        "inspect": [
            (["inspect", str(artifact)], 0),
            (["inspect", str(foreign)], 1),
            (["inspect", str(tmp / "missing.qcp.h5")], 1),
            (["inspect"], 2),
            (["inspect", str(artifact), "--everything"], 2),
        ],
        "check": [
            (["check", str(artifact), "--samples", "5"], 0),
            (["check", str(foreign)], 1),
            (["check", str(artifact), "--samples", "many"], 2),
        ],
        "plot": [
            (["plot", str(artifact), "-a", "reach", "-o", png], 0),
            (["plot", str(artifact), "-a", "nope", "-o", png], 1),
            (["plot", str(foreign), "-a", "reach", "-o", png], 1),
            (["plot", str(artifact), "-a", "reach", "-o", png, "--view", "4d"], 2),
            (["plot", str(artifact), "-a", "reach", "-o", str(tmp / "tube.gif")], 2),
            (["plot", str(artifact), "-o", png], 2),
        ],
        "gait": [
            (["gait", "--steps", "1", "-o", str(tmp / "walk.yaml")], 0),
            (["gait", "--steps", "1", "-o", str(tmp / "no" / "walk.yaml")], 1),
            (["gait", "--steps", "two", "-o", str(tmp / "walk.yaml")], 2),
            (["gait", "--steps", "0", "-o", str(tmp / "walk.yaml")], 2),
            (["gait", "--steps", "1"], 2),
        ],
    }


@pytest.mark.parametrize("command", ["compile", "inspect", "check", "plot", "gait"])
def test_every_qsp_compile_command_exits_with_the_code_of_its_outcome(
    command: str, artifact: Path, foreign: Path, tmp_path: Path
) -> None:
    for args, code in compile_cases(artifact, foreign, tmp_path)[command]:
        result = runner.invoke(compile_cli.app, args)
        assert result.exit_code == code, (args, result.output, result.exception)
        assert result.exception is None or isinstance(result.exception, SystemExit), args
        if code in (1, 2):
            assert result.stdout == "" and result.stderr, (args, result.output)


@pytest.mark.parametrize(
    ("args", "code"),
    [
        (["info", "{art}"], 0),
        (["info", "{foreign}"], 1),
        (["info"], 2),
        (["run", "{art}"], 0),
        (["run", "{paper_sway}", "--push", "cm_y:0.3:0:-1"], 3),
        (["run", "{foreign}"], 1),
        (["run", "{art}", "--push", "cm_q:0.3:0:1"], 1),  # no such system in the plan
        (["run", "{art}", "--plant", "robot"], 2),  # the example
        (["run", "{art}", "--push", "joint:0.1"], 2),
        (["run", "{art}", "--camera", "top"], 2),
        (["run", "{art}", "--video", "v"], 2),
        (["run"], 2),
        ([], 2),
    ],
)
def test_every_qcp_run_command_exits_with_the_code_of_its_outcome(
    args: list[str], code: int, artifact: Path, paper_sway: Path, foreign: Path
) -> None:
    argv = [a.format(art=artifact, paper_sway=paper_sway, foreign=foreign) for a in args]
    result = runner.invoke(run_cli.app, argv)
    assert result.exit_code == code, (argv, result.output, result.exception)
    assert result.exception is None or isinstance(result.exception, SystemExit), argv
    if code == 3:
        assert "ABORTED" in result.stdout


def test_qsp_compile_without_arguments_is_a_usage_error() -> None:
    assert runner.invoke(compile_cli.app, []).exit_code == 2


@pytest.mark.parametrize(
    ("app", "commands"),
    [
        (compile_cli.app, ["compile", "inspect", "check", "plot", "gait"]),
        (run_cli.app, ["info", "run"]),
    ],
    ids=["qsp-compile", "qcp-run"],
)
def test_every_command_states_the_exit_codes_in_its_help(app: object, commands: list[str]) -> None:
    module = compile_cli if app is compile_cli.app else run_cli
    for command in commands:
        result = runner.invoke(module.app, [command, "--help"])
        assert result.exit_code == 0, result.output
        assert " ".join(module.EXIT_CODES_HELP.split()) in " ".join(result.output.split())


def test_a_bug_exits_4_with_its_traceback_apart_from_bad_input(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    import chekhov_compile.compiler

    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("a bug")

    monkeypatch.setattr(chekhov_compile.compiler, "compile_file", broken)
    with pytest.raises(SystemExit) as info:
        compile_cli.main([str(PLANS / "sway.yaml"), "-o", str(tmp_path / "x.qcp.h5")])
    assert info.value.code == compile_cli.EXIT_INTERNAL
    err = capsys.readouterr().err
    assert "Traceback" in err and "RuntimeError: a bug" in err
    assert err.endswith("qsp-compile: internal error (a bug): please report the traceback above\n")

    monkeypatch.setattr(run_cli, "describe", broken)
    monkeypatch.setattr(sys, "argv", ["qcp-run", "info", str(PLANS.parent / "README.md")])
    monkeypatch.setattr(run_cli, "load", lambda path: None)
    with pytest.raises(SystemExit) as info:
        run_cli.main()
    assert info.value.code == run_cli.EXIT_INTERNAL
    assert capsys.readouterr().err.endswith("please report the traceback above\n")
