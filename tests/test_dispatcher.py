"""The dispatcher on the ideal plant: events in their windows, re-solves, re-timing, aborts."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import CompiledPlans

from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump, jump_schedule
from chekhov_run.dispatch.records import RunReport
from chekhov_run.exceptions import DispatchError
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.io.runlog import read_log, summarize, write_log, write_report
from chekhov_run.plants.base import Support
from chekhov_run.plants.biped.support import support_for
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.wiring import initial_states


@pytest.fixture(scope="module")
def plans(compiled_plans: CompiledPlans) -> dict[str, QualitativeControlPlan]:
    names = ("sway", "walk-2-steps", "timing-only", "one-activity")
    return {name: compiled_plans.load(name) for name in names}


@pytest.fixture(scope="module")
def paper(constant_plans: CompiledPlans) -> dict[str, QualitativeControlPlan]:
    """The plans with the paper's constant-setpoint sections (``--tubes constant``)."""
    return {name: constant_plans.load(name) for name in ("sway", "walk-2-steps")}


def dispatch(
    qcp: QualitativeControlPlan,
    jumps: list[StateJump] | None = None,
    seed: int | None = None,
    **options: object,
) -> tuple[RunReport, Dispatcher]:
    """Dispatch on the ideal plant; ``options`` are :class:`DispatchConfig` fields."""
    plant = IdealPlant(initial_states(qcp, seed) or {"none": (0.0, 0.0)})
    dispatcher = Dispatcher(qcp, plant, DispatchConfig(**options))  # type: ignore[arg-type]
    return dispatcher.run(before_tick=jump_schedule(jumps or [])), dispatcher


def assert_schedule_is_consistent(qcp: QualitativeControlPlan, report: RunReport) -> None:
    """Every fired event lies in its window, and no constraint of the network is violated."""
    times = {e.name: e.time for e in report.events}
    for e in report.events:
        lb, ub = e.window
        assert lb - 1e-9 <= e.time <= ub + 1e-9, e
    for a, b, w in qcp.dispatchable_edges:
        if a in times and b in times:
            assert times[b] - times[a] <= w + 1e-9, (a, b, w, times)
    names = list(times)
    for a in names:
        for b in names:
            bound = qcp.window(a, b)[1]
            assert times[b] - times[a] <= bound + 1e-9, (a, b, bound)


def assert_absorbed(qcp: QualitativeControlPlan, report: RunReport, jumps: list[StateJump]) -> None:
    """The run fired every event, applied every jump due before its end, met the plan."""
    from chekhov_run.core.geometry import halfplanes, margin

    assert report.succeeded, report.abort
    assert [e.name for e in report.events] == qcp.events
    due = sorted((j for j in jumps if j.time <= report.time + 1e-9), key=lambda j: j.time)
    assert [(j.system, j.dy, j.dyd) for j in report.disturbances] == [
        (j.system, j.dy, j.dyd) for j in due
    ]
    assert_schedule_is_consistent(qcp, report)
    for a in report.activities:
        goal = halfplanes(qcp.activities[a.name].goal)
        assert margin(*goal, np.array(a.end_state)) >= -1e-7, (a.name, a.end_state)


def test_sway_succeeds_with_events_in_their_windows(
    plans: dict[str, QualitativeControlPlan],
) -> None:
    qcp = plans["sway"]
    report, _ = dispatch(qcp)
    assert report.status == "succeeded", report.abort
    assert [e.name for e in report.events] == ["start", "shifted", "finish"]
    assert report.event_time("start") == 0.0
    assert_schedule_is_consistent(qcp, report)
    for e in report.events:
        lo, hi = e.static_window
        assert lo - 1e-9 <= e.time <= hi + 1e-9
    assert not report.retimings and not any(e.forced for e in report.events)
    # Each activity ends in its goal; shift_back's end state is the plan's final goal.
    end = report.activity("shift_back").end_state
    assert abs(end[0]) <= 0.01 and abs(end[1]) <= 0.02
    assert report.qp_solves == 2  # one per activity: the ideal plant follows the prediction


