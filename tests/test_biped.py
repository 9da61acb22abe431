"""End-to-end tests of the MuJoCo biped plant: real physics, seeded (its speed: make bench)."""

from __future__ import annotations

import numpy as np
import pytest
from protocols import assert_implements

from chekhov_run.exceptions import PlantError
from chekhov_run.plants import ChannelState, Legged, Plant, Push
from chekhov_run.plants.biped.plant import CHANNELS, BipedConfig, BipedPlant
from chekhov_run.plants.biped.wbc import rotation_error
from chekhov_run.testing import scenarios
from chekhov_run.testing.harness import ChannelDrive, measure_tracking, measure_zmp_limit


@pytest.fixture
def plant() -> BipedPlant:
    return BipedPlant()


def test_biped_is_a_plant_with_feet(plant: BipedPlant) -> None:
    assert_implements(BipedPlant, Plant)
    assert_implements(BipedPlant, Legged, plant)
    assert isinstance(plant, Legged)


def test_the_pelvis_push_point_is_where_the_pelvis_is(plant: BipedPlant) -> None:
    pelvis = plant.body_position("pelvis")
    assert pelvis[2] == pytest.approx(0.861, abs=0.01)  # standing: docs/biped.md
    pelvis[2] = 0.0  # a copy
    assert plant.body_position("pelvis")[2] > 0.8
    assert plant.mass == pytest.approx(40.0, abs=0.5)
    with pytest.raises(PlantError, match=r"^unknown body 'tail'$"):
        plant.body_position("tail")
    assert plant.channels == CHANNELS
    assert plant.support == "double"


@pytest.mark.slow
def test_stands_ten_seconds_from_the_keyframe(plant: BipedPlant) -> None:
    z0 = float(plant.data.qpos[2])
    cm0 = np.array([plant.state("cm_x").y, plant.state("cm_y").y])
    events = plant.advance(10.0)  # its speed is measured by `make bench`, not asserted here
    assert plant.time == pytest.approx(10.0)
    assert abs(plant.data.qpos[2] - z0) < 0.005, "pelvis height drifted"
    assert plant.non_foot_contacts == 0
    assert not plant.fallen
    cm = np.array([plant.state("cm_x").y, plant.state("cm_y").y])
    assert np.linalg.norm(cm - cm0) < 0.002
    assert np.linalg.norm(rotation_error(plant.data.qpos[3:7])) < 0.01
    assert plant.fallbacks == 0
    assert [e.kind for e in events] == []


@pytest.mark.slow
def test_cm_sways_ten_cm_over_one_foot_following_the_pd_law(plant: BipedPlant) -> None:
    reports = scenarios.sway(plant, "left", 2.5)
    cm_y, cm_x = reports["cm_y"], reports["cm_x"]
    assert cm_y.y[-1] - cm_y.y[0] == pytest.approx(0.1, abs=0.002)
    # Stated bound: position within 2 [mm] of the law's open-loop prediction (aim: 1 cm).
    assert cm_y.max_pos_error < 0.002
    assert cm_x.max_pos_error < 0.001
    assert cm_y.rms_acc_error < 0.02  # [m/s²], against a peak demand of 1.2 [m/s²]
    assert plant.saturated_ticks == {"cm_x": 0, "cm_y": 0}
    zmp = plant.zmp()
    assert zmp[1] == pytest.approx(cm_y.y[-1], abs=0.003), "at rest the ZMP is under the CM"


@pytest.mark.slow
def test_lipm_form_follows_the_inverted_pendulum_law(plant: BipedPlant) -> None:
    """kp = −g/z, kd = 0, y_set = ZMP chosen each tick by a stabilizing feedback."""
    kp = plant.lipm_kp()
    omega2 = -kp
    y0 = plant.state("cm_y").y
    target = y0 + 0.05

    def zmp_feedback(t: float, s: ChannelState) -> tuple[float, float]:
        y, yd = s.y, s.yd
        return y + (9.0 * (y - target) + 6.0 * yd) / omega2, 0.0

    reports = measure_tracking(plant, {"cm_y": ChannelDrive(kp, 0.0, zmp_feedback)}, 1.0)
    rep = reports["cm_y"]
    assert rep.rms_acc_error < 0.02
    # Open loop the pendulum amplifies any error by e^{ωt} (~35 over 1 [s]); over the
    # 0.1 [s] a re-planning dispatcher looks ahead, the law holds to a fraction of a mm.
    assert rep.max_pos_error < 0.01
    assert rep.rms_horizon_error < 0.0005
    # Closed loop: y'' = −9 (y − target) − 6 y', critically damped at ω = 3 [rad/s].
    assert rep.y[-1] - y0 == pytest.approx(0.05 * (1.0 - 4.0 * np.exp(-3.0)), abs=0.002)


