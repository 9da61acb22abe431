"""Robustness campaigns: determinism, rates, re-timing against its baselines, clean aborts."""

from __future__ import annotations

import math

import pytest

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
def test_rates_are_fractions(campaign: CampaignResult) -> None:
    assert len(campaign.results) == RUNS * len(BINS) * len(EXECUTORS)
    for executor in EXECUTORS:
        for m in BINS:
            r = campaign.rates(executor, m)
            assert r.n == RUNS
            for value in (r.success, r.clean_abort, r.silent_failure):
                assert 0.0 <= value <= 1.0
            assert math.isclose(r.success + r.clean_abort + r.silent_failure, 1.0)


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