def test_initialisation_picks_the_largest_margin_duration(
    plans: dict[str, QualitativeControlPlan],
) -> None:
    qcp = plans["sway"]
    report, d = dispatch(qcp)
    left = report.activity("shift_left")
    a = qcp.activities["shift_left"]
    x0 = np.array(left.start_state)
    # Brute force over every admissible (tube, duration) of shift_left's finish window.
    best = -math.inf
    start = qcp.events[0]
    first_lo, first_hi = qcp.window(start, "shifted")  # the compiled windows, either tube kind
    end_lo, end_hi = qcp.window(start, "finish")
    lo, hi = qcp.window("shifted", "finish")
    for tube in range(a.n_tubes):
        for k in range(a.step(round(first_lo, 6)), a.step(round(min(first_hi, 1.5), 6)) + 1):
            j = a.serves[a.serves[:, 0] == tube, 2] * a.control_period  # successor [s]
            end = k * a.control_period + j  # t(finish)
            fits = (
                (end >= end_lo - 1e-9)
                & (end <= end_hi + 1e-9)
                & (j >= lo - 1e-9)
                & (j <= hi + 1e-9)
            )
            if not np.any(fits):
                continue
            margin = d.running("shift_left").sections.margin(tube, k, x0)
            best = max(best, margin)
    assert left.initial_margin == pytest.approx(best, abs=1e-12)
    assert first_lo - 1e-9 <= left.initial_duration <= first_hi + 1e-9


def test_tolerated_disturbance_is_absorbed_by_a_new_setpoint(
    paper: dict[str, QualitativeControlPlan],
) -> None:
    qcp = paper["sway"]
    report, _ = dispatch(qcp, [StateJump("cm_y", 0.3, 0.0, 1.0)])
    assert report.status == "succeeded", report.abort
    assert report.disturbances == (StateJump("cm_y", 0.3, 0.0, 1.0),)
    assert report.retimings == ()
    assert report.activity("shift_left").qp_solves == 2  # the start, then after the jump
    assert_schedule_is_consistent(qcp, report)


def test_disturbance_outside_the_section_is_retimed(
    paper: dict[str, QualitativeControlPlan],
) -> None:
    qcp = paper["sway"]
    report, _ = dispatch(qcp, [StateJump("cm_y", 0.7, 0.0, 0.6)])
    assert report.status == "succeeded", report.abort
    assert len(report.retimings) == 1
    r = report.retimings[0]
    assert (r.event, r.cause, r.reason) == ("shifted", "shift_left", "left section")
    assert r.time == pytest.approx(0.7)
    assert r.old == pytest.approx(1.2) and 0.7 < r.new < 1.2
    assert r.margin < 0  # outside the old section, by its margin
    assert report.activity("shift_left").retimings == 1
    assert_schedule_is_consistent(qcp, report)


def test_too_large_disturbance_aborts_naming_the_activity(
    paper: dict[str, QualitativeControlPlan],
) -> None:
    qcp = paper["sway"]
    report, d = dispatch(qcp, [StateJump("cm_y", 0.3, 0.0, -1.0)])
    assert report.status == "aborted"
    abort = report.abort
    assert abort is not None
    assert (abort.activity, abort.event, abort.time) == ("shift_left", "shifted", 0.3)
    assert abort.margin < 0
    assert abort.state[1] < -0.8
    assert abort.message == (
        "no finish time of shifted in [0.7, 1.2] s has cross sections containing the state of "
        f"shift_left (best margin of shift_left: {abort.margin * 1e3:.3g} mm)"
    )
    assert [e.name for e in report.events] == ["start"]
    assert "ABORTED" in summarize(report)


@pytest.mark.parametrize("seed", range(12))
def test_greedy_events_absorb_small_jumps_and_meet_the_plan(
    seed: int, plans: dict[str, QualitativeControlPlan]
) -> None:
    qcp = plans["sway"]
    rng = np.random.default_rng(seed)
    jumps = [
        StateJump("cm_y", float(t), float(dy), float(dyd))
        for t, dy, dyd in zip(
            rng.uniform(0.0, 2.5, 3), rng.normal(0, 0.01, 3), rng.normal(0, 0.2, 3), strict=True
        )
    ]
    report, _ = dispatch(qcp, jumps, seed=seed)
    # Jumps of 1 cm and 0.2 m/s (1 σ) are within what greedy firing and re-timing absorb:
    # every run meets the plan (a run that aborts, or fires an event late, fails).
    assert_absorbed(qcp, report, jumps)


