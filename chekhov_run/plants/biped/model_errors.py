"""Model errors of the biped: the simulated robot differs from the one the controller knows.

A :class:`ModelError` perturbs the *simulated* MuJoCo model in place (link masses and
inertias, the trunk's centre of mass, the soles' friction) and corrupts what the robot
*measures* (Gaussian noise on the CM estimate, a sensing delay). The plan is compiled for
the nominal model and the whole-body controller keeps the nominal model too, as a real
robot's controller does: :class:`Sensing` holds a nominal copy of the model whose data is
filled from the (delayed) measured joint state, and everything the controller and the
dispatcher see — the SISO channels' ``state()``, the QP's mass matrix, bias forces,
Jacobians and CM — is computed on it. Falls are judged on the true simulation.
"""

from __future__ import annotations

import collections
import copy
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.biped.model import FEET, BipedIndex, descends

#: Velocity noise per unit of position noise [1/s]: σ_v = 10 s⁻¹ · σ_p.
VELOCITY_NOISE_RATIO = 10.0
#: Position noise of the CM estimate that :meth:`ModelError.draw` uses [m]: 0.3 mm, so
#: σ_v = 3 mm/s. Encoder noise (~1e-4 rad over a 0.8 m leg) gives < 0.1 mm; the CM
#: estimate's real error is a bias, which ``cm_offset`` and the mass errors model. 1 mm
#: (σ_v = 1 cm/s, white at every tick) is the size of the plans' nominal margins (1–3 mm,
#: docs/walking.md): it would measure the plan's noise sensitivity, not the model error
#: (docs/biped.md, "Why 0.3 mm of noise, not 1 mm").
DRAWN_STATE_NOISE = 0.0003


def _uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


@dataclass(frozen=True)
class ModelError:
    """How the simulated biped and its sensing differ from the nominal model.

    Attributes:
        mass_scale: every link's mass is multiplied by this (the issue's range ±10 %).
        inertia_scale: every link's rotational inertia is multiplied by this (±10 %).
        cm_offset: shift of the trunk body's centre of mass in its own frame [m] (±1 cm
            per axis; the trunk: ``BipedIndex.trunk_body``, the heaviest body); the home
            biped's pelvis is 21.4 of the 40.1 kg, so the robot's CM moves ~0.53× that.
        friction: sliding friction of the sole corner spheres (0.5–1.2), which then take
            precedence over the floor's (geom priority); ``None`` keeps the model's 1.0.
        state_noise: standard deviation σ_p of white Gaussian noise added to each
            measured CM position component [m]; the CM velocity gets σ_v = 10 s⁻¹ · σ_p
            [m/s] (a velocity from differentiated kinematics filtered at ~10 rad/s).
        sensing_delay_ticks: control ticks by which every measurement lags the true
            state (0 or 1): at time t the robot measures the state of ``t − n·T_control``.
        seed: seed of the noise.
    """

    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    cm_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction: float | None = None
    state_noise: float = 0.0
    sensing_delay_ticks: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("mass_scale", "inertia_scale"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.5 <= value <= 2.0):
                raise PlantError(
                    f"ModelError.{name} must be a finite factor in [0.5, 2]; got {value!r}"
                )
        offset = tuple(float(v) for v in self.cm_offset)
        if len(offset) != 3 or not all(math.isfinite(v) and abs(v) <= 0.05 for v in offset):
            raise PlantError(
                "ModelError.cm_offset must be three finite offsets within ±0.05 [m]; "
                f"got {self.cm_offset!r}"
            )
        object.__setattr__(self, "cm_offset", offset)
        if self.friction is not None and not (
            math.isfinite(self.friction) and 0.05 <= self.friction <= 5.0
        ):
            raise PlantError(
                f"ModelError.friction must be None or a coefficient in [0.05, 5]; "
                f"got {self.friction!r}"
            )
        if not (math.isfinite(self.state_noise) and 0.0 <= self.state_noise <= 0.05):
            raise PlantError(
                f"ModelError.state_noise must be a standard deviation in [0, 0.05] [m]; "
                f"got {self.state_noise!r}"
            )
        if self.sensing_delay_ticks not in (0, 1):
            raise PlantError(
                f"ModelError.sensing_delay_ticks must be 0 or 1; got {self.sensing_delay_ticks!r}"
            )
        if not isinstance(self.seed, int) or self.seed < 0:
            raise PlantError(f"ModelError.seed must be an int >= 0; got {self.seed!r}")

    @classmethod
    def draw(cls, rng: np.random.Generator) -> ModelError:
        """Draw one error from the issue's ranges.

        Mass and inertia scales uniform in [0.9, 1.1], each CM offset component uniform in
        [−1, 1] cm, friction uniform in [0.5, 1.2], a one-tick sensing delay and CM noise
        σ_p = :data:`DRAWN_STATE_NOISE` = 0.3 mm (σ_v = 3 mm/s; why not 1 mm: see there).

        Args:
            rng: the campaign's generator.

        Returns:
            The error.
        """
        return cls(
            mass_scale=_uniform(rng, 0.9, 1.1),
            inertia_scale=_uniform(rng, 0.9, 1.1),
            cm_offset=(
                _uniform(rng, -0.01, 0.01),
                _uniform(rng, -0.01, 0.01),
                _uniform(rng, -0.01, 0.01),
            ),
            friction=_uniform(rng, 0.5, 1.2),
            state_noise=DRAWN_STATE_NOISE,
            sensing_delay_ticks=1,
            seed=int(rng.integers(0, 2**31 - 1)),
        )

    @property
    def velocity_noise(self) -> float:
        """Standard deviation of the CM velocity noise [m/s]: ``10 s⁻¹ · state_noise``."""
        return VELOCITY_NOISE_RATIO * self.state_noise

    @property
    def changes_dynamics(self) -> bool:
        """Whether :meth:`apply` changes the simulated model at all."""
        return (
            self.mass_scale != 1.0
            or self.inertia_scale != 1.0
            or any(v != 0.0 for v in self.cm_offset)
            or self.friction is not None
        )

    def apply(self, model: mujoco.MjModel, index: BipedIndex) -> None:
        """Perturb the biped's links in ``model`` in place (the keyframe is unchanged).

        Only the robot's bodies (the pelvis subtree) change, so a scene's other bodies
        (a ball) keep theirs. ``body_mass`` and ``body_inertia`` are scaled,
        ``body_ipos`` of the trunk is shifted, and the corner geoms get ``friction``
        with a priority above the floor's, so MuJoCo uses theirs for the sole contacts
        (it would otherwise take the larger of the two). Derived constants
        (``body_subtreemass``, ...) are recomputed with ``mj_setConst``.

        Args:
            model: the simulated model (not the controller's).
            index: its named parts.
        """
        root = index.root_body
        bodies = [b for b in range(model.nbody) if descends(model, b, root)]
        model.body_mass[bodies] *= self.mass_scale
        model.body_inertia[bodies] *= self.inertia_scale
        model.body_ipos[index.trunk_body] += np.asarray(self.cm_offset)
        if self.friction is not None:
            corners = [g for f in FEET for g in index.corner_geoms[f]]
            model.geom_friction[corners, 0] = self.friction
            model.geom_priority[corners] = int(model.geom_priority[index.floor_geom]) + 1
        mujoco.mj_setConst(model, mujoco.MjData(model))


