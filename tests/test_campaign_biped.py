"""Biped campaigns: paired seeded draws, outcomes, the summary, the capture bound, the CLI."""

from __future__ import annotations

import hashlib
import json
import math
import shutil
from pathlib import Path

import h5py
import pytest
from typer.testing import CliRunner

from chekhov_campaign.biped import (
    BIPED_OUTCOMES,
    HEADINGS,
    BipedRunResult,
    BipedSpec,
    artifact_labels,
    biped_trials,
    classify,
    heading_jumps,
    push_time,
)
from chekhov_campaign.biped_campaign import BIPED, BipedCampaign, check_artifacts
from chekhov_campaign.biped_summary import (
    capture_bound,
    cell_rates,
    fifty_percent_impulse,
    success_figure,
)
from chekhov_campaign.campaign import campaign_hash
from chekhov_campaign.judge import Outcome
from chekhov_campaign.store import RUNS_FILE, SUMMARY_FILE
from chekhov_campaign.table import read_records
from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_document
from chekhov_compile.gait import GaitParameters, generate_gait
from chekhov_compile.plan import parse_plan
from chekhov_run import load
from chekhov_run.cli import app
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.biped.model_errors import ModelError
from tests.conftest import CompiledPlans

runner = CliRunner()


# --- the draws --------------------------------------------------------------------------


def test_the_draws_are_seeded_per_trial_and_the_same_without_model_errors() -> None:
    drawn = biped_trials(20, 7)
    assert drawn == biped_trials(20, 7)
    assert drawn[:5] == biped_trials(5, 7)  # trial i draws from SeedSequence([7, i]) alone
    assert drawn != biped_trials(20, 8)
    assert {t.heading for t in drawn} <= set(HEADINGS)
    assert all(0.0 <= t.fraction < 1.0 for t in drawn)
    assert all(isinstance(t.model_error, ModelError) for t in drawn)
    nominal = biped_trials(20, 7, model_errors=False)
    assert [(t.heading, t.fraction) for t in nominal] == [(t.heading, t.fraction) for t in drawn]
    assert all(t.model_error is None for t in nominal)


def test_every_heading_is_drawn() -> None:
    assert {t.heading for t in biped_trials(200, 1, model_errors=False)} == set(HEADINGS)


def test_a_push_lands_before_the_run_ends() -> None:
    trial = biped_trials(1, 3, model_errors=False)[0]
    assert push_time(trial, 4.05) == round(trial.fraction * 3.55, 3)
    assert 0.0 <= push_time(trial, 4.05) < 3.55


@pytest.mark.parametrize("heading", HEADINGS)
def test_a_heading_push_splits_into_axis_pushes_of_the_same_impulse(heading: float) -> None:
    mass = 40.1
    jumps = heading_jumps(6.0, heading, 1.2, mass)
    fx = sum(mass * j.dyd / 0.1 for j in jumps if j.system == "cm_x")  # [N], as delivered
    fy = sum(mass * j.dyd / 0.1 for j in jumps if j.system == "cm_y")
    assert math.hypot(fx, fy) * 0.1 == pytest.approx(6.0)
    assert math.degrees(math.atan2(fy, fx)) % 360.0 == pytest.approx(heading, abs=1e-9)
    assert all(j.time == 1.2 and j.dy == 0.0 for j in jumps)
    if heading % 90 == 0:
        assert len(jumps) == 1  # no zero-force push on the other axis
    assert heading_jumps(0.0, heading, 1.2, mass) == []


