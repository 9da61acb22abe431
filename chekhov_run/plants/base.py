"""The interfaces of plants: the channels the dispatcher drives, feet, events, pushes."""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

#: Which feet carry the robot: both, only the left one, or only the right one.
Support = Literal["double", "left", "right"]
SUPPORTS: tuple[Support, ...] = ("double", "left", "right")

#: What a plant can observe and report.
EventKind = Literal[
    "touchdown",
    "liftoff",
    "support",
    "zmp_saturated",
    "zmp_released",
    "qp_fallback",
    "contingent",
    "prediction",
]


@dataclass(frozen=True)
class ChannelState:
    """The state ``x = (y, y')`` of one SISO channel.

    Attributes:
        y: position [m].
        yd: velocity [m/s].
    """

    y: float
    yd: float


@dataclass(frozen=True)
class Gains:
    """Gains of the SISO law ``y'' = kp (y_set − y) + kd (yd_set − y')``.

    Any sign is allowed: the linear inverted pendulum is ``kp = −g/z``, ``kd = 0``.

    Attributes:
        kp: proportional gain [1/s²].
        kd: derivative gain [1/s].
    """

    kp: float
    kd: float


@dataclass(frozen=True)
class ObservedEvent:
    """Something the plant observed, with the simulated time it happened.

    Attributes:
        kind: ``touchdown`` / ``liftoff`` (a foot's contacts appeared / vanished),
            ``support`` (the support mode in force changed), ``zmp_saturated`` /
            ``zmp_released`` (the ZMP limit started / stopped binding a CM channel),
            ``qp_fallback`` (the whole-body QP failed and the last torques were held),
            ``contingent`` (a contingent event of the plan happened: the world's, never
            scheduled by the dispatcher; ``time`` is when it happened), ``prediction``
            (the plant predicts when a contingent event will happen: ``time`` is when
            the prediction was made, ``predicted`` and ``accuracy`` say when and how well).
        time: simulated time [s].
        subject: the foot (``left``/``right``), support mode, or channel concerned; for
            ``contingent`` and ``prediction``, the plan's event name (``ball_arrives``).
        detail: a short human-readable explanation, with units.
        predicted: for ``prediction``, the predicted time of ``subject`` [s]; else NaN.
        accuracy: for ``prediction``, its worst error ``|actual − predicted|`` [s]; else
            NaN.
    """

    kind: EventKind
    time: float
    subject: str = ""
    detail: str = ""
    predicted: float = math.nan  # [s]
    accuracy: float = math.nan  # [s]


@dataclass(frozen=True)
class Push:
    """An external force applied to the robot for a while.

    Attributes:
        force: force in the world frame [N], shape (3,).
        point: application point in the world frame at the push start [m], shape (3,);
            the point moves with the body it is attached to.
        duration: how long the force acts [s].
        body: name of the body pushed (the biped's pelvis by default).
        start: simulated start time [s]; ``None`` means now.
    """

    force: np.ndarray
    point: np.ndarray
    duration: float
    body: str = "pelvis"
    start: float | None = None

    @classmethod
    def of(
        cls,
        force: npt.ArrayLike,
        point: npt.ArrayLike,
        duration: float,
        body: str = "pelvis",
        start: float | None = None,
    ) -> Push:
        """Build a push, copying the arrays.

        Args:
            force: world force [N], shape (3,).
            point: world application point [m], shape (3,).
            duration: [s], > 0.
            body: name of the body pushed.
            start: start time [s], or ``None`` for now.

        Returns:
            The push.
        """
        f = np.array(force, dtype=float).reshape(3)
        p = np.array(point, dtype=float).reshape(3)
        return cls(force=f, point=p, duration=float(duration), body=body, start=start)


@dataclass
class ChannelCommand:
    """The setpoints and gains currently applied to one channel (mutable, plant-owned).

    Attributes:
        y_set: position setpoint [m].
        yd_set: velocity setpoint [m/s].
        gains: the SISO gains.
    """

    y_set: float
    yd_set: float
    gains: Gains = field(default_factory=lambda: Gains(0.0, 0.0))

    def acceleration(self, state: ChannelState) -> float:
        """Evaluate the law ``y'' = kp (y_set − y) + kd (yd_set − y')`` [m/s²].

        Args:
            state: the channel state.

        Returns:
            The commanded acceleration [m/s²].
        """
        return self.gains.kp * (self.y_set - state.y) + self.gains.kd * (self.yd_set - state.yd)


