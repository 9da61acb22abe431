"""A described biped left standing on the biped plant, its base height recorded.

The plant (:class:`~chekhov_run.plants.biped.plant.BipedPlant` with ``robot=``) holds its
CM where it starts with its default CM gains (a stable PD, 16 s⁻², 8 s⁻¹) through the
project's whole-body QP, both soles in stance. No plan, no dispatcher.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chekhov_run.plants.biped.config import BipedConfig
from chekhov_run.plants.biped.plant import BipedPlant
from chekhov_run.plants.biped.robot import Robot


@dataclass(frozen=True)
class StandingRun:
    """What a standing run measured.

    Attributes:
        duration: simulated time [s].
        base_height: the base body's height after each physics step [m], shape (n,),
            the first entry at the stance keyframe.
        cm_drift: largest horizontal distance of the CM from where it started [m].
        fall_time: when the plant saw a fall [s] (base below half its stance height, or
            a contact with the floor but a foot's), None if it never did.
        fault: the plant's fault at the end (``""``: none).
        qp_failures: control ticks on which the QP failed (last torques held).
        max_torque_ratio: largest ``|τ_i| / τ_max,i`` the QP asked for.
        tick_cost: mean wall-clock cost of building and solving one QP [s].
    """

    duration: float
    base_height: np.ndarray
    cm_drift: float
    fall_time: float | None
    fault: str
    qp_failures: int
    max_torque_ratio: float
    tick_cost: float


def stand(robot: Robot, duration: float, config: BipedConfig | None = None) -> StandingRun:
    """Start a robot from its stance keyframe on the biped plant and let it stand.

    Args:
        robot: the loaded robot.
        duration: simulated time [s].
        config: the plant's settings (default: the home biped's defaults).

    Returns:
        What was measured.
    """
    plant = BipedPlant(config, robot=robot)
    base = plant.index.root_body
    start = plant.perception.sense(noise=False).com[:2].copy()
    heights = [float(plant.data.xpos[base][2])]
    drift = [0.0]

    def record(p: BipedPlant) -> None:
        heights.append(float(p.data.xpos[base][2]))
        com = p.data.subtree_com[base]
        drift[0] = max(drift[0], float(np.hypot(com[0] - start[0], com[1] - start[1])))

    plant.observers.append(record)
    plant.advance(duration)
    times = plant.times
    return StandingRun(
        duration=plant.time,
        base_height=np.array(heights),
        cm_drift=drift[0],
        fall_time=plant.fall_time,
        fault=plant.fault,
        qp_failures=plant.controller.fallbacks,
        max_torque_ratio=plant.max_abs_torque_ratio,
        tick_cost=(times.build + times.solve) / max(1, times.ticks),
    )


@dataclass(frozen=True)
class OneFootRun:
    """What a run on one foot measured (:func:`stand_on_one_foot`).

    Attributes:
        shift_error: the CM's lateral distance from the stance sole's centre when the
            other foot lifts [m].
        lift: the swing sole's largest height above where it stood [m].
        lift_end: its height at the end [m].
        stance_motion: the stance sole's largest displacement [m] while on one foot.
        fall_time: when the plant saw a fall [s], None if it did not.
        fault: the plant's fault at the end (``""``: none).
        qp_failures: control ticks on which the QP failed while on one foot.
        max_torque_ratio: largest ``|τ_i| / τ_max,i`` the QP asked for on one foot.
    """

    shift_error: float
    lift: float
    lift_end: float
    stance_motion: float
    fall_time: float | None
    fault: str
    qp_failures: int
    max_torque_ratio: float


def stand_on_one_foot(
    robot: Robot,
    lift: float,
    hold: float,
    config: BipedConfig | None = None,
    shift: float = 1.5,
    foot: str = "left",
) -> OneFootRun:
    """Shift the CM over one sole in double support, then lift the other foot and hold.

    The CM's lateral channel aims at the stance sole's centre with the default PD for
    ``shift`` [s]; then single support on ``foot``, the other sole's height channel set
    ``lift`` [m] above where it stood (the plant's default swing gains), for ``hold`` [s].

    Args:
        robot: the loaded robot.
        lift: [m].
        hold: [s].
        config: the plant's settings (default: :class:`BipedConfig` with the robot's
            ``trunk_lean``, as the registry builds it).
        shift: [s].
        foot: the stance foot, ``left`` or ``right``.

    Returns:
        What was measured.
    """
    plant = BipedPlant(config or BipedConfig(trunk_lean=robot.trunk_lean), robot=robot)
    swing = "right" if foot == "left" else "left"
    target = plant.state(f"{foot}_foot_y").y
    plant.set_setpoints("cm_y", target)
    plant.advance(shift)
    shift_error = abs(plant.state("cm_y").y - target)
    z0 = plant.state(f"{swing}_foot_z").y
    stance0 = plant.perception.sense(noise=False).sole_pos[foot].copy()
    failures = plant.controller.fallbacks
    plant.max_abs_torque_ratio = 0.0
    plant.set_support(foot)  # type: ignore[arg-type]
    plant.set_setpoints(f"{swing}_foot_z", z0 + lift)
    peak = [0.0, 0.0]

    def record(p: BipedPlant) -> None:
        peak[0] = max(peak[0], p.state(f"{swing}_foot_z").y - z0)
        moved = p.perception.sense(noise=False).sole_pos[foot] - stance0
        peak[1] = max(peak[1], float(np.linalg.norm(moved)))

    plant.observers.append(record)
    plant.advance(hold)
    return OneFootRun(
        shift_error=shift_error,
        lift=peak[0],
        lift_end=plant.state(f"{swing}_foot_z").y - z0,
        stance_motion=peak[1],
        fall_time=plant.fall_time,
        fault=plant.fault,
        qp_failures=plant.controller.fallbacks - failures,
        max_torque_ratio=plant.max_abs_torque_ratio,
    )
