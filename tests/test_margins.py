"""Margins you can see: section shapes, the nominal run's margins in both tube kinds."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from chekhov_compile import margins as margins_module
from chekhov_compile.cli import app
from chekhov_compile.flowtubes import polygon
from chekhov_compile.flowtubes.cross_sections import compute_cross_sections
from chekhov_compile.flowtubes.stepwise import DEFAULT_TOLERANCE
from chekhov_compile.margins import format_margins, measure_margins, section_shape
from chekhov_compile.tube_kinds import kind_sections, other_kind
from tests.conftest import CompiledPlans

runner = CliRunner()


def _margin(poly: np.ndarray, x: np.ndarray) -> float:
    """The distance of ``x`` inside a convex CCW polygon (< 0 outside), from its edges."""
    normals, offsets = polygon.halfplanes(poly)
    return float(np.min(offsets - normals @ x))


def test_section_shape_matches_the_polygon_functions(compiled_plans: CompiledPlans) -> None:
    qcp = compiled_plans.load("sway")
    for a in qcp.activities.values():
        areas, widths = [], []
        for t in range(a.n_tubes):
            for k in range(1, a.n_steps + 1):
                p = a.section(t, k)
                if len(p) >= 3:
                    areas.append(polygon.area(p))
                    widths.append(polygon.width(p))
        shape = section_shape(a)
        assert shape.sections == len(areas)
        assert shape.mean_area == pytest.approx(np.mean(areas), rel=1e-9)
        assert shape.min_area == pytest.approx(np.min(areas), rel=1e-9)
        assert shape.thinnest == pytest.approx(np.min(widths), rel=1e-9)


def test_own_kind_recomputed_is_what_the_compiler_stored(compiled_plans: CompiledPlans) -> None:
    qcp = compiled_plans.load("sway")
    for name, a in qcp.activities.items():
        sections = kind_sections(qcp, name, qcp.tube_kind)
        assert sorted(sections) == list(range(a.n_tubes))
        for t, cs in sections.items():
            for k in range(0, a.n_steps + 1, 7):
                np.testing.assert_allclose(cs.polygon(k), a.section(t, k), atol=1e-12)


def test_other_kind_is_the_one_not_compiled() -> None:
    assert other_kind("stepwise") == "constant"
    assert other_kind("constant") == "stepwise"
    with pytest.raises(
        ValueError, match="unknown tube kind 'lp'; the kinds are stepwise, constant"
    ):
        other_kind("lp")


@pytest.mark.parametrize(
    "plans", ["compiled_plans", pytest.param("constant_plans", marks=pytest.mark.slow)]
)
def test_nominal_margins_are_the_sections_in_force(
    plans: str, request: pytest.FixtureRequest
) -> None:
    qcp = request.getfixturevalue(plans).load("walk-2-steps")
    report = measure_margins(qcp)
    run = report.run
    assert run.status == "succeeded"
    assert report.kind == qcp.tube_kind and report.other == other_kind(qcp.tube_kind)
    column = {s: i for i, s in enumerate(run.systems)}
    rng = np.random.default_rng(0)
    for entry in report.activities:
        a = qcp.activities[entry.name]
        i = column[a.system]
        rows = np.flatnonzero(
            (run.active[:, i] == run.activities.index(entry.name)) & np.isfinite(run.margin[:, i])
        )
        assert len(rows) > 0, entry.name
        # The recorded (tube, step) is the section the dispatcher measured the margin in.
        for row in rng.choice(rows, size=min(5, len(rows)), replace=False):
            t, k = int(run.tube[row, i]), int(run.step[row, i])
            x = np.array([run.y[row, i], run.yd[row, i]])
            assert _margin(a.section(t, k), x) == pytest.approx(run.margin[row, i], abs=1e-9)
        assert entry.margin[report.kind] == pytest.approx(float(np.min(run.margin[rows, i])))
        # The other kind: the constant section by the closed form, or the stepwise
        # recursion, around the same tube goal, at the same tube and step.
        theirs = []
        for row in rows:
            t, k = int(run.tube[row, i]), int(run.step[row, i])
            x = np.array([run.y[row, i], run.yd[row, i]])
            if report.other == "constant":
                cs = compute_cross_sections(
                    a.kp, a.kd, a.tube_goals[t], a.v_limits, [k * a.control_period]
                )
                poly = cs.polygon(0)
            else:
                poly = kind_sections(qcp, entry.name, "stepwise", [t])[t].polygon(k)
            theirs.append(_margin(poly, x))
        assert entry.margin[report.other] == pytest.approx(min(theirs), abs=1e-9)
        time, left = entry.at[report.kind]
        assert time in run.time and 0.0 <= left <= a.n_steps * a.control_period + 1e-9


def test_stepwise_margins_are_at_least_the_constant_ones_where_both_hold(
    compiled_plans: CompiledPlans,
) -> None:
    # The exact S_k ⊇ CS(kΔ) around the same goal: a state's margin can only grow. The
    # stored S_k are simplified inward (stepwise.simplify_inward): a removed vertex lies
    # within 2·tol·A/c ≤ 2·tol·D of its chord (section area A, chord c, diameter D), so
    # the stored margin may fall short of the constant one by that much, no more.
    qcp = compiled_plans.load("walk-2-steps")
    report = measure_margins(qcp)
    for entry in report.activities:
        vertices, _ = qcp.activities[entry.name].packed_sections()
        diameter = float(np.linalg.norm(np.ptp(vertices, axis=0)))  # bounds every section's
        cut = 2.0 * DEFAULT_TOLERANCE * diameter
        assert entry.margin["stepwise"] >= entry.margin["constant"] - cut - 1e-9, entry.name


@pytest.mark.slow
def test_inspect_prints_the_kind_and_the_margins(compiled_plans: CompiledPlans) -> None:
    result = runner.invoke(app, ["inspect", str(compiled_plans.artifact("walk-2-steps"))])
    assert result.exit_code == 0, result.output
    out = result.output
    assert "tube kind: stepwise (the artifact's sections); constant: computed here" in out
    assert (
        "nominal run: the dispatcher on the ideal plant from the init regions' centres, "
        "succeeded at" in out
    )
    row = re.search(r"^  swing_1_x +(\S+) +(\S+) +(\S+) +(\S+)  (\S+) \(", out, re.MULTILINE)
    assert row is not None, out
    report = measure_margins(compiled_plans.load("walk-2-steps"))
    entry = next(a for a in report.activities if a.name == "swing_1_x")
    assert float(row.group(3)) == pytest.approx(entry.shape.thinnest * 1e3, rel=5e-3)
    assert float(row.group(5)) == pytest.approx(entry.margin["stepwise"] * 1e3, rel=5e-3)
    assert re.search(r"^smallest nominal margin: stepwise \S+ mm \(\w+\), constant", out, re.M)


def test_inspect_of_a_constant_artifact_says_so(constant_plans: CompiledPlans) -> None:
    result = runner.invoke(app, ["inspect", str(constant_plans.artifact("one-activity"))])
    assert result.exit_code == 0, result.output
    assert "tube kind: constant (the artifact's sections); stepwise: computed here" in result.output


def test_long_plans_list_the_smallest_margins(
    compiled_plans: CompiledPlans, monkeypatch: pytest.MonkeyPatch
) -> None:
    report = measure_margins(compiled_plans.load("walk-2-steps"))
    monkeypatch.setattr(margins_module, "MAX_ROWS", 3)
    text = format_margins(report)
    listed = [a for a in report.activities if f"\n  {a.name} " in text]
    assert len(listed) == 3
    assert (
        f"  ... {len(report.activities) - 3} more, with larger margins (--all lists them)" in text
    )
    cut = max(a.margin["stepwise"] for a in listed)
    assert all(a.margin["stepwise"] >= cut for a in report.activities if a not in listed)
    full = format_margins(report, all_rows=True)
    assert all(f"\n  {a.name} " in full for a in report.activities)
    assert "more, with larger margins" not in full
    assert not math.isnan(report.smallest("stepwise")[0])
