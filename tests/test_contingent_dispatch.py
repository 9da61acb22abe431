"""Contingent events in the dispatcher: the world's events, waits, predictions, clean aborts."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest
from conftest import CompiledPlans
from hypothesis import given, settings
from hypothesis import strategies as st
from test_inspect import PRECEDE

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_document
from chekhov_compile.exceptions import InconsistentPlanError, NotControllableError, PlanError
from chekhov_compile.plan import parse_plan
from chekhov_run import load
from chekhov_run.core.dcnetwork import dc_windows, network_of
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.records import RunReport
from chekhov_run.exceptions import DispatchError, PlantError
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.plants.world import ContingentScript, arrivals_of, parse_arrival, scripts_for
from chekhov_run.wiring import initial_states

PLANS = Path(__file__).resolve().parent.parent / "plans"
TPS = 1_000_000  # [ticks/s], the compiler's

# The ball arrives 2-3 s after its launch, predicted 0.5 s ahead to ±0.02 s; the foot
# starts 0.27-0.33 s before it arrives (tests/test_contingent.py's observed kick).
KICK = """\
name: kick
events: [start, launch, ball_arrives, foot_start]
constraints:
  - {from: start, to: launch, min: 0.5, max: 0.5}
  - {from: launch, to: ball_arrives, min: 2.0, max: 3.0, contingent: true,
     observation: {lead: 0.5, accuracy: 0.02}}
  - {from: foot_start, to: ball_arrives, min: 0.27, max: 0.33}
"""

# One activity (a PD servo's reach) whose finish must follow the ball within 0.3 s; the
# ball comes 0.8-1.5 s after the start, the reach's own window is [0.5, 2.0] s.
REACH = (
    (PLANS / "one-activity.yaml")
    .read_text(encoding="utf-8")
    .replace("events: [start, arrived]", "events: [start, ball, arrived]")
    + "  - {from: start, to: ball, min: 0.8, max: 1.5, contingent: true%s}\n"
    + "  - {from: ball, to: arrived, min: 0.0, max: 0.3}\n"
)
OBSERVED = ", observation: {lead: 0.4, accuracy: 0.02}"

# The foot must follow the ball within 5 ms: less than one control period.
QUICK = """\
name: quick
events: [start, ball, foot]
constraints:
  - {from: start, to: ball, min: 1.0, max: 2.0, contingent: true}
  - {from: ball, to: foot, min: 0.0, max: 0.005}
