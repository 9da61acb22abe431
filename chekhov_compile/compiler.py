"""The compile pipeline: a plan document in, a :class:`CompiledPlan` ready to be written out.

Contingent links (``contingent: true``) are checked for dynamic controllability
(:mod:`chekhov_compile.contingent`, Morris 2014); for consistency, the windows and the
flow tubes the rest of the pipeline treats each as its requirement ``[min, max]`` (the
STN projection), exactly as an ordinary constraint, so a plan without contingent links
compiles as it always did.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from chekhov_compile import footholds as fh
from chekhov_compile.contingent import Contingency, check_plan_controllability, plan_links
from chekhov_compile.exceptions import DynamicsError, InconsistentPlanError
from chekhov_compile.flowtubes.controllability import tube_shape
from chekhov_compile.flowtubes.tubes import (
    ActivityTubes,
    ProgressCallback,
    compile_tubes,
    dynamics_constraints,
)
from chekhov_compile.plan import PlanDocument, load_plan
from chekhov_compile.provenance import plan_model_sha256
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
        plan_model_sha256: the normalised plan's hash
            (:func:`chekhov_compile.provenance.plan_model_sha256`), for ``check --plan``.
        ticks_per_second: resolution of the temporal arithmetic [1/s].
        network: the compiled temporal network (APSP, rigid components, dispatchable
            graph), with the dynamics' duration constraints included.
        plan_network: the network of the plan's own constraints alone.
        activities: every activity's flow tubes and windows, in plan order.
        method: how the cross sections were computed: ``"exact"`` or ``"lp"``.
        tube_kind: which sections: ``"stepwise"`` (viable, a setpoint re-chosen every
            control period) or ``"constant"`` (the paper's, one constant setpoint).
        contingency: the contingent links and the dynamically controllable network with
            its waits; None when the plan has no contingent link.
        footholds: the foothold regions as compiled (after any shrink), in landing order;
            empty for a plan without footholds.
        frames: every activity's axis, frame and widening landing.
    """

    plan_name: str
    control_period: float
    plan_text: str
    plan_model_sha256: str
    ticks_per_second: int
    network: TemporalNetwork
    plan_network: TemporalNetwork
    activities: list[ActivityTubes]
    method: str = "exact"
    tube_kind: str = "stepwise"
    contingency: Contingency | None = None
    footholds: tuple[fh.CompiledFoothold, ...] = ()
    frames: fh.Frames | None = None

    def summary(self) -> str:
        """Return a one-line summary: events, dispatchable edges, activities, sections."""
        n = len(self.network.event_names)
        m = len(self.network.dispatchable_edges)
        text = f"{n} events, {m} dispatchable edges"
        if self.activities:
            sections = sum(r.tubes.n_sections for r in self.activities)
            shapes = {id(tube_shape(r.tubes)): tube_shape(r.tubes) for r in self.activities}
            stored = sum(base.n_sections for base in shapes.values())
            kind = "" if self.tube_kind == "constant" else f"{self.tube_kind} "
            text += (
                f", {len(self.activities)} activities, {sections} {kind}{self.method} "
                f"cross sections ({stored} stored: {len(shapes)} tube shapes)"
            )
        if self.contingency is not None:
            links, waits = len(self.contingency.links), len(self.contingency.network.waits)
            text += (
                f", {links} contingent link{'' if links == 1 else 's'} (dynamically "
                f"controllable, {waits} wait{'' if waits == 1 else 's'})"
            )
        if self.footholds:
            shrunk = [f.note for f in self.footholds if f.note]
            text += f", {len(self.footholds)} foothold regions (Theorem 1 for every landing)"
            if shrunk:
                text += "; " + "; ".join(shrunk)
        return text


def plan_constraints(document: PlanDocument) -> list[TemporalConstraint]:
    """Return the plan's own temporal constraints, labelled the way the user wrote them.

    A contingent link is among them as its requirement ``[min, max]`` (the STN
    projection); ``constraints[k]`` is the k-th item, then ``0 <= t_e − t_start`` for
    every other event ``e`` (nothing happens before the plan starts), then one per
    activity (``0 <= t_finish − t_start``).
    """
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
    # The plan starts at its start event (time 0): no event comes before it. Without this
    # a plan could place an event earlier, which no executive can dispatch.
    for k, name in enumerate(plan.events[1:], start=1):
        constraints.append(
            TemporalConstraint(
                from_event=0,
                to_event=k,
                lo=0.0,
                hi=float("inf"),
                label=f"the plan's start ({plan.events[0]} -> {name}: no event before it)",
            )
        )
    # An activity takes time: its finish does not come before its start.
    for k, a in enumerate(plan.activities):
        constraints.append(
            TemporalConstraint(
                from_event=index[a.start],
                to_event=index[a.finish],
                lo=0.0,
                hi=float("inf"),
                label=f"activities[{k}] ({a.name}: {a.start} -> {a.finish})",
            )
        )
    return constraints


