"""Capture steps after an abort (``plants.biped.capture_step``, ``--on-abort step``).

Fast: the step-placement law (where the swing sole lands for a capture point, within the
leg's reach and without crossing the stance foot), the LIPM prediction of ξ, the swing
time from the reach, ``step`` on the ideal plant. Slow: a seeded 12 N·s push on the
ten-step walk (a drawn model error) that ``stand`` loses and ``step`` catches, and a
12 N·s lateral push on the nominal robot that one step catches.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import CompiledPlans

from chekhov_campaign.biped import biped_trials, build_biped, classify, heading_jumps, push_time
from chekhov_campaign.judge import outcome_of_report
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.dispatch.records import RunReport
from chekhov_run.exceptions import PlantError
from chekhov_run.io.runlog import summarize
from chekhov_run.plants.base import ObservedEvent
from chekhov_run.plants.biped.capture_step import (
    LAND_AT,
    MAX_STEPS,
    REPLAN,
    StepLimits,
    StepScale,
    capture_margin,
    cross_gap,
    cross_y_start,
    landing_point,
    min_jerk,
    plan_step,
    predict_capture_point,
    swing_duration,
    swing_profile,
)
from chekhov_run.plants.biped.footing import Footing
from chekhov_run.plants.biped.recovery import STEP_ZMP_MARGIN, OnAbort, recover
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.wiring import build_plant, default_config, finish_run, schedule_biped_pushes

LIMITS = StepLimits.of_robot(0.735, 0.08, cross_reach=0.0)  # the home biped, no cross-over
OMEGA = 3.65  # [1/s], the biped's √(g / z_c)


def sole(centre: tuple[float, float]) -> np.ndarray:
    """The biped's sole corners (±10 cm forward, ±4 cm sideways) about ``centre``, CCW."""
    x, y = centre
    return np.array(
        [[x + 0.1, y + 0.04], [x - 0.1, y + 0.04], [x - 0.1, y - 0.04], [x + 0.1, y - 0.04]]
    )


def test_the_sole_lands_beyond_the_capture_point_on_its_side() -> None:
    # Stance: the right sole at y = −0.1; ξ 0.2 m to its left: the left sole goes there
    # and the offset b further out, so ξ lies inside it on the stance side.
    landing = landing_point([0.0, 0.1], [0.0, -0.1], +1, LIMITS)
    assert landing == pytest.approx([0.0, 0.1 + LIMITS.offset])
    # Forward and sideways: along the line from the stance sole, b beyond ξ.
    xi = np.array([0.15, 0.1])
    d = xi - [0.0, -0.1]
    expected = xi + LIMITS.offset * d / np.hypot(*d)
    assert landing_point(xi, [0.0, -0.1], +1, LIMITS) == pytest.approx(expected)


def test_the_landing_is_limited_by_the_reach_and_does_not_cross_the_stance_foot() -> None:
    stance = np.array([0.3, 0.1])  # the left sole; the right one swings (side −1)
    # ξ far out to the right and ahead: clipped to the widest step and the longest reach.
    far = landing_point([1.2, -0.8], stance, -1, LIMITS)
    assert far == pytest.approx(stance + [LIMITS.reach_forward, -LIMITS.width_max])
    # ξ on the stance foot's own side (left of it): the right sole may not cross it; it
    # stops width_min to its right.
    inner = landing_point([0.3, 0.2], stance, -1, LIMITS)
    assert inner[1] == pytest.approx(stance[1] - LIMITS.width_min)
    # Backwards: the same reach.
    back = landing_point([-0.5, -0.1], stance, -1, LIMITS)
    assert back[0] == pytest.approx(stance[0] - LIMITS.reach_forward)


def test_the_prediction_is_the_lipm_with_the_cop_held() -> None:
    # c̈ = ω² (c − p) integrated finely; ξ = c + ċ/ω follows p + (ξ₀ − p) e^{ωt}.
    c, cd, p, dt = 0.02, 0.3, 0.04, 1e-5
    xi0 = c + cd / OMEGA
    for _ in range(round(0.3 / dt)):
        cd += OMEGA**2 * (c - p) * dt
        c += cd * dt
    predicted = predict_capture_point([xi0, 0.0], [p, 0.0], OMEGA, 0.3)
    assert predicted[0] == pytest.approx(c + cd / OMEGA, abs=1e-4)


