"""Tests of contingent links end to end: the plan format, the DC check, the artifact, the CLIs."""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.cli import app as compile_app
from chekhov_compile.compiler import compile_document, compile_file
from chekhov_compile.contingent import prediction_name
from chekhov_compile.exceptions import NotControllableError, PlanError
from chekhov_compile.plan import parse_plan
from chekhov_run import ArtifactError, load
from chekhov_run.cli import app as run_app
from chekhov_run.io import layout
from chekhov_run.io.artifact import ContingentLink, Wait

PLANS = Path(__file__).resolve().parent.parent / "plans"
WAIT_PLAN = PLANS / "contingent-wait.yaml"

# The ball arrives 2-3 s after its launch; the foot must start 0.27-0.33 s before it
# arrives (the kick of tests/test_dc.py). Seen only on arrival, that is not DC.
KICK = """\
name: kick
events: [start, launch, ball_arrives, foot_start]
constraints:
  - {from: start, to: launch, min: 0.5, max: 0.5}
  - {from: launch, to: ball_arrives, min: 2.0, max: 3.0, contingent: true}
  - {from: foot_start, to: ball_arrives, min: 0.27, max: 0.33}
"""
OBSERVED = "max: 3.0, contingent: true, observation: {lead: 0.5, accuracy: 0.02}}"

NOT_DC = (
    "not dynamically controllable: constraints[2] (foot_start -> ball_arrives) requires at "
    "least 0.27 s, constraints[2] (foot_start -> ball_arrives) allows at most 0.33 s, "
    "constraints[1] (launch -> ball_arrives) (contingent) may take as long as 3 s, "
    "constraints[1] (launch -> ball_arrives) (contingent) may take as little as 2 s: whatever the "
    "executive does, the world can pick durations within the contingent links that break "
    "them by 0.94 s"
)

runner = CliRunner()


def edited(old: str, new: str, text: str = KICK) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def error_of(text: str) -> str:
    with pytest.raises(PlanError) as info:
        parse_plan(text, "kick.yaml")
    return str(info.value)


# --- the plan format -------------------------------------------------------------------


def test_a_contingent_link_and_its_observation_load() -> None:
    plan = parse_plan(edited("max: 3.0, contingent: true}", OBSERVED)).plan
    link = plan.constraints[1]
    assert link.contingent and (link.min, link.max) == (2.0, 3.0)
    assert link.observation is not None
    assert (link.observation.lead, link.observation.accuracy) == (0.5, 0.02)
    assert not plan.constraints[0].contingent and plan.constraints[0].observation is None


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "min: 2.0, max: 3.0, contingent",
            "min: 2.0, contingent",
            "kick.yaml:5:5: constraints[1]: a contingent link needs finite min and max [s] "
            "(the world picks t(to) − t(from) in [min, max]), got [2.0, .inf]",
        ),
        (
            "min: 2.0, max: 3.0, contingent",
            "min: -1.0, max: 3.0, contingent",
            "kick.yaml:5:5: constraints[1]: a contingent link needs 0 ≤ min [s] (to after "
            "from), got min -1.0",
        ),
        (
            "min: 2.0, max: 3.0, contingent",
            "min: 2.0, max: 2.0000004, contingent",
            "kick.yaml:5:5: constraints[1]: a contingent link needs min < max [s] (at least "
            "1e-06 [s] apart), got [2.0, 2.0000004]; a fixed duration is an ordinary "
            "constraint (drop contingent)",
        ),
        (
            "contingent: true}",
            "contingent: 1}",
            "kick.yaml:5:58: constraints[1].contingent: expected true or false, got 1",
        ),
        (
            "max: 0.5}",
            "max: 0.5, observation: {lead: 0.1, accuracy: 0.01}}",
            "kick.yaml:4:5: constraints[0]: observation is for contingent links only (add "
            "contingent: true, or drop observation)",
        ),
        (
            "contingent: true}",
            "contingent: true, observation: {lead: 2.5, accuracy: 0.02}}",
            "kick.yaml:5:5: constraints[1]: observation lead 2.5 [s] is longer than the "
            "link's min 2.0 [s]: the prediction would come before 'launch' happens (needs "
            "lead ≤ min)",
        ),
        (
            "contingent: true}",
            "contingent: true, observation: {lead: 0.5, accuracy: 0.6}}",
            "kick.yaml:5:76: constraints[1].observation: accuracy 0.6 [s] is larger than "
            "lead 0.5 [s]; a prediction needs 0 < accuracy ≤ lead (it comes no later than "
            "the earliest time it allows)",
        ),
        (
            "contingent: true}",
            "contingent: true, observation: {lead: 0.5, accuracy: 0}}",
            "kick.yaml:5:101: constraints[1].observation.accuracy: accuracy must be > 0 [s], "
            "got 0.0",
        ),
        (
            "contingent: true}",
            "contingent: true, observation: {lead: 0.5, accuracy: 1e-7}}",
            "kick.yaml:5:76: constraints[1].observation: accuracy 1e-07 [s] is below the "
            "compiler's time resolution of 1e-06 [s]",
        ),
    ],
)
def test_a_malformed_contingent_link_is_named_at_its_position(
    old: str, new: str, message: str
) -> None:
    assert error_of(edited(old, new)) == message


