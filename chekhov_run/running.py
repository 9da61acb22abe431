"""One running activity as the dispatcher sees it: its sections, dynamics, tube and record."""

from __future__ import annotations

import math

import numpy as np

from chekhov_run import timing
from chekhov_run.artifact import ActivityPlan
from chekhov_run.config import CLOSED_FORM, GOAL_MARGIN, DispatchConfig
from chekhov_run.geometry import Sections, halfplanes, margin
from chekhov_run.records import ActivityRecord
from chekhov_run.siso import transition
from chekhov_run.steering import paper_input, split_input

__all__ = ["RunningActivity", "paper_setpoint"]


class RunningActivity:
    """The dispatcher's bookkeeping for one activity (mutable)."""

    def __init__(self, plan: ActivityPlan) -> None:
        self.plan = plan
        vertices, offsets = plan.packed_sections()
        self.sections = Sections(vertices, offsets, (plan.n_tubes, plan.n_steps + 1))
        phi, gamma = transition(plan.kp, plan.kd, plan.durations)
        self.phi = phi  # (K + 1, 2, 2)
        self.gamma = gamma  # (K + 1, 2)
        self.goals = [halfplanes(g) for g in plan.tube_goals]
        self.plan_goal = halfplanes(plan.goal)
        # Sections under a setpoint re-chosen every tick: the per-tick law steers them.
        self.stepwise = getattr(plan, "tube_kind", "constant") == "stepwise"
        # The fan-out: which successor durations each tube serves; None: no fan-out.
        self.fanout: timing.FanOut | None = None
        self.active = False
        self.done = False
        self.start_tick = -1
        self.finish_tick = -1
        self.tube = 0
        self.initial_tube = 0
        self.initial_steps = -1
        self.initial_margin = math.nan
        self.retimings = 0
        self.qp_solves = 0
        self.v = 0.0  # kp·y_set + kd·yd_set of the paper's constant setpoint (NaN: solve)
        self.v_applied = math.nan  # the input on the plant now (stepwise: may differ from v)
        self.start_state = (math.nan, math.nan)
        self.end_state = (math.nan, math.nan)

    def plan_goal_margin(self, x: np.ndarray) -> float:
        """Return the margin of ``x`` in the plan's goal region [m] (−inf: degenerate)."""
        return margin(*self.plan_goal, x)

    def goal_margin(self, x: np.ndarray) -> float:
        """Return the margin of ``x`` in the goal of the tube in force [m]."""
        return margin(*self.goals[self.tube], x)

    def record(self, dt: float) -> ActivityRecord:
        """Return what happened to the activity so far (times from ticks of ``dt`` [s])."""
        start = self.start_tick * dt if self.start_tick >= 0 else math.nan
        finish = self.finish_tick * dt if self.finish_tick >= 0 else math.nan
        return ActivityRecord(
            name=self.plan.name,
            system=self.plan.system,
            start_time=start,
            finish_time=finish,
            initial_duration=self.initial_steps * dt if self.initial_steps >= 0 else math.nan,
            duration=finish - start,
            tube=self.tube,
            initial_tube=self.initial_tube,
            initial_margin=self.initial_margin,
            retimings=self.retimings,
            qp_solves=self.qp_solves,
            start_state=self.start_state,
            end_state=self.end_state,
        )


def paper_setpoint(
    plan: ActivityPlan, tube: int, x: np.ndarray, remaining: float, config: DispatchConfig
) -> tuple[float, tuple[float, float]] | None:
    """Return the paper's constant setpoint (Fig. 9) for ``remaining`` seconds: ``(v, u)``.

    The prediction ``Φ(d) x + γ(d) v`` nearest the tube goal's centre, kept
    ``min(aim_margin, depth / 2)`` inside the goal when it can be, else on it; ``u =
    (y_set, yd_set)``. In closed form (:func:`chekhov_run.steering.paper_input`) or, with
    ``config.solver`` a qpsolvers backend, by the QP of :mod:`chekhov_run.setpoint`.

    Args:
        plan: the activity.
        tube: its tube in force.
        x: (2,) its state (y, y').
        remaining: time to its target [s].
        config: the dispatcher's options (``solver``, ``aim_margin``).

    Returns:
        ``(v, (y_set, yd_set))``, or None when no admissible setpoint reaches the goal.
    """
    goal = plan.tube_goals[tube]
    if config.solver != CLOSED_FORM:
        from chekhov_run.setpoint import aim_setpoint  # qpsolvers only when asked for

        choice = aim_setpoint(
            plan.kp,
            plan.kd,
            x,
            remaining,
            goal,
            plan.y_set_limits,
            plan.yd_set_limits,
            aim_margin=config.aim_margin,
            solver=config.solver,
        )
        if choice is None:
            return None
        return plan.kp * choice.y_set + plan.kd * choice.yd_set, (choice.y_set, choice.yd_set)
    normals, offsets = halfplanes(goal)
    centre = np.mean(goal, axis=0)
    aim = min(config.aim_margin, 0.5 * max(margin(normals, offsets, centre), 0.0))
    phi, gamma = transition(plan.kp, plan.kd, np.array([remaining]))
    v = paper_input(
        normals,
        offsets,
        centre,
        phi[0] @ x,
        gamma[0],
        plan.v_limits,
        _middle_input(plan),
        aims=(aim + GOAL_MARGIN, GOAL_MARGIN) if aim > 0.0 else (GOAL_MARGIN,),
    )
    if v is None:
        return None
    return v, split_input(v, plan.kp, plan.kd, plan.y_set_limits, plan.yd_set_limits)


def _middle_input(plan: ActivityPlan) -> float:
    """``v`` of the setpoint box's middle (fixed setpoints at their value; zero gains 0)."""
    gains = (plan.kp, plan.kd)
    lo = (plan.y_set_limits[0], plan.yd_set_limits[0])
    hi = (plan.y_set_limits[1], plan.yd_set_limits[1])
    return sum(gains[i] * 0.5 * (lo[i] + hi[i]) for i in (0, 1) if gains[i] != 0.0)