def compile_document(
    document: PlanDocument,
    *,
    method: str = "exact",
    tubes: str = "stepwise",
    progress: ProgressCallback | None = None,
) -> CompiledPlan:
    """Compile a validated plan document.

    Args:
        document: the loaded plan.
        method: ``"exact"`` cross sections (default) or ``"lp"`` (the paper's baseline,
            constant sections only).
        tubes: ``"stepwise"`` (default: viable sections, a setpoint re-chosen every
            control period) or ``"constant"`` (the paper's sections).
        progress: called with (round, chains done, chains in all) during the tube work.

    Raises:
        InconsistentPlanError: the plan's timing contradicts itself (or the dynamics').
        DynamicsError: the plant's dynamics cannot meet the plan.
        NotControllableError: the plan has contingent links and is not dynamically
            controllable (with the dynamics' windows, if not already without them).
    """
    plan = document.plan
    constraints = plan_constraints(document)
    plan_network = compile_network(list(plan.events), constraints)
    links = plan_links(plan)
    link_constraints = {link.constraint for link in links}
    requirements = [c for k, c in enumerate(constraints) if k not in link_constraints]
    if links and plan.activities:
        # Fail before the flow tubes when the plan's own timing is not controllable.
        check_plan_controllability(plan, links, requirements)
    frames = fh.plan_frames(plan)
    compiled_footholds: tuple[fh.CompiledFoothold, ...] = ()
    if plan.footholds:
        fh.check_order(document, plan_network)
        activities, network, compiled_footholds = _compile_regions(
            document, constraints, plan_network, frames, method, tubes, progress
        )
    else:
        activities, network = compile_tubes(
            plan, constraints, plan_network, method=method, kind=tubes, progress=progress
        )
    contingency = None
    if links:
        requirements += dynamics_constraints(activities)
        contingency = check_plan_controllability(plan, links, requirements)
    return CompiledPlan(
        plan_name=plan.name,
        control_period=float(plan.control_period),
        plan_text=document.text,
        plan_model_sha256=plan_model_sha256(plan),
        ticks_per_second=TICKS_PER_SECOND,
        network=network,
        plan_network=plan_network,
        activities=activities,
        method=method,
        tube_kind=tubes,
        contingency=contingency,
        footholds=compiled_footholds,
        frames=frames,
    )


def _compile_regions(
    document: PlanDocument,
    constraints: list[TemporalConstraint],
    plan_network: TemporalNetwork,
    frames: fh.Frames,
    method: str,
    tubes: str,
    progress: ProgressCallback | None,
) -> tuple[list[ActivityTubes], TemporalNetwork, tuple[fh.CompiledFoothold, ...]]:
    """Compile a plan with foothold regions, halving a region where Theorem 1 fails for it.

    Each round compiles the tubes with the goals widened by the current regions and
    proves Theorem 1 for every landing (:func:`chekhov_compile.footholds.prove`); a
    region that fails, or whose widened activity the dynamics or the network refuse, is
    halved along that axis (at most ``MAX_SHRINK_ROUNDS`` times), and said.

    Raises:
        DynamicsError, InconsistentPlanError: the plan fails with every region shrunk as
            far as the rounds go (the last round's error).
    """
    plan = document.plan
    asked = fh.asked_regions(plan)
    regions = asked.copy()
    notes = [""] * len(plan.footholds)
    names = [f.name for f in plan.footholds]
    for round_number in range(fh.MAX_SHRINK_ROUNDS + 1):
        try:
            activities, network = compile_tubes(
                plan,
                constraints,
                plan_network,
                method=method,
                kind=tubes,
                progress=progress,
                widening=fh.widening(frames, regions),
            )
        except (DynamicsError, InconsistentPlanError) as exc:
            if round_number == fh.MAX_SHRINK_ROUNDS:
                raise
            failures = _blame(exc, frames, len(names))
        else:
            failures = fh.prove(activities, frames, regions)
            if not failures:
                return activities, network, fh.compiled_footholds(plan, frames, regions, notes)
            if round_number == fh.MAX_SHRINK_ROUNDS:
                raise DynamicsError(
                    "Theorem 1 fails for some landing even with the regions shrunk "
                    f"{fh.MAX_SHRINK_ROUNDS} times: " + "; ".join(f.reason for f in failures)
                )
        regions, shrunk = fh.shrink(regions, asked, failures, names)
        for j, note in shrunk.items():
            notes[j] = note
    raise AssertionError("unreachable: the last round returns or raises")


def _blame(exc: Exception, frames: fh.Frames, count: int) -> list[fh.Failure]:
    """Return the regions to shrink for a compile error: the widened activity's, else all."""
    reason = " ".join(str(exc).split())
    activity = getattr(exc, "activity", None)
    j = frames.region_of.get(activity, -1) if isinstance(activity, str) else -1
    if j >= 0 and isinstance(activity, str):
        return [fh.Failure(j, frames.axis[activity], reason)]
    return [fh.Failure(j, axis, reason) for j in range(count) for axis in (0, 1)]


def compile_file(
    path: str | Path,
    *,
    method: str = "exact",
    tubes: str = "stepwise",
    progress: ProgressCallback | None = None,
) -> CompiledPlan:
    """Load, validate and compile the plan at ``path`` (see :func:`compile_document`).

    Raises:
        PlanError: the file is not a valid plan (the message gives file:line:col).
        InconsistentPlanError: the plan's timing contradicts itself.
    """
    return compile_document(load_plan(path), method=method, tubes=tubes, progress=progress)
