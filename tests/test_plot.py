"""``qsp-compile plot``: the figures draw the artifact's sections, at the requested size."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from conftest import CompiledPlans
from matplotlib.axes import Axes
from matplotlib.patches import Polygon

from chekhov_compile.flowtubes import polygon
from chekhov_compile.plot import (
    draw_initial_sections,
    draw_tube,
    plot_initial_sections,
    plot_tube,
    render_examples,
)
from chekhov_compile.plot.initial import _controllable_steps
from chekhov_run.core.geometry import halfplanes
from chekhov_run.core.siso import transition
from chekhov_run.io.activities import ShapeStore
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan


# The figures below check the paper's constant sections' numbers (tubes, windows, extents).
@pytest.fixture(scope="module")
def sway(constant_plans: CompiledPlans) -> QualitativeControlPlan:
    return constant_plans.load("sway")


@pytest.fixture(scope="module")
def one(constant_plans: CompiledPlans) -> QualitativeControlPlan:
    return constant_plans.load("one-activity")


def _assert_picture(path: Path, shape: tuple[int, int]) -> None:
    """The PNG has ``shape`` (rows, columns) of pixels and many distinct colours."""
    assert path.is_file() and path.stat().st_size > 0
    image = matplotlib.image.imread(path)  # (rows, columns, 3 or 4), floats in [0, 1]
    assert image.shape[:2] == shape
    colours = np.unique((image[..., :3] * 255).round().astype(np.uint8).reshape(-1, 3), axis=0)
    # Sections coloured by time, goal, start region, text: far more than a blank canvas.
    assert len(colours) > 50


def _polygons(ax: Axes) -> list[Polygon]:
    return [p for p in ax.patches if isinstance(p, Polygon)]


def _vertices(patch: Polygon) -> np.ndarray:
    return patch.get_xy()[:-1]  # matplotlib closes the ring by repeating the first vertex


def _assert_limits_hold_tightly(ax: Axes, points: np.ndarray) -> None:
    """The axis limits contain every drawn vertex, with at most 10 % of margin per side."""
    for (lo, hi), coordinate in zip((ax.get_xlim(), ax.get_ylim()), points.T, strict=True):
        span = coordinate.max() - coordinate.min()
        assert lo <= coordinate.min() and coordinate.max() <= hi
        assert coordinate.min() - lo <= 0.1 * span and hi - coordinate.max() <= 0.1 * span


def _contains(section: np.ndarray, region: np.ndarray) -> bool:
    normals, offsets = halfplanes(section)
    return bool(np.all(region @ normals.T <= offsets + 1e-7 * (1 + np.abs(section).max())))


def test_the_phase_view_draws_the_tubes_sections_goal_and_init_region(
    sway: QualitativeControlPlan,
) -> None:
    a = sway.activities["shift_left"]
    fig = draw_tube(sway, "shift_left", tube=13)
    ax, colour_bar = fig.axes
    *sections, goal, init = _polygons(ax)
    assert (goal.get_label(), init.get_label()) == ("goal region", "init region")
    np.testing.assert_array_equal(_vertices(goal), a.goal)
    np.testing.assert_array_equal(_vertices(init), a.init)
    # Every section of tube 13 from 0 to 0.17 s left (the next one spans more than 25
    # goal/start extents), largest first, outlined in the colour of its remaining time.
    assert "remaining times 0–0.17 s of 0–1.2 s, one every 0.01 s" in fig.get_suptitle()
    assert len(sections) == 18
    for k, patch in zip(range(17, -1, -1), sections, strict=True):
        np.testing.assert_array_equal(_vertices(patch), a.section(13, k))
    assert colour_bar.get_ylim() == pytest.approx((0.0, 0.17))
    assert sections[0].get_edgecolor() != sections[-1].get_edgecolor()
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("y [m]", "y' [m/s]")
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["goal region", "init region"]
    _assert_limits_hold_tightly(ax, np.vstack([_vertices(p) for p in _polygons(ax)]))


def test_the_3d_view_stacks_the_sections_along_the_remaining_time(
    sway: QualitativeControlPlan,
) -> None:
    fig = draw_tube(sway, "shift_back", view="3d")
    ax = fig.axes[0]
    sections, goal = ax.collections  # the start region lies beyond the drawn 0.18 s
    assert "its flow tube" in fig.get_suptitle()
    assert "remaining times 0–0.18 s of 0–2.3 s, one every 0.01 s" in fig.get_suptitle()
    assert len(sections.get_facecolor()) == 19 and len(goal.get_facecolor()) == 1
    assert ax.get_xlim() == pytest.approx((0.18, 0.0))  # remaining time runs to the goal
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == (
        "remaining time [s]",
        "y [m]",
        "y' [m/s]",
    )


def test_the_initial_sections_are_each_tubes_start_section_solid_when_they_hold_the_init(
    sway: QualitativeControlPlan,
) -> None:
    a = sway.activities["shift_left"]
    fig = draw_initial_sections(sway, "shift_left")
    overview, zoom, durations, _ = fig.axes
    k = 70  # 0.7 s, shift_left's shortest controllable duration
    assert "start sections for a 0.7 s shift_left" in fig.get_suptitle()
    assert "12 of 14 contain the init region" in fig.get_suptitle()
    for ax in (overview, zoom):
        *sections, init = _polygons(ax)
        np.testing.assert_array_equal(_vertices(init), a.init)
        assert len(sections) == a.n_tubes == 14
        for t, patch in zip(range(13, -1, -1), sections, strict=True):
            section = a.section(t, k)
            np.testing.assert_array_equal(_vertices(patch), section)
            assert patch.get_linestyle() == ("-" if _contains(section, a.init) else "--")
        assert sum(p.get_linestyle() == "-" for p in sections) == 12
    # The zoom shows the init region and two of its extents on every side.
    lo, hi = a.init.min(axis=0), a.init.max(axis=0)
    side = hi - lo
    assert zoom.get_xlim() == pytest.approx((lo[0] - 2 * side[0], hi[0] + 2 * side[0]))
    assert zoom.get_ylim() == pytest.approx((lo[1] - 2 * side[1], hi[1] + 2 * side[1]))
    # The durations panel: a row per tube, and the compiler's allowed durations on top.
    (allowed,) = [c for c in durations.collections if c.get_label() == "allowed by the dynamics"]
    (bar,) = allowed.get_paths()
    assert (bar.vertices[:, 0].min(), bar.vertices[:, 0].max()) == pytest.approx((0.695, 1.205))
    assert durations.get_xlabel() == "duration of shift_left [s]"


@pytest.mark.parametrize("view", ["phase", "3d"])
@pytest.mark.parametrize("activity", ["shift_left", "shift_back"])
def test_each_view_writes_a_png_of_the_requested_size(
    sway: QualitativeControlPlan, tmp_path: Path, view: str, activity: str
) -> None:
    out = plot_tube(sway, activity, tmp_path / "tube.png", view=view, figsize=(6.0, 4.0), dpi=50)
    assert out == tmp_path / "tube.png"
    _assert_picture(out, (200, 300))


@pytest.mark.slow
def test_the_default_size_is_800_by_600(sway: QualitativeControlPlan, tmp_path: Path) -> None:
    _assert_picture(plot_tube(sway, "shift_left", tmp_path / "tube.png"), (600, 800))


@pytest.mark.slow
@pytest.mark.parametrize(("plan", "activity"), [("sway", "shift_left"), ("sway", "shift_back")])
def test_initial_sections_of_a_fan_out_and_of_one_tube(
    request: pytest.FixtureRequest, tmp_path: Path, plan: str, activity: str
) -> None:
    qcp = request.getfixturevalue(plan)
    out = plot_initial_sections(qcp, activity, tmp_path / "initial.png", dpi=40)
    _assert_picture(out, (220, 640))  # default 16 x 5.5 in


@pytest.mark.slow
def test_a_plan_with_one_activity_draws_every_figure(
    one: QualitativeControlPlan, tmp_path: Path
) -> None:
    a = one.activities["reach"]
    # One tube: its sections at every allowed duration 0.73 to 2 s, one in 7, all
    # containing the init region.
    fig = draw_initial_sections(one, "reach")
    assert "19 of 19 contain the init region" in fig.get_suptitle()
    *sections, init = _polygons(fig.axes[0])
    np.testing.assert_array_equal(_vertices(init), a.init)
    for k, patch in zip(range(73 + 18 * 7, 72, -7), sections, strict=True):
        np.testing.assert_array_equal(_vertices(patch), a.section(0, k))
        assert patch.get_linestyle() == "-"
    _assert_picture(plot_tube(one, "reach", tmp_path / "p.png", dpi=40), (240, 320))
    _assert_picture(plot_tube(one, "reach", tmp_path / "3.png", view="3d", dpi=40), (240, 320))
    _assert_picture(plot_initial_sections(one, "reach", tmp_path / "i.png", dpi=40), (220, 640))


@pytest.mark.slow
def test_the_tube_can_be_chosen_by_index_or_successor_duration(
    sway: QualitativeControlPlan, tmp_path: Path
) -> None:
    first = plot_tube(sway, "shift_left", tmp_path / "t0.png", tube=0, dpi=40)
    served = plot_tube(sway, "shift_left", tmp_path / "d.png", successor_duration=0.9, dpi=40)
    # Tube 0 serves the successor's 0.9 s: the same figure, pixel for pixel.
    assert np.array_equal(matplotlib.image.imread(first), matplotlib.image.imread(served))
    other = plot_tube(sway, "shift_left", tmp_path / "t8.png", tube=8, dpi=40)
    assert not np.array_equal(matplotlib.image.imread(first), matplotlib.image.imread(other))


@pytest.mark.slow
@pytest.mark.parametrize(("suffix", "magic"), [(".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_the_suffix_picks_the_format(
    sway: QualitativeControlPlan, tmp_path: Path, suffix: str, magic: bytes
) -> None:
    tube = plot_tube(sway, "shift_back", tmp_path / f"tube{suffix}")
    initial = plot_initial_sections(sway, "shift_left", tmp_path / f"initial{suffix}")
    assert tube.read_bytes().startswith(magic)
    assert initial.read_bytes().startswith(magic)


def test_the_output_folder_is_created(sway: QualitativeControlPlan, tmp_path: Path) -> None:
    out = plot_tube(sway, "shift_back", tmp_path / "a" / "b" / "tube.png", dpi=30)
    assert out.is_file()


def test_an_unknown_activity_lists_the_activities(
    sway: QualitativeControlPlan, tmp_path: Path
) -> None:
    message = "no activity 'walk' in plan 'sway'; activities are: shift_left, shift_back"
    with pytest.raises(ValueError) as info:
        plot_tube(sway, "walk", tmp_path / "x.png")
    assert str(info.value) == message
    with pytest.raises(ValueError) as info:
        plot_initial_sections(sway, "walk", tmp_path / "x.png")
    assert str(info.value) == message
    assert not (tmp_path / "x.png").exists()


def test_a_bad_view_names_the_views(sway: QualitativeControlPlan, tmp_path: Path) -> None:
    with pytest.raises(ValueError) as info:
        plot_tube(sway, "shift_left", tmp_path / "x.png", view="side")
    assert str(info.value) == "unknown view 'side'; expected one of: phase, 3d"


def test_a_bad_suffix_names_the_formats(sway: QualitativeControlPlan, tmp_path: Path) -> None:
    out = tmp_path / "x.jpeg"
    with pytest.raises(ValueError) as info:
        plot_tube(sway, "shift_left", out)
    assert (
        str(info.value)
        == f"cannot write '{out}': the file name must end in one of .png, .svg, .pdf"
    )


def test_a_tube_out_of_range_says_how_many_there_are(
    sway: QualitativeControlPlan, tmp_path: Path
) -> None:
    with pytest.raises(ValueError) as info:
        plot_tube(sway, "shift_left", tmp_path / "x.png", tube=14)
    assert str(info.value) == "activity shift_left has 14 tube(s), numbered 0 to 13; got tube 14"


def test_tube_and_successor_duration_together_are_refused(
    sway: QualitativeControlPlan, tmp_path: Path
) -> None:
    with pytest.raises(ValueError) as info:
        plot_tube(sway, "shift_left", tmp_path / "x.png", tube=1, successor_duration=0.9)
    assert str(info.value) == (
        "activity shift_left: give tube or successor_duration, not both "
        "(tube=1, successor_duration=0.9 s)"
    )


def test_an_unserved_successor_duration_gives_the_served_range(
    sway: QualitativeControlPlan, tmp_path: Path
) -> None:
    with pytest.raises(ValueError) as info:
        plot_tube(sway, "shift_left", tmp_path / "x.png", successor_duration=0.5)
    assert str(info.value) == (
        "activity shift_left: no tube serves the successor duration 0.5 s; the successor "
        "shift_back may take durations in [0.9, 2.3] s (multiples of 0.01 s)"
    )


def _emptied(qcp: QualitativeControlPlan, name: str) -> QualitativeControlPlan:
    """Return ``qcp`` with every cross section of activity ``name`` empty."""
    a = qcp.activities[name]
    shape = a.store.shape(a.shape)
    store = ShapeStore(a.store.path, {a.shape: a.n_steps})
    store.keep(
        a.shape,
        dataclasses.replace(
            shape,
            section_vertices=np.zeros((0, 2)),
            section_offsets=np.zeros_like(shape.section_offsets),
        ),
    )
    empty = dataclasses.replace(a, store=store)
    return dataclasses.replace(qcp, activities={**qcp.activities, name: empty})


def test_an_empty_tube_is_refused(sway: QualitativeControlPlan, tmp_path: Path) -> None:
    qcp = _emptied(sway, "shift_back")
    for view in ("phase", "3d"):
        with pytest.raises(ValueError) as info:
            plot_tube(qcp, "shift_back", tmp_path / "x.png", view=view)
        assert str(info.value) == (
            "activity shift_back: tube 0 is empty (no cross section has 3 or more vertices "
            "at any remaining time up to 2.3 s); nothing to draw"
        )
    with pytest.raises(ValueError) as info:
        plot_initial_sections(qcp, "shift_back", tmp_path / "x.png")
    assert str(info.value) == (
        "activity shift_back: every start-of-activity cross section is empty; nothing to draw"
    )


def test_drawing_needs_no_display(constant_plans: CompiledPlans, tmp_path: Path) -> None:
    # A user whose matplotlib is set to a GUI backend, with no display: the plot still
    # draws, on Agg. In this process the backend would be Agg anyway (no display here).
    out = tmp_path / "x.png"
    code = (
        "import sys, matplotlib; from chekhov_run import load; "
        "from chekhov_compile.plot import plot_tube; "
        "plot_tube(load(sys.argv[1]), 'shift_back', sys.argv[2], dpi=30); "
        "print(matplotlib.get_backend().lower())"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run(
        [sys.executable, "-c", code, str(constant_plans.artifact("sway")), str(out)],
        env={**env, "MPLBACKEND": "TkAgg"},
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["agg"]
    _assert_picture(out, (180, 240))


@pytest.mark.slow
def test_render_examples_writes_small_pictures(tmp_path: Path) -> None:
    written = render_examples(tmp_path)
    assert [p.name for p in written] == [
        "sway-shift_left-phase.png",
        "sway-shift_left-initial.png",
        "sway-shift_back-3d.png",
    ]
    for path in written:
        assert 0 < path.stat().st_size <= 300_000
        _assert_picture(path, matplotlib.image.imread(path).shape[:2])


@pytest.mark.parametrize(("plan", "activity"), [("sway", "shift_left"), ("one", "reach")])
def test_the_durations_panel_agrees_with_the_compiler(
    request: pytest.FixtureRequest, plan: str, activity: str
) -> None:
    # The panel's rows (Theorem 1 per tube) together are the durations the compiler allowed.
    a = request.getfixturevalue(plan).activities[activity]
    assert a.init is not None
    union = set().union(*(_controllable_steps(a, t, a.init) for t in range(a.n_tubes)))
    assert sorted(union) == np.flatnonzero(a.allowed).tolist()


def test_the_default_tube_serves_the_median_successor_duration(
    sway: QualitativeControlPlan, tmp_path: Path
) -> None:
    # shift_left's tube 13 serves shift_back's 1.03 to 2.3 s: most of the 141 served durations.
    default = plot_tube(sway, "shift_left", tmp_path / "default.png", dpi=40)
    last = plot_tube(sway, "shift_left", tmp_path / "t13.png", tube=13, dpi=40)
    assert np.array_equal(matplotlib.image.imread(default), matplotlib.image.imread(last))


# --compare: the other tube kind, computed around the same tube goal, dashed on top.


def _exact_constant(a: ActivityPlan, tube: int, k: int) -> np.ndarray:
    """CS(kΔ) = Φ⁻¹(G ⊕ −γV): the hull of the goal's vertices moved by both input ends."""
    phi, gamma = transition(a.kp, a.kd, np.array([k * a.control_period]))
    goal = a.tube_goals[tube]
    points = np.vstack([goal - gamma[0] * v for v in a.v_limits]) @ np.linalg.inv(phi[0]).T
    return polygon.convex_hull(points)