def test_campaign_hashes_cover_every_option(compiled_plans: CompiledPlans) -> None:
    qcp = compiled_plans.load("walk-2-steps")
    spec = BipedSpec((0.0, 2.0), 3, 1)
    others = [
        BipedSpec((0.0, 3.0), 3, 1),
        BipedSpec((0.0, 2.0), 4, 1),
        BipedSpec((0.0, 2.0), 3, 2),
        BipedSpec((0.0, 2.0), 3, 1, ("retiming",)),
        BipedSpec((0.0, 2.0), 3, 1, model_errors=False),
        BipedSpec((0.0, 2.0), 3, 1, on_abort="none"),
    ]
    hashes = {campaign_hash(BipedCampaign((qcp,), s)) for s in [spec, *others]}
    assert len(hashes) == len(others)
    # Not the run count: BipedSpec((0.0, 2.0), 4, 1) extends the campaign.
    assert campaign_hash(BipedCampaign((qcp,), spec)) == campaign_hash(
        BipedCampaign((qcp,), others[1])
    )
    # The key the biped's campaigns were named by before the one hash rule, written out:
    # the same hash, so their folders still resume.
    key = {
        "plant": "biped",
        "artifacts": [[qcp.plan_sha256, qcp.tube_kind]],
        "impulses": [(0.0).hex(), (4.0).hex()],
        "executors": ["retiming", "no_retiming", "fixed"],
        "seed": 7,
        "model_errors": True,
        "on_abort": "stand",
    }
    legacy = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()
    # (stand was the default then; step is now)
    old = BipedSpec((0, 4), 2, 7, on_abort="stand")
    assert campaign_hash(BipedCampaign((qcp,), old)) == legacy


# --- outcomes and the summary -----------------------------------------------------------


def _outcome(aborted: bool, abort_time: float = math.inf) -> Outcome:
    return Outcome("retiming", aborted, abort_time, "an abort" if aborted else "", {}, {})


def test_outcomes_order_the_abort_and_the_fall(sway_qcp: QualitativeControlPlan) -> None:
    assert classify(sway_qcp, _outcome(True, 1.0), None) == ("abort, recovered", "an abort")
    assert classify(sway_qcp, _outcome(True, 1.0), 1.5) == ("abort, fell", "an abort")
    fell = classify(sway_qcp, _outcome(True, 1.001), 1.0)  # the fall came first
    assert fell[0] == "fell, no abort" and fell[1].startswith("fell at 1.000 s")
    assert classify(sway_qcp, _outcome(False), 2.0)[0] == "fell, no abort"
    silent = classify(sway_qcp, _outcome(False), None)
    assert silent[0] == "silent failure" and "events never fired" in silent[1]


def _row(outcome: str, fell: bool = False, lead: float = math.nan) -> BipedRunResult:
    return BipedRunResult(
        0, 2.0, "retiming", "stepwise", 0.0, 1.0, outcome, "", fell, math.nan, math.nan, lead, 0
    )


def test_cell_rates_count_the_failures_as_the_issue_defines_them() -> None:
    rows = [
        _row("success"),
        _row("success"),
        _row("abort, recovered"),
        _row("abort, fell", True, 0.25),  # aborted in time, fell later
        _row("abort, fell", True, 0.05),  # aborted, but 50 ms before the fall
        _row("fell, no abort", True),
        _row("silent failure"),
    ]
    cell = cell_rates(rows)
    assert cell["n"] == 7 and sum(cell["counts"].values()) == 7
    assert set(cell["counts"]) == set(BIPED_OUTCOMES)
    assert cell["success"] == pytest.approx(2 / 7)
    assert cell["failures"] == 5
    assert cell["aborted_in_time"] == 2 and cell["aborted_in_time_share"] == pytest.approx(0.4)
    assert cell["aborted"] == 3 and cell["stood"] == 1
    assert cell["stood_share"] == pytest.approx(1 / 3)
    assert cell["silent"] == 2
    lo, hi = cell["success_interval"]
    assert lo < 2 / 7 < hi
    empty = cell_rates([])
    assert empty["success"] is None and empty["aborted_in_time_share"] is None


