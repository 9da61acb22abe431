"""Faults at run time end in a clean abort with a complete report, never a traceback.

Injected: the setpoint solver raising or finding nothing, a NaN state from the plant, a
slow tick (overruns counted), an artifact the plant cannot drive (unknown channels,
non-finite gains). Slow (MuJoCo): the whole-body QP failing tick after tick, a stance
foot lifted off the floor.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import pytest
import qpsolvers
from conftest import CompiledPlans
from typer.testing import CliRunner

from chekhov_run.cli import app
from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.records import RunReport
from chekhov_run.exceptions import DispatchError
from chekhov_run.io.runlog import summarize, write_log, write_report
from chekhov_run.plants.base import ChannelState
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.wiring import build_plant, default_config, finish_run, initial_states

runner = CliRunner()


def ideal(qcp: Any, config: DispatchConfig | None = None) -> Dispatcher:
    return Dispatcher(qcp, IdealPlant(initial_states(qcp)), config)


# -- the setpoint QP ----------------------------------------------------------------------


def raising(*args: object, **kwargs: object) -> qpsolvers.Solution:
    raise RuntimeError("injected")


@pytest.mark.parametrize("kind", ["stepwise", "constant"])
def test_a_raising_setpoint_solver_aborts_naming_it(
    kind: str,
    compiled_plans: CompiledPlans,
    constant_plans: CompiledPlans,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    qcp = (compiled_plans if kind == "stepwise" else constant_plans).load("sway")
    monkeypatch.setattr(qpsolvers, "solve_problem", raising)
    report = ideal(qcp, DispatchConfig(solver="daqp")).run()
    assert report.status == "aborted"
    assert report.abort is not None
    assert report.abort.message == (
        "activity shift_left: the setpoint QP failed with 1.2 s left: "
        "the daqp solver raised RuntimeError: injected"
    )
    assert (report.abort.time, report.abort.activity, report.abort.event) == (
        0.0,
        "shift_left",
        "shifted",
    )
    assert report.abort.margin > 0.0  # the state was fine: the solver was not


def not_found(problem: qpsolvers.Problem, solver: str, **kwargs: object) -> qpsolvers.Solution:
    solution = qpsolvers.Solution(problem)
    solution.found = False
    return solution


def test_a_setpoint_solver_finding_nothing_leaves_the_per_tick_law_in_charge(
    sway_qcp: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Stepwise sections: no constant setpoint found means "unreachable", and the per-tick
    # law steers by the deepest input (its documented fallback); the run still succeeds.
    monkeypatch.setattr(qpsolvers, "solve_problem", not_found)
    report = ideal(sway_qcp, DispatchConfig(solver="daqp")).run()
    assert report.succeeded, report.abort
    assert [a.qp_solves for a in report.activities] == [1, 1]  # not asked again


def test_a_setpoint_solver_finding_nothing_on_constant_sections_retimes_then_aborts(
    constant_plans: CompiledPlans, monkeypatch: pytest.MonkeyPatch
) -> None:
    qcp = constant_plans.load("sway")
    monkeypatch.setattr(qpsolvers, "solve_problem", not_found)
    report = ideal(qcp, DispatchConfig(solver="daqp")).run()
    assert report.status == "aborted"
    assert [r.reason for r in report.retimings] == ["qp infeasible"]
    assert report.abort is not None
    assert report.abort.message.startswith(
        "activity shift_left: no admissible setpoint reaches tube "
    )


def test_a_non_finite_solver_point_is_a_fault(
    sway_qcp: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    def nan_point(problem: qpsolvers.Problem, solver: str, **kwargs: object) -> Any:
        solution = qpsolvers.Solution(problem)
        solution.found, solution.x = True, problem.lb * math.nan
        return solution

    monkeypatch.setattr(qpsolvers, "solve_problem", nan_point)
    report = ideal(sway_qcp, DispatchConfig(solver="daqp")).run()
    assert report.abort is not None
    assert report.abort.message.startswith(
        "activity shift_left: the setpoint QP failed with 1.2 s left: "
        "the daqp solver returned a non-finite setpoint [nan"
    )


# -- the plant's state --------------------------------------------------------------------


class NaNPlant(IdealPlant):
    """The ideal plant, measuring ``cm_y``'s position as ``value`` from 0.5 s on."""

    value = math.nan

    def state(self, channel: str) -> ChannelState:
        s = super().state(channel)
        return ChannelState(self.value, s.yd) if self.time >= 0.5 - 1e-9 else s


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_non_finite_state_aborts_naming_the_system_and_value(
    value: float, sway_qcp: Any, tmp_path: Path
) -> None:
    plant = NaNPlant(initial_states(sway_qcp))
    plant.value = value
    dispatcher = Dispatcher(sway_qcp, plant)
    report = finish_run(dispatcher.run(), plant)
    assert report.status == "aborted"
    assert report.abort is not None
    assert report.abort.time == 0.5
    assert report.abort.activity == "shift_left"
    assert report.abort.message.startswith(
        f"the plant measured a non-finite state of cm_y (channel cm_y): y = {value:g} m, y' = "
    )
    assert report.abort.message.endswith(" m/s")
    # The report is complete and writes: JSON (NaN as null), HDF5, the summary.
    write_report(tmp_path / "run.json", report)
    write_log(tmp_path / "run.h5", report, dispatcher.trace())
    assert json.loads((tmp_path / "run.json").read_text())["abort"]["state"][0] is None
    assert "non-finite state of cm_y" in summarize(report)


