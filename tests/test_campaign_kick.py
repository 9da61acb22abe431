"""Kick campaigns: seeded draws inside and outside the ball's window, the summary, a stored run."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import h5py
import pytest
from typer.testing import CliRunner

from chekhov_campaign.biped import BIPED_OUTCOMES
from chekhov_campaign.campaign import campaign_hash
from chekhov_campaign.kick import KickRunResult, KickSpec, arrival_window, kick_trials
from chekhov_campaign.kick_campaign import KICK, KickCampaign
from chekhov_campaign.kick_summary import arrival_bins, kick_cell, kick_figure, kick_summary
from chekhov_campaign.store import RUNS_FILE, SUMMARY_FILE, run_stored_campaign
from chekhov_campaign.table import read_records
from chekhov_run.cli import app
from chekhov_run.exceptions import CampaignError
from chekhov_run.io.artifact import ContingentLink
from chekhov_run.plants.biped.model_errors import ModelError
from tests.conftest import CompiledPlans

runner = CliRunner()
WINDOW = (2.352, 3.248)  # [s] plans/walk-and-kick.yaml's start ⇒ ball_arrives


def _plan(links: tuple[ContingentLink, ...] = ()) -> Any:
    """A stand-in for the kick plan: what the draws and the summary read of it."""
    if not links:
        links = (
            ContingentLink(18, "start", "ball_arrives", *WINDOW, 2.3, 0.01, "p"),
        )  # fmt: skip
    return SimpleNamespace(
        plan_name="walk-and-kick",
        plan_sha256="0" * 64,
        tube_kind="stepwise",
        events=["start", "kick", "ball_arrives"],
        contingent=links,
    )


# --- the draws --------------------------------------------------------------------------


def test_the_window_is_read_from_the_contingent_link() -> None:
    assert arrival_window(_plan()) == WINDOW


def test_a_plan_without_the_ball_link_names_its_links() -> None:
    other = (ContingentLink(0, "start", "gust", 1.0, 2.0, math.nan, math.nan, None),)
    with pytest.raises(CampaignError) as info:
        arrival_window(_plan(other))
    assert str(info.value) == (
        "plan 'walk-and-kick' has no contingent link start ⇒ ball_arrives (its links: "
        "start ⇒ gust); a kick campaign needs a kick plan (qsp-compile gait --kick)"
    )


def test_the_draws_are_seeded_per_trial_and_the_same_without_model_errors() -> None:
    drawn = kick_trials(20, 7, WINDOW)
    assert drawn == kick_trials(20, 7, WINDOW)
    assert drawn[:5] == kick_trials(5, 7, WINDOW)  # trial i: SeedSequence([7, i]) alone
    assert drawn != kick_trials(20, 8, WINDOW)
    assert all(isinstance(t.model_error, ModelError) for t in drawn)
    nominal = kick_trials(20, 7, WINDOW, model_errors=False)
    assert [(t.arrival, t.lateral_offset) for t in nominal] == [
        (t.arrival, t.lateral_offset) for t in drawn
    ]
    assert all(t.model_error is None for t in nominal)


def test_inside_arrivals_cover_the_window_and_offsets_stay_within_3_cm() -> None:
    drawn = kick_trials(400, 1, WINDOW, model_errors=False)
    arrivals = [t.arrival for t in drawn]
    assert all(WINDOW[0] <= a <= WINDOW[1] for a in arrivals)
    assert min(arrivals) < WINDOW[0] + 0.02 and max(arrivals) > WINDOW[1] - 0.02
    offsets = [t.lateral_offset for t in drawn]
    assert all(-0.03 <= y <= 0.03 for y in offsets)
    assert min(offsets) < -0.025 and max(offsets) > 0.025
    assert {t.set for t in drawn} == {"inside"}


def test_outside_arrivals_lie_within_0_4_s_of_the_window_on_both_sides_never_in_it() -> None:
    drawn = kick_trials(400, 1, WINDOW, "outside", model_errors=False)
    early = [t.arrival for t in drawn if t.arrival < WINDOW[0]]
    late = [t.arrival for t in drawn if t.arrival > WINDOW[1]]
    assert len(early) + len(late) == 400
    assert 150 < len(early) < 250
    assert all(WINDOW[0] - 0.4 <= a < WINDOW[0] for a in early)
    assert all(WINDOW[1] < a <= WINDOW[1] + 0.4 for a in late)
    assert {t.set for t in drawn} == {"outside"}
    inside = kick_trials(20, 1, WINDOW, model_errors=False)
    assert [t.arrival for t in drawn[:20]] != [t.arrival for t in inside]  # its own stream


def test_an_unknown_set_is_refused() -> None:
    with pytest.raises(ValueError, match="the set must be inside or outside; got 'near'"):
        kick_trials(1, 1, WINDOW, "near")  # type: ignore[arg-type]


def kick_campaign_hash(plan: Any, spec: KickSpec) -> str:
    return campaign_hash(KickCampaign(plan, spec))


def test_the_hash_ignores_the_counts_and_the_bins_but_not_the_seed() -> None:
    plan = _plan()
    a = kick_campaign_hash(plan, KickSpec(runs=30, outside_runs=20, seed=1, on_abort="stand"))
    assert a == kick_campaign_hash(
        plan, KickSpec(runs=2, outside_runs=0, seed=1, bins=3, on_abort="stand")
    )
    assert a != kick_campaign_hash(
        plan, KickSpec(runs=30, outside_runs=20, seed=2, on_abort="stand")
    )
    assert a != kick_campaign_hash(
        plan,
        KickSpec(runs=30, outside_runs=20, seed=1, executors=("retiming",), on_abort="stand"),
    )
    assert a != kick_campaign_hash(
        plan, KickSpec(runs=30, outside_runs=20, seed=1, on_abort="none")
    )
    assert a != kick_campaign_hash(
        plan, KickSpec(runs=30, outside_runs=20, seed=1, lateral_offset=0.02, on_abort="stand")
    )
    # (stand was the default when those folders were written; step is now)
    assert a != kick_campaign_hash(plan, KickSpec(runs=30, outside_runs=20, seed=1))
    # The key the kick campaigns were named by before the one hash rule, written out: the
    # same hash, so their folders still resume.
    key = {
        "plant": "biped+ball",
        "artifact": ["0" * 64, "stepwise"],
        "executors": ["retiming", "no_retiming", "fixed"],
        "seed": 1,
        "model_errors": True,
        "on_abort": "stand",
        "lateral_offset": (0.03).hex(),
        "outside_margin": (0.4).hex(),
    }
    assert a == hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (KickSpec(0, 0, 1), "runs must be at least 1 and outside runs at least 0; got 0 and 0"),
        (KickSpec(1, 0, -1), r"seed must be in \[0, 2\^63\); got -1"),
        (
            KickSpec(1, 0, 1, executors=("greedy",)),
            r"unknown kick executors \['greedy'\]; available: retiming, no_retiming, fixed",
        ),
        (KickSpec(1, 0, 1, on_abort="sit"), "on_abort must be step, stand or none; got 'sit'"),
        (KickSpec(1, 0, 1, outside_margin=0.0), r"outside_margin must be > 0 \[s\]; got 0.0"),
    ],
)
def test_bad_options_are_named(spec: KickSpec, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        spec.check()


# --- the summary ------------------------------------------------------------------------


def _result(
    trial: int, which: str, executor: str, arrival: float, outcome: str, kicked: bool
) -> KickRunResult:
    fell = outcome in ("abort, fell", "fell, no abort")
    aborted = outcome.startswith("abort")
    return KickRunResult(
        trial=trial,
        set=which,
        executor=executor,
        arrival=arrival,
        lateral_offset=0.0,
        outcome=outcome,
        reason="",
        kicked=kicked,
        ball_speed=2.5 if kicked else math.nan,
        ball_direction=10.0 if kicked else math.nan,
        ball_arrival=arrival,
        kick_time=arrival if kicked else math.nan,
        fell=fell,
        fall_time=4.0 if fell else math.nan,
        abort_time=1.0 if aborted else math.nan,
        abort_lead=3.0 if aborted and fell else math.nan,
        retimings=0,
        events=13,
    )


def test_the_bins_cut_the_window_in_equal_parts_then_early_and_late() -> None:
    bins = arrival_bins(WINDOW, 4, 0.4)
    assert [b["name"] for b in bins] == [
        "2.352–2.576", "2.576–2.800", "2.800–3.024", "3.024–3.248", "early", "late",
    ]  # fmt: skip
    assert bins[0]["lo"] == WINDOW[0] and bins[3]["hi"] == WINDOW[1]
    assert (bins[4]["lo"], bins[5]["hi"]) == pytest.approx((1.952, 3.648))


def test_a_cell_counts_kicks_successes_and_clean_aborts_with_intervals() -> None:
    rows = [
        _result(0, "inside", "retiming", 2.5, "success", True),
        _result(1, "inside", "retiming", 2.6, "abort, recovered", True),
        _result(2, "inside", "retiming", 2.7, "abort, fell", False),
        _result(3, "inside", "retiming", 2.8, "fell, no abort", False),
    ]
    cell = kick_cell(rows, 13)
    assert cell["n"] == 4
    assert cell["walked"] == 2  # every event fired (13) and no fall
    assert sum(cell["counts"].values()) == 4 and set(cell["counts"]) == set(BIPED_OUTCOMES)
    assert cell["kicked"]["count"] == 2 and cell["kicked"]["rate"] == 0.5
    lo, hi = cell["kicked"]["interval"]
    assert lo < 0.5 < hi
    assert (cell["success"]["count"], cell["clean_abort"]["count"], cell["stood"]["count"]) == (
        1, 2, 1,
    )  # fmt: skip
    assert (cell["fell"], cell["silent"], cell["abort_lead"], cell["ball_speed"]) == (
        2,
        1,
        3.0,
        2.5,
    )
    empty = kick_cell([])
    assert empty["kicked"] == {"count": 0, "rate": None, "interval": [None, None]}


def test_the_summary_puts_each_run_in_one_bin_and_the_figure_draws_every_cell() -> None:
    results = [
        _result(0, "inside", "retiming", WINDOW[0], "success", True),
        _result(1, "inside", "retiming", WINDOW[1], "success", True),  # the last bin's end
        _result(2, "inside", "retiming", 2.9, "abort, recovered", False),
        _result(0, "outside", "retiming", 2.0, "abort, recovered", False),
        _result(1, "outside", "retiming", 3.5, "abort, fell", False),
        _result(0, "inside", "fixed", WINDOW[0], "silent failure", False),
    ]
    spec = KickSpec(runs=3, outside_runs=2, seed=5, executors=("retiming", "fixed"))
    summary = kick_summary(_plan(), spec, results, "c" * 64)
    json.dumps(summary, allow_nan=False)
    cells = {(c["executor"], c["bin"]): c for c in summary["cells"]}
    assert sum(c["n"] for c in summary["cells"]) == len(results)
    assert cells[("retiming", "2.352–2.531")]["n"] == 1
    assert cells[("retiming", "3.069–3.248")]["n"] == 1
    assert cells[("retiming", "early")]["stood"]["count"] == 1
    assert cells[("retiming", "late")]["clean_abort"]["count"] == 1
    sets = {(s["executor"], s["set"]): s for s in summary["sets"]}
    assert sets[("retiming", "inside")]["kicked"]["count"] == 2
    assert sets[("retiming", "outside")]["n"] == 2 and sets[("fixed", "outside")]["n"] == 0
    assert "retiming     all outside     2" in summary["table"]
    fig = kick_figure(summary)
    import matplotlib.pyplot as plt

    top, bottom = fig.axes
    drawn = {c.get_label(): len(c.lines[0].get_xdata()) for c in top.containers}
    # retiming: 3 inside bins with runs and both outside bands; fixed: one bin.
    assert drawn == {"retiming": 5, "fixed": 1}
    plt.close(fig)


def test_the_figure_draws_rates_of_0_and_100_percent_over_many_runs() -> None:
    results = [_result(i, "inside", "retiming", 2.5, "success", True) for i in range(30)]
    results += [_result(i, "outside", "retiming", 2.0, "abort, recovered", False) for i in range(7)]
    spec = KickSpec(runs=30, outside_runs=7, seed=5, executors=("retiming",))
    fig = kick_figure(kick_summary(_plan(), spec, results, "c" * 64))
    import matplotlib.pyplot as plt

    (kicked,) = fig.axes[0].containers
    assert list(kicked.lines[0].get_ydata()) == [100.0, 0.0]
    plt.close(fig)


# --- a stored campaign on the biped -----------------------------------------------------


@pytest.mark.slow
def test_a_two_trial_campaign_writes_its_runs_and_a_summary_that_adds_up_then_resumes(
    compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    qcp = compiled_plans.load("walk-and-kick")
    assert arrival_window(qcp) == WINDOW
    spec = KickSpec(runs=1, outside_runs=1, seed=20261216, executors=("retiming", "fixed"))
    stored = run_stored_campaign(KickCampaign(qcp, spec), tmp_path)
    assert (stored.ran, stored.skipped) == (2, 0)
    rows = read_records(tmp_path / RUNS_FILE, stored.campaign, KICK)
    assert sorted((r["set"], r["run"], r["executor"]) for r in rows) == [
        ("inside", 0, "fixed"), ("inside", 0, "retiming"),
        ("outside", 0, "fixed"), ("outside", 0, "retiming"),
    ]  # fmt: skip
    with h5py.File(tmp_path / RUNS_FILE) as f:
        assert int(f.attrs["rows"]) == 4
    summary = json.loads((tmp_path / SUMMARY_FILE).read_text())
    assert summary == stored.summary
    for s in summary["sets"]:  # the rows on disk, counted per executor and set
        mine = [r for r in rows if (r["executor"], r["set"]) == (s["executor"], s["set"])]
        assert s["n"] == len(mine) == 1
        assert s["counts"] == {o: [r["outcome"] for r in mine].count(o) for o in BIPED_OUTCOMES}
        assert s["kicked"]["count"] == sum(r["kicked"] for r in mine)
    assert sum(c["n"] for c in summary["cells"]) == 4
    outside = next(r for r in stored.results if r.set == "outside" and r.executor == "retiming")
    assert outside.outcome in ("abort, recovered", "abort, fell")  # refused, never silent
    assert "ball_arrives" in outside.reason
    assert stored.plot_path.stat().st_size > 0
    again = run_stored_campaign(KickCampaign(qcp, spec), tmp_path)
    assert (again.ran, again.skipped) == (0, 2)
    assert again.summary == summary


# --- the command line -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--ball"], "error: --ball needs --plant biped"),
        (["--plant", "biped", "--outside-runs", "3"], "error: --outside-runs is for the kick "
         "campaign (--plant biped --ball), not the biped's push campaign (--plant biped)"),
        (["--plant", "biped", "--ball", "--impulses", "2"], "error: --impulses is for the "
         "biped's push campaign (--plant biped), not the kick campaign (--plant biped --ball)"),
        (["--plant", "biped", "--ball", "--outside-runs", "-1"], "error: runs must be at "
         "least 1 and outside runs at least 0; got 1 and -1"),
        (["--plant", "biped", "--ball", "--executors", "greedy"], "error: unknown kick "
         "executors ['greedy']; available: retiming, no_retiming, fixed"),
    ],
)  # fmt: skip
def test_bad_kick_campaign_options_exit_2_before_anything_runs(
    tmp_path: Path, extra: list[str], message: str
) -> None:
    out = tmp_path / "out"
    args = ["campaign", str(tmp_path / "missing.qcp.h5"), "--runs", "1", "--seed", "1", "-o"]
    result = runner.invoke(app, [*args, str(out), *extra])
    assert result.exit_code == 2, result.output
    assert result.output.startswith(message), result.output
    assert not out.exists()


@pytest.mark.slow
def test_qcp_run_campaign_ball_runs_the_kick_campaign(
    compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    artifact = str(compiled_plans.artifact("walk-and-kick"))
    args = ["campaign", artifact, "--plant", "biped", "--ball", "--runs", "1"]
    args += ["--outside-runs", "1", "--seed", "3", "--executors", "retiming", "-o", str(tmp_path)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "retiming     all inside      1" in result.output
    assert "retiming     all outside     1" in result.output
    assert "2 trials run, 0 skipped (already on disk)" in result.output
    summary = json.loads((tmp_path / SUMMARY_FILE).read_text())
    assert (summary["runs"], summary["outside_runs"], summary["executors"]) == (1, 1, ["retiming"])