def _exact_stepwise(a: ActivityPlan, tube: int, n: int) -> list[np.ndarray]:
    """S_0 = G, S_k = Φ(Δ)⁻¹(S_{k−1} ⊕ −γ(Δ)V), every vertex kept (no simplification)."""
    phi, gamma = transition(a.kp, a.kd, np.array([a.control_period]))
    inverse = np.linalg.inv(phi[0])
    out = [a.tube_goals[tube]]
    for _ in range(n):
        moved = np.vstack([out[-1] - gamma[0] * v for v in a.v_limits])
        out.append(polygon.convex_hull(moved @ inverse.T))
    return out


def _compared(ax: Axes, a: ActivityPlan, tube: int) -> list[tuple[int, np.ndarray]]:
    """The dashed outlines with their steps, paired with the artifact's sections by colour."""
    step_of = {}
    for patch in _polygons(ax):
        if patch.get_gid() == "compare":
            continue
        xy = _vertices(patch)
        for k in range(a.n_steps + 1):
            s = a.section(tube, k)
            if s.shape == xy.shape and np.array_equal(s, xy):
                step_of[tuple(patch.get_edgecolor())] = k
    out = []
    for patch in _polygons(ax):
        if patch.get_gid() == "compare":
            assert patch.get_linestyle() == "--" and not patch.get_fill()
            out.append((step_of[tuple(patch.get_edgecolor())], _vertices(patch)))
    return out


