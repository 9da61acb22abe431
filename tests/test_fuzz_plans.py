"""Hostile plans: the shipped plans mutated by hypothesis, through ``qsp-compile``.

Every mutant either is still a valid plan, or is refused with exit 1 and one
``file:line:col: field: message`` line per problem: never a traceback, never a hang,
never a file left behind. ``make fuzz`` runs 10⁴ of them (``CHEKHOV_FUZZ_EXAMPLES``).
"""

from __future__ import annotations

import contextlib
import os
import signal
import tempfile
from collections.abc import Iterator
from pathlib import Path
from types import FrameType

import pytest
from hypothesis import HealthCheck, event, given, settings
from plan_fuzz import (
    EVERY_FIELD,
    SOURCES,
    Mutant,
    dump,
    edited_parent,
    get,
    mutants,
    paths,
    read_plan,
    replaced,
    signature,
    wrong_examples,
)
from typer.testing import CliRunner

from chekhov_compile.cli import app
from chekhov_compile.exceptions import PlanError, PlanIssue
from chekhov_compile.plan import (
    Activity,
    BoxRegion,
    Constraint,
    Foothold,
    FootholdRegion,
    Observation,
    PathConstraint,
    Plan,
    PolygonRegion,
    SetpointLimits,
    System,
    parse_plan,
)
from chekhov_compile.plan.yaml_source import load_yaml

runner = CliRunner()

EXAMPLES = int(os.environ.get("CHEKHOV_FUZZ_EXAMPLES", "200"))
TIME_LIMIT = 10.0  # [s] per plan: far above the slowest rejection (~50 ms)
#: Plans that compile in a few milliseconds: their mutants that are still valid compile too.
QUICK_TO_COMPILE = ("timing-only.yaml", "one-activity.yaml")
#: Problems about the document as a whole, not one field: they name no field path.
DOCUMENT_LEVEL = ("invalid YAML", "a plan must be a YAML mapping", "recursive YAML alias")


class Hang(Exception):
    """A fuzz case ran over ``TIME_LIMIT``."""


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise ``Hang`` in the block when it runs longer than ``seconds``."""

    def expire(signum: int, frame: FrameType | None) -> None:
        raise Hang(f"over {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def expected_issues(text: str, source: str) -> list[PlanIssue] | None:
    """Return the problems ``parse_plan`` finds, or None for a valid plan."""
    try:
        parse_plan(text, source)
    except PlanError as exc:
        return exc.issues
    return None


def check_issue(issue: PlanIssue, n_lines: int, mutant: Mutant) -> None:
    """One problem: at a line and column of the file, naming a field, on one line."""
    assert issue.line is not None and issue.column is not None, (issue, mutant)
    assert 1 <= issue.line <= n_lines + 1, (issue, mutant)
    assert issue.path or issue.message.startswith(DOCUMENT_LEVEL), (issue, mutant)
    assert "\n" not in issue.message and "\n" not in issue.path, (issue, mutant)


def check_mutant(mutant: Mutant, compile_valid: bool = False) -> str:
    """Compile ``mutant`` through the CLI in a fresh folder and check the outcome.

    Args:
        mutant: the plan.
        compile_valid: compile it when it is still a valid plan (else only validate it).

    Returns:
        "refused", "valid" or "valid (not compiled)", for the statistics.
    """
    with tempfile.TemporaryDirectory() as folder:
        plan, out = Path(folder) / "plan.yaml", Path(folder) / "plan.qcp.h5"
        plan.write_text(mutant.text, encoding="utf-8")
        with time_limit(TIME_LIMIT):
            issues = expected_issues(mutant.text, str(plan))
            if issues is None and not compile_valid:
                return "valid (not compiled)"
            result = runner.invoke(app, ["compile", str(plan), "-o", str(out), "--quiet"])
        # CliRunner catches what the command raises: anything but an exit is a crash.
        assert result.exception is None or isinstance(result.exception, SystemExit), (
            result.exception,
            mutant,
        )
        assert "Traceback" not in result.output, mutant
        left = sorted(p.name for p in Path(folder).iterdir())
        if issues is None:
            assert result.exit_code in (0, 1), (result.output, mutant)
            assert left == sorted(
                {"plan.yaml", out.name} if result.exit_code == 0 else {"plan.yaml"}
            )
            return "valid"
        assert result.exit_code == 1, (result.output, mutant)
        assert result.stdout == "", mutant
        assert result.stderr.splitlines() == [i.format(str(plan)) for i in issues], mutant
        n_lines = len(mutant.text.splitlines())
        for issue in issues:
            check_issue(issue, n_lines, mutant)
        assert left == ["plan.yaml"], (left, mutant)
    return "refused"


@settings(
    max_examples=EXAMPLES,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@pytest.mark.slow
@given(mutants())
def test_mutated_plans_are_refused_with_positions_or_valid(mutant: Mutant) -> None:
    event(check_mutant(mutant, compile_valid=mutant.source in QUICK_TO_COMPILE))
    event(f"plan {mutant.source}")


@pytest.mark.parametrize("name", sorted(SOURCES))
def test_the_fuzzed_plans_are_valid_and_round_trip_through_the_fuzz_writer(name: str) -> None:
    text = SOURCES[name]
    parse_plan(text, name)
    assert load_yaml(dump(read_plan(text))).data == load_yaml(text).data


EVERY_FIELD_TREE = read_plan(EVERY_FIELD)
#: The first node of each field of EVERY_FIELD, by signature (``activities[].goal``).
FIELDS = {signature(EVERY_FIELD_TREE, p): p for p in reversed(paths(EVERY_FIELD_TREE))}


def test_every_field_of_the_format_is_in_the_plan_the_sweep_mutates() -> None:
    models = [Plan, System, Activity, SetpointLimits, BoxRegion, PolygonRegion, PathConstraint]
    models += [Constraint, Observation, Foothold, FootholdRegion]
    names = {info.alias or name for m in models for name, info in m.model_fields.items()}
    written = {part for field in FIELDS for part in field.replace("[]", "").split(".")}
    assert names <= written, names - written


@pytest.mark.parametrize("field", sorted(FIELDS))
def test_every_wrong_kind_of_every_field_is_refused_or_valid(field: str) -> None:
    path = FIELDS[field]
    original = get(EVERY_FIELD_TREE, path)
    outcomes = []
    for value in wrong_examples(original):
        text = dump(replaced(EVERY_FIELD_TREE, path, value))
        outcomes.append(check_mutant(Mutant("every-field", text, (f"{field} = {value!r}",))))
    # A wrong kind is refused, except null for an optional field (description, init, next).
    assert outcomes.count("refused") >= len(outcomes) - 1, outcomes


@pytest.mark.parametrize("field", sorted(f for f in FIELDS if not f.endswith("[]")))
def test_dropping_or_repeating_any_key_is_refused_or_valid(field: str) -> None:
    path = FIELDS[field]
    dropped = edited_parent(EVERY_FIELD_TREE, path, lambda c, i: c.pop(i))
    repeated = edited_parent(EVERY_FIELD_TREE, path, lambda c, i: c.insert(i + 1, c[i]))
    check_mutant(Mutant("every-field", dump(dropped), (f"drop {field}",)))
    assert check_mutant(Mutant("every-field", dump(repeated), (f"repeat {field}",))) == "refused"


# ---------------------------------------------------------------------------------------
# The crash classes the fuzzer found, each pinned by its exact message.

SWAY = """\
name: sway
events: [start, shifted, finish]
systems:
  cm_y: {kp: 20.0, kd: 9.0}
