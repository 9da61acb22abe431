"""Tests of Theorem 1 (controllable durations) and chained flow tubes against simulation."""

from __future__ import annotations

import numpy as np
import pytest
from tube_problems import simulate_reaches

from chekhov_compile.exceptions import DynamicsError, FanOutError, UncontrollableActivityError
from chekhov_compile.flowtubes import controllability as ct
from chekhov_compile.flowtubes import cross_sections as cs
from chekhov_compile.flowtubes import polygon
from chekhov_run.core import siso

KP, KD = 4.0, 4.0  # critically damped [1/s^2], [1/s]
V = siso.input_interval(KP, KD, (0.0, 0.15), (0.0, 0.0))  # [m/s^2]
V_CHAIN = siso.input_interval(KP, KD, (0.0, 0.25), (0.0, 0.0))  # [m/s^2]
INIT = polygon.box((-0.01, 0.01), (-0.01, 0.01))
GRID = np.round(np.arange(0, 301) * 0.01, 10)  # [s]


def shift_sections() -> cs.CrossSections:
    return cs.compute_cross_sections(KP, KD, polygon.box((0.09, 0.11), (-0.02, 0.02)), V, GRID)


def test_duration_window_reports_contiguity_and_gaps() -> None:
    d = np.arange(8) * 0.1
    w = ct.duration_window(d, [0, 1, 1, 0, 0, 1, 0, 1])
    assert w.first == pytest.approx(0.1) and w.last == pytest.approx(0.7)
    assert not w.contiguous
    assert np.allclose(w.gaps, ((0.3, 0.4), (0.6, 0.6)))
    assert ct.duration_window(d, [0, 1, 1, 1, 0, 0, 0, 0]).contiguous
    assert ct.duration_window(d, np.zeros(8)) == ct.DurationWindow(None, None, False, ())


def test_uncontrollable_activity_error_names_both_windows() -> None:
    with pytest.raises(UncontrollableActivityError) as info:
        ct.check_controllable("shift_back", INIT, shift_sections(), (0.3, 0.5))
    assert str(info.value) == (
        "activity shift_back: no duration in [0.3, 0.5] s reaches the goal from its init "
        "region; the dynamics allow [1.9, 3.0] s"
    )
    assert isinstance(info.value, DynamicsError)
    assert info.value.activity == "shift_back"
    assert info.value.requested == (0.3, 0.5) and info.value.allowed == (1.9, 3.0)


def test_uncontrollable_message_lists_gaps_and_the_empty_case() -> None:
    w = ct.DurationWindow(0.51, 1.92, False, ((0.77, 1.84),))
    assert ct.uncontrollable_message("sway", (0.0, 0.3), w, 3.0) == (
        "activity sway: no duration in [0.0, 0.3] s reaches the goal from its init region; "
        "the dynamics allow [0.51, 1.92] s except [0.77, 1.84] s"
    )
    none = ct.DurationWindow(None, None, False, ())
    assert ct.uncontrollable_message("sway", (0.0, 0.3), none, 3.0).endswith(
        "; the dynamics allow no duration up to 3.0 s"
    )


def test_check_controllable_restricts_to_the_requested_window() -> None:
    mask, window = ct.check_controllable("shift", INIT, shift_sections(), (2.0, 2.5))
    assert window == ct.DurationWindow(2.0, 2.5, True, ())
    assert mask.sum() == 51


def test_an_oscillating_system_has_a_window_with_gaps() -> None:
    kp, kd = 25.0, 0.5
    v = siso.input_interval(kp, kd, (0.1, 0.12), (0.0, 0.0))
    sec = cs.compute_cross_sections(kp, kd, polygon.box((0.19, 0.25), (-0.3, 0.3)), v, GRID)
    init = polygon.box((-0.005, 0.005), (-0.005, 0.005))
    w = ct.duration_window(GRID, ct.controllable_durations(init, sec))
    assert not w.contiguous and w.gaps == ((0.77, 1.84),)


@pytest.mark.parametrize(("kp", "kd"), [(KP, KD), (25.0, 0.5), (-13.0, 0.0), (0.0, 2.0)])
def test_controllable_durations_agree_with_simulating_the_region(kp: float, kd: float) -> None:
    # The LIPM speeds up under a constant ZMP: give its goal room in velocity.
    goal = polygon.box((0.09, 0.11), (-0.3, 0.3) if kp < 0 else (-0.05, 0.05))
    v = (-1.0, 1.5) if kp <= 0 else siso.input_interval(kp, kd, (-0.2, 0.2), (0.0, 0.0))
    d = GRID[::10]
    sec = cs.compute_cross_sections(kp, kd, goal, v, d)
    mask = ct.controllable_durations(INIT + [0.05, 0.0], sec)
    samples = np.vstack([INIT, np.random.default_rng(1).uniform(-0.01, 0.01, (20, 2))])
    samples = samples + [0.05, 0.0]
    for k, dk in enumerate(d):
        margin = float(np.min(sec.margins(INIT[0] + [0.05, 0.0])[k]))
        all_ok = all(simulate_reaches(kp, kd, goal, v, x, dk) for x in samples)
        vertex_ok = all(
            simulate_reaches(kp, kd, goal, v, x, dk, tol=0.0) for x in INIT + [0.05, 0.0]
        )
        if abs(margin) > 1e-7:
            assert mask[k] == all_ok == vertex_ok, (k, dk)
    assert mask.any() and not mask.all()