# -- overruns -----------------------------------------------------------------------------


class SlowPlant(IdealPlant):
    """The ideal plant, whose measurement of ``cm_y`` takes ``delay`` [s] at some ticks."""

    delay = 0.06  # [s]
    slow_ticks = (20, 40)

    def state(self, channel: str) -> ChannelState:
        if round(self.time / 0.01) in self.slow_ticks:
            time.sleep(self.delay)
        return super().state(channel)


def test_ticks_over_their_budget_are_counted_and_time_keeps_its_grid(
    sway_qcp: Any, tmp_path: Path
) -> None:
    config = DispatchConfig(tick_budget=0.05)
    dispatcher = Dispatcher(sway_qcp, SlowPlant(initial_states(sway_qcp)), config)
    report = dispatcher.run()
    nominal = ideal(sway_qcp).run()
    assert report.succeeded, report.abort
    assert (report.overruns, report.tick_budget) == (2, 0.05)
    assert 0.01 <= report.overrun_max < 1.0
    # Real-time semantics on a simulated plant: the run does not stall, the schedule is
    # the one of the run without the slow ticks.
    assert [(e.name, e.time) for e in report.events] == [(e.name, e.time) for e in nominal.events]
    assert report.ticks == nominal.ticks
    assert "overruns: 2 tick(s) over the 50 ms budget, the worst by " in summarize(report)
    write_log(tmp_path / "run.h5", report, dispatcher.trace())
    with h5py.File(tmp_path / "run.h5") as f:
        assert (int(f.attrs["overruns"]), float(f.attrs["tick_budget"])) == (2, 0.05)
        assert float(f.attrs["overrun_max"]) == report.overrun_max
    assert report.to_dict()["overruns"] == 2


def test_the_budget_is_the_control_period_by_default(sway_qcp: Any) -> None:
    dispatcher = Dispatcher(sway_qcp, SlowPlant(initial_states(sway_qcp)))
    report = dispatcher.run()
    assert report.tick_budget == sway_qcp.control_period == 0.01
    # Each slow tick's work (≥ 60 ms) is over the 10 ms period by ≥ 50 ms; against the
    # 50 ms budget of the test above it was over by ~10 ms. Other ticks of a loaded
    # machine may overrun too, hence "at least".
    assert report.overruns >= len(SlowPlant.slow_ticks)
    assert report.overrun_max >= SlowPlant.delay - sway_qcp.control_period - 1e-3


def test_a_budget_must_be_positive() -> None:
    with pytest.raises(DispatchError) as info:
        DispatchConfig(tick_budget=0.0)
    assert str(info.value) == "tick_budget must be finite and > 0 [s]; got 0.0"


