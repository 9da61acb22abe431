"""The vocabulary of the temporal networks: integer ticks, constraints, links and edges.

Shared by :mod:`chekhov_compile.temporal` (the simple temporal network: APSP and the
minimal dispatchable graph), :mod:`chekhov_compile.dispatchable` (which filters the
distance graph's edges), :mod:`chekhov_compile.dc` (dynamic controllability with
contingent links) and the errors of :mod:`chekhov_compile.exceptions` that name the
constraints of a cycle. It imports nothing of the compiler, so none of them import each
other in a circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "LOWER",
    "TICKS_PER_SECOND",
    "UPPER",
    "ContingentLink",
    "EdgeList",
    "TemporalConstraint",
    "format_ticks",
    "seconds_to_ticks",
]

TICKS_PER_SECOND = 1_000_000  # [1/s]: times are resolved to 1 µs, exact integer arithmetic

#: The bound a constraint (or a link) contributes to a cycle: its ``hi`` ...
UPPER = "upper"
#: ... or its ``lo``.
LOWER = "lower"


@dataclass(frozen=True)
class TemporalConstraint:
    """One simple temporal constraint ``lo <= t(to_event) - t(from_event) <= hi``.

    Attributes:
        from_event: index of the event the interval is measured from.
        to_event: index of the event the interval is measured to.
        lo: lower bound [s], may be ``-inf``.
        hi: upper bound [s], may be ``+inf``.
        label: how to name the constraint to the user, e.g.
            ``"constraints[1] (start -> finish)"`` or ``"activity shift_back (dynamics)"``.
    """

    from_event: int
    to_event: int
    lo: float  # [s]
    hi: float  # [s]
    label: str


@dataclass(frozen=True)
class ContingentLink:
    """A contingent link ``activation => contingent in [lo, hi]``: the world picks the duration.

    Attributes:
        activation: index of the event that starts the uncontrollable duration.
        contingent: index of the event the world schedules, ``lo`` to ``hi`` after it.
        lo: shortest duration [s], ``>= 0``.
        hi: longest duration [s], finite and ``> lo``.
        label: how to name the link to the user, e.g. ``"constraints[3] (kick -> ball)"``.
    """

    activation: int
    contingent: int
    lo: float  # [s]
    hi: float  # [s]
    label: str


@dataclass(frozen=True)
class EdgeList:
    """Intersected distance-graph edges ``src -> dst`` and the constraint bound each came from.

    A constraint ``lo <= t_j - t_i <= hi`` gives the edge ``i -> j`` of weight ``hi`` and
    ``j -> i`` of weight ``-lo``; parallel edges are intersected (the smallest weight kept).

    Attributes:
        src: ``(m,)`` int64, the edges' sources (event indices).
        dst: ``(m,)`` int64, their destinations.
        weight: ``(m,)`` float64 holding exact integers [ticks]: ``t_dst - t_src <= weight``.
        constraint: ``(m,)`` int64, the index of the constraint each edge came from.
        is_lower: ``(m,)`` bool: the edge is its constraint's ``-lo`` (else its ``hi``).
    """

    src: np.ndarray
    dst: np.ndarray
    weight: np.ndarray
    constraint: np.ndarray
    is_lower: np.ndarray


def seconds_to_ticks(t: float) -> int | float:
    """Return ``round(t * TICKS_PER_SECOND)`` as an int; ``±inf`` stays ``±inf``.

    Args:
        t: a time or duration [s].

    Returns:
        The same in integer ticks, or the infinite float unchanged.

    Raises:
        ValueError: ``t`` is NaN.
    """
    if math.isnan(t):
        raise ValueError("a time must be a number, got NaN")
    if math.isinf(t):
        return t
    return round(t * TICKS_PER_SECOND)


def format_ticks(ticks: int) -> str:
    """Return ``ticks`` as an exact decimal number of seconds, e.g. ``1200000 -> "1.2"``.

    Args:
        ticks: a duration [ticks].

    Returns:
        The duration in seconds, without trailing zeros and without float rounding.
    """
    sign = "-" if ticks < 0 else ""
    whole, frac = divmod(abs(int(ticks)), TICKS_PER_SECOND)
    if frac == 0:
        return f"{sign}{whole}"
    digits = len(str(TICKS_PER_SECOND)) - 1
    return f"{sign}{whole}.{frac:0{digits}d}".rstrip("0")
