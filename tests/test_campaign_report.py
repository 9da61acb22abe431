"""A campaign's report.html: its table is summary.json's, its failed runs link to kept traces.

The real command (``qcp-run campaign``) on the real plans; the page is parsed as HTML and,
where Debian's Chromium is installed, opened from disk headless and its screenshot checked.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from chekhov_campaign.ideal import IDEAL, IdealCampaign, IdealSpec
from chekhov_campaign.report import PLOT_MODULE, PLOTS, REPORT_FILE
from chekhov_campaign.store import SUMMARY_FILE, run_stored_campaign
from chekhov_campaign.table import read_records
from chekhov_campaign.traces import TRACE_FILE, run_id
from chekhov_run.cli import app
from chekhov_run.io.runlog import read_log
from tests.conftest import CompiledPlans

runner = CliRunner()
#: A tiny ideal campaign with failures: seed 1, 4 trials, 1 m/s fails two runs.
IDEAL_ARGS = ("--runs", "4", "--seed", "1", "--bins", "0.3,1.0")


class Page(HTMLParser):
    """What a test reads of report.html: the summary table's cells, failed rows, links."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: list[str] = []
        self.cells: dict[str, list[dict[str, Any]]] = {}
        self.failed: list[str] = []
        self.links: list[str] = []
        self.images: list[str] = []
        self.shown: list[tuple[str, Any, str]] = []  # (field, value, the text shown)
        self._row: dict[str, Any] | None = None
        self._td: tuple[str, Any] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "table":
            self.tables.append(a.get("class") or "")
        elif tag == "tr" and self.tables:
            self._row = {}
            self.cells.setdefault(self.tables[-1], [])
            if a.get("class") == "failed":
                self.failed.append(a["data-run"] or "")
        elif tag == "td" and self._row is not None and "data-field" in a:
            self._row[a["data-field"] or ""] = json.loads(a["data-value"] or "null")
            self._td = (a["data-field"] or "", self._row[a["data-field"] or ""])
        elif tag == "a":
            self.links.append(a["href"] or "")
        elif tag == "img":
            self.images.append(a["src"] or "")

    def handle_data(self, data: str) -> None:
        if self._td is not None:
            self.shown.append((*self._td, data))
            self._td = None

    def handle_endtag(self, tag: str) -> None:
        if tag == "tr" and self._row:
            self.cells[self.tables[-1]].append(self._row)
        if tag == "tr":
            self._row = None


