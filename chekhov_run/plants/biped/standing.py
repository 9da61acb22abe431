"""A described biped standing on both feet under the whole-body QP, without a plan.

The first step towards one plant for any described biped: the project's
:class:`~chekhov_run.plants.biped.wbc.WholeBodyController`, unchanged, driven from a
:class:`~chekhov_run.plants.biped.robot.Robot` (its index built by
:func:`~chekhov_run.plants.biped.loading.biped_index`), with both soles in stance and the
CM held over its stance position by a PD law, ``c̈ = kp (c₀ − c) − kd ċ`` [m/s²]. No
channels, no footing, no dispatcher: :class:`~chekhov_run.plants.biped.plant.BipedPlant`
still names the home biped's keyframe and fall height (docs/robots.md, "What is tied to
the home biped").
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from chekhov_run.plants.base import Gains
from chekhov_run.plants.biped.loading import biped_index
from chekhov_run.plants.biped.model import Sensor
from chekhov_run.plants.biped.robot import FEET, Robot
from chekhov_run.plants.biped.wbc import WbcCommand, WbcConfig, WholeBodyController

#: The CM's PD gains while standing: the home plant's default CM gains (16 s⁻², 8 s⁻¹).
STAND_GAINS = Gains(16.0, 8.0)
#: A fall: the base this far below its stance height [m], or a contact with the floor
#: that is not a foot's.
FALL_DROP = 0.15


@dataclass(frozen=True)
class StandingRun:
    """What a standing run measured.

    Attributes:
        duration: simulated time [s].
        base_height: the base body's height at each control tick [m], shape (n,).
        cm_drift: largest horizontal distance of the CM from where it started [m].
        fall_time: when the robot first fell [s] (base :data:`FALL_DROP` below its start,
            or a non-foot contact with the floor), None if it never did.
        qp_failures: control ticks on which the QP failed (last torques held).
        max_torque_ratio: largest ``|τ_i| / τ_max,i`` the QP asked for.
        tick_cost: mean wall-clock cost of building and solving one QP [s].
    """

    duration: float
    base_height: np.ndarray
    cm_drift: float
    fall_time: float | None
    qp_failures: int
    max_torque_ratio: float
    tick_cost: float


def stand(
    robot: Robot,
    duration: float,
    config: WbcConfig | None = None,
    gains: Gains = STAND_GAINS,
    control_period: float = 0.001,
) -> StandingRun:
    """Start a robot from its stance keyframe and hold it there for ``duration`` [s].

    Each control tick (``control_period`` [s], a multiple of the physics step): measure
    the CM, ask the QP for ``c̈`` from the PD law above (both soles in stance, the CM
    height held at its start), apply its torques until the next tick.

    Args:
        robot: the loaded robot (torque motors).
        duration: simulated time [s].
        config: the controller's settings (default: the home biped's).
        gains: the CM's PD gains (kp [1/s²], kd [1/s]).
        control_period: [s].

    Returns:
        What was measured.
    """
    model = robot.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(robot.description.stance).id)
    mujoco.mj_forward(model, data)
    index = biped_index(robot)
    sensor = Sensor(model, index)
    controller = WholeBodyController(model, index, config or WbcConfig())
    start = sensor.measure(data)
    target, height = start.com[:2].copy(), float(start.com[2])
    base0 = float(data.xpos[index.root_body][2])
    every = max(1, round(control_period / model.opt.timestep))
    steps = round(duration / model.opt.timestep)
    heights: list[float] = []
    drift, ratio, cost = 0.0, 0.0, 0.0
    fall_time: float | None = None
    for step in range(steps):
        mujoco.mj_step1(model, data)
        if step % every == 0:
            meas = sensor.measure(data)
            cm_acc = gains.kp * (target - meas.com[:2]) - gains.kd * meas.com_vel[:2]
            command = WbcCommand(FEET, cm_acc, height)
            problem = controller.build(data, command, meas.com, meas.com_vel)
            solution = controller.solve(problem)
            data.ctrl[:] = solution.tau
            ratio = max(ratio, solution.torque_ratio)
            cost += solution.build_time + solution.solve_time
            base = float(data.xpos[index.root_body][2])
            heights.append(base)
            drift = max(drift, float(np.linalg.norm(meas.com[:2] - target)))
            fallen = base < base0 - FALL_DROP or meas.other_contacts > 0
            if fall_time is None and fallen:
                fall_time = float(data.time)
        mujoco.mj_step2(model, data)
    ticks = max(1, len(heights))
    return StandingRun(
        duration=float(data.time),
        base_height=np.array(heights),
        cm_drift=drift,
        fall_time=fall_time,
        qp_failures=controller.fallbacks,
        max_torque_ratio=ratio,
        tick_cost=cost / ticks,
    )