def test_two_step_walk_succeeds_with_synchronised_events(
    plans: dict[str, QualitativeControlPlan],
) -> None:
    qcp = plans["walk-2-steps"]
    report, _ = dispatch(qcp, seed=3)
    assert report.status == "succeeded", report.abort
    assert [e.name for e in report.events] == qcp.events
    assert_schedule_is_consistent(qcp, report)
    # The activities finishing at one event all finish at its time.
    for a in report.activities:
        assert a.finish_time == pytest.approx(report.event_time(qcp.activities[a.name].finish))


class RecordingPlant(IdealPlant):
    """The ideal plant, remembering the support modes it was commanded."""

    def __init__(self, initial: dict[str, tuple[float, float]]) -> None:
        super().__init__(initial)
        self.supports: list[tuple[float, Support]] = []

    def set_support(self, support: Support) -> None:
        self.supports.append((self.time, support))
        super().set_support(support)


def test_support_follows_the_swinging_foot(plans: dict[str, QualitativeControlPlan]) -> None:
    qcp = plans["walk-2-steps"]
    plant = RecordingPlant(initial_states(qcp))
    report = Dispatcher(qcp, plant).run()
    assert report.succeeded, report.abort
    modes = [mode for _, mode in plant.supports]
    assert modes == ["double", "left", "double", "right", "double"]
    times = [t for t, _ in plant.supports]
    assert times[1] == pytest.approx(report.event_time("lift_off_1"))
    assert times[2] == pytest.approx(report.event_time("touchdown_1"))


def test_support_for_names_the_stance_foot() -> None:
    assert support_for(["cm_y", "right_foot_z"]) == "left"
    assert support_for(["left_foot_x"]) == "right"
    assert support_for(["cm_y"]) == "double"
    assert support_for(["left_foot_x", "right_foot_x"]) == "double"


def test_timing_only_plan_fires_every_event_at_its_earliest(
    plans: dict[str, QualitativeControlPlan],
) -> None:
    qcp = plans["timing-only"]
    plant = IdealPlant({})
    report = Dispatcher(qcp, plant).run()
    assert report.succeeded
    start = qcp.events[0]
    for e in report.events:
        assert e.time == pytest.approx(max(0.0, qcp.window(start, e.name)[0]))
    assert_schedule_is_consistent(qcp, report)


def test_every_tick_resolves_at_each_tick(plans: dict[str, QualitativeControlPlan]) -> None:
    qcp = plans["sway"]
    report, _ = dispatch(qcp, resolve="every_tick")
    assert report.succeeded, report.abort
    assert report.qp_solves == report.ticks - 1  # every tick but the last (all fired)


def test_missing_channel_names_both_lists(plans: dict[str, QualitativeControlPlan]) -> None:
    qcp = plans["sway"]
    with pytest.raises(DispatchError) as info:
        Dispatcher(qcp, IdealPlant({"cm_x": (0.0, 0.0)}))
    assert str(info.value) == (
        "plan 'sway' drives systems the plant lacks: cm_y (channel cm_y); plan systems: "
        "cm_y; plant channels: cm_x"
    )


def test_origin_shifts_states_and_setpoints(plans: dict[str, QualitativeControlPlan]) -> None:
    qcp = plans["sway"]
    plant = IdealPlant({"cm_y": (0.5, 0.0)})
    report = Dispatcher(qcp, plant, origin={"cm_y": 0.5}).run()
    assert report.succeeded, report.abort
    assert plant.state("cm_y").y == pytest.approx(0.5 + report.activity("shift_back").end_state[0])