def test_an_event_that_finishes_two_contingent_links() -> None:
    text = KICK + "  - {from: start, to: ball_arrives, min: 2.4, max: 3.6, contingent: true}\n"
    assert error_of(text) == (
        "kick.yaml:7:19: constraints[3].to: event 'ball_arrives' is already the contingent "
        "event of constraints[1]; an event can finish one contingent link only"
    )


def test_an_activity_cannot_finish_at_a_contingent_event() -> None:
    text = KICK + (
        "systems:\n"
        "  foot: {kp: 25.0, kd: 9.0}\n"
        "activities:\n"
        "  - name: swing\n"
        "    system: foot\n"
        "    start: foot_start\n"
        "    finish: ball_arrives\n"
        "    setpoint_limits: {y: [-0.1, 0.1], ydot: [0.0, 0.0]}\n"
        "    goal: {y: [0.04, 0.06], ydot: [-0.02, 0.02]}\n"
    )
    assert error_of(text) == (
        "kick.yaml:13:5: activities[0].finish: activity 'swing' finishes at 'ball_arrives', "
        "the contingent event of constraints[1] that the world schedules; an activity must "
        "finish at an event the executive controls (finish it at an event of its own and "
        "constrain that event against 'ball_arrives')"
    )


def test_the_start_event_cannot_be_contingent() -> None:
    text = KICK + "  - {from: launch, to: start, min: 1.0, max: 2.0, contingent: true}\n"
    assert error_of(text) == (
        "kick.yaml:7:20: constraints[3].to: the plan's start event 'start' cannot be "
        "contingent: it happens at time 0, when the executive starts the plan"
    )


def test_a_cycle_of_contingent_links_is_named_once() -> None:
    text = KICK + "  - {from: ball_arrives, to: launch, min: 1.0, max: 2.0, contingent: true}\n"
    assert error_of(text) == (
        "kick.yaml:5:58: constraints[1].contingent: contingent links form a cycle: "
        "launch => ball_arrives => launch; a chain of contingent links must start at an "
        "event the executive schedules"
    )


def test_a_chain_of_contingent_links_is_allowed() -> None:
    text = KICK + "  - {from: ball_arrives, to: bounce, min: 0.1, max: 0.2, contingent: true}\n"
    text = text.replace("foot_start]", "foot_start, bounce]")
    plan = parse_plan(text).plan
    assert [c.contingent for c in plan.constraints] == [False, True, False, True]


# --- the DC check in the compiler ------------------------------------------------------


def test_a_plan_that_is_not_dc_fails_naming_its_constraints() -> None:
    with pytest.raises(NotControllableError) as info:
        compile_document(parse_plan(KICK, "kick.yaml"))
    assert str(info.value) == NOT_DC
    assert info.value.excess_seconds == pytest.approx(0.94)


def test_qsp_compile_exits_1_on_a_plan_that_is_not_dc(tmp_path: Path) -> None:
    plan = tmp_path / "kick.yaml"
    plan.write_text(KICK, encoding="utf-8")
    out = tmp_path / "kick.qcp.h5"
    result = runner.invoke(compile_app, ["compile", str(plan), "-o", str(out)])
    assert result.exit_code == 1, result.output
    assert result.output == NOT_DC + "\n"
    assert not out.exists()