def test_the_fifty_percent_impulse_is_interpolated_between_bins() -> None:
    impulses = (0.0, 2.0, 4.0, 6.0)
    # 0.8 at 2 N·s, 0.2 at 4 N·s: 50 % halfway, at 3 N·s.
    assert fifty_percent_impulse(impulses, [1.0, 0.8, 0.2, 0.0]) == {"impulse": 3.0, "bound": "="}
    # 0.5 exactly at 4 N·s still counts as "not yet below": 4 + (0.5 − 0.5)/(0.5 − 0) · 2.
    assert fifty_percent_impulse(impulses, [1.0, 0.9, 0.5, 0.0]) == {"impulse": 4.0, "bound": "="}
    assert fifty_percent_impulse(impulses, [1.0, 1.0, 0.75, 0.6]) == {"impulse": 6.0, "bound": ">"}
    assert fifty_percent_impulse(impulses, [0.25, 0.0, 0.0, 0.0]) == {"impulse": 0.0, "bound": "<"}
    # Bins without runs are skipped: between 0 (100 %) and 4 N·s (0 %), at 2 N·s.
    assert fifty_percent_impulse(impulses, [1.0, None, 0.0, None]) == {"impulse": 2.0, "bound": "="}
    assert fifty_percent_impulse(impulses, [None] * 4) == {"impulse": None, "bound": ""}


def test_the_capture_bound_matches_a_hand_computation() -> None:
    import mujoco

    from chekhov_run.plants.biped.model import load_model

    bound = capture_bound()
    model = load_model()
    # Read off biped.xml: the sole's contact points at x = 0.13 / −0.07 and y = ±0.04 m.
    assert bound.half_width == pytest.approx(0.04)
    assert bound.half_length == pytest.approx(0.10)
    assert bound.mass == pytest.approx(float(model.body_mass.sum()))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    sole = data.site_xpos[model.site("l_sole").id][2]
    z = data.subtree_com[model.body("pelvis").id][2] - sole
    assert bound.cm_height == pytest.approx(z)
    omega = math.sqrt(9.81 / z)
    assert bound.lateral == pytest.approx(bound.mass * omega * 0.04, rel=1e-6)
    assert bound.forward == pytest.approx(bound.mass * omega * 0.10, rel=1e-6)
    # DESIGN.md §8's order of magnitude: ~40 kg, ω ≈ 3.5 1/s, d = 4 cm: ~6 N·s laterally.
    assert 5.0 < bound.lateral < 7.0
    off = capture_bound(offset=0.01)
    assert off.lateral == pytest.approx(bound.mass * omega * 0.03, rel=1e-6)


def test_the_plot_draws_each_executor_and_the_capture_bounds() -> None:
    import matplotlib.pyplot as plt

    bound = capture_bound()
    cells = [
        {
            "executor": e,
            "tubes": "stepwise",
            "impulse": j,
            "success": s,
            "success_interval": [max(0.0, s - 0.1), min(1.0, s + 0.1)],
        }
        for e, rates in (("retiming", (1.0, 0.9, 0.5)), ("fixed", (1.0, 0.4, 0.0)))
        for j, s in zip((0.0, 2.0, 4.0), rates, strict=True)
    ]
    summary = {
        "plan": "walk",
        "runs": 10,
        "seed": 1,
        "tube_kinds": ["stepwise"],
        "executors": ["retiming", "fixed"],
        "cells": cells,
        "capture_bound": {"lateral": bound.lateral, "forward": bound.forward},
    }
    fig = success_figure(summary)
    try:
        ax = fig.axes[0]
        series = {c.get_label(): c for c in ax.containers}
        assert set(series) == {"retiming/stepwise", "fixed/stepwise"}
        line = series["fixed/stepwise"].lines[0]
        assert list(line.get_xdata()) == [0.0, 2.0, 4.0]
        assert list(line.get_ydata()) == pytest.approx([100.0, 40.0, 0.0])
        vertical = sorted(
            float(line.get_xdata()[0]) for line in ax.lines if line.get_label().startswith("_bound")
        )
        assert vertical == pytest.approx(sorted([bound.lateral, bound.forward]))
    finally:
        plt.close(fig)


# --- the command line -------------------------------------------------------------------


