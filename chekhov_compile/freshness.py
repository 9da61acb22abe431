"""Is an artifact fresh: compiled from its plan's current text, by this compiler, as expected?

``qsp-compile check ART --plan PLAN`` (:func:`check_freshness`) and ``qsp-compile check
--plans DIR --artifacts DIR`` (:func:`check_folders`). An artifact is fresh when, in order:

1. the plan validates (else the plan's own errors, at file:line:col);
2. the artifact loads (format, version, source hash: :func:`chekhov_run.load`);
3. it was written by this compiler (the ``compiler`` attribute, name and version);
4. it was compiled with the options expected — ``--method`` and ``--tubes`` (by default
   what ``qsp-compile PLAN`` does: ``exact``, ``stepwise``) and the compiler's limits
   (:func:`chekhov_compile.provenance.compile_options`);
5. its normalised plan (``plan_model_sha256``) is the plan's on disk: comments and layout
   do not count, a changed value does. When it differs, the plan it was compiled from
   (``plan/source``) and the plan on disk are both loaded and their models compared; the
   problem names the first differing field (in the file's order) at its line.

The first failing step is the result's one problem (the plan's errors may be several).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from difflib import SequenceMatcher
from pathlib import Path
from typing import Any

import h5py

from chekhov_compile.artifact_writer import COMPILER_NAME
from chekhov_compile.exceptions import PlanError
from chekhov_compile.plan.loading import PlanDocument, load_plan, parse_plan
from chekhov_compile.plan.yaml_source import Loc, format_loc
from chekhov_compile.provenance import compile_options, plan_data, plan_model_sha256
from chekhov_compile.reporting import CheckResult, Problem, plan_error_problems
from chekhov_run import load
from chekhov_run.exceptions import ChekhovRunError
from chekhov_run.io import layout

DEFAULT_METHOD = "exact"  # what ``qsp-compile PLAN`` does
DEFAULT_TUBES = "stepwise"
ARTIFACT_SUFFIX = ".qcp.h5"
PLAN_SUFFIXES = (".yaml", ".yml")
_SHOWN = 40  # characters of a value quoted in a message


class _Missing:
    """A field present on one side of a comparison only."""


_MISSING = _Missing()


def artifact_name(plan_name: str) -> str:
    """Return the artifact's file name for a plan file name: ``walk.yaml`` → ``walk.qcp.h5``."""
    for suffix in PLAN_SUFFIXES:
        if plan_name.endswith(suffix):
            return plan_name[: -len(suffix)] + ARTIFACT_SUFFIX
    return plan_name + ARTIFACT_SUFFIX


def recompile_command(plan: str, artifact: str, method: str, tubes: str) -> str:
    """Return the ``qsp-compile`` command line that makes ``artifact`` fresh."""
    options = "" if method == DEFAULT_METHOD else f" --method {method}"
    options += "" if tubes == DEFAULT_TUBES else f" --tubes {tubes}"
    return f"qsp-compile {plan}{options} -o {artifact}"


def _text(value: Any) -> str | None:
    if value is None:
        return None
    return value.decode() if isinstance(value, bytes) else str(value)


def _recorded(artifact: Path) -> dict[str, str | None]:
    """Return the provenance attributes (None where absent) of a file that loads."""
    with h5py.File(artifact, "r") as f:
        return {
            name: _text(f.attrs.get(name))
            for name in (
                layout.ATTR_COMPILER,
                layout.ATTR_COMPILE_OPTIONS,
                layout.ATTR_PLAN_MODEL_SHA256,
            )
        }


def _show(value: Any) -> str:
    if isinstance(value, float) and math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    text = json.dumps(value, allow_nan=True) if not isinstance(value, str) else repr(value)
    return text if len(text) <= _SHOWN else text[: _SHOWN - 3] + "..."


def _same(old: Any, new: Any) -> bool:
    return type(old) is type(new) and old == new


