"""Setpoints in closed form against brute force and against the QP they replace."""

from __future__ import annotations

import numpy as np
import pytest

from chekhov_run.core.geometry import convex_hull, halfplanes
from chekhov_run.core.setpoint import aim_setpoint
from chekhov_run.core.siso import feasible_inputs, transition
from chekhov_run.core.steering import deepest_input, paper_input, split_input


def _polygon(rng: np.random.Generator) -> np.ndarray:
    return convex_hull(rng.normal(0.0, 1.0, (8, 2)))


@pytest.mark.parametrize("seed", range(20))
def test_the_interval_is_exactly_the_inputs_whose_prediction_is_inside(seed: int) -> None:
    rng = np.random.default_rng(seed)
    normals, offsets = halfplanes(_polygon(rng))
    p, g = rng.normal(0.0, 1.0, 2), rng.normal(0.0, 1.0, 2)
    lo, hi = feasible_inputs(np.eye(2), g, p, normals, offsets, (-3.0, 3.0))
    grid = np.linspace(-3.0, 3.0, 2001)
    inside = np.all((p + grid[:, None] * g) @ normals.T <= offsets + 1e-12, axis=1)
    brute = grid[inside]
    if lo > hi:
        assert not len(brute)
    else:
        assert len(brute)
        assert brute.min() >= lo - 1e-9 and brute.max() <= hi + 1e-9
        assert brute.min() - lo <= 3.1e-3 and hi - brute.max() <= 3.1e-3  # grid step 3e-3


@pytest.mark.parametrize("seed", range(20))
def test_the_deepest_input_is_as_deep_as_any_on_a_fine_grid(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    normals, offsets = halfplanes(_polygon(rng))
    p, g = rng.normal(0.0, 1.0, 2), rng.normal(0.0, 1.0, 2)
    v, depth = deepest_input(normals, offsets, p, g, (-2.0, 2.0))
    grid = np.linspace(-2.0, 2.0, 4001)
    depths = np.min(offsets - (p + grid[:, None] * g) @ normals.T, axis=1)
    assert -2.0 <= v <= 2.0
    assert depth == pytest.approx(float(np.min(offsets - normals @ (p + v * g))), abs=1e-12)
    assert depth >= depths.max() - 1e-12
    assert depth <= depths.max() + 2e-3 * np.abs(normals @ g).max()


def test_padding_and_degenerate_rows() -> None:
    normals = np.array([[1.0, 0.0], [0.0, 0.0]])
    offsets = np.array([1.0, np.inf])  # a padding row: 0 · x ≤ inf
    assert feasible_inputs(np.eye(2), [1.0, 0.0], np.zeros(2), normals, offsets, (-5, 5)) == (
        -5.0,
        1.0,
    )
    empty = (np.zeros((1, 2)), np.array([-np.inf]))
    lo, hi = feasible_inputs(np.eye(2), [1.0, 0.0], np.zeros(2), *empty, (-5, 5))
    assert lo > hi
    assert deepest_input(*empty, np.zeros(2), np.array([1.0, 0.0]), (-5, 5))[1] == -np.inf


GOAL = np.array([[0.07, -0.05], [0.13, -0.05], [0.13, 0.05], [0.07, 0.05]])  # [m], [m/s]


@pytest.mark.parametrize(
    ("x0", "remaining"), [((0.0, 0.0), 2.0), ((0.02, 0.1), 1.2), ((0.1, 0), 0.5)]
)
def test_the_paper_input_is_the_qp_solution(x0: tuple[float, float], remaining: float) -> None:
    kp, kd = 12.0, 7.0
    limits = ((-0.3, 0.3), (-0.1, 0.1))
    v_limits = (kp * -0.3 + kd * -0.1, kp * 0.3 + kd * 0.1)
    normals, offsets = halfplanes(GOAL)
    phi, gamma = transition(kp, kd, np.array([remaining]))
    v = paper_input(
        normals, offsets, GOAL.mean(axis=0), phi[0], gamma[0], np.asarray(x0), v_limits, 0.0
    )
    qp = aim_setpoint(kp, kd, x0, remaining, GOAL, *limits, aim_margin=0.0)
    assert v is not None and qp is not None
    assert v == pytest.approx(kp * qp.y_set + kd * qp.yd_set, rel=1e-4, abs=1e-6)


@pytest.mark.parametrize("v", [-4.0, -1.0, 0.0, 0.7, 3.9])
def test_split_input_meets_v_in_the_box_nearest_the_middle(v: float) -> None:
    kp, kd = 12.0, 7.0
    y_lim, yd_lim = (-0.3, 0.3), (-0.1, 0.1)
    y_set, yd_set = split_input(v, kp, kd, y_lim, yd_lim)
    assert kp * y_set + kd * yd_set == pytest.approx(v, abs=1e-12)
    assert y_lim[0] <= y_set <= y_lim[1] and yd_lim[0] <= yd_set <= yd_lim[1]
    # Brute force along the line inside the box.
    ys = np.linspace(*y_lim, 200001)
    yds = (v - kp * ys) / kd
    ok = (yds >= yd_lim[0]) & (yds <= yd_lim[1])
    best = np.min(ys[ok] ** 2 + yds[ok] ** 2)
    assert y_set**2 + yd_set**2 <= best + 1e-9


def test_split_input_with_one_free_setpoint() -> None:
    assert split_input(-0.5, -13.08, 0.0, (-0.05, 0.05), (0.0, 0.0)) == pytest.approx(
        (0.5 / 13.08, 0.0)
    )
    assert split_input(2.0, 100.0, 20.0, (-1.0, 1.0), (0.0, 0.0)) == pytest.approx((0.02, 0.0))