# -- what the plant cannot drive ----------------------------------------------------------


def test_a_plan_on_channels_the_biped_lacks_exits_1_with_one_line(
    compiled_plans: CompiledPlans,
) -> None:
    artifact = compiled_plans.artifact("one-activity")
    result = runner.invoke(app, ["run", str(artifact), "--plant", "biped"])
    assert result.exit_code == 1, result.output
    assert result.stdout == ""
    assert result.stderr.splitlines() == [
        "error: plan 'one-activity' drives systems the plant lacks: joint (channel joint); "
        "plan systems: joint; plant channels: cm_x, cm_y, left_foot_x, left_foot_y, "
        "left_foot_z, right_foot_x, right_foot_y, right_foot_z"
    ]


def test_gains_no_plant_realizes_are_refused_before_the_first_tick(sway_qcp: Any) -> None:
    reach = dataclasses.replace(sway_qcp.activities["shift_left"], kp=math.inf)
    qcp = dataclasses.replace(sway_qcp, activities={**sway_qcp.activities, "shift_left": reach})
    plant = IdealPlant(initial_states(sway_qcp))
    with pytest.raises(DispatchError) as info:
        Dispatcher(qcp, plant)
    assert str(info.value) == (
        "plan 'sway': activity shift_left asks cm_y for gains the plant cannot realize: "
        "kp = inf [1/s²], kd = 9.0 [1/s] (expected finite gains)"
    )
    assert plant.time == 0.0


def test_an_artifact_with_nan_gains_exits_1_with_one_line(
    sway_artifact_path: Path, tmp_path: Path
) -> None:
    artifact = tmp_path / "sway.qcp.h5"
    shutil.copy(sway_artifact_path, artifact)
    with h5py.File(artifact, "r+") as f:
        f["activities/kp"][0] = math.nan  # shift_left's row
    result = runner.invoke(app, ["run", str(artifact)])
    assert result.exit_code == 1, result.output
    assert result.stdout == ""
    assert result.stderr.splitlines() == [
        f"error: {artifact}: damaged plan file: activity 'shift_left': kp is nan, not finite"
    ]


# -- the biped ----------------------------------------------------------------------------


def failing_wbc(monkeypatch: pytest.MonkeyPatch, first: int, count: int) -> None:
    """Make DAQP raise on calls ``first`` to ``first + count − 1`` (the whole-body
    controller calls it directly; the dispatcher's setpoints are in closed form)."""
    from chekhov_run.plants.biped import wbc

    solve = wbc.daqp.solve
    calls = [0]

    def maybe(*args: Any, **kwargs: Any) -> Any:
        calls[0] += 1
        if first <= calls[0] < first + count:
            raise RuntimeError("injected")
        return solve(*args, **kwargs)

    monkeypatch.setattr(wbc.daqp, "solve", maybe)


def biped_run(qcp: Any, setup: Callable[[Any], None] | None = None) -> RunReport:
    plant, origin = build_plant("biped", qcp, None)
    if setup is not None:
        setup(plant)
    report = Dispatcher(qcp, plant, default_config("biped"), origin=origin).run()
    return finish_run(report, plant, "stand")


WBC_FAULT = (
    "the plant reports a fault: the whole-body QP failed on 20 consecutive ticks "
    "(20 ms of held torques by {:.3f} s): daqp raised RuntimeError: injected"
)


