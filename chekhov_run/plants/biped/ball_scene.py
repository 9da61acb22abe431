"""The ball's scene: a size-5 football added to a biped's MJCF, and its launch.

The scene is the robot's own model (the home biped's ``biped.xml``, or a described
robot's as :func:`~chekhov_run.plants.biped.loading.load_robot` builds it), unchanged, plus,
composed with :class:`mujoco.MjSpec`, a size-5 football: a sphere of radius
:data:`BALL_RADIUS` and mass :data:`BALL_MASS` with a shell's inertia (``I = 2/3 m r²``),
a free joint, and ``condim 6`` contacts whose rolling friction :data:`ROLLING_FRICTION`
[m] (MuJoCo's rolling-resistance length: the resisting torque is ``μ_r N``) gives a
constant deceleration of :data:`DECELERATION` on the floor, grass-like turf. For a
rolling shell the model predicts ``a = μ_r g / (r (1 + 2/3)) = 0.428 m/s²``; the
simulation gives 3.7 % less (the soft contact), measured by :func:`measure_deceleration`.

**The ball meets the robot as it is.** Its ``contype`` is the union of every geom's
``conaffinity`` bits in the robot's model, its ``conaffinity`` the union of their
``contype`` bits (:func:`ball_collision_bits`): MuJoCo's rule (two geoms collide when
``contype₁ & conaffinity₂ ≠ 0`` or ``contype₂ & conaffinity₁ ≠ 0``) then makes it collide
with the floor and with every collision geom of the robot, and nothing is filtered. It
kicks with whatever its foot is made of: the Booster T1 with its foot box, the home
biped with the kick plate ``biped.xml`` gives each foot (a massless box across the toe,
2 to 16 cm above the sole, its own springy contact), which collides like the rest of it.
Where the ball's centre is when the kicking foot first meets it is
:func:`kick_reach`, from the foot's collision geoms.

The launch (:func:`compute_launch`) rolls the ball without slip along a straight path,
from the side (``+y``, towards the right foot's kick point from the right) or from ahead
(``−x``), so that its centre crosses the kick point's plane (the plane through the kick
point normal to the path) ``arrival`` seconds after the start at ``arrival_speed``: with
the constant deceleration ``a``, ``v0 = v_arr + a T`` and the distance ``D = v_arr T +
a T²/2``, then ``D`` corrected by a few secant steps on a ball-only copy of the scene (the
same floor, options and contact model), so that the real simulation's arrival error stays
below a millisecond. The launch state is written into every keyframe of the scene (the
robot's stance among them): the plant's ``reset()`` puts the ball in motion at ``t = 0``.

What observes the ball, and the plant that reports it, are :mod:`chekhov_run.plants.biped.ball`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from typing import TYPE_CHECKING, Literal

import mujoco
import numpy as np

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.biped.model import FEET, BipedIndex, collision_geoms, load_model

if TYPE_CHECKING:
    from chekhov_run.plants.biped.robot import Robot

__all__ = [
    "BALL_MASS",
    "BALL_RADIUS",
    "DECELERATION",
    "ROLLING_FRICTION",
    "Approach",
    "BallConfig",
    "Launch",
    "Scene",
    "ball_collision_bits",
    "build_scene",
    "compute_launch",
    "kick_height_for",
    "kick_point_of",
    "kick_reach",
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
    """The compiled scene: the robot and the ball.

    Attributes:
        model: the compiled model (the robot's parts unchanged, at the ids they have in
            the robot's own model; the ball's body, geom and joint last).
        config: the ball's configuration.
        launch: its launch.
        kick_foot: the foot that kicks (``left`` or ``right``).
        kick_body: body id of that foot.
        kick_geoms: its collision geoms (what "the ball left the foot" watches).
        ball_geom: geom id of the ball.
        robot: the described robot the scene is built on, None for the home biped.
    """

    model: mujoco.MjModel
    config: BallConfig
    launch: Launch
    kick_foot: str
    kick_body: int
    kick_geoms: tuple[int, ...]
    ball_geom: int
    robot: Robot | None = None


def _robot_spec(robot: Robot | None) -> mujoco.MjSpec:
    """The robot's model as a spec: ``biped.xml``, or a described robot's as loaded."""
    if robot is None:
        xml = resources.files("chekhov_run.plants.biped").joinpath("biped.xml").read_text()
        return mujoco.MjSpec.from_string(xml)
    from chekhov_run.plants.biped.loading import robot_spec  # pydantic: only here

    return robot_spec(robot)


def _robot_model(robot: Robot | None) -> tuple[mujoco.MjModel, BipedIndex]:
    """The robot's own model (no ball) and its parts."""
    if robot is None:
        model = load_model()
        return model, BipedIndex.from_model(model)
    from chekhov_run.plants.biped.loading import biped_index  # pydantic: only here

    return robot.model, biped_index(robot)


