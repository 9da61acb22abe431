"""The compile pipeline's flow tubes and controllability, end to end on small plans."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import CompiledPlans

from chekhov_compile.compiler import compile_document
from chekhov_compile.exceptions import (
    NegativeCycleError,
    UnboundedActivityError,
    UncontrollableActivityError,
)
from chekhov_compile.plan import parse_plan
from chekhov_run.core.siso import predict

ONE = """\
name: one
control_period: 0.01
events: [start, shifted]
systems:
  cm_y: {kp: 20.0, kd: 9.0}
activities:
  - name: shift_left
    system: cm_y
    start: start
    finish: shifted
    setpoint_limits: {y: [-0.12, 0.12], ydot: [0.0, 0.0]}
    init: {y: [-0.005, 0.005], ydot: [-0.01, 0.01]}
    goal: {y: [0.06, 0.09], ydot: [-0.05, 0.05]}
constraints:
  - {from: start, to: shifted, WINDOW}
"""


def compile_text(text: str, tubes: str = "constant"):  # type: ignore[no-untyped-def]
    # The windows below are the paper's constant sections'.
    return compile_document(parse_plan(text, "test.yaml"), tubes=tubes)


def test_too_short_a_window_names_what_the_dynamics_allow() -> None:
    with pytest.raises(UncontrollableActivityError) as info:
        compile_text(ONE.replace("WINDOW", "min: 0.3, max: 0.5"))
    assert str(info.value) == (
        "activity shift_left: no duration in [0.3, 0.5] s reaches the goal from its init "
        "region; the dynamics allow [0.7, 2.0] s (and maybe longer: durations were "
        "examined up to 2 s)"
    )


def test_an_activity_without_latest_finish_asks_for_a_bound() -> None:
    with pytest.raises(UnboundedActivityError) as info:
        compile_text(ONE.replace("WINDOW", "min: 0.3"))
    assert str(info.value) == (
        "activity shift_left: its finish has no finite latest time after its start; bound "
        "it with a constraint such as {from: start, to: shifted, max: 2.0}"
    )


def test_dynamics_tighten_the_window_and_every_kept_duration_is_controllable() -> None:
    compiled = compile_text(ONE.replace("WINDOW", "min: 0.3, max: 1.5"))
    (result,) = compiled.activities
    assert result.plan_window == pytest.approx((0.3, 1.5))
    assert result.kept == pytest.approx((0.7, 1.5))
    assert compiled.network.window_seconds(0, 1) == pytest.approx((0.7, 1.5))
    assert result.note is None
    # Brute force: from every corner of the init region, for a kept duration, some
    # constant admissible input lands in the goal; for 0.69 s none does.
    init = result.init
    assert init is not None
    v = np.linspace(*result.v_limits, 2001)
    for duration, expected in ((0.7, True), (1.1, True), (1.5, True), (0.69, False)):
        reached_all = True
        for corner in init:
            ends = predict(result.kp, result.kd, corner, v, np.full(len(v), duration))
            inside = (ends[:, 0] >= 0.06) & (ends[:, 0] <= 0.09) & (np.abs(ends[:, 1]) <= 0.05)
            reached_all &= bool(inside.any())
        assert reached_all == expected, duration


def test_sections_cover_every_control_step_up_to_the_latest_finish() -> None:
    compiled = compile_text(ONE.replace("WINDOW", "min: 0.3, max: 1.5"))
    (result,) = compiled.activities
    np.testing.assert_allclose(result.durations, np.arange(151) * 0.01, atol=1e-12)
    assert len(result.tubes.tubes[0].sections) == 151


def test_dynamics_that_contradict_other_constraints_are_a_named_cycle() -> None:
    # Each activity needs at least 0.7 s, one after the other, but the plan gives 1.2 s.
    second = ONE.split("activities:\n")[1].split("constraints:")[0]
    second = second.replace("shift_left", "shift_again").replace("start: start", "start: s2")
    second = second.replace("finish: shifted", "finish: later")
    text = (
        ONE.replace("events: [start, shifted]", "events: [start, shifted, s2, later]")
        .replace("constraints:\n", second + "constraints:\n")
        .replace("WINDOW", "max: 1.2")
        + "  - {from: shifted, to: s2, min: 0.0, max: 0.0}\n"
        + "  - {from: start, to: later, max: 1.2}\n"
    )
    with pytest.raises(NegativeCycleError) as info:
        compile_text(text)
    message = str(info.value)
    assert "activity shift_left (start -> shifted, dynamics)" in message
    assert "activity shift_again (s2 -> later, dynamics)" in message
    assert "constraints[2] (start -> later)" in message
    assert "contradict by 0.2 s" in message


def test_the_sway_plan_fans_out_over_the_successor_durations(
    compiled_plans: CompiledPlans,
) -> None:
    left, back = compiled_plans.compiled("sway").activities
    assert len(back.tubes.tubes) == 1
    assert len(left.tubes.tubes) > 1
    served = {j for tube in left.tubes.tubes for _, j in tube.successors}
    # Every duration the dynamics allow shift_back is served by some tube of shift_left.
    assert set(np.flatnonzero(back.allowed)) <= served


def test_lp_baseline_sections_lie_inside_the_exact_ones() -> None:
    path = Path(__file__).resolve().parent.parent / "plans" / "one-activity.yaml"
    document = parse_plan(path.read_text(), str(path))
    exact = compile_document(document, tubes="constant").activities[0].tubes.tubes[0].sections
    lp = compile_document(document, method="lp", tubes="constant")
    lp = lp.activities[0].tubes.tubes[0].sections
    assert len(exact) == len(lp)
    for k in range(1, len(lp), 7):
        vertices = lp.polygon(k)
        assert len(vertices) >= 3
        margins = np.min(exact.h[k][None, :] - vertices @ exact.normals[k].T, axis=1)
        assert np.all(margins >= -1e-7 * (1 + np.abs(vertices).max())), k


RINGING = """\
name: ringing
control_period: 0.01
events: [start, done]
systems:
  spring: {kp: 100.0, kd: 0.5}
