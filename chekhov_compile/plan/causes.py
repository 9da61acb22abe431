"""Likely causes: one line that explains many of a plan's problems, said before them.

A missing or mis-indented section key turns its rows into rows of the section above
(``constraints:`` deleted: every constraint is read as an activity, with six missing and
four unknown fields each), and a misspelt section leaves every reference to it
unresolved. The problems are all true, but the cause is one line away from all of them.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from pydantic import BaseModel

from chekhov_compile.exceptions import PlanIssue
from chekhov_compile.plan.models import Activity, Constraint, PathConstraint, Plan
from chekhov_compile.plan.text import did_you_mean
from chekhov_compile.plan.yaml_source import Loc, YamlSource, format_loc

#: The lists of rows of the format: what each row is called, its model, and its key.
_ROWS: dict[str, tuple[str, str, type[BaseModel]]] = {
    "activities": ("an activity", "activities", Activity),
    "constraints": ("a constraint", "constraints", Constraint),
    "path_constraints": ("a path constraint", "path constraints", PathConstraint),
}
#: Top-level sections other problems depend on, and how those problems say so.
_SECTIONS = {
    "events": ("missing required field 'events'",),
    "systems": ("the plan has no systems",),
    "activities": ("unknown activity",),
}


def _fields(model: type[BaseModel]) -> set[str]:
    return {info.alias or name for name, info in model.model_fields.items()}


def _looks_like(keys: set[str], own: str) -> str | None:
    """Return the row list whose rows have exactly these keys, when it is not ``own``."""
    if not keys or keys <= _fields(_ROWS[own][2]):
        return None
    matches = [
        name for name, (_, _, model) in _ROWS.items() if name != own and keys <= _fields(model)
    ]
    return matches[0] if len(matches) == 1 else None


def _explained(path: str, issues: Iterable[PlanIssue]) -> int:
    return sum(1 for i in issues if i.path == path or i.path.startswith((path + ".", path + "[")))


def _row_lists(data: Mapping[str, Any]) -> list[tuple[Loc, str, list[Any]]]:
    """Return (location, row kind, rows) of every list of rows in the raw plan."""
    found: list[tuple[Loc, str, list[Any]]] = []
    for name in ("activities", "constraints"):
        rows = data.get(name)
        if isinstance(rows, list):
            found.append(((name,), name, rows))
    activities = data.get("activities")
    for index, activity in enumerate(activities if isinstance(activities, list) else []):
        rows = activity.get("path_constraints") if isinstance(activity, Mapping) else None
        if isinstance(rows, list):
            found.append((("activities", index, "path_constraints"), "path_constraints", rows))
    return found


def _misplaced_rows(
    data: Mapping[str, Any], issues: list[PlanIssue], yaml_source: YamlSource
) -> list[PlanIssue]:
    """Runs of rows that look like rows of another list: a section key missing above them."""
    causes: list[PlanIssue] = []
    for loc, own, rows in _row_lists(data):
        runs: list[tuple[int, int, str]] = []  # (first, last, the rows they look like)
        for index, row in enumerate(rows):
            keys = {k for k in row if isinstance(k, str)} if isinstance(row, Mapping) else set()
            other = _looks_like(keys, own)
            if other is None:
                continue
            if runs and runs[-1][1] == index - 1 and runs[-1][2] == other:
                runs[-1] = (runs[-1][0], index, other)
            else:
                runs.append((index, index, other))
        for first, last, other in runs:
            paths = [format_loc((*loc, i)) for i in range(first, last + 1)]
            count = sum(_explained(p, issues) for p in paths)
            if count < 2:
                continue
            written = sorted(
                {k for i in range(first, last + 1) for k in rows[i] if isinstance(k, str)}
            )
            one, many, _ = _ROWS[other]
            own_one, own_many, _ = _ROWS[own]
            if first == last:
                message = (
                    f"likely cause of its {count} problems: it looks like {one} "
                    f"({', '.join(written)}), not {own_one}; is the line '{other}:' above it "
                    "missing or indented wrongly?"
                )
            else:
                message = (
                    f"likely cause of the {count} problems of {paths[0]}..{paths[-1]}: they "
                    f"look like {many} ({', '.join(written)}), not {own_many}; is the line "
                    f"'{other}:' above them missing or indented wrongly?"
                )
            causes.append(
                PlanIssue(
                    paths[0],
                    message,
                    *(yaml_source.position((*loc, first)) or (None, None)),
                )
            )
    return causes


def _misspelt_sections(
    data: Mapping[str, Any], issues: list[PlanIssue], yaml_source: YamlSource
) -> list[PlanIssue]:
    """A top-level key close to a section the plan lacks, that other problems miss."""
    causes: list[PlanIssue] = []
    for key in data:
        if not isinstance(key, str) or key in _SECTIONS or key in _fields(Plan):
            continue
        hint = did_you_mean(key, [s for s in _SECTIONS if s not in data])
        if not hint:
            continue
        section = hint.split("'")[1]
        count = sum(1 for i in issues if any(s in i.message for s in _SECTIONS[section]))
        if count >= 1:
            causes.append(
                PlanIssue(
                    format_loc((key,)),
                    f"likely cause of {count + 1} problems: '{key}' is a misspelt "
                    f"'{section}', so the plan has no {section}",
                    *(yaml_source.position((key,)) or (None, None)),
                )
            )
    return causes


def likely_causes(data: Any, issues: list[PlanIssue], yaml_source: YamlSource) -> list[PlanIssue]:
    """Return one issue per likely common cause of several ``issues``, to be said first.

    Args:
        data: the raw plan (YAML data).
        issues: the problems found in it.
        yaml_source: the loaded YAML, for positions.

    Returns:
        The causes, each at the position of the first thing it explains; empty when no
        heuristic applies.
    """
    if not isinstance(data, Mapping) or len(issues) < 2:
        return []
    return [
        *_misplaced_rows(data, issues, yaml_source),
        *_misspelt_sections(data, issues, yaml_source),
    ]
