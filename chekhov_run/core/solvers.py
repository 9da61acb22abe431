"""The setpoint solvers' names and the goal margin they share (no dependencies).

Below the dispatcher's options (:mod:`chekhov_run.dispatch.config` re-exports them), so
that :mod:`chekhov_run.core.setpoint` need not reach up into the dispatch layer.
"""

from __future__ import annotations

__all__ = ["CLOSED_FORM", "DEFAULT_SOLVER", "GOAL_MARGIN"]

#: The qpsolvers backend of the setpoint QP (DESIGN.md §6: ~10–20 µs a solve).
DEFAULT_SOLVER = "daqp"
#: The setpoint "solver" that needs none: the Fig. 9 QP solved exactly in closed form
#: (:func:`chekhov_run.core.steering.paper_input`), a few µs.
CLOSED_FORM = "closed_form"
#: [m, m/s] the paper's setpoint keeps its prediction this far inside the goal when it can.
GOAL_MARGIN = 1e-7
