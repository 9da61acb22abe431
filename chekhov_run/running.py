"""One running activity as the dispatcher sees it: its sections, dynamics, tube and record."""

from __future__ import annotations

import math

import numpy as np

from chekhov_run import timing
from chekhov_run.artifact import ActivityPlan
from chekhov_run.geometry import Sections, halfplanes, margin
from chekhov_run.records import ActivityRecord
from chekhov_run.siso import transition

__all__ = ["RunningActivity"]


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
        self.v = 0.0  # kp·y_set + kd·yd_set in force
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
