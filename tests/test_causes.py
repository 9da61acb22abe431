"""Likely causes: one line before the many problems that follow from one slip."""

from __future__ import annotations

import pytest

from chekhov_compile.exceptions import PlanError
from chekhov_compile.plan import parse_plan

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
  - {from: start, to: shifted, min: 0.5, max: 1.2}
  - {from: start, to: finish, min: 1.5, max: 3.0}
"""


def problems(text: str) -> list[str]:
    with pytest.raises(PlanError) as info:
        parse_plan(text, "sway.yaml")
    return str(info.value).splitlines()


def test_constraint_rows_read_as_activities_name_the_missing_key_first() -> None:
    lines = problems(SWAY.replace("constraints:\n", ""))
    assert lines[0] == (
        "sway.yaml:19:5: activities[2]: likely cause of the 20 problems of "
        "activities[2]..activities[3]: they look like constraints (from, max, min, to), not "
        "activities; is the line 'constraints:' above them missing or indented wrongly?"
    )
    assert len(lines) == 21
    assert lines[1] == "sway.yaml:19:5: activities[2].name: missing required field 'name'"


def test_one_misplaced_row_is_named_alone() -> None:
    text = SWAY.replace(
        "constraints:\n  - {from: start, to: shifted, min: 0.5, max: 1.2}\n",
        "  - {from: start, to: shifted, min: 0.5, max: 1.2}\nconstraints:\n",
    )
    assert problems(text)[0] == (
        "sway.yaml:19:5: activities[2]: likely cause of its 10 problems: it looks like a "
        "constraint (from, max, min, to), not an activity; is the line 'constraints:' above "
        "it missing or indented wrongly?"
    )


def test_path_constraint_rows_among_the_constraints() -> None:
    text = SWAY + "  - {y: 1.0, max: 0.2}\n"
    assert problems(text)[0] == (
        "sway.yaml:22:5: constraints[2]: likely cause of its 3 problems: it looks like a path "
        "constraint (max, y), not a constraint; is the line 'path_constraints:' above it "
        "missing or indented wrongly?"
    )


def test_a_misspelt_section_is_named_before_the_references_it_breaks() -> None:
    assert problems(SWAY.replace("systems:", "sytems:")) == [
        "sway.yaml:3:1: sytems: likely cause of 3 problems: 'sytems' is a misspelt 'systems', "
        "so the plan has no systems",
        "sway.yaml:3:1: sytems: unknown field 'sytems' (did you mean 'systems'?); allowed "
        "fields are: name, description, control_period, events, systems, footholds, "
        "activities, constraints",
        "sway.yaml:7:5: activities[0].system: unknown system 'cm_y'; the plan has no systems",
        "sway.yaml:14:5: activities[1].system: unknown system 'cm_y'; the plan has no systems",
    ]


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("    goal: {y: [0.06", "    gaol: {y: [0.06"),  # a typo in an activity, not a row
        ("  - {from: start, to: finish, min: 1.5, max: 3.0}", "  - {from: start, to: x}"),
        ("name: shift_back", "name: [shift_back]"),  # the successor's name, not a row
    ],
)
def test_no_cause_is_guessed_for_problems_of_their_own(old: str, new: str) -> None:
    lines = problems(SWAY.replace(old, new))
    assert not any("likely cause" in line for line in lines), lines


def test_a_misspelt_events_key_explains_the_missing_events() -> None:
    assert problems(SWAY.replace("events: [start", "event: [start"))[:2] == [
        "sway.yaml:2:1: event: likely cause of 2 problems: 'event' is a misspelt 'events', so "
        "the plan has no events",
        "sway.yaml:1:1: events: missing required field 'events'",
    ]