# --- chains ------------------------------------------------------------------------------


def two_step_chain(explicit: bool = False) -> list[ct.ChainActivity]:
    d = np.round(np.arange(16) * 0.1, 10)
    first = ct.ChainActivity(
        name="step_1",
        goal=polygon.box((0.05, 0.15), (-0.3, 0.3)),
        kp=KP,
        kd=KD,
        v_limits=V_CHAIN,
        durations=d,
        admissible=d >= 0.5,
        explicit_goal=explicit,
    )
    second = ct.ChainActivity(
        name="step_2",
        goal=polygon.box((0.18, 0.22), (-0.05, 0.05)),
        kp=KP,
        kd=KD,
        v_limits=V_CHAIN,
        durations=d,
        admissible=(d >= 0.6) & (d <= 1.2),
    )
    return [first, second]


def test_chain_fans_out_once_per_distinct_goal() -> None:
    acts = two_step_chain()
    chain = ct.chain_tubes(acts)
    assert [c.activity for c in chain] == ["step_1", "step_2"]
    assert len(chain[1].tubes) == 1 and chain[1].tubes[0].successors == ()
    served = sorted(j for tube in chain[0].tubes for _, j in tube.successors)
    assert len(served) == len(set(served))  # each successor duration serves one goal
    assert set(served) <= set(np.flatnonzero(acts[1].admissible))
    for tube in chain[0].tubes:
        (t, j), *_ = tube.successors
        expected = polygon.clip_convex(acts[0].goal, chain[1].tubes[t].sections.polygon(j))
        np.testing.assert_array_equal(tube.goal, expected)
        assert polygon.contains(acts[0].goal, tube.goal, 1e-12).all()


@pytest.mark.slow
def test_chained_tubes_agree_with_two_step_simulation() -> None:
    acts = two_step_chain()
    first, second = acts
    chain = ct.chain_tubes(acts)
    s_tube = chain[1].tubes[0]
    rng = np.random.default_rng(7)
    for tube in chain[0].tubes:
        for _, j in tube.successors:
            d2 = second.durations[j]
            # Oracle goal: G_1 and the H-form of CS_2(d2), stacked (no clipping).
            gn, gh = polygon.halfplanes(first.goal)
            normals = np.vstack([gn, s_tube.sections.normals[j]])
            offsets = np.concatenate([gh, s_tube.sections.h[j]])
            for k in (6, 15):
                d1 = first.durations[k]
                phi, gamma = siso.transition(KP, KD, [d1])
                p = tube.sections.polygon(k)
                scale = 1.0 + np.max(np.abs(p))
                for x0 in p:  # every vertex: a v1 into G_1 n CS_2(d2), then a v2 into G_2
                    lo, hi = siso.feasible_inputs(
                        phi[0], gamma[0], x0, normals, offsets + 1e-9, V_CHAIN
                    )
                    assert lo <= hi
                    x1 = siso.predict(KP, KD, x0, 0.5 * (lo + hi), d1)[0]
                    assert polygon.contains(first.goal, x1, 1e-9).all()
                    assert simulate_reaches(KP, KD, second.goal, V_CHAIN, x1, d2)
                n_out, _ = polygon.halfplanes(p)
                mids = 0.5 * (p + np.roll(p, -1, axis=0)) + 1e-6 * scale * n_out
                for x0 in mids:  # just outside: no v1 works
                    lo, hi = siso.feasible_inputs(phi[0], gamma[0], x0, normals, offsets, V_CHAIN)
                    assert lo > hi
    # Random search over (x0, v1, v2): whatever succeeds lies in the matching tube.
    d1, k = first.durations[9], 9
    v_grid = np.linspace(*V_CHAIN, 41)
    found = 0
    for x0 in rng.uniform([-0.2, -0.6], [0.3, 0.6], size=(120, 2)):
        x1s = siso.predict(KP, KD, np.broadcast_to(x0, (41, 2)), v_grid, np.full(41, d1))
        for x1 in x1s[polygon.contains(first.goal, x1s)]:
            for j in np.flatnonzero(second.admissible):
                x2s = siso.predict(
                    KP, KD, np.broadcast_to(x1, (41, 2)), v_grid, np.full(41, second.durations[j])
                )
                if polygon.contains(second.goal, x2s).any():
                    found += 1
                    tube = next(t for t in chain[0].tubes if any(jj == j for _, jj in t.successors))
                    assert tube.sections.contains(x0, tol=1e-9)[k]
    assert found > 0


