"""``qsp-compile inspect``: the windows dynamic controllability leaves, the JSON summary."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from conftest import CompiledPlans
from typer.testing import CliRunner

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.cli import app as compile_app
from chekhov_compile.compiler import compile_document
from chekhov_compile.plan import parse_plan
from chekhov_run import load
from chekhov_run.cli import app as run_app
from chekhov_run.io.summary import SUMMARY_SCHEMA, summary

SCHEMA_PATH = Path(__file__).resolve().parent.parent / "schemas" / "inspect.schema.json"

# Hunsberger's precede case: the world picks C 10-20 s after A; B must come 2-15 s before C.
# B cannot wait to see C (C may come at 10, B must be 2 s ahead), so B happens before C,
# at least 20 - 15 = 5 s and at most 10 - 2 = 8 s after A. The requirements alone: [0, 18].
PRECEDE = """\
name: precede
events: [A, B, C]
constraints:
  - {from: A, to: C, min: 10, max: 20, contingent: true}
  - {from: B, to: C, min: 2, max: 15}
"""

runner = CliRunner()


@pytest.fixture(scope="module")
def precede(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("precede") / "precede.qcp.h5"
    return write_artifact(out, compile_document(parse_plan(PRECEDE, "precede.yaml")))


# --- the precede case ------------------------------------------------------------------


def test_inspect_shows_b_where_dynamic_controllability_leaves_it(precede: Path) -> None:
    """The real command line: B in [5, 8] s after A beside the requirement [0, 18] s."""
    result = subprocess.run(
        [sys.executable, "-m", "chekhov_compile", "inspect", str(precede)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert "  B  [0, 18] s  DC [5, 8] s" in lines
    assert "  C  [10, 20] s  DC [10, 20] s, the world picks" in lines
    assert "  A  [0, 0] s  DC [0, 0] s" in lines


def test_the_api_gives_both_windows_of_the_precede_case(precede: Path) -> None:
    windows = load(precede).dc_windows()
    assert list(windows) == ["A", "B", "C"]
    b = windows["B"]
    assert b.requirement == (0.0, 18.0)
    assert b.dc == (5.0, 8.0)
    assert not b.contingent and b.waits == ()
    assert windows["C"].contingent and windows["C"].dc == (10.0, 20.0)


def test_qcp_run_info_shows_the_dc_window(precede: Path) -> None:
    result = runner.invoke(run_app, ["info", str(precede)])
    assert result.exit_code == 0, result.output
    assert "  B  [0, 18] s  DC [5, 8] s" in result.output.splitlines()


def test_the_wait_plan_shows_the_wait_with_its_time(compiled_plans: CompiledPlans) -> None:
    """foot_start: [0.8, 2.9] s by the requirements; it waits for the ball, so from 1.5 s."""
    result = runner.invoke(
        compile_app, ["inspect", str(compiled_plans.artifact("contingent-wait"))]
    )
    assert result.exit_code == 0, result.output
    assert (
        "  foot_start    [0.8, 2.9] s  DC [1.5, 2.9] s; waits for ball_arrives or until 1.8 s"
    ) in result.output.splitlines()
    (wait,) = compiled_plans.load("contingent-wait").dc_windows()["foot_start"].waits
    assert (wait.release, wait.anchor, wait.delay, wait.until) == (
        "ball_arrives",
        "launch",
        pytest.approx(1.3),
        pytest.approx(1.8),
    )


def test_a_plan_without_links_shows_one_window(compiled_plans: CompiledPlans) -> None:
    qcp = compiled_plans.load("sway")
    windows = qcp.dc_windows()
    assert all(w.dc == w.requirement == qcp.window("start", e) for e, w in windows.items())
    result = runner.invoke(compile_app, ["inspect", str(compiled_plans.artifact("sway"))])
    assert result.exit_code == 0, result.output
    assert " DC " not in result.output


# --- the JSON summary and its schema ----------------------------------------------------

ANNOTATIONS = {"$schema", "title", "description", "$defs"}
TYPES: dict[str, Any] = {
    "object": dict,
    "array": list,
    "string": str,
    "boolean": bool,
    "null": type(None),
}


def _is(value: Any, kind: str) -> bool:
    if kind in ("number", "integer"):
        if isinstance(value, bool) or not isinstance(value, int | float):
            return False
        return kind == "number" or float(value).is_integer()
    return isinstance(value, TYPES[kind])


def validate(value: Any, schema: dict[str, Any], root: dict[str, Any], where: str = "$") -> None:
    """Check ``value`` against the JSON Schema subset ``schemas/inspect.schema.json`` uses.

    A keyword outside that subset fails, so the schema cannot say more than is checked.
    """
    known = ANNOTATIONS | {
        "$ref", "type", "const", "enum", "required", "properties", "additionalProperties",
        "items", "minItems", "maxItems", "minimum", "exclusiveMinimum", "pattern", "oneOf",
    }  # fmt: skip
    assert set(schema) <= known, f"{where}: the test's validator lacks {set(schema) - known}"
    if "$ref" in schema:
        name = schema["$ref"].removeprefix("#/$defs/")
        validate(value, root["$defs"][name], root, where)
    if "oneOf" in schema:
        passing = 0
        for option in schema["oneOf"]:
            try:
                validate(value, option, root, where)
            except AssertionError:
                continue
            passing += 1
        assert passing == 1, f"{where}: matches {passing} of oneOf"
    if "type" in schema:
        kinds = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        assert any(_is(value, k) for k in kinds), f"{where}: {value!r} is not {kinds}"
    if "const" in schema:
        assert value == schema["const"], f"{where}: {value!r} != {schema['const']!r}"
    if "enum" in schema:
        assert value in schema["enum"], f"{where}: {value!r} not in {schema['enum']}"
    if isinstance(value, dict):
        missing = [k for k in schema.get("required", []) if k not in value]
        assert not missing, f"{where}: missing {missing}"
        properties = schema.get("properties", {})
        if schema.get("additionalProperties") is False:
            extra = sorted(set(value) - set(properties))
            assert not extra, f"{where}: unexpected {extra}"
        for key, item in value.items():
            if key in properties:
                validate(item, properties[key], root, f"{where}.{key}")
    if isinstance(value, list):
        assert len(value) >= schema.get("minItems", 0), f"{where}: too few items"
        assert len(value) <= schema.get("maxItems", math.inf), f"{where}: too many items"
        if "items" in schema:
            for k, item in enumerate(value):
                validate(item, schema["items"], root, f"{where}[{k}]")
    if isinstance(value, int | float) and not isinstance(value, bool):
        assert value >= schema.get("minimum", -math.inf), f"{where}: below minimum"
        if "exclusiveMinimum" in schema:
            assert value > schema["exclusiveMinimum"], f"{where}: not above the minimum"
    if isinstance(value, str) and "pattern" in schema:
        assert re.search(schema["pattern"], value), f"{where}: {value!r} !~ {schema['pattern']}"


SCHEMA: dict[str, Any] = json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))


def inspect_json(artifact: Path) -> dict[str, Any]:
    result = runner.invoke(compile_app, ["inspect", "--format", "json", str(artifact)])
    assert result.exit_code == 0, result.output
    document: dict[str, Any] = json.loads(result.output)  # strict: no NaN, no Infinity
    return document


@pytest.mark.parametrize("name", ["contingent-wait", "walk-and-kick", "sway", "timing-only"])
def test_the_json_summary_of_each_plan_meets_its_schema(
    compiled_plans: CompiledPlans, name: str
) -> None:
    document = inspect_json(compiled_plans.artifact(name))
    validate(document, SCHEMA, SCHEMA)
    qcp = compiled_plans.load(name)
    assert document["schema"] == SUMMARY_SCHEMA == SCHEMA["properties"]["schema"]["const"]
    assert [e["name"] for e in document["events"]] == qcp.events
    assert [a["name"] for a in document["activities"]] == list(qcp.activities)
    for event in document["events"]:
        w = qcp.dc_windows()[event["name"]]
        for key, window in (("requirement", w.requirement), ("dc", w.dc)):
            expected = [x if math.isfinite(x) else None for x in window]
            assert event[key] == pytest.approx(expected), (event["name"], key)


def test_the_json_summary_of_the_precede_case(precede: Path) -> None:
    document = inspect_json(precede)
    validate(document, SCHEMA, SCHEMA)
    b = next(e for e in document["events"] if e["name"] == "B")
    assert (b["requirement"], b["dc"]) == ([0.0, 18.0], [5.0, 8.0])
    (link,) = document["contingent_links"]
    assert link == {
        "constraint": 0,
        "from": "A",
        "to": "C",
        "min": 10.0,
        "max": 20.0,
        "lead": None,
        "accuracy": None,
        "prediction": None,
    }
    assert document["activities"] == []


@pytest.mark.parametrize(
    ("path", "change"),
    [
        ("", lambda d: d.pop("events")),
        ("", lambda d: d.update(surprise=1)),
        ("", lambda d: d.update(schema="chekhov-inspect/0")),
        ("events", lambda d: d[1].update(dc=[5.0])),
        ("events", lambda d: d[1].update(contingent="no")),
        ("contingent_links", lambda d: d[0].update(min=-1.0)),
        ("", lambda d: d.update(plan_sha256="xyz")),
    ],
)
def test_the_validator_refuses_a_document_the_schema_does_not_allow(
    precede: Path, path: str, change: Any
) -> None:
    document = summary(load(precede))
    change(document[path] if path else document)
    with pytest.raises(AssertionError):
        validate(document, SCHEMA, SCHEMA)


def test_the_json_summary_is_the_same_twice(compiled_plans: CompiledPlans) -> None:
    path = compiled_plans.artifact("walk-and-kick")
    assert inspect_json(path) == inspect_json(path)


# --- the command line -------------------------------------------------------------------


def test_inspect_github_prints_the_text_and_annotates_an_artifact_that_does_not_load(
    precede: Path, tmp_path: Path
) -> None:
    result = runner.invoke(compile_app, ["inspect", "--format", "github", str(precede)])
    assert result.exit_code == 0
    text = runner.invoke(compile_app, ["inspect", str(precede)])
    assert result.output == text.output
    bad = tmp_path / "bad,1.qcp.h5"
    bad.write_text("not hdf5")
    result = runner.invoke(compile_app, ["inspect", "--format", "github", str(bad)])
    assert result.exit_code == 1
    (line,) = result.output.splitlines()
    escaped = str(bad).replace(",", "%2C").replace(":", "%3A")
    assert line.startswith(f"::error file={escaped},title=qsp-compile%3A bad-artifact::")
    assert "bad,1.qcp.h5" in line.split("::", 2)[2]


def test_inspect_json_of_a_foreign_file_is_one_line(tmp_path: Path) -> None:
    path = tmp_path / "x.qcp.h5"
    path.write_text("not hdf5")
    result = runner.invoke(compile_app, ["inspect", "--format", "json", str(path)])
    assert result.exit_code == 1
    assert len(result.output.strip().splitlines()) == 1
    assert "not a readable HDF5 file" in result.output


def test_the_readme_shows_inspects_real_output(compiled_plans: CompiledPlans) -> None:
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text(encoding="utf-8")
    (shown,) = [
        body
        for body in re.findall(r"^```text\n(.*?)^```$", readme, re.MULTILINE | re.DOTALL)
        if body.startswith("events: 4 (window of each relative to 'start'")
    ]
    result = runner.invoke(
        compile_app, ["inspect", str(compiled_plans.artifact("contingent-wait"))]
    )
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    start = lines.index(shown.splitlines()[0])
    assert lines[start : start + 5] == shown.splitlines()


def test_a_dc_network_that_leaves_no_time_is_one_line(precede: Path, tmp_path: Path) -> None:
    """Edges consistent with their ticks, so the loader takes them; the windows do not."""
    import shutil

    import h5py

    from chekhov_run.io import layout

    path = tmp_path / "bad.qcp.h5"
    shutil.copy(precede, path)
    with h5py.File(path, "r+") as f:
        # t(B) - t(A) <= -100 s, where the other edges need B at least 5 s after A.
        f[layout.CONT_EDGES_WEIGHT][0] = -100.0
        f[layout.CONT_EDGES_WEIGHT_TICKS][0] = -100 * load(precede).ticks_per_second
    for app, args in (
        (compile_app, ["inspect"]),
        (compile_app, ["inspect", "--format", "json"]),
        (run_app, ["info"]),
    ):
        result = runner.invoke(app, [*args, str(path)])
        assert result.exit_code == 1, result.output
        assert result.output.splitlines() == [
            f"{path}: damaged plan file: temporal/contingent: its dynamically controllable "
            "network leaves some event no time"
        ]


def test_the_json_summary_lists_the_foothold_regions(compiled_plans: CompiledPlans) -> None:
    """A regions walk: every foothold with its region, and the frames of its activities."""
    document = inspect_json(compiled_plans.artifact("walk-10-steps-regions"))
    validate(document, SCHEMA, SCHEMA)
    qcp = compiled_plans.load("walk-10-steps-regions")
    footholds = document["footholds"]
    assert [f["name"] for f in footholds] == [f.name for f in qcp.footholds]
    assert len(footholds) == 10
    for row, foothold in zip(footholds, qcp.footholds, strict=True):
        assert row["landing"] == foothold.landing
        assert row["region"] == {"x": list(foothold.region[0]), "y": list(foothold.region[1])}
        assert row["region"]["x"][0] <= 0.0 <= row["region"]["x"][1]
        assert row["swing"] == list(foothold.swing)
    by_name = {a["name"]: a for a in document["activities"]}
    for foothold in qcp.footholds:
        for swing in foothold.swing:
            assert by_name[swing]["widened_by"] == foothold.name
    framed = [a for a in document["activities"] if a["foothold"] is not None]
    assert framed and all(a["foothold"] in {f.name for f in qcp.footholds} for a in framed)


def test_the_json_summary_of_a_plan_without_regions_has_no_footholds(
    compiled_plans: CompiledPlans,
) -> None:
    document = inspect_json(compiled_plans.artifact("sway"))
    assert document["footholds"] == []
    assert all(a["foothold"] is None and a["widened_by"] is None for a in document["activities"])