def biped_args(artifacts: list[Path], out: Path, *extra: str, runs: int = 2) -> list[str]:
    return [
        "campaign",
        *map(str, artifacts),
        "--plant",
        "biped",
        "--runs",
        str(runs),
        "--seed",
        "5",
        "-o",
        str(out),
        *extra,
    ]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--impulses", "2,x"], "error: --impulses: expected numbers [N·s], comma-separated"),
        (["--impulses", "2,-1"], "error: impulses must be finite and ≥ 0 [N·s]; got [2.0, -1.0]"),
        (["--impulses", "2,2"], "error: impulses must differ; got [2.0, 2.0]"),
        (["--executors", "retiming_target"], "error: unknown biped executors ['retiming_target']"),
        (
            ["--bins", "0.1"],
            "error: --bins is for the ideal plant's campaign (--plant ideal), "
            "not the biped's push campaign (--plant biped)",
        ),
        (["--dask", "local:two"], "error: --dask 'local:two': expected local:N with N ≥ 1"),
        (["--dask", "local:2", "--workers", "2"], "error: --workers is for local processes"),
        (["--workers", "0"], "error: --workers must be at least 1; got 0"),
        (["--seed", "-1"], "error: seed must be in [0, 2^63); got -1"),
    ],
)
def test_bad_biped_options_exit_2_before_anything_runs(
    tmp_path: Path, extra: list[str], message: str
) -> None:
    out = tmp_path / "out"
    result = runner.invoke(app, biped_args([tmp_path / "missing.qcp.h5"], out, *extra))
    assert result.exit_code == 2, result.output
    assert result.output.startswith(message), result.output
    assert not out.exists()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--impulses", "2"], "error: --impulses is for the biped's push campaign"),
        (["--no-model-errors"], "error: --model-errors is for the biped's push campaign"),
        (["--on-abort", "none"], "error: --on-abort is for the biped's push campaign"),
    ],
)
def test_biped_options_on_the_ideal_plant_exit_2(
    tmp_path: Path, extra: list[str], message: str
) -> None:
    args = ["campaign", str(tmp_path / "a.qcp.h5"), "--runs", "1", "--seed", "1", "-o"]
    result = runner.invoke(app, [*args, str(tmp_path / "out"), *extra])
    assert result.exit_code == 2, result.output
    assert result.output.startswith(message), result.output


