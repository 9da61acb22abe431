"""Where to land inside a foothold region: the offset that keeps the most section margin.

An activity whose goal is a landing's (``docs/walking.md``, "Foothold regions") runs in
tubes towards its goal widened by the landing's region; its *nominal* tubes reach the
un-widened goal. Landing at offset ``d`` along the activity's axis moves that goal, and
every tube towards it, by ``(d, 0)`` in its phase plane ``(y, y')``: the state ``x`` then
has the margin of ``x − (d, 0)`` in the nominal section ``{z : N z ≤ h}``,

    m(d) = min_i (h_i − N_i · (x − (d, 0))) = min_i (c_i − a_i d),
    c_i = h_i − N_i · x,   a_i = −N_i,y    (N_i,y: the row's position component),

a concave piecewise-linear function of ``d`` (a minimum of affine ones, one per edge of
the section). Several activities on one axis (the centre of mass and the swing foot)
share the landing: their rows are stacked, and the smallest margin among them is again
such a minimum. :func:`best_offset` maximises it over the region ``[lo, hi]`` exactly
(:func:`chekhov_run.core.steering.deepest_on_interval`: the optimum is where a falling
row crosses a rising one, or an end of the interval). On the centre of mass's section
this margin is what keeps its capture point inside; on the swing foot's, what the foot
can still reach in the time left.

:func:`choose_offset` adds the hysteresis the dispatcher needs: the offset in force stays
while the state keeps a margin at it (an undisturbed walk lands at 0, as the plan without
regions does); only a state that has left its nominal sections there moves it, to the
best offset (and, with ``hold=False``, on to the best one each tick after that).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chekhov_run.core.steering import deepest_on_interval

__all__ = [
    "OffsetChoice",
    "best_offset",
    "choose_offset",
    "feasible_offsets",
    "margin_at",
    "offset_rows",
]


def offset_rows(
    normals: np.ndarray, offsets: np.ndarray, x: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(a, c)``: the margin of ``x − (d, 0)`` in ``{z : N z ≤ h}`` is ``min(c − a d)``.

    Args:
        normals: (r, 2) unit outward normals N (padding rows 0).
        offsets: (r,) offsets h (padding ``+inf``; an empty section ``−inf``).
        x: (2,) the state ``(y [m], y' [m/s])``.

    Returns:
        ``a = −N[:, 0]`` and ``c = h − N x``, both (r,).
    """
    return -normals[:, 0], offsets - normals @ x


def margin_at(a: np.ndarray, c: np.ndarray, d: float) -> float:
    """Return ``min_i (c_i − a_i d)``: the margin at offset ``d`` [m] (−inf: an empty section)."""
    with np.errstate(invalid="ignore"):  # 0 · inf of a padding row
        values = c - np.where(a == 0.0, 0.0, a * d)
    return float(values.min())


def feasible_offsets(
    rows: tuple[np.ndarray, np.ndarray], lo: float, hi: float, tol: float
) -> tuple[float, float] | None:
    """Return the offsets ``d ∈ [lo, hi]`` [m] with ``min_i (c_i − a_i d) ≥ −tol``, or None.

    Each row is a half-line of ``d``, ``a_i d ≤ c_i + tol``: ``d ≤ (c_i + tol) / a_i`` for
    ``a_i > 0``, ``d ≥ (c_i + tol) / a_i`` for ``a_i < 0``; a row with ``a_i = 0`` keeps
    all or nothing. Their intersection with ``[lo, hi]`` is one interval (or empty: None).
    """
    a, c = rows
    bound = c + tol
    if np.any((a == 0.0) & (bound < 0.0)):
        return None
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(a > 0.0, bound / np.where(a > 0.0, a, 1.0), np.inf)
        down = np.where(a < 0.0, bound / np.where(a < 0.0, a, 1.0), -np.inf)
    first, last = max(lo, float(down.max())), min(hi, float(up.min()))
    return (first, last) if first <= last else None


def best_offset(a: np.ndarray, c: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """Return the offset ``d ∈ [lo, hi]`` [m] with the largest margin, and that margin.

    Exact: ``max_d min_i (c_i − a_i d)``. Ties (a flat optimum) go to the crossing
    :func:`~chekhov_run.core.steering.deepest_on_interval` finds.
    """
    if lo == hi:
        return float(lo), margin_at(a, c, lo)
    return deepest_on_interval(a, c, lo, hi)


@dataclass(frozen=True)
class OffsetChoice:
    """One tick's choice of a landing's offset along one axis.

    Attributes:
        offset: the offset chosen [m].
        margin: the margin there [m] (negative: the state is outside every nominal
            section the region offers; the region tubes still hold it).
        moved: the offset differs from the one in force before.
    """

    offset: float
    margin: float
    moved: bool


def choose_offset(
    a: np.ndarray,
    c: np.ndarray,
    lo: float,
    hi: float,
    current: float,
    keep: float = 0.0,
    hold: bool = True,
) -> OffsetChoice:
    """Keep the offset in force while its margin is at least ``keep``, else take the best.

    Args:
        a: (r,) the rows' slopes (:func:`offset_rows`, stacked over the activities).
        c: (r,) their values at ``d = 0``.
        lo: the region's lower end along the axis [m] (≤ 0).
        hi: its upper end [m] (≥ 0).
        current: the offset in force [m] (clipped into ``[lo, hi]``).
        keep: the least margin that keeps it [m].
        hold: keep ``current`` while it has ``keep``; False: the best offset whenever it
            has a larger margin (tracking the best landing once a push moved it).

    Returns:
        The choice; the best offset only when it has a larger margin than ``current``.
    """
    current = min(max(current, lo), hi)
    held = margin_at(a, c, current)
    if hold and held >= keep:
        return OffsetChoice(current, held, False)
    best, margin = best_offset(a, c, lo, hi)
    if not margin > held:
        return OffsetChoice(current, held, False)
    return OffsetChoice(best, margin, best != current)