def ball_collision_bits(model: mujoco.MjModel) -> tuple[int, int]:
    """Return the ball's ``(contype, conaffinity)``: it collides with every collision geom.

    ``contype`` is the union (bitwise or) of every geom's ``conaffinity`` in ``model``, and
    ``conaffinity`` the union of their ``contype``: for any geom with a bit set in either,
    ``contype_ball & conaffinity_g ≠ 0`` or ``contype_g & conaffinity_ball ≠ 0``. A geom
    with neither (a visual mesh) stays out of every contact, the ball's too.
    """
    contype = int(np.bitwise_or.reduce(model.geom_conaffinity.astype(np.int64)))
    conaffinity = int(np.bitwise_or.reduce(model.geom_contype.astype(np.int64)))
    return contype, conaffinity


def _add_ball(spec: mujoco.MjSpec, position: np.ndarray, bits: tuple[int, int]) -> None:
    body = spec.worldbody.add_body(name="ball", pos=list(position))
    body.add_freejoint(name="ball")
    geom = body.add_geom(
        name="ball",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[BALL_RADIUS, 0.0, 0.0],
        mass=BALL_MASS,
        condim=6,
        friction=[SLIDING_FRICTION, TORSIONAL_FRICTION, ROLLING_FRICTION],
        contype=bits[0],
        conaffinity=bits[1],
        rgba=[0.95, 0.95, 0.95, 1.0],
    )
    geom.typeinertia = mujoco.mjtGeomInertia.mjINERTIA_SHELL  # a football is hollow


def _ball_only_model(robot: Robot | None = None) -> mujoco.MjModel:
    """The robot's floor and options with the ball, the robot taken out (the launch's shooting)."""
    spec = _robot_spec(robot)
    bits = ball_collision_bits(spec.compile())
    for body in list(spec.worldbody.bodies):
        spec.delete(body)  # with its joints, geoms and sites
    for kind in ("sensors", "actuators", "tendons", "equalities", "excludes", "pairs", "keys"):
        for element in list(getattr(spec, kind)):
            spec.delete(element)  # what named the robot's parts
    _add_ball(spec, np.array([0.0, 0.0, BALL_RADIUS]), bits)
    return spec.compile()


def _foot_profile(foot: str, robot: Robot | None) -> list[tuple[float, float, float]]:
    """Each collision geom of ``foot`` as ``(x₁, z₀, z₁)`` relative to its sole centre [m].

    The robot at its stance pose; each geom taken as its bounding box (MuJoCo's
    ``geom_aabb``, in the geom's frame) in the world: its front ``x₁`` (along +x, the
    walking direction) and its bottom and top ``z₀ ≤ z₁``, from the sole centre.

    Raises:
        PlantError: an unknown foot.
    """
    if foot not in FEET:
        raise PlantError(f"foot must be left or right; got {foot!r}")
    model, index = _robot_model(robot)
    data = mujoco.MjData(model)
    data.qpos[:] = index.nominal_qpos
    mujoco.mj_forward(model, data)
    sole = data.site_xpos[index.sole_site[foot]]
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    profile = []
    for g in collision_geoms(model, index.foot_body[foot]):
        box = model.geom_aabb[g]  # (6,): centre, half sizes, in the geom's frame
        local = box[:3] + signs * box[3:]  # (8, 3)
        corners = data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T - sole
        profile.append(
            (float(corners[:, 0].max()), float(corners[:, 2].min()), float(corners[:, 2].max()))
        )
    return profile


