"""The higher authority after an abort: keep the robot upright once the dispatcher stopped.

``step`` (the default) is ``stand`` with up to six capture steps first, when the capture
point cannot be held over the support
(:class:`~chekhov_run.plants.biped.capture_step.CaptureStepper`: where the swing foot
lands by the capture point, when by the swing's reach). ``stand`` commands double
support, sets the swing foot down where it is (its x/y held, its height aimed at the
floor) and brings the CM to rest over the support with the capture-point law
``p = clip(ξ + k (ξ − s), support)``, ``ξ = c + ċ/ω``, written as the channels' PD (see
:func:`capture_point_gains`): the plant's own ZMP projection onto the support polygon
*is* the clip. ``none`` holds whatever setpoints the dispatcher left. All go on for a
fixed time (3 s) or until the robot falls; ``docs/biped.md`` says why this law, what it
can catch and what a capture step adds.

Only the :class:`~chekhov_run.plants.base.Plant` channels are used, plus, on a plant with
feet (:class:`~chekhov_run.plants.base.Legged`, the biped), its support mode, LIPM gain and
fall time. A plant without feet (the ideal one) has nothing to fall: ``stand`` then holds
its setpoints.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from chekhov_run.dispatch.records import RecoveryReport
from chekhov_run.exceptions import DispatchError
from chekhov_run.plants.base import Gains, Legged, ObservedEvent, Plant
from chekhov_run.plants.biped.capture_step import GRAVITY, CaptureStepper, StepLimits, Stepping
from chekhov_run.plants.biped.support import LANDING_DEPTH

__all__ = [
    "ON_ABORT",
    "STEP_ZMP_MARGIN",
    "RECOVERY_DURATION",
    "Legged",
    "OnAbort",
    "capture_point_gains",
    "fall_time",
    "recover",
    "step_foot_gains",
    "step_limits",
]

#: What takes over after an abort: the recovery (stepping or not), or nothing (the
#: setpoints are held).
OnAbort = Literal["step", "stand", "none"]
ON_ABORT: tuple[OnAbort, ...] = ("step", "stand", "none")

RECOVERY_DURATION = 3.0  # [s] the run goes on after an abort
CAPTURE_GAIN = 1.0  # k of p = ξ + k (ξ − s): ξ converges to s at the rate k·ω [1/s]
#: A capture step's swing sole follows a critically damped PD of ``ω_n`` = this × ω (the
#: LIPM's): ``kp = ω_n²``, ``kd = 2 ω_n``. On the home biped (ω 3.65 1/s) ω_n = 30 1/s,
#: stiffer than its walk's 20 1/s, so that it follows a 0.15–0.3 s swing (with the walk's
#: 400/40 it lagged ~0.1 s behind its path); a robot of another size scales with its ω.
STEP_FOOT_BANDWIDTH = 8.2
#: [m] the ZMP polygon's margin under ``step`` (the plan's: 1.5 cm in double support,
#: 1 cm in single): a capture point a few mm inside a sole's edge, which the plan's margin
#: left to fall over 1–2 s (lateral aborts at 10 N·s), is held.
STEP_ZMP_MARGIN = 0.005
#: [N] the least normal force per sole corner while standing (the walk's is 5 N). With
#: 5 N on every corner of the trailing foot, the CoP stays ~1.4 cm inside the outer edge of
#: the other one. A capture point a few mm beyond that, after a lateral abort, then fell: 3
#: of the 21 aborts of the ten-step campaigns, all of which stand at 1 N.
STAND_CORNER_FORCE = 1.0
FEET = ("left", "right")


def fall_time(plant: Plant) -> float | None:
    """Return when ``plant`` first fell [s], None if it has not.

    A plant that does not record the time (not :class:`Legged`) is stamped now.
    """
    if isinstance(plant, Legged):
        return plant.fall_time
    return plant.time if plant.fallen else None


def capture_point_gains(omega: float, k: float = CAPTURE_GAIN) -> Gains:
    """Return the PD gains of the capture-point law towards a still target ``s``.

    With the ZMP ``p = ξ + k (ξ − s)``, ``ξ = c + ċ/ω`` and the LIPM ``c̈ = ω² (c − p)``:
    ``c̈ = k ω² (s − c) − (1 + k) ω ċ``, a PD of ``kp = k ω²``, ``kd = (1 + k) ω`` with
    ``y_set = s``, ``yd_set = 0``. Then ``ξ' = −k ω (ξ − s)``: the capture point moves to
    ``s`` at the rate ``k ω``; while ``p`` is clipped to the support, the CM is braked as
    hard as the feet allow.

    Args:
        omega: ``√(g / z_c)`` [1/s].
        k: the capture point's convergence gain (dimensionless).

    Returns:
        ``Gains(kp [1/s²], kd [1/s])``.
    """
    return Gains(k * omega**2, (1.0 + k) * omega)


def step_foot_gains(omega: float) -> Gains:
    """The swing sole's PD gains for a capture step: ω_n = STEP_FOOT_BANDWIDTH ω, ζ = 1."""
    natural = STEP_FOOT_BANDWIDTH * omega
    return Gains(natural**2, 2.0 * natural)