def test_a_lateral_capture_step_lands_in_time_and_holds_the_capture_point() -> None:
    # Right foot in stance, ξ 8 cm out to the left of its centre, heading left: the left
    # (swing) sole is 0.2 m away. The plan: the earliest T that the sole makes in time.
    stance, swing = sole((0.0, -0.1)), sole((0.0, 0.1))
    xi = np.array([0.0, -0.02])
    plan = plan_step(xi, stance, swing, +1, OMEGA, LIMITS, offset=LIMITS.offset)
    distance = float(np.hypot(*(plan.landing - [0.0, 0.1])))
    assert swing_duration(distance, LIMITS) <= plan.duration + 1e-12
    # ξ diverged from the CoP on the stance sole's left edge (−0.1 + 0.03): by e^{ωT}; the
    # sole lands b beyond it (here inside its standing place: 6 cm in, 0.18 s).
    cop = -0.1 + 0.04 - LIMITS.stance_margin
    t = plan.duration
    assert plan.capture_point[1] == pytest.approx(cop + (-0.02 - cop) * math.exp(OMEGA * t))
    assert plan.landing[1] == pytest.approx(plan.capture_point[1] + LIMITS.offset)
    assert t == pytest.approx(LIMITS.swing_min + 0.03)  # 0.18 s
    assert plan.margin > 0.0  # inside the new support with the hold margin
    landed = swing + (plan.landing - swing.mean(axis=0))
    assert capture_margin(plan.capture_point, stance, landed, LIMITS.hold_margin) > 0.0


def test_a_longer_step_takes_longer_and_beyond_the_reach_does_not_hold() -> None:
    stance, swing = sole((0.0, -0.1)), sole((-0.2, 0.1))
    b = LIMITS.offset
    near = plan_step([0.12, 0.0], stance, swing, +1, OMEGA, LIMITS, offset=b)
    far = plan_step([0.2, 0.0], stance, swing, +1, OMEGA, LIMITS, offset=b)
    assert far.duration > near.duration > LIMITS.swing_min
    # The earliest: 10 ms sooner the sole would not make it.
    sooner = near.duration - 0.01
    xi_sooner = predict_capture_point([0.12, 0.0], [0.09, -0.07], OMEGA, sooner)
    landing = landing_point(xi_sooner, [0.0, -0.1], +1, LIMITS)
    assert swing_duration(float(np.hypot(*(landing - [-0.2, 0.1]))), LIMITS) > sooner
    # ξ 0.6 m ahead: no step within the reach catches it.
    assert plan_step([0.6, 0.0], stance, swing, +1, OMEGA, LIMITS).margin < 0.0


def test_a_step_ahead_of_the_stance_foot_goes_further_than_the_capture_point() -> None:
    # ξ 12 cm ahead of the right stance sole's centre, in line with it: the left sole may
    # not cross to its line (width_min), so the new support's edge runs from the stance
    # sole's outer front corner to the landing sole's: only a landing well beyond ξ_T puts
    # ξ_T inside it (the walk's abort at 1.88 s, 10 N·s forward, measured).
    stance, swing = sole((0.23, -0.1)), sole((0.08, 0.1))
    xi = [0.35, -0.08]
    least = plan_step(xi, stance, swing, +1, OMEGA, LIMITS, offset=LIMITS.offset)
    best = plan_step(xi, stance, swing, +1, OMEGA, LIMITS)
    assert best.offset in LIMITS.offsets and best.offset > LIMITS.offset
    assert best.margin > least.margin + 0.005
    assert best.landing[0] > best.capture_point[0] + 0.04  # ahead of ξ_T
    assert best.landing[1] == pytest.approx(-0.1 + LIMITS.width_min)  # no crossing


CROSSING = StepLimits.of_robot(0.735, 0.08)  # the home biped with its cross-over steps


def test_the_limits_scale_with_the_robot_s_size() -> None:
    # The home biped (z_c 0.735 m, 8 cm soles): the limits it was tuned with.
    home = CROSSING
    assert home.reach_forward == pytest.approx(0.30, abs=0.002)
    assert home.width_min == pytest.approx(0.14, abs=0.001)
    assert home.width_max == pytest.approx(0.42, abs=0.002)
    assert home.swing_min == pytest.approx(0.15, abs=0.001)
    assert home.swing_speed == pytest.approx(2.0, abs=0.001)
    assert home.cross_reach == pytest.approx(0.25, abs=0.001)
    # Twice as tall (Froude): lengths ×2, times ×√2, speeds ×√2; the sole width as given.
    tall = StepLimits.of_robot(1.47, 0.08)
    assert tall.reach_forward == pytest.approx(2 * home.reach_forward)
    assert tall.width_min - 0.08 == pytest.approx(2 * (home.width_min - 0.08))
    assert tall.swing_min == pytest.approx(math.sqrt(2) * home.swing_min)
    assert tall.swing_speed == pytest.approx(math.sqrt(2) * home.swing_speed)
    assert StepLimits.of_robot(0.735, 0.08, StepScale(), cross_reach=0.0) == LIMITS