def read_page(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


def flat(cell: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in cell.items():
        if isinstance(value, dict):
            out.update(flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def campaign(artifact: Path, out: Path, *extra: str) -> str:
    result = runner.invoke(app, ["campaign", str(artifact), *IDEAL_ARGS, "-o", str(out), *extra])
    assert result.exit_code == 0, result.output
    return result.output


@pytest.fixture(scope="module")
def ideal(compiled_plans: CompiledPlans, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ideal") / "out"
    output = campaign(compiled_plans.artifact("sway"), out)
    assert f"report: {out / REPORT_FILE}" in output
    return out


def check_report(out: Path, schema: Any, plots: tuple[str, ...]) -> Page:
    """The report's summary table equals summary.json; a row and a trace per failed run."""
    summary = json.loads((out / SUMMARY_FILE).read_text())
    page = read_page(out / REPORT_FILE)
    assert page.cells["summary"] == [flat(c) for c in summary["cells"]]
    # What a person reads: the counts as they are, the success and its interval in %.
    pct = "{:.1f} %".format
    for field, value, text in page.shown:
        if field == "n" or field.startswith("counts."):
            assert text == str(value)
        elif field == "success" and value is not None:
            assert text == pct(100 * value)
        elif field == "success_interval" and None not in value:
            assert text == f"[{pct(100 * value[0])}, {pct(100 * value[1])}]"
    assert {f for f, _, _ in page.shown} >= {"n", "success", "success_interval"}
    records = read_records(out / "runs.h5", summary["campaign"], schema)
    failed = [run_id([r[k] for k in schema.key]) for r in records if r["outcome"] != "success"]
    assert 0 < len(failed) <= PLOTS, "the campaign was chosen to fail a few runs"
    assert sorted(page.failed) == sorted(failed)
    drawn = importlib.util.find_spec(PLOT_MODULE) is not None  # the run plot, when installed
    for name in failed:
        link = f"runs/{name}/{TRACE_FILE}"
        assert link in page.links
        if drawn:  # the report drew the first failures' plots and links them
            assert f"runs/{name}/index.html" in page.links
            assert (out / "runs" / name / "index.html").exists()
        report, trace = read_log(out / link)
        assert report["plan_name"] == summary["plan"] and len(trace.time) > 1
    kept = sorted(p.parent.name for p in (out / "runs").glob(f"*/{TRACE_FILE}"))
    assert kept == sorted(failed)  # the default keeps the failures' traces, only theirs
    assert set(page.images) == set(plots) and all((out / p).stat().st_size for p in plots)
    return page


def test_the_ideal_report_has_summary_jsons_numbers_and_a_row_per_failed_run(ideal: Path) -> None:
    page = check_report(ideal, IDEAL, ("success.png",))
    summary = json.loads((ideal / SUMMARY_FILE).read_text())
    assert page.cells["viable"] == summary["viable_share"]
    text = (ideal / REPORT_FILE).read_text()
    assert 'href="summary.json"' in text and "file:" not in text and str(ideal) not in text


def test_keeping_traces_changes_no_result_and_the_report_not_the_summary(
    compiled_plans: CompiledPlans, ideal: Path, tmp_path: Path
) -> None:
    artifact = compiled_plans.artifact("sway")
    everything, nothing = tmp_path / "all", tmp_path / "none"
    campaign(artifact, everything, "--keep-traces", "all")
    campaign(artifact, nothing, "--keep-traces", "none")
    bare = tmp_path / "bare"  # no trace, no report: the store as it was
    spec = IdealSpec(magnitudes=(0.3, 1.0), runs=4, seed=1)
    run_stored_campaign(
        IdealCampaign(compiled_plans.load("sway"), spec), bare, keep_traces="none", report=False
    )
    assert not (bare / REPORT_FILE).exists() and not (bare / "runs").exists()
    expected = (bare / SUMMARY_FILE).read_bytes()
    for out in (ideal, everything, nothing):
        assert (out / SUMMARY_FILE).read_bytes() == expected
        with h5py.File(out / "runs.h5") as f, h5py.File(bare / "runs.h5") as g:
            assert f.attrs["rows"] == g.attrs["rows"]
            for name in ("outcome", "reason", "retimings", "jump_time"):
                assert np.array_equal(f[name][: f.attrs["rows"]], g[name][: g.attrs["rows"]])
    assert not (nothing / "runs").exists()
    assert len(list((everything / "runs").glob(f"*/{TRACE_FILE}"))) == 4 * 2 * 4
    summary = json.loads(expected)
    none_page = read_page(nothing / REPORT_FILE)
    assert none_page.failed and not any(link.endswith(TRACE_FILE) for link in none_page.links)
    assert none_page.cells["summary"] == [flat(c) for c in summary["cells"]]


def test_a_bad_keep_traces_exits_2(compiled_plans: CompiledPlans, tmp_path: Path) -> None:
    result = runner.invoke(
        app,
        ["campaign", str(compiled_plans.artifact("sway")), *IDEAL_ARGS, "-o", str(tmp_path / "o"),
         "--keep-traces", "some"],
    )  # fmt: skip
    assert result.exit_code == 2 and "--keep-traces" in result.output
    assert not (tmp_path / "o").exists()


def screenshot(page: Path, out: Path, size: tuple[int, int] = (1200, 1000)) -> np.ndarray:
    """Open ``page`` from disk in headless Chromium; return the screenshot's RGB pixels."""
    binary = shutil.which("chromium")
    if binary is None:
        pytest.skip("chromium is not installed (Debian's package: apt-get install chromium)")
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [binary, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
             "--no-first-run", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", f"--user-data-dir={profile}", f"--screenshot={out}",
             f"--window-size={size[0]},{size[1]}", page.resolve().as_uri()],
            check=True, capture_output=True, timeout=60,
        )  # fmt: skip
    import matplotlib.image

    return np.asarray(matplotlib.image.imread(out))[..., :3]


def test_chromium_opens_the_report_from_disk_with_its_figure(ideal: Path, tmp_path: Path) -> None:
    pixels = screenshot(ideal / REPORT_FILE, tmp_path / "report.png")
    assert pixels.std() > 0.05, "a blank page"
    # The figure's lines are matplotlib's colours; nothing else on the page has them.
    red = np.array([0xD6, 0x27, 0x28]) / 255  # tab:red, the fourth executor's line
    close = (np.abs(pixels - red) < 0.06).all(axis=-1)
    assert close.sum() > 200, "the figure is not on the page"


@pytest.mark.slow
def test_a_tiny_biped_campaigns_report(compiled_plans: CompiledPlans, tmp_path: Path) -> None:
    from chekhov_campaign.biped_campaign import BIPED

    out = tmp_path / "out"
    result = runner.invoke(
        app,
        ["campaign", str(compiled_plans.artifact("walk-2-steps")), "--plant", "biped",
         "--runs", "2", "--seed", "5", "--impulses", "2,8", "--executors", "retiming,fixed",
         "-o", str(out)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    page = check_report(out, BIPED, ("success.png",))
    summary = json.loads((out / SUMMARY_FILE).read_text())
    assert page.cells["fifty"] == [flat(f) for f in summary["fifty"]]
    pixels = screenshot(out / REPORT_FILE, tmp_path / "report.png")
    assert pixels.std() > 0.05, "a blank page"
