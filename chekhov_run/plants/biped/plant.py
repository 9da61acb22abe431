"""The MuJoCo biped as an abstracted plant: decoupled SISO channels over a whole-body QP.

Channels (world frame, x forward, y left, z up):

- ``cm_x``, ``cm_y``: the centre of mass. The law ``c̈ = kp (y_set − c) + kd (yd_set − ċ)``
  is realized through the ground reaction force. Its implied ZMP
  ``p = c − c̈ z_c / g`` must lie in the base of support (shrunk by a margin); when it
  does not, ``p`` is projected onto the support polygon and ``c̈ = (c − p) g / z_c``
  instead — the ZMP limit binds, and the plant reports it. With the linear inverted
  pendulum gains (``kp = −g/z_c``, ``kd = 0``) the setpoint ``y_set`` *is* the ZMP, so
  "y_set inside the support" is exactly the physical limit.
- ``left_foot_x|y|z``, ``right_foot_x|y|z``: the sole centre of a swinging foot, same law.
  While a foot is in stance its channels read its (still) position and ignore setpoints
  until it swings; at each touchdown its setpoints are reset to where it landed.

Support modes are switched on command: ``double → left|right`` takes effect at once (the
other foot's forces leave the QP and it is lifted by its channels); ``left|right →
double`` takes effect when MuJoCo's contacts confirm the swing foot is down. Touchdown and
lift-off are reported from the contacts with their times.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Collection
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from chekhov_run.core.geometry import convex_hull
from chekhov_run.exceptions import PlantError
from chekhov_run.plants.base import (
    ChannelCommand,
    ChannelState,
    Gains,
    ObservedEvent,
    Push,
    Support,
)
from chekhov_run.plants.biped.config import BipedConfig as BipedConfig
from chekhov_run.plants.biped.config import TickTimes as TickTimes
from chekhov_run.plants.biped.footing import Footing
from chekhov_run.plants.biped.mass_estimate import CmOffsetEstimator, MassEstimator
from chekhov_run.plants.biped.model import (
    FEET,
    BipedIndex,
    Measurement,
    load_model,
    measured_cop,
)
from chekhov_run.plants.biped.model_errors import Sensing
from chekhov_run.plants.biped.perception import Perception
from chekhov_run.plants.biped.pushes import PushSchedule
from chekhov_run.plants.biped.support import (
    ZmpMonitor,
    ZmpPolygon,
    project_to_polygon,
    shrink_polygon,
    swing_sole_acceleration,
)
from chekhov_run.plants.biped.wbc import GRAVITY, WbcCommand, WbcSolution, WholeBodyController

if TYPE_CHECKING:
    from chekhov_run.plants.biped.robot import Robot

CM_CHANNELS = ("cm_x", "cm_y")
FOOT_CHANNELS = tuple(f"{foot}_foot_{axis}" for foot in FEET for axis in "xyz")
CHANNELS: tuple[str, ...] = CM_CHANNELS + FOOT_CHANNELS
#: channel -> ("" for the CM or the foot, axis index): parsed once, read every tick.
_CHANNEL_PARTS: dict[str, tuple[str, int]] = {
    **{ch: ("", i) for i, ch in enumerate(CM_CHANNELS)},
    **{f"{foot}_foot_{axis}": (foot, i) for foot in FEET for i, axis in enumerate("xyz")},
}

#: A fall: the pelvis origin below this height [m] (standing: 0.861 m), or any contact
#: with the floor but a sole corner's.
FALL_HEIGHT = 0.45
#: A described robot's fall: its base below this fraction of its stance height.
FALL_FRACTION = 0.5
#: Physics steps between two readings of the soles' normal force for the mass estimate.
_WEIGH_EVERY = 5
#: MuJoCo's warnings that it reset a non-finite state (mj_checkPos / Vel / Acc).
_DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)


def _diverged(data: mujoco.MjData) -> bool:
    """Whether MuJoCo has reset ``data`` as diverged since its last reset."""
    return any(data.warning[w].number for w in _DIVERGENCE_WARNINGS)


class BipedPlant:
    """A torque-controlled MuJoCo biped driven through SISO channels.

    Implements :class:`chekhov_run.plants.base.Plant` and
    :class:`~chekhov_run.plants.base.Legged`. Its parts: the support state machine
    (:class:`~chekhov_run.plants.biped.footing.Footing`), the pushes
    (:class:`~chekhov_run.plants.biped.pushes.PushSchedule`), the ZMP polygon
    (:class:`~chekhov_run.plants.biped.support.ZmpPolygon`) and limit monitor, the
    whole-body QP and the mass estimate.

    Args:
        config: plant settings.
        model: the compiled scene, when it is not the biped's own MJCF (e.g. with a ball
            added, :mod:`chekhov_run.plants.biped.ball`); it must contain the biped's bodies,
            joints, actuators, sites and the ``stand`` keyframe unchanged.
        robot: a described robot (:func:`~chekhov_run.plants.biped.loading.load_robot`),
            simulated on a copy of its model from its own stance keyframe; its contact
            points are its soles' vertices. None: the home biped (``biped.xml``). Only
            standing and the CM channels are tried on other robots (docs/robots.md).

    Attributes:
        model: the simulated MuJoCo model (perturbed by ``config.model_error``).
        data: the MuJoCo data.
        controller: the whole-body QP controller (on the nominal model).
        times: accumulated costs of the loop.
        max_abs_torque_ratio: largest ``|τ_i| / τ_max,i`` the QP asked for so far (before
            the safety clip to the limits).
        non_foot_contacts: physics steps with a contact other than a sole corner on the floor.
        fall_time: when the robot first fell [s] (pelvis below :data:`FALL_HEIGHT` or a
            contact but a sole corner's on the floor), None while it has not.
        perception: what the robot measures (with the model error's delay and noise).
        sensor: the robot's sensor (``perception.sensor``).
        footing: the support mode and the debounced contacts.
        pushes: the external pushes scheduled.
        steps: physics steps simulated since :meth:`reset`.
        saturated_ticks: control ticks on which the ZMP limit bound, per CM channel.
        shortfall_ticks: control ticks on which the QP delivered less CM acceleration than
            asked with its CoP inside the support (another task or limit won), per channel.
    """

    def __init__(
        self,
        config: BipedConfig | None = None,
        model: mujoco.MjModel | None = None,
        robot: Robot | None = None,
    ) -> None:
        self.config = config or BipedConfig()
        if robot is not None:
            from chekhov_run.plants.biped.loading import biped_index  # pydantic: only here

            # A copy: model errors perturb the simulated model in place.
            self.model = copy.deepcopy(robot.model) if model is None else model
            self.index = biped_index(robot)
            self._stance_key = robot.description.stance
            stance_z = float(self.model.key(self._stance_key).qpos[2])
            self._fall_height = FALL_FRACTION * stance_z  # [m]
        else:
            self.model = model if model is not None else load_model()
            self.index = BipedIndex.from_model(self.model)  # the nominal model's parts, mass
            self._stance_key = "stand"
            self._fall_height = FALL_HEIGHT
        #: Called with the plant after every physics step (recorders, viewers); keep cheap.
        self.observers: list[Callable[[BipedPlant], None]] = []
        steps = self.config.control_period / self.model.opt.timestep
        self._steps_per_tick = max(1, round(steps))
        if abs(steps - self._steps_per_tick) > 1e-6:
            raise PlantError(
                f"control_period must be a multiple of the physics step "
                f"{self.model.opt.timestep} [s]; got {self.config.control_period} [s]"
            )
        error = self.config.model_error
        # With a model error the controller and the sensors work on a nominal copy.
        sensing = None if error is None else Sensing(self.model, error, self._steps_per_tick)
        if error is not None:
            error.apply(self.model, self.index)
        self.data = mujoco.MjData(self.model)
        self.perception = Perception(self.model, self.data, self.index, sensing)
        self.sensor = self.perception.sensor
        seen = self.perception.nominal_model
        self.controller = WholeBodyController(seen, self.index, self.config.wbc)
        self.mass_estimator = MassEstimator(
            self.index.mass, self.config.mass_estimate, _WEIGH_EVERY * self.model.opt.timestep
        )
        self.cm_offset_estimator = CmOffsetEstimator(
            self.config.cm_offset_estimate, self.config.control_period
        )
        self.reset()

    # -- set-up -------------------------------------------------------------------------

    def reset(self) -> None:
        """Put the robot in the standing keyframe, at rest, in double support."""
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, m.key(self._stance_key).id)
        if self.config.init_noise > 0.0:
            rng = np.random.default_rng(self.config.seed)
            d.qpos[7:] += rng.normal(0.0, self.config.init_noise, m.nq - 7)
        mujoco.mj_forward(m, d)
        self.perception.reset()
        self._events: list[ObservedEvent] = []
        self.pushes = PushSchedule(m, d)
        self.times = TickTimes()
        self.max_abs_torque_ratio = 0.0
        self.non_foot_contacts = 0
        self.fall_time: float | None = None
        self._fault = ""
        self._failing = 0  # consecutive ticks of a failed whole-body QP
        self._zmp = ZmpMonitor(CM_CHANNELS)
        self.steps = 0
        cfg = self.config
        self._polygon = ZmpPolygon(
            self.index.corner_sites, cfg.zmp_margin, cfg.single_support_zmp_margin
        )
        self.last_solution: WbcSolution | None = None
        self.last_zmp_demand = np.zeros(2)
        self.last_zmp_command = np.zeros(2)
        self.last_cm_acc = np.zeros(2)
        self.mass_estimator.reset()
        self.controller.mass_scale = 1.0
        self.cm_offset_estimator.reset()
        self.perception.cm_bias = None
        self.last_swing_acc: dict[str, np.ndarray] = {}  # [m/s²] per swing sole, as asked
        self._base_roll = 0.0  # [rad] the trunk lean's target, lagged (BipedConfig.trunk_lean)
        start_height = float(self.perception.sense(noise=False).com[2])
        self.cm_height = start_height if cfg.cm_height is None else cfg.cm_height
        meas = self.perception.sense()
        self.perception.keep(meas)
        self._cmd: dict[str, ChannelCommand] = {}
        for i, ch in enumerate(CM_CHANNELS):
            self._cmd[ch] = ChannelCommand(float(meas.com[i]), 0.0, self.config.cm_gains)
        for foot in FEET:
            self._reset_foot_setpoints(foot, meas)
        self.footing = Footing(
            {f: meas.corners_down[f] > 0 for f in FEET},
            debounce_steps=max(1, round(cfg.debounce / m.opt.timestep)),
            touchdown_corners=cfg.touchdown_corners,
            stance_loss_tolerance=cfg.stance_loss_tolerance,
            events=self._events,
        )

    def _reset_foot_setpoints(self, foot: str, meas: Measurement) -> None:
        for i, axis in enumerate("xyz"):
            self._cmd[f"{foot}_foot_{axis}"] = ChannelCommand(
                float(meas.sole_pos[foot][i]), 0.0, self.config.foot_gains
            )

    # -- the channel interface ---------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    @property
    def channels(self) -> tuple[str, ...]:
        """Names of the channels."""
        return CHANNELS

    @property
    def support(self) -> Support:
        """The support mode in force (may lag the commanded one until touchdown)."""
        return self.footing.support

    @property
    def mass(self) -> float:
        """The nominal model's mass [kg] (what the controller assumes before weighing)."""
        return self.index.mass

    @property
    def base_body(self) -> str:
        """The name of the floating base's body (the home biped's ``pelvis``)."""
        return str(self.model.body(self.index.root_body).name)

    def body_position(self, body: str) -> np.ndarray:
        """Return the world position of a body's origin [m], shape (3,) (a copy).

        Raises:
            PlantError: for an unknown body.
        """
        try:
            return self.data.xpos[self.model.body(body).id].copy()
        except KeyError as exc:
            raise PlantError(f"unknown body {body!r}") from exc

    @property
    def saturated_ticks(self) -> dict[str, int]:
        """Control ticks on which the ZMP limit bound, per CM channel."""
        return self._zmp.saturated_ticks

    @property
    def shortfall_ticks(self) -> dict[str, int]:
        """Control ticks the QP delivered less CM acceleration than asked, its CoP inside."""
        return self._zmp.shortfall_ticks

    @property
    def fallbacks(self) -> int:
        """Control ticks on which the QP failed and the last torques were held."""
        return self.controller.fallbacks

    def _check(self, channel: str) -> None:
        if channel not in self._cmd:
            raise PlantError(f"unknown channel {channel!r}; available: {', '.join(CHANNELS)}")

    def refresh(self) -> None:
        """Bring the kinematics in ``data`` up to the current time (for rendering)."""
        self.perception.current()

    def true_state(self, channel: str) -> ChannelState:
        """The simulated state of a channel, free of the model error's sensing.

        Args:
            channel: one of :attr:`channels`.

        Returns:
            ``(y [m], y' [m/s])`` of the true CM (perturbed masses) or sole.
        """
        self._check(channel)
        return self._state_of(channel, self.perception.true())

    @staticmethod
    def _state_of(channel: str, meas: Measurement) -> ChannelState:
        foot, i = _CHANNEL_PARTS[channel]
        if not foot:
            return ChannelState(float(meas.com[i]), float(meas.com_vel[i]))
        return ChannelState(float(meas.sole_pos[foot][i]), float(meas.sole_vel[foot][i]))

    def state(self, channel: str) -> ChannelState:
        """Measured state of a channel.

        Args:
            channel: one of :attr:`channels`.

        Returns:
            ``(y [m], y' [m/s])``.

        Raises:
            PlantError: for an unknown channel.
        """
        self._check(channel)
        return self._state_of(channel, self.perception.current())

    def command(self, channel: str) -> ChannelCommand:
        """The setpoints and gains in force on a channel (a copy).

        Args:
            channel: one of :attr:`channels`.

        Returns:
            The command.
        """
        self._check(channel)
        c = self._cmd[channel]
        return ChannelCommand(c.y_set, c.yd_set, c.gains)

    def set_setpoints(self, channel: str, y_set: float, yd_set: float = 0.0) -> None:
        """Set a channel's setpoints.

        Args:
            channel: one of :attr:`channels`.
            y_set: position setpoint [m] (for the CM in LIPM form: the ZMP).
            yd_set: velocity setpoint [m/s].

        Raises:
            PlantError: for an unknown channel or a non-finite setpoint.
        """
        self._check(channel)
        if not (np.isfinite(y_set) and np.isfinite(yd_set)):
            raise PlantError(f"setpoints of {channel} must be finite; got {y_set}, {yd_set}")
        self._cmd[channel].y_set = float(y_set)
        self._cmd[channel].yd_set = float(yd_set)

    def set_gains(self, channel: str, kp: float, kd: float) -> None:
        """Set a channel's gains (any sign; LIPM: ``kp = −g/z``, ``kd = 0``).

        Args:
            channel: one of :attr:`channels`.
            kp: [1/s²].
            kd: [1/s].

        Raises:
            PlantError: for an unknown channel or non-finite gains.
        """
        self._check(channel)
        if not (np.isfinite(kp) and np.isfinite(kd)):
            raise PlantError(f"gains of {channel} must be finite; got kp={kp}, kd={kd}")
        self._cmd[channel].gains = Gains(float(kp), float(kd))

    def lipm_kp(self) -> float:
        """The LIPM proportional gain ``−g / z_c`` at the standing CM height [1/s²]."""
        return -GRAVITY / self.cm_height

    def set_least_corner_force(self, newtons: float) -> None:
        """Set the controller's least normal force per stance sole corner [N].

        Each corner carries at least ``f_min``, so in double support ``8 f_min`` of the
        weight sits on the corners evenly and the CoP reaches only
        ``(f_min/W) Σ p_i + (1 − 8 f_min/W) hull``: at 5 N, ~1.4 cm inside the outer edge.
        The recovery lowers it to use the whole support.
        """
        if not (math.isfinite(newtons) and newtons >= 0.0):
            raise PlantError(f"the least corner force must be finite and >= 0 [N]; got {newtons}")
        self.controller.set_fz_min(newtons)

    def set_support(self, support: Support) -> None:
        """Command a support mode.

        Args:
            support: ``double``, ``left`` (stand on the left foot, swing the right one) or
                ``right``.

        Raises:
            PlantError: for an unknown mode, or a switch between single supports that does
                not pass through double support.
        """
        self.footing.command(support, self.time)

    def set_activities(self, active: Collection[str], started: Collection[str]) -> None:
        """Command the support mode the driven foot channels imply; time the swings."""
        self.footing.activities(active, started, self.time)

    def may_finish(self, ending: Collection[str], starting: Collection[str]) -> bool:
        """Whether each foot whose swing ends has touched down since the swing began."""
        return self.footing.may_finish(ending, starting)

    def jump(self, channel: str, dy: float = 0.0, dyd: float = 0.0) -> None:
        """Refuse: a physical plant's state cannot jump; push it instead.

        Raises:
            PlantError: always.
        """
        raise PlantError(
            f"the biped cannot jump the state of {channel!r}; push it instead "
            "(qcp-run run --push cm_y:TIME:0:DYD delivers a pelvis push)"
        )

    def push(self, push: Push) -> None:
        """Schedule an external force on a body.

        Args:
            push: force, application point, duration, body and start time.

        Raises:
            PlantError: for an unknown body or a non-positive duration.
        """
        self.pushes.add(push, self.time)

    def zmp(self) -> np.ndarray:
        """Measured centre of pressure of the floor contacts (the ZMP) [m], shape (2,)."""
        return measured_cop(self.model, self.data, self.index.floor_geom, self.index.root_body)

    def support_polygon(self, margin: float = 0.0) -> np.ndarray:
        """Base of support of the feet in the current support mode [m], shape (k, 2).

        Args:
            margin: inward margin [m].

        Returns:
            Counter-clockwise polygon from the stance feet's corner points.
        """
        self.perception.current()
        return self._polygon_of(self.footing.stance(), margin)

    def set_zmp_margins(self, double: float, single: float) -> None:
        """Set the inward margins [m] of the ZMP polygon in double and single support.

        The recovery's capture steps use more of the soles than the plan's margins
        (``config.zmp_margin``, ``single_support_zmp_margin``) allow; :meth:`reset` restores
        those.
        """
        if not all(math.isfinite(m) and m >= 0.0 for m in (double, single)):
            raise PlantError(f"ZMP margins must be finite and >= 0 [m]; got {double}, {single}")
        self._polygon = ZmpPolygon(self.index.corner_sites, double, single)

    def sole_corners(self, foot: str) -> np.ndarray:
        """Measured sole corners of ``foot`` (``left``/``right``) in the world [m], (k, 2).

        What a capture step (:mod:`chekhov_run.plants.biped.capture_step`) plans with.
        """
        self.perception.current()
        return self.perception.view.site_xpos[list(self.index.corner_sites[foot]), :2].copy()

    def _polygon_of(self, stance: tuple[str, ...], margin: float) -> np.ndarray:
        sites = [s for f in stance for s in self.index.corner_sites[f]]
        return shrink_polygon(convex_hull(self.perception.view.site_xpos[sites, :2]), margin)

    @property
    def fallen(self) -> bool:
        """Whether the robot has fallen (since :attr:`fall_time`; it stays fallen)."""
        return self.fall_time is not None

    @property
    def fault(self) -> str:
        """``""``, or why the plant cannot follow its channels (stays set until :meth:`reset`).

        Raised when the whole-body QP has failed on ``config.max_fallback_ticks``
        consecutive control ticks, a stance foot lost its contact (a debounced
        lift-off of a foot the QP counts on), or MuJoCo reset a diverged state.
        """
        return self._fault

    def advance(self, duration: float) -> list[ObservedEvent]:
        """Simulate ``duration`` [s] (rounded to whole physics steps).

        Args:
            duration: [s], ≥ 0.

        Returns:
            The events observed meanwhile, in time order.

        Raises:
            PlantError: for a negative or non-finite duration.
        """
        if not (np.isfinite(duration) and duration >= 0.0):
            raise PlantError(f"advance needs a finite duration >= 0 [s]; got {duration}")
        n = round(duration / self.model.opt.timestep)
        for _ in range(n):
            self._step()
        events = self._events.copy()
        self._events.clear()  # the list the footing reports into
        return events

    # -- the loop ------------------------------------------------------------------------

    def _step(self) -> None:
        m, d = self.model, self.data
        started = d.time  # [s]; a reset of a diverged state sets d.time back to 0
        t0 = time.perf_counter()
        mujoco.mj_step1(m, d)
        t1 = time.perf_counter()
        self.perception.record()
        contacts = self.sensor.contacts(d)
        down, other = contacts
        if other:
            self.non_foot_contacts += 1
        if self.fall_time is None and (other or d.qpos[2] < self._fall_height):
            self.fall_time = self.time
        landed, fault = self.footing.observe(down, self.time)
        if fault and not self._fault:
            self._fault = fault
        if landed is not None:
            self._reset_foot_setpoints(landed, self.perception.sense(noise=False))
        if self.steps % self._steps_per_tick == 0:
            self._control(contacts)
        self.pushes.apply(self.time)
        t2 = time.perf_counter()
        mujoco.mj_step2(m, d)
        if d.time <= started and not self._fault and _diverged(d):
            # MuJoCo resets a state whose qpos, qvel or qacc turned non-finite (its time
            # back to 0, then one step on: the cheap test on this hot path, the warnings
            # the proof): the episode from here on is not the robot's motion.
            self._fault = f"the physics diverged at {started:.3f} s (MuJoCo reset the state)"
        weigh = self.steps % _WEIGH_EVERY == 0 and not other
        if weigh and self.mass_estimator.enabled and (down["left"] or down["right"]):
            # The robot weighs itself on its soles (mj_step2's forces match its contacts).
            self.controller.mass_scale = self.mass_estimator.update(
                self.sensor.sole_normal_force(d)
            )
        t3 = time.perf_counter()
        self.steps += 1
        for observer in self.observers:
            observer(self)
        tt = self.times
        tt.physics += (t1 - t0) + (t3 - t2)
        tt.rest += t2 - t1
        tt.steps += 1

    def _lean(self, meas: Measurement, stance: tuple[str, ...]) -> float:
        """The base's target roll [rad]: ``BipedConfig.trunk_lean`` over the loaded foot.

        ``−θ s`` (a roll about x tips the top towards −y): ``s = ±1`` on the left / right
        foot alone, in double support ``(c_y − y_mid) / (w / 2)`` clipped to [−1, 1].
        """
        lean = self.config.trunk_lean
        if lean == 0.0:
            return 0.0
        if len(stance) == 1:
            target = -lean if stance[0] == "left" else lean
        else:
            left, right = meas.sole_pos["left"][1], meas.sole_pos["right"][1]
            half = 0.5 * (left - right)
            share = (meas.com[1] - 0.5 * (left + right)) / half if half > 0.0 else 0.0
            target = -lean * min(1.0, max(-1.0, float(share)))
        lag = self.config.trunk_lean_lag
        rate = 1.0 if lag <= 0.0 else min(1.0, self.config.control_period / lag)
        self._base_roll += rate * (target - self._base_roll)
        return self._base_roll

    def _control(self, contacts: tuple[dict[str, int], int]) -> None:
        """One control tick: SISO laws → ZMP limit → whole-body QP → torques."""
        d = self.data
        meas = self.perception.sense(contacts)
        self.perception.keep(meas)
        down, other = contacts
        if self.cm_offset_estimator.enabled and not other and (down["left"] or down["right"]):
            # Where the robot's weight sits, from its soles (the last step's forces).
            self.perception.cm_bias = self.cm_offset_estimator.update(
                self.zmp(), meas.com, meas.com_vel
            ).copy()
        stance = self.footing.stance()
        demand, limited, cm_acc = self._cm_acceleration(meas, stance)
        self.last_zmp_demand, self.last_zmp_command, self.last_cm_acc = demand, limited, cm_acc
        swing_acc = self._swing_accelerations(meas, stance)
        self.last_swing_acc = swing_acc
        command = WbcCommand(stance, cm_acc, self.cm_height, swing_acc, self._lean(meas, stance))
        before = self.controller.fallbacks
        problem = self.controller.build(self.perception.view, command, meas.com, meas.com_vel)
        t0 = time.perf_counter()
        sol = self.controller.solve(problem)
        solve_time = time.perf_counter() - t0
        if self.controller.fallbacks > before and (
            self.last_solution is None or self.last_solution.found
        ):
            self._events.append(
                ObservedEvent(
                    "qp_fallback", self.time, "wbc", f"holding last torques: {sol.status}"
                )
            )
        self._failing = 0 if sol.found else self._failing + 1
        if self._failing >= self.config.max_fallback_ticks and not self._fault:
            held = self._failing * self.config.control_period
            self._fault = (
                f"the whole-body QP failed on {self._failing} consecutive ticks "
                f"({held * 1e3:g} ms of held torques by {self.time:.3f} s): {sol.status}"
            )
        self.last_solution = sol
        sites = [c for f in stance for c in self.index.corner_sites[f]]
        self._events += self._zmp.update(
            self.time,
            demand,
            limited,
            cm_acc,
            sol.forces if sol.found else None,
            (stance, self._polygon.builds),  # its hull only when the corners moved (10 µm)
            lambda: self.perception.view.site_xpos[sites, :2],
            # The mass and least corner force the QP planned with (the weighed mass).
            mass=self.controller.mass_scale * self.index.mass,
            fz_min=self.controller.config.fz_min,
        )
        d.ctrl[:] = sol.tau
        self.max_abs_torque_ratio = max(self.max_abs_torque_ratio, sol.torque_ratio)
        tt = self.times
        tt.build += problem.build_time
        tt.solve += solve_time
        tt.rest -= problem.build_time + solve_time  # counted apart, not in "rest"
        tt.ticks += 1

    def _cm_acceleration(
        self, meas: Measurement, stance: tuple[str, ...]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The CM channels' laws under the ZMP limit: ``(p_demand, p, c̈)``, each (2,).

        ``c̈`` from the laws implies the ZMP ``p_demand = c − c̈ z_c / g`` [m]; outside the
        ZMP polygon it is projected onto it (``p``) and ``c̈ = (c − p) g / z_c`` [m/s²].
        """
        cm_acc = np.empty(2)
        for i, ch in enumerate(CM_CHANNELS):
            cm_acc[i] = self._cmd[ch].acceleration(self._state_of(ch, meas))
        z_c = float(meas.com[2])
        demand = meas.com[:2] - cm_acc * z_c / GRAVITY  # implied ZMP, (2,)
        polygon = self._polygon.update(stance, self.times.ticks, self.perception.view.site_xpos)
        dx, dy = demand.tolist()
        lines = self._polygon.lines
        if len(polygon) >= 3 and all(nx * dx + ny * dy <= c for nx, ny, c in lines):
            return demand, demand, cm_acc
        limited = project_to_polygon(demand, polygon)
        return demand, limited, (meas.com[:2] - limited) * GRAVITY / z_c

    def _swing_accelerations(
        self, meas: Measurement, stance: tuple[str, ...]
    ) -> dict[str, np.ndarray]:
        """The sole acceleration asked of each swing foot [m/s²], (3,) per foot.

        The foot channels' laws, shaped by the landing
        (:func:`~chekhov_run.plants.biped.support.swing_sole_acceleration`).
        """
        swing_acc: dict[str, np.ndarray] = {}
        cfg = self.config
        for foot in FEET:
            if foot in stance:
                continue
            law = np.empty(3)  # the foot channels' laws [m/s²]
            for i, axis in enumerate("xyz"):
                ch = f"{foot}_foot_{axis}"
                law[i] = self._cmd[ch].acceleration(self._state_of(ch, meas))
            swing_acc[foot] = swing_sole_acceleration(
                law,
                meas.sole_vel[foot],
                landing=self.footing.commanded == "double",
                early=self.footing.airborne[foot],
                touching=meas.corners_down[foot] > 0,
                since=self.time - self.footing.swing_since,
                damping=cfg.landing[0],
                press=cfg.landing[1],
                early_press=cfg.early_press,
                ramp=cfg.swing_ramp,
            )
        return swing_acc
