"""The dispatcher's options in one frozen value, with the presets the CLI and campaigns use."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

from chekhov_run.core.solvers import CLOSED_FORM, DEFAULT_SOLVER, GOAL_MARGIN
from chekhov_run.exceptions import DispatchError

__all__ = [
    "CLOSED_FORM",
    "DEFAULT_SOLVER",
    "GOAL_MARGIN",
    "PRESETS",
    "DispatchConfig",
    "Fire",
    "Resolve",
]

#: When an event whose activities are all inside their goals fires: as soon as that holds
#: (``greedy``), or not before its target time, where the setpoint QP aimed (``target``).
Fire = Literal["greedy", "target"]
#: When the setpoint QP is solved again: when the predicted end state leaves the goal (the
#: paper's rule), or at every tick.
Resolve = Literal["on_exit", "every_tick"]

# DEFAULT_SOLVER, CLOSED_FORM and GOAL_MARGIN: :mod:`chekhov_run.core.solvers`, re-exported.


@dataclass(frozen=True)
class DispatchConfig:
    """How the dispatcher fires events, re-times them and solves setpoints.

    Attributes:
        fire: ``greedy`` (an event fires as soon as every finishing activity is in its
            goal) or ``target`` (not before its target time unless forced; the handover
            then happens where the QP aimed, as deep in the goal as the setpoints allow).
        resolve: ``on_exit`` or ``every_tick`` (see :data:`Resolve`).
        retime: when a state leaves its section, look for another finish time (beyond
            the paper); False aborts there, as the paper's dispatcher does (a baseline).
        solver: how the paper's constant setpoint is found: :data:`CLOSED_FORM` (exact,
            no solver) or a qpsolvers backend name (``daqp``, ``quadprog``, ...) for the
            QP of :mod:`chekhov_run.core.setpoint`.
        tolerance: slack of every containment test (sections, goals) [m]: float
            rounding, not model error.
        aim_margin: the QP aims this far inside the goal [m] (less when the goal is
            thinner), so that a handover does not sit on the successor's section edge.
        window_tolerance: slack of the event windows' bounds [s] (tick times are rounded).
        keep_margin: stepwise sections: the paper's setpoint is kept only while it leaves
            the next state at least this far inside its section [m, m/s]; otherwise the
            deepest input (0: whenever it is admissible). The paper's setpoint aims at
            the goal's edge when its centre is out of reach, and a handover state on a
            section's edge does not survive a real plant's model error.
        terminal_margin: ``target`` firing: an event no activity starts at (the plan's
            end) fires before its target as soon as every activity finishing there is
            this far inside its goal [m, m/s] (inf: never, every duration is the chosen
            one). There is no handover to protect there, and on a real plant waiting for
            the target only lets noise carry a settled state out again. Default inf;
            the biped's preset (:data:`PRESETS` ``biped``) uses 2 mm (why, measured:
            CHANGELOG.md, "History of measurements", biped walk campaigns, 8a08d2e).
        edge_ticks: an event's first target keeps this many ticks [Δ] from its window's
            ends when a tick there has at least half the best margin
            (:func:`chekhov_run.core.timing.choose_target`): an event fired at the end of its
            window leaves a successor no temporal slack. 0: the tick of the largest
            margin wherever it lies.
        tick_budget: the dispatcher's work a tick may take [s] before it counts as an
            overrun in the report; None: the control period. Overruns are counted, not
            acted on: on a simulated plant time does not stall, so the ticks stay on
            their ``n Δ`` grid whatever the work took.
    """

    fire: Fire = "greedy"
    resolve: Resolve = "on_exit"
    retime: bool = True
    solver: str = CLOSED_FORM
    tolerance: float = 1e-7  # [m]
    aim_margin: float = 1e-6  # [m]
    window_tolerance: float = 1e-9  # [s]
    keep_margin: float = 0.1  # [m, m/s]
    terminal_margin: float = math.inf  # [m, m/s]
    edge_ticks: int = 0  # [ticks]
    tick_budget: float | None = None  # [s]

    def __post_init__(self) -> None:
        if self.fire not in ("greedy", "target"):
            raise DispatchError(f"fire must be 'greedy' or 'target'; got {self.fire!r}")
        if self.resolve not in ("on_exit", "every_tick"):
            raise DispatchError(f"resolve must be 'on_exit' or 'every_tick'; got {self.resolve!r}")
        for name in ("tolerance", "aim_margin", "window_tolerance", "keep_margin"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise DispatchError(f"{name} must be finite and >= 0; got {value!r}")
        if not self.terminal_margin >= 0.0:  # inf allowed (off); NaN refused
            raise DispatchError(f"terminal_margin must be >= 0; got {self.terminal_margin!r}")
        if isinstance(self.edge_ticks, bool) or not (
            isinstance(self.edge_ticks, int) and self.edge_ticks >= 0
        ):
            raise DispatchError(f"edge_ticks must be an integer >= 0; got {self.edge_ticks!r}")
        budget = self.tick_budget
        if budget is not None and not (math.isfinite(budget) and budget > 0.0):
            raise DispatchError(f"tick_budget must be finite and > 0 [s]; got {budget!r}")

    @property
    def early_margin(self) -> float:
        """How far inside its goal a state must be to fire before the target [m] (inf: never)."""
        return -self.tolerance if self.fire == "greedy" else math.inf

    def but(self, **changes: object) -> DispatchConfig:
        """Return a copy with ``changes`` (``PRESETS["target"].but(retime=False)``)."""
        return replace(self, **changes)  # type: ignore[arg-type]


#: Named configurations: ``greedy`` (the ideal plant's default), ``target`` (a state on its
#: section's edge does not survive a real plant's handover), ``biped`` (``target``, the
#: plan's end fires once its states are 2 mm inside their goals, and a first target keeps
#: 2 ticks from its window's ends when it can) and ``paper`` (no
#: re-timing: the dispatcher of Hofmann & Williams, a baseline).
PRESETS: dict[str, DispatchConfig] = {
    "greedy": DispatchConfig(),
    "target": DispatchConfig(fire="target"),
    "biped": DispatchConfig(fire="target", terminal_margin=0.002, edge_ticks=2),
    "paper": DispatchConfig(retime=False),
}