def test_a_push_onto_the_stance_foot_s_outer_side_is_caught_by_a_cross_over() -> None:
    # Right foot in stance, ξ 4.5 cm right of its centre (past its outer edge, heading
    # right), 5 cm ahead; the left sole is 0.2 m to its left. Its own side cannot catch
    # ξ (it may not cross to the stance sole's line); a cross-over in front can. (2.5 cm
    # beyond the CoP's reach, ξ − p = 2.5 cm, is about its bound with the 1.5 cm hold
    # margin: it lands 0.49 s later at the full cross-over reach; 1.25 cm further out, ξ_T
    # lies outside the new support.)
    stance, swing = sole((0.0, -0.1)), sole((0.0, 0.1))
    xi = np.array([0.05, -0.145])
    own = plan_step(xi, stance, swing, +1, OMEGA, LIMITS)
    best = plan_step(xi, stance, swing, +1, OMEGA, CROSSING)
    assert own.cross == 0 and own.margin < -0.03  # beyond the step's tolerance: no step
    assert best.cross == 1 and best.margin > 0.0 and best.margin > own.margin + 0.05
    edge = plan_step(xi + [0.0, -0.01], stance, swing, +1, OMEGA, CROSSING)
    assert edge.cross == 1 and 0.0 < edge.margin < 0.01
    assert edge.landing[1] == pytest.approx(-0.1 - CROSSING.cross_reach)  # the full reach
    assert plan_step(xi + [0.0, -0.0225], stance, swing, +1, OMEGA, CROSSING).margin < 0.0
    # It lands past the stance sole's centre, on its outer side, in front of it with the
    # soles' clearance between them; within the reach.
    gap = cross_gap(stance, swing, CROSSING.clearance)
    assert gap == pytest.approx(0.2 + CROSSING.clearance)
    assert best.landing[1] < -0.1 - 0.04
    assert gap - 1e-12 <= best.landing[0] <= CROSSING.reach_forward
    assert best.landing[1] >= -0.1 - CROSSING.cross_reach - 1e-12
    # Its swing time is the L1 path's (x first, then y).
    d = best.landing - [0.0, 0.1]
    assert swing_duration(abs(d[0]) + abs(d[1]), CROSSING) <= best.duration + 1e-12


@pytest.mark.parametrize(
    ("start", "target", "cross"),
    [
        ((0.0, 0.1), (0.25, -0.25), 1),
        ((-0.2, 0.1), (-0.22, -0.3), -1),
        ((0.1, 0.1), (-0.3, -0.2), -1),
    ],
)
def test_a_cross_over_s_path_never_puts_the_soles_over_each_other(
    start: tuple[float, float], target: tuple[float, float], cross: int
) -> None:
    # The stance sole at (0, −0.1); the swing sole (20 × 8 cm) moves x first, y after
    # the sole is past the stance sole's end: at no instant do the rectangles overlap.
    stance_c = np.array([0.0, -0.1])
    gap = cross_gap(sole((0.0, 0.0)), sole((0.0, 0.0)), CROSSING.clearance)
    y_start = cross_y_start(start[0], target[0], 0.0, cross, gap)
    move = np.subtract(target, start)
    closest = math.inf
    for s in np.linspace(0.0, 1.0, 501):
        share, _ = swing_profile(float(s), cross, y_start)
        centre = np.asarray(start) + move * share
        apart = np.abs(centre - stance_c) - [0.2, 0.08]  # > 0 on an axis: no overlap
        closest = min(closest, float(apart.max()))
    assert closest >= 0.0


