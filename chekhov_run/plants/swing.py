"""The support mode a plan's foot activities imply, for any plant with foot channels.

A foot's channels are named ``left_foot_*`` / ``right_foot_*``; a foot channel driven by
a running activity swings. The ideal plant records the support mode this implies; a
legged plant commands it (:class:`~chekhov_run.plants.biped.footing.Footing`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from chekhov_run.plants.base import Support

#: Channel-name prefixes of the two feet: ``left_foot_z`` is the left foot's height.
FOOT_PREFIXES = ("left_foot_", "right_foot_")


def foot_of(channel: str) -> str:
    """Return ``left``/``right`` for a foot channel (``left_foot_z``), else ""."""
    for prefix in FOOT_PREFIXES:
        if channel.startswith(prefix):
            return prefix.split("_")[0]
    return ""


def support_for(active_channels: Iterable[str]) -> Support:
    """Return the support mode implied by the channels that have a running activity.

    A foot channel (``left_foot_*``, ``right_foot_*``) with an activity is swinging, so
    the robot stands on the other foot; with no foot, or both feet, driven: ``double``.

    Args:
        active_channels: channels with a running activity.

    Returns:
        ``left``, ``right`` or ``double``.
    """
    feet = {foot_of(c) for c in active_channels}
    left, right = "left" in feet, "right" in feet
    if left and not right:
        return "right"
    if right and not left:
        return "left"
    return "double"


class SwingClock:
    """The support mode and the touchdown gate that a plan's foot activities imply.

    At each event the executive says which channels a running activity drives
    (:meth:`activities`): a foot whose channels become driven starts a swing, and the
    support mode follows (:func:`support_for`). An activity ending a foot's swing may
    finish only once that foot has touched down since its swing began (:meth:`may_finish`):
    a sole a few mm above the floor is in its goal region but carries no weight yet.
    """

    def __init__(self) -> None:
        self.commanded: Support | None = None  # the last support mode commanded
        self.swing_start: dict[str, float] = {}  # foot -> when its swing began [s]
        self.touchdown: dict[str, float] = {}  # foot -> its last observed touchdown [s]

    def activities(
        self, active: Iterable[str], started: Iterable[str], now: float
    ) -> Support | None:
        """Record an event's activity changes; return the new support mode, or None if unchanged.

        Args:
            active: channels with a running activity after the event.
            started: channels whose activity starts at the event.
            now: the event's time [s].
        """
        active, started = frozenset(active), frozenset(started)
        busy = {foot_of(c) for c in active - started}  # feet that were already swinging
        for foot in {foot_of(c) for c in started} - busy - {""}:
            self.swing_start[foot] = now
        support = support_for(active)
        if support == self.commanded:
            return None
        self.commanded = support
        return support

    def touched_down(self, foot: str, time: float) -> None:
        """Record an observed touchdown of ``foot`` at ``time`` [s]."""
        self.touchdown[foot] = time

    def may_finish(self, ending: Iterable[str], starting: Iterable[str]) -> bool:
        """Whether activities ending on ``ending`` (and starting on ``starting``) may finish now.

        Each foot whose swing ends (a channel of it in ``ending``, none in ``starting``)
        must have touched down since its swing began.
        """
        feet = {foot_of(c) for c in ending} - {foot_of(c) for c in starting} - {""}
        return all(
            self.touchdown.get(f, -math.inf) >= self.swing_start.get(f, math.inf) for f in feet
        )
