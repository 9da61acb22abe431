"""Foothold regions in the compiler: plan, gait, widened goals, Theorem 1 per landing, check."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.check import check_artifact
from chekhov_compile.cli import EXIT_USAGE, app
from chekhov_compile.compiler import CompiledPlan, compile_document
from chekhov_compile.exceptions import PlanError
from chekhov_compile.flowtubes import polygon
from chekhov_compile.foothold_check import check_footholds
from chekhov_compile.footholds import plan_frames
from chekhov_compile.gait import FootholdRegions, GaitParameters, gait_command, generate_gait
from chekhov_compile.plan import parse_plan
from chekhov_run import load
from chekhov_run.core.geometry import halfplanes
from chekhov_run.exceptions import ArtifactError
from chekhov_run.io import layout

ROOT = Path(__file__).resolve().parent.parent
PLANS = ROOT / "plans"
REGIONS = FootholdRegions(0.08, 0.05)
runner = CliRunner()


def compile_text(text: str, source: str = "plan.yaml") -> CompiledPlan:
    return compile_document(parse_plan(text, source))


@pytest.fixture(scope="module")
def two_steps() -> str:
    """A two-step walk with the committed plan's regions."""
    return generate_gait(GaitParameters(steps=2), "walk-2-steps-regions", regions=REGIONS)


@pytest.fixture(scope="module")
def compiled(two_steps: str) -> CompiledPlan:
    return compile_text(two_steps)