@pytest.mark.slow
def test_one_full_step_respects_torque_limits(plant: BipedPlant) -> None:
    result = scenarios.step(plant, "right", length=0.2)
    kinds = [(e.kind, e.subject) for e in result.events]
    assert ("liftoff", "right") in kinds
    assert ("touchdown", "right") in kinds
    assert kinds.count(("touchdown", "right")) == 1, "the landing bounced"
    assert result.touchdown_time > result.liftoff_time > 0.0
    assert result.step_length == pytest.approx(0.2, abs=0.01)
    assert plant.support == "double"
    assert result.cm_error < 0.015, "the CM did not end over the landed foot"
    assert result.max_torque_ratio <= 1.0
    assert not result.fallen
    assert plant.fallbacks == 0


@pytest.mark.slow
def test_a_fast_descent_lands_without_bouncing(plant: BipedPlant) -> None:
    # A stiff descent (ω = 30 [rad/s]) would bounce; the landing damping takes over at
    # first contact, so exactly one touchdown is observed and confirmed.
    result = scenarios.step(plant, "right", landing_gains=(900.0, 60.0), settle=0.5)
    kinds = [(e.kind, e.subject) for e in result.events]
    assert kinds.count(("touchdown", "right")) == 1
    assert kinds.count(("liftoff", "right")) == 1
    assert plant.support == "double"
    assert not result.fallen


@pytest.mark.slow
def test_acceleration_beyond_the_zmp_limit_saturates_the_cop_at_the_foot_edge(
    plant: BipedPlant,
) -> None:
    # 4 [m/s²] demanded at once: an implied ZMP 30 cm right of the CM, 17 cm off the feet.
    plant.set_gains("cm_y", 80.0, 18.0)
    plant.set_setpoints("cm_y", 0.05)
    cop_y = []
    events = []
    for _ in range(150):
        events += plant.advance(0.002)
        cop_y.append(plant.zmp()[1])
    # Accelerating the CM left pushes the CoP right, onto the right foot's outer edge.
    edge = plant.support_polygon()[:, 1].min()  # (−0.14 [m])
    limit = edge + plant.config.zmp_margin  # (−0.125 [m])
    saturated = [e for e in events if e.kind == "zmp_saturated" and e.subject == "cm_y"]
    released = [e for e in events if e.kind == "zmp_released" and e.subject == "cm_y"]
    assert saturated and saturated[0].time < 0.002
    assert saturated[0].detail == "ZMP demanded -0.300 [m], limited to -0.125 [m]"
    assert released and 0.05 < released[0].time < 0.1
    while_bound = np.array(cop_y[: round(released[0].time / 0.002) - 1])
    # The measured CoP sits on the limit while it binds (contact transients aside) and
    # never leaves the support.
    assert np.median(while_bound) == pytest.approx(limit, abs=0.002)
    assert min(cop_y) > edge
    assert not any(e.subject == "cm_x" for e in events), "only the demanding channel binds"
    assert plant.saturated_ticks["cm_y"] > 50
    assert np.linalg.norm(rotation_error(plant.data.qpos[3:7])) < 0.01, "pelvis tipped"
    plant.advance(1.0)
    assert plant.state("cm_y").y == pytest.approx(0.05, abs=0.002)
    assert not plant.fallen


@pytest.mark.slow
def test_qp_failure_holds_the_last_torques_and_the_run_goes_on(plant: BipedPlant) -> None:
    plant.advance(0.1)
    held = plant.data.ctrl.copy()
    plant.controller.force_failures(30)
    events = plant.advance(0.005)
    assert np.array_equal(plant.data.ctrl, held)
    events += plant.advance(1.0)
    assert plant.fallbacks == 30
    fallback = [e for e in events if e.kind == "qp_fallback"]
    assert len(fallback) == 1
    assert fallback[0].detail == "holding last torques: forced failure (test hook)"
    assert plant.controller.last_status == "ok"
    assert not plant.fallen


