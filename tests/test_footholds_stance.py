"""The double support's ZMP pair kept inside its two soles (chekhov_run.dispatch.stance)."""

from __future__ import annotations

import math

import pytest

from chekhov_run.dispatch.stance import HULL_SLACK, coupled_setpoints, hull_slice

# The ten-step walk's double support after a left touchdown: the right (back) sole at
# x = 0.6, y = -0.1, the left (front) one 0.2 m ahead at y = +0.1; ZMP boxes with a 1 cm
# margin on 0.2 x 0.08 m soles.
BACK = ((0.51, 0.69), (-0.13, -0.07))
FRONT = ((0.71, 0.89), (0.07, 0.13))
SPANS = ((0.515, 0.885), (-0.125, 0.125))  # the double support's own spans


def test_hull_slice_is_exact_on_two_offset_boxes() -> None:
    # At the back sole's outer edge only the back sole is there.
    assert hull_slice([BACK, FRONT], 1, -0.13) == pytest.approx((0.51, 0.69))
    # Half-way between the soles the hull's edges are the lines joining their corners.
    lo, hi = hull_slice([BACK, FRONT], 1, 0.0)  # type: ignore[misc]
    assert lo == pytest.approx(0.51 + 0.07 / 0.20 * 0.2)  # (0.51, -0.07) to (0.71, 0.13)
    assert hi == pytest.approx(0.69 + 0.13 / 0.20 * 0.2)  # (0.69, -0.13) to (0.89, 0.07)
    # Along x: at the front toe only the front sole.
    assert hull_slice([BACK, FRONT], 0, 0.89) == pytest.approx((0.07, 0.13))
    assert hull_slice([BACK, FRONT], 1, 0.2) is None


def test_a_pair_inside_the_soles_is_left_alone() -> None:
    calls = []

    def margin_of(axis: int, y_set: float) -> float:
        calls.append(axis)
        return 0.01

    assert coupled_setpoints([BACK, FRONT], (0.6, -0.1), SPANS, margin_of) is None
    assert calls == []  # inside the hull no margin is weighed (every double-support tick)


def test_the_corner_moves_the_channel_that_keeps_more_margin() -> None:
    # The trial that aborted: x asks for the front toe, y for the back sole's outer edge.
    zmp = (0.885, -0.125)

    def lateral_tight(axis: int, y_set: float) -> float:
        if axis == 0:  # forward: 48 mm at the toe, less further back
            return 0.048 - 0.1 * (0.885 - y_set)
        return 0.002 - 0.5 * abs(y_set + 0.125)  # lateral: 2 mm at the edge, less inwards

    axis, value = coupled_setpoints([BACK, FRONT], zmp, SPANS, lateral_tight)  # type: ignore[misc]
    assert axis == 0  # the forward ZMP gives way, the lateral one stays at the edge
    cut = hull_slice([BACK, FRONT], 1, -0.125)
    assert cut is not None
    assert value == pytest.approx(cut[1] - HULL_SLACK)

    def forward_tight(axis: int, y_set: float) -> float:
        return lateral_tight(1 - axis, y_set if axis == 1 else -0.125 - (0.885 - y_set))

    moved = coupled_setpoints([BACK, FRONT], zmp, SPANS, forward_tight)
    assert moved is not None and moved[0] == 1  # now the lateral one gives way


def test_no_cut_no_move() -> None:
    # A setpoint pair where neither cut meets the hull within the spans: nothing to do.
    far = ((5.0, 5.1), (5.0, 5.1))
    assert coupled_setpoints([far, far], (0.0, 0.0), SPANS, lambda a, v: -math.inf) is None