def test_state_jump_parse_errors() -> None:
    assert StateJump.parse("cm_y:0.4:0:-0.3") == StateJump("cm_y", 0.4, 0.0, -0.3)
    with pytest.raises(ValueError, match=r"expected SYSTEM:TIME:DY:DYD"):
        StateJump.parse("cm_y:0.4")
    with pytest.raises(ValueError, match=r"TIME, DY and DYD must be numbers"):
        StateJump.parse("cm_y:soon:0:1")


def test_log_and_report_round_trip(
    paper: dict[str, QualitativeControlPlan], tmp_path: Path
) -> None:
    qcp = paper["sway"]
    report, d = dispatch(qcp, [StateJump("cm_y", 0.7, 0.0, 0.6)])
    write_log(tmp_path / "run.h5", report, d.trace())
    write_report(tmp_path / "run.json", report)
    stored, trace = read_log(tmp_path / "run.h5")
    as_json = json.loads((tmp_path / "run.json").read_text())
    assert stored == as_json
    assert as_json["status"] == "succeeded"
    assert [e["name"] for e in as_json["events"]] == ["start", "shifted", "finish"]
    assert as_json["retimings"][0]["event"] == "shifted"
    assert as_json["events"][0]["window"] == [None, None]  # ±inf become null
    assert trace.systems == ("cm_y",)
    assert len(trace.time) == report.ticks
    assert np.allclose(np.diff(trace.time), qcp.control_period)
    # The trace sees the jump: +0.6 m/s between two ticks at 0.7 s.
    k = int(round(0.7 / qcp.control_period))
    assert trace.yd[k, 0] - trace.yd[k - 1, 0] > 0.5
    assert np.all(trace.active[: k + 1, 0] == 0)  # shift_left drives cm_y until then


def test_without_retiming_the_same_disturbance_aborts(
    paper: dict[str, QualitativeControlPlan],
) -> None:
    report, _ = dispatch(paper["sway"], [StateJump("cm_y", 0.7, 0.0, 0.6)], retime=False)
    assert report.status == "aborted"
    assert report.abort is not None
    assert report.abort.activity == "shift_left"
    assert report.abort.message.startswith("activity shift_left left its flow tube: margin -")
    assert report.abort.message.endswith("with 0.5 s left (re-timing off)")


def test_fire_at_target_keeps_the_chosen_durations(
    plans: dict[str, QualitativeControlPlan],
) -> None:
    qcp = plans["walk-2-steps"]
    report, _ = dispatch(qcp, fire="target")
    assert report.succeeded, report.abort
    assert not report.retimings
    for a in report.activities:
        assert a.duration == pytest.approx(a.initial_duration), a
    assert_schedule_is_consistent(qcp, report)


def test_with_a_terminal_margin_only_the_plans_end_fires_before_its_target(
    plans: dict[str, QualitativeControlPlan],
) -> None:
    qcp = plans["walk-2-steps"]
    target, _ = dispatch(qcp, fire="target")
    early, _ = dispatch(qcp, fire="target", terminal_margin=0.002)
    assert target.succeeded and early.succeeded, (target.abort, early.abort)
    fired = {e.name: e.time for e in target.events}
    fired_early = {e.name: e.time for e in early.events}
    last = qcp.events[-1]
    assert last == "stop" and fired_early[last] < fired[last] - 0.05  # [s] settled sooner
    for name, time in fired.items():  # every other event where the target put it
        if name != last:
            assert fired_early[name] == pytest.approx(time), name
    ending = [a for a in early.activities if qcp.activities[a.name].finish == last]
    assert ending and all(a.duration < a.initial_duration for a in ending)
    assert_schedule_is_consistent(qcp, early)


