"""Loading a plan: file or text, YAML, models, with every problem at its file:line:col."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field, replace
from pathlib import Path

from pydantic import ValidationError

from chekhov_compile.exceptions import PlanError, PlanIssue, YamlLoadError
from chekhov_compile.plan.causes import likely_causes
from chekhov_compile.plan.limits import MAX_SOURCE_BYTES
from chekhov_compile.plan.messages import issue_from_error
from chekhov_compile.plan.models import Plan
from chekhov_compile.plan.references import reference_problems
from chekhov_compile.plan.text import describe, one_line
from chekhov_compile.plan.yaml_source import YamlSource, format_loc, load_yaml


@dataclass(frozen=True)
class PlanDocument:
    """A validated plan with its source text and the YAML position of every field.

    Attributes:
        plan: the validated plan.
        text: the exact source text.
        source: the path (or name) of the source, as given.
    """

    plan: Plan
    text: str
    source: str
    _yaml: YamlSource = field(repr=False, compare=False)

    @property
    def sha256(self) -> str:
        """Hex SHA-256 of the source text encoded as UTF-8."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()

    def position(self, loc: tuple[str | int, ...]) -> tuple[int, int] | None:
        """Return 1-based (line, column) of the YAML node at a field path.

        Args:
            loc: field path such as ``("activities", 0, "goal")``. A mapping entry is
                located at its key, a sequence item at the item.

        Returns:
            The position of the node, or of its nearest ancestor written in the file;
            None when nothing is known (an empty document).
        """
        return self._yaml.position(loc)


def _one_line(issue: PlanIssue) -> PlanIssue:
    return replace(issue, path=one_line(issue.path), message=one_line(issue.message))


def load_plan(path: str | Path) -> PlanDocument:
    """Read and validate a plan file.

    Args:
        path: the YAML file.

    Returns:
        The validated plan with its text and node positions.

    Raises:
        PlanError: with every problem found, each at its ``file:line:col``: the file
            cannot be read, is not UTF-8, is not YAML, or is not a valid plan.
    """
    source = str(path)
    try:
        with open(path, "rb") as stream:
            raw = stream.read(MAX_SOURCE_BYTES + 1)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise PlanError(source, [PlanIssue("", f"cannot read the plan file: {reason}")]) from exc
    if len(raw) > MAX_SOURCE_BYTES:
        raise PlanError(
            source,
            [
                PlanIssue(
                    "", f"the plan file is larger than {MAX_SOURCE_BYTES} bytes (MAX_SOURCE_BYTES)"
                )
            ],
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise PlanError(
            source, [PlanIssue("", f"the plan file is not UTF-8 text (byte {exc.start})")]
        ) from exc
    return parse_plan(text, source)


def parse_plan(text: str, source: str = "<plan>") -> PlanDocument:
    """Validate a plan given as YAML text.

    Args:
        text: the YAML source.
        source: name used in error messages (usually the file path).

    Returns:
        The validated plan with its text and node positions.

    Raises:
        PlanError: with every problem found, sorted by position.
    """
    try:
        yaml_source = load_yaml(text)
    except YamlLoadError as exc:
        raise PlanError(source, [_one_line(exc.issue)]) from None
    data = yaml_source.data
    if not isinstance(data, dict):
        found = "an empty document" if data is None else f"{describe(data)}"
        issue = PlanIssue(
            "",
            f"a plan must be a YAML mapping (name: ..., events: [...], ...); found {found}",
            *(yaml_source.position(()) or (1, 1)),  # an empty document: its start
        )
        raise PlanError(source, [issue])

    issues = list(yaml_source.issues)
    taken: set[str] = set()
    plan: Plan | None = None
    try:
        plan = Plan.model_validate(data, context={"references_checked": True})
    except ValidationError as exc:
        for error in exc.errors():
            issue = issue_from_error(error, yaml_source)
            taken.add(issue.path)
            issues.append(issue)
    for loc, message in reference_problems(data):
        path = format_loc(loc)
        if path not in taken:
            issues.append(PlanIssue(path, message, *(yaml_source.position(loc) or (None, None))))
    if issues or plan is None:
        # One line per problem, each once: a message may quote text with line breaks.
        unique = {_one_line(issue): None for issue in issues}
        issues = sorted(unique, key=lambda i: (i.line is None, i.line or 0, i.column or 0))
        causes = [_one_line(c) for c in likely_causes(data, issues, yaml_source)]
        raise PlanError(source, [*causes, *issues])
    return PlanDocument(plan=plan, text=text, source=source, _yaml=yaml_source)
