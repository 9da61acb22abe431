"""What a described biped is, derived from its model: soles, masses, legs, CM height, ω.

:func:`derive` measures a compiled model (the one :mod:`~chekhov_run.plants.biped.loading`
builds from a description) at its stance keyframe and at its reference pose ``qpos0``
(the legs straight). Nothing here names a robot's part: the names come from the
description.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from chekhov_run.core.geometry import convex_hull
from chekhov_run.plants.biped.description import ANKLE, KNEE, RobotDescription
from chekhov_run.plants.biped.model import collision_geoms
from chekhov_run.plants.biped.wbc_config import WbcConfig

FEET: tuple[str, str] = ("left", "right")
#: Points of a foot's collision geoms this close to the lowest one [m] belong to the sole.
SOLE_TOLERANCE = 0.001
#: Lowest points of a foot's geoms closer than this [m] are one contact point.
SAME_POINT = 1e-6
#: Points on the rim of a cylinder sampled for its lowest face.
_RIM_POINTS = 32
#: A walk's step is at most this fraction of the straight-leg step bound at its CM height
#: (:meth:`Robot.walking_cm_height`). A design choice, not a measurement of the robot: the
#: home biped walks its 0.2 m steps at 0.35 of its 0.569 m bound, and 0.4 leaves it there.
REACH_FRACTION = 0.4
#: On one leg with the trunk upright, the stance hip roll holds everything above it; a
#: robot whose hip roll would need more than this fraction of its limit for that leans
#: its trunk over the stance leg (:attr:`Robot.trunk_lean`). The rest is the dynamics'
#: (the swing leg's and the CM law's accelerations). A design choice.
HIP_ROLL_LOAD = 0.85
#: The share of each joint's torque limit a sole's reach (:attr:`Robot.sole_reach`) may
#: spend holding the robot's weight: the whole-body QP's own (``WbcConfig.torque_margin``).
REACH_TORQUE_SHARE = WbcConfig().torque_margin


@dataclass(frozen=True)
class LegGeometry:
    """One leg's lengths, measured with the leg straight (the model's ``qpos0``).

    Attributes:
        thigh: hip (the first leg joint's anchor) to knee anchor [m].
        shank: knee anchor to ankle anchor (the first ankle joint's) [m].
        ankle_height: ankle anchor above the sole plane [m].
        length: hip anchor above the sole plane, leg straight [m]: the longest the leg
            can be.
    """

    thigh: float
    shank: float
    ankle_height: float
    length: float


@dataclass(frozen=True, eq=False)
class Robot:
    """A described biped: its compiled model and the quantities derived from it.

    Attributes:
        description: the validated description.
        source: the description file.
        model_file: the MJCF file the model was built from (left as published).
        model: the compiled model: torque motors on every actuated joint (see
            :mod:`~chekhov_run.plants.biped.loading`), a floor, the sole sites, the
            description's time step.
        actuated_joints: the joints the motors drive, in actuator order.
        torque_limit: per actuated joint, the motor's limit ``|τ| ≤ τ_max`` [N·m].
        mass: total mass of the robot [kg] (the base's subtree).
        sole: per foot, the sole polygon in the foot body's frame [m], shape (k, 3),
            counter-clockwise seen from above: the convex hull of the lowest points of the
            foot's collision geoms at the stance keyframe (within :data:`SOLE_TOLERANCE`).
        legs: per leg, its lengths.
        cm_height: z_c, the CM above the soles at the stance keyframe [m].
        omega: ω = √(g / z_c), the linear inverted pendulum's frequency [1/s].
        hip_width: lateral distance between the two hips' anchors at stance [m].
        step_width: lateral distance between the two sole centres at stance [m].
        max_step_length: the farthest one sole can land ahead of the other with both legs
            straight and the hips at their stance height h above the soles:
            ``2 √(ℓ² − h²)``, ℓ the shorter leg's ``length`` [m]. A kinematic bound: a
            gait plans well inside it (the knees stay bent to keep the CM height).
        hip_height: h, the lower hip anchor above the soles at stance [m].
        hip_roll_torque: the larger of the two legs' ``|τ| / τ_max`` of the hip roll joint
            (the hip joint whose axis is nearest the world's x) holding the robot on that
            leg alone, statically, in the stance pose: the weight of everything above the
            joint about its axis, ``|(M g) · ((c − a) × (0, 0, −1))·n| / τ_max``.
        trunk_lean: θ, the base's roll over the stance leg that brings that ratio to
            :data:`HIP_ROLL_LOAD` [rad] (0 when it is already below): everything above
            the joint turned rigidly about its axis, ``M g (l_y cos θ − l_z sin θ) =
            HIP_ROLL_LOAD τ_max``, ``(l_y, l_z)`` the lever of its CM (lateral, up).
        sole_reach: per foot, how far behind and ahead of its sole's centre, along the
            foot's x, the centre of pressure p can be with the robot's weight W = m g on
            that sole alone and every joint of its leg within :data:`REACH_TORQUE_SHARE`
            of its limit, statically, at stance: ``|n_j · ((p − a_j) × (0, 0, W))| ≤
            share · τ_max,j`` for each leg joint j (axis n_j, anchor a_j) [m], (behind,
            ahead), each ≥ 0 and not clipped to the sole. The Booster T1's ankle pitch
            (20 N·m, 1 cm behind the sole's centre) lets its CoP reach 5.1 cm ahead of
            the centre, where the sole reaches 11 cm.
    """

    description: RobotDescription
    source: Path
    model_file: Path
    model: mujoco.MjModel
    actuated_joints: tuple[str, ...]
    torque_limit: dict[str, float]
    mass: float
    sole: dict[str, np.ndarray]
    legs: dict[str, LegGeometry]
    cm_height: float
    omega: float
    hip_width: float
    step_width: float
    max_step_length: float
    hip_height: float
    hip_roll_torque: float
    trunk_lean: float
    sole_reach: dict[str, tuple[float, float]]

    @property
    def leg_length(self) -> float:
        """ℓ, the shorter leg's ``length`` (hip anchor above the sole, straight) [m]."""
        return min(leg.length for leg in self.legs.values())

    def walking_cm_height(self, step_length: float) -> float:
        """Return the CM height a walk of ``step_length`` steps keeps [m].

        The hips go as high as their stance height h₀ and as low as makes the step at most
        :data:`REACH_FRACTION` of the straight-leg bound there:
        ``h = min(h₀, √(ℓ² − (s / 2f)²))``, s the step, f the fraction; the CM goes down
        with them, ``z = z_c − (h₀ − h)`` (the legs' share of the mass is ignored).

        Raises:
            ValueError: a step the legs cannot reach at any height (``s / 2f ≥ ℓ``).
        """
        half = step_length / (2.0 * REACH_FRACTION)  # [m] half the bound the step needs
        if not 0.0 < half < self.leg_length:
            raise ValueError(
                f"a {step_length} m step needs legs longer than {half:.3f} m "
                f"(this robot's: {self.leg_length:.3f} m)"
            )
        hips = min(self.hip_height, math.sqrt(self.leg_length**2 - half**2))
        return self.cm_height - (self.hip_height - hips)

    @property
    def name(self) -> str:
        """The robot's name, as its description gives it."""
        return self.description.name

    def sole_size(self, foot: str) -> tuple[float, float]:
        """Return the sole's (length along the foot's x, width along its y) [m]."""
        extent = np.ptp(self.sole[foot][:, :2], axis=0)
        return float(extent[0]), float(extent[1])

    def sole_centre(self, foot: str) -> np.ndarray:
        """Return the centre of the sole's bounding box in the foot frame [m], shape (3,)."""
        vertices = self.sole[foot]
        return np.array([*(vertices[:, :2].min(0) + vertices[:, :2].max(0)) / 2, vertices[0, 2]])


def lowest_points(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> np.ndarray:
    """Return points of a geom's surface among which its lowest ones are [m], shape (n, 3).

    World frame, from data with current kinematics. A sphere, capsule or ellipsoid gives
    its support points in −z; a box its corners; a cylinder its two rims; a mesh its
    vertices.

    Raises:
        ValueError: for a plane, height field or SDF geom (no lowest face).
    """
    kind = mujoco.mjtGeom(int(model.geom_type[geom]))
    size = model.geom_size[geom]
    centre = data.geom_xpos[geom]
    rot = data.geom_xmat[geom].reshape(3, 3)  # columns: the geom's axes in the world
    down = np.array([0.0, 0.0, -1.0])
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return (centre + size[0] * down)[None, :]
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        ends = centre + np.outer([-size[1], size[1]], rot[:, 2])
        return ends + size[0] * down
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        local = rot.T @ down  # support point of an ellipsoid: R S² Rᵀ d / |S Rᵀ d|
        return (centre + rot @ (size**2 * local) / np.linalg.norm(size * local))[None, :]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return centre + (signs * size) @ rot.T
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        angle = np.linspace(0.0, 2.0 * math.pi, _RIM_POINTS, endpoint=False)
        rim = np.stack([size[0] * np.cos(angle), size[0] * np.sin(angle)], axis=1)  # (n, 2)
        points = [np.column_stack([rim, np.full(len(rim), z)]) for z in (-size[1], size[1])]
        return centre + np.vstack(points) @ rot.T
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        return centre + model.mesh_vert[start : start + count].astype(float) @ rot.T
    raise ValueError(f"a {kind.name.removeprefix('mjGEOM_').lower()} geom has no lowest face")


def sole_polygon(
    model: mujoco.MjModel, data: mujoco.MjData, foot_body: int, tolerance: float = SOLE_TOLERANCE
) -> np.ndarray:
    """Return the sole of a foot in its body frame [m], shape (k, 3), counter-clockwise.

    The lowest points (world z within ``tolerance`` of the least) of the foot's
    collision geoms, in the foot frame ``p_f = Rᵀ (p − x)``; their convex hull in the
    frame's x–y plane, at their mean height.

    Args:
        model: the compiled model.
        data: its data at the stance pose, kinematics current.
        foot_body: the foot's body id.
        tolerance: [m].

    Returns:
        The polygon; fewer than 3 vertices when the lowest points span no area.

    Raises:
        ValueError: the foot has no collision geom, or one without a lowest face.
    """
    geoms = collision_geoms(model, foot_body)
    if not geoms:
        raise ValueError("the foot has no collision geom (contype or conaffinity set)")
    points = np.vstack([lowest_points(model, data, g) for g in geoms])  # (n, 3)
    low = _distinct(points[points[:, 2] <= points[:, 2].min() + tolerance])
    rot = data.xmat[foot_body].reshape(3, 3)
    local = (low - data.xpos[foot_body]) @ rot  # (n, 3): Rᵀ (p − x) per row
    hull = convex_hull(local[:, :2])
    return np.column_stack([hull, np.full(len(hull), local[:, 2].mean())])


def _distinct(points: np.ndarray, within: float = SAME_POINT) -> np.ndarray:
    """Return ``points`` without those within ``within`` [m] of an earlier one, shape (k, 3).

    Geoms that meet at a corner (a frame of capsules around a sole, each end on its
    neighbour's) give the corner once per geom, a rounding apart: kept twice, the hull
    would carry two contact points a femtometre apart.
    """
    kept: list[np.ndarray] = []
    for p in points:
        if all(float(np.linalg.norm(p - q)) > within for q in kept):
            kept.append(p)
    return np.array(kept).reshape(-1, 3)


def _to_world(data: mujoco.MjData, body: int, local: np.ndarray) -> np.ndarray:
    return data.xpos[body] + local @ data.xmat[body].reshape(3, 3).T


def measure_robot(
    model: mujoco.MjModel,
    description: RobotDescription,
    source: Path,
    model_file: Path,
    torque_limit: dict[str, float],
    sole: dict[str, np.ndarray],
) -> Robot:
    """Measure a described model: mass, legs, CM height, ω, hip and step widths, step bound.

    Args:
        model: the compiled model, with the description's stance keyframe.
        description: names of the base, the feet and the leg joints.
        source: the description file.
        model_file: the MJCF file.
        torque_limit: per actuated joint, in actuator order, its limit [N·m].
        sole: per foot, its sole polygon in the foot frame (:func:`sole_polygon`).

    Returns:
        The robot.
    """
    d = description
    base = model.body(d.base).id
    foot = {f: model.body(getattr(d.feet, f)).id for f in FEET}
    joints = {f: [model.joint(j).id for j in getattr(d.legs, f)] for f in FEET}
    data = mujoco.MjData(model)

    # Straight legs: the reference pose.
    mujoco.mj_forward(model, data)
    legs = {}
    for f in FEET:
        hip, knee, ankle = (data.xanchor[joints[f][i]].copy() for i in (0, KNEE, ANKLE))
        sole_z = float(_to_world(data, foot[f], sole[f])[:, 2].mean())
        legs[f] = LegGeometry(
            thigh=float(np.linalg.norm(knee - hip)),
            shank=float(np.linalg.norm(ankle - knee)),
            ankle_height=float(ankle[2] - sole_z),
            length=float(hip[2] - sole_z),
        )

    # Standing.
    mujoco.mj_resetDataKeyframe(model, data, model.key(d.stance).id)
    mujoco.mj_forward(model, data)
    soles = {f: _to_world(data, foot[f], sole[f]) for f in FEET}
    ground = float(np.mean([soles[f][:, 2].mean() for f in FEET]))
    cm_height = float(data.subtree_com[base][2]) - ground
    gravity = float(np.linalg.norm(model.opt.gravity))
    hips = {f: data.xanchor[joints[f][0]].copy() for f in FEET}
    hip_height = min(float(hips[f][2]) for f in FEET) - ground
    reach = min(legs[f].length for f in FEET)
    centres = {f: soles[f].mean(axis=0) for f in FEET}
    gravity_force = float(np.linalg.norm(model.opt.gravity))
    holds = [_hip_roll_hold(model, data, joints[f][:3], torque_limit, gravity_force) for f in FEET]
    ratio, lean = max(holds)
    weight = float(model.body_subtreemass[base]) * gravity_force
    sole_reach = {
        f: _sole_reach(data, foot[f], sole[f], joints[f], model, torque_limit, weight) for f in FEET
    }
    return Robot(
        description=d,
        source=source,
        model_file=model_file,
        model=model,
        actuated_joints=tuple(torque_limit),
        torque_limit=dict(torque_limit),
        mass=float(model.body_subtreemass[base]),
        sole={f: sole[f].copy() for f in FEET},
        legs=legs,
        cm_height=cm_height,
        omega=math.sqrt(gravity / cm_height),
        hip_width=float(abs(hips["left"][1] - hips["right"][1])),
        step_width=float(abs(centres["left"][1] - centres["right"][1])),
        max_step_length=2.0 * math.sqrt(max(reach**2 - hip_height**2, 0.0)),
        hip_height=hip_height,
        hip_roll_torque=ratio,
        trunk_lean=lean,
        sole_reach=sole_reach,
    )


def _sole_reach(
    data: mujoco.MjData,
    foot_body: int,
    sole: np.ndarray,
    leg_joints: list[int],
    model: mujoco.MjModel,
    torque_limit: dict[str, float],
    weight: float,
) -> tuple[float, float]:
    """Return one sole's (behind, ahead) CoP reach [m]: see :attr:`Robot.sole_reach`.

    Along ``p(s) = p₀ + s x̂`` (p₀ the sole's centre, x̂ the foot's x axis, at stance in
    ``data``) each joint's torque ``τ_j(s) = n_j · ((p(s) − a_j) × F)`` is linear in s, so
    each bound is an interval of s; the reach is their intersection.
    """
    rot = data.xmat[foot_body].reshape(3, 3)
    lo, hi = sole[:, :2].min(axis=0), sole[:, :2].max(axis=0)
    centre = _to_world(data, foot_body, np.array([*(lo + hi) / 2, sole[0, 2]]))
    force = np.array([0.0, 0.0, weight])
    behind = ahead = math.inf
    for j in leg_joints:
        axis, anchor = data.xaxis[j], data.xanchor[j]
        at_centre = float(np.dot(axis, np.cross(centre - anchor, force)))
        slope = float(np.dot(axis, np.cross(rot[:, 0], force)))  # [N·m/m]
        limit = REACH_TORQUE_SHARE * torque_limit[model.joint(j).name]
        if abs(slope) < 1e-9:  # the joint's torque does not depend on s
            continue
        first, second = sorted(((-limit - at_centre) / slope, (limit - at_centre) / slope))
        behind, ahead = min(behind, -first), min(ahead, second)
    return max(behind, 0.0), max(ahead, 0.0)


def _hip_roll_hold(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    hip_joints: list[int],
    torque_limit: dict[str, float],
    gravity: float,
) -> tuple[float, float]:
    """Return one leg's static hip-roll torque ratio on that leg alone and the lean it needs.

    See :attr:`Robot.hip_roll_torque` and :attr:`Robot.trunk_lean`; ``data`` at stance.
    """
    roll = max(hip_joints, key=lambda j: abs(float(data.xaxis[j][0])))
    below = model.jnt_bodyid[roll]
    inside = np.zeros(model.nbody, dtype=bool)  # the bodies the joint moves
    for b in range(1, model.nbody):
        k = b
        while k not in (0, below):
            k = model.body_parentid[k]
        inside[b] = k == below
    above = ~inside
    above[0] = False
    mass = float(model.body_mass[above].sum())
    centre = (model.body_mass[above, None] * data.xipos[above]).sum(axis=0) / mass
    lever = centre - data.xanchor[roll]
    axis = data.xaxis[roll]
    torque = abs(float(np.dot(np.cross(lever, [0.0, 0.0, -mass * gravity]), axis)))
    limit = torque_limit[model.joint(roll).name]
    ratio = torque / limit
    if ratio <= HIP_ROLL_LOAD:
        return ratio, 0.0
    # M g (l_y cos θ − l_z sin θ) = T: R cos(θ + α) = T / (M g), R = |l|, α = atan2(l_z, l_y).
    ly, lz = abs(float(lever[1])), float(lever[2])
    target = HIP_ROLL_LOAD * limit / (mass * gravity)
    radius = math.hypot(ly, lz)
    return ratio, max(0.0, math.acos(min(1.0, target / radius)) - math.atan2(lz, ly))
