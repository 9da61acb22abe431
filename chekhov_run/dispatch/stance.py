"""Double support on a plan with footholds: the two CM setpoints as one ZMP in the stance.

The plan's CM systems are SISO: in a double support ``cm_x`` may put its ZMP anywhere in
``[heel of the back sole, toe of the front sole]`` and ``cm_y`` anywhere between the two
soles' outer edges, each on its own. The plant's ZMP is one point, and the support is the
convex hull of the two soles, not the box of the two spans: with the soles a step apart,
the corner (front toe, back sole's outer edge) lies ~0.17 m outside it. A demand there is
projected onto the hull by the plant (nearest point), which keeps the forward ZMP and
moves the lateral one ~9 cm inwards: the lateral channel, whose span is the tight one,
loses the input it was steering with (``docs/robustness.md``, "Foothold regions on the
biped": most double-support aborts at 6 N·s).

With footholds the dispatcher knows where each sole is: the stance sole of the single
support before (its ZMP box, where it ran) and that of the single support after (its box
moved by the landing). :func:`hull_slice` is the hull of the two boxes cut at one
coordinate; :func:`coupled_setpoints` moves the one setpoint whose channel keeps the
larger margin onto that cut, so that the pair sent is a ZMP the stance can realise.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["HULL_SLACK", "Box", "coupled_setpoints", "hull_slice"]

#: Kept inside the hull's cut [m]: the single supports' boxes keep their soles'
#: single-support margin, the plant's double-support polygon a larger one (5 mm more in
#: the gait), and the plan's soles are where the feet were sent, within ±1 cm.
HULL_SLACK = 0.01

#: ``((x_lo, x_hi), (y_lo, y_hi))`` [m]: a sole's ZMP box in plan coordinates.
Box = tuple[tuple[float, float], tuple[float, float]]


def hull_slice(boxes: Sequence[Box], axis: int, value: float) -> tuple[float, float] | None:
    """Cut the convex hull of ``boxes`` at coordinate ``value`` [m] on ``axis`` (0: x, 1: y).

    The cut of the hull of a point set by a line is the hull of the points where the
    segments between them cross the line: exact over the boxes' corners.

    Returns:
        ``(lo, hi)`` [m] along the other axis, or None when the line misses the hull.
    """
    corners = np.array([(x, y) for (xs, ys) in boxes for x in xs for y in ys], dtype=float)
    along, other = corners[:, axis], corners[:, 1 - axis]
    below, above = along <= value, along >= value
    cut: list[float] = list(other[below & above])
    for i in np.flatnonzero(below & ~above):
        for j in np.flatnonzero(above & ~below):
            t = (value - along[i]) / (along[j] - along[i])
            cut.append(float(other[i] + t * (other[j] - other[i])))
    if not cut:
        return None
    return min(cut), max(cut)


def coupled_setpoints(
    boxes: Sequence[Box],
    zmp: tuple[float, float],
    limits: tuple[tuple[float, float], tuple[float, float]],
    margin_of: Callable[[int, float], float],
) -> tuple[int, float] | None:
    """Which setpoint to move, and where, so that the ZMP ``zmp`` lies in the stance.

    Args:
        boxes: the two soles' ZMP boxes (back and front) [m].
        zmp: ``(x_set, y_set)`` [m] the two CM channels ask for.
        limits: each channel's own ``y_set`` limits [m] (the double support's spans).
        margin_of: ``margin_of(axis, y_set)``: that channel's next-state margin in its
            section with its setpoint at ``y_set`` (−inf when it cannot say).

    Returns:
        None when ``zmp`` lies in the hull (shrunk by :data:`HULL_SLACK` along each cut)
        or no move helps; else ``(axis, y_set)``: the channel to move and its new
        setpoint, the nearest point of the cut at the other channel's setpoint, of the
        two moves the one that keeps the smaller of the two channels' margins larger.
    """
    best: tuple[float, int, float] | None = None
    keep: tuple[float, float] | None = None  # the margins as asked, once a move is weighed
    inside = True
    for axis in (0, 1):
        cut = hull_slice(boxes, 1 - axis, zmp[1 - axis])
        if cut is None:
            continue
        lo = max(cut[0] + HULL_SLACK, limits[axis][0])
        hi = min(cut[1] - HULL_SLACK, limits[axis][1])
        if lo > hi:
            continue
        value = min(max(zmp[axis], lo), hi)
        if value == zmp[axis]:
            return None  # inside the cut: the plant can realise it
        inside = False
        if keep is None:
            keep = (margin_of(0, zmp[0]), margin_of(1, zmp[1]))
        moved = margin_of(axis, value)
        score = min(moved, keep[1 - axis])
        if best is None or score > best[0]:
            best = (score, axis, value)
    if inside or best is None:
        return None
    return best[1], best[2]