def test_the_ideal_campaign_takes_one_artifact(tmp_path: Path) -> None:
    args = ["campaign", "a.qcp.h5", "b.qcp.h5", "--runs", "1", "--seed", "1", "-o"]
    result = runner.invoke(app, [*args, str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    assert result.output.startswith(
        "error: the ideal plant's campaign (--plant ideal) takes one artifact; got 2"
    ), result.output


def test_artifacts_that_do_not_compare_exit_1(
    tmp_path: Path, compiled_plans: CompiledPlans
) -> None:
    walk, sway = compiled_plans.artifact("walk-2-steps"), compiled_plans.artifact("sway")
    result = runner.invoke(app, biped_args([walk, sway], tmp_path / "a"))
    assert result.exit_code == 1, result.output
    assert result.output.startswith(
        "error: the artifacts must be one plan, or variants of one walk with the same events, "
        "to compare; got "
    ), result.output
    result = runner.invoke(app, biped_args([walk, walk], tmp_path / "b"))
    assert result.exit_code == 1, result.output
    assert result.output.startswith(
        "error: two artifacts share a column: ['stepwise:walk-2-steps', 'stepwise:walk-2-steps'] "
        "(one plan's tube kind given twice"
    ), result.output


def _stop_variants(folder: Path, names: tuple[str, str]) -> list[Path]:
    """The two-step walk stopping ahead and together (``--final-step``), compiled, named."""
    paths = []
    for name, final_step in zip(names, ("ahead", "together"), strict=True):
        text = generate_gait(GaitParameters(steps=2), name, final_step=final_step)
        paths.append(write_artifact(folder / f"{name}.qcp.h5", compile_document(parse_plan(text))))
    return paths


def test_variants_of_one_walk_compare_in_one_campaign_by_their_names(tmp_path: Path) -> None:
    ahead, together = (load(p) for p in _stop_variants(tmp_path, ("w-ahead", "w-together")))
    assert ahead.events == together.events and ahead.plan_sha256 != together.plan_sha256
    check_artifacts([ahead, together])
    assert artifact_labels([ahead, together]) == ["stepwise:w-ahead", "stepwise:w-together"]
    assert artifact_labels([ahead]) == ["stepwise"]  # a label met once keeps its name
    (tmp_path / "same").mkdir()
    same = _stop_variants(tmp_path / "same", ("w", "w"))
    result = runner.invoke(app, biped_args(same, tmp_path / "out"))
    assert result.exit_code == 1, result.output
    assert result.output.startswith(
        "error: two artifacts share a column: ['stepwise:w', 'stepwise:w']"
    ), result.output
    assert "qsp-compile gait --name" in result.output


def test_a_missing_biped_artifact_exits_1(tmp_path: Path) -> None:
    result = runner.invoke(app, biped_args([tmp_path / "missing.qcp.h5"], tmp_path / "out"))
    assert result.exit_code == 1, result.output
    assert result.output.startswith("error: "), result.output


# --- slow: a tiny campaign on the MuJoCo biped, run, resumed ----------------------------


@pytest.mark.slow
def test_a_tiny_biped_campaign_writes_records_and_a_summary_that_adds_up(
    tmp_path: Path, compiled_plans: CompiledPlans
) -> None:
    walk = compiled_plans.artifact("walk-2-steps")
    extra = ("--impulses", "4", "--executors", "retiming,fixed")
    out = tmp_path / "out"
    result = runner.invoke(app, biped_args([walk], out, *extra))
    assert result.exit_code == 0, result.output
    assert "2 runs run, 0 skipped" in result.output
    summary = json.loads((out / SUMMARY_FILE).read_text())
    records = read_records(out / RUNS_FILE, summary["campaign"], BIPED)
    assert len(records) == 2 * 1 * 2  # runs × bins × executors
    assert {(r["run"], r["executor"]) for r in records} == {
        (i, e) for i in range(2) for e in ("retiming", "fixed")
    }
    drawn = biped_trials(2, 5)
    for r in records:
        assert r["heading"] == drawn[r["run"]].heading
        assert r["impulse"] == 4.0 and r["tubes"] == "stepwise" and r["outcome"] in BIPED_OUTCOMES
        assert json.loads(r["model_error"])["mass_scale"] == drawn[r["run"]].model_error.mass_scale
        if r["outcome"] == "success":
            assert not r["fell"] and math.isnan(r["abort_time"])
            assert r["events"] == len(compiled_plans.load("walk-2-steps").events)
    # Both executors met the same push (paired).
    pushes = {(r["run"], r["heading"], r["push_time"]) for r in records}
    assert len(pushes) == 2
    for cell in summary["cells"]:
        mine = [r["outcome"] for r in records if r["executor"] == cell["executor"]]
        assert cell["n"] == 2 and cell["counts"] == {o: mine.count(o) for o in BIPED_OUTCOMES}
        assert cell["failures"] == 2 - cell["counts"]["success"]
        assert cell["aborted"] == cell["counts"]["abort, recovered"] + cell["counts"]["abort, fell"]
        assert cell["walked"] >= cell["counts"]["success"]  # a success fired every event
    assert (out / "success.png").stat().st_size > 0
    assert summary["table"] in result.output

    # Resumed: one run's rows dropped (as a kill before its commit) and run again.
    resumed = tmp_path / "resumed"
    shutil.copytree(out, resumed)
    (resumed / SUMMARY_FILE).unlink()
    with h5py.File(resumed / RUNS_FILE, "r+") as f:
        keep = [i for i, run in enumerate(f["run"][: f.attrs["rows"]]) if run == records[0]["run"]]
        assert keep == [0, 1]  # a trial's rows are appended together
        f.attrs["rows"] = 2
    again = runner.invoke(app, biped_args([walk], resumed, *extra))
    assert again.exit_code == 0, again.output
    assert "1 of 2 runs already in" in again.output and "1 runs run, 1 skipped" in again.output
    assert (resumed / SUMMARY_FILE).read_bytes() == (out / SUMMARY_FILE).read_bytes()
    # Everything on disk: nothing runs.
    third = runner.invoke(app, biped_args([walk], resumed, *extra))
    assert "0 runs run, 2 skipped" in third.output
    assert (resumed / SUMMARY_FILE).read_bytes() == (out / SUMMARY_FILE).read_bytes()
    # A smaller --runs summarizes the first runs of the same campaign: nothing runs.
    first = runner.invoke(app, biped_args([walk], resumed, *extra, runs=1))
    assert "0 runs run, 1 skipped" in first.output, first.output
    one = json.loads((resumed / SUMMARY_FILE).read_text())
    assert one["campaign"] == summary["campaign"] and one["runs"] == 1
    assert all(cell["n"] == 1 for cell in one["cells"])


@pytest.mark.slow
def test_two_variants_of_one_walk_run_side_by_side_under_the_same_pushes(tmp_path: Path) -> None:
    """The two-step walk stopping ahead and together, one campaign: a column each, paired."""
    paths = _stop_variants(tmp_path, ("w-ahead", "w-together"))
    out = tmp_path / "out"
    extra = ("--impulses", "0,2", "--executors", "retiming")
    result = runner.invoke(app, biped_args(paths, out, *extra, runs=1))
    assert result.exit_code == 0, result.output
    assert "w-ahead (stepwise:w-ahead), w-together (stepwise:w-together)" in result.output
    summary = json.loads((out / SUMMARY_FILE).read_text())
    records = read_records(out / RUNS_FILE, summary["campaign"], BIPED)
    assert sorted((r["tubes"], r["impulse"]) for r in records) == [
        (t, j) for t in ("stepwise:w-ahead", "stepwise:w-together") for j in (0.0, 2.0)
    ]
    assert len({(r["heading"], r["push_time"], r["model_error"]) for r in records}) == 1
    assert {c["tubes"] for c in summary["cells"]} == {"stepwise:w-ahead", "stepwise:w-together"}
    assert all(c["n"] == 1 for c in summary["cells"])


def test_the_summary_interpolates_per_heading_and_the_fixed_schedules_reach(
    compiled_plans: CompiledPlans,
) -> None:
    from chekhov_campaign.biped_summary import biped_summary

    qcp = compiled_plans.load("walk-2-steps")
    n = len(qcp.events)

    def run(trial: int, j: float, executor: str, outcome: str, events: int) -> BipedRunResult:
        return BipedRunResult(
            trial, j, executor, "stepwise", 90.0, 1.0, outcome, "", False,
            math.nan, math.nan, math.nan, 0, events,
        )  # fmt: skip

    results = []
    for t in range(4):
        for j, ok in ((0.0, True), (2.0, True), (4.0, t == 0)):
            results.append(run(t, j, "retiming", "success" if ok else "abort, recovered", n))
            carried = j == 0.0 or (j == 2.0 and t < 2)  # 4/4, 2/4, 0/4 carried through
            results.append(run(t, j, "fixed", "silent failure", n if carried else n - 1))
    spec = BipedSpec((0.0, 2.0, 4.0), 4, 1, ("retiming", "fixed"))
    summary = biped_summary([qcp], spec, results, "x" * 64)
    fifty = {(f["executor"], f["heading"]): f for f in summary["fifty"]}
    # 100 %, 100 %, 25 %: 50 % at 2 + (1 − 0.5) / (1 − 0.25) · 2 N·s.
    assert fifty[("retiming", 90.0)] == {
        "executor": "retiming",
        "tubes": "stepwise",
        "heading": 90.0,
        "impulse": pytest.approx(2.0 + 0.5 / 0.75 * 2.0),
        "bound": "=",
    }
    assert fifty[("fixed", 90.0)]["bound"] == "<"
    assert fifty[("retiming", 0.0)]["impulse"] is None  # no run at 0°
    walked = {(f["executor"], f["heading"]): f for f in summary["fifty_walked"]}
    assert walked[("fixed", 90.0)]["impulse"] == pytest.approx(2.0)
    cells = {(c["executor"], c["impulse"]): c for c in summary["cells"]}
    assert cells[("fixed", 2.0)]["walked"] == 2 and cells[("fixed", 2.0)]["silent"] == 4
    assert "where the share of runs carried through" in summary["table"]
    json.dumps(summary, allow_nan=False)  # JSON-ready
