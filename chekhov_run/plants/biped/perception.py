"""What the biped measures of its simulation, and when: its sensor, delayed and noisy.

Without a model error the robot measures the simulation itself. With one
(:class:`~chekhov_run.plants.biped.model_errors.ModelError`), it measures through
:class:`~chekhov_run.plants.biped.model_errors.Sensing`: the nominal model at the joint
state of ``t − delay``, the CM with noise. The measurement is cached per simulated time:
MuJoCo's kinematics after ``mj_step2`` are those of the step's start, so a measurement
asked for between control ticks brings them up to date first.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from chekhov_run.plants.biped.model import BipedIndex, Measurement, Sensor
from chekhov_run.plants.biped.model_errors import Sensing


class Perception:
    """The biped's sensor on the simulation, with the model error's delay and noise.

    Args:
        model: the simulated model (perturbed by the model error).
        data: its data.
        index: the nominal model's parts.
        sensing: the model error's delayed, noisy sensing; None for none.

    Attributes:
        sensor: the robot's sensor, on the model it believes in (the nominal one).
        sensing: the model error's sensing, or None.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        index: BipedIndex,
        sensing: Sensing | None,
    ) -> None:
        self.model, self.data, self.sensing = model, data, sensing
        self.sensor = Sensor(self.nominal_model, index)
        self._true_sensor = Sensor(model, index)
        self._meas: Measurement | None = None
        self._meas_time = math.nan  # [s] simulated time of the cached measurement
        #: [m] added to every measured CM (the CM offset estimate, ``CmOffsetEstimator``);
        #: None: nothing is added.
        self.cm_bias: np.ndarray | None = None

    @property
    def nominal_model(self) -> mujoco.MjModel:
        """The model the robot believes in: the simulated one, or the error's nominal copy."""
        return self.model if self.sensing is None else self.sensing.model

    @property
    def view(self) -> mujoco.MjData:
        """The data the controller sees: the nominal model at the measured state."""
        return self.data if self.sensing is None else self.sensing.data

    def reset(self) -> None:
        """Forget the history and the cached measurement (after the simulation's reset)."""
        if self.sensing is not None:
            self.sensing.reset()
            self.sensing.record(self.data)
        self._meas, self._meas_time = None, math.nan

    def record(self) -> None:
        """Keep this physics step's true state for the delay (after ``mj_step1``)."""
        if self.sensing is not None:
            self.sensing.record(self.data)

    def sense(
        self, contacts: tuple[dict[str, int], int] | None = None, noise: bool = True
    ) -> Measurement:
        """Measure as the robot does: nominal model, delayed state, noisy CM (if ``noise``).

        Args:
            contacts: the step's contact counts (:meth:`Sensor.contacts`), None to count.
            noise: whether to add the CM noise (it draws from the error's generator).
        """
        meas = self._measure(contacts, noise)
        if self.cm_bias is None:
            return meas
        return dataclasses.replace(meas, com=meas.com + self.cm_bias)

    def _measure(self, contacts: tuple[dict[str, int], int] | None, noise: bool) -> Measurement:
        sensing = self.sensing
        if sensing is None:
            return self.sensor.measure(self.data, contacts)
        if contacts is None:
            contacts = self.sensor.contacts(self.data)
        meas = self.sensor.measure(sensing.estimate(self.data), contacts)
        if not noise:
            return meas
        com, com_vel = sensing.noisy(meas.com, meas.com_vel)
        return dataclasses.replace(meas, com=com, com_vel=com_vel)

    def keep(self, meas: Measurement) -> None:
        """Cache ``meas`` as the measurement of the current simulated time."""
        self._meas, self._meas_time = meas, self.data.time

    def current(self) -> Measurement:
        """The measurement of the current time, recomputing the kinematics when needed."""
        if self._meas is None or self._meas_time != self.data.time:
            m, d = self.model, self.data
            # After mj_step2 the kinematics are those of the step's start: refresh them.
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_comVel(m, d)
            self.keep(self.sense())
        assert self._meas is not None
        return self._meas

    def true(self) -> Measurement:
        """The simulation's own state, free of the model error (perturbed masses, no delay)."""
        self.current()  # brings the true kinematics up to date
        return self._true_sensor.measure(self.data)