@runtime_checkable
class EventListener(Protocol):
    """What a plant may offer besides :class:`Plant`: to be told when the plan's events fire.

    Optional (the biped has no use for it): the dispatcher calls :meth:`event_fired` on a
    plant that has it, at every event it fires, so that a world with contingent events (a
    ball launched at ``launch``) can time them from their link's activation. A plant
    reports contingent events and their predictions from :meth:`Plant.advance` as
    :class:`ObservedEvent` of kind ``contingent`` / ``prediction``; a plant without
    contingent events reports none, and needs nothing else.
    """

    def event_fired(self, event: str, time: float) -> None:
        """Hear that the dispatcher fired ``event`` at ``time`` [s] (plant time)."""
        ...


@runtime_checkable
class Plant(Protocol):
    """What the dispatcher drives: a set of decoupled SISO channels advancing in time.

    Exactly what the dispatch loop uses: the ideal plant (exact integration of the SISO
    laws) and the MuJoCo biped both offer it, so the dispatcher cannot tell which one it
    drives. A plant with feet offers :class:`Legged` besides; one with contingent events,
    :class:`EventListener`.
    """

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        ...

    @property
    def channels(self) -> tuple[str, ...]:
        """Names of the channels, e.g. ``cm_x``, ``cm_y``, ``left_foot_z``."""
        ...

    def state(self, channel: str) -> ChannelState:
        """Return the measured state ``(y [m], y' [m/s])`` of a channel."""
        ...

    def set_setpoints(self, channel: str, y_set: float, yd_set: float = 0.0) -> None:
        """Set a channel's position [m] and velocity [m/s] setpoints."""
        ...

    def set_gains(self, channel: str, kp: float, kd: float) -> None:
        """Set a channel's gains kp [1/s²] and kd [1/s] (any sign)."""
        ...

    def set_activities(self, active: Collection[str], started: Collection[str]) -> None:
        """Say, at an event, which channels a running activity drives and which just started.

        A legged plant derives its support mode from it (a driven foot channel swings:
        :class:`~chekhov_run.plants.swing.SwingClock`); the ideal plant records it.
        """
        ...

    def may_finish(self, ending: Collection[str], starting: Collection[str]) -> bool:
        """Whether activities ending on channels ``ending`` may finish now (an event's gate).

        ``starting``: channels whose activities start at the same event. The biped says
        no while a foot whose swing ends has not touched down since the swing began.
        """
        ...

    def jump(self, channel: str, dy: float = 0.0, dyd: float = 0.0) -> None:
        """Jump a channel's state by ``dy`` [m] and ``dyd`` [m/s] (a disturbance).

        Raises:
            PlantError: the plant cannot (a physical plant is pushed instead).
        """
        ...

    @property
    def fallen(self) -> bool:
        """Whether the plant has fallen (nothing is left to dispatch then)."""
        ...

    @property
    def fault(self) -> str:
        """``""``, or one line saying why the plant can no longer follow its channels.

        The dispatcher aborts on a fault, naming it (the biped: its whole-body QP failed
        on too many consecutive ticks). It stays set once raised.
        """
        ...

    def advance(self, duration: float) -> list[ObservedEvent]:
        """Advance the simulated time by ``duration`` [s]; return the events observed."""
        ...


@runtime_checkable
class Legged(Plant, Protocol):
    """A plant with feet (the biped): what the recovery, pushes and falls need.

    The recovery (:mod:`chekhov_run.plants.biped.recovery`) reads the support mode, sets
    it and the least corner force and aims the CM with the LIPM's ``ω² = −lipm_kp()``;
    a run's pushes (:func:`chekhov_run.wiring.schedule_pushes`) turn a CM velocity jump
    ``Δċ`` into a force ``mass·Δċ / duration`` on a body at its position; a run's report
    stamps :attr:`fall_time`.
    """

    #: When it first fell [s], None while it has not.
    fall_time: float | None

    @property
    def support(self) -> Support:
        """The support mode in force."""
        ...

    @property
    def mass(self) -> float:
        """The robot's (nominal) mass [kg]."""
        ...

    @property
    def base_body(self) -> str:
        """The name of the floating base's body (where a run's pushes go)."""
        ...

    def set_support(self, support: Support) -> None:
        """Command the support mode (``double``, ``left`` or ``right``)."""
        ...

    def lipm_kp(self) -> float:
        """The LIPM gain ``−g / z_c`` [1/s²] (``ω² = −lipm_kp()``)."""
        ...

    def set_least_corner_force(self, newtons: float) -> None:
        """Set the least normal force per stance sole corner [N]."""
        ...

    def body_position(self, body: str) -> np.ndarray:
        """Return the world position of a body's origin [m], shape (3,) (a copy)."""
        ...

    def push(self, push: Push) -> None:
        """Schedule an external push."""
        ...

    def zmp(self) -> np.ndarray:
        """Return the measured centre of pressure (ZMP on flat ground) [m], shape (2,)."""
        ...
