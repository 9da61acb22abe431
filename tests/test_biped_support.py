"""Tests of the base-of-support geometry: hull, inward margin, ZMP projection."""

from __future__ import annotations

import numpy as np
import pytest

from chekhov_run.core.geometry import convex_hull, halfplanes
from chekhov_run.plants.biped.support import project_to_polygon, shrink_polygon


def test_hull_of_two_feet_is_counter_clockwise_and_drops_inner_points() -> None:
    feet = [
        [0.13, 0.14],
        [0.13, 0.06],
        [-0.07, 0.06],
        [-0.07, 0.14],
        [0.33, -0.06],
        [0.33, -0.14],
        [0.13, -0.14],
        [0.13, -0.06],
    ]
    hull = convex_hull(feet)
    assert len(hull) == 6
    x, y = hull[:, 0], hull[:, 1]
    assert 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)) > 0.0


def test_shrinking_a_square_moves_every_edge_inward() -> None:
    square = convex_hull([[0, 0], [1, 0], [1, 1], [0, 1]])
    assert shrink_polygon(square, 0.1) == pytest.approx(
        np.array([[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9]])
    )
    assert shrink_polygon(square, 0.7) == pytest.approx(np.full((4, 2), 0.5))


def test_projection_keeps_inside_points_and_clips_outside_ones() -> None:
    square = convex_hull([[0, 0], [1, 0], [1, 1], [0, 1]])
    assert project_to_polygon([0.3, 0.5], square) == pytest.approx([0.3, 0.5])
    assert project_to_polygon([2.0, 0.5], square) == pytest.approx([1.0, 0.5])
    assert project_to_polygon([2.0, 2.0], square) == pytest.approx([1.0, 1.0])


def test_projection_is_the_closest_boundary_point_on_random_polygons() -> None:
    rng = np.random.default_rng(7)
    for _ in range(50):
        hull = convex_hull(rng.normal(size=(8, 2)))
        p = rng.normal(scale=3.0, size=2)
        q = project_to_polygon(p, hull)
        # Dense sampling of the boundary: nothing closer than the projection.
        s = np.linspace(0.0, 1.0, 200)[:, None]
        a, b = hull, np.roll(hull, -1, axis=0)
        boundary = np.concatenate([a[i] + s * (b[i] - a[i]) for i in range(len(hull))])
        best = np.min(np.linalg.norm(boundary - p, axis=1))
        assert np.linalg.norm(q - p) <= best + 1e-9


def test_halfplanes_give_the_distance_to_the_boundary() -> None:
    square = convex_hull([[0, 0], [1, 0], [1, 1], [0, 1]])
    normals, offsets = halfplanes(square)
    assert np.min(offsets - normals @ np.array([0.3, 0.5])) == pytest.approx(0.3)


def test_support_follows_the_driven_foot_channels() -> None:
    from chekhov_run.plants.biped.support import support_for

    assert support_for(["cm_y", "right_foot_z"]) == "left"
    assert support_for(["left_foot_x"]) == "right"
    assert support_for(["cm_y"]) == "double"
    assert support_for(["left_foot_x", "right_foot_x"]) == "double"


def test_a_swing_may_end_only_after_a_touchdown_since_it_began() -> None:
    from chekhov_run.plants.biped.support import SwingClock

    clock = SwingClock()
    assert clock.activities(["cm_y"], ["cm_y"], 0.0) == "double"
    assert clock.activities(["cm_y"], [], 0.5) is None  # unchanged: nothing to command
    clock.touched_down("right", 0.2)  # before the swing: does not count
    assert clock.activities(["cm_y", "right_foot_z"], ["right_foot_z"], 1.0) == "left"
    assert not clock.may_finish(["right_foot_z"], [])
    # A chained activity on the same foot does not end the swing: no gate.
    assert clock.may_finish(["right_foot_z"], ["right_foot_x"])
    clock.touched_down("right", 1.4)
    assert clock.may_finish(["right_foot_z"], [])
    assert clock.may_finish(["cm_y"], [])  # no foot ends its swing
