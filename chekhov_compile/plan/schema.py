"""JSON Schema of the plan format, generated from the pydantic models."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from chekhov_compile.plan.models import Plan

#: JSON Schema dialect of the generated schema (what pydantic emits).
DIALECT = "https://json-schema.org/draft/2020-12/schema"


def build_schema() -> dict[str, Any]:
    """Return the JSON Schema of a plan file, ``$schema`` and title first.

    Returns:
        The schema as plain JSON data.
    """
    generated = Plan.model_json_schema(by_alias=True, mode="validation")
    head = {"$schema": DIALECT, "title": generated.pop("title")}
    head["description"] = (
        generated.pop("description", "")
        + " Infinity is written .inf / -.inf in YAML (temporal and path-constraint bounds)."
    )
    return {**head, **generated}


def render_schema() -> str:
    """Return the schema as the text committed in ``schemas/qsp.schema.json``.

    The key order is the models' field order (deterministic), with a trailing newline.
    """
    return json.dumps(build_schema(), indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def write_schema(path: str | Path) -> None:
    """Write the schema to ``path``, creating its folder.

    Args:
        path: destination file, e.g. ``schemas/qsp.schema.json``.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(render_schema(), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """Write the schema to the path given on the command line (``make schemas``).

    Args:
        argv: command-line arguments after the program name.

    Returns:
        The exit code.
    """
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m chekhov_compile.plan.schema OUTPUT.json", file=sys.stderr)
        return 2
    write_schema(args[0])
    print(f"wrote {args[0]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
