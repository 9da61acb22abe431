"""The target-time choice alone: candidate ticks, joint scores with fan-outs, the diagnosis."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chekhov_run.core import timing

DT = 0.01  # [s]


def test_candidate_ticks_start_after_now_and_stay_in_the_window() -> None:
    ticks = timing.candidate_ticks(10, (0.05, 0.155), horizon=20, dt=DT)
    assert ticks.tolist() == list(range(11, 16))  # 0.155 s floors to tick 15
    assert timing.candidate_ticks(10, (0.2, math.inf), horizon=15, dt=DT).tolist() == list(
        range(20, 26)
    )
    assert not len(timing.candidate_ticks(10, (0.0, 0.1), horizon=5, dt=DT))


def test_window_bounds_a_rounding_away_from_a_tick_count_as_that_tick() -> None:
    ticks = timing.candidate_ticks(0, (0.03 - 1e-12, 0.05 + 1e-12), horizon=10, dt=DT)
    assert ticks.tolist() == [3, 4, 5]


def test_without_fan_out_each_member_takes_its_best_tube_and_the_score_is_the_worst() -> None:
    ticks = np.arange(1, 4)
    a = timing.Member("a", np.array([[0.1, 0.2, -0.1], [0.3, -0.5, -0.2]]))
    b = timing.Member("b", np.array([[0.05, 0.4, 0.2]]))
    joint = timing.joint_score([a, b], ticks, DT, {})
    assert joint.tubes["a"].tolist() == [1, 0, 0]
    assert joint.best["a"].tolist() == [0.3, 0.2, -0.1]
    assert joint.score.tolist() == [0.05, 0.2, -0.1]
    assert list(joint.best) == ["a", "b"]  # the members' order


def test_fan_outs_to_one_successor_finish_agree_on_its_tick() -> None:
    ticks = np.array([5, 6])
    # Tube 0 serves successor duration 2 ticks, tube 1 serves 3 ticks.
    serve = np.array([[False, False, True, False], [False, False, False, True]])
    fan = timing.FanOut(serve, "end", (0.0, 1.0))
    a = timing.Member("a", np.array([[0.1, 0.1], [0.2, 0.2]]), fan)
    b = timing.Member("b", np.array([[0.3, 0.3], [-1.0, -1.0]]), fan)
    successors = {"end": timing.successor_ticks(ticks, 3, (0.0, math.inf), DT)}
    assert successors["end"].tolist() == list(range(5, 10))
    joint = timing.joint_score([a, b], ticks, DT, successors)
    # b's tube 1 is bad, so both use tube 0 (duration 2): the score is a's 0.1, not 0.2.
    assert joint.tubes["a"].tolist() == [0, 0]
    assert joint.tubes["b"].tolist() == [0, 0]
    assert joint.score.tolist() == [0.1, 0.1]


def test_a_fixed_successor_target_leaves_only_the_tubes_that_serve_it() -> None:
    ticks = np.array([5, 6])
    serve = np.array([[False, False, True, False], [False, False, False, True]])
    fan = timing.FanOut(serve, "end", (0.0, 1.0))
    a = timing.Member("a", np.array([[0.1, 0.1], [0.2, 0.2]]), fan)
    successors = {"end": timing.successor_ticks(ticks, 3, (0.0, math.inf), DT, fixed=8)}
    joint = timing.joint_score([a], ticks, DT, successors)
    # T = 5 needs duration 3 (tube 1); T = 6 needs 2 (tube 0).
    assert joint.tubes["a"].tolist() == [1, 0]
    assert joint.score.tolist() == [0.2, 0.1]


def test_no_successor_tick_scores_minus_infinity() -> None:
    ticks = np.array([5])
    fan = timing.FanOut(np.ones((1, 2), dtype=bool), "end", (0.0, 1.0))
    a = timing.Member("a", np.array([[0.1]]), fan)
    joint = timing.joint_score([a], ticks, DT, {"end": np.arange(0)})
    assert joint.score.tolist() == [-math.inf]


def _joint(score: list[float], **best: list[float]) -> timing.JointScore:
    return timing.JointScore(
        np.array(score),
        {k: np.zeros(len(score), dtype=int) for k in best},
        {k: np.array(v) for k, v in best.items()},
    )


def test_the_old_target_is_kept_while_it_works() -> None:
    ticks = np.arange(10, 15)
    joint = _joint([0.5, 0.1, 0.9, 0.0, 0.2], a=[0.5, 0.1, 0.9, 0.0, 0.2])
    assert timing.choose_target(ticks, joint, 13, 1e-7, DT) == 3


def test_retiming_moves_to_the_nearest_tick_with_half_the_best_margin() -> None:
    ticks = np.arange(10, 15)
    joint = _joint([0.5, 0.1, 0.9, -0.2, 0.2], a=[0.5, 0.1, 0.9, -0.2, 0.2])
    # Tick 13 left its section; ticks with margin >= 0.45: 10 and 12; 12 is nearest.
    assert timing.choose_target(ticks, joint, 13, 1e-7, DT) == 2


def test_initialisation_takes_the_largest_margin() -> None:
    ticks = np.arange(10, 15)
    joint = _joint([0.5, 0.1, 0.9, 0.0, 0.2], a=[0.5, 0.1, 0.9, 0.0, 0.2])
    assert timing.choose_target(ticks, joint, None, 1e-7, DT) == 2


def test_window_edges_are_ticks_and_an_infinite_bound_is_out_of_reach() -> None:
    assert timing.window_edges((0.03 - 1e-12, 0.155), DT) == (3, 15)
    lo, hi = timing.window_edges((-math.inf, math.inf), DT)
    assert lo < -(10**15) and hi > 10**15


def test_initialisation_keeps_off_the_windows_end_when_a_tick_inside_has_half_the_margin() -> None:
    ticks = np.arange(10, 20)  # the window is ticks 10 to 19
    score = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    joint = _joint(score, a=score)
    edges = (10, 19)
    # The largest margin is the window's last tick; 2 ticks inside it, tick 17 (0.8).
    assert timing.choose_target(ticks, joint, None, 1e-7, DT, edges=edges, edge_ticks=2) == 7
    assert timing.choose_target(ticks, joint, None, 1e-7, DT, edges=edges, edge_ticks=0) == 9
    # Inside the edges only less than half the best margin: the end it is.
    steep = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.4, 0.45, 1.0]
    joint = _joint(steep, a=steep)
    assert timing.choose_target(ticks, joint, None, 1e-7, DT, edges=edges, edge_ticks=2) == 9
    # Candidates cut by the horizon, not the window: tick 19 is 11 ticks from its end.
    assert timing.choose_target(ticks, joint, None, 1e-7, DT, edges=(5, 30), edge_ticks=2) == 9
    # Re-timing is not initialisation: the old target is kept while it works.
    assert timing.choose_target(ticks, joint, 18, 1e-7, DT, edges=edges, edge_ticks=2) == 8


def test_the_diagnosis_names_the_member_outside_every_section() -> None:
    ticks = np.arange(10, 13)
    joint = _joint([-0.002, -0.003, -0.004], a=[0.1, 0.1, 0.1], b=[-0.002, -0.003, -0.004])
    failure = timing.choose_target(ticks, joint, None, 1e-7, DT)
    assert failure == timing.NoTarget("b", -0.002, "best margin of b: -2 mm")


def test_the_diagnosis_says_each_alone_could_not_together() -> None:
    ticks = np.arange(10, 12)
    joint = _joint([-0.001, -0.002], a=[0.1, -0.002], b=[-0.001, 0.3])
    failure = timing.choose_target(ticks, joint, None, 1e-7, DT)
    assert isinstance(failure, timing.NoTarget)
    assert failure.culprit == "b"
    assert failure.detail == (
        "each alone could, not together: at the best time 0.1 s b has margin -1 mm"
    )


@pytest.mark.parametrize("seed", range(5))
def test_a_chosen_target_always_has_a_nonnegative_score(seed: int) -> None:
    rng = np.random.default_rng(seed)
    ticks = np.arange(3, 23)
    margins = rng.normal(0.0, 1.0, (3, len(ticks)))
    joint = timing.joint_score([timing.Member("a", margins)], ticks, DT, {})
    old = int(rng.integers(3, 23))
    choice = timing.choose_target(ticks, joint, old, 0.0, DT)
    if isinstance(choice, timing.NoTarget):
        assert np.max(joint.score) < 0
    else:
        assert joint.score[choice] >= 0
