"""Settings of the whole-body QP controller: task weights, internal gains, solver limits."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class WbcWeights:
    """Cost weights of the tasks (dimensionless; tasks are in [m/s²] or [rad/s²]).

    Attributes:
        cm_xy: CM horizontal acceleration (the SISO channels).
        cm_x_single: the CM's forward acceleration in single support (None, the
            default: ``cm_xy``). The sole's ZMP reaches 9 cm forward but 3 cm sideways,
            and the swing leg's forward acceleration needs a yaw moment from the one
            sole, made of friction, which the lateral pendulum then lacks. Lower, the QP
            gives the lateral pendulum the friction, at a cost to the forward CM
            tracking; why it is not the default, measured: docs/robustness.md, "What
            limits it today" ("The swing leg's yaw").
        cm_z: CM vertical acceleration (height regulation).
        pelvis: pelvis angular acceleration (keep upright).
        swing_pos: swing-sole linear acceleration (the swing channels).
        swing_rot: swing-sole angular acceleration (keep flat).
        angmom: centroidal angular-momentum rate [N·m] (damping).
        posture: actuated joint accelerations towards the standing pose.
        qdd_reg: regularization of q̈.
        force_reg: regularization of the corner forces [N⁻² scale].
    """

    cm_xy: float = 100.0
    cm_x_single: float | None = None
    cm_z: float = 100.0
    pelvis: float = 30.0
    swing_pos: float = 50.0
    swing_rot: float = 50.0
    angmom: float = 0.02
    posture: float = 0.005
    qdd_reg: float = 1e-4
    force_reg: float = 1e-6


@dataclass(frozen=True)
class WbcGains:
    """PD gains of the internal tasks (the SISO channels bring their own).

    Attributes:
        cm_z: (kp [1/s²], kd [1/s]) of the CM height.
        pelvis: (kp, kd) of the pelvis orientation.
        foot_rot: (kp, kd) of the swing-sole orientation.
        posture: (kp, kd) of the joints towards the standing pose.
        angmom: damping rate of the centroidal angular momentum [1/s].
        stance_vel: velocity feedback keeping stance soles still [1/s].
    """

    cm_z: tuple[float, float] = (100.0, 20.0)
    pelvis: tuple[float, float] = (200.0, 28.0)
    foot_rot: tuple[float, float] = (400.0, 40.0)
    posture: tuple[float, float] = (40.0, 12.0)
    angmom: float = 5.0
    stance_vel: float = 20.0


@dataclass(frozen=True)
class WbcConfig:
    """Controller configuration.

    Attributes:
        solver: qpsolvers backend name (``daqp``, ``quadprog``, ``clarabel``, ...).
        mu: friction coefficient of the corner pyramids ``|f_x| + |f_y| ≤ μ f_z`` (MuJoCo's
            own pyramidal cone); default 0.55, near the least the soles may really have
            (0.5 in the model errors' 0.5–1.2; the model's is 1.0). Why this cone and
            this value, measured: docs/biped.md, "Friction".
        fz_min: least normal force per stance corner [N]; keeps a stance foot loaded so
            that a CoP on the far edge does not unload (and lift) it.
        torque_margin: fraction of the model's torque limit the QP may use.
        joint_horizon: look-ahead T of the joint-limit rows [s].
        joint_zone: a joint gets a limit row when ``q + q̇ T`` comes this close to a
            limit [rad]; far from its limits it adds nothing to the QP.
        joint_margin: the row keeps ``q + q̇ T + q̈ T²/2`` this far inside the limit [rad].
        joint_acc_cap: the row never asks for more than this deceleration [rad/s²], so
            that a joint already past its margin cannot make the QP infeasible.
        weights: task weights.
        gains: internal task gains.
    """

    solver: str = "daqp"
    mu: float = 0.55
    fz_min: float = 5.0
    torque_margin: float = 0.95
    joint_horizon: float = 0.1
    joint_zone: float = 0.15
    joint_margin: float = 0.02
    joint_acc_cap: float = 50.0
    weights: WbcWeights = field(default_factory=WbcWeights)
    gains: WbcGains = field(default_factory=WbcGains)
