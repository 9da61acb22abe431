"""Which feet carry the biped: its support mode, commanded and confirmed, from its contacts.

The state machine between the plan's foot activities and MuJoCo's sole contacts:

- ``double → left|right`` takes effect at once when commanded (the other foot swings);
  ``left|right → double`` is only commanded, and takes effect when the swing sole has
  ``touchdown_corners`` corners on the floor (:meth:`Footing.observe`).
- A foot's contact changes (touchdown, lift-off) are debounced: a change counts once it
  has persisted for ``debounce_steps`` physics steps, and is dated from its first step.
- A stance foot off the floor for ``stance_loss_tolerance`` [s] is a fault: the QP plans
  forces on a sole that carries none.

Every change is reported as an :class:`~chekhov_run.plants.base.ObservedEvent` into the
plant's event list.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.base import SUPPORTS, EventKind, ObservedEvent, Support
from chekhov_run.plants.biped.model import FEET
from chekhov_run.plants.swing import SwingClock


class Footing:
    """The biped's support mode and debounced contacts.

    Args:
        contact: whether each foot touches the floor at the start.
        debounce_steps: physics steps a contact change must persist to count (≥ 1).
        touchdown_corners: sole corners on the floor that confirm a swing foot's landing.
        stance_loss_tolerance: how long a stance foot may be off the floor [s].
        events: the plant's event list, appended to.

    Attributes:
        support: the support mode in force.
        commanded: the support mode last commanded (``double`` while a landing is awaited).
        swing_since: when the current single support began [s].
        airborne: per foot, whether its sole left the floor since its swing began.
        contact: per foot, its debounced contact.
        clock: the swings and touchdowns the plan's activities imply.
    """

    def __init__(
        self,
        contact: Mapping[str, bool],
        debounce_steps: int,
        touchdown_corners: int,
        stance_loss_tolerance: float,
        events: list[ObservedEvent],
    ) -> None:
        self.support: Support = "double"
        self.commanded: Support = "double"
        self.swing_since = 0.0  # [s]
        self.airborne = dict.fromkeys(FEET, False)
        self.contact = dict(contact)
        self.clock = SwingClock()
        self._debounce_steps = debounce_steps
        self._touchdown_corners = touchdown_corners
        self._stance_loss_tolerance = stance_loss_tolerance  # [s]
        self._events = events
        self._pending = dict.fromkeys(FEET, 0)  # steps a contact change has persisted
        self._pending_since = dict.fromkeys(FEET, 0.0)  # [s] its first step
        self._stance_lost: dict[str, float] = {}  # stance foot -> since when it is off [s]

    def stance(self) -> tuple[str, ...]:
        """The feet in stance: both, or the one of a single support."""
        return FEET if self.support == "double" else (self.support,)

    def command(self, support: Support, now: float) -> None:
        """Command a support mode at ``now`` [s].

        Commanding the single support in force while its landing (double support) is
        pending calls the landing off: the swing goes on (a capture step from a landing).

        Raises:
            PlantError: for an unknown mode, or a switch between single supports that does
                not pass through double support.
        """
        if support not in SUPPORTS:
            raise PlantError(f"unknown support {support!r}; available: {', '.join(SUPPORTS)}")
        if support == self.commanded:
            return
        if support != "double" and self.support == support:
            self.commanded = support  # a landing called off: the swing goes on
            return
        if support != "double" and self.support != "double":
            raise PlantError(
                f"cannot switch from {self.support} support to {support} support directly; "
                "command double support and wait for the touchdown first"
            )
        self.commanded = support
        if support != "double":
            self._enter(support, now)

    def activities(self, active: Collection[str], started: Collection[str], now: float) -> None:
        """Command the support mode the driven foot channels imply; time the swings."""
        support = self.clock.activities(active, started, now)
        if support is not None:
            self.command(support, now)

    def may_finish(self, ending: Collection[str], starting: Collection[str]) -> bool:
        """Whether each foot whose swing ends has touched down since the swing began."""
        return self.clock.may_finish(ending, starting)

    def observe(self, down: Mapping[str, int], now: float) -> tuple[str | None, str]:
        """Take in one physics step's sole contacts.

        Args:
            down: sole corners on the floor, per foot.
            now: the step's time [s].

        Returns:
            The swing foot whose landing confirmed double support at this step (its
            setpoints are to be reset to where it landed), or None; and ``""`` or why a
            stance foot's loss of contact is a fault.
        """
        for foot in FEET:
            touching = down[foot] > 0
            if touching == self.contact[foot]:
                self._pending[foot] = 0
                continue
            if self._pending[foot] == 0:
                self._pending_since[foot] = now
            self._pending[foot] += 1
            if self._pending[foot] >= self._debounce_steps:
                self._change_contact(foot, touching)
        fault = self._stance_loss(now) if self._stance_lost else ""
        if self.commanded == "double" and self.support != "double":
            swing = "right" if self.support == "left" else "left"
            if down[swing] >= self._touchdown_corners:
                self._enter("double", now)
                self.airborne[swing] = False
                return swing, fault
        return None, fault

    def _change_contact(self, foot: str, touching: bool) -> None:
        """A debounced touchdown or lift-off of ``foot``, dated from its first step."""
        since = self._pending_since[foot]
        self.contact[foot] = touching
        self._pending[foot] = 0
        kind: EventKind = "touchdown" if touching else "liftoff"
        if not touching and foot not in self.stance():
            self.airborne[foot] = True
        if touching:
            self.clock.touched_down(foot, since)
            self._stance_lost.pop(foot, None)
        elif foot in self.stance():
            self._stance_lost[foot] = since
        self._events.append(ObservedEvent(kind, since, foot, f"{foot} foot {kind}"))

    def _stance_loss(self, now: float) -> str:
        """Why a stance foot off the floor for ``stance_loss_tolerance`` is a fault, or ``""``."""
        stance = self.stance()
        for foot in [f for f in self._stance_lost if f not in stance]:
            del self._stance_lost[foot]  # it swings now: its lift-off is the plan's
        for foot, since in self._stance_lost.items():
            # The QP plans forces on a sole that carries none: past a bounce, nothing it
            # commands is what the robot does any more.
            off = now - since
            if off >= self._stance_loss_tolerance - 1e-9:
                return (
                    f"the {foot} foot lost its contact at {since:.3f} s in {self.support} "
                    f"support (no sole corner on the floor for {off * 1e3:.0f} ms)"
                )
        return ""

    def _enter(self, support: Support, now: float) -> None:
        """Put ``support`` in force at ``now`` [s] and report it."""
        if support != "double":
            self.swing_since = now
        self.support = support
        self._events.append(ObservedEvent("support", now, support, f"{support} support"))
