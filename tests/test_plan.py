"""Tests of the plan format: loading, validation, error messages and positions."""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from chekhov_compile.exceptions import PlanError
from chekhov_compile.plan import (
    MAX_EVENTS,
    BoxRegion,
    Plan,
    PolygonRegion,
    load_plan,
    parse_plan,
    path_constraint_rows,
    region_vertices,
    setpoint_bounds,
)

ROOT = Path(__file__).resolve().parent.parent
PLANS = sorted((ROOT / "plans").glob("*.yaml"))
BAD = Path(__file__).resolve().parent / "bad_plans"

# The contract plan without comments, so that the line numbers below are plain to see.
BASE = """\
name: sway
control_period: 0.01
events: [start, shifted, finish]
systems:
  cm_y: {kp: 20.0, kd: 9.0}
activities:
  - name: shift_left
    system: cm_y
    start: start
    finish: shifted
    setpoint_limits: {y: [-0.12, 0.12], ydot: [0.0, 0.0]}
    init: {y: [-0.005, 0.005], ydot: [-0.01, 0.01]}
    goal: {vertices: [[0.06, -0.05], [0.09, -0.05], [0.09, 0.05], [0.06, 0.05]]}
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


def edited(old: str, new: str, text: str = BASE) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def error_of(text: str) -> str:
    with pytest.raises(PlanError) as info:
        parse_plan(text, "sway.yaml")
    return str(info.value)


# --- valid plans ---------------------------------------------------------------------


@pytest.mark.parametrize("path", PLANS, ids=lambda p: p.name)
def test_every_shipped_plan_loads(path: Path) -> None:
    document = load_plan(path)
    assert document.plan.name == path.stem
    assert document.source == str(path)
    assert document.text == path.read_text(encoding="utf-8")


def test_shipped_plans_are_the_three_expected() -> None:
    assert {p.name for p in PLANS} >= {"sway.yaml", "one-activity.yaml", "timing-only.yaml"}


def test_sway_plan_matches_the_contract() -> None:
    plan = load_plan(ROOT / "plans" / "sway.yaml").plan
    assert plan == parse_plan(BASE, "base").plan


def test_contract_plan_fields() -> None:
    document = parse_plan(BASE, "sway.yaml")
    plan = document.plan
    assert plan.start_event == "start"
    assert plan.event_index() == {"start": 0, "shifted": 1, "finish": 2}
    assert plan.systems["cm_y"].kp == 20.0
    first, second = plan.activities
    assert first.next == "shift_back"
    assert plan.predecessor("shift_back") is first
    assert plan.predecessor("shift_left") is None
    assert plan.activity("shift_back") is second
    with pytest.raises(KeyError):
        plan.activity("nope")
    assert isinstance(first.goal, PolygonRegion)
    assert isinstance(second.goal, BoxRegion)
    assert first.init is not None and second.init is None
    assert plan.constraints[1].from_event == "start"
    assert (plan.constraints[1].min, plan.constraints[1].max) == (1.5, 3.0)


def test_timing_only_plan_defaults() -> None:
    plan = parse_plan("name: t\nevents: [a, b]\nconstraints:\n  - {from: a, to: b, max: 2}\n").plan
    assert plan.control_period == 0.01
    assert plan.activities == [] and plan.systems == {}
    assert (plan.constraints[0].min, plan.constraints[0].max) == (0.0, 2.0)


def test_constraint_bounds_accept_infinity() -> None:
    text = "name: t\nevents: [a, b]\nconstraints:\n  - {from: a, to: b, min: -.inf, max: .inf}\n"
    constraint = parse_plan(text).plan.constraints[0]
    assert (constraint.min, constraint.max) == (-math.inf, math.inf)
    only_min = parse_plan(text.replace(", max: .inf", "")).plan.constraints[0]
    assert only_min.max == math.inf


def test_yaml_12_floats_such_as_1e_minus_3_are_numbers() -> None:
    plan = parse_plan(edited("control_period: 0.01", "control_period: 1e-3")).plan
    assert plan.control_period == 1e-3


def test_positions_point_at_keys_and_items() -> None:
    document = parse_plan(BASE, "sway.yaml")
    assert document.position(("activities", 0, "goal")) == (13, 5)
    assert document.position(("activities", 1)) == (15, 5)
    assert document.position(("events", 2)) == (3, 26)
    assert document.position(("constraints", 1, "max")) == (23, 41)
    # A field not written in the file: its nearest ancestor.
    assert document.position(("activities", 1, "init")) == (15, 5)
    assert document.position(()) == (1, 1)


def test_sha256_is_of_the_source_text() -> None:
    import hashlib

    document = parse_plan(BASE)
    assert document.sha256 == hashlib.sha256(BASE.encode()).hexdigest()


def test_yaml_anchors_and_merge_keys_work() -> None:
    text = edited(
        "    setpoint_limits: {y: [-0.12, 0.12], ydot: [0.0, 0.0]}\n    init",
        "    setpoint_limits: &limits {y: [-0.12, 0.12], ydot: [0.0, 0.0]}\n    init",
    )
    text = edited(
        "    setpoint_limits: {y: [-0.12, 0.12], ydot: [0.0, 0.0]}",
        "    setpoint_limits: *limits",
        text,
    )
    plan = parse_plan(text).plan
    assert plan.activities[0].setpoint_limits == plan.activities[1].setpoint_limits


def test_path_constraints_as_rows() -> None:
    text = edited(
        "    next: shift_back\n",
        "    next: shift_back\n    path_constraints:\n"
        "      - {y: 1.0, y_set: -1.0, min: -0.1, max: 0.1}\n      - {ydot: 2.0, max: 0.5}\n",
    )
    activity = parse_plan(text).plan.activities[0]
    C, lo, hi = path_constraint_rows(activity)
    np.testing.assert_array_equal(C, [[1.0, 0.0, -1.0, 0.0], [0.0, 2.0, 0.0, 0.0]])
    np.testing.assert_array_equal(lo, [-0.1, -math.inf])
    np.testing.assert_array_equal(hi, [0.1, 0.5])
    C, lo, hi = path_constraint_rows(parse_plan(BASE).plan.activities[1])
    assert C.shape == (0, 4) and lo.shape == (0,) and hi.shape == (0,)


def test_setpoint_bounds_as_arrays() -> None:
    lower, upper = setpoint_bounds(parse_plan(BASE).plan.activities[0])
    np.testing.assert_array_equal(lower, [-0.12, 0.0])
    np.testing.assert_array_equal(upper, [0.12, 0.0])
    assert lower.dtype == np.float64


# --- regions -------------------------------------------------------------------------


def test_box_vertices_are_counter_clockwise_from_lowest_corner() -> None:
    box = BoxRegion(y=(-0.01, 0.01), ydot=(-0.02, 0.02))
    np.testing.assert_array_equal(
        region_vertices(box), [[-0.01, -0.02], [0.01, -0.02], [0.01, 0.02], [-0.01, 0.02]]
    )


@pytest.mark.parametrize(
    "given_vertices",
    [
        [[0.06, 0.05], [0.09, 0.05], [0.09, -0.05], [0.06, -0.05]],  # clockwise
        [[0.09, 0.05], [0.06, -0.05], [0.06, 0.05], [0.09, -0.05]],  # shuffled
        # repeated and collinear points are dropped
        [[0.06, -0.05], [0.075, -0.05], [0.09, -0.05], [0.09, 0.05], [0.06, 0.05], [0.06, 0.05]],
    ],
    ids=["clockwise", "shuffled", "repeated-and-collinear"],
)
def test_polygon_vertices_come_back_counter_clockwise(given_vertices: list[list[float]]) -> None:
    text = edited("[[0.06, -0.05], [0.09, -0.05], [0.09, 0.05], [0.06, 0.05]]", str(given_vertices))
    goal = parse_plan(text).plan.activities[0].goal
    expected = [[0.06, -0.05], [0.09, -0.05], [0.09, 0.05], [0.06, 0.05]]
    np.testing.assert_array_equal(region_vertices(goal), expected)


def test_region_vertices_returns_a_copy() -> None:
    goal = parse_plan(BASE).plan.activities[0].goal
    vertices = region_vertices(goal)
    vertices[0, 0] = 99.0
    assert region_vertices(goal)[0, 0] == 0.06


def _ccw_and_canonical(vertices: np.ndarray) -> bool:
    k = len(vertices)
    for i in range(k):
        a, b, c = vertices[i], vertices[(i + 1) % k], vertices[(i + 2) % k]
        if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) <= 0:
            return False
    return tuple(vertices[0]) == min(map(tuple, vertices))


@st.composite
def convex_polygons(draw: st.DrawFn) -> list[tuple[float, float]]:
    """Points on an ellipse at well separated angles: the vertices of a convex polygon."""
    k = draw(st.integers(min_value=3, max_value=12))
    gaps = draw(st.lists(st.floats(1.0, 3.0), min_size=k, max_size=k))
    phase = draw(st.floats(0.0, 2 * math.pi))
    ry, rv = draw(st.floats(0.01, 10.0)), draw(st.floats(0.01, 10.0))
    cy, cv = draw(st.floats(-5.0, 5.0)), draw(st.floats(-5.0, 5.0))
    total = sum(gaps)
    angles = np.cumsum([0.0, *gaps[:-1]]) * (2 * math.pi / total) + phase
    return [(cy + ry * math.cos(a), cv + rv * math.sin(a)) for a in angles]


@settings(derandomize=True, max_examples=150, deadline=None)
@given(convex_polygons(), st.randoms(use_true_random=False))
def test_shuffled_convex_polygons_are_accepted_counter_clockwise(
    points: list[tuple[float, float]], rng: random.Random
) -> None:
    shuffled = list(points)
    rng.shuffle(shuffled)
    vertices = region_vertices(PolygonRegion(vertices=shuffled))
    assert len(vertices) == len(points)
    assert sorted(map(tuple, vertices)) == sorted(points)
    assert _ccw_and_canonical(vertices)


@settings(derandomize=True, max_examples=100, deadline=None)
@given(convex_polygons(), st.data())
def test_repeated_and_edge_points_are_dropped(
    points: list[tuple[float, float]], data: st.DataObject
) -> None:
    k = len(points)
    extra = []
    for i in data.draw(st.lists(st.integers(0, k - 1), max_size=4)):
        a, b = np.asarray(points[i]), np.asarray(points[(i + 1) % k])
        extra.append(tuple(a + 0.25 * (b - a)))  # on an edge
        extra.append(points[i])  # repeated
    given_points = data.draw(st.permutations(points + extra))
    vertices = region_vertices(PolygonRegion(vertices=given_points))
    assert sorted(map(tuple, vertices)) == sorted(points)
    assert _ccw_and_canonical(vertices)


@settings(derandomize=True, max_examples=150, deadline=None)
@given(convex_polygons().filter(lambda p: len(p) >= 4), st.data())
def test_a_vertex_pushed_inward_is_rejected(
    points: list[tuple[float, float]], data: st.DataObject
) -> None:
    i = data.draw(st.integers(0, len(points) - 1))
    k = len(points)
    before, after = points[i - 1], points[(i + 1) % k]
    # The others' centroid is strictly inside their hull, the chord middle on its boundary.
    centroid = np.mean([p for j, p in enumerate(points) if j != i], axis=0)
    chord_middle = (np.asarray(before) + np.asarray(after)) / 2
    dented = list(points)
    dented[i] = tuple(0.5 * chord_middle + 0.5 * centroid)  # strictly inside the others
    with pytest.raises(ValidationError, match="polygon is not convex"):
        PolygonRegion(vertices=dented)


# --- errors, each with its exact message and position ---------------------------------


def test_unknown_event_lists_the_events() -> None:
    assert error_of(edited("finish: shifted", "finish: shiftd")) == (
        "sway.yaml:10:5: activities[0].finish: unknown event 'shiftd'; "
        "events are: start, shifted, finish"
    )


def test_unknown_event_in_a_constraint() -> None:
    assert error_of(edited("to: finish,", "to: end,")) == (
        "sway.yaml:23:19: constraints[1].to: unknown event 'end'; "
        "events are: start, shifted, finish"
    )


def test_unknown_system_lists_the_systems() -> None:
    text = edited("    system: cm_y\n    start: shifted", "    system: cm_x\n    start: shifted")
    assert error_of(text) == (
        "sway.yaml:16:5: activities[1].system: unknown system 'cm_x'; systems are: cm_y"
    )


def test_successor_on_another_system_is_rejected() -> None:
    text = edited(
        "  cm_y: {kp: 20.0, kd: 9.0}", "  cm_y: {kp: 20.0, kd: 9.0}\n  cm_x: {kp: 1.0, kd: 1.0}"
    )
    text = edited(
        "    system: cm_y\n    start: shifted", "    system: cm_x\n    start: shifted", text
    )
    assert error_of(text) == (
        "sway.yaml:15:5: activities[0].next: successor 'shift_back' runs on system 'cm_x', "
        "but a successor must run on this activity's system 'cm_y'"
    )


def test_successor_starting_at_another_event_is_rejected() -> None:
    assert error_of(edited("    start: shifted\n", "    start: start\n")) == (
        "sway.yaml:14:5: activities[0].next: successor 'shift_back' starts at event 'start', "
        "but a successor must start at this activity's finish event 'shifted'"
    )


def test_unknown_successor() -> None:
    assert error_of(edited("next: shift_back", "next: shift_bak")) == (
        "sway.yaml:14:5: activities[0].next: unknown activity 'shift_bak'; "
        "activities are: shift_left, shift_back"
    )


def test_successor_cycle_is_named() -> None:
    text = edited("    finish: finish\n", "    finish: start\n")
    text = edited(
        "    goal: {y: [-0.01, 0.01], ydot: [-0.02, 0.02]}\n",
        "    goal: {y: [-0.01, 0.01], ydot: [-0.02, 0.02]}\n    next: shift_left\n",
        text,
    )
    assert error_of(text) == (
        "sway.yaml:14:5: activities[0].next: "
        "successor cycle: shift_left -> shift_back -> shift_left"
    )


def test_own_successor_is_rejected() -> None:
    assert error_of(edited("next: shift_back", "next: shift_left")) == (
        "sway.yaml:14:5: activities[0].next: activity 'shift_left' cannot be its own successor"
    )


def test_second_predecessor_is_rejected() -> None:
    text = BASE + ("  - {from: shifted, to: finish, min: 0.1}\n")
    text = edited(
        "constraints:",
        "  - name: shift_too\n    system: cm_y\n    start: start\n    finish: shifted\n"
        "    setpoint_limits: {y: [-0.1, 0.1], ydot: [0.0, 0.0]}\n"
        "    goal: {y: [0.0, 0.1], ydot: [-0.1, 0.1]}\n    next: shift_back\nconstraints:",
        text,
    )
    assert error_of(text) == (
        "sway.yaml:27:5: activities[2].next: activity 'shift_back' already has predecessor "
        "'shift_left' (activities[0]); an activity has at most one predecessor"
    )


def test_duplicate_names_are_rejected() -> None:
    text = edited("[start, shifted, finish]", "[start, shifted, finish, shifted]")
    text = edited("name: shift_back", "name: shift_left", text)
    text = edited("    next: shift_back\n", "", text)
    assert error_of(text) == (
        "sway.yaml:3:34: events[3]: duplicate event 'shifted' (also events[1])\n"
        "sway.yaml:14:5: activities[1].name: duplicate activity 'shift_left' (also activities[0])"
    )


def test_start_equal_to_finish_is_rejected() -> None:
    text = edited("    start: shifted\n    finish: finish", "    start: finish\n    finish: finish")
    text = edited("    next: shift_back\n", "", text)
    assert error_of(text) == (
        "sway.yaml:17:5: activities[1].finish: finish is the start event 'finish'; "
        "an activity needs two different events"
    )


def test_interval_with_lo_above_hi() -> None:
    text = edited("{y: [-0.12, 0.12], ydot: [0.0, 0.0]}", "{y: [0.12, -0.12], ydot: [0.0, 0.0]}")
    assert error_of(text) == (
        "sway.yaml:11:23: activities[0].setpoint_limits.y: "
        "lower bound 0.12 is greater than upper bound -0.12"
    )


def test_constraint_with_min_above_max() -> None:
    assert error_of(edited("min: 0.5, max: 1.2", "min: 1.5, max: 1.2")) == (
        "sway.yaml:22:5: constraints[0]: min 1.5 is greater than max 1.2"
    )


def test_constraint_default_min_above_max_says_so() -> None:
    assert error_of(edited("min: 0.5, max: 1.2", "max: -1")) == (
        "sway.yaml:22:5: constraints[0]: min (default 0.0) is greater than max -1.0; "
        "give min explicitly"
    )


def test_constraint_without_bounds() -> None:
    assert error_of(edited(", min: 0.5, max: 1.2", "")) == (
        "sway.yaml:22:5: constraints[0]: a constraint needs min or max [s] "
        "(min defaults to 0, max to .inf)"
    )


def test_non_finite_numbers_are_rejected() -> None:
    text = edited("kp: 20.0", "kp: .inf")
    text = edited("[-0.005, 0.005]", "[-.inf, 0.005]", text)
    assert error_of(text) == (
        "sway.yaml:5:10: systems.cm_y.kp: expected a finite number, got .inf\n"
        "sway.yaml:12:16: activities[0].init.y[0]: expected a finite number, got -.inf"
    )


def test_nan_is_rejected_even_where_infinity_is_allowed() -> None:
    assert error_of(edited("max: 3.0", "max: .nan")) == (
        "sway.yaml:23:41: constraints[1].max: expected a number, got .nan"
    )


def test_wrong_infinity_direction_is_rejected() -> None:
    assert error_of(edited("min: 1.5, max: 3.0", "min: .inf")) == (
        "sway.yaml:23:31: constraints[1].min: min cannot be .inf (use -.inf for no bound)"
    )


def test_huge_finite_bound_is_rejected() -> None:
    assert error_of(edited("max: 3.0", "max: 1e9")) == (
        "sway.yaml:23:41: constraints[1].max: max 1000000000.0 [s] is beyond ±1000000 [s] "
        "(MAX_BOUND); use .inf or -.inf for no bound"
    )


def test_non_convex_polygon_is_rejected() -> None:
    text = edited("[0.09, 0.05], [0.06, 0.05]", "[0.075, 0.0], [0.09, 0.05], [0.06, 0.05]")
    assert error_of(text) == (
        "sway.yaml:13:5: activities[0].goal: polygon is not convex: "
        "vertices[2] [0.075, 0.0] lies inside the others"
    )


def test_non_convex_polygon_from_a_file() -> None:
    with pytest.raises(PlanError) as info:
        load_plan(BAD / "non-convex.yaml")
    assert str(info.value) == (
        f"{BAD / 'non-convex.yaml'}:12:5: activities[0].goal: polygon is not convex: "
        "vertices[2] [0.1, 0.0] lies inside the others"
    )


def test_zero_area_polygon_is_rejected() -> None:
    text = edited("[0.09, 0.05], [0.06, 0.05]", "[0.075, -0.05]")
    assert error_of(text) == (
        "sway.yaml:13:5: activities[0].goal: polygon has zero area: "
        "its vertices are repeated or collinear"
    )


def test_zero_area_box_is_rejected() -> None:
    assert error_of(edited("ydot: [-0.02, 0.02]}", "ydot: [0.02, 0.02]}")) == (
        "sway.yaml:20:30: activities[1].goal.ydot: empty interval [0.02, 0.02]: "
        "a region needs lo < hi (use a thin box for a nearly exact state)"
    )


def test_too_few_vertices() -> None:
    text = edited(", [0.09, 0.05], [0.06, 0.05]]", "]")
    assert error_of(text) == (
        "sway.yaml:13:12: activities[0].goal.vertices: expected at least 3 vertices, got 2"
    )


def test_region_of_neither_form() -> None:
    text = edited("goal: {y: [-0.01, 0.01], ydot: [-0.02, 0.02]}", "goal: [0.0, 1.0]")
    assert error_of(text) == (
        "sway.yaml:20:5: activities[1].goal: expected a region: a box {y: [lo, hi], "
        "ydot: [lo, hi]} or a polygon {vertices: [[y, ydot], ...]}"
    )


def test_region_of_both_forms() -> None:
    text = edited(
        "goal: {y: [-0.01, 0.01], ydot", "goal: {vertices: [[0, 0], [1, 0], [0, 1]], ydot"
    )
    assert error_of(text) == (
        "sway.yaml:20:5: activities[1].goal: a region is either a box {y, ydot} or a "
        "polygon {vertices}, not both"
    )


def test_extra_field_is_named_with_a_suggestion() -> None:
    assert error_of(edited("    next: shift_back", "    nxt: shift_back")) == (
        "sway.yaml:14:5: activities[0].nxt: unknown field 'nxt' (did you mean 'next'?); "
        "allowed fields are: name, description, system, start, finish, setpoint_limits, "
        "init, goal, next, path_constraints, foothold"
    )


def test_extra_field_inside_a_region() -> None:
    text = edited("[0.06, 0.05]]}", "[0.06, 0.05]], ydot: [0, 1]}")
    assert error_of(text) == (
        "sway.yaml:13:5: activities[0].goal: a region is either a box {y, ydot} or a "
        "polygon {vertices}, not both"
    )
    text = edited("ydot: [-0.01, 0.01]}", "ydot: [-0.01, 0.01], yy: 1}")
    assert error_of(text) == (
        "sway.yaml:12:53: activities[0].init.yy: unknown field 'yy' (did you mean 'y'?); "
        "allowed fields are: y, ydot"
    )


def test_missing_field() -> None:
    text = edited("    goal: {y: [-0.01, 0.01], ydot: [-0.02, 0.02]}\n", "")
    assert error_of(text) == "sway.yaml:15:5: activities[1].goal: missing required field 'goal'"


def test_wrong_types_are_explained() -> None:
    text = edited("kp: 20.0", "kp: fast")
    text = edited("shifted, finish]", "shifted, finish, 3]", text)
    text = edited("kd: 9.0", "kd: yes", text)
    assert error_of(text) == (
        "sway.yaml:3:34: events[3]: expected a name or text, got 3\n"
        "sway.yaml:5:10: systems.cm_y.kp: expected a number, got text 'fast'\n"
        "sway.yaml:5:20: systems.cm_y.kd: expected a number, got true"
    )


def test_invalid_name() -> None:
    assert error_of(edited("name: sway", "name: my sway")) == (
        "sway.yaml:1:1: name: invalid name 'my sway': use letters, digits, '_', '-' or '.', "
        "starting with a letter or '_', at most 64 characters"
    )


def test_path_constraint_errors() -> None:
    text = edited(
        "    next: shift_back\n",
        "    next: shift_back\n    path_constraints:\n      - {y: 1.0}\n"
        "      - {min: 0, max: 1}\n      - {y: 1, min: 1, max: 0}\n",
    )
    assert error_of(text) == (
        "sway.yaml:16:9: activities[0].path_constraints[0]: "
        "a path constraint needs a finite min or max\n"
        "sway.yaml:17:9: activities[0].path_constraints[1]: "
        "a path constraint needs a non-zero coefficient (y, ydot, y_set or yd_set)\n"
        "sway.yaml:18:9: activities[0].path_constraints[2]: min 1.0 is greater than max 0.0"
    )


def test_control_period_too_small() -> None:
    assert error_of(edited("control_period: 0.01", "control_period: 1e-9")) == (
        "sway.yaml:2:1: control_period: control period 1e-09 [s] is too small: "
        "the minimum is 0.0001 [s] (MIN_CONTROL_PERIOD)"
    )


def test_control_period_too_large() -> None:
    assert error_of(edited("control_period: 0.01", "control_period: 5")) == (
        "sway.yaml:2:1: control_period: control period 5.0 [s] is too large: "
        "the maximum is 1.0 [s] (MAX_CONTROL_PERIOD)"
    )


def test_too_many_events() -> None:
    names = ", ".join(f"e{i}" for i in range(MAX_EVENTS + 1))
    assert error_of(f"name: big\nevents: [{names}]\n") == (
        "sway.yaml:2:1: events: 10001 event(s) exceed the limit of 10000 (MAX_EVENTS)"
    )


def test_empty_event_list() -> None:
    assert error_of("name: t\nevents: []\n") == (
        "sway.yaml:2:1: events: expected at least 1 event(s), got 0"
    )


def test_every_problem_is_reported_in_file_order() -> None:
    with pytest.raises(PlanError) as info:
        load_plan(BAD / "typos.yaml")
    source = BAD / "typos.yaml"
    assert str(info.value) == (
        f"{source}:3:1: control_period: control period 1e-09 [s] is too small: "
        "the minimum is 0.0001 [s] (MIN_CONTROL_PERIOD)\n"
        f"{source}:6:19: constraints[0].to: unknown event 'doen'; events are: start, done\n"
        f"{source}:7:29: constraints[1].mx: unknown field 'mx' (did you mean 'max'?); "
        "allowed fields are: from, to, min, max, contingent, observation"
    )
    assert [issue.line for issue in info.value.issues] == [3, 6, 7]
    assert info.value.source == str(source)


def test_duplicate_key_is_rejected() -> None:
    text = edited(
        "    next: shift_back", "    next: shift_back\n    goal: {y: [0, 1], ydot: [0, 1]}"
    )
    assert error_of(text) == (
        "sway.yaml:15:5: activities[0].goal: duplicate key 'goal' (first given at line 13)"
    )


def test_yaml_syntax_error_has_its_line() -> None:
    with pytest.raises(PlanError) as info:
        load_plan(BAD / "syntax-error.yaml")
    assert str(info.value) == (
        f"{BAD / 'syntax-error.yaml'}:3:12: invalid YAML: expected ',' or ']', but got ':' "
        "(while parsing a flow sequence at line 2)"
    )


def test_tab_indentation_is_a_syntax_error() -> None:
    assert error_of(edited("    next: shift_back", "\tnext: shift_back")) == (
        "sway.yaml:14:1: invalid YAML: found character '\\t' that cannot start any token "
        "(while scanning for the next token)"
    )


def test_top_level_not_a_mapping() -> None:
    with pytest.raises(PlanError) as info:
        load_plan(BAD / "not-a-mapping.yaml")
    assert str(info.value) == (
        f"{BAD / 'not-a-mapping.yaml'}:1:1: a plan must be a YAML mapping "
        "(name: ..., events: [...], ...); found a list"
    )


def test_empty_file() -> None:
    assert error_of("# nothing\n") == (
        "sway.yaml:1:1: a plan must be a YAML mapping (name: ..., events: [...], ...); "
        "found an empty document"
    )


def test_missing_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope.yaml"
    with pytest.raises(PlanError) as info:
        load_plan(missing)
    assert str(info.value) == f"{missing}: cannot read the plan file: No such file or directory"


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "latin1.yaml"
    path.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(PlanError) as info:
        load_plan(path)
    assert str(info.value) == f"{path}: the plan file is not UTF-8 text (byte 9)"


def test_python_tags_are_not_executed() -> None:
    assert error_of(edited("kp: 20.0", "kp: !!python/object/apply:os.system [echo]")) == (
        "sway.yaml:5:14: invalid YAML: could not determine a constructor for the tag "
        "'tag:yaml.org,2002:python/object/apply:os.system'"
    )


def test_alias_bomb_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    from chekhov_compile.plan import yaml_source

    # Reaching the real limit takes seconds (5 million nodes): test a lowered one.
    assert yaml_source.MAX_NODES == 5_000_000
    lines = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for level in "bc":
        previous = chr(ord(level) - 1)
        lines.append(f"{level}: &{level} [" + ", ".join([f"*{previous}"] * 10) + "]")
    bomb = "\n".join(lines) + "\n"  # 1 + 3 keys + 11 + 111 + 1111 = 1237 nodes expanded
    monkeypatch.setattr(yaml_source, "MAX_NODES", 1_000)
    assert error_of(bomb) == (
        "sway.yaml: the document expands to more than 1000 YAML nodes (MAX_NODES); "
        "check the aliases"
    )
    monkeypatch.setattr(yaml_source, "MAX_NODES", 1_237)
    assert "YAML nodes" not in error_of(bomb)  # at the limit it loads: the plan is wrong
    monkeypatch.setattr(yaml_source, "MAX_NODES", 1_236)
    assert "more than 1236 YAML nodes" in error_of(bomb)


def test_libyaml_and_python_parsers_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    from chekhov_compile.plan import yaml_source

    fast = [load_plan(path) for path in PLANS]
    monkeypatch.setattr(yaml_source, "_FastLoader", yaml_source._Loader)
    slow = [load_plan(path) for path in PLANS]
    for a, b in zip(fast, slow, strict=True):
        assert a.plan == b.plan
        assert a._yaml.positions == b._yaml.positions


def test_python_construction_checks_references_too() -> None:
    with pytest.raises(ValidationError, match=r"constraints\[0\]\.to: unknown event 'c'"):
        Plan(name="x", events=["a", "b"], constraints=[{"from": "a", "to": "c", "max": 1.0}])


def test_constraint_fields_by_name_or_alias() -> None:
    by_alias = Plan(name="x", events=["a", "b"], constraints=[{"from": "a", "to": "b", "max": 1}])
    by_name = Plan(
        name="x", events=["a", "b"], constraints=[{"from_event": "a", "to_event": "b", "max": 1}]
    )
    assert by_alias == by_name
    assert by_alias.constraints[0].to_event == "b"
    with pytest.raises(ValidationError, match="to is the from event 'a'"):
        Plan(name="x", events=["a", "b"], constraints=[{"from": "a", "to": "a", "max": 1}])


def test_models_are_frozen() -> None:
    plan = parse_plan(BASE).plan
    with pytest.raises(ValidationError):
        plan.control_period = 0.02  # type: ignore[misc]
