"""The ball observed: its predicted and actual arrival, the kick, and the plant that reports them.

:class:`BallWorld` is an observer of the plant (``plant.observers``), called after every
physics step. Every ``sample_period`` it measures the ball's centre (with optional
Gaussian noise), fits ``s(t) = s0 − v0 t + a t²/2`` to the distance ``s`` left along the
path (least squares, ``a`` known; a growing window, in sums: O(1) a sample), and predicts
the crossing time with a worst-case accuracy (3σ of the fit plus the model's error); it
records the actual crossing (interpolated between physics steps), the ball's contacts
with the kicking foot's collision geoms (the home biped's kick plate is one of them), and
after the last contact the ball's velocity: ``kicked`` when it left the foot at ≥
:data:`KICK_MIN_SPEED` within ±:data:`KICK_MAX_ANGLE` of ``+x``.

:class:`BallBipedPlant` is the biped on the ball's scene (:mod:`.ball_scene`,
whose names this module re-exports), reporting the ball as the plan's contingent event.

The ball collides with every collision geom of the robot (:mod:`.ball_scene`); the
biped's sensor counts only the robot's contacts with the world's fixed geoms
(:class:`~chekhov_run.plants.biped.model.Sensor`), so the ball on the floor or against
the robot is no fall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.base import ObservedEvent
from chekhov_run.plants.biped.ball_scene import (
    BALL_MASS,
    BALL_RADIUS,
    DECELERATION,
    ROLLING_FRICTION,
    Approach,
    BallConfig,
    Launch,
    Scene,
    ball_collision_bits,
    build_scene,
    compute_launch,
    kick_height_for,
    kick_point_of,
    kick_reach,
    measure_deceleration,
)
from chekhov_run.plants.biped.plant import BipedConfig, BipedPlant

__all__ = [
    "BALL_MASS",
    "BALL_RADIUS",
    "DECELERATION",
    "KICK_MAX_ANGLE",
    "KICK_MIN_SPEED",
    "ROLLING_FRICTION",
    "Approach",
    "BallBipedPlant",
    "BallConfig",
    "BallPrediction",
    "BallReport",
    "BallWorld",
    "Launch",
    "Scene",
    "attach",
    "ball_collision_bits",
    "build_scene",
    "compute_launch",
    "kick_height_for",
    "kick_point_of",
    "kick_reach",
    "measure_deceleration",
]

#: The constant-deceleration model's worst error in the arrival time it predicts, measured
#: against the simulation (under 0.3 ms over 3.3 s of lead): a floor and a ramp per second.
MODEL_ERROR = (0.001, 0.001)  # ([s], [s/s])
#: A kick: the ball leaves the foot at least this fast [m/s] ...
KICK_MIN_SPEED = 1.0
#: ... within this angle of the walking direction +x [deg].
KICK_MAX_ANGLE = 30.0
#: The ball's contacts with the kicking foot are looked for only within this distance [m]
#: of the foot's origin.
_NEAR = 0.5


@dataclass(frozen=True)
class BallPrediction:
    """A prediction of the ball's arrival.

    Attributes:
        at: when it was made [s].
        time: the predicted crossing of the kick point's plane [s].
        accuracy: its worst error, 3σ of the fit plus the model's error [s].
    """

    at: float  # [s]
    time: float  # [s]
    accuracy: float  # [s]


@dataclass(frozen=True)
class BallReport:
    """What the ball did.

    Attributes:
        arrival: when its centre crossed the kick point's plane [s], None if it did not.
        predicted: the last prediction before the arrival [s], None without one.
        prediction_accuracy: that prediction's stated accuracy [s].
        kicked: it left the kicking foot at ≥ 1 m/s within ±30° of +x.
        ball_speed_after: its horizontal speed 20 ms after it left the foot [m/s], None if
            the foot never touched it.
        direction_after: the angle of that velocity from +x [deg], None likewise.
        contact_time: the first contact with the kicking foot [s], None without one.
        launch_distance: the path length it rolled from [m].
    """

    arrival: float | None
    predicted: float | None
    prediction_accuracy: float | None
    kicked: bool
    ball_speed_after: float | None
    direction_after: float | None
    contact_time: float | None
    launch_distance: float

    def to_dict(self) -> dict[str, object]:
        """The report as JSON-ready plain Python."""
        return {
            "ball_arrival": self.arrival,
            "ball_predicted": self.predicted,
            "ball_prediction_accuracy": self.prediction_accuracy,
            "kicked": self.kicked,
            "ball_speed_after": self.ball_speed_after,
            "ball_direction_after": self.direction_after,
            "ball_contact_time": self.contact_time,
            "ball_launch_distance": self.launch_distance,
        }


@dataclass
class _Fit:
    """Sums of a least-squares fit of ``s + a t²/2 = s0 − v0 t`` (two unknowns)."""

    n: int = 0
    st: float = 0.0
    stt: float = 0.0
    sy: float = 0.0
    sty: float = 0.0
    syy: float = 0.0

    def add(self, t: float, y: float) -> None:
        self.n += 1
        self.st += t
        self.stt += t * t
        self.sy += y
        self.sty += t * y
        self.syy += y * y


@dataclass
class BallWorld:
    """Observes the ball after every physics step: predictions, arrival, kick.

    Use as an observer: ``plant.observers.append(world)`` (or :func:`attach`).

    Args:
        scene: the scene the plant simulates.
        sample_period: how often the ball is measured and the prediction updated [s].
        settle: measurements start this long after the launch [s] (the contact settles).
    """

    scene: Scene
    sample_period: float = 0.01  # [s]
    settle: float = 0.2  # [s]
    predictions: list[BallPrediction] = field(default_factory=list)
    arrival: float | None = None
    contact_time: float | None = None

    def __post_init__(self) -> None:
        """Look the ball's state up in the model."""
        model = self.scene.model
        joint = model.joint("ball")
        self._qa = int(joint.qposadr[0])
        self._va = int(joint.dofadr[0])
        self._direction = self.scene.config.direction
        self._target = self.scene.config.target
        self._dx, self._dy = (float(c) for c in self._direction)
        self._tx, self._ty = (float(c) for c in self._target)
        self._foot_body = self.scene.kick_body
        self._foot_geoms = np.array(self.scene.kick_geoms, dtype=np.intp)
        self._ball_geom = self.scene.ball_geom
        self._rng = np.random.default_rng(self.scene.config.seed)
        self._sigma = self.scene.config.observation_noise
        self._fit = _Fit()
        self._next_sample = self.settle
        self._s_prev = math.inf
        self._t_prev = 0.0
        self._touching = False
        self._left_at: float | None = None
        self._after: np.ndarray | None = None  # (2,) velocity 20 ms after leaving

    # -- the observer --------------------------------------------------------------------

    def __call__(self, plant: object) -> None:
        """Observe one physics step of ``plant`` (a BipedPlant simulating the scene)."""
        data = plant.data  # type: ignore[attr-defined]
        t = float(data.time)
        qpos = data.qpos
        x, y = float(qpos[self._qa]), float(qpos[self._qa + 1])
        # Plain floats: this runs after every physics step (numpy costs µs a call here).
        s = (self._tx - x) * self._dx + (self._ty - y) * self._dy
        if self.arrival is None and s <= 0.0 < self._s_prev:
            self.arrival = self._t_prev + (t - self._t_prev) * self._s_prev / (self._s_prev - s)
        self._s_prev, self._t_prev = s, t
        if t + 1e-9 >= self._next_sample:
            self._next_sample += self.sample_period
            if self.arrival is None:
                self._sample(t, np.array([x, y]))
        foot = data.xpos[self._foot_body]
        near = (float(foot[0]) - x) ** 2 + (float(foot[1]) - y) ** 2 < _NEAR**2
        if near or self._touching or (self._left_at is not None and self._after is None):
            self._watch_contact(data, t)

    def _sample(self, t: float, position: np.ndarray) -> None:
        measured = position + (self._rng.normal(0.0, self._sigma, 2) if self._sigma > 0 else 0.0)
        s = float((self._target - measured) @ self._direction)
        self._fit.add(t, s - 0.5 * DECELERATION * t * t)
        prediction = self._predict(t)
        if prediction is not None:
            self.predictions.append(prediction)

    def _predict(self, now: float) -> BallPrediction | None:
        f = self._fit
        if f.n < 3:
            return None
        det = f.n * f.stt - f.st * f.st
        if det <= 0.0:
            return None
        # y = c0 + c1 t with c0 = s0, c1 = −v0.
        c1 = (f.n * f.sty - f.st * f.sy) / det
        c0 = (f.sy - c1 * f.st) / f.n
        a = DECELERATION
        # s(t) = c0 + c1 t + a t²/2 = 0: the first root after now.
        disc = c1 * c1 - 2.0 * a * c0
        if disc < 0.0:
            return None  # it stops before the plane
        crossing = (-c1 - math.sqrt(disc)) / a
        # 3σ of the crossing time from the fit's covariance (σ of the measurement known,
        # or the fit's residual when it is exact) ...
        sigma2 = self._sigma**2
        var_c0 = sigma2 * f.stt / det
        var_c1 = sigma2 * f.n / det
        cov = -sigma2 * f.st / det
        ds_dt = c1 + a * crossing  # s'(t*) = −(speed at the crossing) < 0
        if ds_dt >= 0.0:
            return None
        g0, g1 = -1.0 / ds_dt, -crossing / ds_dt  # ∂t*/∂c0, ∂t*/∂c1
        spread = 3.0 * math.sqrt(max(g0 * g0 * var_c0 + g1 * g1 * var_c1 + 2 * g0 * g1 * cov, 0.0))
        lead = max(crossing - now, 0.0)
        model = MODEL_ERROR[0] + MODEL_ERROR[1] * lead
        return BallPrediction(at=now, time=crossing, accuracy=spread + model)

    def _watch_contact(self, data: mujoco.MjData, t: float) -> None:
        geoms = data.contact.geom[: data.ncon]  # (ncon, 2)
        other = np.where(geoms[:, 0] == self._ball_geom, geoms[:, 1], geoms[:, 0])
        mine = (geoms[:, 0] == self._ball_geom) | (geoms[:, 1] == self._ball_geom)
        touching = bool(np.any(mine & np.isin(other, self._foot_geoms)))
        if touching and self.contact_time is None:
            self.contact_time = t
        if self._touching and not touching:
            self._left_at = t
            self._after = None
        self._touching = touching
        if self._left_at is not None and self._after is None and t >= self._left_at + 0.02:
            self._after = data.qvel[self._va : self._va + 2].copy()

    # -- results -------------------------------------------------------------------------

    def prediction(self) -> BallPrediction | None:
        """The latest prediction, None before the first."""
        return self.predictions[-1] if self.predictions else None

    @property
    def kicked(self) -> bool:
        """Whether the ball left the kicking foot at ≥ 1 m/s within ±30° of +x."""
        if self._after is None:
            return False
        speed = float(np.hypot(*self._after))
        angle = math.degrees(math.atan2(self._after[1], self._after[0]))
        return speed >= KICK_MIN_SPEED and abs(angle) <= KICK_MAX_ANGLE

    @property
    def ball_speed_after(self) -> float | None:
        """Horizontal speed 20 ms after the ball left the foot [m/s]; None if never hit."""
        return None if self._after is None else float(np.hypot(*self._after))

    def report(self) -> BallReport:
        """What the ball did so far."""
        last = None
        for p in self.predictions:
            if self.arrival is None or p.at <= self.arrival:
                last = p
        angle = None
        if self._after is not None:
            angle = math.degrees(math.atan2(self._after[1], self._after[0]))
        return BallReport(
            arrival=self.arrival,
            predicted=None if last is None else last.time,
            prediction_accuracy=None if last is None else last.accuracy,
            kicked=self.kicked,
            ball_speed_after=self.ball_speed_after,
            direction_after=angle,
            contact_time=self.contact_time,
            launch_distance=self.scene.launch.distance,
        )


