"""The kick generator: the committed walk-and-kick plan, its contingent ball, its compilation."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from conftest import CompiledPlans
from test_gait import documented_defaults
from typer.testing import CliRunner

from chekhov_compile.check import check_artifact
from chekhov_compile.cli import app
from chekhov_compile.gait import GaitParameters
from chekhov_compile.kick import KickParameters, generate_kick, kick_command, nominal_kick_time
from chekhov_compile.plan import parse_plan
from chekhov_compile.plan.models import BoxRegion

PLANS = Path(__file__).resolve().parent.parent / "plans"
NAME = "walk-and-kick"
#: The committed plan's parameters (docs/kick.md documents them).
# The single support keeps 1.5 cm of ZMP margin, the plan its campaigns were measured on:
# at the gait's 1 cm the dispatched walk left touchdown_1 a window with no tick to spare
# until the biped preset kept targets off their windows' ends (the last test below,
# docs/robustness.md).
GAIT = GaitParameters(steps=2, single_support_zmp_margin=0.015)
KICK = KickParameters()


def test_committed_plan_is_the_generators_output() -> None:
    committed = (PLANS / f"{NAME}.yaml").read_text(encoding="utf-8")
    command = kick_command(GAIT, KICK, NAME)
    assert committed == generate_kick(GAIT, KICK, NAME), (
        f"plans/{NAME}.yaml is not what the kick generator writes; regenerate it with: {command}"
    )
    assert command in committed.splitlines()[1]


def test_docstring_defaults_are_the_fields_defaults() -> None:
    stated = documented_defaults(KickParameters.__doc__ or "")
    actual = {f.name: f.default for f in dataclasses.fields(KickParameters)}
    assert stated == actual


def test_generation_is_deterministic() -> None:
    kick = KickParameters(kick_speed=1.8)
    assert generate_kick(GAIT, kick, "a") == generate_kick(GAIT, kick, "a")


def test_the_cli_writes_the_committed_plan(tmp_path: Path) -> None:
    out = tmp_path / f"{NAME}.yaml"
    result = CliRunner().invoke(
        app,
        ["gait", "--kick", "--steps", "2", "--single-support-zmp-margin", "0.015", "-o", str(out)],
    )
    assert result.exit_code == 0, result.output
    assert out.read_text(encoding="utf-8") == (PLANS / f"{NAME}.yaml").read_text(encoding="utf-8")


def test_the_cli_takes_kick_options_only_with_kick(tmp_path: Path) -> None:
    out = tmp_path / "k.yaml"
    ok = CliRunner().invoke(app, ["gait", "--kick", "--kick-speed", "1.8", "-o", str(out)])
    assert ok.exit_code == 0, ok.output
    assert "--kick-speed 1.8" in out.read_text(encoding="utf-8").splitlines()[1]
    bad = CliRunner().invoke(app, ["gait", "--kick-speed", "1.8", "-o", str(out)])
    assert bad.exit_code == 2
    assert "unknown gait option '--kick-speed'" in bad.output


def test_the_ball_is_a_predicted_contingent_link_around_the_nominal_kick() -> None:
    plan = parse_plan(generate_kick(GAIT, KICK, NAME), NAME).plan
    links = [c for c in plan.constraints if c.contingent]
    assert len(links) == 1
    link = links[0]
    assert (link.from_event, link.to_event) == ("start", "ball_arrives")
    nominal = nominal_kick_time(GAIT, KICK)
    assert nominal == pytest.approx(2.8)
    assert link.min <= 0.85 * nominal and link.max >= 1.15 * nominal  # at least ±15 %
    assert link.observation is not None
    assert link.observation.lead == KICK.lead and link.observation.accuracy == KICK.accuracy
    meet = [c for c in plan.constraints if {c.from_event, c.to_event} == {"kick", "ball_arrives"}]
    assert len(meet) == 1 and meet[0].max - meet[0].min <= 0.1  # within tens of ms


def test_the_kick_swing_is_fast_and_within_the_channel_limits() -> None:
    plan = parse_plan(generate_kick(GAIT, KICK, NAME), NAME).plan
    kick = next(a for a in plan.activities if a.name == "kick_3_x")
    assert kick.system == "right_foot_x" and kick.finish == "kick"
    assert isinstance(kick.goal, BoxRegion)
    # [m/s] the foot at the contact, fast: 1.5 m/s, of which the ball's impact just before
    # the kick's tick may take 0.5 (KickParameters.impact_allowance).
    assert kick.goal.ydot[0] == pytest.approx(KICK.kick_speed - KICK.impact_allowance)
    assert kick.goal.ydot[0] >= 1.0
    carry = next(a for a in plan.activities if a.name == "carry_3")
    assert isinstance(carry.goal, BoxRegion)
    assert carry.goal.ydot[1] == pytest.approx(0.1 + KICK.impact_allowance)  # lifted by it
    assert kick.setpoint_limits.ydot[1] <= KICK.kick_velocity_setpoint


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"kick_speed": 4.0}, "kick_speed 4.0 m/s must be below kick_speed_max 2.5 m/s"),
        ({"kick_min": 0.3}, "kick_min 0.3 s is greater than kick_max 0.2 s"),
        ({"arrival_window": 1.2}, "arrival_window must be in (0, 1), got 1.2"),
        ({"accuracy": 2.4}, "accuracy 2.4 s must not exceed lead 2.3 s"),
        ({"lead": -1.0}, "lead must be positive, got -1.0"),
    ],
)
def test_bad_kick_parameters_raise_a_clear_error(options: dict[str, float], message: str) -> None:
    with pytest.raises(ValueError) as info:
        KickParameters(**options)
    assert str(info.value).startswith(message)


def test_a_lead_before_the_start_is_refused() -> None:
    with pytest.raises(ValueError, match=r"lead 2.5 s is longer than the ball's earliest arrival"):
        generate_kick(GAIT, KickParameters(lead=2.5), NAME)


def test_a_contact_outside_the_swing_is_refused() -> None:
    with pytest.raises(ValueError, match=r"contact_offset 0.3 m puts the contact at 0.7 m"):
        generate_kick(GAIT, KickParameters(contact_offset=0.3), NAME)


@pytest.mark.slow
def test_the_plan_compiles_dynamically_controllable_and_passes_the_checks(
    compiled_plans: CompiledPlans,
) -> None:
    compiled = compiled_plans.compiled(NAME)
    assert compiled.contingency is not None
    assert compiled.contingency.network.waits  # the steps wait for the prediction
    report = check_artifact(compiled_plans.artifact(NAME), samples=40, seed=1)
    assert report.samples == 40


@pytest.mark.slow
def test_the_walk_stretches_and_shrinks_to_the_ball(compiled_plans: CompiledPlans) -> None:
    qcp = compiled_plans.load(NAME)
    window = qcp.window("start", "kick")
    nominal = nominal_kick_time(GAIT, KICK)
    assert window[0] <= 0.85 * nominal and window[1] >= 1.15 * nominal


def test_ball_arrival_needs_the_biped(compiled_plans: CompiledPlans) -> None:
    from chekhov_run.cli import app as run_app

    artifact = compiled_plans.artifact("timing-only")
    result = CliRunner().invoke(run_app, ["run", str(artifact), "--ball-arrival", "2.8"])
    assert result.exit_code == 2
    assert "error: --ball-arrival needs --plant biped" in result.output


def test_a_plan_without_a_kick_is_refused_a_ball(compiled_plans: CompiledPlans) -> None:
    from chekhov_run.exceptions import DispatchError
    from chekhov_run.wiring import kick_of

    with pytest.raises(DispatchError, match=r"plan 'sway' has no kick: --ball-arrival needs"):
        kick_of(compiled_plans.load("sway"))


def test_the_kick_is_found_in_the_plan(compiled_plans: CompiledPlans) -> None:
    from chekhov_run.wiring import kick_of

    foot, contact = kick_of(compiled_plans.load(NAME))
    assert foot == "right"
    assert contact == pytest.approx(0.4)  # the sole passing the stance foot, plan coordinates


@pytest.mark.slow
def test_the_biped_walks_to_the_ball_and_kicks_it(
    compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    import json

    from chekhov_run.cli import app as run_app

    nominal = nominal_kick_time(GAIT, KICK)
    report = tmp_path / "kick.json"
    result = CliRunner().invoke(
        run_app,
        [
            "run",
            str(compiled_plans.artifact(NAME)),
            "--plant",
            "biped",
            "--ball-arrival",
            f"{nominal:g}",
            "--report",
            str(report),
        ],
    )
    assert "ball: arrived" in result.output, result.output
    data = json.loads(report.read_text())
    assert data["kicked"], result.output
    assert data["ball_speed_after"] >= 1.0
    assert abs(data["ball_arrival"] - nominal) <= 0.010
    assert abs(data["ball_predicted"] - data["ball_arrival"]) <= data["ball_prediction_accuracy"]
    kick = next(e for e in data["events"] if e["name"] == "kick")
    ball = next(e for e in data["events"] if e["name"] == "ball_arrives")
    assert ball["contingent"] and not kick["contingent"]
    assert abs(kick["time"] - ball["time"]) <= KICK.kick_tolerance + 0.01  # one tick
    assert [p["event"] for p in data["predictions"]] == ["ball_arrives"]


def test_a_tolerance_that_leaves_the_swing_no_start_is_refused() -> None:
    with pytest.raises(ValueError, match=r"kick_tolerance 0.05 s leaves the swing \[0.1, 0.2\] s"):
        generate_kick(GAIT, KickParameters(kick_tolerance=0.05), NAME)


@pytest.mark.slow
def test_with_a_1_cm_margin_the_kick_needs_targets_off_their_windows_ends(tmp_path: Path) -> None:
    """The gait's own margin (1 cm): the largest-margin target of ``apex_1`` is the last tick
    of its window, which leaves ``touchdown_1`` one tick; keeping 2 ticks from the ends
    (the biped preset's ``edge_ticks``) walks to the ball and kicks it."""
    from chekhov_compile.artifact_writer import write_artifact
    from chekhov_compile.compiler import compile_document
    from chekhov_run import load
    from chekhov_run.dispatch.dispatcher import Dispatcher
    from chekhov_run.wiring import build_ball_plant, default_config

    gait = GaitParameters(steps=2)
    text = generate_kick(gait, KICK, "kick-1cm")
    qcp = load(write_artifact(tmp_path / "kick.qcp.h5", compile_document(parse_plan(text))))
    arrival = 2.8  # [s] the ball's latest third
    outcomes = {}
    for edge_ticks in (0, 2):
        ball = build_ball_plant(qcp, None, arrival)
        config = default_config("biped").but(edge_ticks=edge_ticks)
        report = Dispatcher(qcp, ball.plant, config, origin=ball.origin).run()
        outcomes[edge_ticks] = report
    assert outcomes[0].abort is not None
    assert "touchdown_1 leaves no tick" in outcomes[0].abort.message
    assert outcomes[2].abort is None, outcomes[2].abort
    assert ball.world.kicked