def test_a_pending_landing_is_called_off_by_commanding_the_support_in_force() -> None:
    # stand commands double support to land the swing foot; a capture step from the air
    # commands the single support back before the touchdown: the swing goes on.
    events: list[ObservedEvent] = []
    footing = Footing({"left": True, "right": True}, 4, 3, 0.02, events)
    footing.command("right", 1.0)
    footing.command("double", 1.2)  # the landing, pending until 3 corners touch
    assert footing.support == "right" and footing.commanded == "double"
    footing.command("right", 1.25)
    assert footing.support == "right" and footing.commanded == "right"
    assert footing.swing_since == 1.0  # the same swing: no new lift-off
    with pytest.raises(PlantError, match="directly"):
        footing.command("left", 1.3)  # the other single support still needs double first


def test_min_jerk_starts_and_ends_at_rest() -> None:
    assert min_jerk(0.0) == (0.0, 0.0)
    assert min_jerk(1.0) == pytest.approx((1.0, 0.0))
    assert min_jerk(0.5) == pytest.approx((0.5, 1.875))
    assert min_jerk(2.0) == pytest.approx((1.0, 0.0))


def test_step_on_the_ideal_plant_holds_the_setpoints_and_takes_no_step() -> None:
    plant = IdealPlant({"cm_y": (0.01, 0.02)})
    plant.set_gains("cm_y", 16.0, 8.0)
    plant.set_setpoints("cm_y", 0.03, 0.0)
    rec = recover(plant, 1.0, "step")
    assert rec.policy == "step" and rec.recovered and rec.steps == ()
    assert rec.support == ""


# -- the biped ---------------------------------------------------------------------------

SEED, TRIAL, IMPULSE = 20261216, 13, 12.0  # trial 13 of the campaign seed: 315°, 8.941 s
PUSH_SPAN = 9.97  # [s] the reference run's length (the campaign's push times)
PUSH_TIME = 8.941  # [s] push_time(trial, PUSH_SPAN)


@pytest.mark.slow
def test_a_12_n_s_push_that_stand_loses_step_catches(compiled_plans: CompiledPlans) -> None:
    assert biped_trials(TRIAL + 1, SEED)[TRIAL].heading == 315.0
    stand = campaign_run(compiled_plans, TRIAL, "stand", when=PUSH_TIME)
    step = campaign_run(compiled_plans, TRIAL, "step", when=PUSH_TIME)
    qcp = compiled_plans.load("walk-10-steps")
    verdicts = []
    for report in (stand, step):
        # The same abort before anything fell: the recovery starts at the abort.
        assert report.abort is not None and report.recovery is not None
        assert report.recovery.start == pytest.approx(report.abort.time)
        verdict, _ = classify(qcp, outcome_of_report("retiming", report), report.fall_time)
        verdicts.append(verdict)
    # Clean aborts (no violation before them, no fall before them); then stand falls.
    assert verdicts == ["abort, fell", "abort, recovered"]
    assert stand.abort is not None and step.abort is not None
    assert stand.abort.time == pytest.approx(step.abort.time)
    # Measured: stand sets the trailing foot down where it is; the capture point is 8 cm
    # ahead of the feet and the robot falls 0.8 s after the abort.
    assert stand.fell and stand.recovery is not None and stand.recovery.steps == ()
    # step: the right foot steps ~0.3 m forward and 0.17 m out (the lift moves the CoP
    # onto the left sole, and ξ drifts right meanwhile), and the robot stands.
    assert not step.fell and step.recovered is True
    rec = step.recovery
    assert rec is not None and rec.support == "double" and rec.cm_speed < 0.02
    assert 1 <= len(rec.steps) <= 2
    first = rec.steps[0]
    assert first.foot == "right" and first.lift_off >= step.abort.time
    assert first.touchdown is not None and first.landed is not None
    assert first.touchdown - first.lift_off < 0.5
    assert math.hypot(first.landed[0] - first.target[0], first.landed[1] - first.target[1]) < 0.03
    data = step.to_dict()["recovery"]["steps"][0]
    assert data["foot"] == "right" and len(data["landed"]) == 2


def lateral_walk(plans: CompiledPlans, on_abort: OnAbort) -> RunReport:
    """The ten-step walk, nominal robot, 0.3 m/s (12 N·s) to the left at 3.75 s (qcp-run run)."""
    qcp = plans.load("walk-10-steps")
    plant, origin = build_plant("biped", qcp, None)
    push = StateJump("cm_y", 3.75, 0.0, 0.3)
    schedule_biped_pushes(plant, [push])
    dispatcher = Dispatcher(qcp, plant, default_config("biped"), origin=origin)
    return finish_run(dispatcher.run(), plant, on_abort)