activities:
  - name: shift_left
    system: cm_y
    start: start
    finish: shifted
    setpoint_limits: {y: [-0.12, 0.12], ydot: [0.0, 0.0]}
    goal: {y: [0.06, 0.09], ydot: [-0.05, 0.05]}
    next: shift_back
  - name: shift_back
    system: cm_y
    start: shifted
    finish: finish
    setpoint_limits: {y: [-0.12, 0.12], ydot: [0.0, 0.0]}
    goal: {y: [-0.01, 0.01], ydot: [-0.02, 0.02]}
constraints:
  - {from: start, to: finish, min: 1.5, max: 3.0}
"""


def refusal(text: str, tmp_path: Path) -> str:
    """Return what ``qsp-compile`` prints on stderr for a plan it must refuse (exit 1)."""
    plan, out = tmp_path / "p.yaml", tmp_path / "p.qcp.h5"
    plan.write_text(text, encoding="utf-8")
    result = runner.invoke(app, ["compile", str(plan), "-o", str(out)])
    assert result.exit_code == 1 and result.exception is not None, result.output
    assert isinstance(result.exception, SystemExit), result.exception
    assert sorted(tmp_path.iterdir()) == [plan]
    return result.stderr.replace(str(plan), "p.yaml")


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        # The issue's report: reference checks hashed a list (TypeError).
        (
            "    system: cm_y\n    start: shifted",
            "    system: []\n    start: shifted",
            "p.yaml:14:5: activities[1].system: expected a name or text, got a list\n",
        ),
        (
            "    finish: shifted\n",
            "    finish: {at: shifted}\n",
            "p.yaml:9:5: activities[0].finish: expected a name or text, got a mapping\n",
        ),
    ],
)
def test_a_list_or_mapping_for_a_name_is_an_error_at_its_line(
    old: str, new: str, expected: str, tmp_path: Path
) -> None:
    assert refusal(SWAY.replace(old, new), tmp_path) == expected


def test_a_key_that_is_not_text_is_named_as_yaml_writes_it(tmp_path: Path) -> None:
    # "did you mean" and the list of systems joined a bool key as text (TypeError).
    text = SWAY.replace("  cm_y: {kp", "  true: {kp").replace("null: {kp", "")
    assert refusal(text, tmp_path) == (
        "p.yaml:4:3: systems[true]: invalid key: expected a name or text, got true\n"
        "p.yaml:7:5: activities[0].system: unknown system 'cm_y'; systems are: true\n"
        "p.yaml:14:5: activities[1].system: unknown system 'cm_y'; systems are: true\n"
    )
    # pydantic writes a null key as 'None': the error is at the key, spelt null.
    text = SWAY.replace("  cm_y: {kp", "  cm_y: {kp: 1, kd: 1}\n  null: {kp")
    assert refusal(text, tmp_path).startswith(
        "p.yaml:5:3: systems[null]: invalid key: expected a name or text, got null\n"
    )


def test_line_breaks_and_odd_keys_stay_on_one_line(tmp_path: Path) -> None:
    text = SWAY.replace("name: sway", '"": sway\n"a\\nb": 1')
    assert refusal(text, tmp_path) == (
        "p.yaml:1:1: name: missing required field 'name'\n"
        "p.yaml:1:1: ['']: unknown field ''; allowed fields are: name, description, "
        "control_period, events, systems, footholds, activities, constraints\n"
        "p.yaml:2:1: ['a\\nb']: unknown field 'a\\nb'; allowed fields are: name, description, "
        "control_period, events, systems, footholds, activities, constraints\n"
    )


def test_escaped_surrogate_pairs_are_joined_and_lone_ones_refused(tmp_path: Path) -> None:
    # PyYAML decodes "\ud83d" to a lone surrogate: pydantic then failed at no position.
    joined = SWAY.replace("name: sway", 'name: "\\ud83d\\ude00"')
    assert refusal(joined, tmp_path).startswith("p.yaml:1:1: name: invalid name '😀'")
    lone = SWAY.replace("name: sway", 'name: "a\\ud83d"')
    assert refusal(lone, tmp_path) == (
        "p.yaml:1:7: name: invalid text: a lone UTF-16 surrogate \\ud83d (half of an escaped "
        "pair); write the character itself or \\U followed by 8 hex digits\n"
    )


def test_an_integer_of_5000_digits_is_an_error_not_a_crash(tmp_path: Path) -> None:
    # PyYAML's int() refuses more than 4300 digits with a ValueError.
    text = SWAY.replace("kp: 20.0", "kp: " + "9" * 5000)
    assert refusal(text, tmp_path) == (
        "p.yaml:4:14: systems.cm_y.kp: invalid YAML value: Exceeds the limit (4300 digits) "
        "for integer string conversion: value has 5000 digits\n"
    )


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("", "p.yaml:1:1: a plan must be a YAML mapping (name: ..., events: [...], ...); "
         "found an empty document\n"),
        ("name: s\x00way\n", "p.yaml:1:8: invalid YAML: unacceptable character #x0000: "
         "special characters are not allowed\n"),
        ("name: a\nx: " + "[" * 2000 + "]" * 2000 + "\n", "p.yaml:2:1003: invalid YAML: "
         "exceeded maximum nesting depth (while increasing flow level at line 2)\n"),
        ("events: !!set {a, b}\n", "p.yaml:1:9: events: a YAML !!set has no order: write a "
         "list [...]\n"),
    ],
    ids=["empty", "nul", "deep", "set"],
)  # fmt: skip
def test_document_level_problems_have_a_position(text: str, expected: str, tmp_path: Path) -> None:
    assert refusal(text, tmp_path) == expected


def test_collections_nested_deeper_than_max_depth_are_refused_at_the_node(tmp_path: Path) -> None:
    text = "name: a\nevents: [s]\nx: " + "[" * 120 + "]" * 120 + "\n"
    message = refusal(text, tmp_path)
    # The root mapping is the first level, x the second: the 101st is x[0]...[0] (99 times).
    assert message.startswith("p.yaml:3:103: x" + "[0]" * 99 + ": invalid YAML: collections")
    assert message.endswith("nested deeper than 100 levels (MAX_DEPTH)\n")


@pytest.mark.parametrize(("pair", "count"), [("[]", "0 items"), ("[0.0]", "1 item")])
def test_a_pair_with_too_few_items_says_so_once(pair: str, count: str, tmp_path: Path) -> None:
    # pydantic reports each missing item as a missing field ('1'), once per item.
    text = SWAY.replace("ydot: [0.0, 0.0]}", f"ydot: {pair}}}", 1)
    assert refusal(text, tmp_path) == (
        f"p.yaml:10:41: activities[0].setpoint_limits.ydot: expected a pair of numbers, "
        f"got {count}\n"
    )
