"""The ball: a rolling football added to the biped's scene, launched to arrive on time, observed.

The scene is the biped's own MJCF (``biped.xml``, unchanged) plus, composed with
:class:`mujoco.MjSpec`:

- a size-5 football: a sphere of radius :data:`BALL_RADIUS` and mass :data:`BALL_MASS`
  with a shell's inertia (``I = 2/3 m r²``), a free joint, and ``condim 6`` contacts whose
  rolling friction :data:`ROLLING_FRICTION` [m] (MuJoCo's rolling-resistance length: the
  resisting torque is ``μ_r N``) gives a constant deceleration of :data:`DECELERATION`
  on the floor, grass-like turf. For a rolling shell the model predicts
  ``a = μ_r g / (r (1 + 2/3)) = 0.428 m/s²``; the simulation gives 3.7 % less (the soft
  contact), measured by :func:`measure_deceleration`;
- a kick plate on the kicking foot: a thin massless box across the toe, from 2 cm to
  16 cm above the sole (the ball's centre is 11 cm up: the corner spheres at the sole
  would strike it far below its centre and chip it). It collides with the ball only
  (``contype 0``, ``conaffinity 2``; the ball is ``contype 2``, ``conaffinity 1``: it
  touches the floor and the plate, the rest of the robot is transparent to it).

The launch (:func:`compute_launch`) rolls the ball without slip along a straight path,
from the side (``+y``, towards the right foot's kick point from the right) or from ahead
(``−x``), so that its centre crosses the kick point's plane (the plane through the kick
point normal to the path) ``arrival`` seconds after the start at ``arrival_speed``: with
the constant deceleration ``a``, ``v0 = v_arr + a T`` and the distance ``D = v_arr T +
a T²/2``, then ``D`` corrected by a few secant steps on a ball-only copy of the scene (the
same floor, options and contact model), so that the real simulation's arrival error stays
below a millisecond. The launch state is written into the ``stand`` keyframe: the plant's
``reset()`` puts the ball in motion at ``t = 0``.

:class:`BallWorld` is an observer of the plant (``plant.observers``), called after every
physics step. Every ``sample_period`` it measures the ball's centre (with optional
Gaussian noise), fits ``s(t) = s0 − v0 t + a t²/2`` to the distance ``s`` left along the
path (least squares, ``a`` known; a growing window, in sums: O(1) a sample), and predicts
the crossing time with a worst-case accuracy (3σ of the fit plus the model's error); it
records the actual crossing (interpolated between physics steps), the ball's contacts
with the kick plate, and after the last contact the ball's velocity: ``kicked`` when it
left the foot at ≥ :data:`KICK_MIN_SPEED` within ±:data:`KICK_MAX_ANGLE` of ``+x``.

The biped's sensor counts every contact that is not a sole corner on the floor as a fall;
:func:`attach` swaps in a :class:`SceneSensor` that leaves the ball's contacts out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from typing import Literal

import mujoco
import numpy as np

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.base import ObservedEvent
from chekhov_run.plants.biped import BipedConfig, BipedPlant
from chekhov_run.plants.biped_model import FEET, BipedIndex, Sensor, load_model

__all__ = [
    "BALL_MASS",
    "Approach",
    "BALL_RADIUS",
    "BallBipedPlant",
    "DECELERATION",
    "KICK_MAX_ANGLE",
    "KICK_MIN_SPEED",
    "ROLLING_FRICTION",
    "BallConfig",
    "BallPrediction",
    "BallReport",
    "BallWorld",
    "Launch",
    "Scene",
    "SceneSensor",
    "attach",
    "build_scene",
    "compute_launch",
    "kick_plate_reach",
    "kick_point_of",
    "measure_deceleration",
]

BALL_RADIUS = 0.11  # [m] a size-5 football
BALL_MASS = 0.43  # [kg]
#: MuJoCo's rolling friction of the ball on the floor [m], turf-like.
ROLLING_FRICTION = 0.008
#: Sliding and torsional friction of the ball's contacts.
SLIDING_FRICTION = 0.8
TORSIONAL_FRICTION = 0.005  # [m]
#: The ball's deceleration on the floor with :data:`ROLLING_FRICTION` [m/s²], as measured
#: by :func:`measure_deceleration` (a fit of the speed from 3 down to 0.6 m/s; a test keeps
#: it). Below ~0.5 m/s the soft rolling constraint lets go and the ball slows less: keep
#: the arrival speed above that.
DECELERATION = 0.418
#: The constant-deceleration model's worst error in the arrival time it predicts, measured
#: against the simulation (under 0.3 ms over 3.3 s of lead): a floor and a ramp per second.
MODEL_ERROR = (0.001, 0.001)  # ([s], [s/s])

#: A kick: the ball leaves the foot at least this fast [m/s] ...
KICK_MIN_SPEED = 1.0
#: ... within this angle of the walking direction +x [deg].
KICK_MAX_ANGLE = 30.0

#: The kick plate: half sizes [m] and its span above the sole [m].
PLATE_HALF_THICKNESS = 0.01
PLATE_BOTTOM = 0.02
PLATE_TOP = 0.16

#: The plate's contact with the ball: (time constant [s], damping ratio). On a foot driven
#: at 1.8 m/s into a resting ball it gives 2.15 m/s (the default (0.02, 1): 1.49 m/s).
PLATE_SOLREF = (0.005, 0.2)

#: The ball's contacts with the plate are looked for only within this distance [m] of it.
_NEAR = 0.5

_PREFIX = {"left": "l", "right": "r"}
Approach = Literal["side", "ahead"]


@dataclass(frozen=True)
class BallConfig:
    """Where and when the ball comes.

    Attributes:
        arrival: when the ball's centre crosses the kick point's plane [s] after the start.
        kick_point: the ball centre's (x, y) when it is kicked, world frame [m].
        lateral_offset: offset of the ball's path from the kick point, perpendicular to the
            path [m] (side: along +x; ahead: along +y); 0 rolls it through the point.
        observation_noise: standard deviation of the measured ball position [m].
        seed: seed of that noise.
        approach: ``side`` (rolling towards +y, from the robot's right) or ``ahead``
            (rolling towards −x, at the robot).
        arrival_speed: the ball's speed at the kick point [m/s].
    """

    arrival: float  # [s]
    kick_point: tuple[float, float]  # [m]
    lateral_offset: float = 0.0  # [m]
    observation_noise: float = 0.0  # [m]
    seed: int = 0
    approach: Approach = "side"
    arrival_speed: float = 0.6  # [m/s]

    def __post_init__(self) -> None:
        """Validate.

        Raises:
            PlantError: a value out of range, named with its range.
        """
        if not (math.isfinite(self.arrival) and self.arrival > 0.0):
            raise PlantError(f"ball arrival must be a time > 0 [s]; got {self.arrival}")
        if self.approach not in ("side", "ahead"):
            raise PlantError(f"ball approach must be side or ahead; got {self.approach!r}")
        if not (math.isfinite(self.arrival_speed) and self.arrival_speed > 0.0):
            raise PlantError(f"ball arrival_speed must be > 0 [m/s]; got {self.arrival_speed}")
        if not (math.isfinite(self.observation_noise) and self.observation_noise >= 0.0):
            raise PlantError(
                f"ball observation_noise must be >= 0 [m]; got {self.observation_noise}"
            )
        if not all(math.isfinite(c) for c in (*self.kick_point, self.lateral_offset)):
            raise PlantError("ball kick_point and lateral_offset must be finite [m]")

    @property
    def direction(self) -> np.ndarray:
        """Unit vector of the ball's path in the floor plane, shape (2,)."""
        return np.array([0.0, 1.0]) if self.approach == "side" else np.array([-1.0, 0.0])

    @property
    def target(self) -> np.ndarray:
        """Where the ball's path crosses the kick point's plane (x, y) [m], shape (2,)."""
        d = self.direction
        normal = np.array([-d[1], d[0]])  # the path's left
        return np.asarray(self.kick_point, dtype=float) - self.lateral_offset * normal * (
            1.0 if self.approach == "side" else -1.0
        )


@dataclass(frozen=True)
class Launch:
    """The ball's state at ``t = 0``.

    Attributes:
        position: centre (x, y, z) [m], shape (3,).
        velocity: linear velocity [m/s], shape (3,).
        spin: angular velocity [rad/s], shape (3,) (rolling without slip).
        distance: path length to the kick point's plane [m].
        simulated_arrival: the crossing time on the ball-only scene [s].
    """

    position: np.ndarray
    velocity: np.ndarray
    spin: np.ndarray
    distance: float  # [m]
    simulated_arrival: float  # [s]


@dataclass(frozen=True)
class Scene:
    """The compiled scene: the biped, the ball and the kick plate.

    Attributes:
        model: the compiled model (the biped's parts unchanged, the ball's joint last).
        config: the ball's configuration.
        launch: its launch.
        kick_foot: the foot carrying the plate.
        ball_geom: geom id of the ball.
        plate_geom: geom id of the kick plate.
    """

    model: mujoco.MjModel
    config: BallConfig
    launch: Launch
    kick_foot: str
    ball_geom: int
    plate_geom: int


def _biped_spec() -> mujoco.MjSpec:
    xml = resources.files("chekhov_run.plants").joinpath("biped.xml").read_text()
    return mujoco.MjSpec.from_string(xml)


def _add_ball(spec: mujoco.MjSpec, position: np.ndarray) -> None:
    body = spec.worldbody.add_body(name="ball", pos=list(position))
    body.add_freejoint(name="ball")
    geom = body.add_geom(
        name="ball",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[BALL_RADIUS, 0.0, 0.0],
        mass=BALL_MASS,
        condim=6,
        friction=[SLIDING_FRICTION, TORSIONAL_FRICTION, ROLLING_FRICTION],
        contype=2,
        conaffinity=1,
        rgba=[0.95, 0.95, 0.95, 1.0],
    )
    geom.typeinertia = mujoco.mjtGeomInertia.mjINERTIA_SHELL  # a football is hollow


def _ball_only_model() -> mujoco.MjModel:
    """The floor, the options and the ball, without the robot (for the launch's shooting)."""
    spec = _biped_spec()
    spec.delete(spec.body("pelvis"))  # with its joints, actuators go with their joints
    for key in list(spec.keys):
        spec.delete(key)
    _add_ball(spec, np.array([0.0, 0.0, BALL_RADIUS]))
    return spec.compile()


def kick_plate_reach() -> float:
    """Forward distance from the sole centre to the plate's front face [m] (0.13 m)."""
    # Foot box front at x = 0.14 m in the foot frame, sole centre at 0.03 m.
    return 0.14 - 0.03 + 2 * PLATE_HALF_THICKNESS


def _rolling_state(
    position: np.ndarray, speed: float, direction: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    v = np.array([direction[0], direction[1], 0.0]) * speed
    spin = np.cross([0.0, 0.0, 1.0], v) / BALL_RADIUS  # contact point at rest: v + w × (−r z) = 0
    return v, spin


def _simulate_crossing(
    model: mujoco.MjModel,
    position: np.ndarray,
    speed: float,
    direction: np.ndarray,
    target: np.ndarray,
    horizon: float,
) -> float:
    """Roll the ball on ``model`` (ball-only); return when it crosses the target's plane [s]."""
    data = mujoco.MjData(model)
    j = model.joint("ball")
    qa, va = int(j.qposadr[0]), int(j.dofadr[0])
    data.qpos[qa : qa + 3] = position
    data.qpos[qa + 3 : qa + 7] = [1.0, 0.0, 0.0, 0.0]
    v, spin = _rolling_state(position, speed, direction)
    data.qvel[va : va + 3] = v
    data.qvel[va + 3 : va + 6] = spin
    mujoco.mj_forward(model, data)
    s_prev = float((target - position[:2]) @ direction)
    t_prev = 0.0
    for _ in range(round(horizon / model.opt.timestep)):
        mujoco.mj_step(model, data)
        s = float((target - data.qpos[qa : qa + 2]) @ direction)
        if s <= 0.0:
            return t_prev + (data.time - t_prev) * s_prev / (s_prev - s)
        s_prev, t_prev = s, float(data.time)
    return math.inf


def compute_launch(config: BallConfig, model: mujoco.MjModel | None = None) -> Launch:
    """Return the launch that brings the ball to the kick point's plane at ``config.arrival``.

    The constant-deceleration model gives the speed ``v0 = v_arr + a T`` and distance
    ``D = v_arr T + a T²/2``; the distance is then corrected by secant steps on the
    ball-only scene until the simulated crossing is within 0.1 ms of ``T``.

    Args:
        config: the ball's configuration.
        model: the ball-only scene (built when None).

    Returns:
        The launch.

    Raises:
        PlantError: the shooting does not converge (it always has).
    """
    model = _ball_only_model() if model is None else model
    a, T, v_arr = DECELERATION, config.arrival, config.arrival_speed
    d, target = config.direction, config.target
    v0 = v_arr + a * T
    z0 = BALL_RADIUS

    def crossing(distance: float) -> float:
        start = np.array([*(target - d * distance), z0])
        return _simulate_crossing(model, start, v0, d, target, 2.0 * T + 1.0)

    distance = v_arr * T + 0.5 * a * T * T
    t = crossing(distance)
    for _ in range(8):
        if abs(t - T) < 1e-4:
            break
        # Near the plane the ball covers v_arr per second: the first correction.
        step = (T - t) * v_arr
        distance_next = distance + step
        t_next = crossing(distance_next)
        if math.isfinite(t_next) and math.isfinite(t) and t_next != t:
            slope = (distance_next - distance) / (t_next - t)
            distance, t = distance_next, t_next
            distance_next = distance + (T - t) * slope
            t_next = crossing(distance_next)
        distance, t = distance_next, t_next
    if not abs(t - T) < 1e-3:
        raise PlantError(f"the ball's launch did not converge: arrives at {t} s, asked {T} s")
    position = np.array([*(target - d * distance), z0])
    velocity, spin = _rolling_state(position, v0, d)
    return Launch(position, velocity, spin, float(distance), float(t))


def measure_deceleration(speeds: tuple[float, float] = (3.0, 0.6)) -> float:
    """Roll the ball on the floor and fit its deceleration [m/s²] between two speeds [m/s]."""
    model = _ball_only_model()
    data = mujoco.MjData(model)
    j = model.joint("ball")
    qa, va = int(j.qposadr[0]), int(j.dofadr[0])
    data.qpos[qa : qa + 3] = [0.0, 0.0, BALL_RADIUS]
    v, spin = _rolling_state(data.qpos[qa : qa + 3], speeds[0], np.array([1.0, 0.0]))
    data.qvel[va : va + 3], data.qvel[va + 3 : va + 6] = v, spin
    times, measured = [], []
    while True:
        mujoco.mj_step(model, data)
        speed = float(np.linalg.norm(data.qvel[va : va + 2]))
        if data.time > 0.1:  # past the contact's settling
            times.append(float(data.time))
            measured.append(speed)
        if speed < speeds[1] or data.time > 60.0:
            break
    return -float(np.polyfit(times, measured, 1)[0])


def build_scene(config: BallConfig, kick_foot: str = "right") -> Scene:
    """Compose the biped's MJCF with the ball and a kick plate on ``kick_foot``; launch it.

    Args:
        config: the ball's configuration.
        kick_foot: ``left`` or ``right``.

    Returns:
        The compiled scene; its ``stand`` keyframe holds the ball's launch state.

    Raises:
        PlantError: an unknown foot.
    """
    if kick_foot not in FEET:
        raise PlantError(f"kick_foot must be left or right; got {kick_foot!r}")
    launch = compute_launch(config)
    spec = _biped_spec()
    foot = spec.body(f"{_PREFIX[kick_foot]}_foot")
    sole_z = -0.06  # the sole's height in the foot frame [m]
    foot.add_geom(
        name="kick_plate",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[PLATE_HALF_THICKNESS, 0.05, (PLATE_TOP - PLATE_BOTTOM) / 2],
        pos=[0.14 + PLATE_HALF_THICKNESS, 0.0, sole_z + (PLATE_TOP + PLATE_BOTTOM) / 2],
        mass=0.0,  # the biped's dynamics unchanged
        contype=0,
        conaffinity=2,
        condim=3,
        # Its contact with the ball is its own (priority) and springy: a boot on a
        # football rebounds (restitution ~0.5), MuJoCo's default contact is critically
        # damped and gives the ball less than the foot's speed.
        priority=1,
        solref=list(PLATE_SOLREF),
        rgba=[0.9, 0.5, 0.1, 1.0],
    )
    _add_ball(spec, launch.position)
    model = spec.compile()
    ball = model.joint("ball")
    qa, va = int(ball.qposadr[0]), int(ball.dofadr[0])
    key = model.key("stand").id
    model.key_qpos[key, qa : qa + 3] = launch.position
    model.key_qpos[key, qa + 3 : qa + 7] = [1.0, 0.0, 0.0, 0.0]
    model.key_qvel[key, va : va + 3] = launch.velocity
    model.key_qvel[key, va + 3 : va + 6] = launch.spin
    return Scene(
        model=model,
        config=config,
        launch=launch,
        kick_foot=kick_foot,
        ball_geom=model.geom("ball").id,
        plate_geom=model.geom("kick_plate").id,
    )


class SceneSensor(Sensor):
    """The biped's sensor with the ball's contacts left out of the contact count.

    The biped's :class:`~chekhov_run.plants.biped_model.Sensor` counts any contact but a
    sole corner's on the floor as "other", which the plant takes for a fall; the ball on
    the floor, and the ball on the kick plate, are no fall.
    """

    def __init__(self, model: mujoco.MjModel, index: BipedIndex, ignored: tuple[int, ...]):
        """Build the sensor.

        Args:
            model: the scene.
            index: the biped's parts in it.
            ignored: geom ids whose contacts are not the robot's.
        """
        super().__init__(model, index)
        self._ignored = np.zeros(model.ngeom, dtype=bool)
        self._ignored[list(ignored)] = True
        # geom id -> 0 (left corner), 1 (right corner), 2 (anything else); the floor is 3.
        self._kind = np.full(model.ngeom, 2, dtype=np.intp)
        for k, foot in enumerate(FEET):
            self._kind[list(index.corner_geoms[foot])] = k
        self._kind[index.floor_geom] = 3

    def contacts(self, data: mujoco.MjData) -> tuple[dict[str, int], int]:
        """Count corner-on-floor contacts per foot and every other robot contact."""
        geoms = data.contact.geom[: data.ncon]  # (ncon, 2)
        mine = geoms[~self._ignored[geoms].any(axis=1)]
        kinds = np.sort(self._kind[mine], axis=1)
        on_floor = kinds[:, 1] == 3
        left = int(np.count_nonzero(on_floor & (kinds[:, 0] == 0)))
        right = int(np.count_nonzero(on_floor & (kinds[:, 0] == 1)))
        return {"left": left, "right": right}, len(mine) - left - right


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
        kicked: it left the kick plate at ≥ 1 m/s within ±30° of +x.
        ball_speed_after: its horizontal speed 20 ms after it left the plate [m/s], None if
            the plate never touched it.
        direction_after: the angle of that velocity from +x [deg], None likewise.
        contact_time: the first contact with the plate [s], None without one.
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
        self._plate = self.scene.plate_geom
        self._rng = np.random.default_rng(self.scene.config.seed)
        self._sigma = self.scene.config.observation_noise
        self._pair = tuple(sorted((self.scene.ball_geom, self.scene.plate_geom)))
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
        plate = data.geom_xpos[self._plate]
        near = (float(plate[0]) - x) ** 2 + (float(plate[1]) - y) ** 2 < _NEAR**2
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
        geoms = np.sort(data.contact.geom[: data.ncon], axis=1)
        touching = bool(np.any((geoms[:, 0] == self._pair[0]) & (geoms[:, 1] == self._pair[1])))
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
        """Whether the ball left the plate at ≥ 1 m/s within ±30° of +x."""
        if self._after is None:
            return False
        speed = float(np.hypot(*self._after))
        angle = math.degrees(math.atan2(self._after[1], self._after[0]))
        return speed >= KICK_MIN_SPEED and abs(angle) <= KICK_MAX_ANGLE

    @property
    def ball_speed_after(self) -> float | None:
        """Horizontal speed 20 ms after the ball left the plate [m/s]; None if never hit."""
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

    Installs a :class:`SceneSensor` (the ball's contacts are no fall) and a
    :class:`BallWorld` observer.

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
    index = plant.index  # type: ignore[attr-defined]
    # The sensor's own model: with a model error, the nominal copy the controller sees.
    seen = plant.sensor.model  # type: ignore[attr-defined]
    plant.sensor = SceneSensor(  # type: ignore[attr-defined]
        seen, index, (scene.ball_geom, scene.plate_geom)
    )
    world = BallWorld(scene, sample_period=sample_period, settle=settle)
    plant.observers.append(world)  # type: ignore[attr-defined]
    return world


def kick_point_of(foot: str, contact: float) -> tuple[float, float]:
    """Return the kick point (x, y) [m] of a kick whose sole reaches ``contact`` [m].

    ``contact`` is the sole centre's forward position at the contact, in the plan's
    coordinates of ``<foot>_foot_x`` (0 where the foot stands at the start); the ball's
    centre is then :func:`kick_plate_reach` + :data:`BALL_RADIUS` ahead, at the sole's
    lateral position.

    Raises:
        PlantError: an unknown foot.
    """
    if foot not in FEET:
        raise PlantError(f"foot must be left or right; got {foot!r}")
    model = load_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    sole = data.site_xpos[model.site(f"{_PREFIX[foot]}_sole").id]
    return (
        float(sole[0] + contact + kick_plate_reach() + BALL_RADIUS),
        float(sole[1]),
    )


class BallBipedPlant(BipedPlant):
    """The biped in the ball's scene, reporting the ball as the plan's contingent event.

    A :class:`~chekhov_run.plants.biped.BipedPlant` on ``scene.model`` with a
    :class:`BallWorld` attached. Each :meth:`advance` also returns, as
    :class:`~chekhov_run.plants.base.ObservedEvent`, the ball's arrival (kind
    ``contingent``, subject ``event``, at the interpolated crossing time) and, while it
    is still to come, the latest prediction made meanwhile (kind ``prediction``, made at
    the end of the advance, with its predicted time and accuracy).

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
        super().__init__(config, model=scene.model)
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
        # The biped's init noise perturbs every qpos past the pelvis', the ball's too.
        ball = m.joint("ball")
        qa, va = int(ball.qposadr[0]), int(ball.dofadr[0])
        key = m.key("stand").id
        d.qpos[qa : qa + 7] = m.key_qpos[key, qa : qa + 7]
        d.qvel[va : va + 6] = m.key_qvel[key, va : va + 6]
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
