"""A plan's contingent links, checked for dynamic controllability: the compile-side wiring of dc.

A constraint ``{from: A, to: B, min: l, max: u, contingent: true}`` is a contingent link
``A => B in [l, u]``: the world picks when ``B`` happens. :func:`plan_links` reads them
from a plan, :func:`check_plan_controllability` decides dynamic controllability with
:func:`chekhov_compile.dc.check_dynamic_controllability` (Morris 2014) after splitting
every observed link with :func:`chekhov_compile.dc.with_prediction`, and returns the
dispatchable network with its waits, which the artifact stores.

The requirements of the check are the plan's other constraints, the activities' "finish
not before start" and the dynamics' duration windows; the contingent constraints enter
as links only (with a prediction the world's range widens to ``[l - accuracy, u +
accuracy]``, so the requirement ``[l, u]`` would be a constraint no strategy can meet).
Everywhere else (consistency, windows, flow tubes) the compiler treats a contingent link
as its requirement ``[l, u]``, the network's STN projection.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from chekhov_compile.dc import (
    ContingentLink,
    DispatchableSTNU,
    check_dynamic_controllability,
    with_prediction,
)
from chekhov_compile.plan import Plan
from chekhov_compile.temporal import TemporalConstraint

__all__ = [
    "PREDICTION_SUFFIX",
    "Contingency",
    "PlanLink",
    "check_plan_controllability",
    "constraint_label",
    "plan_links",
    "prediction_name",
]

#: Appended to a contingent event's name to name its prediction, an event of the DC
#: network only. A space is not allowed in a plan's names, so it never clashes with one.
PREDICTION_SUFFIX = " (predicted)"


def prediction_name(event: str) -> str:
    """Return the name of the prediction event of the contingent event ``event``."""
    return event + PREDICTION_SUFFIX


def constraint_label(plan: Plan, k: int) -> str:
    """Return how messages name ``constraints[k]``: ``constraints[k] (from -> to)``."""
    c = plan.constraints[k]
    return f"constraints[{k}] ({c.from_event} -> {c.to_event})"


@dataclass(frozen=True)
class PlanLink:
    """A contingent link as the plan writes it.

    Attributes:
        constraint: its index in the plan's ``constraints``.
        activation: index of its ``from`` event.
        contingent: index of its ``to`` event, which the world schedules.
        lo: shortest duration ``min`` [s].
        hi: longest duration ``max`` [s].
        lead: how long before the predicted time the plant predicts ``to`` [s]; NaN when
            it is observed only when it happens.
        accuracy: the prediction's worst error [s]; NaN without a prediction.
        label: how messages name it, e.g. ``"constraints[1] (launch -> ball)"``.
    """

    constraint: int
    activation: int
    contingent: int
    lo: float  # [s]
    hi: float  # [s]
    lead: float  # [s], NaN: no prediction
    accuracy: float  # [s], NaN: no prediction
    label: str

    @property
    def observed_early(self) -> bool:
        """Whether the plant predicts the contingent event ahead of time."""
        return not math.isnan(self.lead)


@dataclass(frozen=True)
class Contingency:
    """A plan's contingent links and the dispatchable network the DC check returned.

    Attributes:
        links: the plan's contingent links, in plan order.
        network: the dynamically controllable network in dispatchable form. Its events
            are the plan's, in order, followed by one prediction event
            (:func:`prediction_name`) per link observed early, in link order; its links are
            ``links`` with each observed one split in two (``A => P`` in its place, ``P => B``
            appended), as :func:`chekhov_compile.dc.with_prediction` does.
        predictions: per link of ``links``, the index of its prediction event in
            ``network.event_names``, or -1.
        link_of: per link of ``network.links``, the index in ``links`` it comes from.
    """

    links: tuple[PlanLink, ...]
    network: DispatchableSTNU
    predictions: tuple[int, ...]
    link_of: tuple[int, ...]


def plan_links(plan: Plan) -> list[PlanLink]:
    """Return the plan's contingent links, in plan order."""
    index = plan.event_index()
    links = []
    for k, c in enumerate(plan.constraints):
        if not c.contingent:
            continue
        seen = c.observation
        links.append(
            PlanLink(
                constraint=k,
                activation=index[c.from_event],
                contingent=index[c.to_event],
                lo=float(c.min),
                hi=float(c.max),
                lead=math.nan if seen is None else float(seen.lead),
                accuracy=math.nan if seen is None else float(seen.accuracy),
                label=constraint_label(plan, k),
            )
        )
    return links


def check_plan_controllability(
    plan: Plan,
    links: Sequence[PlanLink],
    requirements: Sequence[TemporalConstraint],
) -> Contingency:
    """Decide whether the plan is dynamically controllable; return its network with waits.

    Args:
        plan: the validated plan (its events).
        links: its contingent links (:func:`plan_links`).
        requirements: every other constraint, labelled as messages should name it: the
            plan's non-contingent constraints, the activities' order, the dynamics'.

    Returns:
        The links and the dispatchable network (Morris 2014, dispatchable variant).

    Raises:
        NotControllableError: no strategy meets the requirements whatever the world picks;
            the message names the plan's constraints and links on the cycle.
    """
    names: list[str] = list(plan.events)
    constraints = list(requirements)
    dc_links = [
        ContingentLink(link.activation, link.contingent, link.lo, link.hi, link.label)
        for link in links
    ]
    link_of = list(range(len(links)))
    predictions = [-1] * len(links)
    for k, link in enumerate(links):
        if not link.observed_early:
            continue
        # Plan validation keeps 0 < accuracy <= lead <= lo and every split link at least
        # one tick wide, so with_prediction's ValueError cannot happen here.
        names, constraints, dc_links = with_prediction(
            names,
            constraints,
            dc_links,
            k,
            lead=link.lead,
            accuracy=link.accuracy,
            name=prediction_name(plan.events[link.contingent]),
        )
        predictions[k] = len(names) - 1
        link_of.append(k)
    network = check_dynamic_controllability(names, constraints, dc_links)
    return Contingency(
        links=tuple(links),
        network=network,
        predictions=tuple(predictions),
        link_of=tuple(link_of),
    )
