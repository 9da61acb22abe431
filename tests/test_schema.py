"""Tests of the generated JSON Schema of the plan format."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from chekhov_compile.plan.schema import DIALECT, main, render_schema

SCHEMA = Path(__file__).resolve().parent.parent / "schemas" / "qsp.schema.json"


def _objects(node: Any) -> list[dict[str, Any]]:
    """Every JSON object schema (with properties) nested anywhere in ``node``."""
    found: list[dict[str, Any]] = []
    if isinstance(node, dict):
        if "properties" in node:
            found.append(node)
        for value in node.values():
            found.extend(_objects(value))
    elif isinstance(node, list):
        for value in node:
            found.extend(_objects(value))
    return found


def _reject_constant(name: str) -> float:
    raise AssertionError(f"the schema holds {name}, which is not JSON")


def test_committed_schema_matches_the_models() -> None:
    committed = SCHEMA.read_text(encoding="utf-8")
    assert committed == render_schema(), (
        "schemas/qsp.schema.json is out of date with chekhov_compile/plan.py: run `make schemas`"
    )


def test_schema_is_strict_json_with_a_trailing_newline() -> None:
    text = render_schema()
    assert text.endswith("}\n") and not text.endswith("\n\n")
    schema = json.loads(text, parse_constant=_reject_constant)
    assert list(schema)[:3] == ["$schema", "title", "description"]
    assert schema["$schema"] == DIALECT
    assert schema["title"] == "Chekhov qualitative state plan (QSP)"
    assert schema["required"] == ["name", "events"]


def test_schema_is_the_same_in_processes_with_other_hash_seeds() -> None:
    # Within one process a second render repeats the first whatever the code does; across
    # processes with other string hashes, a set or dict iterated unsorted would show.
    code = "import sys; from chekhov_compile.plan.schema import render_schema; " + (
        "sys.stdout.write(render_schema())"
    )
    texts = [
        subprocess.run(
            [sys.executable, "-c", code],
            env={**os.environ, "PYTHONHASHSEED": seed},
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        for seed in ("0", "1", "12345")
    ]
    assert texts[0] == texts[1] == texts[2] == render_schema()


def test_every_object_forbids_extra_fields_and_documents_its_fields() -> None:
    objects = _objects(json.loads(render_schema()))
    assert len(objects) >= 8  # plan, system, limits, two regions, path constraint, ...
    for node in objects:
        assert node.get("additionalProperties") is False, node.get("title")
        for name, prop in node["properties"].items():
            assert prop.get("description"), f"{node.get('title')}.{name} has no description"


def test_units_are_in_the_descriptions() -> None:
    schema = json.loads(render_schema())
    assert "[s]" in schema["properties"]["control_period"]["description"]
    constraint = schema["$defs"]["Constraint"]
    assert "[s]" in constraint["properties"]["min"]["description"]
    assert constraint["anyOf"] == [{"required": ["min"]}, {"required": ["max"]}]
    assert "default" not in constraint["properties"]["max"]  # .inf has no JSON form


def test_regions_are_one_of_box_or_polygon() -> None:
    goal = json.loads(render_schema())["$defs"]["Activity"]["properties"]["goal"]
    assert goal["oneOf"] == [{"$ref": "#/$defs/BoxRegion"}, {"$ref": "#/$defs/PolygonRegion"}]


def test_main_writes_the_schema(tmp_path: Path) -> None:
    target = tmp_path / "out" / "qsp.schema.json"
    assert main([str(target)]) == 0
    assert target.read_text(encoding="utf-8") == render_schema()
    assert main([]) == 2
