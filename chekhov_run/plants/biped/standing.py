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