def test_the_wait_plan_compiles_to_a_network_with_one_wait() -> None:
    compiled = compile_file(WAIT_PLAN)
    contingency = compiled.contingency
    assert contingency is not None
    names = contingency.network.event_names
    assert [
        (names[w.waiter], names[w.activation], names[w.contingent], w.delay_ticks)
        for w in contingency.network.waits
    ] == [("foot_start", "launch", "ball_arrives", 1_300_000)]
    assert compiled.summary() == (
        "4 events, 7 dispatchable edges, 1 contingent link (dynamically controllable, 1 wait)"
    )
    # The rest of the pipeline sees the link as the requirement [1, 2] s.
    assert compiled.network.window_seconds(1, 2) == (1.0, 2.0)


def test_an_observed_kick_is_dc_with_a_prediction_event() -> None:
    compiled = compile_document(parse_plan(edited("max: 3.0, contingent: true}", OBSERVED)))
    contingency = compiled.contingency
    assert contingency is not None
    network = contingency.network
    assert network.event_names[-1] == prediction_name("ball_arrives") == "ball_arrives (predicted)"
    assert contingency.predictions == (4,)
    assert contingency.link_of == (0, 0)
    assert [(lk.activation, lk.contingent, lk.lo, lk.hi) for lk in network.links] == [
        (1, 4, 1.5, 2.5),
        (4, 2, 0.48, 0.52),
    ]
    # The foot starts 0.19-0.21 s after the prediction (tests/test_dc.py's kick).
    assert (4, 3, 210_000) in network.edges and (3, 4, -190_000) in network.edges


def test_dc_includes_the_dynamics_windows_of_activities() -> None:
    """The plan alone is DC (finish when the ball comes); the dynamics need 0.3 s at least."""
    base = (PLANS / "one-activity.yaml").read_text(encoding="utf-8")
    text = base.replace("events: [start, arrived]", "events: [start, arrived, ball]")
    text = text.replace("min: 0.5, max: 2.0}", "min: 0.1, max: 2.0}")
    text += "  - {from: start, to: ball, min: 0.1, max: 1.0, contingent: true}\n"
    text += "  - {from: ball, to: arrived, min: -0.05, max: 0.05}\n"
    with pytest.raises(NotControllableError) as info:
        compile_document(parse_plan(text, "one.yaml"))
    assert str(info.value) == (
        "not dynamically controllable: constraints[2] (ball -> arrived) allows at most "
        "0.05 s, activity reach (start -> arrived, dynamics) requires at least 0.3 s, "
        "constraints[1] (start -> ball) (contingent) may take as little as 0.1 s: whatever "
        "the executive does, the world can pick durations within the contingent links that "
        "break them by 0.15 s"
    )


# --- the artifact ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def wait_artifact(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("contingent") / "contingent-wait.qcp.h5"
    return write_artifact(out, compile_file(WAIT_PLAN))