def test_packed_section_margins_match_each_polygon(
    plans: dict[str, QualitativeControlPlan],
) -> None:
    from chekhov_run.core.geometry import Sections, halfplanes

    rng = np.random.default_rng(7)
    for a in plans["walk-2-steps"].activities.values():
        sections = Sections(*a.packed_sections(), (a.n_tubes, a.n_steps + 1))
        for _ in range(20):
            tube, step = int(rng.integers(a.n_tubes)), int(rng.integers(a.n_steps + 1))
            x = rng.normal(0.0, 0.05, 2)
            poly = a.section(tube, step)
            if len(poly) < 3:
                assert sections.margin(tube, step, x) == -math.inf
                continue
            normals, offsets = halfplanes(poly)
            expected = float(np.min(offsets - normals @ x))
            assert sections.margin(tube, step, x) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_walk_absorbs_small_jumps_and_meets_the_plan(
    seed: int, plans: dict[str, QualitativeControlPlan]
) -> None:
    qcp = plans["walk-2-steps"]
    rng = np.random.default_rng(100 + seed)
    jumps = [
        StateJump(str(system), float(t), 0.0, float(dyd))
        for system, t, dyd in zip(
            rng.choice(["cm_x", "cm_y", "right_foot_z"], 4),
            rng.uniform(0.0, 3.0, 4),
            rng.normal(0.0, 0.05, 4),
            strict=True,
        )
    ]
    report, _ = dispatch(qcp, jumps, seed=seed)
    # Velocity jumps of 5 cm/s (1 σ) on the walk: absorbed, every goal reached in time.
    assert_absorbed(qcp, report, jumps)


class FallingPlant(IdealPlant):
    """The ideal plant, falling over at 0.5 s."""

    @property
    def fallen(self) -> bool:
        return self.time >= 0.5 - 1e-9


def test_a_fall_aborts_the_run(plans: dict[str, QualitativeControlPlan]) -> None:
    qcp = plans["sway"]
    report = Dispatcher(qcp, FallingPlant(initial_states(qcp))).run()
    assert report.status == "aborted"
    assert report.abort is not None
    assert (report.abort.time, report.abort.message) == (0.5, "the plant reports a fall")


@pytest.mark.parametrize("fire", ["greedy", "target"])
@pytest.mark.parametrize("seed", range(3))
def test_seeded_walk_starts_succeed_without_retiming(
    seed: int, fire: str, plans: dict[str, QualitativeControlPlan]
) -> None:
    qcp = plans["walk-2-steps"]
    report, _ = dispatch(qcp, seed=seed, fire=fire)
    assert report.succeeded, report.abort
    assert report.retimings == ()
    assert_schedule_is_consistent(qcp, report)


def test_idle_systems_start_at_rest(plans: dict[str, QualitativeControlPlan]) -> None:
    # The left foot's first activity starts at the second lift-off: drawn at rest, it
    # does not drift while the ideal plant integrates it with zero gains.
    start = initial_states(plans["walk-2-steps"], seed=2)
    assert start["left_foot_z"] == (0.0, 0.0)
    assert start["cm_y"] != (0.0, 0.0)  # drawn inside its region


def test_the_fixed_schedule_runs_in_the_dispatchers_loop(
    plans: dict[str, QualitativeControlPlan],
) -> None:
    from chekhov_run.dispatch.fixed import FixedExecutor, fixed_schedule

    qcp = plans["walk-2-steps"]
    start = initial_states(qcp, 3)
    reference = Dispatcher(qcp, IdealPlant(start), DispatchConfig(fire="target")).run()
    schedule = fixed_schedule(qcp, reference)
    # A jump the flow-tube executor answers by re-timing; the fixed schedule ignores it.
    jumps = [StateJump("cm_y", 1.5, 0.0, 0.3)]
    adaptive = Dispatcher(qcp, IdealPlant(start), DispatchConfig(fire="target"))
    assert adaptive.run(before_tick=jump_schedule(jumps)).retimings
    fixed = Dispatcher(qcp, IdealPlant(start), schedule=schedule)
    report = fixed.run(before_tick=jump_schedule(jumps))
    assert isinstance(fixed.executor, FixedExecutor)
    assert report.succeeded and report.retimings == ()
    assert [(e.name, e.time) for e in report.events] == [(e.name, e.time) for e in reference.events]
    assert report.disturbances == tuple(jumps)
    # Every activity stopped at its fixed finish, its end state recorded as it was.
    assert set(fixed.executor.end_states) == set(qcp.activities)
    for a in report.activities:
        finish = qcp.activities[a.name].finish
        assert a.finish_time == pytest.approx(schedule.ticks[finish] * qcp.control_period)
        assert fixed.executor.end_states[a.name][0] == report.event_time(finish)