@pytest.mark.slow
def test_a_sideways_push_is_absorbed(plant: BipedPlant) -> None:
    pelvis = plant.data.xpos[plant.model.body("pelvis").id].copy()
    plant.push(Push.of([0.0, 60.0, 0.0], pelvis, 0.1))
    plant.advance(0.3)
    moved = plant.state("cm_y").y
    assert moved > 0.005
    plant.advance(2.0)
    assert abs(plant.state("cm_y").y) < 0.005
    assert not plant.fallen


@pytest.mark.slow
def test_slower_control_rate_holds_torques_between_ticks() -> None:
    plant = BipedPlant(BipedConfig(control_period=0.004))
    plant.advance(1.0)
    assert plant.times.ticks == 250
    assert plant.times.steps == 1000
    assert not plant.fallen


def test_unknown_channel_is_named_with_the_alternatives(plant: BipedPlant) -> None:
    with pytest.raises(PlantError) as info:
        plant.state("cm_z")
    assert str(info.value) == (
        "unknown channel 'cm_z'; available: cm_x, cm_y, left_foot_x, left_foot_y, "
        "left_foot_z, right_foot_x, right_foot_y, right_foot_z"
    )


def test_single_to_single_support_must_pass_through_double(plant: BipedPlant) -> None:
    plant.set_support("left")
    with pytest.raises(PlantError) as info:
        plant.set_support("right")
    assert str(info.value) == (
        "cannot switch from left support to right support directly; "
        "command double support and wait for the touchdown first"
    )


@pytest.mark.parametrize("name", ["zmp_margin", "single_support_zmp_margin"])
@pytest.mark.parametrize("value", [-0.001, float("nan")])
def test_a_bad_zmp_margin_is_refused(name: str, value: float) -> None:
    with pytest.raises(PlantError) as info:
        BipedConfig(**{name: value})  # type: ignore[arg-type]
    assert str(info.value) == f"{name} must be a finite distance >= 0 [m]; got {value}"


def test_a_negative_swing_ramp_is_refused() -> None:
    with pytest.raises(PlantError) as info:
        BipedConfig(swing_ramp=-0.1)
    assert str(info.value) == "swing_ramp must be a finite duration >= 0 [s]; got -0.1"


def test_the_swing_ramp_spreads_the_lift_off_demand() -> None:
    """Right after lift-off the sole's forward demand is t/ramp of the law's."""
    demands = {}
    for ramp in (0.0, 0.15):
        plant = BipedPlant(BipedConfig(swing_ramp=ramp))
        scenarios.sway(plant, "left", 1.5)
        x0 = plant.state("right_foot_x").y
        plant.set_support("left")
        plant.set_setpoints("right_foot_x", x0 + 0.1)  # the law asks 400 s⁻² · 0.1 m = 40 m/s²
        plant.advance(0.005)  # the last tick 4 ms after the switch
        demands[ramp] = float(plant.last_swing_acc["right"][0])
    # Without the ramp the sole has started: 400 (0.1 − y) − 40 ẏ ≈ 34 m/s² at 4 ms.
    assert demands[0.0] > 25.0
    assert demands[0.15] == pytest.approx(40.0 * 0.004 / 0.15, rel=0.25)


def test_bad_control_period_is_refused() -> None:
    with pytest.raises(PlantError) as info:
        BipedPlant(BipedConfig(control_period=0.0015))
    assert str(info.value) == (
        "control_period must be a multiple of the physics step 0.001 [s]; got 0.0015 [s]"
    )


def test_stored_setpoints_do_not_alias(plant: BipedPlant) -> None:
    command = plant.command("cm_x")
    command.y_set = 5.0
    assert plant.command("cm_x").y_set != 5.0


