"""The gait generator's final step alongside (``qsp-compile gait --final-step together``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import ConvexHull
from typer.testing import CliRunner

from chekhov_compile.cli import app
from chekhov_compile.compiler import compile_document
from chekhov_compile.gait import FootholdRegions, GaitParameters, generate_gait
from chekhov_compile.plan import parse_plan

runner = CliRunner()
AWAY = FootholdRegions(0.08, 0.05, away=True)


def _activity(plan_text: str, name: str) -> dict:  # type: ignore[type-arg]
    plan = parse_plan(plan_text).plan
    return next(a for a in plan.activities if a.name == name).model_dump()


def _soles_hull(p: GaitParameters, feet: list[tuple[float, float]]) -> ConvexHull:
    """Return the convex hull of the soles' rectangles centred at ``feet`` (x, y) [m]."""
    hx, hy = p.foot_length / 2, p.foot_width / 2
    corners = [(x + sx * hx, y + sy * hy) for x, y in feet for sx in (-1, 1) for sy in (-1, 1)]
    return ConvexHull(np.array(corners))


def _inside(hull: ConvexHull, point: tuple[float, float]) -> bool:
    return bool(np.all(hull.equations @ np.array([*point, 1.0]) <= 1e-9))


def _final_box_corners(text: str, steps: int) -> list[tuple[float, float]]:
    """Return the corners of the final double support's ZMP spans (x span × y span)."""
    x = _activity(text, f"double_{steps}_cm_x")["setpoint_limits"]["y"]
    y = _activity(text, f"double_{steps}_cm_y")["setpoint_limits"]["y"]
    return [(a, b) for a in x for b in y]


@pytest.mark.parametrize("regions", [None, AWAY], ids=["fixed", "away"])
def test_last_landing_is_alongside_and_the_stop_spans_are_inside_the_soles(
    regions: FootholdRegions | None,
) -> None:
    p = GaitParameters(steps=10)
    text = generate_gait(p, "w", regions=regions, final_step="together")
    last = _activity(text, "swing_10_x")["goal"]["y"]  # the left foot lands here
    stance = _activity(text, "swing_9_x")["goal"]["y"]  # the right foot landed here
    assert sum(last) / 2 == pytest.approx(sum(stance) / 2) == pytest.approx(1.8)
    hull = _soles_hull(p, [(1.8, -p.step_width / 2), (1.8, p.step_width / 2)])
    assert all(_inside(hull, c) for c in _final_box_corners(text, 10))
    rest = _activity(text, "double_10_cm_x")["goal"]["y"]
    assert sum(rest) / 2 == pytest.approx(1.8)  # at rest between the feet, side by side
    if regions is not None:
        footholds = parse_plan(text).plan.footholds
        assert footholds[-1].region.x == (0.0, 0.0) and footholds[-1].region.y == (0.0, 0.0)
        assert footholds[-2].region.x == (0.0, 0.08)  # the others keep their regions


def test_the_default_stop_asks_for_a_corner_outside_the_soles() -> None:
    """Why the option exists: feet a step apart, the spans' box leaves the soles' hull."""
    p = GaitParameters(steps=10)
    text = generate_gait(p, "w")
    assert text == generate_gait(p, "w", final_step="ahead")
    hull = _soles_hull(p, [(1.8, -p.step_width / 2), (2.0, p.step_width / 2)])
    assert not all(_inside(hull, c) for c in _final_box_corners(text, 10))


@pytest.mark.parametrize("regions", [None, AWAY], ids=["fixed", "away"])
def test_the_plan_with_the_last_step_alongside_compiles(regions: FootholdRegions | None) -> None:
    text = generate_gait(GaitParameters(steps=3), "w", regions=regions, final_step="together")
    compiled = compile_document(parse_plan(text))
    per_step = 8 if regions is not None else 7  # 4 CM, 3 swing (4 with a lateral swing)
    assert len(compiled.activities) == per_step * 3 + 2


def test_unknown_final_step_is_refused() -> None:
    with pytest.raises(ValueError, match="final step 'sideways'"):
        generate_gait(GaitParameters(steps=2), "w", final_step="sideways")


def test_cli_final_step(tmp_path: Path) -> None:
    out = tmp_path / "w.yaml"
    args = ["gait", "--steps", "2", "--final-step", "together", "-o", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    text = out.read_text(encoding="utf-8")
    assert "qsp-compile gait --final-step together --steps 2 --name w" in text.splitlines()[1]
    assert text == generate_gait(GaitParameters(steps=2), "w", final_step="together")
    bad = runner.invoke(app, ["gait", "--final-step", "sideways", "-o", str(out)])
    assert bad.exit_code == 2
    kick = runner.invoke(app, ["gait", "--kick", "--final-step", "together", "-o", str(out)])
    assert kick.exit_code == 2 and "--final-step together with --kick" in kick.output