def test_controllable_sequences_follow_the_fan_out_index() -> None:
    acts = two_step_chain()
    chain = ct.chain_tubes(acts)
    init = polygon.box((-0.005, 0.005), (-0.005, 0.005))
    seqs = ct.controllable_sequences(init, acts, chain)
    assert seqs.shape[1] == 2 and len(seqs) > 0
    for i1, i2 in seqs:
        assert acts[0].admissible[i1] and acts[1].admissible[i2]
        tube = next(t for t in chain[0].tubes if any(j == i2 for _, j in t.successors))
        assert ct.controllable_durations(init, tube.sections)[i1]


def test_explicit_goal_ends_the_fan_out() -> None:
    acts = two_step_chain(explicit=True)
    acts[0] = ct.ChainActivity(
        **{**acts[0].__dict__, "goal": polygon.box((0.19, 0.2), (0.0, 0.01))}
    )
    chain = ct.chain_tubes(acts)
    assert len(chain[0].tubes) == 1
    pairs = chain[0].tubes[0].successors
    assert pairs and all(
        ct.controllable_durations(acts[0].goal, chain[1].tubes[t].sections)[j] for t, j in pairs
    )


def test_explicit_goal_outside_every_successor_section_is_an_error() -> None:
    acts = two_step_chain(explicit=True)
    acts[0] = ct.ChainActivity(**{**acts[0].__dict__, "goal": polygon.box((5.0, 6.0), (0.0, 1.0))})
    with pytest.raises(UncontrollableActivityError) as info:
        ct.chain_tubes(acts)
    assert str(info.value) == (
        "activity step_2: no admissible duration reaches its goal from the explicit goal "
        "region of step_1; enlarge the durations of step_2 or shrink that goal region"
    )


def test_goal_meeting_no_successor_section_is_an_error() -> None:
    acts = two_step_chain()
    acts[0] = ct.ChainActivity(
        **{**acts[0].__dict__, "goal": polygon.box((50.0, 60.0), (0.0, 1.0))}
    )
    with pytest.raises(UncontrollableActivityError) as info:
        ct.chain_tubes(acts)
    assert str(info.value) == (
        "activity step_1: its goal region meets no cross section of step_2 for any "
        "admissible duration in [0.6, 1.2] s; widen the goal region of step_1 or the "
        "durations of step_2"
    )


def test_fan_out_over_budget_names_the_activity_and_the_fix() -> None:
    acts = two_step_chain()
    n_goals = len(ct.chain_tubes(acts)[0].tubes)
    with pytest.raises(FanOutError) as info:
        ct.chain_tubes(acts, budget=16 + 16 * n_goals - 1)
    assert str(info.value) == (
        f"activity step_1: the fan-out needs {16 + 16 * n_goals} cross sections ({n_goals} "
        f"goals x 16 durations here), over the budget of {16 + 16 * n_goals - 1}; give "
        "step_1 an explicit goal region (it ends the fan-out), or tighten the duration "
        "bounds of step_2 or of step_1"
    )
    assert info.value.activity == "step_1" and info.value.needed == 16 + 16 * n_goals


def test_chain_uses_path_constrained_sections_when_given() -> None:
    acts = two_step_chain()
    path = cs.PathConstraints.build([[0.0, 1.0, 0.0, 0.0]], [-0.25], [0.25])  # |y'| <= 0.25
    last = ct.ChainActivity(
        **{
            **acts[1].__dict__,
            "path": path,
            "y_set_limits": (0.0, 0.25),
            "yd_set_limits": (0.0, 0.0),
            "control_period": 0.1,
        }
    )
    chain = ct.chain_tubes([acts[0], last])
    expected = cs.path_cross_sections(KP, KD, last.goal, (0.0, 0.25), (0.0, 0.0), path, 0.1, 15)
    got = chain[1].tubes[0].sections
    np.testing.assert_array_equal(got.offsets, expected.offsets)
    np.testing.assert_allclose(got.vertices, expected.vertices, atol=1e-12)
    free = ct.chain_tubes(acts)[1].tubes[0].sections
    for k in range(len(got)):
        if len(got.polygon(k)):
            assert polygon.area(got.polygon(k)) <= polygon.area(free.polygon(k)) * (1 + 1e-9)


def test_path_constraints_need_limits_and_a_control_grid() -> None:
    acts = two_step_chain()
    path = cs.PathConstraints.build([[0.0, 1.0, 0.0, 0.0]], [-0.25], [0.25])
    bare = ct.ChainActivity(**{**acts[1].__dict__, "path": path})
    with pytest.raises(ValueError, match=r"^activity step_2: path constraints need y_set_limits"):
        ct.activity_sections(bare, bare.goal)
    off_grid = ct.ChainActivity(
        **{
            **bare.__dict__,
            "y_set_limits": (0.0, 0.25),
            "yd_set_limits": (0.0, 0.0),
            "control_period": 0.05,
        }
    )
    with pytest.raises(
        ValueError,
        match=r"^activity step_2: with path constraints the durations must be 0, 0.05, "
        r"\.\.\., 0.75 s$",
    ):
        ct.activity_sections(off_grid, off_grid.goal)