@pytest.fixture(scope="module")
def observed_artifact(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("contingent") / "kick.qcp.h5"
    document = parse_plan(edited("max: 3.0, contingent: true}", OBSERVED), "kick.yaml")
    return write_artifact(out, compile_document(document))


def test_the_reader_exposes_links_and_waits(wait_artifact: Path) -> None:
    qcp = load(wait_artifact)
    (link,) = qcp.contingent
    assert (link.constraint, link.from_event, link.to_event, link.lo, link.hi) == (
        1,
        "launch",
        "ball_arrives",
        1.0,
        2.0,
    )
    assert math.isnan(link.lead) and math.isnan(link.accuracy) and link.prediction is None
    assert qcp.waits == (
        Wait(
            waiter="foot_start",
            anchor="launch",
            release="ball_arrives",
            delay=1.3,
            delay_ticks=1_300_000,
            link=0,
        ),
    )
    assert qcp.waits[0].describe() == (
        "foot_start waits until launch + 1.3 s unless ball_arrives has happened"
    )
    assert qcp.dc_events == tuple(qcp.events)
    assert ("foot_start", "ball_arrives", 0.7) in qcp.dc_edges


def test_the_reader_exposes_the_prediction(observed_artifact: Path) -> None:
    qcp = load(observed_artifact)
    assert qcp.contingent == (
        ContingentLink(
            constraint=1,
            from_event="launch",
            to_event="ball_arrives",
            lo=2.0,
            hi=3.0,
            lead=0.5,
            accuracy=0.02,
            prediction="ball_arrives (predicted)",
        ),
    )
    assert qcp.dc_events == (*qcp.events, "ball_arrives (predicted)")
    assert ("ball_arrives (predicted)", "foot_start", 0.21) in qcp.dc_edges


def test_a_plan_without_links_has_no_contingent_group(shared_artifact: Path) -> None:
    with h5py.File(shared_artifact, "r") as f:
        assert layout.CONTINGENT not in f
    qcp = load(shared_artifact)
    assert qcp.contingent == () and qcp.waits == () and qcp.dc_events == ()


@pytest.fixture
def shared_artifact(tmp_path: Path) -> Path:
    return write_artifact(tmp_path / "timing.qcp.h5", compile_file(PLANS / "timing-only.yaml"))


@pytest.mark.parametrize(
    ("dataset", "value", "message"),
    [
        (layout.CONT_WAIT_WAITER, [9], "a wait refers to a missing event or link"),
        (layout.CONT_LINK_TO, [1], "a contingent link has bounds, events or a prediction"),
        (layout.CONT_LINK_MAX, [np.nan], "a contingent link has bounds, events or a prediction"),
        (layout.CONT_EDGES_TO, [0, 1], "edge arrays of unequal length"),
    ],
)
def test_a_damaged_contingent_group_is_refused_in_one_line(
    wait_artifact: Path, tmp_path: Path, dataset: str, value: list[float], message: str
) -> None:
    bad = tmp_path / "bad.qcp.h5"
    bad.write_bytes(wait_artifact.read_bytes())
    with h5py.File(bad, "r+") as f:
        dtype = f[dataset].dtype
        del f[dataset]
        f.create_dataset(dataset, data=np.array(value, dtype=dtype), fletcher32=True)
    with pytest.raises(ArtifactError) as info:
        load(bad)
    text = str(info.value)
    assert text.startswith(f"{bad}: damaged plan file: temporal/contingent: {message}"), text
    assert "\n" not in text


def test_a_missing_dataset_of_the_group_is_refused(wait_artifact: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.qcp.h5"
    bad.write_bytes(wait_artifact.read_bytes())
    with h5py.File(bad, "r+") as f:
        del f[layout.CONT_WAIT_DELAY]
    with pytest.raises(ArtifactError, match="temporal/contingent: incomplete"):
        load(bad)


# --- inspect and info ------------------------------------------------------------------

WORDS = [
    "contingent links: 1 (the world picks when; dynamically controllable with 1 wait(s) and "
    "7 edges)",
    "  ball_arrives happens 1 to 2 s after launch (constraints[1]), observed when it happens",
    "  wait: foot_start waits until launch + 1.3 s unless ball_arrives has happened",
]


def test_inspect_shows_links_and_waits_in_words(wait_artifact: Path) -> None:
    result = runner.invoke(compile_app, ["inspect", str(wait_artifact)])
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    start = lines.index(WORDS[0])
    assert lines[start : start + 3] == WORDS


def test_qcp_run_info_shows_links_and_waits_in_words(wait_artifact: Path) -> None:
    result = runner.invoke(run_app, ["info", str(wait_artifact)])
    assert result.exit_code == 0, result.output
    assert all(line in result.output.splitlines() for line in WORDS)


def test_inspect_says_how_a_link_is_predicted(observed_artifact: Path) -> None:
    result = runner.invoke(compile_app, ["inspect", str(observed_artifact)])
    assert result.exit_code == 0, result.output
    assert (
        "  ball_arrives happens 2 to 3 s after launch (constraints[1]), predicted 0.5 s "
        "ahead within ±0.02 s ('ball_arrives (predicted)')"
    ) in result.output.splitlines()