def test_zmp_limit_binds_when_the_cop_reaches_the_support_edge() -> None:
    plant = BipedPlant()
    edge = plant.support_polygon()[:, 1].max()  # outer edge of the left foot, 0.14 [m]
    report = measure_zmp_limit(BipedPlant, "cm_y", +1, resolution=0.002)
    assert report.first_bound - report.largest_free <= 0.002
    # It binds no later than the LIPM test (ZMP projected into the support less the
    # margin) and, in fact, earlier: the legs' angular momentum moves the CoP ahead of
    # the LIPM ZMP, and it is the CoP that reaches the edge.
    assert report.first_bound <= edge - plant.config.zmp_margin - plant.state("cm_y").y
    assert edge - 0.02 < report.cop_at_free < edge
    # The least corner force (5 [N] on the six other corners) keeps the CoP 1.4 [cm] in.
    assert report.cop_at_bound == pytest.approx(edge - 0.014, abs=0.003)
    assert report.largest_free > 0.09


@pytest.mark.slow
def test_swing_foot_follows_its_law_in_single_support(plant: BipedPlant) -> None:
    scenarios.sway(plant, "left", 1.5)
    plant.set_support("left")
    z0 = plant.state("right_foot_z").y
    reports = measure_tracking(plant, {"right_foot_z": ChannelDrive(400.0, 40.0, z0 + 0.05)}, 0.35)
    rep = reports["right_foot_z"]
    assert rep.y[-1] - z0 == pytest.approx(0.05, abs=0.001)
    assert rep.max_pos_error < 0.001
    assert plant.support == "left"


@pytest.mark.slow
def test_same_seed_same_run_and_the_noisy_start_still_stands() -> None:
    config = BipedConfig(init_noise=0.02, seed=3)
    a, b = BipedPlant(config), BipedPlant(config)
    assert not np.array_equal(a.data.qpos, BipedPlant().data.qpos)
    a.advance(1.0)
    b.advance(1.0)
    assert np.array_equal(a.data.qpos, b.data.qpos)
    assert not a.fallen


def test_push_needs_a_known_body_and_a_positive_duration(plant: BipedPlant) -> None:
    with pytest.raises(PlantError) as info:
        plant.push(Push.of([1, 0, 0], [0, 0, 1], 0.1, body="head"))
    assert str(info.value) == "unknown body 'head' to push"
    with pytest.raises(PlantError) as info:
        plant.push(Push.of([1, 0, 0], [0, 0, 1], 0.0))
    assert str(info.value) == "a push lasts > 0 [s]; got 0.0 [s]"


def test_cop_at_the_edge_before_the_lipm_limit_is_reported(plant: BipedPlant) -> None:
    # 12 [cm]: inside the LIPM limit (12.5 [cm]), but the legs' angular momentum puts the
    # CoP ahead of the LIPM ZMP, on the edge: the QP falls short and the plant says why.
    plant.set_gains("cm_y", plant.lipm_kp(), 0.0)
    plant.set_setpoints("cm_y", plant.state("cm_y").y + 0.12)
    events = plant.advance(0.01)
    saturated = [e for e in events if e.kind == "zmp_saturated" and e.subject == "cm_y"]
    assert saturated
    assert saturated[0].detail.endswith("delivered: the CoP is at the support edge")
    assert plant.shortfall_ticks == {"cm_x": 0, "cm_y": 0}


@pytest.mark.slow
def test_step_target_out_of_reach_is_a_shortfall_not_a_zmp_limit(plant: BipedPlant) -> None:
    result = scenarios.step(plant, "right", settle=1.0)
    late = [e for e in result.events if e.kind == "zmp_saturated" and e.time > 3.3]
    assert late == []
    # The stretched rear leg cannot carry the CM the last few mm at the standing height.
    assert plant.shortfall_ticks["cm_x"] > 20


def test_the_biped_refuses_a_state_jump_and_says_to_push() -> None:
    from chekhov_run.exceptions import PlantError
    from chekhov_run.plants.biped.plant import BipedPlant

    plant = BipedPlant()
    with pytest.raises(PlantError) as info:
        plant.jump("cm_y", 0.0, 0.1)
    assert str(info.value) == (
        "the biped cannot jump the state of 'cm_y'; push it instead "
        "(qcp-run run --push cm_y:TIME:0:DYD delivers a pelvis push)"
    )
    assert plant.fallen is False
    assert plant.may_finish(["cm_y"], [])  # no swing ends: nothing to wait for