"""


def compiled(text: str, name: str, tmp: Path) -> QualitativeControlPlan:
    return load(write_artifact(tmp / f"{name}.qcp.h5", compile_document(parse_plan(text))))


@pytest.fixture(scope="module")
def wait(compiled_plans: CompiledPlans) -> QualitativeControlPlan:
    return compiled_plans.load("contingent-wait")


@pytest.fixture(scope="module")
def kick(tmp_path_factory: pytest.TempPathFactory) -> QualitativeControlPlan:
    return compiled(KICK, "kick", tmp_path_factory.mktemp("kick"))


@pytest.fixture(scope="module")
def reach(tmp_path_factory: pytest.TempPathFactory) -> QualitativeControlPlan:
    return compiled(REACH % "", "reach", tmp_path_factory.mktemp("reach"))


@pytest.fixture(scope="module")
def reach_observed(tmp_path_factory: pytest.TempPathFactory) -> QualitativeControlPlan:
    return compiled(REACH % OBSERVED, "reach-observed", tmp_path_factory.mktemp("reach"))


def run(qcp: QualitativeControlPlan, **scripts: ContingentScript) -> tuple[RunReport, Dispatcher]:
    plant = IdealPlant(initial_states(qcp), contingent=scripts)
    dispatcher = Dispatcher(qcp, plant)
    return dispatcher.run(), dispatcher


def ticks(report: RunReport, event: str) -> int:
    return round(report.event_time(event) * TPS)


def assert_meets_the_plan(qcp: QualitativeControlPlan, report: RunReport) -> None:
    """Every constraint of the plan, contingent links included, holds in exact ticks."""
    assert report.succeeded, report.abort
    assert sorted(e.name for e in report.events) == sorted(qcp.events)
    for c in parse_plan(qcp.plan_text).plan.constraints:
        gap = ticks(report, c.to_event) - ticks(report, c.from_event)
        lo, hi = c.min * TPS, c.max * TPS
        assert lo <= gap <= hi, f"{c.from_event} -> {c.to_event}: {gap} not in [{lo}, {hi}]"


# --- the world's events ----------------------------------------------------------------


def test_the_dispatcher_never_schedules_a_contingent_event(wait: QualitativeControlPlan) -> None:
    """Without a world that throws the ball, the ball never arrives: the run says so."""
    report, _ = run(wait)
    assert report.status == "aborted"
    assert [e.name for e in report.events] == ["start", "launch", "foot_start"]
    assert report.abort is not None
    assert report.abort.time == pytest.approx(2.51)
    assert report.abort.message == (
        "ball_arrives has not happened by 2.51 s: the plan expects it in [1.50, 2.50] s "
        "(constraints[1] (launch -> ball_arrives))"
    )


@pytest.mark.parametrize(
    "arrival", [1.0 + 0.05 * k for k in range(21)] + [1.0001, 1.234567, 1.2999, 1.3001, 1.9999]
)
def test_the_wait_plan_meets_every_constraint_for_arrivals_across_its_window(
    wait: QualitativeControlPlan, arrival: float
) -> None:
    report, _ = run(wait, ball_arrives=ContingentScript(arrival, after="launch"))
    assert_meets_the_plan(wait, report)
    ball, foot = ticks(report, "ball_arrives"), ticks(report, "foot_start")
    launch = ticks(report, "launch")
    assert ball == launch + round(arrival * TPS)  # the world's time, not a tick's
    assert [e.name for e in report.events if e.contingent] == ["ball_arrives"]
    # The wait: foot_start not before launch + 1.3 s unless the ball came first; it then
    # fires at the first tick at or after the ball (the one-tick reaction).
    release = launch + 1_300_000
    if ball < release:
        assert foot == -(-ball // 10_000) * 10_000
    else:
        assert foot == release


def test_the_wait_is_a_lower_bound_until_its_release(wait: QualitativeControlPlan) -> None:
    plant = IdealPlant({}, contingent={"ball_arrives": ContingentScript(1.7, after="launch")})
    dispatcher = Dispatcher(wait, plant)
    foot = wait.event_index("foot_start")
    for _ in range(100):  # to 1.0 s
        dispatcher.step()
        plant.advance(dispatcher.dt)
        dispatcher.tick += 1
    assert dispatcher.windows.window(foot) == (1.8, math.inf)  # its deadline is the ball's
    assert not dispatcher.windows.enabled(foot, 1.7)
    assert dispatcher.windows.enabled(foot, 1.8)


@pytest.mark.parametrize(
    ("arrival", "time", "message"),
    [
        (
            0.9,
            1.4,
            "ball_arrives happened at 1.40 s, outside its window [1.50, 2.50] s (1 to 2 s after "
            "launch at 0.50 s, constraints[1] (launch -> ball_arrives))",
        ),
        (
            2.1,
            2.51,
            "ball_arrives has not happened by 2.51 s: the plan expects it in [1.50, 2.50] s "
            "(constraints[1] (launch -> ball_arrives))",
        ),
    ],
)
def test_an_arrival_outside_the_window_aborts_naming_it(
    wait: QualitativeControlPlan, arrival: float, time: float, message: str
) -> None:
    report, _ = run(wait, ball_arrives=ContingentScript(arrival, after="launch"))
    assert report.status == "aborted" and report.abort is not None
    assert report.abort.message == message
    assert report.abort.time == pytest.approx(time)
    assert "ball_arrives" not in [e.name for e in report.events]


def test_a_reaction_faster_than_a_tick_aborts_naming_the_event(
    tmp_path: Path,
) -> None:
    quick = compiled(QUICK, "quick", tmp_path)
    report, _ = run(quick, ball=ContingentScript(1.234, after="start"))
    assert report.abort is not None
    assert report.abort.message == (
        "after ball at 1.234 s, foot can no longer happen: its window is [1.234, 1.239] s "
        "and the dispatcher, reacting at 1.24 s, is too late for it"
    )
    # On the tick grid it reacts in time.
    report, _ = run(quick, ball=ContingentScript(1.23, after="start"))
    assert_meets_the_plan(quick, report)
    assert report.event_time("foot") == pytest.approx(1.23)


# --- predictions -----------------------------------------------------------------------


@pytest.mark.parametrize("arrival", [2.0 + 0.1 * k for k in range(11)] + [2.3456])
@pytest.mark.parametrize("error", [-0.02, 0.0, 0.013])
def test_a_predicted_kick_meets_every_constraint_across_its_window(
    kick: QualitativeControlPlan, arrival: float, error: float
) -> None:
    script = ContingentScript(arrival, after="launch", predict_from=0.0, accuracy=0.02, error=error)
    report, _ = run(kick, ball_arrives=script)
    if not 2.0 <= arrival + error <= 3.0:
        # A prediction outside the link: the abort of a test below.
        assert report.abort is not None and "predicted at" in report.abort.message
        return
    ball = ticks(report, "ball_arrives")
    assert_meets_the_plan(kick, report)
    (prediction,) = report.predictions
    assert prediction.event == "ball_arrives"
    assert prediction.predicted == pytest.approx(0.5 + arrival + error)
    assert prediction.time == pytest.approx(prediction.predicted - 0.5)
    assert prediction.error == pytest.approx(-error)
    assert prediction.noticed - prediction.time < 0.01 + 1e-9  # the reaction slack
    # The foot starts 0.19-0.21 s after the prediction event (the DC network's edges).
    p = round(prediction.time * TPS)
    assert 190_000 <= ticks(report, "foot_start") - p <= 210_000
    assert ball == round((0.5 + arrival) * TPS)


def test_a_prediction_wrong_by_more_than_its_accuracy_aborts(
    kick: QualitativeControlPlan,
) -> None:
    script = ContingentScript(2.5, after="launch", predict_from=0.0, accuracy=0.01, error=0.03)
    report, _ = run(kick, ball_arrives=script)
    assert report.abort is not None
    assert report.abort.message == (
        "ball_arrives happened at 3.00 s, predicted at 3.03 s ± 0.01 s: it missed by 0.03 s "
        "(constraints[1] (launch -> ball_arrives))"
    )
    assert report.abort.time == pytest.approx(3.0)


@pytest.mark.parametrize(
    ("arrival", "time", "predicted"), [(1.8, 1.8, "2.30"), (3.3, 3.01, "3.80")]
)
def test_a_prediction_outside_the_link_aborts_before_the_arrival(
    kick: QualitativeControlPlan, arrival: float, time: float, predicted: str
) -> None:
    script = ContingentScript(arrival, after="launch", predict_from=0.0, accuracy=0.02)
    report, _ = run(kick, ball_arrives=script)
    assert report.abort is not None
    assert report.abort.message == (
        f"ball_arrives predicted at {predicted} s; constraints[1] (launch -> ball_arrives) "
        "lets it happen in [2.50, 3.50] s (2 to 3 s after launch at 0.50 s)"
    )
    assert report.abort.time == pytest.approx(time)
    assert report.abort.time < 0.5 + arrival


def test_a_prediction_the_tied_windows_cannot_meet_names_the_event(
    reach_observed: QualitativeControlPlan,
) -> None:
    """``arrived`` may happen at 1.8 s at the latest: a ball predicted at 1.9 s is too late."""
    script = ContingentScript(1.9, after="start", predict_from=0.0, accuracy=0.02)
    report, _ = run(reach_observed, ball=script)
    assert report.abort is not None
    assert report.abort.message == (
        "ball predicted at 1.90 s; arrived can happen in [1.11, 1.80] s, which needs ball "
        "in [0.81, 1.80] s"
    )
    assert report.abort.time == pytest.approx(1.11)


def test_a_prediction_coarser_than_the_plan_does_not_count(
    kick: QualitativeControlPlan,
) -> None:
    script = ContingentScript(2.5, after="launch", predict_from=0.0, accuracy=0.05)
    report, _ = run(kick, ball_arrives=script)
    assert report.abort is not None and not report.predictions
    assert report.abort.message == (
        "ball_arrives happened at 3.00 s before it was predicted: the plan expects a "
        "prediction 0.5 s ahead (constraints[1] (launch -> ball_arrives)); its predictions "
        "claimed ±0.05 s, the plan needs ±0.02 s"
    )


def test_a_missing_prediction_aborts_at_its_window_end(kick: QualitativeControlPlan) -> None:
    report, _ = run(kick, ball_arrives=ContingentScript(2.9, after="launch"))
    assert report.abort is not None
    assert report.abort.message == (
        "ball_arrives was not predicted by 3.01 s: the plan expects a prediction 0.5 s "
        "ahead of it (constraints[1] (launch -> ball_arrives))"
    )


def test_a_late_prediction_still_counts_at_its_own_time(kick: QualitativeControlPlan) -> None:
    """Predictions from 2.2 s after the launch: P is due at 2.5, noticed at 2.7 s."""
    script = ContingentScript(2.5, after="launch", predict_from=2.2, accuracy=0.02)
    report, _ = run(kick, ball_arrives=script)
    assert_meets_the_plan(kick, report)
    (prediction,) = report.predictions
    assert (prediction.time, prediction.noticed) == pytest.approx((2.5, 2.7))
    assert report.event_time("foot_start") == pytest.approx(2.7)


# --- activities ------------------------------------------------------------------------


@pytest.mark.parametrize("arrival", [0.8 + 0.05 * k for k in range(15)] + [0.8123, 1.4567])
def test_an_activity_tied_to_the_ball_succeeds_across_its_window(
    reach: QualitativeControlPlan, reach_observed: QualitativeControlPlan, arrival: float
) -> None:
    for qcp, predict in ((reach, None), (reach_observed, 0.0)):
        script = ContingentScript(arrival, after="start", predict_from=predict, accuracy=0.02)
        report, _ = run(qcp, ball=script)
        assert_meets_the_plan(qcp, report)
        record = report.activity("reach")
        assert record.finish_time == pytest.approx(report.event_time("arrived"))
        assert 0.04 <= record.end_state[0] <= 0.06  # in its goal


@pytest.mark.parametrize("where", [0.0, 0.25, 0.5, 0.75, 1.0])
def test_the_walk_meets_a_predicted_ball_across_its_window(
    compiled_plans: CompiledPlans, where: float
) -> None:
    """plans/walk-and-kick.yaml on the ideal plant: the kick on the ball, wherever it comes."""
    qcp = compiled_plans.load("walk-and-kick")
    (link,) = qcp.contingent
    arrival = link.lo + where * (link.hi - link.lo)
    report, _ = run(qcp, **scripts_for(qcp, {link.to_event: arrival}))
    assert_meets_the_plan(qcp, report)
    assert not any(e.forced for e in report.events)
    (prediction,) = report.predictions
    assert prediction.time == pytest.approx(arrival - link.lead)
    assert prediction.predicted == pytest.approx(arrival)


def test_an_activity_can_start_at_a_contingent_event(tmp_path: Path) -> None:
    text = (PLANS / "one-activity.yaml").read_text(encoding="utf-8")
    text = text.replace("events: [start, arrived]", "events: [start, ball, arrived]")
    text = text.replace("    start: start\n", "    start: ball\n")
    text = text.replace("{from: start, to: arrived,", "{from: ball, to: arrived,")
    text += "  - {from: start, to: ball, min: 0.2, max: 0.5, contingent: true}\n"
    qcp = compiled(text, "starts-at-ball", tmp_path)
    report, _ = run(qcp, ball=ContingentScript(0.333, after="start"))
    assert_meets_the_plan(qcp, report)
    assert report.activity("reach").start_time == pytest.approx(0.34)  # the next tick


def test_a_plan_without_links_ignores_the_world(compiled_plans: CompiledPlans) -> None:
    qcp = compiled_plans.load("one-activity")
    plain = Dispatcher(qcp, IdealPlant(initial_states(qcp))).run()
    scripted, _ = run(qcp, arrived=ContingentScript(0.1))
    assert scripted.status == plain.status == "succeeded"
    assert [(e.name, e.time) for e in scripted.events] == [(e.name, e.time) for e in plain.events]


# --- the scripts and the CLI's helpers --------------------------------------------------


def test_scripts_for_times_each_event_from_its_link(
    wait: QualitativeControlPlan, kick: QualitativeControlPlan
) -> None:
    assert scripts_for(wait, {"ball_arrives": 1.7}) == {
        "ball_arrives": ContingentScript(1.7, after="launch")
    }
    assert scripts_for(wait, {}) == {"ball_arrives": ContingentScript(1.5, after="launch")}
    assert scripts_for(kick, {"ball_arrives": 2.2}) == {
        "ball_arrives": ContingentScript(2.2, after="launch", predict_from=0.0, accuracy=0.02)
    }
    with pytest.raises(DispatchError) as info:
        scripts_for(wait, {"ball": 1.7})
    assert str(info.value) == (
        "ball: not a contingent event of plan 'contingent-wait'; its contingent events: "
        "ball_arrives"
    )
    report, _ = run(wait, **scripts_for(wait, arrivals_of(["ball_arrives:1.25"])))
    assert report.event_time("ball_arrives") == pytest.approx(1.75)


def test_parse_arrival_names_the_form() -> None:
    assert parse_arrival("ball_arrives:1.7") == ("ball_arrives", 1.7)
    for bad in ("ball_arrives", "ball_arrives:soon", ":1.7", "ball:nan"):
        with pytest.raises(DispatchError) as info:
            parse_arrival(bad)
        assert str(info.value) == (
            f"--arrive {bad!r}: expected EVENT:SECONDS, e.g. ball_arrives:1.7 (seconds after "
            "the event that starts its contingent link)"
        )


def test_a_script_refuses_non_finite_times() -> None:
    with pytest.raises(PlantError) as info:
        ContingentScript(math.inf)
    assert str(info.value) == (
        "a contingent script needs finite times [s] and an accuracy >= 0; got arrival inf, "
        "predict_from None, accuracy 0.0, error 0.0"
    )


# --- a property: dispatching a DC plan meets every constraint, whatever the world picks ---

Requirement = tuple[int, int, int | None, int | None]  # (i, j, lo, hi) in tenths of a second
Link = tuple[int, int, int, int]


@st.composite
def small_plans(draw: st.DrawFn) -> tuple[int, list[Requirement], list[Link]]:
    """2-4 events (``e0`` the start), 1-2 contingent links, 1-4 requirements, in 0.1 s."""
    n = draw(st.integers(2, 4))
    k = draw(st.integers(1, min(2, n - 1)))
    contingent = draw(st.permutations(range(1, n)))[:k]
    links: list[Link] = []
    for c in contingent:
        a = draw(st.sampled_from([a for a in range(n) if a != c and a not in contingent]))
        lo = draw(st.integers(0, 3))
        links.append((a, c, lo, lo + draw(st.integers(1, 3))))
    requirements: list[Requirement] = []
    for _ in range(draw(st.integers(1, 4))):
        i, j = draw(st.permutations(range(n)))[:2]
        lo = draw(st.one_of(st.none(), st.integers(-4, 4)))
        width = draw(st.integers(0, 4))
        hi = draw(st.one_of(st.none(), st.just((lo if lo is not None else 0) + width)))
        requirements.append((i, j, lo, hi))
    return n, requirements, links


def plan_text(n: int, requirements: list[Requirement], links: list[Link]) -> str:
    def bound(value: int | None, infinite: str) -> str:
        return infinite if value is None else f"{value / 10:g}"

    lines = ["name: property", f"events: [{', '.join(f'e{i}' for i in range(n))}]"]
    lines.append("constraints:")
    # The start comes first: the dispatcher fires it at 0 (the compiler does not ask).
    lines += [f"  - {{from: e0, to: e{i}, min: 0}}" for i in range(1, n)]
    for i, j, lo, hi in requirements:
        lines.append(
            f"  - {{from: e{i}, to: e{j}, min: {bound(lo, '-.inf')}, max: {bound(hi, '.inf')}}}"
        )
    for a, c, lo, hi in links:
        lines.append(
            f"  - {{from: e{a}, to: e{c}, min: {lo / 10:g}, max: {hi / 10:g}, contingent: true}}"
        )
    return "\n".join(lines) + "\n"


@settings(derandomize=True, max_examples=120, deadline=None)
@given(small_plans())
def test_a_dc_plan_dispatched_meets_every_constraint_for_every_duration(
    tmp_path_factory: pytest.TempPathFactory, net: tuple[int, list[Requirement], list[Link]]
) -> None:
    """Durations on the tick grid: the dispatcher reacts at once, the DC guarantee is exact."""
    n, requirements, links = net
    try:
        document = parse_plan(plan_text(n, requirements, links))
        result = compile_document(document)
    except (PlanError, NotControllableError, InconsistentPlanError):
        return
    qcp = load(write_artifact(tmp_path_factory.mktemp("p") / "p.qcp.h5", result))
    # A duration of 0 is left out: the world learns of the activation at its tick and
    # reports the event with the next period's observations, one tick late.
    grids = [range(max(lo, 1), hi + 1) for _, _, lo, hi in links]
    for durations in itertools.product(*grids):
        scripts = {
            f"e{c}": ContingentScript(d / 10, after=f"e{a}")
            for (a, c, _, _), d in zip(links, durations, strict=True)
        }
        report, _ = run(qcp, **scripts)
        assert_meets_the_plan(qcp, report)
    # Off the grid the dispatcher reacts up to a tick late: it meets every constraint or
    # aborts naming the event it is too late for; it never breaks one.
    for durations in itertools.product(*[(lo + 0.37, hi - 0.37) for _, _, lo, hi in links]):
        scripts = {
            f"e{c}": ContingentScript(d / 10, after=f"e{a}")
            for (a, c, _, _), d in zip(links, durations, strict=True)
        }
        report, _ = run(qcp, **scripts)
        if report.succeeded:
            assert_meets_the_plan(qcp, report)
        else:
            assert report.abort is not None
            assert "is too late for it" in report.abort.message, report.abort.message


# --- the run's log and summary ----------------------------------------------------------


def test_the_log_and_summary_mark_the_worlds_events_and_the_predictions(
    kick: QualitativeControlPlan, tmp_path: Path
) -> None:
    import h5py

    from chekhov_run.io.runlog import summarize, write_log

    script = ContingentScript(2.4, after="launch", predict_from=0.0, accuracy=0.02, error=0.01)
    report, dispatcher = run(kick, ball_arrives=script)
    assert report.succeeded, report.abort
    write_log(tmp_path / "run.h5", report, dispatcher.trace())
    with h5py.File(tmp_path / "run.h5") as f:
        names = list(f["events/name"].asstr()[:])
        observed = dict(zip(names, f["events/contingent"][:].tolist(), strict=True))
        assert observed.pop("ball_arrives") is True and not any(observed.values())
        assert list(f["predictions/event"].asstr()[:]) == ["ball_arrives"]
        assert f["predictions/predicted"][0] == pytest.approx(0.5 + 2.4 + 0.01)
        assert f["predictions/actual"][0] == pytest.approx(0.5 + 2.4)
    text = summarize(report)
    assert "(the world's: observed)" in text
    assert "predicted ball_arrives at 2.910 s ± 20 ms" in text and "(-10.0 ms)" in text


# --- the windows inspect and the API show -------------------------------------------------

# Hunsberger's precede case: B must come before C is seen, in [5, 8] s (tests/test_inspect.py).


@pytest.fixture(scope="module")
def precede(tmp_path_factory: pytest.TempPathFactory) -> QualitativeControlPlan:
    return compiled(PRECEDE, "precede", tmp_path_factory.mktemp("precede"))


def contingent_plan(
    name: str, compiled_plans: CompiledPlans, precede: QualitativeControlPlan
) -> QualitativeControlPlan:
    return precede if name == "precede" else compiled_plans.load(name)


CONTINGENT_PLANS = ["contingent-wait", "walk-and-kick", "precede"]


@pytest.mark.parametrize("name", CONTINGENT_PLANS)
def test_the_dispatcher_and_the_api_agree_at_t0(
    compiled_plans: CompiledPlans, precede: QualitativeControlPlan, name: str
) -> None:
    """One network; at t = 0 no dispatcher deadline before the end of the API's DC window.

    The dispatcher's windows at t = 0 are its current ones: no observation yet, so a wait
    is in force (the kick plan's lift_off_1: from 0.498 s); the API's is over every future
    (a prediction at 0.1 s releases it: from 0.4 s). Where no wait is in force they are the
    same: the precede case's B in [5, 8] s.
    """
    qcp = contingent_plan(name, compiled_plans, precede)
    dispatcher = Dispatcher(qcp, IdealPlant(initial_states(qcp)))
    dispatcher.step()  # the first tick: the start fires at 0
    windows = dispatcher.contingency
    assert windows is not None
    assert windows.network == network_of(qcp)
    api = qcp.dc_windows()
    dc = dc_windows(windows.network)
    assert dc is not None
    for i, event in enumerate(qcp.events):
        lo, hi = api[event].dc
        assert (lo, hi) == pytest.approx((dc[i][0] / TPS, dc[i][1] / TPS))
        now_hi = windows.window(i)[1]
        plan_hi = windows.planning_window(i)[1]
        assert now_hi >= hi - 1e-9 and plan_hi >= hi - 1e-9, event  # no earlier deadline
    if name == "precede":
        b = qcp.event_index("B")
        assert windows.window(b) == windows.planning_window(b) == api["B"].dc == (5.0, 8.0)
    if name == "walk-and-kick":
        # lift_off_1 waits until 0.498 s unless the ball's prediction comes first: at t = 0
        # the dispatcher holds it to 0.498 s; a prediction at 0.1 s would free it at 0.4 s.
        lift_off = qcp.event_index("lift_off_1")
        assert windows.window(lift_off) == pytest.approx((0.498, 1.0))
        assert api["lift_off_1"].dc == pytest.approx((0.4, 1.0))
        assert [w.describe() for w in api["lift_off_1"].waits] == [
            "waits for ball_arrives (predicted) or until 0.498 s"
        ]


def arrivals(link_lo: float, link_hi: float, count: int) -> list[float]:
    return [link_lo + (link_hi - link_lo) * k / (count - 1) for k in range(count)]


@pytest.mark.parametrize(
    ("name", "count"), [("contingent-wait", 11), ("precede", 11), ("walk-and-kick", 11)]
)
def test_every_run_happens_inside_the_windows_inspect_shows(
    compiled_plans: CompiledPlans, precede: QualitativeControlPlan, name: str, count: int
) -> None:
    """Dispatched across the link's window: every event inside its DC window.

    The earliest of the runs is the DC window's start where the dispatcher fires as early
    as it may (no activities): B at 5 s, foot_start at 1.5 s (the ball at 1 s after launch).
    """
    qcp = contingent_plan(name, compiled_plans, precede)
    api = qcp.dc_windows()
    (link,) = qcp.contingent
    earliest = dict.fromkeys(qcp.events, math.inf)
    for arrival in arrivals(link.lo, link.hi, count):
        report, _ = run(qcp, **scripts_for(qcp, {link.to_event: arrival}))
        assert_meets_the_plan(qcp, report)
        for record in report.events:
            lo, hi = api[record.name].dc
            assert lo - 1e-9 <= record.time <= hi + 1e-9, (arrival, record.name, record.time)
            earliest[record.name] = min(earliest[record.name], record.time)
    if not qcp.activities:
        assert earliest == pytest.approx({e: w.dc[0] for e, w in api.items()})


# --- the command line ---------------------------------------------------------------------


def test_qcp_run_arrive_plays_the_world_on_the_ideal_plant(compiled_plans: CompiledPlans) -> None:
    from typer.testing import CliRunner

    from chekhov_run.cli import app

    runner = CliRunner()
    art = str(compiled_plans.artifact("contingent-wait"))
    done = runner.invoke(app, ["run", art, "--arrive", "ball_arrives:1.2"])
    assert done.exit_code == 0, done.output
    assert "ball_arrives     1.7 s" in done.stdout and "(the world's: observed)" in done.stdout
    late = runner.invoke(app, ["run", art, "--arrive", "ball_arrives:2.5"])
    assert late.exit_code == 3
    assert "abort at 2.510 s: ball_arrives has not happened by 2.51 s: the plan expects it in " in (
        late.stdout
    )
    unknown = runner.invoke(app, ["run", art, "--arrive", "ball:1.2"])
    assert unknown.exit_code == 1 and unknown.stderr.splitlines() == [
        "error: ball: not a contingent event of plan 'contingent-wait'; its contingent events: "
        "ball_arrives"
    ]
    for bad, code in (
        (["--arrive", "ball"], 2),
        (["--arrive", "ball_arrives:1", "--plant", "biped"], 2),
    ):
        assert runner.invoke(app, ["run", art, *bad]).exit_code == code, bad
    biped = runner.invoke(app, ["run", art, "--plant", "biped"])
    assert biped.exit_code == 1 and "pass --ball-arrival T" in biped.stderr
