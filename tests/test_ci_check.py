"""CI artifact checks: ``qsp-compile check --plan``, the folder form, the formats, the hook.

Every test runs the real command line (``qsp-compile``, in process or as pre-commit would)
on real plans and HDF5 artifacts in a temporary folder.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import h5py
import pytest
import yaml
from typer.testing import CliRunner

from chekhov_compile.cli import app
from chekhov_compile.reporting import KINDS, Problem, escape_data, escape_property
from chekhov_run.io import layout

ROOT = Path(__file__).resolve().parent.parent
PLANS = ROOT / "plans"
SCHEMA = json.loads((ROOT / "schemas" / "check-result.schema.json").read_text(encoding="utf-8"))
BIN = Path(sys.executable).parent
BOUND = "  - {from: start, to: done, max: 2.0}              # min defaults to 0\n"
runner = CliRunner()


def invoke(*args: str) -> Any:
    return runner.invoke(app, [str(a) for a in args])


def line_of(path: Path, text: str) -> int:
    """The 1-based line of ``path`` that contains ``text``."""
    lines = path.read_text(encoding="utf-8").splitlines()
    return next(i for i, line in enumerate(lines, 1) if text in line)


@pytest.fixture
def timing(tmp_path: Path) -> tuple[Path, Path]:
    """``plans/timing-only.yaml`` copied to a temporary folder and compiled beside it."""
    plan = tmp_path / "timing-only.yaml"
    shutil.copy(PLANS / "timing-only.yaml", plan)
    assert BOUND in plan.read_text(encoding="utf-8")
    artifact = tmp_path / "timing-only.qcp.h5"
    result = invoke("compile", plan, "-o", artifact, "--quiet")
    assert result.exit_code == 0, result.output
    return plan, artifact


def edit(plan: Path, old: str, new: str) -> None:
    text = plan.read_text(encoding="utf-8")
    assert old in text
    plan.write_text(text.replace(old, new, 1), encoding="utf-8")


# A JSON Schema check of the subset schemas/check-result.schema.json uses (no dependency).
def schema_errors(value: Any, schema: dict[str, Any], where: str = "$") -> list[str]:
    if "$ref" in schema:
        schema = SCHEMA["$defs"][schema["$ref"].removeprefix("#/$defs/")]
    errors = []
    kinds = {
        "object": dict,
        "array": list,
        "string": str,
        "integer": int,
        "boolean": bool,
        "null": type(None),
    }
    if "type" in schema:
        allowed = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        ok = any(
            isinstance(value, kinds[t]) and not (t == "integer" and isinstance(value, bool))
            for t in allowed
        )
        if not ok:
            return [f"{where}: {value!r} is not {allowed}"]
    if "enum" in schema and value not in schema["enum"]:
        errors.append(f"{where}: {value!r} not in {schema['enum']}")
    if isinstance(value, int) and "minimum" in schema and value < schema["minimum"]:
        errors.append(f"{where}: {value} < {schema['minimum']}")
    if isinstance(value, dict):
        errors += [f"{where}: no {k!r}" for k in schema.get("required", []) if k not in value]
        properties = schema.get("properties", {})
        if schema.get("additionalProperties") is False:
            errors += [f"{where}: extra {k!r}" for k in value if k not in properties]
        for key, sub in properties.items():
            if key in value:
                errors += schema_errors(value[key], sub, f"{where}.{key}")
    if isinstance(value, list) and "items" in schema:
        for i, item in enumerate(value):
            errors += schema_errors(item, schema["items"], f"{where}[{i}]")
    return errors


def test_the_schema_check_can_fail_and_the_kinds_match_the_code() -> None:
    good = {
        "schema": "chekhov-check-result",
        "version": 1,
        "command": "check",
        "ok": True,
        "results": [],
        "summary": "",
    }
    assert schema_errors(good, SCHEMA) == []
    assert schema_errors({**good, "ok": "yes"}, SCHEMA)
    assert schema_errors({**good, "extra": 1}, SCHEMA)
    bad_problem = {"kind": "stale", "message": "m", "file": None, "line": 0, "column": None}
    result = {"plan": None, "artifact": None, "status": "stale-plan", "detail": ""}
    errors = schema_errors({**good, "results": [{**result, "problems": [bad_problem]}]}, SCHEMA)
    assert len(errors) == 3  # the kind, line 0, no field
    problem = SCHEMA["$defs"]["problem"]["properties"]["kind"]
    assert problem["enum"] == list(KINDS)
    assert SCHEMA["$defs"]["result"]["properties"]["status"]["enum"] == ["fresh", *KINDS]


def test_a_fresh_artifact_passes_and_a_comment_or_a_new_layout_does_not_count(
    timing: tuple[Path, Path],
) -> None:
    plan, artifact = timing
    result = invoke("check", artifact, "--plan", plan)
    assert result.exit_code == 0, result.output
    assert f"{artifact}: fresh: compiled from {plan}" in result.output
    edit(plan, "events: [", "# a comment added after compiling\nevents: [")
    edit(
        plan,
        BOUND,
        "  - from: start  # the same bound, written in block style\n    to: done\n    max: 2.0\n",
    )
    result = invoke("check", artifact, "--plan", plan)
    assert result.exit_code == 0, result.output


def test_an_edited_bound_is_stale_at_its_field_and_line(timing: tuple[Path, Path]) -> None:
    plan, artifact = timing
    edit(plan, BOUND, BOUND.replace("max: 2.0", "max: 2.5"))
    line = line_of(plan, "max: 2.5")
    result = invoke("check", artifact, "--plan", plan)
    assert result.exit_code == 1
    lines = result.output.splitlines()
    assert len(lines) == 1, result.output
    assert lines[0].startswith(f"{plan}:{line}:")
    assert "is stale: constraints[2].max is now 2.5, was 2.0 when compiled" in lines[0]
    assert f"recompile: qsp-compile {plan} -o {artifact}" in lines[0]

    result = invoke("check", artifact, "--plan", plan, "--format", "github")
    assert result.exit_code == 1
    column = BOUND.index("max") + 1
    assert result.output.startswith(
        f"::error file={escape_property(str(plan))},line={line},col={column},"
        "title=qsp-compile%3A stale-plan::"
    ), result.output

    result = invoke("check", artifact, "--plan", plan, "--format", "json")
    assert result.exit_code == 1
    document = json.loads(result.output)
    assert schema_errors(document, SCHEMA) == []
    (problem,) = document["results"][0]["problems"]
    assert problem["field"] == "constraints[2].max" and problem["line"] == line
    assert problem["kind"] == "stale-plan" and document["ok"] is False


def test_an_added_constraint_is_named(timing: tuple[Path, Path]) -> None:
    plan, artifact = timing
    edit(plan, BOUND, BOUND + "  - {from: ready, to: done, max: 1.5}\n")
    result = invoke("check", artifact, "--plan", plan)
    assert result.exit_code == 1
    assert f"{plan}:{line_of(plan, 'from: ready, to: done')}:" in result.output
    assert "is stale: constraints[3] was added since it was compiled;" in result.output


def test_a_removed_constraint_is_named(timing: tuple[Path, Path]) -> None:
    plan, artifact = timing
    edit(plan, BOUND, "")
    result = invoke("check", artifact, "--plan", plan)
    assert result.exit_code == 1
    assert "is stale: constraints[2] was removed since it was compiled (it was {" in result.output


def test_a_plan_that_no_longer_validates_gives_its_own_error(timing: tuple[Path, Path]) -> None:
    plan, artifact = timing
    edit(plan, BOUND, BOUND.replace("to: done", "to: nowhere"))
    result = invoke("check", artifact, "--plan", plan, "--format", "github")
    assert result.exit_code == 1
    line = line_of(plan, "nowhere")
    assert f"::error file={escape_property(str(plan))},line={line}," in result.output
    assert "title=qsp-compile%3A invalid-plan::" in result.output and "nowhere" in result.output


@pytest.mark.parametrize(
    ("options", "named"),
    [
        (["--tubes", "constant"], "--tubes constant"),
        (["--tubes", "constant", "--method", "lp"], "--method lp"),
    ],
)
def test_other_options_are_named(timing: tuple[Path, Path], options: list[str], named: str) -> None:
    plan, artifact = timing
    assert invoke("compile", plan, "-o", artifact, "--quiet", *options).exit_code == 0
    result = invoke("check", artifact, "--plan", plan)
    assert result.exit_code == 1
    assert f"was compiled with {named}, the check expects" in result.output
    assert f"or check with {named}" in result.output
    result = invoke("check", artifact, "--plan", plan, *options)  # as compiled: fresh
    assert result.exit_code == 0, result.output


def test_another_limit_or_compiler_is_stale(
    timing: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    plan, artifact = timing
    from chekhov_compile.flowtubes import stepwise

    monkeypatch.setattr(stepwise, "MAX_VERTICES", stepwise.MAX_VERTICES + 1)
    result = invoke("check", artifact, "--plan", plan)
    assert result.exit_code == 1
    assert "compiled with the limit stepwise_max_vertices = 48" in result.output
    monkeypatch.undo()
    assert invoke("check", artifact, "--plan", plan).exit_code == 0
    with h5py.File(artifact, "a") as f:
        f.attrs[layout.ATTR_COMPILER] = "chekhov qsp-compile 0.0.9"
    result = invoke("check", artifact, "--plan", plan)
    assert result.exit_code == 1
    assert "was written by 'chekhov qsp-compile 0.0.9', this compiler is" in result.output


def folders(tmp_path: Path) -> tuple[Path, Path]:
    """plans/ with a fresh, a stale and an uncompiled plan; build/ with an orphan."""
    plans, build = tmp_path / "plans", tmp_path / "build"
    plans.mkdir()
    build.mkdir()
    for name in ("fresh", "stale", "missing"):
        shutil.copy(PLANS / "timing-only.yaml", plans / f"{name}.yaml")
    for name in ("fresh", "stale", "orphan"):
        result = invoke("compile", PLANS / "timing-only.yaml", "-o", build / f"{name}.qcp.h5", "-q")
        assert result.exit_code == 0, result.output
    edit(plans / "stale.yaml", "min: 0.1}", "min: 0.2}")
    return plans, build


def test_the_folder_form_reports_each_problem_and_a_summary(tmp_path: Path) -> None:
    plans, build = folders(tmp_path)
    result = invoke("check", "--plans", plans, "--artifacts", build)
    assert result.exit_code == 1
    lines = result.output.splitlines()
    assert len(lines) == 4, result.output
    stale = line_of(plans / "stale.yaml", "min: 0.2}")
    assert any(
        ln.startswith(f"{plans / 'stale.yaml'}:{stale}:") and "constraints[3].min" in ln
        for ln in lines
    )
    assert f"{plans / 'missing.yaml'}: no artifact {build / 'missing.qcp.h5'}" in result.output
    assert f"{build / 'orphan.qcp.h5'}: no plan {plans / 'orphan.yaml'}" in result.output
    assert lines[-1] == (
        "qsp-compile check: 4 checked, 1 fresh, 3 failing (1 stale-plan, 1 missing-artifact, "
        "1 no-plan)"
    )

    result = invoke("check", "--plans", plans, "--artifacts", build, "--format", "json")
    document = json.loads(result.output)
    assert schema_errors(document, SCHEMA) == []
    statuses = {
        (r["plan"] or r["artifact"]).split("/")[-1]: r["status"] for r in document["results"]
    }
    assert statuses == {
        "fresh.yaml": "fresh",
        "missing.yaml": "missing-artifact",
        "stale.yaml": "stale-plan",
        "orphan.qcp.h5": "no-plan",
    }

    (build / "orphan.qcp.h5").unlink()
    (plans / "missing.yaml").unlink()
    shutil.copy(plans / "fresh.yaml", plans / "stale.yaml")
    result = invoke("check", "--plans", plans, "--artifacts", build)
    assert result.exit_code == 0, result.output
    assert result.output.splitlines()[-1] == "qsp-compile check: 2 checked, 2 fresh, 0 failing"


def test_usage_errors_exit_2(tmp_path: Path) -> None:
    assert invoke("check").exit_code == 2
    assert invoke("check", "--plans", tmp_path).exit_code == 2
    assert invoke("check", "x.qcp.h5", "--format", "xml").exit_code == 2
    result = invoke("check", "--plans", tmp_path / "none", "--artifacts", tmp_path)
    assert result.exit_code == 1 and "no such folder of plans" in result.output


def test_compile_reports_plan_errors_in_each_format(tmp_path: Path) -> None:
    plan = tmp_path / "bad.yaml"
    plan.write_text("name: bad\nevents: [a, b]\nconstraints:\n  - {from: a, to: c, max: 1}\n")
    result = invoke("compile", plan, "-o", tmp_path / "bad.qcp.h5", "--format", "github")
    assert result.exit_code == 1
    assert result.output.startswith(f"::error file={escape_property(str(plan))},line=4,col=")
    result = invoke("compile", plan, "-o", tmp_path / "bad.qcp.h5", "--format", "json")
    document = json.loads(result.output)
    assert result.exit_code == 1 and schema_errors(document, SCHEMA) == []
    assert document["command"] == "compile" and document["results"][0]["status"] == "invalid-plan"
    assert document["results"][0]["problems"][0]["line"] == 4
    result = invoke("compile", plan, "-o", tmp_path / "bad.qcp.h5")  # text: as before
    assert result.exit_code == 1 and f"{plan}:4:" in result.output
    assert not (tmp_path / "bad.qcp.h5").exists()


def test_github_escapes_data_and_properties() -> None:
    assert escape_data("50% done\r\nnext") == "50%25 done%0D%0Anext"
    assert escape_property("a:b,c%") == "a%3Ab%2Cc%25"
    problem = Problem("stale-plan", "x\ny", file="p,q.yaml", line=3, column=7)
    assert problem.github() == (
        "::error file=p%2Cq.yaml,line=3,col=7,title=qsp-compile%3A stale-plan::x%0Ay"
    )


def hook_command(hook: dict[str, Any], filenames: list[str]) -> list[str]:
    """The command line pre-commit builds: entry split as by shlex, args, [filenames]."""
    command = [*shlex.split(hook["entry"]), *hook.get("args", [])]
    return command + filenames if hook.get("pass_filenames", True) else command


def test_the_pre_commit_hook_runs_as_pre_commit_would(tmp_path: Path) -> None:
    (hook,) = yaml.safe_load((ROOT / ".pre-commit-hooks.yaml").read_text(encoding="utf-8"))
    assert hook["id"] == "qsp-compile-check" and hook["language"] == "python"
    repo = tmp_path / "repo"
    (repo / "plans").mkdir(parents=True)
    shutil.copy(PLANS / "timing-only.yaml", repo / "plans" / "timing-only.yaml")
    env = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}"}

    def run(command: list[str]) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            command, cwd=repo, env=env, capture_output=True, text=True, timeout=300, check=False
        )

    assert run(["git", "init", "-q"]).returncode == 0
    (repo / "build").mkdir()
    done = run(["qsp-compile", "plans/timing-only.yaml", "-o", "build/timing-only.qcp.h5"])
    assert done.returncode == 0, done.stderr
    assert run(["git", "add", "-f", "plans", "build"]).returncode == 0
    staged = run(["git", "diff", "--cached", "--name-only"]).stdout.split()
    matched = [name for name in staged if re.search(hook["files"], name)]
    assert sorted(matched) == ["build/timing-only.qcp.h5", "plans/timing-only.yaml"]

    done = run(hook_command(hook, matched))
    assert done.returncode == 0, done.stdout + done.stderr
    assert "1 checked, 1 fresh, 0 failing" in done.stdout

    edit(repo / "plans" / "timing-only.yaml", BOUND, BOUND.replace("max: 2.0", "max: 3.0"))
    line = line_of(repo / "plans" / "timing-only.yaml", "max: 3.0")
    done = run(hook_command(hook, matched))
    assert done.returncode == 1
    assert f"plans/timing-only.yaml:{line}:" in done.stderr
    assert "constraints[2].max is now 3.0, was 2.0" in done.stderr
    done = run(hook_command({**hook, "args": [*hook["args"], "--format", "github"]}, matched))
    assert done.returncode == 1
    assert done.stdout.startswith(f"::error file=plans/timing-only.yaml,line={line},col=")


def test_the_artifact_records_the_normalised_plan_and_its_options(
    timing: tuple[Path, Path],
) -> None:
    from chekhov_compile.plan import load_plan
    from chekhov_compile.provenance import compile_options, plan_model_sha256

    plan, artifact = timing
    with h5py.File(artifact, "r") as f:
        # Text attributes are fixed-length UTF-8 (inside the checksummed header): bytes.
        digest = f.attrs[layout.ATTR_PLAN_MODEL_SHA256].decode()
        options = json.loads(f.attrs[layout.ATTR_COMPILE_OPTIONS])
        assert f.attrs[layout.ATTR_FORMAT_VERSION] == layout.FORMAT_VERSION == 6
    assert digest == plan_model_sha256(load_plan(plan).plan)
    assert options == compile_options("exact", "stepwise")
    assert set(options["limits"]) >= {"max_fanout_sections", "stepwise_max_vertices"}


def test_compile_json_on_success_validates(tmp_path: Path) -> None:
    out = tmp_path / "t.qcp.h5"
    result = invoke("compile", PLANS / "timing-only.yaml", "-o", out, "--format", "json")
    assert result.exit_code == 0, result.output
    document = json.loads(result.output)
    assert schema_errors(document, SCHEMA) == [] and document["ok"] is True
    assert document["results"][0]["artifact"] == str(out) and out.exists()