@pytest.mark.slow
def test_a_12_n_s_lateral_push_onto_the_swing_side_takes_one_step(
    compiled_plans: CompiledPlans,
) -> None:
    # Step 4: the right foot in stance, the left one swinging; pushed left, ξ runs out
    # past the right sole towards the swing foot.
    stand = lateral_walk(compiled_plans, "stand")
    step = lateral_walk(compiled_plans, "step")
    assert stand.abort is not None and step.abort is not None
    assert stand.abort.time == pytest.approx(step.abort.time)
    assert stand.abort.event == "touchdown_4" and stand.abort.activity == "single_4_cm_y"
    # Measured: stand sets the left foot down where it is and falls 1.3 s after the abort.
    assert stand.fell and stand.abort_lead is not None and stand.abort_lead > 0.5
    # step: the left foot lands ~0.2 m further out (y ≈ +0.31 m), 0.2 s after the abort.
    assert not step.fell and step.recovered is True
    rec = step.recovery
    assert rec is not None and len(rec.steps) == 1 and rec.cm_speed < 0.02
    (only,) = rec.steps
    assert only.foot == "left" and only.landed is not None and only.touchdown is not None
    assert only.lift_off == pytest.approx(step.abort.time)
    assert only.landed[1] > 0.25 and only.touchdown - only.lift_off < 0.3
    assert "capture step 1: left foot lifted at" in summarize(step)


def campaign_run(
    plans: CompiledPlans,
    trial_index: int,
    on_abort: OnAbort,
    when: float | None = None,
    *,
    seed: int = SEED,
    impulse: float = IMPULSE,
) -> RunReport:
    """Trial ``trial_index`` of a campaign seed (12 N·s), as ``qcp-run campaign`` runs it.

    ``when``: the push's time [s]; None: the campaign's, ``push_time(trial, PUSH_SPAN)``.
    """
    qcp = plans.load("walk-10-steps")
    trial = biped_trials(trial_index + 1, seed)[trial_index]
    plant, origin = build_biped(qcp, trial.model_error)
    if when is None:
        when = push_time(trial, PUSH_SPAN)
    jumps = heading_jumps(impulse, trial.heading, when, plant.index.mass)  # type: ignore[attr-defined]
    schedule_biped_pushes(plant, jumps)
    dispatcher = Dispatcher(qcp, plant, default_config("biped"), origin=origin)
    dispatcher.disturbances.extend(jumps)
    return finish_run(dispatcher.run(), plant, on_abort)


@pytest.mark.slow
def test_a_push_onto_the_loaded_foot_s_outer_side_takes_a_cross_over_and_more_steps(
    compiled_plans: CompiledPlans,
) -> None:
    # Trial 34 (135°: left and back) aborts at lift-off 7, the left foot loaded, the
    # trailing right one about to lift; ξ runs out past the left sole's outer edge.
    stand = campaign_run(compiled_plans, 34, "stand")
    step = campaign_run(compiled_plans, 34, "step")
    assert stand.abort is not None and step.abort is not None
    assert stand.abort.time == pytest.approx(step.abort.time)
    assert stand.abort.event == step.abort.event == "lift_off_7"
    assert stand.fell and stand.recovery is not None and stand.recovery.steps == ()
    # Measured: the right foot crosses behind the left one onto its outer side; the new
    # support's edge passes inside ξ (the landing is 0.22 m behind), so the left foot
    # steps ahead of it and the right one once more; with the 1.5 cm hold margin (since
    # 2026-12-25) these come at other instants, and three more follow before it stands.
    assert not step.fell and step.recovered is True
    rec = step.recovery
    assert rec is not None and 3 <= len(rec.steps) <= MAX_STEPS
    first = rec.steps[0]
    assert first.foot == "right" and first.cross == -1
    assert first.landed is not None and first.landed[1] > 0.1 + 0.04  # past the left sole
    assert [s.foot for s in rec.steps][:3] == ["right", "left", "right"]
    assert all(s.touchdown is not None for s in rec.steps)
    assert "capture step 1: right foot lifted at" in summarize(step)
    assert "crossing behind" in summarize(step)
    assert step.to_dict()["recovery"]["steps"][0]["cross"] == -1


