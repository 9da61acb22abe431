"""Could the plan still succeed right after a jump? The exact answer stepwise sections give.

A stepwise section ``S_k`` holds exactly the states from which some sequence of ``k``
admissible setpoints reaches the tube's goal (DESIGN.md §4b; checked against an LP over
setpoint sequences in ``tests/test_viable.py``). So right after a jump, the jumped
system's running activity can still finish — at some time its event's window allows, in
some tube — iff its state lies in one of those sections. When it cannot, no executor can
save the run: that share of runs bounds every executor's success rate from above (the
bound ignores the other activities finishing at the same event, so it is optimistic).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from chekhov_run.core.timing import candidate_ticks
from chekhov_run.dispatch.config import PRESETS
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.ideal import IdealPlant

__all__ = ["viable_after"]


class _Verdict(Exception):  # noqa: N818 - a control-flow signal, not an error
    """Stops the run once the jump has been judged."""

    def __init__(self, viable: bool) -> None:
        self.viable = viable


def viable_after(
    qcp: QualitativeControlPlan, start: Mapping[str, tuple[float, float]], jump: StateJump
) -> bool | None:
    """Whether the jumped activity can still finish in some section right after ``jump``.

    Runs the re-timing dispatcher (greedy firing) from ``start`` up to the jump's tick,
    applies it, and looks at the jumped system's running activity: its state against
    every tube's section for every finish tick its event's window still allows.

    Args:
        qcp: the plan, compiled with stepwise sections.
        start: the ideal plant's start state per system.
        jump: the disturbance.

    Returns:
        True / False, or None when the artifact's sections are not stepwise (constant
        sections are not exact: a state outside them may still be saved) or no activity
        drives the system at the jump.
    """
    if qcp.tube_kind != "stepwise":
        return None
    d = Dispatcher(qcp, IdealPlant(start), PRESETS["greedy"])

    def judge(dispatcher: Dispatcher) -> None:
        if dispatcher.now + 1e-9 < jump.time:
            return
        dispatcher.disturb(jump.system, jump.dy, jump.dyd)
        name = dispatcher.driver.get(jump.system)
        if name is None:
            raise _Verdict(True)
        r = dispatcher.running(name)
        a = r.plan
        window = dispatcher.windows.window(dispatcher.index[a.finish])
        # From this very tick (the event may still fire now) to the sections' end.
        ticks = candidate_ticks(dispatcher.tick - 1, window, a.n_steps, dispatcher.dt)
        steps = ticks - dispatcher.tick
        steps = steps[(steps >= 0) & (steps <= a.n_steps)]
        if not len(steps):
            raise _Verdict(False)
        margins = r.sections.margins(dispatcher.state(jump.system), steps)  # (tubes, n)
        raise _Verdict(bool(np.max(margins) >= -dispatcher.config.tolerance))

    try:
        d.run(before_tick=judge)
    except _Verdict as verdict:
        return verdict.viable
    return None  # the run ended before the jump