def kick_reach(foot: str, height: float, robot: Robot | None = None) -> float:
    """Return how far ahead of the sole centre the ball's centre is when the foot meets it [m].

    The kicking foot at the robot's stance pose, lifted so that its sole is ``height``
    [m] above the floor; the ball on the floor (its centre ``c = r − height`` above the
    sole), straight ahead. Each collision geom of the foot is taken as its bounding box
    (:func:`_foot_profile`: front ``x₁``, bottom and top ``z₀ ≤ z₁`` from the sole
    centre). The ball first touches it at ``x₁ + r`` when ``z₀ ≤ c ≤ z₁`` (a face) and at
    ``x₁ + √(r² − Δz²)`` when the nearer edge is ``Δz < r`` below or above its centre;
    the reach is the largest over the geoms. The home biped's plate spans the centre
    (0.13 + 0.11 m); the Booster T1's 3 cm foot box with its sole 8 cm up too (0.1115 +
    0.11 m).

    Raises:
        PlantError: an unknown foot, or a foot that passes over or under the ball.
    """
    centre = BALL_RADIUS - height  # [m] the ball's centre above the sole
    reach = -math.inf
    for front, low, high in _foot_profile(foot, robot):
        gap = max(low - centre, centre - high, 0.0)  # [m] from the ball's centre height
        if gap < BALL_RADIUS:
            reach = max(reach, front + math.sqrt(BALL_RADIUS**2 - gap**2))
    if not math.isfinite(reach):
        raise PlantError(
            f"the {foot} foot with its sole {height:g} m up passes the ball (radius "
            f"{BALL_RADIUS} m) without touching it"
        )
    return reach


def kick_height_for(foot: str, robot: Robot | None = None) -> float:
    """Return the lowest sole height [m] at which the foot's front spans the ball's centre.

    ``r − z₁`` of the foot's front-most collision geom (:func:`_foot_profile`), ``z₁`` its
    top above the sole: lifted that high or more (up to ``r − z₀``), the foot meets the
    ball with a face at the height of its centre and pushes it horizontally. Negative
    when the foot's front reaches above the centre standing (the home biped's plate:
    0.11 − 0.16 m); the Booster T1's 3 cm box: 0.08 m.

    Raises:
        PlantError: an unknown foot.
    """
    front = max(_foot_profile(foot, robot))
    return BALL_RADIUS - front[2]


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


def build_scene(config: BallConfig, kick_foot: str = "right", robot: Robot | None = None) -> Scene:
    """Compose the robot's model with the ball, which ``kick_foot`` kicks; launch it.

    Args:
        config: the ball's configuration.
        kick_foot: ``left`` or ``right``.
        robot: a described robot (``load_robot``), None for the home biped.

    Returns:
        The compiled scene; every keyframe holds the ball's launch state.

    Raises:
        PlantError: an unknown foot.
    """
    if kick_foot not in FEET:
        raise PlantError(f"kick_foot must be left or right; got {kick_foot!r}")
    launch = compute_launch(config, _ball_only_model(robot))
    spec = _robot_spec(robot)
    _add_ball(spec, launch.position, ball_collision_bits(spec.compile()))
    model = spec.compile()
    ball = model.joint("ball")
    qa, va = int(ball.qposadr[0]), int(ball.dofadr[0])
    for key in range(model.nkey):
        model.key_qpos[key, qa : qa + 3] = launch.position
        model.key_qpos[key, qa + 3 : qa + 7] = [1.0, 0.0, 0.0, 0.0]
        model.key_qvel[key, va : va + 3] = launch.velocity
        model.key_qvel[key, va + 3 : va + 6] = launch.spin
    _, index = _robot_model(robot)  # the robot's ids are the scene's (the ball comes last)
    foot = index.foot_body[kick_foot]
    return Scene(
        model=model,
        config=config,
        launch=launch,
        kick_foot=kick_foot,
        kick_body=foot,
        kick_geoms=tuple(collision_geoms(model, foot)),
        ball_geom=model.geom("ball").id,
        robot=robot,
    )


def kick_point_of(
    foot: str, contact: float, height: float, robot: Robot | None = None
) -> tuple[float, float]:
    """Return the kick point (x, y) [m] of a kick whose sole reaches ``contact`` [m].

    ``contact`` is the sole centre's forward position at the contact, in the plan's
    coordinates of ``<foot>_foot_x`` (0 where the foot stands at the start), and
    ``height`` the sole's height above the floor then (``<foot>_foot_z``); the ball's
    centre is then :func:`kick_reach` ahead, at the sole's lateral position.

    Args:
        foot: the kicking foot.
        contact: [m].
        height: [m].
        robot: a described robot, None for the home biped.

    Raises:
        PlantError: an unknown foot, or one that misses the ball at that height.
    """
    reach = kick_reach(foot, height, robot)
    model, index = _robot_model(robot)
    data = mujoco.MjData(model)
    data.qpos[:] = index.nominal_qpos
    mujoco.mj_forward(model, data)
    sole = data.site_xpos[index.sole_site[foot]]
    return float(sole[0] + contact + reach), float(sole[1])