activities:
  - name: settle
    system: spring
    start: start
    finish: done
    setpoint_limits: {y: [0.049, 0.051], ydot: [0.0, 0.0]}
    init: {y: [-0.001, 0.001], ydot: [-0.001, 0.001]}
    goal: {y: [0.0, 0.1], ydot: [-0.05, 0.05]}
constraints:
  - {from: start, to: done, min: 0.2, max: 1.0}
"""


def test_durations_in_several_runs_keep_the_longest_and_say_so() -> None:
    # A lightly damped spring passes its turning points (small velocity) near 0.31, 0.63
    # and 0.94 s: the goal is reachable only around those times.
    (result,) = compile_text(RINGING).activities
    assert result.kept == pytest.approx((0.62, 0.64))
    assert result.dynamics.first == pytest.approx(0.31)
    assert result.dynamics.last == pytest.approx(0.95)
    assert result.note == (
        "the dynamics allow durations that are not one interval; kept the longest run "
        "[0.62, 0.64] s, left out [0.31, 0.32] s, [0.94, 0.95] s"
    )


def zigzag(n: int) -> str:
    """A chain of ``n`` sways left and right on one system, one init region at its head."""
    events = ", ".join(f"e{i}" for i in range(n + 1))
    lines = [
        "name: zigzag",
        "control_period: 0.01",
        f"events: [{events}]",
        "systems:",
        "  cm_y: {kp: 20.0, kd: 9.0}",
        "activities:",
    ]
    for i in range(n):
        y = 0.07 if i % 2 == 0 else -0.07
        lines += [
            f"  - name: a{i}",
            "    system: cm_y",
            f"    start: e{i}",
            f"    finish: e{i + 1}",
            "    setpoint_limits: {y: [-0.12, 0.12], ydot: [0.0, 0.0]}",
            f"    goal: {{y: [{y - 0.015:.3f}, {y + 0.015:.3f}], ydot: [-0.05, 0.05]}}",
        ]
        if i == 0:
            lines.append("    init: {y: [-0.005, 0.005], ydot: [-0.01, 0.01]}")
        if i < n - 1:
            lines.append(f"    next: a{i + 1}")
    lines.append("constraints:")
    lines += [f"  - {{from: e{i}, to: e{i + 1}, min: 0.6, max: 1.2}}" for i in range(n)]
    return "\n".join(lines) + "\n"


@pytest.mark.slow
def test_a_long_chain_without_init_regions_fans_out_level_by_level() -> None:
    results = compile_text(zigzag(6)).activities
    # Each sway alone allows [0.84, 1.2] s after the first; together with its neighbours,
    # [0.85, 1.2] s with bounds on each pair's sum keeps every pair controllable.
    assert [r.kept for r in results] == [(0.68, 1.2)] + [(0.85, 1.2)] * 5
    assert [r.joint[2:] if r.joint else None for r in results] == (
        [(1.6, 2.4)] + [(1.76, 2.4)] * 4 + [None]
    )
    tubes = [len(r.tubes.tubes) for r in results]
    assert tubes[-1] == 1 and tubes == sorted(tubes, reverse=True)


def test_level_by_level_durations_equal_the_enumerated_sequences() -> None:
    from chekhov_compile.flowtubes import tubes as t
    from chekhov_compile.flowtubes.controllability import controllable_sequences
    from chekhov_compile.plan import region_vertices
    from chekhov_compile.temporal import compile_network

    document = parse_plan(zigzag(3), "zigzag")
    plan = document.plan
    from chekhov_compile.compiler import plan_constraints

    network = compile_network(list(plan.events), plan_constraints(document))
    index = {name: i for i, name in enumerate(plan.events)}
    (chain,) = t._chains(plan)
    grids = [t._grid(a, network, index, 10_000) for a in chain]
    acts = [
        t._chain_activity(plan, a, g, region_vertices(a.goal), "exact", "constant")
        for a, g in zip(chain, grids, strict=True)
    ]
    tubes = t.chain_tubes(acts)
    init = region_vertices(chain[0].init)  # type: ignore[arg-type]
    masks, pairs = t._levels(acts, tubes, init)
    sequences = controllable_sequences(init, acts, tubes)  # (c, 3) every sequence
    for level, mask in enumerate(masks):
        assert set(np.flatnonzero(mask)) == set(sequences[:, level])
    for level, pair in enumerate(pairs):
        assert pair is not None
        expected = {(int(i), int(j)) for i, j in sequences[:, level : level + 2]}
        assert set(zip(*np.nonzero(pair), strict=True)) == expected