@pytest.mark.slow
def test_the_whole_body_qp_failing_20_ticks_running_aborts_and_the_robot_stands(
    sway_qcp: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    failing_wbc(monkeypatch, first=501, count=30)  # from 0.5 s, for 30 ms
    report = biped_run(sway_qcp)
    assert report.status == "aborted"
    assert report.abort is not None
    assert report.abort.message == WBC_FAULT.format(0.519)
    assert report.abort.time == 0.52
    assert [e.kind for e in report.observed].count("qp_fallback") == 1
    assert report.recovered is True and not report.fell  # the QP works again by then


@pytest.mark.slow
def test_fewer_failures_than_the_limit_are_held_through(
    sway_qcp: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    failing_wbc(monkeypatch, first=501, count=19)
    report = biped_run(sway_qcp)
    assert report.succeeded, report.abort
    assert [e.kind for e in report.observed].count("qp_fallback") == 1


@pytest.mark.slow
def test_a_whole_body_qp_that_never_solves_aborts_then_the_fall_is_reported(
    compiled_plans: CompiledPlans, monkeypatch: pytest.MonkeyPatch
) -> None:
    failing_wbc(monkeypatch, first=1, count=10**9)
    artifact = compiled_plans.artifact("sway")
    result = runner.invoke(app, ["run", str(artifact), "--plant", "biped"])
    assert result.exit_code == 3, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert WBC_FAULT.format(0.019) in result.stdout
    assert "FELL at " in result.stdout


@pytest.mark.slow
def test_a_stance_foot_lifted_off_the_floor_aborts_naming_the_contact(
    sway_qcp: Any,
) -> None:
    from chekhov_run.plants.base import Push

    def lift(plant: Any) -> None:
        foot = plant.data.xpos[plant.model.body("l_foot").id].copy()
        plant.push(Push.of([0.0, 0.0, 400.0], foot, 0.3, body="l_foot", start=0.5))

    report = biped_run(sway_qcp, lift)
    assert report.status == "aborted"
    assert report.abort is not None
    # Off the floor from 0.512 s, reported after the 4 ms debounce; a fault once it has
    # been off for BipedConfig.stance_loss_tolerance (20 ms), at the next tick the abort.
    assert report.abort.message == (
        "the plant reports a fault: the left foot lost its contact at 0.512 s in double "
        "support (no sole corner on the floor for 20 ms)"
    )
    assert report.abort.time == 0.54
    assert report.recovery is not None  # the recovery ran; 400 N for 0.3 s throws it over
    # The abort comes well before the fall: measured 0.38 s since the kick plate is part of
    # the foot and collides with the floor like the rest of it (issue 20; the toppling
    # foot's toe plate meets the floor; 0.5 s or more before, when it touched nothing).
    assert report.fell and report.abort_lead is not None and report.abort_lead > 0.3


@pytest.mark.parametrize(("tolerance", "fault"), [(0.02, False), (0.004, True)])
def test_a_stance_foot_bouncing_off_for_14_ms_is_a_fault_only_past_the_tolerance(
    tolerance: float, fault: bool
) -> None:
    from chekhov_run.plants.base import Push
    from chekhov_run.plants.biped.plant import BipedConfig, BipedPlant

    plant = BipedPlant(BipedConfig(stance_loss_tolerance=tolerance))
    foot = plant.data.xpos[plant.model.body("l_foot").id].copy()
    plant.push(Push.of([0.0, 0.0, 400.0], foot, 0.01, body="l_foot", start=0.3))
    events = [(e.kind, round(e.time, 3)) for e in plant.advance(0.4) if e.subject == "left"]
    assert events == [("liftoff", 0.305), ("touchdown", 0.319)]  # measured: off 14 ms
    assert bool(plant.fault) is fault
    assert plant.fall_time is None


def test_a_diverged_physics_state_is_a_fault_not_a_fresh_start(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from chekhov_run.plants.biped.plant import BipedPlant

    monkeypatch.chdir(tmp_path)  # MuJoCo's warning goes to MUJOCO_LOG.TXT in the cwd
    plant = BipedPlant()
    plant.advance(0.02)
    assert plant.fault == ""
    plant.data.qvel[0] = math.nan  # what a blown-up contact leaves behind
    plant.advance(0.005)
    # MuJoCo resets a non-finite state to the model's default pose and goes on; the
    # plant says so instead of walking on from there.
    assert plant.fault == "the physics diverged at 0.020 s (MuJoCo reset the state)"
    assert math.isfinite(plant.data.qvel[0])
    assert "QVEL" in (tmp_path / "MUJOCO_LOG.TXT").read_text()