def attach(
    plant: object, scene: Scene, sample_period: float = 0.01, settle: float = 0.2
) -> BallWorld:
    """Watch the ball of ``scene`` on ``plant`` (a BipedPlant built on ``scene.model``).

    Installs a :class:`BallWorld` observer.

    Args:
        plant: the biped plant.
        scene: its scene.
        sample_period: how often the ball is measured [s].
        settle: measurements start this long after the launch [s].

    Returns:
        The ball world, observing.

    Raises:
        PlantError: the plant does not simulate ``scene.model``.
    """
    if getattr(plant, "model", None) is not scene.model:
        raise PlantError("the plant does not simulate the ball's scene (BipedPlant(model=...))")
    world = BallWorld(scene, sample_period=sample_period, settle=settle)
    plant.observers.append(world)  # type: ignore[attr-defined]
    return world


class BallBipedPlant(BipedPlant):
    """The biped in the ball's scene, reporting the ball as the plan's contingent event.

    A :class:`~chekhov_run.plants.biped.plant.BipedPlant` on ``scene.model`` (the robot
    the scene was built on, ``scene.robot``) with a :class:`BallWorld` attached. Each
    :meth:`advance` also returns, as :class:`~chekhov_run.plants.base.ObservedEvent`, the
    ball's arrival (kind ``contingent``, subject ``event``, at the interpolated crossing
    time) and, while it is still to come, the latest prediction made meanwhile (kind
    ``prediction``, made at the end of the advance, with its predicted time and accuracy).

    Args:
        scene: the scene (:func:`build_scene`).
        config: the biped's settings.
        event: the plan's contingent event the ball's arrival is.
    """

    def __init__(
        self, scene: Scene, config: BipedConfig | None = None, event: str = "ball_arrives"
    ) -> None:
        """Build the plant on the scene and attach the ball world."""
        self.scene = scene
        self.event = event
        super().__init__(config, model=scene.model, robot=scene.robot)
        self.world = attach(self, scene)
        self._reported = 0  # predictions reported so far
        self._arrival_reported = False

    def reset(self) -> None:
        """Stand the robot up again and launch the ball again (its exact launch state)."""
        super().reset()
        scene = getattr(self, "scene", None)
        if scene is None:
            return  # BipedPlant.__init__'s reset, before the scene is known
        m, d = self.model, self.data
        # The biped's init noise perturbs every qpos past the base's, the ball's too.
        ball = m.joint("ball")
        qa, va = int(ball.qposadr[0]), int(ball.dofadr[0])
        launch = scene.launch
        d.qpos[qa : qa + 7] = [*launch.position, 1.0, 0.0, 0.0, 0.0]
        d.qvel[va : va + 6] = [*launch.velocity, *launch.spin]
        mujoco.mj_forward(m, d)
        if hasattr(self, "world"):
            self.observers.remove(self.world)
            self.world = attach(self, scene)
            self._reported = 0
            self._arrival_reported = False

    def advance(self, duration: float) -> list[ObservedEvent]:
        """Simulate ``duration`` [s]; return the robot's events and the ball's.

        Raises:
            PlantError: for a negative or non-finite duration.
        """
        events = super().advance(duration)
        world = self.world
        if world.arrival is not None and not self._arrival_reported:
            self._arrival_reported = True
            events.append(
                ObservedEvent(
                    "contingent",
                    world.arrival,
                    self.event,
                    f"the ball's centre crossed the kick point's plane at {world.arrival:.4f} s",
                )
            )
        elif world.arrival is None and len(world.predictions) > self._reported:
            p = world.predictions[-1]
            events.append(
                ObservedEvent(
                    "prediction",
                    self.time,
                    self.event,
                    f"the ball predicted at {p.time:.4f} s ± {p.accuracy * 1e3:.1f} ms",
                    predicted=p.time,
                    accuracy=p.accuracy,
                )
            )
        self._reported = len(world.predictions)
        events.sort(key=lambda e: e.time)
        return events
