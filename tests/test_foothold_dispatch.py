"""Foothold regions in the runtime: the loader, the landing chosen each tick, the frames.

``plans/walk-10-steps-regions.yaml`` (``qsp-compile gait --foothold-region 0.08,0.05``)
on the ideal plant: undisturbed it lands every step at its nominal point; pushed sideways
during a swing, where the fixed-foothold walk aborts, it steps elsewhere in the region
and walks on, every landing inside its region, the next frames translated by it.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from chekhov_campaign.biped import artifact_label
from chekhov_campaign.biped_campaign import check_artifacts
from chekhov_campaign.judge import judge, outcome_of_report
from chekhov_run import load
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump, jump_schedule
from chekhov_run.dispatch.records import RunReport
from chekhov_run.exceptions import ArtifactError
from chekhov_run.io import layout
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.io.runlog import read_log, summarize, write_log, write_report
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.plants.registry import initial_states
from tests.conftest import CompiledPlans

REGIONS = "walk-10-steps-regions"
FIXED = "walk-10-steps"
#: A lateral CM velocity jump during the fourth swing (3.13–3.59 s: the regions walk keeps
#: the fixed footholds' timing until a landing is needed) that the fixed footholds cannot take.
PUSH = StateJump("cm_y", 3.3, 0.0, -0.25)


@pytest.fixture(scope="module")
def regions(compiled_plans: CompiledPlans) -> QualitativeControlPlan:
    return compiled_plans.load(REGIONS)


@pytest.fixture(scope="module")
def fixed(compiled_plans: CompiledPlans) -> QualitativeControlPlan:
    return compiled_plans.load(FIXED)


def _run(qcp: QualitativeControlPlan, jumps: list[StateJump] | None = None) -> RunReport:
    dispatcher = Dispatcher(qcp, IdealPlant(initial_states(qcp)))
    return dispatcher.run(before_tick=jump_schedule(jumps) if jumps else None)


@pytest.fixture(scope="module")
def undisturbed(regions: QualitativeControlPlan) -> RunReport:
    return _run(regions)


@pytest.fixture(scope="module")
def pushed(regions: QualitativeControlPlan) -> RunReport:
    return _run(regions, [PUSH])


def test_the_loader_reads_the_footholds_and_the_frames(regions: QualitativeControlPlan) -> None:
    assert regions.format_version == layout.FORMAT_VERSION == 6
    assert len(regions.footholds) == 10
    first = regions.footholds[0]
    assert first.landing == "touchdown_1" and set(first.swing) == {"swing_1_x", "swing_1_y"}
    assert first.region == ((-0.08, 0.08), (-0.05, 0.05))
    widened = [a for a in regions.activities.values() if a.region_of >= 0]
    assert {a.name for a in widened if a.region_of == 0} == {
        "single_1_cm_x",
        "single_1_cm_y",
        "swing_1_x",
        "swing_1_y",
    }
    for a in widened:
        assert a.finish == regions.footholds[a.region_of].landing
        assert a.nominal_shape >= 0 and a.axis in (0, 1)
        assert a.store.n_tubes(a.nominal_shape) >= 1
    assert regions.activities["double_1_cm_y"].foothold == 0
    assert regions.activities["lift_1"].axis == -1


def test_a_plan_without_footholds_has_none(fixed: QualitativeControlPlan) -> None:
    assert fixed.footholds == ()
    assert all(
        a.foothold == a.region_of == a.nominal_shape == -1 for a in fixed.activities.values()
    )


def test_an_undisturbed_walk_lands_every_step_at_its_nominal_point(
    regions: QualitativeControlPlan, undisturbed: RunReport
) -> None:
    assert undisturbed.succeeded
    assert len(undisturbed.landings) == 10
    for landing in undisturbed.landings:
        assert landing.inside and landing.offset == (0.0, 0.0) and landing.moves == 0
        assert landing.total == (0.0, 0.0)
        # The ideal plant follows the lateral swing: the foot lands on its line.
        assert abs(landing.measured[1]) < landing.tolerance[1]
    assert all(a.offset == 0.0 and a.landing == 0.0 for a in undisturbed.activities)
    assert "landings: 10 in their regions, every one at its nominal point" in summarize(undisturbed)
    assert judge(regions, outcome_of_report("retiming", undisturbed))[0] == "success"


def test_pushed_sideways_it_steps_elsewhere_where_fixed_footholds_abort(
    regions: QualitativeControlPlan, fixed: QualitativeControlPlan, pushed: RunReport
) -> None:
    assert _run(fixed, [PUSH]).status == "aborted"
    assert pushed.succeeded, pushed.abort
    moved = [r for r in pushed.landings if r.offset != (0.0, 0.0)]
    assert [r.foothold for r in moved] == ["foothold_4"]
    landing = moved[0]
    assert landing.inside and landing.moves >= 1
    (x_lo, x_hi), (y_lo, y_hi) = landing.region
    assert x_lo <= landing.offset[0] <= x_hi and y_lo <= landing.offset[1] <= y_hi
    assert landing.offset[1] < -0.01  # pushed right (−y): it steps right
    for k in (0, 1):  # the foot landed within its goal's tolerance of the chosen point
        assert abs(landing.measured[k] - landing.offset[k]) <= landing.tolerance[k] + 1e-6
    # Every later landing is relative to it: the frames moved once, and stay moved.
    assert all(r.total == landing.total for r in pushed.landings[4:])
    for a in pushed.activities:
        plan = regions.activities[a.name]
        if plan.foothold >= 3 and plan.axis >= 0:
            assert a.offset == pytest.approx(landing.total[plan.axis], abs=1e-12)
    verdict, reason = judge(regions, outcome_of_report("retiming", pushed))
    assert verdict == "success", reason


def test_the_landings_are_in_the_report_the_log_and_the_summary(
    regions: QualitativeControlPlan, pushed: RunReport, tmp_path: Path
) -> None:
    write_report(tmp_path / "run.json", pushed)
    data = json.loads((tmp_path / "run.json").read_text())
    assert [r["foothold"] for r in data["landings"]][:4] == [f"foothold_{k}" for k in range(1, 5)]
    assert data["landings"][3]["inside"] is True
    dispatcher = Dispatcher(regions, IdealPlant(initial_states(regions)))
    report = dispatcher.run(before_tick=jump_schedule([PUSH]))
    write_log(tmp_path / "run.h5", report, dispatcher.trace())
    logged, _ = read_log(tmp_path / "run.h5")
    assert len(logged["landings"]) == 10
    with h5py.File(tmp_path / "run.h5", "r") as f:
        assert f["landings/offset"].shape == (10, 2)
        assert bool(np.all(f["landings/inside"][()]))
    line = [s for s in summarize(pushed).splitlines() if s.startswith("landings:")]
    assert line and "10 in their regions, largest offset" in line[0]
    assert "at foothold_4" in line[0]
    # The double-support coupling acts on the ideal plant too: counted in all three.
    assert pushed.stance_couplings > 0
    assert data["stance_couplings"] == pushed.stance_couplings
    assert f"; {pushed.stance_couplings} double-support tick(s) coupled" in line[0]
    assert logged["stance_couplings"] == report.stance_couplings > 0


def test_a_landing_outside_its_region_is_a_violation(regions: QualitativeControlPlan) -> None:
    dispatcher = Dispatcher(regions, IdealPlant(initial_states(regions)))
    landings = dispatcher.dispatch_state.landings
    assert landings is not None
    states = {s: np.zeros(2) for s in dispatcher.systems}
    states["right_foot_x"] = np.array([0.2, 0.0])
    states["right_foot_y"] = np.array([-0.1 + 0.09, 0.0])  # 9 cm left of the nominal point
    record = landings.land("touchdown_1", 1.4, states)
    assert record is not None and not record.inside
    assert record.measured[0] == pytest.approx(0.0, abs=1e-12)
    message = landings.violation(record)
    assert "foothold_1" in message and "+9.0 cm in y" in message


def test_a_damaged_foothold_table_is_refused(compiled_plans: CompiledPlans, tmp_path: Path) -> None:
    path = tmp_path / "damaged.qcp.h5"
    shutil.copy(compiled_plans.artifact(REGIONS), path)
    with h5py.File(path, "r+") as f:
        region = f[layout.FOOTHOLD_REGION][()]
        region[2, 1] = (0.01, 0.05)  # y in [1, 5] cm: no longer contains 0
        f[layout.FOOTHOLD_REGION][...] = region
    with pytest.raises(ArtifactError, match=r"foothold_3.*does not contain 0"):
        load(path)


def test_a_campaign_compares_the_walk_with_and_without_regions(
    regions: QualitativeControlPlan, fixed: QualitativeControlPlan, sway_qcp: QualitativeControlPlan
) -> None:
    check_artifacts([fixed, regions])
    assert [artifact_label(q) for q in (fixed, regions)] == ["stepwise", "stepwise+regions"]
    with pytest.raises(Exception, match="one plan"):
        check_artifacts([fixed, sway_qcp])


@pytest.mark.slow
def test_on_the_biped_the_regions_walk_lands_at_nominal_and_steps_aside_when_pushed(
    regions: QualitativeControlPlan,
) -> None:
    """Undisturbed: every landing at 0. Pushed right (6 N·s, 270°) early in swing 5 (4.22–4.91
    s: the fixed walk's timing, kept until a landing is needed): it steps right and walks
    on, every landing in its region (MuJoCo, ~2 × 12 s simulated)."""
    from chekhov_campaign.biped import build_biped, heading_jumps
    from chekhov_run.wiring import default_config, schedule_biped_pushes

    for impulse in (0.0, 6.0):
        plant, origin = build_biped(regions)
        jumps = heading_jumps(impulse, 270.0, 4.3, plant.index.mass)  # type: ignore[attr-defined]
        schedule_biped_pushes(plant, jumps)  # type: ignore[arg-type]
        report = Dispatcher(regions, plant, default_config("biped"), origin=origin).run()
        assert report.succeeded, report.abort
        assert len(report.landings) == 10 and all(r.inside for r in report.landings)
        moved = [r for r in report.landings if r.offset != (0.0, 0.0)]
        if impulse == 0.0:
            assert moved == []
        else:
            assert [r.foothold for r in moved] == ["foothold_5"]
            assert moved[0].offset[1] < -0.01  # to the right, where the push went


@pytest.mark.slow
def test_on_the_biped_the_double_support_zmp_stays_inside_its_two_soles(
    compiled_plans: CompiledPlans, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Seed 777's trial 25 at 6 N·s (270°, 5.13 s: during the double support after landing
    5) on the away regions walk: the forward channel asks for the front toe while the
    lateral one asks for the back sole's outer edge, a corner outside both soles. Left to
    the plant's nearest-point projection the lateral ZMP goes ~9 cm inwards and the double
    support aborts; coupled (``AdaptiveExecutor._couple_stance``) the walk walks on
    (MuJoCo, ~2 × 10 s simulated)."""
    from chekhov_campaign.biped import biped_trials, build_biped, heading_jumps, push_time
    from chekhov_run.dispatch.adaptive import AdaptiveExecutor
    from chekhov_run.wiring import default_config, schedule_biped_pushes

    away = compiled_plans.load("walk-10-steps-regions-away")
    trial = biped_trials(48, 777)[25]
    outcomes = {}
    for coupled in (True, False):
        if not coupled:
            monkeypatch.setattr(AdaptiveExecutor, "_couple_stance", lambda self, states: None)
        plant, origin = build_biped(away, trial.model_error)
        jumps = heading_jumps(6.0, trial.heading, push_time(trial, 9.96), plant.index.mass)  # type: ignore[attr-defined]
        schedule_biped_pushes(plant, jumps)  # type: ignore[arg-type]
        dispatcher = Dispatcher(away, plant, default_config("biped"), origin=origin)
        dispatcher.disturbances.extend(jumps)
        report = dispatcher.run()
        executor = dispatcher.executor
        assert isinstance(executor, AdaptiveExecutor)
        assert report.stance_couplings == executor.stance_couplings
        outcomes[coupled] = (report, executor.stance_couplings)
    report, couplings = outcomes[True]
    assert report.succeeded, report.abort
    assert couplings > 0 and all(r.inside for r in report.landings)
    assert f"{couplings} double-support tick(s) coupled" in summarize(report)
    report, couplings = outcomes[False]
    assert couplings == 0
    assert report.abort is not None and report.abort.activity.startswith("double_")