class Sensing:
    """What the robot measures: the nominal model evaluated at the delayed joint state.

    ``record`` keeps the true ``(qpos, qvel)`` of every physics step (only as many as the
    delay needs); ``estimate`` writes the one of ``t − delay`` into the nominal model's
    data and runs its position and velocity stages (contacts disabled: they come from
    the true simulation's contact sensors), so that its ``subtree_com``, Jacobians,
    ``qM``, ``qfrc_bias`` are the controller's view. ``noisy`` adds the CM noise.

    Args:
        nominal: the nominal model (copied; its contacts are disabled in the copy).
        error: the model error (delay, noise, seed).
        steps_per_tick: physics steps per control tick.
    """

    def __init__(self, nominal: mujoco.MjModel, error: ModelError, steps_per_tick: int) -> None:
        self.model = copy.deepcopy(nominal)
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.data = mujoco.MjData(self.model)
        self.error = error
        self.delay_steps = error.sensing_delay_ticks * steps_per_tick
        self._history: collections.deque[tuple[float, np.ndarray, np.ndarray]] = collections.deque(
            maxlen=self.delay_steps + 1
        )
        self.reset()

    def reset(self) -> None:
        """Forget the history and restart the noise from the error's seed."""
        self._history.clear()
        self._rng = np.random.default_rng(self.error.seed)

    def record(self, data: mujoco.MjData) -> None:
        """Keep the true state of this physics step (after ``mj_step1``), if delayed."""
        if self.delay_steps:
            self._history.append((float(data.time), data.qpos.copy(), data.qvel.copy()))

    def estimate(self, data: mujoco.MjData) -> mujoco.MjData:
        """The nominal model's data at the measured state of ``data.time − delay``.

        Args:
            data: the true simulation's data.

        Returns:
            The nominal data, kinematics, ``qM``, ``qfrc_bias``, ``qfrc_passive`` current.
        """
        sd = self.data
        qpos, qvel = data.qpos, data.qvel
        if self.delay_steps and self._history:
            # The sample taken delay_steps physics steps before data.time (the oldest
            # one at the very start: the robot was at rest before).
            target = data.time - (self.delay_steps - 0.5) * self.model.opt.timestep
            qpos, qvel = self._history[0][1], self._history[0][2]
            for t, qp, qv in reversed(self._history):
                if t <= target:
                    qpos, qvel = qp, qv
                    break
        sd.qpos[:] = qpos
        sd.qvel[:] = qvel
        sd.time = data.time
        mujoco.mj_fwdPosition(self.model, sd)
        mujoco.mj_fwdVelocity(self.model, sd)
        return sd

    def noisy(self, com: np.ndarray, com_vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Add the measurement noise: ``c + σ_p n₁``, ``ċ + σ_v n₂`` with n ~ N(0, I₃)."""
        sigma = self.error.state_noise
        if sigma <= 0.0:
            return com, com_vel
        n = self._rng.standard_normal(6)
        return com + sigma * n[:3], com_vel + self.error.velocity_noise * n[3:]
