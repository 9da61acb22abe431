"""Settings of the biped plant and the costs its loop accumulates."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.base import Gains
from chekhov_run.plants.biped.model_errors import ModelError
from chekhov_run.plants.biped.wbc import WbcConfig


@dataclass(frozen=True)
class BipedConfig:
    """Settings of the biped plant.

    Attributes:
        control_period: period of the whole-body QP [s]; torques are held in between.
        wbc: controller settings (QP backend, friction, weights).
        zmp_margin: inward margin of the double support's polygon the ZMP is kept in
            [m]: the least corner force on the other foot costs ~1.4 cm of CoP there.
        single_support_zmp_margin: the same for one stance sole [m] (the gait
            generator's ``single_support_zmp_margin``, the plans' single-support ZMP box).
        cm_gains: default CM gains (a stable PD so that the robot stands without a
            dispatcher; a plan sets the LIPM gains ``kp = −g/z``, ``kd = 0`` when it wants).
        foot_gains: default swing-foot gains.
        touchdown_corners: corners that must touch the floor to confirm a touchdown.
        landing: (damping [1/s], downward press [m/s²]) of a swing sole that touches the
            floor after double support was commanded, until the touchdown is confirmed.
        debounce: how long a contact change must persist before it is reported [s].
        init_noise: standard deviation of a random initial joint offset [rad].
        seed: seed of that noise.
        max_fallback_ticks: consecutive control ticks of a failed whole-body QP (the last
            torques held) after which the plant reports a :attr:`BipedPlant.fault`
            [ticks]; default 20, 20 ms at 1 kHz. Single failures (numerical trouble) stay
            tolerated; 20 ms names a broken solver well before the held torques cost the
            plan anything (the walks survive longer runs of them: docs/dispatcher.md,
            "Faults").
        model_error: how the simulated robot and its sensing differ from the nominal
            model the controller (and the plan) know; None: they agree.
        early_press: downward acceleration [m/s²] pressing a swing sole that touches the
            floor before double support is commanded (its height channel then rests;
            its forward channels still drive it to its goal).
        swing_ramp: after a lift-off (single support in force) the swing sole's
            horizontal acceleration demand is ``min(1, t/swing_ramp)`` times its law's,
            t from the switch [s]; default 0.15 s. It keeps the lift-off from kicking the
            CM (docs/walking.md, "The lift-off kick, measured"); the sole lags its law
            meanwhile, which the walks' setpoint reach past the footprint makes up. 0
            switches it off.
        stance_loss_tolerance: a stance foot with no sole corner on the floor for this
            long [s] is a :attr:`BipedPlant.fault`; shorter, it is a bounce that the QP,
            still pushing it down with its least corner force, sets back. The contact
            change itself is reported after ``debounce`` as before. Default 20 ms: a
            trailing foot bouncing off in double support is not a fault (measured:
            CHANGELOG.md, "History of measurements", biped walk campaigns, 18dc94a).
        mass_estimate: time constant τ [s] of the mass estimate from the soles' normal
            forces (:mod:`chekhov_run.plants.biped.mass_estimate`), by which the controller
            scales its model; 0 keeps the model's mass.
        cm_offset_estimate: time constant τ [s] of the estimate of the CM's horizontal
            offset from the model's, from the soles' centre of pressure
            (:class:`~chekhov_run.plants.biped.mass_estimate.CmOffsetEstimator`), added to
            every measured CM; 0 (the home biped's default) switches it off. A described
            robot gets 1 s from the registry (docs/robots.md: why the T1 needs it).
        cm_height: the CM height z_c the plant holds and its LIPM gain ``−g / z_c`` is
            taken at [m]; None (the default): where the CM starts (the stance keyframe's).
            A walk planned lower than the stance (``qsp-compile gait --robot``: a robot
            whose stance leaves its legs too straight to step) sets it, and the plant
            crouches to it through the CM-height task.
        trunk_lean: θ, how far the base rolls over the stance leg [rad] (0, the home
            biped's: always upright). The target roll is ``θ s`` towards the foot that
            carries the robot, ``s = 1`` in single support and in double support the CM's
            lateral position between the soles, ``s = (c_y − y_mid) / (w / 2)`` clipped to
            [−1, 1] (the lean builds while the weight shifts, while both hips share the
            load). A described robot whose hip roll cannot hold its upright trunk on one
            leg gets it from its model (``Robot.trunk_lean``, via the registry).
        trunk_lean_lag: the target roll follows that law through a first-order lag of
            this time constant [s] (0: at once), so that a switch of support does not
            ask the trunk for a step in roll.
    """

    control_period: float = 0.001
    wbc: WbcConfig = field(default_factory=WbcConfig)
    zmp_margin: float = 0.015
    single_support_zmp_margin: float = 0.01
    cm_gains: Gains = Gains(16.0, 8.0)
    foot_gains: Gains = Gains(400.0, 40.0)
    touchdown_corners: int = 3
    landing: tuple[float, float] = (30.0, 1.0)
    debounce: float = 0.004
    init_noise: float = 0.0
    seed: int = 0
    max_fallback_ticks: int = 20
    model_error: ModelError | None = None
    swing_ramp: float = 0.15
    early_press: float = 4.0
    mass_estimate: float = 0.25
    cm_offset_estimate: float = 0.0
    stance_loss_tolerance: float = 0.02
    cm_height: float | None = None
    trunk_lean: float = 0.0
    trunk_lean_lag: float = 0.1

    def __post_init__(self) -> None:
        if not (np.isfinite(self.trunk_lean) and 0.0 <= self.trunk_lean < 0.5):
            raise PlantError(f"trunk_lean must be in [0, 0.5) [rad]; got {self.trunk_lean}")
        if self.cm_height is not None and not (
            np.isfinite(self.cm_height) and self.cm_height > 0.0
        ):
            raise PlantError(f"cm_height must be a finite height > 0 [m]; got {self.cm_height}")
        if not (np.isfinite(self.swing_ramp) and self.swing_ramp >= 0.0):
            raise PlantError(
                f"swing_ramp must be a finite duration >= 0 [s]; got {self.swing_ramp}"
            )
        for name in ("zmp_margin", "single_support_zmp_margin"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise PlantError(f"{name} must be a finite distance >= 0 [m]; got {value}")
        if not (np.isfinite(self.mass_estimate) and self.mass_estimate >= 0.0):
            raise PlantError(
                f"mass_estimate must be a finite time constant >= 0 [s]; got {self.mass_estimate}"
            )
        if not (np.isfinite(self.cm_offset_estimate) and self.cm_offset_estimate >= 0.0):
            raise PlantError(
                "cm_offset_estimate must be a finite time constant >= 0 [s]; "
                f"got {self.cm_offset_estimate}"
            )
        if not (np.isfinite(self.stance_loss_tolerance) and self.stance_loss_tolerance >= 0.0):
            raise PlantError(
                "stance_loss_tolerance must be a finite duration >= 0 [s]; "
                f"got {self.stance_loss_tolerance}"
            )
        if self.model_error is not None and not isinstance(self.model_error, ModelError):
            raise PlantError(
                f"model_error must be a ModelError or None; got {type(self.model_error).__name__}"
            )
        if self.max_fallback_ticks < 1:
            raise PlantError(
                f"max_fallback_ticks must be at least 1; got {self.max_fallback_ticks}"
            )


@dataclass
class TickTimes:
    """Accumulated wall-clock costs of the simulation loop [s].

    Attributes:
        physics: ``mj_step1`` + ``mj_step2``.
        build: building the QPs.
        solve: solving them.
        rest: everything else (measurements, SISO laws, ZMP limit, events).
        steps: physics steps taken.
        ticks: control ticks taken.
    """

    physics: float = 0.0
    build: float = 0.0
    solve: float = 0.0
    rest: float = 0.0
    steps: int = 0
    ticks: int = 0
