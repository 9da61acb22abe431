"""Robustness campaigns: determinism, rates, re-timing against its baselines, clean aborts."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from chekhov_campaign import (
    EXECUTORS,
    CampaignResult,
    Outcome,
    fixed_schedule,
    judge,
    run_campaign,
    run_executor,
    run_fixed_schedule,
    trials,
)
from chekhov_campaign.executors import reference_run
from chekhov_run.dispatch.config import PRESETS
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.wiring import initial_states

BINS = (0.3, 1.0)  # [m/s]
RUNS = 6


@pytest.fixture(scope="module")
def sway(sway_qcp: QualitativeControlPlan) -> QualitativeControlPlan:
    return sway_qcp


@pytest.fixture(scope="module")
def campaign(sway: QualitativeControlPlan) -> CampaignResult:
    return run_campaign(sway, BINS, RUNS, seed=7)


@pytest.mark.slow
def test_same_seed_same_table(sway: QualitativeControlPlan, campaign: CampaignResult) -> None:
    again = run_campaign(sway, BINS, RUNS, seed=7, workers=2)  # processes change nothing
    assert again.table() == campaign.table()
    assert again.results == campaign.results
    assert "seed 7" in campaign.table()
    other = trials(sway, RUNS, seed=8)
    assert [t.start_seed for t in other] != [t.start_seed for t in trials(sway, RUNS, seed=7)]


@pytest.mark.slow
def test_every_run_is_its_trials_jump_replayed_and_judged(
    sway: QualitativeControlPlan, campaign: CampaignResult
) -> None:
    # The rates count runs wired as the design says: each trial's start state, one jump of
    # the bin's size with the trial's system, sign and time, the same for every executor
    # (paired), and the outcome the checker gives that run replayed on its own.
    assert len(campaign.results) == RUNS * len(BINS) * len(EXECUTORS)
    drawn = trials(sway, RUNS, seed=7)
    times = {}
    for r in campaign.results:
        trial = drawn[r.trial]
        assert (r.jump.system, r.jump.dy) == (trial.system, 0.0)
        assert r.jump.dyd == trial.sign * r.magnitude
        times.setdefault(r.trial, r.jump.time)
        assert r.jump.time == times[r.trial]  # every bin and executor: the same moment
    starts = {t.index: initial_states(sway, t.start_seed) for t in drawn}
    schedules = {i: fixed_schedule(sway, reference_run(sway, s)) for i, s in starts.items()}
    for r in campaign.results:
        outcome = run_executor(sway, r.executor, starts[r.trial], [r.jump], schedules[r.trial])
        assert judge(sway, outcome) == (r.outcome, r.reason), r
        assert outcome.retimings == r.retimings
    # The jumps bite: at 1 m/s the executors without re-timing lose runs, re-timing none.
    assert campaign.rates("fixed", 1.0).success < 1.0
    assert campaign.rates("retiming_target", 1.0).clean_abort > 0.0
    for m in BINS:
        counts = [r.outcome for r in campaign.results if r.executor == "fixed" and r.magnitude == m]
        assert campaign.rates("fixed", m).success == counts.count("success") / RUNS


@pytest.mark.slow
def test_retiming_at_least_as_good_as_no_retiming(campaign: CampaignResult) -> None:
    for m in BINS:
        assert campaign.rates("retiming", m).success >= campaign.rates("no_retiming", m).success
    # Paired: on no single disturbance does re-timing lose what the paper's dispatcher wins.
    assert campaign.dominance("retiming", "no_retiming") == 0
    # The dispatchers never break the plan silently on these; the fixed schedule never aborts.
    for m in BINS:
        assert campaign.rates("retiming", m).silent_failure == 0.0
        assert campaign.rates("fixed", m).clean_abort == 0.0


def test_undisturbed_runs_succeed(sway: QualitativeControlPlan) -> None:
    start = initial_states(sway, 3)
    for executor in EXECUTORS:
        outcome = run_executor(sway, executor, start, [])
        assert judge(sway, outcome) == ("success", ""), executor


def test_large_jump_is_aborted_cleanly(sway: QualitativeControlPlan) -> None:
    # +3 m/s at 0.6 s: beyond what any setpoint sequence brings back in shifted's window
    # (stepwise sections; the paper's constant ones tolerate +1.12 m/s at 0.3 s).
    jump = [StateJump("cm_y", 0.6, 0.0, 3.0)]
    start = initial_states(sway)
    for executor in ("retiming", "retiming_target", "no_retiming"):
        outcome = run_executor(sway, executor, start, jump)
        verdict, reason = judge(sway, outcome)
        assert verdict == "clean abort", (executor, reason)
        assert outcome.abort_time < 1.2  # before shifted's window closes
    fixed = run_executor(sway, "fixed", start, jump)
    verdict, reason = judge(sway, fixed)
    assert verdict == "silent failure"
    assert "shift_left ended" in reason and "outside its goal" in reason
    assert fixed.infeasible_ticks > 0


def test_fixed_schedule_replays_the_reference(sway: QualitativeControlPlan) -> None:
    start = initial_states(sway)
    reference = Dispatcher(sway, IdealPlant(start), PRESETS["target"]).run()
    schedule = fixed_schedule(sway, reference)
    outcome = run_fixed_schedule(sway, start, schedule)
    assert outcome.event_times == {e.name: e.time for e in reference.events}
    for a in reference.activities:
        t, state = outcome.end_states[a.name]
        assert t == pytest.approx(a.finish_time)
        assert state == pytest.approx(a.end_state, abs=1e-9)


def test_judge_classes(sway: QualitativeControlPlan) -> None:
    inside = {"shift_left": (1.0, (0.075, 0.0)), "shift_back": (2.0, (0.0, 0.0))}
    times = {"start": 0.0, "shifted": 1.0, "finish": 2.0}

    def outcome(**changes: object) -> Outcome:
        fields: dict[str, object] = {
            "executor": "x",
            "aborted": False,
            "abort_time": math.inf,
            "abort_message": "",
            "event_times": times,
            "end_states": inside,
        }
        fields.update(changes)
        return Outcome(**fields)  # type: ignore[arg-type]

    assert judge(sway, outcome())[0] == "success"
    outside = dict(inside, shift_left=(1.0, (0.0, 0.0)))
    assert judge(sway, outcome(end_states=outside)) == (
        "silent failure",
        "shift_left ended at 1 s 60 mm outside its goal",
    )
    # shifted after its window [0.5, 1.2] s.
    late = dict(times, shifted=1.3)
    assert "late" in judge(sway, outcome(event_times=late))[1]
    # An abort before the violation is clean; the violation at or before it is not.
    partial = {"start": 0.0, "shifted": 1.0}
    ends = {"shift_left": inside["shift_left"]}
    aborted = outcome(
        aborted=True, abort_time=1.5, abort_message="m", event_times=partial, end_states=ends
    )
    assert judge(sway, aborted) == ("clean abort", "m")
    bad = outcome(
        aborted=True,
        abort_time=1.5,
        abort_message="m",
        event_times=partial,
        end_states={"shift_left": outside["shift_left"]},
    )
    assert judge(sway, bad)[0] == "silent failure"


def test_bad_arguments(sway: QualitativeControlPlan) -> None:
    with pytest.raises(ValueError, match="kind"):
        run_campaign(sway, BINS, 1, kind="torque")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown executors"):
        run_campaign(sway, BINS, 1, executors=("magic",))


def test_wilson_interval_matches_published_values() -> None:
    from chekhov_campaign import wilson_interval

    # Newcombe (1998), Table I: 81/263 -> 0.2553-0.3662; 0/10 -> 0-0.2775; 10/10 -> 0.7225-1.
    assert wilson_interval(81, 263) == pytest.approx((0.2553, 0.3662), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)


# --- qcp-run campaign: registered by entry point, options checked per campaign ----------

IDEAL_ARGS = ["--runs", "1", "--seed", "1"]
BIPED_ARGS = [*IDEAL_ARGS, "--plant", "biped"]
KICK_ARGS = [*BIPED_ARGS, "--ball"]
IDEAL_NAME = "the ideal plant's campaign (--plant ideal)"
BIPED_NAME = "the biped's push campaign (--plant biped)"
KICK_NAME = "the kick campaign (--plant biped --ball)"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([*BIPED_ARGS, "--bins", "0.1"], f"--bins is for {IDEAL_NAME}, not {BIPED_NAME}"),
        ([*KICK_ARGS, "--bins", "0.1"], f"--bins is for {IDEAL_NAME}, not {KICK_NAME}"),
        ([*BIPED_ARGS, "--kind", "velocity"], f"--kind is for {IDEAL_NAME}, not {BIPED_NAME}"),
        ([*IDEAL_ARGS, "--impulses", "2"], f"--impulses is for {BIPED_NAME}, not {IDEAL_NAME}"),
        ([*KICK_ARGS, "--impulses", "2"], f"--impulses is for {BIPED_NAME}, not {KICK_NAME}"),
        (
            [*IDEAL_ARGS, "--no-model-errors"],
            f"--model-errors is for {BIPED_NAME} and {KICK_NAME}, not {IDEAL_NAME}",
        ),
        (
            [*IDEAL_ARGS, "--on-abort", "stand"],
            f"--on-abort is for {BIPED_NAME} and {KICK_NAME}, not {IDEAL_NAME}",
        ),
        (
            [*IDEAL_ARGS, "--outside-runs", "2"],
            f"--outside-runs is for {KICK_NAME}, not {IDEAL_NAME}",
        ),
        (
            [*BIPED_ARGS, "--outside-runs", "2"],
            f"--outside-runs is for {KICK_NAME}, not {BIPED_NAME}",
        ),
        ([*IDEAL_ARGS, "--ball"], "--ball needs --plant biped"),
    ],
)
def test_an_option_of_another_campaign_exits_2_naming_it_and_the_campaign(
    tmp_path: Path, args: list[str], message: str
) -> None:
    from chekhov_run.cli import app

    out = tmp_path / "out"
    result = CliRunner().invoke(
        app, ["campaign", str(tmp_path / "a.qcp.h5"), *args, "-o", str(out)]
    )
    assert result.exit_code == 2, result.output
    assert result.output == f"error: {message}\n"  # one line, no traceback
    assert not out.exists()


def test_options_of_every_campaign_are_taken_by_each(tmp_path: Path) -> None:
    # --executors, --workers and --dask are every campaign's: with a missing artifact the
    # command line passes and the load fails (exit 1), for the three campaigns.
    from chekhov_run.cli import app

    shared = ["--workers", "2", "--executors", "retiming"]
    for args in (IDEAL_ARGS, BIPED_ARGS, KICK_ARGS):
        missing = str(tmp_path / "missing.qcp.h5")
        line = ["campaign", missing, *args, *shared, "-o", str(tmp_path / "o")]
        result = CliRunner().invoke(app, line)
        assert result.exit_code == 1, (args, result.output)
        assert result.output.startswith("error: ") and "missing.qcp.h5" in result.output


def test_qcp_run_campaign_is_the_registered_command_and_the_runtime_names_no_campaign() -> None:
    from importlib.metadata import entry_points

    from chekhov_campaign.cli import campaign_command

    (entry,) = [e for e in entry_points(group="chekhov_run.commands") if e.name == "campaign"]
    assert entry.load() is campaign_command
    runtime = Path(__file__).resolve().parent.parent / "chekhov_run"
    naming = [p for p in runtime.rglob("*.py") if "chekhov_campaign" in p.read_text()]
    assert naming == []
    # python -m chekhov_run finds it through the installed metadata, as qcp-run does.
    help_text = subprocess.run(
        [sys.executable, "-m", "chekhov_run", "campaign", "--help"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "--outside-runs" in help_text and "Exit codes: 0 done" in help_text


# --- the hash rule: one for the three campaigns ------------------------------------------


def test_one_hash_rule_same_spec_same_hash_a_count_no_other_field_changes_it(
    sway: QualitativeControlPlan,
) -> None:
    from dataclasses import replace

    from chekhov_campaign.biped import BipedSpec
    from chekhov_campaign.biped_campaign import BipedCampaign
    from chekhov_campaign.campaign import campaign_hash, spec_key
    from chekhov_campaign.ideal import IdealCampaign, IdealSpec
    from chekhov_campaign.kick import KickSpec
    from chekhov_campaign.kick_campaign import KickCampaign

    cases: list[tuple[Any, Any, list[dict[str, Any]], list[dict[str, Any]]]] = [
        (
            lambda spec: IdealCampaign(sway, spec),
            IdealSpec((0.1, 0.2), 5, 3),
            [{"runs": 50}],
            [{"magnitudes": (0.1,)}, {"seed": 4}, {"kind": "position"}, {"executors": ("fixed",)}],
        ),
        (
            lambda spec: BipedCampaign((sway,), spec),
            BipedSpec((0.0, 2.0), 5, 3),
            [{"runs": 50}],
            [{"impulses": (2.0,)}, {"seed": 4}, {"model_errors": False}, {"on_abort": "none"}],
        ),
        (
            lambda spec: KickCampaign(sway, spec),
            KickSpec(5, 2, 3),
            [{"runs": 50}, {"outside_runs": 0}, {"bins": 3}],
            [{"seed": 4}, {"executors": ("retiming",)}, {"outside_margin": 0.3}],
        ),
    ]
    hashes = set()
    for build, spec, same, other in cases:
        name = campaign_hash(build(spec))
        assert campaign_hash(build(replace(spec))) == name  # same spec, same hash
        for change in same:  # the counts (and the kick's summary bins): the same campaign
            assert campaign_hash(build(replace(spec, **change))) == name, change
        for change in other:  # a field that changes what a run does: another campaign
            assert campaign_hash(build(replace(spec, **change))) != name, change
        assert "runs" not in spec_key(spec)
        hashes.add(name)
    assert len(hashes) == 3  # the plant is in the key