def differences(old: Any, new: Any, loc: Loc = ()) -> Iterator[tuple[Loc, Any, Any]]:
    """Yield ``(field path, old value, new value)`` for every leaf where two plans differ.

    A field on one side only has the other side's value :data:`_MISSING`.
    """
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new), key=str):
            yield from differences(old.get(key, _MISSING), new.get(key, _MISSING), (*loc, key))
    elif isinstance(old, list) and isinstance(new, list):
        if len(old) == len(new):
            for i, (a, b) in enumerate(zip(old, new, strict=True)):
                yield from differences(a, b, (*loc, i))
            return
        # Items inserted or removed: align the lists first, so that one constraint added
        # reads as that one added, not as every later one changed. Paths index the plan
        # on disk (a removed item: where it was).
        keys = [json.dumps(x, sort_keys=True, allow_nan=True) for x in old]
        matcher = SequenceMatcher(
            None, keys, [json.dumps(x, sort_keys=True, allow_nan=True) for x in new], autojunk=False
        )
        for tag, i1, i2, j1, j2 in matcher.get_opcodes():
            if tag == "equal":
                continue
            paired = min(i2 - i1, j2 - j1)
            for k in range(paired):
                yield from differences(old[i1 + k], new[j1 + k], (*loc, j1 + k))
            for j in range(j1 + paired, j2):
                yield (*loc, j), _MISSING, new[j]
            for i in range(i1 + paired, i2):
                yield (*loc, j1 + paired), old[i], _MISSING
    elif not _same(old, new):
        yield loc, old, new


def _stale(document: PlanDocument, compiled_text: str, artifact: str, fix: str) -> Problem:
    """The problem of a plan changed since ``compiled_text``: its first differing field."""
    plan = document.source
    try:
        before = parse_plan(compiled_text, f"{artifact}:{layout.PLAN_SOURCE}")
    except PlanError:
        return Problem(
            "stale-plan",
            f"{artifact} is stale: the plan changed (the text it was compiled from no longer "
            f"validates); recompile: {fix}",
            file=plan,
        )
    found = list(differences(plan_data(before.plan), plan_data(document.plan)))
    if not found:  # the hashes differ, the models do not: another normalisation
        return Problem(
            "stale-plan",
            f"{artifact} is stale: its normalised plan hash is not this plan's; recompile: {fix}",
            file=plan,
        )

    def where(item: tuple[Loc, Any, Any]) -> tuple[int, int]:
        return document.position(item[0]) or (0, 0)

    loc, old, new = min(found, key=where)
    path = format_loc(loc)
    if old is _MISSING:
        change = f"{path} was added since it was compiled"
    elif new is _MISSING:
        change = f"{path} was removed since it was compiled (it was {_show(old)})"
    else:
        change = f"{path} is now {_show(new)}, was {_show(old)} when compiled"
    more = f" (and {len(found) - 1} more change(s))" if len(found) > 1 else ""
    line, column = document.position(loc) or (None, None)
    return Problem(
        "stale-plan",
        f"{artifact} is stale: {change}{more}; recompile: {fix}",
        file=plan,
        line=line,
        column=column,
        field=path,
    )


def _option_problem(
    recorded: str | None, method: str, tubes: str, plan: str, artifact: str, fix: str
) -> Problem | None:
    if recorded is None:
        return Problem(
            "options",
            f"{artifact} records no compile options ({layout.ATTR_COMPILE_OPTIONS!r}); "
            f"recompile: {fix}",
            file=plan,
        )
    try:
        found: Any = json.loads(recorded)
    except ValueError:
        found = None
    expected = compile_options(method, tubes)
    if not isinstance(found, dict):
        return Problem(
            "options",
            f"{artifact}: attribute {layout.ATTR_COMPILE_OPTIONS!r} is not a JSON object; "
            f"recompile: {fix}",
            file=plan,
        )
    for option in ("method", "tubes"):
        if found.get(option) != expected[option]:
            return Problem(
                "options",
                f"{artifact} was compiled with --{option} {found.get(option)}, the check "
                f"expects --{option} {expected[option]}: recompile ({fix}) or check with "
                f"--{option} {found.get(option)}",
                file=plan,
            )
    limits: dict[str, Any] = found["limits"] if isinstance(found.get("limits"), dict) else {}
    for name, value in expected["limits"].items():
        if not _same(limits.get(name), value):
            return Problem(
                "options",
                f"{artifact} was compiled with the limit {name} = {_show(limits.get(name))}, "
                f"this compiler's is {_show(value)}; recompile: {fix}",
                file=plan,
            )
    return None


