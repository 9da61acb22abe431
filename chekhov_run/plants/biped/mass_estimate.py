"""The robot weighs itself: its total mass from the soles' force sensors, while it walks.

A robot 8 % lighter than its model, driven with the model's torques, does not do what
the whole-body QP planned: the stance legs push with the model's weight, the CM rises and
drifts, and the walk's 1–3 mm goal margins are gone (measured before this estimate:
CHANGELOG.md, "History of measurements", 48aba3b). The floor carries the robot, so the
soles' normal forces weigh it:

    Σ f_z = m (g + z̈_c),

and as the CM height is held (``z̈_c`` averages out over a step), a first-order low pass
of ``Σ f_z / g`` converges to ``m``:

    m̂ ← m̂ + (T / τ) (Σ f_z / g − m̂),

started from the model's mass, updated only while a sole carries the robot and nothing
else touches the floor. The controller then scales its model by ``k = m̂ / m_model``
(:attr:`~chekhov_run.plants.biped.wbc.WholeBodyController.mass_scale`): a uniform scale of
every link's mass and inertia, which is what a payload or a heavier build does to first
order. The inertias' own error and the CM offset stay unestimated.
"""

from __future__ import annotations

import math

import numpy as np

from chekhov_run.plants.biped.wbc import GRAVITY


def _check_time_constant(what: str, time_constant: float, period: float) -> None:
    """Refuse a low-pass filter's τ [s] that is not finite, negative or shorter than T.

    Raises:
        ValueError: naming ``what``.
    """
    if not (math.isfinite(time_constant) and time_constant >= 0.0):
        raise ValueError(
            f"{what} time constant must be a finite duration >= 0 [s]; got {time_constant}"
        )
    if time_constant and time_constant < period:
        raise ValueError(
            f"{what} time constant {time_constant} s is shorter than its update period {period} s"
        )


class MassEstimator:
    """Low-pass estimate of the robot's total mass from the sole normal forces.

    Args:
        model_mass: the model's total mass [kg] (the starting estimate).
        time_constant: τ of the low pass [s]; 0 switches the estimator off (the scale
            stays 1).
        period: time between updates T [s].
        bounds: the scale ``k`` is kept in this range (a reading far outside it is a
            fault, not a mass).

    Attributes:
        mass: the current estimate m̂ [kg].
    """

    def __init__(
        self,
        model_mass: float,
        time_constant: float,
        period: float,
        bounds: tuple[float, float] = (0.8, 1.25),
    ) -> None:
        _check_time_constant("mass estimate", time_constant, period)
        self.model_mass = float(model_mass)
        self.time_constant = float(time_constant)
        self.period = float(period)
        self.bounds = bounds
        self.mass = self.model_mass

    @property
    def enabled(self) -> bool:
        """Whether the estimator runs (τ > 0)."""
        return self.time_constant > 0.0

    @property
    def scale(self) -> float:
        """``k = m̂ / m_model``, within :attr:`bounds`."""
        lo, hi = self.bounds
        return min(hi, max(lo, self.mass / self.model_mass))

    def reset(self) -> None:
        """Start again from the model's mass."""
        self.mass = self.model_mass

    def update(self, normal_force: float) -> float:
        """Fold in one reading of the soles' total normal force.

        Args:
            normal_force: Σ f_z over the sole corners [N] (a sole on the floor, nothing
                else touching it).

        Returns:
            The scale :attr:`scale` after the update.
        """
        if self.enabled:
            self.mass += (self.period / self.time_constant) * (normal_force / GRAVITY - self.mass)
        return self.scale


class CmOffsetEstimator:
    """Low-pass estimate of the CM's horizontal offset from the model's, from the soles' CoP.

    A CM offset the model does not know (a trunk whose CM sits elsewhere) is a bias
    ``b = c − ĉ`` between the true CM and the model's estimate ĉ. The floor sees the true
    one: in the linear inverted pendulum, ``c̈ = (g / z)(c − p)`` with p the soles' centre
    of pressure and z the CM height above it, so ``c = p + (z / g) c̈`` and

        b̂ ← b̂ + (T / τ) (p + (z / g) c̈ − (ĉ + b̂)),

    with ``c̈`` the finite difference of the measured CM velocity over T (its noise
    telescopes in the sum: the filter sees ``(z / g)(ċ_k − ċ_{k−n}) / τ``). Left out on
    purpose, each measured on the T1's campaign (docs/robots.md): the centroidal angular
    momentum's rate ``(L̇_y, −L̇_x) / (m g)`` and a clip of each residual — with them b̂ is
    nearer the true trunk offset, but the walk succeeds less often. Started at 0,
    updated only while a sole carries the robot and nothing else touches the floor; the
    robot's CM is then ``ĉ + b̂`` (the height's bias is the CM-height task's).

    Only the lateral component is estimated by default (``axes=(1,)``; b̂_x stays 0):
    while the T1 walks, the reading's forward component sits ~3 mm behind the true bias
    (the swing leg's and the stance ankle's pitch moments the LIPM leaves out), which puts
    its forward CM ahead of the plan's — the walk's commonest abort with both components
    estimated (docs/robots.md, "Why the T1 still aborts undisturbed").

    Args:
        time_constant: τ [s]; 0 switches it off (the bias stays 0).
        period: time between updates T [s].
        bound: ``|b̂|`` per axis is kept within this [m] (a reading beyond is a fault).
        axes: the horizontal components estimated, 0 (x, forward) and/or 1 (y, lateral).

    Attributes:
        bias: the current estimate b̂ (x, y, 0) [m], shape (3,).
    """

    def __init__(
        self, time_constant: float, period: float, bound: float = 0.03, axes: tuple[int, ...] = (1,)
    ) -> None:
        _check_time_constant("CM offset estimate", time_constant, period)
        if not axes or not set(axes) <= {0, 1}:
            raise ValueError(f"CM offset estimate axes must be 0 (x) and/or 1 (y); got {axes}")
        self.time_constant = float(time_constant)
        self.period = float(period)
        self.bound = float(bound)
        self.axes = tuple(sorted(set(axes)))
        self.bias = np.zeros(3)
        self._last_velocity: np.ndarray | None = None

    @property
    def enabled(self) -> bool:
        """Whether the estimator runs (τ > 0)."""
        return self.time_constant > 0.0

    def reset(self) -> None:
        """Start again from no offset."""
        self.bias = np.zeros(3)
        self._last_velocity = None

    def update(self, cop: np.ndarray, com: np.ndarray, com_vel: np.ndarray) -> np.ndarray:
        """Fold in one reading; return :attr:`bias`.

        Args:
            cop: the soles' centre of pressure (x, y) [m] (the floor's contacts).
            com: the corrected CM estimate ``ĉ + b̂`` [m], shape (3,).
            com_vel: the measured CM velocity [m/s], shape (3,).
        """
        last, self._last_velocity = self._last_velocity, np.array(com_vel[:2], dtype=float)
        if not self.enabled or last is None or not np.all(np.isfinite(cop)):
            return self.bias
        acc = (self._last_velocity - last) / self.period
        lever = float(com[2]) / GRAVITY  # z / g [s²], the floor at z = 0
        residual = np.asarray(cop[:2]) + lever * acc - np.asarray(com[:2])
        step = (self.period / self.time_constant) * residual
        axes = list(self.axes)
        self.bias[axes] = np.clip(self.bias[axes] + step[axes], -self.bound, self.bound)
        return self.bias
