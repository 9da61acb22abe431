"""Stepwise (viable) sections on the dispatcher: room where the paper's tubes are thin, and
aborts only when no admissible setpoint sequence and timing could still succeed."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import CompiledPlans
from reachability import reach_margin

from chekhov_run.core.timing import candidate_ticks
from chekhov_run.dispatch.config import PRESETS, DispatchConfig
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump, jump_schedule
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.wiring import initial_states


@pytest.fixture(scope="module")
def stepwise(compiled_plans: CompiledPlans) -> dict[str, QualitativeControlPlan]:
    return {name: compiled_plans.load(name) for name in ("sway", "walk-2-steps")}


@pytest.fixture(scope="module")
def paper(constant_plans: CompiledPlans) -> dict[str, QualitativeControlPlan]:
    return {name: constant_plans.load(name) for name in ("sway", "walk-2-steps")}


def run(
    qcp: QualitativeControlPlan, jumps: list[StateJump], config: DispatchConfig, seed: int | None
) -> Dispatcher:
    d = Dispatcher(qcp, IdealPlant(initial_states(qcp, seed)), config)
    d.run(before_tick=jump_schedule(jumps))
    return d


def test_the_artifacts_say_their_kind(
    stepwise: dict[str, QualitativeControlPlan], paper: dict[str, QualitativeControlPlan]
) -> None:
    assert stepwise["sway"].tube_kind == "stepwise"
    assert paper["sway"].tube_kind == "constant"


def test_a_jump_the_paper_must_retime_is_absorbed_by_stepwise_sections(
    stepwise: dict[str, QualitativeControlPlan], paper: dict[str, QualitativeControlPlan]
) -> None:
    jump = [StateJump("cm_y", 0.7, 0.0, 0.6)]
    constant = run(paper["sway"], jump, PRESETS["greedy"], None).report()
    assert constant.succeeded and len(constant.retimings) == 1
    viable = run(stepwise["sway"], jump, PRESETS["greedy"], None).report()
    assert viable.succeeded, viable.abort
    assert viable.retimings == ()
    # Even the paper's dispatcher (no re-timing) gets through with stepwise sections.
    assert run(stepwise["sway"], jump, PRESETS["paper"], None).report().succeeded
    assert not run(paper["sway"], jump, PRESETS["paper"], None).report().succeeded


def test_undisturbed_walks_succeed_without_retiming(
    stepwise: dict[str, QualitativeControlPlan],
) -> None:
    for fire in ("greedy", "target"):
        report = run(stepwise["walk-2-steps"], [], DispatchConfig(fire=fire), None).report()
        assert report.succeeded, (fire, report.abort)
        assert report.retimings == ()


def _aborts(qcp: QualitativeControlPlan, count: int) -> list[Dispatcher]:
    """Seeded runs of the two-step walk with one large jump that ended in an abort."""
    rng = np.random.default_rng(20261216)
    systems = ("cm_x", "cm_y")
    out = []
    for _ in range(count):
        jump = StateJump(
            systems[int(rng.integers(2))],
            float(rng.uniform(0.1, 3.5)),
            0.0,
            float(rng.choice([-1.0, 1.0]) * rng.uniform(0.15, 0.4)),
        )
        d = run(qcp, [jump], PRESETS["greedy"], int(rng.integers(1000)))
        if d.status == "aborted":
            out.append(d)
    return out


@pytest.mark.slow
def test_every_abort_is_necessary_by_an_independent_lp(
    stepwise: dict[str, QualitativeControlPlan],
) -> None:
    """At an abort that blames one activity, no finish time its window still allows and no
    tube goal is reachable by any sequence of admissible setpoints (LP over sequences)."""
    qcp = stepwise["walk-2-steps"]
    aborted = _aborts(qcp, 40)
    checked = 0
    for d in aborted[:8]:
        abort = d.abort
        assert abort is not None
        if not abort.activity or "each alone could" in abort.message:
            continue  # a joint failure: the members' tubes disagree, not one state
        a = qcp.activities[abort.activity]
        window = d.windows.window(d.index[a.finish])
        ticks = candidate_ticks(d.tick, window, a.n_steps, d.dt)
        x = np.array(abort.state)
        for k in ticks - d.tick:
            for goal in a.tube_goals:
                best = reach_margin(a.kp, a.kd, d.dt, a.v_limits, goal, x, int(k))
                assert best < 1e-6, (abort.message, k, best)
        checked += 1
    assert checked >= 5, f"only {checked} single-activity aborts of {len(aborted)}"


def test_states_inside_a_stepwise_section_are_reachable_by_the_lp(
    stepwise: dict[str, QualitativeControlPlan],
) -> None:
    """The converse: vertices pulled 1 % toward the centroid can reach the goal."""
    qcp = stepwise["walk-2-steps"]
    rng = np.random.default_rng(3)
    checked = 0
    for a in list(qcp.activities.values())[:6]:
        for _ in range(3):
            tube, k = int(rng.integers(a.n_tubes)), int(rng.integers(1, a.n_steps + 1))
            poly = a.section(tube, k)
            if len(poly) < 3:
                continue
            v = poly[int(rng.integers(len(poly)))]
            x = v + 0.01 * (poly.mean(axis=0) - v)
            best = reach_margin(a.kp, a.kd, a.control_period, a.v_limits, a.tube_goals[tube], x, k)
            assert best >= -1e-9, (a.name, tube, k, best)
            checked += 1
    assert checked >= 15, f"only {checked} of 18 drawn sections have an area"
