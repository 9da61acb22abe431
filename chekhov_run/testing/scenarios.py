"""Reference scenarios on the biped: sway over one foot, and one full step.

They drive the plant through its channel interface only, as a dispatcher would, with
hand-chosen setpoints; tests, the benchmark and the documentation share them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.base import ObservedEvent, Support
from chekhov_run.plants.biped.plant import BipedPlant
from chekhov_run.testing.harness import ChannelDrive, TrackingReport, measure_tracking

#: PD gains of the CM in these scenarios: critically damped-ish, ω ≈ 3.5 [rad/s].
CM_GAINS = (12.0, 7.0)
#: Gentler gains for the landing descent of the swing foot (ω = 10 [rad/s]).
LANDING_GAINS = (100.0, 20.0)


def sway(plant: BipedPlant, foot: str = "left", duration: float = 2.0) -> dict[str, TrackingReport]:
    """Shift the CM sideways over one foot's sole centre in double support.

    Args:
        plant: a biped in double support.
        foot: the foot to sway over.
        duration: [s].

    Returns:
        Tracking reports for ``cm_x`` (held) and ``cm_y`` (moved).
    """
    kp, kd = CM_GAINS
    target = plant.state(f"{foot}_foot_y").y
    drives = {
        "cm_y": ChannelDrive(kp, kd, target),
        "cm_x": ChannelDrive(kp, kd, plant.state("cm_x").y),
    }
    return measure_tracking(plant, drives, duration)


@dataclass(frozen=True)
class StepResult:
    """What happened during one step.

    Attributes:
        events: every event observed, in time order.
        liftoff_time: observed lift-off of the swing foot [s].
        touchdown_time: observed touchdown of the swing foot [s].
        step_length: forward displacement of the swing sole [m].
        cm_error: final horizontal distance of the CM from the landed sole centre [m].
        max_torque_ratio: largest ``|τ| / τ_max`` the controller asked for.
        fallen: whether the robot fell or touched the floor with anything but its soles.
        sway: tracking reports of the initial sway.
    """

    events: list[ObservedEvent]
    liftoff_time: float
    touchdown_time: float
    step_length: float
    cm_error: float
    max_torque_ratio: float
    fallen: bool
    sway: dict[str, TrackingReport]


def step(
    plant: BipedPlant,
    swing: str = "right",
    length: float = 0.2,
    height: float = 0.05,
    settle: float = 2.0,
    landing_gains: tuple[float, float] = LANDING_GAINS,
) -> StepResult:
    """One full step: sway onto the stance foot, lift, move forward, land, shift the CM.

    Args:
        plant: a biped in double support.
        swing: the foot that steps.
        length: forward step [m].
        height: sole clearance [m].
        settle: time given to the final CM shift [s].
        landing_gains: (kp [1/s²], kd [1/s]) of the swing foot's descent.

    Returns:
        The step's result.

    Raises:
        PlantError: when the swing foot does not touch down within 1.5 [s].
    """
    stance: Support = "left" if swing == "right" else "right"
    events: list[ObservedEvent] = []
    report = sway(plant, stance, 1.5)
    events += plant.advance(0.0)
    x0 = plant.state(f"{swing}_foot_x").y
    plant.set_support(stance)
    plant.set_setpoints(f"{swing}_foot_z", height)
    events += plant.advance(0.35)
    plant.set_setpoints(f"{swing}_foot_x", x0 + length)
    events += plant.advance(0.45)
    plant.set_gains(f"{swing}_foot_z", *landing_gains)
    plant.set_setpoints(f"{swing}_foot_z", -0.005)
    plant.set_support("double")
    for _ in range(150):
        events += plant.advance(0.01)
        if plant.support == "double":
            break
    else:
        raise PlantError(f"the {swing} foot did not touch down within 1.5 [s] of the command")
    target = np.array([plant.state(f"{swing}_foot_x").y, plant.state(f"{swing}_foot_y").y])
    kp, kd = CM_GAINS
    for i, ch in enumerate(("cm_x", "cm_y")):
        plant.set_gains(ch, kp, kd)
        plant.set_setpoints(ch, float(target[i]))
    events += plant.advance(settle)
    cm = np.array([plant.state("cm_x").y, plant.state("cm_y").y])
    lift = [e.time for e in events if e.kind == "liftoff" and e.subject == swing]
    down = [e.time for e in events if e.kind == "touchdown" and e.subject == swing]
    return StepResult(
        events=events,
        liftoff_time=lift[0] if lift else float("nan"),
        touchdown_time=down[-1] if down else float("nan"),
        step_length=float(target[0] - x0),
        cm_error=float(np.linalg.norm(cm - target)),
        max_torque_ratio=plant.max_abs_torque_ratio,
        fallen=plant.fallen,
        sway=report,
    )
