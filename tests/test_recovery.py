"""The higher authority after an abort (``plants.biped.recovery``) and falls in the report.

Fast: the capture-point law as a PD, the ideal plant (nothing to fall: ``stand`` holds the
setpoints), the report's fields through ``finish_run``, JSON, HDF5 and the summary, the
CLI's ``--on-abort``. Slow: the ten-step walk on the biped pushed laterally at 3.1 s,
which aborts: by 0.1 m/s (4 N·s, within the capture bound), and by 0.3 m/s (12 N·s, beyond
it), with each policy.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import CompiledPlans
from typer.testing import CliRunner

from chekhov_run.cli import app
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.dispatch.records import RunReport
from chekhov_run.exceptions import DispatchError, PlantError
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.io.runlog import summarize, write_log, write_report
from chekhov_run.plants.biped.plant import BipedPlant
from chekhov_run.plants.biped.recovery import (
    STAND_CORNER_FORCE,
    OnAbort,
    capture_point_gains,
    recover,
)
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.wiring import (
    build_plant,
    default_config,
    finish_run,
    schedule_biped_pushes,
)

runner = CliRunner()


def test_capture_point_gains_are_the_capture_point_law() -> None:
    # c̈ = ω² (c − p), p = ξ + k (ξ − s), ξ = c + ċ/ω: the PD towards s with these gains.
    omega, k, s = 3.65, 1.0, 0.02
    gains = capture_point_gains(omega, k)
    rng = np.random.default_rng(0)
    for c, cd in rng.uniform(-0.2, 0.2, (20, 2)):
        xi = c + cd / omega
        p = xi + k * (xi - s)
        assert gains.kp * (s - c) + gains.kd * (0.0 - cd) == pytest.approx(omega**2 * (c - p))


def test_stand_on_the_ideal_plant_holds_the_setpoints() -> None:
    plant = IdealPlant({"cm_y": (0.01, 0.02)})
    plant.set_gains("cm_y", 16.0, 8.0)
    plant.set_setpoints("cm_y", 0.03, 0.0)
    held = IdealPlant({"cm_y": (0.01, 0.02)})
    held.set_gains("cm_y", 16.0, 8.0)
    held.set_setpoints("cm_y", 0.03, 0.0)
    rec = recover(plant, 3.0, "stand")
    held.advance(3.0)
    assert rec.policy == "stand" and not rec.fell and rec.recovered
    assert rec.fall_time is None and rec.support == ""
    assert rec.duration == pytest.approx(3.0)
    assert plant.state("cm_y").y == pytest.approx(held.state("cm_y").y, abs=1e-12)
    assert math.isnan(rec.cm_speed)  # one CM channel only


def test_an_unknown_policy_is_refused() -> None:
    with pytest.raises(DispatchError) as info:
        recover(IdealPlant({"cm_y": (0.0, 0.0)}), 1.0, "sit")  # type: ignore[arg-type]
    assert str(info.value) == "unknown --on-abort 'sit'; available: step, stand, none"


def ideal_run(qcp: QualitativeControlPlan, jump: float) -> tuple[RunReport, IdealPlant]:
    plant, origin = build_plant("ideal", qcp, None)
    assert isinstance(plant, IdealPlant)
    dispatcher = Dispatcher(qcp, plant, default_config("ideal"), origin=origin)

    def kick(d: Dispatcher) -> None:
        if d.tick == 30 and jump:
            d.disturb("cm_y", 0.0, jump)

    return dispatcher.run(before_tick=kick), plant


def test_a_run_without_abort_has_no_recovery(sway_qcp: QualitativeControlPlan) -> None:
    report, plant = ideal_run(sway_qcp, 0.0)
    assert report.succeeded
    finished = finish_run(report, plant)
    assert (finished.fell, finished.fall_time, finished.abort_lead) == (False, None, None)
    assert finished.recovered is None and finished.recovery is None
    assert plant.time == pytest.approx(report.time)  # the run did not go on


def test_an_aborted_ideal_run_goes_on_3_s_and_stands(
    constant_plans: CompiledPlans, tmp_path: Path
) -> None:
    sway_qcp = constant_plans.load("sway")
    report, plant = ideal_run(sway_qcp, -1.0)  # outside every section: an abort at 0.3 s
    assert report.abort is not None
    finished = finish_run(report, plant, "stand")
    assert finished.recovery is not None
    assert finished.recovery.start == pytest.approx(report.time)
    assert finished.recovery.duration == pytest.approx(3.0)
    assert plant.time == pytest.approx(report.time + 3.0)
    assert finished.recovered is True and not finished.fell
    assert finished.fall_time is None and finished.abort_lead is None
    data = finished.to_dict()
    assert (data["fell"], data["fall_time"], data["abort_lead"]) == (False, None, None)
    assert data["recovered"] is True and data["recovery"]["policy"] == "stand"
    write_report(tmp_path / "r.json", finished)
    assert json.loads((tmp_path / "r.json").read_text())["recovery"]["fell"] is False
    write_log(tmp_path / "r.h5", finished, Dispatcher(sway_qcp, plant).trace())
    with h5py.File(tmp_path / "r.h5") as f:
        assert not f.attrs["fell"] and bool(f.attrs["recovered"])
        assert math.isnan(f.attrs["fall_time"]) and math.isnan(f.attrs["abort_lead"])
    # No feet: the setpoints are held, and the summary does not claim the plant stood.
    assert "after the abort: 3.00 s with the last setpoints held (the plant has no feet" in (
        summarize(finished)
    )


@pytest.mark.parametrize("policy", ["step", "stand", "none"])
def test_on_abort_runs_the_chosen_policy_for_3_s_after_the_abort(
    policy: str, constant_plans: CompiledPlans, tmp_path: Path
) -> None:
    # A −1 m/s jump at 0.3 s leaves the constant sections: a clean abort (exit 3), then
    # the policy.
    out = tmp_path / "report.json"
    sway = str(constant_plans.artifact("sway"))
    argv = ["run", sway, "--push", "cm_y:0.3:0:-1", "--report", str(out)]
    result = runner.invoke(app, [*argv, "--on-abort", policy])
    assert result.exit_code == 3, result.output
    data = json.loads(out.read_text())
    abort_time = data["abort"]["time"]
    assert data["recovery"]["policy"] == policy
    assert data["recovery"]["start"] == pytest.approx(abort_time)
    assert data["recovery"]["duration"] == pytest.approx(3.0)
    # The ideal plant has no feet: it cannot fall, whichever policy held it.
    assert (data["fell"], data["recovered"]) == (False, True)
    assert "after the abort: 3.00 s" in result.output


def test_a_bad_on_abort_exits_2_naming_the_choices(sway_artifact_path: Path) -> None:
    result = runner.invoke(app, ["run", str(sway_artifact_path), "--on-abort", "sit"])
    assert result.exit_code == 2, result.output
    text = " ".join(result.output.split())
    assert "'sit' is not one of 'step', 'stand', 'none'" in text, result.output


def test_the_report_of_a_run_has_the_fall_fields(sway_artifact_path: Path, tmp_path: Path) -> None:
    out = tmp_path / "report.json"
    result = runner.invoke(
        app, ["run", str(sway_artifact_path), "--report", str(out), "--on-abort", "none"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert (data["fell"], data["fall_time"], data["abort_lead"]) == (False, None, None)
    assert data["recovered"] is None and data["recovery"] is None


# -- the biped ---------------------------------------------------------------------------

SMALL = StateJump("cm_y", 3.1, 0.0, 0.1)  # [s], [m/s]: 4 N·s, within the capture bound
LARGE = StateJump("cm_y", 3.1, 0.0, 0.3)  # 12 N·s, beyond it on one foot, not on two
HUGE = StateJump("cm_y", 3.1, 0.0, 0.45)  # 18 N·s, beyond the double support too


def pushed_walk(qcp: QualitativeControlPlan, push: StateJump, on_abort: OnAbort) -> RunReport:
    """The ten-step walk pushed once, as ``qcp-run run --plant biped --push`` runs it."""
    plant, origin = build_plant("biped", qcp, None)
    schedule_biped_pushes(plant, [push])
    dispatcher = Dispatcher(qcp, plant, default_config("biped"), origin=origin)
    return finish_run(dispatcher.run(), plant, on_abort)


def assert_consistent(report: RunReport) -> None:
    assert report.abort is not None and report.recovery is not None
    assert report.fell == (report.fall_time is not None)
    assert report.recovered == (not report.recovery.fell)
    if report.fall_time is None:
        assert report.abort_lead is None
        assert report.recovery.duration == pytest.approx(3.0)
    else:
        assert report.abort_lead == pytest.approx(report.fall_time - report.abort.time)
        # The recovery stops at the fall.
        end = report.recovery.start + report.recovery.duration
        assert report.fall_time <= end + 1e-9


@pytest.fixture(scope="module")
def walk10(constant_plans: CompiledPlans) -> QualitativeControlPlan:
    # The paper's walk (±1 cm lift-off regions, constant sections), which a 4 N·s push
    # aborts in single support, with a swing foot to set down.
    return constant_plans.load("walk-10-steps-paper")


@pytest.mark.slow
def test_a_4_n_s_push_aborts_falls_with_none_and_stands_with_stand(
    walk10: QualitativeControlPlan,
) -> None:
    none = pushed_walk(walk10, SMALL, "none")
    stand = pushed_walk(walk10, SMALL, "stand")
    for report in (none, stand):
        assert_consistent(report)
        # Measured: 3.40 s, touchdown_3 finds no time (3.38 s while first targets could
        # take their windows' last tick, 3.37 s while the single support's ZMP kept 1.5 cm
        # from the sole's edge, 3.54 s before the mass estimate and the diamond friction
        # pyramids, 3.19 s before the lift-off fix).
        assert report.abort is not None and report.abort.time == pytest.approx(3.40)
        assert report.abort.event == "touchdown_3"
    # Measured: with the swing foot left in the air and the LIPM setpoints held it falls
    # within a second; the recovery lands it and the CM comes to rest over the feet.
    assert none.fell and none.recovered is False
    assert none.abort_lead is not None and 0.1 < none.abort_lead < 1.5
    assert not stand.fell and stand.recovered is True and stand.fall_time is None
    assert stand.abort_lead is None
    assert stand.recovery is not None
    assert stand.recovery.support == "double" and stand.recovery.cm_speed < 0.01


@pytest.mark.slow
def test_stand_lands_the_swing_foot_and_catches_12_n_s_but_not_18(
    walk10: QualitativeControlPlan,
) -> None:
    report = pushed_walk(walk10, LARGE, "stand")
    assert_consistent(report)
    assert report.recovery is not None and report.abort is not None
    # The swing foot is set down at once and double support confirmed (measured: 0.07 s
    # after the abort; < 0.15 s before the lift-off fix ramped the sole's horizontal
    # demand in over 0.15 s).
    supports = [o for o in report.recovery.observed if o.kind == "support"]
    assert supports and supports[0].subject == "double"
    assert supports[0].time < report.abort.time + 0.25
    # Measured: with the least corner force at 1 N the double support's CoP reaches the
    # soles' outer edges, and 12 N·s (0.3 m/s, the capture point 82 mm out) comes to rest.
    # At the walk's 5 N the trailing foot's share kept the CoP 1.4 cm inside and it fell.
    assert not report.fell and report.recovered is True
    assert report.recovery.cm_speed < 0.01
    # 18 N·s moves the capture point 123 mm: beyond the feet (DESIGN §8); the robot falls,
    # about 1 s after the abort (measured 0.999 s since the kick plate collides with the
    # floor like the rest of the foot, issue 20; just over 1 s when it touched nothing).
    beyond = pushed_walk(walk10, HUGE, "stand")
    assert_consistent(beyond)
    assert beyond.fell
    assert beyond.abort_lead is not None and beyond.abort_lead > 0.8


def test_stand_lowers_the_least_corner_force_and_a_bad_one_is_refused() -> None:
    plant = BipedPlant()
    assert plant.controller.config.fz_min == 5.0
    report = recover(plant, 0.05, "stand")
    assert not report.fell
    assert plant.controller.config.fz_min == STAND_CORNER_FORCE == 1.0
    # The QP is solved with the new bounds (a standing robot's corners carry ~45 N).
    solution = plant.last_solution
    assert solution is not None and solution.found
    assert np.min(solution.forces[:, 2]) >= STAND_CORNER_FORCE - 1e-6
    for bad in (math.nan, -1.0, math.inf):
        with pytest.raises(PlantError, match="least corner force"):
            plant.set_least_corner_force(bad)
