"""``qcp-run plot``: real runs, real logs, the figures' data, their pixels, and a browser."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import h5py
import matplotlib
import numpy as np
import pytest
from conftest import CompiledPlans
from matplotlib.path import Path as PixelPath
from typer.testing import CliRunner

from chekhov_run.cli import EXIT_BAD_INPUT, app
from chekhov_run.core.geometry import halfplanes, margin
from chekhov_run.runplot import plot_run
from chekhov_run.runplot.data import event_rows, phase_data, read_run
from chekhov_run.runplot.figures import (
    ABORT_COLOUR,
    DPI,
    TRAJECTORY_COLOUR,
    draw_phase,
    draw_timeline,
)

runner = CliRunner()


def run_logged(artifact: Path, log: Path, *argv: str) -> Path:
    result = runner.invoke(app, ["run", str(artifact), "--log", str(log), *argv])
    assert result.exit_code in (0, 3), result.output
    return log


@pytest.fixture(scope="module")
def ideal_log(constant_plans: CompiledPlans, tmp_path_factory: pytest.TempPathFactory) -> Path:
    # The paper's sway pushed at 0.7 s: the state leaves its section, shifted is re-timed.
    out = tmp_path_factory.mktemp("ideal") / "sway.h5"
    return run_logged(constant_plans.artifact("sway"), out, "--push", "cm_y:0.7:0:0.6")


@pytest.fixture(scope="module")
def biped_log(sway_artifact_path: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    # The sway on the biped pushed by 0.6 m/s at 0.3 s: an abort at 0.67 s (1.5 s of MuJoCo).
    out = tmp_path_factory.mktemp("biped") / "sway-biped.h5"
    return run_logged(sway_artifact_path, out, "--plant", "biped", "--push", "cm_y:0.3:0:0.6")


def pixels(png: Path) -> np.ndarray:
    """Return the PNG as (rows, cols, 3) floats in [0, 1]."""
    return np.asarray(matplotlib.image.imread(png))[:, :, :3]


def near(image: np.ndarray, colour: str, tol: float = 0.12) -> np.ndarray:
    rgb = np.array(matplotlib.colors.to_rgb(colour))
    return np.all(np.abs(image - rgb) < tol, axis=-1)


def test_the_log_records_each_ticks_section_and_the_artifact(ideal_log: Path) -> None:
    with h5py.File(ideal_log) as f:
        assert f["tube"].shape == f["margin"].shape == f["step"].shape
        assert Path(str(f.attrs["artifact"])).is_file()
        driven = np.isfinite(f["margin"][:])
        assert np.all(f["tube"][:][driven] >= 0) and np.all(f["tube"][:][~driven] == -1)


def test_an_ideal_run_is_drawn_inside_its_sections_where_it_stayed_inside(
    ideal_log: Path, tmp_path: Path
) -> None:
    page = plot_run(ideal_log, tmp_path / "plot")
    names = {p.name for p in page.parent.glob("*.png")}
    assert names == {"phase_cm_y.png", "timeline.png", "margins.png"}
    run = read_run(ideal_log)
    assert run.report["retimings"], "the push re-times shifted"
    phase = phase_data(run, "cm_y")
    assert len(phase.sections) >= 5
    for s in phase.sections:
        # The section drawn is the one the log's margin was measured in.
        inside = margin(*halfplanes(s.polygon), s.state)
        assert inside == pytest.approx(s.margin, abs=1e-9)
    kept = [s for s in phase.sections if s.margin >= 0]
    assert kept, "the run stayed inside some sections"
    # The pixels: near each such state, the trajectory's red lies in the section's fill.
    fig = draw_phase(phase)
    png = tmp_path / "phase.png"
    fig.savefig(png, dpi=DPI)
    image = pixels(png)
    red = near(image, TRAJECTORY_COLOUR)
    height = image.shape[0]
    ax = fig.axes[0]
    for s in kept:
        poly = ax.transData.transform(s.polygon)
        poly[:, 1] = height - poly[:, 1]
        cx, cy = ax.transData.transform(s.state)
        cy = height - cy
        rows, cols = np.mgrid[0:height, 0 : image.shape[1]]
        close = (rows - cy) ** 2 + (cols - cx) ** 2 < 15**2
        in_poly = (
            PixelPath(poly)
            .contains_points(np.column_stack([cols.ravel(), rows.ravel()]))
            .reshape(rows.shape)
        )
        assert np.count_nonzero(red & close & in_poly) > 5, f"no trajectory at tick {s.tick}"
        filled = in_poly & ~red
        assert np.mean(image[filled]) < 0.97, "the section is filled (not white)"


def test_a_biped_abort_is_marked_at_its_time_on_the_timeline(
    biped_log: Path, tmp_path: Path
) -> None:
    page = plot_run(biped_log, tmp_path / "plot")
    run = read_run(biped_log)
    abort = run.report["abort"]
    assert run.report["status"] == "aborted" and abort["activity"] == "shift_left"
    assert (page.parent / "phase_cm_y.png").is_file()
    phase = phase_data(run, "cm_y")
    assert phase.abort is not None and phase.abort[0] == pytest.approx(abort["time"])
    fig = draw_timeline(run)
    png = tmp_path / "timeline.png"
    fig.savefig(png, dpi=DPI)
    image = pixels(png)
    black = near(image, ABORT_COLOUR, tol=0.2)
    ax = fig.axes[0]
    height = image.shape[0]
    x, _ = ax.transData.transform((abort["time"], 0.0))
    (_, y0), (_, y1) = ax.transAxes.transform([(0, 0.1), (0, 0.9)])
    top, bottom = int(height - y1), int(height - y0)
    column = black[top:bottom, int(round(x)) - 1 : int(round(x)) + 2].any(axis=1)
    assert column.mean() > 0.9, "the abort's line at its time"
    away = black[top:bottom, int(round(x)) + 25]
    assert away.mean() < 0.5
    # The page shows the abort and its message.
    text = page.read_text()
    assert "ABORTED" in text and "abort at 0.670 s" in text


def test_a_plan_without_channels_draws_its_timeline_with_the_worlds_event(
    compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    log = run_logged(compiled_plans.artifact("contingent-wait"), tmp_path / "cw.h5")
    page = plot_run(log, tmp_path / "plot")
    assert {p.name for p in page.parent.glob("*.png")} == {"timeline.png", "margins.png"}
    rows = {r.name: r for r in event_rows(read_run(log))}
    assert rows["ball_arrives"].contingent and rows["ball_arrives"].time == pytest.approx(2.0)


def test_a_run_that_ends_before_a_channel_is_driven_draws_that_channel_empty(
    compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    # The two-step walk pushed hard at 0.1 s aborts in its first shift: no swing yet
    # (a kick whose ball comes outside its window aborts like this before any step).
    log = tmp_path / "w2.h5"
    result = runner.invoke(
        app,
        [
            "run",
            str(compiled_plans.artifact("walk-2-steps")),
            "--log",
            str(log),
            "--push",
            "cm_y:0.1:0:2.0",
        ],
    )
    assert result.exit_code == 3, result.output
    run = read_run(log)
    idle = [s for s in run.trace.systems if not len(phase_data(run, s).time)]
    assert "left_foot_z" in idle and "cm_y" not in idle
    page = plot_run(log, tmp_path / "plot")
    for system in run.trace.systems:
        assert (page.parent / f"phase_{system}.png").is_file()
    fig = draw_phase(phase_data(run, "left_foot_z"))
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert any("no activity drove left_foot_z" in t for t in texts)
    assert fig.axes[0].get_xlim() == (-1.0, 1.0)
    assert not fig.axes[1].get_visible()  # no time-left scale without sections
    assert draw_phase(phase_data(run, "cm_y")).axes[1].get_visible()


def test_the_page_links_its_figures_relatively(ideal_log: Path, tmp_path: Path) -> None:
    page = plot_run(ideal_log, tmp_path / "plot")
    sources = re.findall(r'<img src="([^"]+)"', page.read_text())
    assert sources and all(not s.startswith(("/", "file:")) for s in sources)
    assert all((page.parent / s).is_file() for s in sources)


def test_the_cli_writes_the_plot_and_refuses_bad_logs(
    ideal_log: Path, sway_artifact_path: Path, constant_plans: CompiledPlans, tmp_path: Path
) -> None:
    out = tmp_path / "cli"
    result = runner.invoke(app, ["plot", str(ideal_log), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert (out / "index.html").is_file() and (out / "timeline.png").is_file()
    for bad, said in (
        (tmp_path / "missing.h5", "no such run log"),
        (sway_artifact_path, "not a run log"),
    ):
        result = runner.invoke(app, ["plot", str(bad), "-o", str(tmp_path / "bad")])
        assert result.exit_code == EXIT_BAD_INPUT
        assert said in result.output and "Traceback" not in result.output
    moved = tmp_path / "moved.h5"
    shutil.copy(ideal_log, moved)
    with h5py.File(moved, "a") as f:
        f.attrs["artifact"] = str(tmp_path / "gone.qcp.h5")
    result = runner.invoke(app, ["plot", str(moved), "-o", str(tmp_path / "moved")])
    assert result.exit_code == EXIT_BAD_INPUT and "is missing; pass --artifact" in result.output
    argv = ["plot", str(moved), "-o", str(tmp_path / "moved"), "--artifact"]
    # The same plan compiled with other tubes: its sections are not those the run used.
    result = runner.invoke(app, [*argv, str(sway_artifact_path)])
    assert result.exit_code == EXIT_BAD_INPUT and "not the artifact the log" in result.output
    copy = shutil.copy(constant_plans.artifact("sway"), tmp_path / "copy.qcp.h5")
    result = runner.invoke(app, [*argv, str(copy)])
    assert result.exit_code == 0, result.output


def test_chromium_shows_the_page_with_its_figures(biped_log: Path, tmp_path: Path) -> None:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("chromium is not installed (apt-get install chromium)")
    page = plot_run(biped_log, tmp_path / "plot")
    shot = tmp_path / "shot.png"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={profile}", f"--screenshot={shot}",
             "--window-size=1000,1400", page.resolve().as_uri()],
            capture_output=True, timeout=60, check=False,
        )  # fmt: skip
    assert shot.is_file(), "chromium wrote no screenshot"
    image = pixels(shot)
    assert image.std() > 0.05, "the screenshot is blank"
    # The first figure (the phase plane) is on screen: its trajectory's red, its viridis fill.
    assert np.count_nonzero(near(image, TRAJECTORY_COLOUR)) > 100
    assert not math.isclose(float(image.mean()), 1.0, abs_tol=0.01)


@pytest.mark.slow  # the paper's ten-step walk on the biped to its abort: ~10 s
def test_the_4_n_s_pushed_walk_is_drawn_with_its_abort_on_the_swing_foot(
    constant_plans: CompiledPlans, tmp_path: Path
) -> None:
    # The push tests/test_recovery.py uses: 4 N·s at 3.1 s aborts at touchdown_3 (3.40 s).
    artifact = constant_plans.artifact("walk-10-steps-paper")
    log = run_logged(artifact, tmp_path / "walk.h5", "--plant", "biped", "--push", "cm_y:3.1:0:0.1")
    page = plot_run(log, tmp_path / "plot")
    run = read_run(log)
    abort = run.report["abort"]
    assert abort["time"] == pytest.approx(3.40) and abort["event"] == "touchdown_3"
    system = run.qcp.activities[abort["activity"]].system
    assert (page.parent / f"phase_{system}.png").is_file()
    phase = phase_data(run, system)
    assert phase.abort is not None and phase.abort[0] == pytest.approx(3.40)
    others = [s for s in run.trace.systems if s != system]
    assert all(phase_data(run, s).abort is None for s in others)
    # On every channel the sections drawn are those the log measured: inside where it says so.
    for s in run.trace.systems:
        shown = phase_data(run, s).sections
        assert shown
        for section in shown:
            inside = margin(*halfplanes(section.polygon), section.state)
            assert inside == pytest.approx(section.margin, abs=1e-9)
