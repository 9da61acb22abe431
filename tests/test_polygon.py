"""Tests of the convex polygon utilities against brute-force membership."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tube_problems import goals, regular_polygon

from chekhov_compile.flowtubes import polygon

SETTINGS = settings(derandomize=True, max_examples=200, deadline=None)
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_area_and_orientation_of_a_square() -> None:
    assert polygon.signed_area(SQUARE) == 1.0
    assert polygon.signed_area(SQUARE[::-1]) == -1.0
    assert polygon.area(SQUARE[::-1]) == 1.0
    assert polygon.is_ccw(SQUARE) and not polygon.is_ccw(SQUARE[::-1])
    assert polygon.signed_area(SQUARE[:2]) == 0.0


def test_is_convex_rejects_clockwise_reflex_and_star_polygons() -> None:
    assert polygon.is_convex(SQUARE)
    assert not polygon.is_convex(SQUARE[::-1])
    dart = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.5], [1.0, 2.0]])
    assert not polygon.is_convex(dart)
    star = regular_polygon(5, (0.0, 0.0), (1.0, 1.0))[[0, 2, 4, 1, 3]]
    assert polygon.signed_area(star) > 0 and not polygon.is_convex(star)


def test_canonical_order_starts_at_lowest_y_then_lowest_ydot() -> None:
    rotated = np.roll(SQUARE, 2, axis=0)
    np.testing.assert_array_equal(polygon.canonical_order(rotated), SQUARE)
    assert polygon.canonical_order(polygon.EMPTY).shape == (0, 2)


def test_simplify_drops_repeated_and_collinear_vertices() -> None:
    messy = np.array(
        [[0.5, 1.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 1.0]]
    )
    np.testing.assert_array_equal(polygon.simplify(messy), SQUARE)
    assert polygon.simplify(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])).shape == (0, 2)


def test_halfplanes_have_unit_outward_normals() -> None:
    normals, offsets = polygon.halfplanes(SQUARE)
    np.testing.assert_allclose(normals, [[0, -1], [1, 0], [0, 1], [-1, 0]], atol=1e-15)
    np.testing.assert_allclose(offsets, [0, 1, 1, 0], atol=1e-15)


def test_contains_with_tolerance() -> None:
    pts = np.array([[0.5, 0.5], [1.0, 1.0], [1.0 + 1e-9, 0.5], [2.0, 0.5]])
    np.testing.assert_array_equal(polygon.contains(SQUARE, pts), [True, True, False, False])
    np.testing.assert_array_equal(
        polygon.contains(SQUARE, pts, tol=1e-8), [True, True, True, False]
    )
    assert not polygon.contains(polygon.EMPTY, [0.0, 0.0]).any()


@SETTINGS
@given(st.integers(0, 2**31), st.integers(3, 60))
def test_convex_hull_contains_every_point_and_uses_only_given_points(seed: int, n: int) -> None:
    pts = np.random.default_rng(seed).normal(size=(n, 2))
    hull = polygon.convex_hull(pts)
    assert polygon.is_convex(hull)
    assert polygon.contains(hull, pts, tol=1e-12).all()
    assert all(np.any(np.all(pts == v, axis=1)) for v in hull)
    np.testing.assert_array_equal(polygon.canonical_order(hull), hull)


@SETTINGS
@given(goals(), goals(), st.integers(0, 2**31))
def test_clip_convex_is_the_intersection(a: np.ndarray, b: np.ndarray, seed: int) -> None:
    c = polygon.clip_convex(a, b)
    samples = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(400, 2))
    both = polygon.contains(a, samples, -1e-9) & polygon.contains(b, samples, -1e-9)
    assert polygon.contains(c, samples[both], 1e-12).all() if len(c) else not both.any()
    if len(c):
        assert polygon.is_convex(c)
        # clip_convex keeps points within tol * scale (1e-12 relative) of an edge line.
        assert polygon.contains(a, c, 1e-11).all() and polygon.contains(b, c, 1e-11).all()
        inside_c = polygon.contains(c, samples, -1e-9)
        assert (
            polygon.contains(a, samples[inside_c], 1e-12)
            & polygon.contains(b, samples[inside_c], 1e-12)
        ).all()


def test_clip_convex_of_disjoint_or_touching_polygons_is_empty() -> None:
    assert polygon.clip_convex(SQUARE, SQUARE + [3.0, 0.0]).shape == (0, 2)
    assert polygon.clip_convex(SQUARE, SQUARE + [1.0, 0.0]).shape == (0, 2)  # a shared edge
    np.testing.assert_allclose(polygon.clip_convex(SQUARE, SQUARE), SQUARE)


@SETTINGS
@given(goals(), st.integers(0, 2**31))
def test_halfplane_intersection_recovers_the_polygon_with_redundant_rows(
    g: np.ndarray, seed: int
) -> None:
    normals, offsets = polygon.halfplanes(g)
    rng = np.random.default_rng(seed)
    extra = rng.normal(size=(10, 2))
    extra_h = np.max(extra @ g.T, axis=1) + rng.uniform(0.0, 1.0, 10)  # redundant rows
    n_all = np.vstack([normals * 3.0, extra, normals[:2]])
    h_all = np.concatenate([offsets * 3.0, extra_h, offsets[:2]])
    p = polygon.halfplane_intersection(n_all, h_all)
    np.testing.assert_allclose(p, polygon.canonical_order(g), atol=1e-12)


def test_halfplane_intersection_of_contradictory_rows_is_empty() -> None:
    n = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    assert polygon.halfplane_intersection(n, [0.0, -1.0, 1.0, 1.0]).shape == (0, 2)
    assert polygon.halfplane_intersection([[0.0, 0.0]], [-1.0]).shape == (0, 2)


def test_halfplane_intersection_of_an_open_set_raises() -> None:
    with pytest.raises(
        ValueError, match=r"^the halfplanes do not bound a polygon \(unbounded intersection\)$"
    ):
        polygon.halfplane_intersection([[1.0, 0.0], [0.0, 1.0]], [1.0, 1.0])


def test_box_is_a_ccw_polygon_and_rejects_empty_ranges() -> None:
    b = polygon.box((-1.0, 1.0), (0.0, 2.0))
    assert polygon.is_convex(b) and polygon.area(b) == 4.0
    with pytest.raises(
        ValueError, match=r"^a box needs finite lo < hi, got y \(1.0, 1.0\), y' \(0.0, 1.0\)$"
    ):
        polygon.box((1.0, 1.0), (0.0, 1.0))
