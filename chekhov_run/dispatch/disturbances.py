"""Disturbances of a run: state jumps and the hook that applies them at their tick."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

__all__ = ["Disturbable", "StateJump", "jump_schedule"]


class Disturbable(Protocol):
    """What :func:`jump_schedule` drives: a dispatcher's clock and its ``disturb``."""

    @property
    def now(self) -> float:
        """The dispatcher's clock [s]."""
        ...

    def disturb(self, system: str, dy: float = 0.0, dyd: float = 0.0) -> None:
        """Jump a system's state by ``dy`` [m] and ``dyd`` [m/s] now."""
        ...


@dataclass(frozen=True)
class StateJump:
    """A disturbance: a jump of one system's state at a given time (ideal plant).

    Attributes:
        system: the plan system (mapped to its plant channel).
        time: when [s]; applied at the first tick at or after it, before measuring.
        dy: position jump [m].
        dyd: velocity jump [m/s].
    """

    system: str
    time: float
    dy: float
    dyd: float

    @classmethod
    def parse(cls, text: str) -> StateJump:
        """Parse ``SYSTEM:TIME:DY:DYD`` (e.g. ``cm_y:0.4:0:0.3``).

        Raises:
            ValueError: not four fields, or a field is not a finite number.
        """
        parts = text.split(":")
        if len(parts) != 4:
            raise ValueError(
                f"push {text!r}: expected SYSTEM:TIME:DY:DYD (time [s], jumps [m], [m/s]), "
                "e.g. cm_y:0.4:0:0.3"
            )
        try:
            t, dy, dyd = (float(v) for v in parts[1:])
        except ValueError:
            raise ValueError(
                f"push {text!r}: TIME, DY and DYD must be numbers (SYSTEM:TIME:DY:DYD)"
            ) from None
        if not all(math.isfinite(v) for v in (t, dy, dyd)) or t < 0:
            raise ValueError(f"push {text!r}: TIME must be >= 0 and every field finite")
        return cls(parts[0], t, dy, dyd)


def jump_schedule(jumps: Sequence[StateJump]) -> Callable[[Disturbable], None]:
    """Return a ``before_tick`` hook that applies each jump once, at its tick.

    Args:
        jumps: the disturbances.

    Returns:
        The hook for :meth:`~chekhov_run.dispatch.dispatcher.Dispatcher.run`.
    """
    pending = sorted(jumps, key=lambda j: j.time)

    def hook(d: Disturbable) -> None:
        while pending and pending[0].time <= d.now + 1e-9:
            j = pending.pop(0)
            d.disturb(j.system, j.dy, j.dyd)

    return hook