@pytest.fixture(scope="module")
def artifact(compiled: CompiledPlan, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_artifact(tmp_path_factory.mktemp("regions") / "walk.qcp.h5", compiled)


def strip_footholds(text: str) -> str:
    """The same plan without its footholds, frames and axes (its numbers unchanged)."""
    lines = text.splitlines()
    out, skipping = [], False
    for line in lines:
        if line == "footholds:":
            skipping = True
            continue
        if skipping and line.startswith("  "):
            continue
        skipping = False
        if line.strip().startswith("foothold:"):
            continue
        out.append(line.replace(", axis: x", "").replace(", axis: y", ""))
    return "\n".join(out) + "\n"


# --- the gait and the committed plan -------------------------------------------------


def test_committed_regions_plan_is_the_generators_output() -> None:
    name = "walk-10-steps-regions"
    committed = (PLANS / f"{name}.yaml").read_text(encoding="utf-8")
    params = GaitParameters(steps=10)
    command = gait_command(params, name, regions=REGIONS)
    assert committed == generate_gait(params, name, regions=REGIONS), (
        f"plans/{name}.yaml is not what the gait generator writes; regenerate it with: {command}"
    )
    assert "--foothold-region 0.08,0.05" in committed.splitlines()[1]


def test_gait_writes_frames_axes_and_lateral_swings(two_steps: str) -> None:
    plan = parse_plan(two_steps).plan
    assert [f.name for f in plan.footholds] == ["foothold_1", "foothold_2"]
    assert plan.footholds[0].swing == ["swing_1_x", "swing_1_y"]
    assert plan.systems["cm_y"].axis == "y" and plan.systems["left_foot_x"].axis == "x"
    assert plan.systems["right_foot_y"].axis == "y" and plan.systems["left_foot_z"].axis is None
    frames = {a.name: a.foothold for a in plan.activities}
    assert frames["single_1_cm_y"] is None and frames["swing_1_x"] is None
    assert frames["double_1_cm_x"] == "foothold_1" and frames["single_2_cm_x"] == "foothold_1"
    assert frames["swing_2_y"] == "foothold_1" and frames["double_2_cm_y"] == "foothold_2"
    assert frames["lift_1"] is None
    # The swing of step 2 starts where landing 1 may have left the foot: widened by R_1.
    swing = plan.activity("swing_2_x")
    assert swing.init is not None and swing.init.y == (-0.09, 0.09)  # type: ignore[union-attr]
    # The double support after landing 1 (right foot, so the back foot is the left one,
    # the high side in y) keeps a ZMP span that holds for every landing.
    fixed = parse_plan(generate_gait(GaitParameters(steps=2), "w")).plan
    assert fixed.activity("double_1_cm_y").setpoint_limits.y == (-0.125, 0.125)
    assert plan.activity("double_1_cm_y").setpoint_limits.y == (-0.125, 0.075)
    assert plan.activity("double_1_cm_x").setpoint_limits.y == (
        pytest.approx(-0.085 + 0.08),
        0.285,
    )


def test_gait_without_regions_is_unchanged() -> None:
    params = GaitParameters(steps=10)
    committed = (PLANS / "walk-10-steps.yaml").read_text(encoding="utf-8")
    assert generate_gait(params, "walk-10-steps", regions=None) == committed
    assert "footholds" not in committed and "axis" not in committed


def test_regions_are_clipped_by_reach_and_self_collision() -> None:
    text = generate_gait(
        GaitParameters(steps=2), "w", regions=FootholdRegions(0.5, 0.12, max_step=0.5)
    )
    plan = parse_plan(text).plan
    first, second = plan.footholds
    assert first.region.x == (-0.2, 0.3)  # never behind the stance foot; 0.2 + 0.3 reach
    # Soles' inner edges at least 2 cm apart: 0.2 - 0.08 - 0.02 = 0.1 inwards at most.
    assert first.region.y == (-0.12, 0.1)  # right foot: inwards is +y
    assert second.region.y == (-0.1, 0.12)
    assert "leg reach" in text and "self-collision" in text


def test_regions_away_from_the_back_foot_keep_the_fixed_double_supports() -> None:
    away = FootholdRegions(0.08, 0.05, away=True)
    plan = parse_plan(generate_gait(GaitParameters(steps=2), "w", regions=away)).plan
    fixed = parse_plan(generate_gait(GaitParameters(steps=2), "w")).plan
    first, second = plan.footholds
    assert first.region.x == (0.0, 0.08) and second.region.x == (0.0, 0.08)
    assert first.region.y == (-0.05, 0.0)  # the right foot lands outwards: −y
    assert second.region.y == (0.0, 0.05)
    for name in ("double_1_cm_y", "double_1_cm_x", "double_2_cm_y", "double_2_cm_x"):
        assert plan.activity(name).setpoint_limits == fixed.activity(name).setpoint_limits


def test_committed_away_regions_plan_is_the_generators_output(tmp_path: Path) -> None:
    out = tmp_path / "walk-10-steps-regions-away.yaml"
    args = ["gait", "--steps", "10", "--foothold-region", "0.08,0.05"]
    result = runner.invoke(app, [*args, "--foothold-sides", "away", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_text(encoding="utf-8") == (PLANS / out.name).read_text(encoding="utf-8")
    alone = runner.invoke(app, ["gait", "--foothold-sides", "away", "-o", str(out)])
    assert alone.exit_code == EXIT_USAGE and "needs --foothold-region" in alone.output


@pytest.mark.parametrize(
    ("value", "message"),
    [("0.08", "DX,DY"), ("a,b", "DX,DY"), ("-0.1,0.05", "≥ 0"), ("0,0", "fixed footholds")],
)
def test_bad_foothold_region_option(value: str, message: str, tmp_path: Path) -> None:
    args = ["gait", "--foothold-region", value, "-o", str(tmp_path / "w.yaml")]
    result = runner.invoke(app, args)
    assert result.exit_code == EXIT_USAGE
    assert message in result.output
    assert "Traceback" not in result.output


def test_gait_cli_writes_the_regions_plan(tmp_path: Path) -> None:
    out = tmp_path / "walk-10-steps-regions.yaml"
    args = ["gait", "--steps", "10", "--foothold-region", "0.08,0.05", "-o", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert out.read_text(encoding="utf-8") == (PLANS / out.name).read_text(encoding="utf-8")


def test_gait_with_a_robot_clips_by_its_reach(menagerie_t1: Path, tmp_path: Path) -> None:
    """The Booster T1: 13 cm steps, its straight legs reach 18.2 cm ahead: x ≤ 5.2 cm."""
    out = tmp_path / "t1-regions.yaml"
    args = ["gait", "--robot", "booster_t1", "--steps", "2", "--foothold-region", "0.08,0.05"]
    result = runner.invoke(app, [*args, "-o", str(out)])
    assert result.exit_code == 0, result.output
    text = out.read_text(encoding="utf-8")
    assert (
        "qsp-compile gait --robot booster_t1 --foothold-region 0.08,0.05 --steps 2"
        in (text.splitlines()[1])
    )
    plan = parse_plan(text).plan
    assert [f.region.x for f in plan.footholds] == [(-0.08, 0.052)] * 2
    assert "x ≤ 0.052 (leg reach)" in text


# --- the compiler ----------------------------------------------------------------------


def test_regions_plan_compiles_with_both_tubes(compiled: CompiledPlan) -> None:
    frames = compiled.frames
    assert frames is not None
    assert len(compiled.footholds) == 2
    widened = {r.name for r in compiled.activities if frames.region_of[r.name] >= 0}
    assert widened == {
        f"{kind}_{k}_{axis}"
        for k in (1, 2)
        for kind, axes in (("single", ("cm_x", "cm_y")), ("swing", ("x", "y")))
        for axis in axes
    }
    for r in compiled.activities:
        has_nominal = r.tubes.nominal is not None
        assert has_nominal == (r.name in widened), r.name
    assert "2 foothold regions (Theorem 1 for every landing)" in compiled.summary()
    first = compiled.footholds[0]
    assert first.nominal.tolist() == [0.2, -0.1]  # the right foot's first footprint
    assert first.note == "" and np.array_equal(first.region, first.region_asked)


def test_the_widened_goal_is_the_minkowski_sum(compiled: CompiledPlan) -> None:
    """Every region goal is exactly {g + (d, 0) : g ∈ G, d ∈ [lo, hi]}."""
    frames = compiled.frames
    assert frames is not None
    rng = np.random.default_rng(1)
    checked = 0
    for r in compiled.activities:
        j = frames.region_of[r.name]
        if j < 0:
            continue
        region = compiled.footholds[j].region[frames.axis[r.name]]
        lo, hi = float(region[0]), float(region[1])
        assert r.tubes.nominal is not None
        for wide, narrow in zip(r.tubes.tubes, r.tubes.nominal.tubes, strict=True):
            g, w = narrow.goal, wide.goal
            scale = 1e-9 * (1 + np.abs(w).max())
            # Its corners are corners of G moved by lo or by hi, ...
            ends = np.concatenate([g + [lo, 0.0], g + [hi, 0.0]])
            assert all(np.min(np.abs(ends - v).sum(axis=1)) < scale for v in w)
            # ... and every g + (d, 0), d in [lo, hi], lies in it.
            weights = rng.dirichlet(np.ones(len(g)), size=50)
            points = weights @ g + np.c_[rng.uniform(lo, hi, 50), np.zeros(50)]
            assert polygon.contains(w, points, tol=scale).all()
            # Nothing beyond: a point past its edge along y is outside every translate.
            assert polygon.area(w) == pytest.approx(
                polygon.area(g) + (hi - lo) * (g[:, 1].max() - g[:, 1].min()), rel=1e-9
            )
            checked += 1
    assert checked > 40  # 21 fan-out tubes per single support and axis


def landings(goal: np.ndarray, state: np.ndarray, lo: float, hi: float, tol: float) -> tuple:
    """The landings d in [lo, hi] with state − (d, 0) in the convex goal: an interval.

    Each edge ``n · p ≤ h`` of the goal gives ``n_y d ≥ n · state − h − tol`` (n_y the
    normal's position component), so the interval is exact.
    """
    normals, offsets = halfplanes(goal)
    slack = normals @ state - offsets - tol
    first, last = lo, hi
    for (n_y, _), excess in zip(normals, slack, strict=True):
        if n_y > 0:
            first = max(first, excess / n_y)
        elif n_y < 0:
            last = min(last, excess / n_y)
        elif excess > 0:
            return (1.0, 0.0)
    return (first, last)


def test_a_landing_at_a_region_corner_starts_the_successor_in_its_section(
    compiled: CompiledPlan,
) -> None:
    """States the single support ends in, moved back by a corner landing, start the successor.

    Sampled: random states of each region goal are each matched with the landings d of
    the region that bring them into the nominal goal (an interval, computed exactly); the
    successor, translated by either end of it, must then hold the state in its section for
    the duration the tube serves. At the corners themselves: every vertex of the nominal
    goal moved by the corner is in the region goal and, moved back, in the successor's
    section.
    """
    frames = compiled.frames
    assert frames is not None
    by_name = {r.name: r for r in compiled.activities}
    rng = np.random.default_rng(7)
    matched = 0
    for r in compiled.activities:
        j = frames.region_of[r.name]
        if j < 0 or r.activity.next is None:
            continue
        region = compiled.footholds[j].region[frames.axis[r.name]]
        lo, hi = float(region[0]), float(region[1])
        successor = by_name[r.activity.next].tubes.tubes
        assert r.tubes.nominal is not None
        for wide, narrow in zip(r.tubes.tubes, r.tubes.nominal.tubes, strict=True):
            s, step = narrow.successors[len(narrow.successors) // 2]
            section = successor[s].sections.polygon(step)
            tol = 1e-9 * (1 + np.abs(section).max())
            for corner in (lo, hi):
                moved = narrow.goal + [corner, 0.0]
                assert polygon.contains(wide.goal, moved, tol=tol).all()
                back = moved - [corner, 0.0]
                assert polygon.contains(section, back, tol=tol).all()
            states = rng.dirichlet(np.ones(len(wide.goal)), size=20) @ wide.goal
            for state in states:
                first, last = landings(narrow.goal, state, lo, hi, 0.0)
                assert first <= last, f"{r.name}: {state} is in no translate of its goal"
                for d in (first, last):
                    assert polygon.contains(section, state - [d, 0.0], tol=tol).all()
                matched += 1
    assert matched > 0


def test_plans_without_footholds_compile_to_the_same_tubes(
    two_steps: str, compiled: CompiledPlan
) -> None:
    """The same plan without footholds compiles to the nominal tubes, and the rest alike."""
    fixed = compile_text(strip_footholds(two_steps))
    assert fixed.footholds == () and fixed.frames is not None
    assert set(fixed.frames.region_of.values()) == {-1}
    assert set(fixed.frames.axis.values()) == {-1}
    by_name = {r.name: r for r in compiled.activities}
    for plain in fixed.activities:
        regions = by_name[plain.name]
        assert regions.kept == plain.kept, plain.name
        own = regions.tubes.nominal if regions.tubes.nominal is not None else regions.tubes
        mine, theirs = own.tubes, plain.tubes.tubes
        assert len(mine) == len(theirs), plain.name
        for a, b in zip(mine, theirs, strict=True):
            assert np.array_equal(a.goal, b.goal), plain.name
            assert a.successors == b.successors
            assert np.array_equal(a.sections.vertices, b.sections.vertices), plain.name


def test_the_artifact_writes_format_6_columns(artifact: Path, compiled: CompiledPlan) -> None:
    names = [r.name for r in compiled.activities]
    with h5py.File(artifact, "r") as f:
        assert f.attrs[layout.ATTR_FORMAT_VERSION] == 6
        axis = f[layout.ACT_AXIS][()]
        assert axis.dtype == np.int8
        region_of = f[layout.ACT_REGION_OF][()].tolist()
        nominal = f[layout.ACT_NOMINAL_SHAPE][()].tolist()
        shapes = f[layout.ACT_SHAPE][()].tolist()
        frame = f[layout.ACT_FOOTHOLD][()].tolist()
        assert f[layout.FOOTHOLD_REGION].shape == (2, 2, 2)
        assert f[layout.FOOTHOLD_NAME].asstr()[()].tolist() == ["foothold_1", "foothold_2"]
        assert f[layout.FOOTHOLD_LANDING].asstr()[()].tolist() == ["touchdown_1", "touchdown_2"]
        assert f[layout.FOOTHOLD_SWING].asstr()[()].tolist()[1] == "swing_2_x,swing_2_y"
        assert f[layout.FOOTHOLD_NOMINAL][()].tolist() == [[0.2, -0.1], [0.4, 0.1]]
        assert f[layout.FOOTHOLD_NOTE].asstr()[()].tolist() == ["", ""]
    row = {n: i for i, n in enumerate(names)}
    assert axis[row["single_1_cm_y"]] == 1 and axis[row["lift_1"]] == -1
    assert region_of[row["single_2_cm_x"]] == 1 and region_of[row["double_2_cm_x"]] == -1
    assert frame[row["single_2_cm_x"]] == 0 and frame[row["double_2_cm_x"]] == 1
    for n in names:
        assert (nominal[row[n]] >= 0) == (region_of[row[n]] >= 0)
        if nominal[row[n]] >= 0:
            assert nominal[row[n]] != shapes[row[n]]


def test_an_artifact_without_footholds_has_empty_columns(tmp_path: Path) -> None:
    compiled = compile_text((PLANS / "sway.yaml").read_text(encoding="utf-8"))
    path = write_artifact(tmp_path / "sway.qcp.h5", compiled)
    with h5py.File(path, "r") as f:
        for name in (layout.ACT_AXIS, layout.ACT_FOOTHOLD, layout.ACT_REGION_OF):
            assert set(f[name][()].tolist()) == {-1}
        assert set(f[layout.ACT_NOMINAL_SHAPE][()].tolist()) == {-1}
        assert f[layout.FOOTHOLD_NAME].shape == (0,)
        assert f[layout.FOOTHOLD_REGION].shape == (0, 2, 2)


# --- check and inspect -----------------------------------------------------------------


def test_check_passes_and_counts_the_landings(artifact: Path) -> None:
    report = check_artifact(artifact, samples=20)
    assert report.footholds == 2 and report.minkowski > 40 and report.landings > 100
    assert "2 foothold regions" in report.summary()


@pytest.mark.parametrize(
    ("dataset", "damage", "expected"),
    [
        (layout.FOOTHOLD_REGION, lambda v: v * 2.0, "not inside the region asked"),
        (layout.ACT_REGION_OF, lambda v: np.where(v == 1, -1, v), "the plan says 1"),
        (layout.ACT_AXIS, lambda v: np.where(v == 1, 0, v), "activities/axis is 0, the plan"),
        (layout.ACT_FOOTHOLD, lambda v: np.where(v == 1, 0, v), "activities/foothold is 0"),
        (layout.FOOTHOLD_REGION_ASKED, lambda v: v / 2.0, "is not the plan's"),
        (layout.ACT_NOMINAL_SHAPE, lambda v: np.roll(v, 1), "damaged plan file"),
    ],
)
def test_check_fails_on_a_damaged_column(
    artifact: Path, tmp_path: Path, dataset: str, damage: object, expected: str
) -> None:
    damaged = tmp_path / "damaged.qcp.h5"
    shutil.copy(artifact, damaged)
    with h5py.File(damaged, "r+") as f:
        data = f[dataset][()]
        f[dataset][...] = damage(data)  # type: ignore[operator]
    if dataset == layout.ACT_NOMINAL_SHAPE:  # the loader itself refuses the file
        with pytest.raises(ArtifactError, match=re.escape(expected)):
            load(damaged)
        return
    failures = check_footholds(load(damaged)).failures
    assert any(expected in line for line in failures), failures


def test_check_fails_when_a_region_goal_is_not_the_minkowski_sum(
    artifact: Path, tmp_path: Path
) -> None:
    """A region asked and compiled as ±0.08 m, but tubes widened by less: refused."""
    damaged = tmp_path / "narrow.qcp.h5"
    shutil.copy(artifact, damaged)
    with h5py.File(damaged, "r+") as f:
        f[layout.FOOTHOLD_REGION][0, 0, 1] = 0.04  # x_hi of foothold_1: 0.08 in its tubes
    result = runner.invoke(app, ["check", str(damaged), "--samples", "4"])
    assert result.exit_code != 0 and "nominal goal ⊕" in result.output


def test_inspect_shows_the_footholds(artifact: Path) -> None:
    result = runner.invoke(app, ["inspect", str(artifact)])
    assert result.exit_code == 0, result.output
    assert "footholds: 2 landing regions" in result.output
    assert "foothold_1: at touchdown_1, nominal (0.2, -0.1) m, region x ±0.08, y ±0.05 m" in (
        result.output
    )
    assert "widened goals: single_1_cm_y, single_1_cm_x, swing_1_x, swing_1_y" in result.output


# --- shrinking -------------------------------------------------------------------------

#: A foot on a slow PD (5 rad/s) that must land 0.1 m away in 0.3-0.5 s, from a box at 0:
#: its setpoints reach 0.3 m, so the region's far end (0.3 m) is out of its reach.
SLOW_SWING = """\
name: slow-swing
events: [start, down]
systems:
  foot: {kp: 25.0, kd: 10.0, axis: x}
footholds:
  - name: foothold_1
    landing: down
    swing: [swing]
    region: {x: [-0.2, 0.2], y: [0.0, 0.0]}
activities:
  - name: swing
    system: foot
    start: start
    finish: down
    setpoint_limits: {y: [-0.1, 0.3], ydot: [0.0, 0.0]}
    init: {y: [-0.01, 0.01], ydot: [-0.1, 0.1]}
    goal: {y: [0.09, 0.11], ydot: [-0.5, 0.5]}
constraints:
  - {from: start, to: down, min: 0.3, max: 0.5}
"""


def test_a_region_out_of_reach_is_shrunk_and_said(tmp_path: Path) -> None:
    compiled = compile_text(SLOW_SWING, "slow.yaml")
    (foothold,) = compiled.footholds
    assert foothold.region_asked[0].tolist() == [-0.2, 0.2]
    lo, hi = foothold.region[0]
    assert (lo, hi) == (-0.1, 0.1)  # halved once
    assert foothold.note.startswith("foothold_1: region shrunk from ±0.2 to ±0.1 m in x: ")
    assert "no duration in [0.3, 0.5] s reaches every landing" in foothold.note
    assert foothold.note in compiled.summary()
    path = write_artifact(tmp_path / "slow.qcp.h5", compiled)
    assert check_artifact(path, samples=10).footholds == 1
    shown = runner.invoke(app, ["inspect", str(path)]).output
    assert "region x ±0.1, y ±0 m (asked x ±0.2, y ±0)" in shown
    assert foothold.note in shown


# --- validation ------------------------------------------------------------------------


def edited(old: str, new: str, text: str = SLOW_SWING) -> str:
    assert old in text
    return text.replace(old, new, 1)


def error_of(text: str) -> str:
    with pytest.raises(PlanError) as info:
        compile_document(parse_plan(text, "slow.yaml"))
    return str(info.value)


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (
            "region: {x: [-0.2, 0.2]",
            "region: {x: [0.05, 0.2]",
            "slow.yaml:9:14: footholds[0].region.x: a foothold region's offsets [0.05, 0.2] "
            "[m] must contain 0",
        ),
        (
            "    landing: down",
            "    landing: dwn",
            "slow.yaml:7:5: footholds[0].landing: unknown event 'dwn'; events are: start, down",
        ),
        (
            "    swing: [swing]",
            "    swing: [swung]",
            "slow.yaml:8:13: footholds[0].swing[0]: unknown activity 'swung'",
        ),
        (
            "  foot: {kp: 25.0, kd: 10.0, axis: x}",
            "  foot: {kp: 4.0, kd: 4.0}",
            "slow.yaml:8:13: footholds[0].swing[0]: swing activity 'swing' runs on system "
            "'foot', which has no axis",
        ),
        (
            "axis: x}",
            "axis: z}",
            "slow.yaml:4:30: systems.foot.axis: Input should be 'x' or 'y'",
        ),
        (
            "    goal: {y: [0.09, 0.11], ydot: [-0.5, 0.5]}",
            "    goal: {y: [0.09, 0.11], ydot: [-0.5, 0.5]}\n    foothold: foothold_2",
            "slow.yaml:18:5: activities[0].foothold: unknown foothold 'foothold_2'; "
            "footholds are: foothold_1",
        ),
        (
            "    goal: {y: [0.09, 0.11], ydot: [-0.5, 0.5]}",
            "    goal: {y: [0.09, 0.11], ydot: [-0.5, 0.5]}\n    foothold: foothold_1",
            "slow.yaml:8:13: footholds[0].swing[0]: swing activity 'swing' must be in the "
            "frame of the landing before this one: no foothold",
        ),
    ],
)
def test_bad_footholds_are_named_at_their_line(old: str, new: str, expected: str) -> None:
    assert expected in error_of(edited(old, new))


def test_a_swing_must_finish_at_its_landing() -> None:
    text = edited("events: [start, down]", "events: [start, down, later]")
    text = edited("    finish: down", "    finish: later", text)
    text += "  - {from: start, to: later, min: 0.3, max: 0.6}\n"
    assert (
        "slow.yaml:8:13: footholds[0].swing[0]: swing activity 'swing' finishes at 'later', "
        "not at the landing event 'down'"
    ) in error_of(text)


#: Two footholds and a chain whose second activity is in the first's frame.
FRAMES = """\
name: frames
events: [start, a, b]
systems:
  cm: {kp: 4.0, kd: 4.0, axis: y}
footholds:
  - name: f1
    landing: a
    swing: [one]
  - name: f2
    landing: b
    swing: [two]
activities:
  - name: one
    system: cm
    start: start
    finish: a
    setpoint_limits: {y: [-0.1, 0.3], ydot: [0.0, 0.0]}
    init: {y: [-0.01, 0.01], ydot: [-0.1, 0.1]}
    goal: {y: [0.09, 0.11], ydot: [-0.5, 0.5]}
  - name: two
    system: cm
    start: a
    finish: b
    setpoint_limits: {y: [-0.1, 0.3], ydot: [0.0, 0.0]}
    init: {y: [0.08, 0.12], ydot: [-0.5, 0.5]}
    goal: {y: [0.09, 0.11], ydot: [-0.5, 0.5]}
    foothold: f1
constraints:
  - {from: start, to: a, min: 0.5, max: 1.0}
  - {from: a, to: b, min: 0.5, max: 1.0}
"""


def with_regions(text: str) -> str:
    return text.replace(
        "    swing: [one]", "    swing: [one]\n    region: {x: [0, 0], y: [-0.01, 0.01]}"
    ).replace("    swing: [two]", "    swing: [two]\n    region: {x: [0, 0], y: [-0.01, 0.01]}")


def test_frames_compile_and_say_which_landing_moves_what() -> None:
    compiled = compile_text(with_regions(FRAMES), "frames.yaml")
    assert compiled.frames is not None
    assert compiled.frames.frame == {"one": -1, "two": 0}
    assert compiled.frames.region_of == {"one": 0, "two": 1}
    assert plan_frames(parse_plan(with_regions(FRAMES)).plan).axis == {"one": 1, "two": 1}


def frames_error(text: str) -> str:
    with pytest.raises(PlanError) as info:
        compile_document(parse_plan(text, "frames.yaml"))
    return str(info.value)


def test_an_activity_starting_before_its_landing_is_refused() -> None:
    text = with_regions(FRAMES).replace(
        "    start: a\n    finish: b", "    start: start\n    finish: b"
    )
    assert (
        "frames.yaml:29:5: activities[1].foothold: activity 'two' is in the frame of f1, but "
        "its start 'start' may come 1 s before that landing 'a'"
    ) in frames_error(text)


def test_footholds_out_of_landing_order_are_refused() -> None:
    text = with_regions(FRAMES)
    text = text.replace("    landing: a\n    swing: [one]", "    landing: b\n    swing: [two]")
    text = text.replace(
        "  - name: f2\n    landing: b\n    swing: [two]",
        "  - name: f2\n    landing: a\n    swing: [one]",
    )
    text = text.replace("    foothold: f1\n", "").replace(
        "    goal: {y: [0.09, 0.11], ydot: [-0.5, 0.5]}\n  - name: two",
        "    goal: {y: [0.09, 0.11], ydot: [-0.5, 0.5]}\n    foothold: f1\n  - name: two",
    )
    message = frames_error(text)
    assert (
        "frames.yaml:11:5: footholds[1].landing: landing 'a' of f2 may come 1 s before 'b', "
        "the landing listed before it (footholds are in landing order)"
    ) in message


@pytest.mark.slow
def test_the_committed_regions_walk_compiles_and_passes_the_checks(tmp_path: Path) -> None:
    """The ten-step walk with regions: no region shrunk, every window as without regions."""
    from chekhov_compile.compiler import compile_file

    compiled = compile_file(PLANS / "walk-10-steps-regions.yaml")
    assert len(compiled.footholds) == 10
    assert all(f.note == "" for f in compiled.footholds)
    fixed = {r.name: r.kept for r in compile_file(PLANS / "walk-10-steps.yaml").activities}
    for r in compiled.activities:
        if r.name in fixed:
            assert r.kept == fixed[r.name], r.name
    path = write_artifact(tmp_path / "walk-10-steps-regions.qcp.h5", compiled)
    report = check_artifact(path, samples=40)
    assert report.footholds == 10 and report.landings > 1000


def test_a_chain_may_cross_one_landing_only() -> None:
    text = with_regions(FRAMES).replace(
        "    goal: {y: [0.09, 0.11], ydot: [-0.5, 0.5]}\n  - name: two",
        "    goal: {y: [0.09, 0.11], ydot: [-0.5, 0.5]}\n    next: two\n  - name: two",
    )
    text = text.replace("    init: {y: [0.08, 0.12], ydot: [-0.5, 0.5]}\n", "")
    crossing = text.replace("    foothold: f1\n", "    foothold: f2\n")
    assert (
        "frames.yaml:22:5: activities[0].next: successor 'two' is in the frame of "
        "footholds[1], but a chain may cross one landing only"
    ) in frames_error(crossing)