@pytest.mark.slow
def test_the_landing_is_re_planned_only_early_in_the_swing(compiled_plans: CompiledPlans) -> None:
    # The lateral walk's one step (left foot, own side). Its sole's setpoints are
    # x₀ + (x_T − x₀) σ(s), σ the minimum-jerk share of s = t/T: affine in σ as long as the
    # target x_T stays put. After REPLAN of the swing they are (a moved target late in a
    # swing jerks the leg, whose reaction throws ξ out), and they end on the reported one.
    qcp = compiled_plans.load("walk-10-steps")
    plant, origin = build_plant("biped", qcp, None)
    schedule_biped_pushes(plant, [StateJump("cm_y", 3.75, 0.0, 0.3)])
    sent: list[tuple[float, float]] = []
    set_setpoints = plant.set_setpoints

    def spy(channel: str, y: float, yd: float = 0.0) -> None:  # records, then passes on
        if channel == "left_foot_y":
            sent.append((plant.time, y))
        set_setpoints(channel, y, yd)

    plant.set_setpoints = spy  # type: ignore[method-assign]
    report = finish_run(
        Dispatcher(qcp, plant, default_config("biped"), origin=origin).run(), plant, "step"
    )
    assert report.recovery is not None and not report.fell
    (only,) = report.recovery.steps
    late = [
        (min_jerk(s)[0], y)
        for t, y in sent
        if REPLAN + 0.01 <= (s := (t - only.lift_off) / only.duration) <= LAND_AT
    ]
    early = [y for t, y in sent if 0.0 <= (t - only.lift_off) / only.duration < REPLAN]
    assert len(late) > 50 and len(early) > 20
    share, y = np.array(late).T
    b, a = np.polyfit(share, y, 1)
    fit = a + b * share
    assert np.max(np.abs(fit - y)) < 1e-9  # one fixed target after REPLAN
    assert a + b == pytest.approx(only.target[1], abs=1e-9)  # the reported one


@pytest.mark.slow
def test_a_fourth_step_catches_what_three_left_outside(compiled_plans: CompiledPlans) -> None:
    # Seed 27182, trial 0 at 10 N·s (90°: left) aborts at touchdown 6 as the left foot
    # lands, ξ over its outer half. Measured: the right foot crosses behind, the left one
    # steps ahead, the right one crosses in front; with at most three steps ξ was still
    # outside that support and the robot fell 2 s after the abort. A fourth step (the left
    # foot, on its own side, out to the left) catches it.
    report = campaign_run(compiled_plans, 0, "step", seed=27182, impulse=10.0)
    assert report.abort is not None and report.abort.event == "touchdown_6"
    assert report.recovery is not None
    assert report.recovery.start == pytest.approx(report.abort.time)
    rec = report.recovery
    assert not report.fell and report.recovered is True and rec.support == "double"
    assert 4 <= len(rec.steps) <= MAX_STEPS
    assert all(s.touchdown is not None for s in rec.steps)
    assert [s.cross for s in rec.steps[:3]] == [-1, 1, 1]
    assert rec.steps[3].foot == "left" and rec.steps[3].cross == 0
    last = rec.steps[3].landed
    assert last is not None and last[1] > rec.steps[2].landed[1] + 0.14  # type: ignore[index]


@pytest.mark.slow
def test_a_capture_point_the_cop_can_still_hold_sets_off_no_cross_over_behind(
    compiled_plans: CompiledPlans,
) -> None:
    # Seed 27182, trial 44 at 10 N·s (45°: forward and left) aborts in double support at
    # lift-off 7, ξ 2 cm inside the loaded left sole's outer edge: inside the CoP's reach
    # (the recovery's ZMP margin is 5 mm), outside the 2.5 cm hold margin of before. With
    # that margin the trailing right foot crossed behind at once, the push still acting;
    # its swing threw ξ 0.12 m out, and the robot fell. With the 1.5 cm margin (the ZMP
    # margin in force and 1 cm) the step comes 10 ms later and crosses in front.
    assert LIMITS.hold_margin == pytest.approx(STEP_ZMP_MARGIN + 0.01)
    report = campaign_run(compiled_plans, 44, "step", seed=27182, impulse=10.0)
    assert report.abort is not None and report.abort.event == "lift_off_7"
    rec = report.recovery
    assert rec is not None and not report.fell and report.recovered is True
    assert rec.steps and rec.steps[0].foot == "right" and rec.steps[0].cross == 1
    assert all(s.cross != -1 for s in rec.steps)