def test_compare_draws_the_constant_sections_over_stepwise_ones(
    compiled_plans: CompiledPlans,
) -> None:
    qcp = compiled_plans.load("sway")
    a = qcp.activities["shift_left"]
    fig = draw_tube(qcp, "shift_left", tube=5, compare=True)
    ax = fig.axes[0]
    assert "stepwise sections (the artifact's); constant around the same tube goal, dashed" in (
        fig.get_suptitle()
    )
    drawn = _compared(ax, a, 5)
    assert len(drawn) >= 10 and len(drawn) == len({k for k, _ in drawn})
    for k, xy in drawn:
        np.testing.assert_allclose(
            polygon.canonical_order(xy),
            polygon.canonical_order(_exact_constant(a, 5, k)),
            atol=1e-9,
            rtol=1e-9,
        )
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[-1] == "constant sections (computed here), dashed"
    _assert_limits_hold_tightly(ax, np.vstack([_vertices(p) for p in _polygons(ax)]))


def test_compare_draws_the_stepwise_sections_over_constant_ones(
    sway: QualitativeControlPlan,
) -> None:
    a = sway.activities["shift_back"]
    fig = draw_tube(sway, "shift_back", compare=True)
    drawn = _compared(fig.axes[0], a, 0)
    assert len(drawn) >= 10
    exact = _exact_stepwise(a, 0, max(k for k, _ in drawn))
    for k, xy in drawn:
        # Inward simplification only: inside the exact section, losing little area.
        assert _contains(exact[k], xy)
        assert polygon.area(xy) == pytest.approx(polygon.area(exact[k]), rel=2e-3)
        assert polygon.area(xy) >= polygon.area(_exact_constant(a, 0, k)) * (1 - 1e-9)


def test_compare_in_3d_adds_dashed_outlines_and_a_legend_entry(
    sway: QualitativeControlPlan,
) -> None:
    fig = draw_tube(sway, "shift_back", view="3d", compare=True)
    ax = fig.axes[0]
    (outlines,) = [c for c in ax.collections if c.get_gid() == "compare"]
    sections = ax.collections[0]
    assert len(outlines.get_edgecolor()) == len(sections.get_facecolor())
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[-1] == "stepwise sections (computed here), dashed"


def test_compare_with_initial_is_a_usage_error(sway_artifact_path: Path, tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from chekhov_compile.cli import EXIT_USAGE, app

    args = ["plot", str(sway_artifact_path), "-a", "shift_left", "-o", str(tmp_path / "x.png")]
    result = CliRunner().invoke(app, [*args, "--initial", "--compare"])
    assert result.exit_code == EXIT_USAGE
    assert "--compare draws over the tube views only: drop --initial" in result.output
    result = CliRunner().invoke(app, [*args, "--compare"])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "x.png").is_file()
