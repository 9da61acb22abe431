"""The compile pipeline: a plan document in, a :class:`CompiledPlan` ready to be written out."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from chekhov_compile.plan import PlanDocument, load_plan
from chekhov_compile.temporal import (
    TICKS_PER_SECOND,
    TemporalConstraint,
    TemporalNetwork,
    compile_network,
)


@dataclass(frozen=True)
class CompiledPlan:
    """Everything the artifact holds, in memory.

    Attributes:
        plan_name: the plan's ``name``.
        control_period: dispatcher tick Δ [s].
        plan_text: the source YAML text.
        ticks_per_second: resolution of the temporal arithmetic [1/s].
        network: the compiled temporal network (APSP, rigid components, dispatchable graph).
    """

    plan_name: str
    control_period: float
    plan_text: str
    ticks_per_second: int
    network: TemporalNetwork

    def summary(self) -> str:
        """Return a one-line summary: events and dispatchable edges."""
        n = len(self.network.event_names)
        m = len(self.network.dispatchable_edges)
        return f"{n} events, {m} dispatchable edges"


def plan_constraints(document: PlanDocument) -> list[TemporalConstraint]:
    """Return the plan's own temporal constraints, labelled the way the user wrote them."""
    plan = document.plan
    index = {name: i for i, name in enumerate(plan.events)}
    constraints = []
    for k, c in enumerate(plan.constraints):
        constraints.append(
            TemporalConstraint(
                from_event=index[c.from_event],
                to_event=index[c.to_event],
                lo=float(c.min),
                hi=float(c.max),
                label=f"constraints[{k}] ({c.from_event} -> {c.to_event})",
            )
        )
    return constraints


def compile_document(document: PlanDocument) -> CompiledPlan:
    """Compile a validated plan document.

    Raises:
        InconsistentPlanError: the plan's timing contradicts itself.
    """
    plan = document.plan
    network = compile_network(list(plan.events), plan_constraints(document))
    return CompiledPlan(
        plan_name=plan.name,
        control_period=float(plan.control_period),
        plan_text=document.text,
        ticks_per_second=TICKS_PER_SECOND,
        network=network,
    )


def compile_file(path: str | Path) -> CompiledPlan:
    """Load, validate and compile the plan at ``path``.

    Raises:
        PlanError: the file is not a valid plan (the message gives file:line:col).
        InconsistentPlanError: the plan's timing contradicts itself.
    """
    return compile_document(load_plan(path))
