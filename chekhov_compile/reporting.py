"""How ``qsp-compile check`` and ``qsp-compile compile`` report problems: text, JSON, GitHub.

One :class:`Problem` per thing wrong, with where it is (file, line, column, field); one
:class:`CheckResult` per (plan, artifact) pair. :func:`render` writes them in one of
:data:`FORMATS`:

- ``text``: one line per problem, ``file:line:col: message`` (as compilers write), then a
  summary line;
- ``json``: one JSON document for scripts, the schema ``schemas/check-result.schema.json``;
- ``github``: GitHub Actions workflow commands, ``::error file=F,line=L,col=C,title=T::M``,
  so a failing check is annotated on the plan's line in the pull request.

The user's guide is ``docs/ci.md``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from chekhov_compile.exceptions import CompileError, PlanError

FORMATS = ("text", "json", "github")

#: Version of the JSON document (``schemas/check-result.schema.json``).
RESULT_SCHEMA = "chekhov-check-result"
RESULT_VERSION = 1

#: What a problem is about; a result's ``status`` is its first problem's kind, or "fresh".
KINDS = (
    "invalid-plan",  # the plan does not validate (its own error, file:line:col)
    "compile-error",  # the plan validates but does not compile (qsp-compile compile)
    "bad-artifact",  # the artifact does not load: missing, foreign, other format version
    "compiler",  # written by another compiler
    "options",  # compiled with other options (--method, --tubes, the compiler's limits)
    "stale-plan",  # compiled from another plan: the normalised plan differs
    "missing-artifact",  # a plan without its artifact (the directory form)
    "no-plan",  # an artifact without its plan (the directory form)
    "failed-check",  # the artifact checks (polygons, chains, soundness sample) failed
)


@dataclass(frozen=True)
class Problem:
    """One thing wrong, with where it is.

    Attributes:
        kind: one of :data:`KINDS`.
        message: one line, without the location.
        file: the file it is in (the plan, or the artifact), None when not one file.
        line: 1-based line in ``file``, None when unknown.
        column: 1-based column in ``file``, None when unknown.
        field: the plan's field path (``activities[0].goal``), None when not a field.
    """

    kind: str
    message: str
    file: str | None = None
    line: int | None = None
    column: int | None = None
    field: str | None = None

    def text(self) -> str:
        """Return ``file:line:col: message`` (parts omitted when unknown)."""
        where = self.file or ""
        if where and self.line is not None:
            where += f":{self.line}"
            if self.column is not None:
                where += f":{self.column}"
        return f"{where}: {self.message}" if where else self.message

    def github(self) -> str:
        """Return the GitHub workflow command ``::error file=…,line=…,col=…,title=…::message``."""
        props = []
        if self.file:
            props.append(f"file={escape_property(self.file)}")
            if self.line is not None:
                props.append(f"line={self.line}")
                if self.column is not None:
                    props.append(f"col={self.column}")
        props.append(f"title={escape_property('qsp-compile: ' + self.kind)}")
        return f"::error {','.join(props)}::{escape_data(self.message)}"

    def as_json(self) -> dict[str, Any]:
        """Return the problem as the JSON schema's ``problem`` object."""
        return {
            "kind": self.kind,
            "message": self.message,
            "file": self.file,
            "line": self.line,
            "column": self.column,
            "field": self.field,
        }


@dataclass
class CheckResult:
    """The verdict on one (plan, artifact) pair.

    Attributes:
        plan: the plan file, None for an artifact without a plan.
        artifact: the artifact file, None when there is none (a compile that failed).
        problems: what is wrong (empty: fresh).
        detail: one line on what passed (fresh: how it was compiled; the artifact checks).
    """

    plan: str | None
    artifact: str | None
    problems: list[Problem] = field(default_factory=list)
    detail: str = ""

    @property
    def ok(self) -> bool:
        """Whether nothing is wrong."""
        return not self.problems

    @property
    def status(self) -> str:
        """``"fresh"`` when ok, else the first problem's kind."""
        return "fresh" if self.ok else self.problems[0].kind

    def as_json(self) -> dict[str, Any]:
        """Return the result as the JSON schema's ``result`` object."""
        return {
            "plan": self.plan,
            "artifact": self.artifact,
            "status": self.status,
            "detail": self.detail,
            "problems": [p.as_json() for p in self.problems],
        }


def escape_data(text: str) -> str:
    """Escape a workflow command's message: ``%`` → ``%25``, CR → ``%0D``, LF → ``%0A``."""
    return text.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def escape_property(text: str) -> str:
    """Escape a workflow command's property value: as :func:`escape_data`, and ``:`` ``,``."""
    return escape_data(text).replace(":", "%3A").replace(",", "%2C")


def plan_error_problems(exc: PlanError) -> list[Problem]:
    """Return one ``invalid-plan`` problem per issue of ``exc``, at its file:line:col."""
    return [
        Problem(
            kind="invalid-plan",
            message=f"{issue.path}: {issue.message}" if issue.path else issue.message,
            file=exc.source,
            line=issue.line,
            column=issue.column,
            field=issue.path or None,
        )
        for issue in exc.issues
    ]


def compile_error_problems(exc: CompileError, plan: str) -> list[Problem]:
    """Return the problems of a failed compile of ``plan``: the plan's issues, or one line."""
    if isinstance(exc, PlanError):
        return plan_error_problems(exc)
    lines = str(exc).splitlines() or [type(exc).__name__]
    message = lines[0] + (
        f" ({len(lines) - 1} more line(s) in the text format)" if lines[1:] else ""
    )
    prefix = f"{plan}: "
    return [Problem("compile-error", message.removeprefix(prefix), file=plan)]


def summary(results: list[CheckResult]) -> str:
    """Return the last line: how many pairs, how many fresh, the problems by kind."""
    counts: dict[str, int] = {}
    for result in results:
        counts[result.status] = counts.get(result.status, 0) + 1
    fresh = counts.pop("fresh", 0)
    failing = len(results) - fresh
    text = f"qsp-compile check: {len(results)} checked, {fresh} fresh, {failing} failing"
    if counts:
        text += " (" + ", ".join(f"{counts[k]} {k}" for k in KINDS if k in counts) + ")"
    return text


def render(
    results: list[CheckResult],
    fmt: str,
    command: str,
    last: str | None = None,
    passed: bool = True,
) -> tuple[list[str], list[str]]:
    """Return (stdout lines, stderr lines) reporting ``results`` in ``fmt``.

    Args:
        results: the verdicts.
        fmt: one of :data:`FORMATS`.
        command: ``"check"`` or ``"compile"`` (the JSON document's ``command``).
        last: the last line (text and github formats); None: :func:`summary`.
        passed: also print what passed (each ok result's ``detail``; text and github).

    Text: problems on stderr, what passed and the last line on stdout. JSON and github:
    everything on stdout (GitHub reads workflow commands there).
    """
    closing = summary(results) if last is None else last
    if fmt == "json":
        document = {
            "schema": RESULT_SCHEMA,
            "version": RESULT_VERSION,
            "command": command,
            "ok": all(r.ok for r in results),
            "results": [r.as_json() for r in results],
            "summary": closing,
        }
        return [json.dumps(document, indent=2, allow_nan=False)], []
    problems = [p for r in results for p in r.problems]
    shown = [r.detail for r in results if passed and r.ok and r.detail]
    tail = [closing] if closing else []
    if fmt == "github":
        return [p.github() for p in problems] + shown + tail, []
    return shown + tail, [p.text() for p in problems]
