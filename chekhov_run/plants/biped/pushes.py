"""External pushes on the biped's bodies: scheduled, then applied at every physics step.

A :class:`~chekhov_run.plants.base.Push` acts from ``start`` for ``duration`` [s]: at each
physics step in between, its force ``F`` [N] goes into MuJoCo's ``xfrc_applied`` of its
body with the torque ``(p − x_com) × F`` [N·m] about the body's CM, ``p`` the application
point, attached to the body where it was at scheduling time (it moves with the body).
"""

from __future__ import annotations

import mujoco
import numpy as np

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.base import Push


class PushSchedule:
    """The pushes scheduled on a simulation, and the forces they apply.

    Args:
        model: the simulated model.
        data: its data (``xfrc_applied`` is written).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        self._pushes: list[tuple[Push, float, np.ndarray]] = []  # push, start [s], local point
        self._dirty = False  # whether xfrc_applied holds a push to clear

    def add(self, push: Push, now: float) -> None:
        """Schedule ``push`` (``start=None``: from ``now`` [s]).

        Raises:
            PlantError: for an unknown body or a non-positive duration.
        """
        try:
            body = self.model.body(push.body).id
        except KeyError as exc:
            raise PlantError(f"unknown body {push.body!r} to push") from exc
        if not push.duration > 0.0:
            raise PlantError(f"a push lasts > 0 [s]; got {push.duration} [s]")
        start = now if push.start is None else float(push.start)
        # Attach the point to the body so it moves with it.
        rot = self.data.xmat[body].reshape(3, 3)
        local = rot.T @ (push.point - self.data.xpos[body])
        self._pushes.append((push, start, local))

    def apply(self, now: float) -> None:
        """Write the forces of the pushes acting at ``now`` [s]; forget the finished ones."""
        d = self.data
        if self._dirty:
            d.xfrc_applied[:] = 0.0
            self._dirty = False
        if not self._pushes:
            return
        keep: list[tuple[Push, float, np.ndarray]] = []
        for push, start, local in self._pushes:
            if now >= start + push.duration:
                continue
            keep.append((push, start, local))
            if now < start:
                continue
            body = self.model.body(push.body).id
            point = d.xpos[body] + d.xmat[body].reshape(3, 3) @ local
            d.xfrc_applied[body, :3] += push.force
            self._dirty = True
            d.xfrc_applied[body, 3:] += np.cross(point - d.xipos[body], push.force)
        self._pushes = keep
