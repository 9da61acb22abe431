"""The one convex hull and H-form, and the packed sections of the dispatcher."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chekhov_run.core.geometry import Sections, convex_hull, halfplanes, margin

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_the_hull_drops_interior_and_collinear_points_and_starts_lowest() -> None:
    pts = np.vstack([SQUARE[::-1], [[0.5, 0.5], [0.5, 0.0], [1.0, 0.5]]])
    np.testing.assert_array_equal(convex_hull(pts), SQUARE)


def test_points_without_area_give_fewer_than_three_vertices() -> None:
    assert len(convex_hull([[0, 0], [1, 1], [2, 2]])) == 2
    assert convex_hull(np.zeros((0, 2))).shape == (0, 2)


def test_margin_is_the_distance_to_the_boundary_inside_and_negative_outside() -> None:
    normals, offsets = halfplanes(SQUARE)
    assert margin(normals, offsets, [0.25, 0.5]) == pytest.approx(0.25)
    assert margin(normals, offsets, [1.5, 0.5]) == pytest.approx(-0.5)


def test_repeated_vertices_are_dropped_and_degenerate_polygons_contain_nothing() -> None:
    normals, offsets = halfplanes(np.vstack([SQUARE[:2], SQUARE[1:]]))
    assert len(normals) == 4
    normals, offsets = halfplanes([[0.0, 0.0], [1.0, 1.0], [1.0, 1.0]])
    assert margin(normals, offsets, [0.5, 0.5]) == -math.inf


def test_halfplanes_reject_a_wrong_shape() -> None:
    with pytest.raises(ValueError, match=r"^expected vertices of shape \(m, 2\), got \(3,\)$"):
        halfplanes([1.0, 2.0, 3.0])


def test_packed_sections_give_each_polygon_margin() -> None:
    tri = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]])
    vertices = np.vstack([SQUARE, tri, SQUARE[:2]])  # the last one is degenerate
    offsets = np.array([0, 4, 7, 9])
    sections = Sections(vertices, offsets, (1, 3))
    x = np.array([0.5, 0.25])
    assert sections.margin(0, 0, x) == pytest.approx(0.25)
    assert sections.margin(0, 1, x) == pytest.approx(min(0.25, (2 - 0.75) / math.sqrt(2)))
    assert sections.margin(0, 2, x) == -math.inf
    np.testing.assert_allclose(
        sections.margins(x, np.array([0, 1]))[0], [sections.margin(0, k, x) for k in (0, 1)]
    )
