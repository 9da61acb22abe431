"""The ball's scene: a size-5 football added to the biped's MJCF, and its launch.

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

What observes the ball, and the plant that reports it, are :mod:`chekhov_run.plants.biped.ball`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from typing import Literal

import mujoco
import numpy as np

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.biped.model import FEET, load_model

__all__ = [
    "BALL_MASS",
    "BALL_RADIUS",
    "DECELERATION",
    "PLATE_SOLREF",
    "ROLLING_FRICTION",
    "Approach",
    "BallConfig",
    "Launch",
    "Scene",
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

#: The kick plate: half sizes [m] and its span above the sole [m].
PLATE_HALF_THICKNESS = 0.01
PLATE_BOTTOM = 0.02
PLATE_TOP = 0.16

#: The plate's contact with the ball: (time constant [s], damping ratio). On a foot driven
#: at 1.8 m/s into a resting ball it gives 2.15 m/s (the default (0.02, 1): 1.49 m/s).
PLATE_SOLREF = (0.005, 0.2)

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
    xml = resources.files("chekhov_run.plants.biped").joinpath("biped.xml").read_text()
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
