"""The ideal plant: SISO channels integrated exactly, the reference behind the interface.

Each channel follows ``y'' = kp (y_set − y) + kd (yd_set − y')`` with no model error:
over an ``advance(d)`` with setpoints held, ``x(d) = Φ(d) x0 + γ(d) v``,
``v = kp·y_set + kd·yd_set`` (:func:`chekhov_run.core.siso.transition`). Disturbances are
state jumps (:meth:`IdealPlant.jump`). No MuJoCo, no feet: it is a
:class:`~chekhov_run.plants.base.Plant`, not a :class:`~chekhov_run.plants.base.Legged`
one (no pushes, no ZMP); it records the support mode the driven foot channels imply.

Contingent events (the world's: a ball's arrival) come from a script
(:class:`~chekhov_run.plants.world.ContingentScript` per event, ``contingent=``): the plant
reports each at its time, and its predictions from the script's ``predict_from`` on, as
``contingent`` / ``prediction`` observed events (:mod:`chekhov_run.plants.world`).
"""

from __future__ import annotations

import functools
from collections.abc import Collection, Mapping

import numpy as np

from chekhov_run.core.siso import transition
from chekhov_run.exceptions import PlantError
from chekhov_run.plants.base import (
    SUPPORTS,
    ChannelCommand,
    ChannelState,
    Gains,
    ObservedEvent,
    Support,
)
from chekhov_run.plants.swing import SwingClock
from chekhov_run.plants.world import ContingentScript, ScriptedWorld


@functools.lru_cache(maxsize=256)
def _transition(kp: float, kd: float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Φ(d), γ(d) of one channel, cached: a run advances by the same Δ thousands of times."""
    phi, gamma = transition(kp, kd, duration)
    phi.flags.writeable = False
    gamma.flags.writeable = False
    return phi, gamma


class IdealPlant:
    """Exact SISO channels behind the :class:`~chekhov_run.plants.base.Plant` interface.

    Args:
        initial: initial state per channel, ``(y [m], y' [m/s])``.
        gains: gains per channel (default: kp = kd = 0, a free double integrator).
        contingent: the script of each contingent event of the plan, by event name
            (``{"ball_arrives": ContingentScript(1.7, after="launch")}``); default none.
    """

    def __init__(
        self,
        initial: Mapping[str, tuple[float, float]],
        gains: Mapping[str, Gains] | None = None,
        contingent: Mapping[str, ContingentScript] | None = None,
    ) -> None:
        gains = gains or {}
        self._x = {ch: np.array(x, dtype=float).reshape(2) for ch, x in initial.items()}
        self._cmd = {
            ch: ChannelCommand(float(x[0]), 0.0, gains.get(ch, Gains(0.0, 0.0)))
            for ch, x in initial.items()
        }
        self._time = 0.0
        self._support: Support = "double"
        self._clock = SwingClock()
        self._events: list[ObservedEvent] = []
        self.world = ScriptedWorld(contingent or {})

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._time

    @property
    def channels(self) -> tuple[str, ...]:
        """Names of the channels, in the order given."""
        return tuple(self._x)

    def _check(self, channel: str) -> None:
        if channel not in self._x:
            raise PlantError(f"unknown channel {channel!r}; available: {', '.join(self.channels)}")

    def state(self, channel: str) -> ChannelState:
        """Exact state ``(y [m], y' [m/s])`` of a channel."""
        self._check(channel)
        y, yd = self._x[channel]
        return ChannelState(float(y), float(yd))

    def set_setpoints(self, channel: str, y_set: float, yd_set: float = 0.0) -> None:
        """Set a channel's setpoints [m], [m/s]."""
        self._check(channel)
        self._cmd[channel].y_set, self._cmd[channel].yd_set = float(y_set), float(yd_set)

    def set_gains(self, channel: str, kp: float, kd: float) -> None:
        """Set a channel's gains kp [1/s²], kd [1/s] (any sign)."""
        self._check(channel)
        self._cmd[channel].gains = Gains(float(kp), float(kd))

    def set_support(self, support: Support) -> None:
        """Record the support mode (the ideal plant has no feet); reported as an event."""
        if support not in SUPPORTS:
            raise PlantError(f"unknown support {support!r}; available: {', '.join(SUPPORTS)}")
        if support != self._support:
            self._support = support
            self._events.append(ObservedEvent("support", self._time, support, support))

    def set_activities(self, active: Collection[str], started: Collection[str]) -> None:
        """Command the support mode the driven foot channels imply (recorded as an event)."""
        support = self._clock.activities(active, started, self._time)
        if support is not None:
            self.set_support(support)

    def event_fired(self, event: str, time: float) -> None:
        """Hear that ``event`` fired at ``time`` [s]: the scripts' times count from it."""
        self.world.event_fired(event, time)

    def may_finish(self, ending: Collection[str], starting: Collection[str]) -> bool:
        """Always: the ideal plant has no contacts to wait for."""
        return True

    @property
    def fallen(self) -> bool:
        """Never: the ideal plant has nothing to fall."""
        return False

    @property
    def fault(self) -> str:
        """Never: exact integration cannot fail (a non-finite state is the dispatcher's check)."""
        return ""

    def jump(self, channel: str, dy: float = 0.0, dyd: float = 0.0) -> None:
        """Disturb a channel by a state jump.

        Args:
            channel: the channel.
            dy: position jump [m].
            dyd: velocity jump [m/s].
        """
        self._check(channel)
        self._x[channel] += (dy, dyd)

    def advance(self, duration: float) -> list[ObservedEvent]:
        """Advance exactly by ``duration`` [s] with the setpoints held."""
        if not (np.isfinite(duration) and duration >= 0.0):
            raise PlantError(f"advance needs a finite duration >= 0 [s]; got {duration}")
        start = self._time
        if duration > 0.0:
            for ch, x in self._x.items():
                cmd = self._cmd[ch]
                phi, gamma = _transition(cmd.gains.kp, cmd.gains.kd, float(duration))
                v = cmd.gains.kp * cmd.y_set + cmd.gains.kd * cmd.yd_set
                self._x[ch] = phi[0] @ x + gamma[0] * v
            self._time += float(duration)
        if self.world.scripts:
            self._events.extend(self.world.observe(start, self._time))
        events, self._events = self._events, []
        return events