def step_limits(plant: Stepping, omega: float) -> StepLimits:
    """The capture steps' bounds for ``plant``'s robot, from its size (:class:`StepScale`).

    Its CM height ``z_c = g / ω²`` (the plant's LIPM gain) and its narrower sole's width
    (the measured corners' lateral extent; the feet's yaw taken as zero).
    """
    width = min(float(np.ptp(plant.sole_corners(foot)[:, 1])) for foot in FEET)
    return StepLimits.of_robot(GRAVITY / omega**2, width)


def recover(
    plant: Plant,
    duration: float = RECOVERY_DURATION,
    policy: OnAbort = "step",
    *,
    step: float = 0.001,
    landing_depth: float = LANDING_DEPTH,
    limits: StepLimits | None = None,
) -> RecoveryReport:
    """Run ``plant`` for ``duration`` [s] after an abort under ``policy``; stop at a fall.

    ``stand`` on a :class:`Legged` plant: command double support; the swing foot's x/y
    setpoints are where it is, its height ``landing_depth`` below the stance sole (so the
    descent presses it onto the floor and the touchdown is confirmed); the least corner
    force drops to ``STAND_CORNER_FORCE``, so the CoP reaches the support's edges; the CM channels
    follow :func:`capture_point_gains` towards the stance sole's centre, and towards the
    midpoint of both soles once double support is in force. ``step``: the same, and
    meanwhile a :class:`~chekhov_run.plants.biped.capture_step.CaptureStepper` watches
    the capture point: when it cannot be held over the support, up to six capture steps
    (the swing foot is not set down where it is then); on a legged plant that does not
    give its soles' corners (not :class:`Stepping`) it is ``stand``. ``none``, or a plant
    without feet: the setpoints in force are held.

    Args:
        plant: the plant, as the dispatcher left it.
        duration: how long to run [s].
        policy: ``step``, ``stand`` or ``none``.
        step: how often the recovery updates its setpoints [s] (the control period).
        landing_depth: how far below the stance sole the swing sole aims [m].
        limits: the capture steps' bounds (``step``; default :func:`step_limits`).

    Returns:
        What happened.

    Raises:
        DispatchError: an unknown policy or a duration or step that is not positive.
    """
    if policy not in ON_ABORT:
        raise DispatchError(f"unknown --on-abort {policy!r}; available: {', '.join(ON_ABORT)}")
    if not (duration >= 0.0 and step > 0.0):
        raise DispatchError(
            f"a recovery needs duration >= 0 and step > 0 [s]; got {duration}, {step}"
        )
    start = plant.time
    observed: list[ObservedEvent] = []
    stand = policy in ("step", "stand") and isinstance(plant, Legged)
    stepper = None
    if stand and not plant.fallen:
        assert isinstance(plant, Legged)
        omega = math.sqrt(-plant.lipm_kp())
        if policy == "step" and isinstance(plant, Stepping):
            limits = limits or step_limits(plant, omega)
            stepper = CaptureStepper(plant, omega, limits, step_foot_gains(omega), landing_depth)
            plant.set_zmp_margins(STEP_ZMP_MARGIN, STEP_ZMP_MARGIN)
        if stepper is None or not stepper.begin():
            _land_swing_foot(plant, landing_depth)
        plant.set_least_corner_force(STAND_CORNER_FORCE)
        gains = capture_point_gains(omega)
        for ch in ("cm_x", "cm_y"):
            plant.set_gains(ch, gains.kp, gains.kd)
    n = round(duration / step)
    for _ in range(n):
        if plant.fallen:
            break
        if stand:
            assert isinstance(plant, Legged)
            if stepper is not None:
                stepper.tick()
            _aim_cm(plant)
        observed.extend(plant.advance(step))
    when = fall_time(plant)
    cm = [plant.state(ch) for ch in ("cm_x", "cm_y") if ch in plant.channels]
    speed = math.hypot(*(s.yd for s in cm)) if len(cm) == 2 else math.nan
    return RecoveryReport(
        policy=policy,
        start=start,
        duration=plant.time - start,
        fell=when is not None,
        fall_time=when,
        support=plant.support if isinstance(plant, Legged) else "",
        cm_speed=speed,
        observed=tuple(observed),
        steps=() if stepper is None else stepper.report(),
    )


def _land_swing_foot(plant: Legged, landing_depth: float) -> None:
    """Command double support; aim each swing sole at the floor below where it is."""
    support = plant.support
    plant.set_support("double")
    if support == "double":
        return
    swing = "right" if support == "left" else "left"
    floor = plant.state(f"{support}_foot_z").y - landing_depth
    for axis in "xyz":
        ch = f"{swing}_foot_{axis}"
        y = floor if axis == "z" else plant.state(ch).y
        if isinstance(plant, Stepping):  # the plant's own swing-foot gains
            gains = plant.config.foot_gains
            plant.set_gains(ch, gains.kp, gains.kd)
        plant.set_setpoints(ch, y, 0.0)


def _aim_cm(plant: Legged) -> None:
    """Set the CM targets to the centre of the feet in stance (both, or the stance sole)."""
    support = plant.support
    stance = FEET if support == "double" else (support,)
    for axis in "xy":
        centre = sum(plant.state(f"{foot}_foot_{axis}").y for foot in stance) / len(stance)
        plant.set_setpoints(f"cm_{axis}", centre, 0.0)
