"""The landing's offset in its region: the exact concave maximum, the hysteresis."""

from __future__ import annotations

import numpy as np
import pytest

from chekhov_run.core.footholds import (
    best_offset,
    choose_offset,
    feasible_offsets,
    margin_at,
    offset_rows,
)
from chekhov_run.core.geometry import convex_hull, halfplanes, margin


def _polygon(rng: np.random.Generator, centre: tuple[float, float]) -> np.ndarray:
    points = rng.normal(size=(12, 2)) * np.array([0.03, 0.1]) + np.array(centre)
    return convex_hull(points)


def _grid_best(
    sections: list[tuple[np.ndarray, np.ndarray]], x: np.ndarray, lo: float, hi: float
) -> tuple[float, float]:
    grid = np.linspace(lo, hi, 20001)
    values = [min(margin(n, h, x - np.array([d, 0.0])) for n, h in sections) for d in grid]
    k = int(np.argmax(values))
    return float(grid[k]), float(values[k])


def test_rows_give_the_margin_of_the_translated_state() -> None:
    rng = np.random.default_rng(1)
    normals, offsets = halfplanes(_polygon(rng, (0.0, 0.0)))
    x = np.array([0.01, -0.02])
    a, c = offset_rows(normals, offsets, x)
    for d in (-0.05, 0.0, 0.013, 0.08):
        assert margin_at(a, c, d) == pytest.approx(
            margin(normals, offsets, x - np.array([d, 0.0])), abs=1e-15
        )


@pytest.mark.parametrize("seed", range(40))
def test_best_offset_is_the_exact_maximum_of_the_smallest_margin(seed: int) -> None:
    """Two activities on one axis (stacked rows): the exact optimum beats a fine grid."""
    rng = np.random.default_rng(seed)
    sections = [halfplanes(_polygon(rng, (0.0, 0.0))), halfplanes(_polygon(rng, (0.02, 0.0)))]
    x = rng.normal(size=2) * np.array([0.04, 0.1])
    lo, hi = -float(rng.uniform(0.0, 0.08)), float(rng.uniform(0.0, 0.08))
    rows = [offset_rows(n, h, x) for n, h in sections]
    a = np.concatenate([r[0] for r in rows])
    c = np.concatenate([r[1] for r in rows])
    d, best = best_offset(a, c, lo, hi)
    grid_d, grid_best = _grid_best(sections, x, lo, hi)
    assert lo - 1e-12 <= d <= hi + 1e-12
    assert best == pytest.approx(margin_at(a, c, d), abs=1e-12)
    # Exact: at least the grid's best (the grid step is 8 µm; a slope ≤ 1 loses ≤ 8 µm).
    assert best >= grid_best - 1e-12
    assert best <= grid_best + 1e-5
    if best > grid_best + 1e-9:
        assert abs(d - grid_d) < 1e-4


@pytest.mark.parametrize("seed", range(6))
def test_feasible_offsets_are_the_interval_a_grid_finds(seed: int) -> None:
    """The offsets where the smallest margin is ≥ −tol: the ends a fine grid brackets."""
    rng = np.random.default_rng(seed)
    normals, offsets = halfplanes(_polygon(rng, (0.0, 0.0)))
    a, c = offset_rows(normals, offsets, rng.normal(size=2) * np.array([0.02, 0.05]))
    lo, hi, tol = -0.08, 0.08, 1e-3
    grid = np.linspace(lo, hi, 16001)
    inside = grid[[margin_at(a, c, d) >= -tol for d in grid]]
    found = feasible_offsets((a, c), lo, hi, tol)
    if inside.size == 0:
        assert found is None
        return
    assert found is not None
    step = grid[1] - grid[0]
    assert found[0] <= inside[0] < found[0] + step and found[1] - step < inside[-1] <= found[1]
    assert margin_at(a, c, found[0]) >= -tol - 1e-12 and margin_at(a, c, found[1]) >= -tol - 1e-12


def test_feasible_offsets_of_a_flat_row() -> None:
    """A row with ``a = 0`` keeps every offset (``c ≥ −tol``) or none."""
    a = np.array([0.0, 1.0])
    assert feasible_offsets((a, np.array([0.0, 0.02])), -0.05, 0.05, 0.0) == (-0.05, 0.02)
    assert feasible_offsets((a, np.array([-0.01, 0.02])), -0.05, 0.05, 0.0) is None
    assert feasible_offsets((np.array([1.0]), np.array([-0.1])), -0.05, 0.05, 0.0) is None


def test_padding_and_empty_rows() -> None:
    normals, offsets = halfplanes(
        np.array([[-0.01, -0.1], [0.01, -0.1], [0.01, 0.1], [-0.01, 0.1]])
    )
    padded_n = np.vstack([normals, np.zeros((2, 2))])
    padded_h = np.concatenate([offsets, [np.inf, np.inf]])
    a, c = offset_rows(padded_n, padded_h, np.array([0.03, 0.0]))
    d, m = best_offset(a, c, -0.05, 0.05)
    assert d == pytest.approx(0.03)
    assert m == pytest.approx(0.01)
    empty_a, empty_c = offset_rows(np.zeros((1, 2)), np.array([-np.inf]), np.zeros(2))
    assert margin_at(empty_a, empty_c, 0.0) == -np.inf
    assert best_offset(empty_a, empty_c, -0.05, 0.05)[1] == -np.inf


def test_a_point_region_keeps_zero() -> None:
    normals, offsets = halfplanes(np.array([[0.0, -1.0], [1.0, -1.0], [1.0, 1.0], [0.0, 1.0]]))
    a, c = offset_rows(normals, offsets, np.array([2.0, 0.0]))
    d, m = best_offset(a, c, 0.0, 0.0)
    assert d == 0.0 and m == pytest.approx(-1.0)


def test_hysteresis_keeps_the_offset_while_the_state_is_inside() -> None:
    """Inside the nominal section at the offset in force: no move, even if another is deeper."""
    normals, offsets = halfplanes(
        np.array([[-0.02, -0.2], [0.02, -0.2], [0.02, 0.2], [-0.02, 0.2]])
    )
    x = np.array([0.015, 0.0])  # 5 mm inside at d = 0, 20 mm at d = 0.015
    a, c = offset_rows(normals, offsets, x)
    kept = choose_offset(a, c, -0.05, 0.05, current=0.0)
    assert kept.offset == 0.0 and not kept.moved and kept.margin == pytest.approx(0.005)
    pushed = np.array([0.045, 0.0])  # 25 mm outside at d = 0
    a, c = offset_rows(normals, offsets, pushed)
    moved = choose_offset(a, c, -0.05, 0.05, current=0.0)
    assert moved.moved and moved.offset == pytest.approx(0.045)
    assert moved.margin == pytest.approx(0.02)
    # Once moved, it stays while the state keeps its margin there.
    again = choose_offset(a, c, -0.05, 0.05, current=moved.offset)
    assert not again.moved and again.offset == moved.offset
    # Too far for the region: the best it has, the edge, with a negative margin.
    far = np.array([0.1, 0.0])
    a, c = offset_rows(normals, offsets, far)
    edge = choose_offset(a, c, -0.05, 0.05, current=0.0)
    assert edge.offset == pytest.approx(0.05) and edge.margin == pytest.approx(-0.03)