def check_freshness(
    artifact: str | Path,
    plan: str | Path,
    *,
    method: str = DEFAULT_METHOD,
    tubes: str = DEFAULT_TUBES,
) -> CheckResult:
    """Check that ``artifact`` is ``plan`` compiled now with ``method`` and ``tubes``.

    Args:
        artifact: the ``.qcp.h5`` file.
        plan: the plan file it should come from.
        method: the ``--method`` expected (default: ``qsp-compile``'s).
        tubes: the ``--tubes`` expected (default: ``qsp-compile``'s).

    Returns:
        The result: no problem when fresh, else the first failing step's (module doc).
    """
    art, source = str(artifact), str(plan)
    result = CheckResult(plan=source, artifact=art)
    fix = recompile_command(source, art, method, tubes)
    try:
        document = load_plan(plan)
    except PlanError as exc:
        result.problems = plan_error_problems(exc)
        return result
    try:
        qcp = load(artifact)
        recorded = _recorded(Path(artifact))
    except (ChekhovRunError, OSError) as exc:
        message = str(exc).removeprefix(f"{art}: ")
        result.problems = [Problem("bad-artifact", f"{message}; recompile: {fix}", file=art)]
        return result
    compiler = recorded[layout.ATTR_COMPILER]
    if compiler != COMPILER_NAME:
        result.problems = [
            Problem(
                "compiler",
                f"{art} was written by {compiler!r}, this compiler is {COMPILER_NAME!r}; "
                f"recompile: {fix}",
                file=source,
            )
        ]
        return result
    problem = _option_problem(
        recorded[layout.ATTR_COMPILE_OPTIONS], method, tubes, source, art, fix
    )
    if problem is not None:
        result.problems = [problem]
        return result
    digest = plan_model_sha256(document.plan)
    if recorded[layout.ATTR_PLAN_MODEL_SHA256] != digest:
        result.problems = [_stale(document, qcp.plan_text, art, fix)]
        return result
    result.detail = (
        f"{art}: fresh: compiled from {source} (normalised plan sha256 {digest[:12]}) with "
        f"--method {method} --tubes {tubes} by {COMPILER_NAME}"
    )
    return result


def check_folders(
    plans: str | Path,
    artifacts: str | Path,
    *,
    method: str = DEFAULT_METHOD,
    tubes: str = DEFAULT_TUBES,
) -> list[CheckResult]:
    """Check every plan of a folder against its artifact in another; list the unmatched.

    The plans are the folder's ``*.yaml`` and ``*.yml`` files (not its subfolders); the
    artifact of ``NAME.yaml`` is ``ARTIFACTS/NAME.qcp.h5`` (``make check-artifacts``'
    layout). Every pair is checked with the same ``method`` and ``tubes``.

    Args:
        plans: the plans' folder.
        artifacts: the artifacts' folder (it may not exist: every plan then lacks one).
        method: the ``--method`` expected.
        tubes: the ``--tubes`` expected.

    Returns:
        One result per plan, in name order, then one per artifact without a plan.

    Raises:
        NotADirectoryError: ``plans`` is not a folder.
    """
    plan_dir, artifact_dir = Path(plans), Path(artifacts)
    if not plan_dir.is_dir():
        raise NotADirectoryError(f"{plan_dir}: no such folder of plans")
    results = []
    expected = set()
    for plan in sorted(p for p in plan_dir.iterdir() if p.suffix in PLAN_SUFFIXES and p.is_file()):
        artifact = artifact_dir / artifact_name(plan.name)
        expected.add(artifact.name)
        if artifact.exists():
            results.append(check_freshness(artifact, plan, method=method, tubes=tubes))
            continue
        fix = recompile_command(str(plan), str(artifact), method, tubes)
        problem = Problem(
            "missing-artifact",
            f"no artifact {artifact} for this plan; compile it: {fix}",
            str(plan),
        )
        results.append(CheckResult(plan=str(plan), artifact=None, problems=[problem]))
    found = sorted(artifact_dir.glob("*" + ARTIFACT_SUFFIX)) if artifact_dir.is_dir() else []
    for artifact in found:
        if artifact.name in expected:
            continue
        stem = artifact.name[: -len(ARTIFACT_SUFFIX)]
        problem = Problem(
            "no-plan",
            f"no plan {plan_dir / (stem + '.yaml')} for this artifact: delete it or restore "
            "its plan",
            str(artifact),
        )
        results.append(CheckResult(plan=None, artifact=str(artifact), problems=[problem]))
    return results
