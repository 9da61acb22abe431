"""A plant seen in plan terms: systems for channels, plan coordinates for plant ones.

Plan value = plant value − ``origin[system]`` (positions only), so a plan written relative
to a standing pose runs on a plant measured in the world frame.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from chekhov_run.dispatch.state import DispatchPlan
from chekhov_run.plants.base import Plant

__all__ = ["PlantView"]


class PlantView:
    """The plant as the executors use it: by plan system, in plan coordinates.

    Args:
        plant: the plant.
        plan: the plan's tables (each system's channel and origin).
    """

    def __init__(self, plant: Plant, plan: DispatchPlan) -> None:
        self.plant = plant
        self.channel = plan.channel
        self.origin = plan.origin

    def state(self, system: str) -> np.ndarray:
        """Return the measured state ``(y [m], y' [m/s])`` of ``system`` in plan coordinates."""
        s = self.plant.state(self.channel[system])
        return np.array([s.y - self.origin[system], s.yd])

    def set_gains(self, system: str, kp: float, kd: float) -> None:
        """Set the gains ``kp`` [1/s²], ``kd`` [1/s] of ``system``'s channel."""
        self.plant.set_gains(self.channel[system], kp, kd)

    def set_setpoints(self, system: str, y_set: float, yd_set: float) -> None:
        """Send plan-coordinate setpoints ``y_set`` [m], ``yd_set`` [m/s] to the plant."""
        self.plant.set_setpoints(self.channel[system], y_set + self.origin[system], yd_set)

    def set_activities(self, driven: Iterable[str], started: Iterable[str]) -> None:
        """Tell the plant which systems are driven after an event and which start there."""
        self.plant.set_activities(
            [self.channel[s] for s in driven], [self.channel[s] for s in started]
        )

    def may_finish(self, ending: Iterable[str], starting: Iterable[str]) -> bool:
        """Whether the plant lets activities on ``ending`` finish (and ``starting`` start)."""
        return self.plant.may_finish(
            [self.channel[s] for s in ending], [self.channel[s] for s in starting]
        )

    def jump(self, system: str, dy: float, dyd: float) -> None:
        """Jump ``system``'s state by ``dy`` [m], ``dyd`` [m/s] (a plant that can)."""
        self.plant.jump(self.channel[system], dy, dyd)
