"""A plan's dynamically controllable (DC) network in exact ticks, and the windows it leaves.

A compiled plan with contingent links carries its DC network (Morris 2014, dispatchable
form; ``schemas/qcp-layout.md``, group ``temporal/contingent``): ordinary edges
``t_j − t_i ≤ w``, the contingent links ``A ⇒ C ∈ [l, u]`` (a link predicted ahead split
into ``A ⇒ P`` and ``P ⇒ C``, as :func:`chekhov_compile.dc.with_prediction` does), and
waits ``W`` "not before ``anchor + δ`` unless ``release`` has happened".
:func:`network_of` turns that into integer ticks of ``1 / ticks_per_second`` s, once, for
both its users:

- the dispatcher (:class:`chekhov_run.dispatch.contingency.ContingentWindows`), which
  propagates the events that happened over the network (:func:`tighten`);
- the artifact's reader (:meth:`chekhov_run.io.artifact.QualitativeControlPlan.dc_windows`,
  ``qsp-compile inspect``, ``qcp-run info``), which shows each event's window before any
  observation (:func:`dc_windows`).

**The window DC leaves an event** is where the event can happen in some run that follows
the network, whatever the world picks: the start at 0, every ordinary edge, every link's
range, and every wait ``t_W ≥ min(t_anchor + δ, t_release)``. It is often narrower than the
requirement window (the plan's constraints with each link read as a constraint ``[l, u]``):
in Hunsberger's precede case (``A ⇒ C ∈ [10, 20]``, ``C − B ∈ [2, 15]``) B must happen
before C is seen, so in ``[5, 8]`` s after A, where the requirements alone allow
``[0, 18]`` s. The bounds here are ones every such run keeps (the waits enter as the
lower bound ``min(lb_anchor + δ, lb_release)``); they may be wider than the tightest such
bounds where several waits interact, never narrower (``docs/dispatcher.md``: what the
tests check).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

__all__ = [
    "DCNetwork",
    "DCWindow",
    "NetworkLink",
    "WaitUntil",
    "dc_windows",
    "event_windows",
    "network_of",
    "tighten",
]

INF = math.inf

Bounds = list[tuple[float, float]]


class _Link(Protocol):
    """A contingent link as the artifact holds it (``io.artifact.ContingentLink``)."""

    @property
    def from_event(self) -> str: ...
    @property
    def to_event(self) -> str: ...
    @property
    def lo(self) -> float: ...
    @property
    def hi(self) -> float: ...
    @property
    def lead(self) -> float: ...
    @property
    def accuracy(self) -> float: ...
    @property
    def prediction(self) -> str | None: ...


class _Wait(Protocol):
    """A wait as the artifact holds it (``io.artifact.Wait``)."""

    @property
    def waiter(self) -> str: ...
    @property
    def anchor(self) -> str: ...
    @property
    def release(self) -> str: ...
    @property
    def delay_ticks(self) -> int: ...


class PlanNetwork(Protocol):
    """What :func:`network_of` reads of a compiled plan (a ``QualitativeControlPlan``)."""

    @property
    def events(self) -> list[str]: ...
    @property
    def ticks_per_second(self) -> int: ...
    @property
    def dc_events(self) -> tuple[str, ...]: ...
    @property
    def dc_edges(self) -> tuple[tuple[str, str, float], ...]: ...
    @property
    def contingent(self) -> Sequence[_Link]: ...
    @property
    def waits(self) -> Sequence[_Wait]: ...
    def window(self, from_event: str, to_event: str) -> tuple[float, float]: ...


@dataclass(frozen=True)
class NetworkLink:
    """A contingent link of the DC network, in ticks.

    Attributes:
        activation: index (in ``DCNetwork.names``) of the event that starts it.
        contingent: index of the event the world picks.
        lo: shortest duration [ticks].
        hi: longest duration [ticks].
        plan: the index in the plan's ``contingent`` it comes from.
        prediction: the index of its prediction event when this link is ``A ⇒ P``, else -1.
    """

    activation: int
    contingent: int
    lo: int  # [ticks]
    hi: int  # [ticks]
    plan: int
    prediction: int = -1


@dataclass(frozen=True)
class DCNetwork:
    """A plan's DC network in ticks, indexed.

    Attributes:
        names: the DC network's events: the plan's, then one prediction event per link
            predicted ahead.
        n: the number of plan events (``names[:n]``).
        tps: ticks per second.
        out: per event ``i``, its edges ``(j, w)``: ``t_j − t_i ≤ w`` [ticks].
        into: per event ``j``, the same edges ``(i, w)``.
        links: the links, a predicted one as its two halves (``A ⇒ P``, ``P ⇒ C``).
        waits: per waiter, its waits ``(anchor, release, delay)`` [ticks].
        lead: per plan link predicted ahead, its lead [ticks].
        accuracy: per plan link predicted ahead, the plan's accuracy [ticks].
        follow: per event, the events it must follow (a negative edge, a non-positive
            edge to a contingent event, a wait's anchor; of two simultaneous executable
            events the higher index follows the lower).
    """

    names: tuple[str, ...]
    n: int
    tps: int
    out: tuple[tuple[tuple[int, int], ...], ...]
    into: tuple[tuple[tuple[int, int], ...], ...]
    links: tuple[NetworkLink, ...]
    waits: tuple[tuple[tuple[int, int, int], ...], ...]
    lead: dict[int, int]
    accuracy: dict[int, int]
    follow: tuple[tuple[int, ...], ...]

    @property
    def contingent(self) -> frozenset[int]:
        """The events the world picks (the plan's contingent events, the predictions)."""
        return frozenset(link.contingent for link in self.links)

    def link_into(self) -> dict[int, NetworkLink]:
        """Return, per event the world picks, the link that finishes at it."""
        return {link.contingent: link for link in self.links}


def network_of(qcp: PlanNetwork) -> DCNetwork:
    """Return the DC network of a compiled plan with contingent links, in ticks.

    Durations are rounded to ticks as the compiler rounds them; a predicted link is split as
    :func:`chekhov_compile.dc.with_prediction` splits it (``A ⇒ P ∈ [l − L, u − L]``,
    ``P ⇒ C ∈ [L − a, L + a]``), then rounded.
    """
    tps = int(qcp.ticks_per_second)

    def ticks(t: float) -> int:
        return round(t * tps)

    names = tuple(qcp.dc_events)
    m = len(names)
    index = {name: k for k, name in enumerate(names)}
    out: list[list[tuple[int, int]]] = [[] for _ in range(m)]
    into: list[list[tuple[int, int]]] = [[] for _ in range(m)]
    for src, dst, w in qcp.dc_edges:
        i, j, wt = index[src], index[dst], ticks(w)
        out[i].append((j, wt))
        into[j].append((i, wt))
    links: list[NetworkLink] = []
    lead: dict[int, int] = {}
    accuracy: dict[int, int] = {}
    for k, link in enumerate(qcp.contingent):
        a, b = index[link.from_event], index[link.to_event]
        if link.prediction is None:
            links.append(NetworkLink(a, b, ticks(link.lo), ticks(link.hi), k))
            continue
        p = index[link.prediction]
        ahead, acc = link.lead, link.accuracy
        links.append(NetworkLink(a, p, ticks(link.lo - ahead), ticks(link.hi - ahead), k, p))
        links.append(NetworkLink(p, b, ticks(ahead - acc), ticks(ahead + acc), k))
        lead[k], accuracy[k] = ticks(ahead), ticks(acc)
    contingent = {link.contingent for link in links}
    waits: list[list[tuple[int, int, int]]] = [[] for _ in range(m)]
    for wait in qcp.waits:
        waits[index[wait.waiter]].append(
            (index[wait.anchor], index[wait.release], int(wait.delay_ticks))
        )
    follow: list[set[int]] = [set() for _ in range(m)]
    zero: set[tuple[int, int]] = set()
    for i in range(m):
        for j, w in out[i]:
            if w < 0 or (w == 0 and j in contingent):
                follow[i].add(j)  # t_j <= t_i + w: i comes after j
            elif w == 0:
                zero.add((i, j))
        for anchor, _, _ in waits[i]:
            follow[i].add(anchor)
    for i, j in zero:
        # Simultaneous executable events: the higher index follows the lower (as
        # EventWindows does for a rigid component).
        if j < i and (j, i) in zero:
            follow[i].add(j)
    return DCNetwork(
        names=names,
        n=len(qcp.events),
        tps=tps,
        out=tuple(tuple(e) for e in out),
        into=tuple(tuple(e) for e in into),
        links=tuple(links),
        waits=tuple(tuple(w) for w in waits),
        lead=lead,
        accuracy=accuracy,
        follow=tuple(tuple(sorted(s)) for s in follow),
    )


def tighten(
    out: Sequence[Sequence[tuple[int, int]]], lb: list[float], ub: list[float]
) -> Bounds | None:
    """Propagate absolute bounds [ticks] over edges ``out`` (Bellman-Ford); in place.

    Each edge ``i → j: w`` (``t_j ≤ t_i + w``) lowers ``ub[j]`` to ``ub[i] + w`` and raises
    ``lb[i]`` to ``lb[j] − w``, until nothing moves.

    Returns:
        The bounds ``(lb, ub)`` per event, or None when they cross (no time fits) or keep
        moving (a negative cycle).
    """
    m = len(out)
    for _ in range(m + 1):
        changed = False
        for i in range(m):
            for j, w in out[i]:
                if ub[i] + w < ub[j]:
                    ub[j] = ub[i] + w
                    changed = True
                if lb[j] - w > lb[i]:
                    lb[i] = lb[j] - w
                    changed = True
        if any(lb[k] > ub[k] for k in range(m)):
            return None
        if not changed:
            return list(zip(lb, ub, strict=True))
    return None


@dataclass(frozen=True)
class WaitUntil:
    """One wait of an event, in absolute time when its anchor's time is known.

    Attributes:
        release: the event whose occurrence ends the wait (contingent, or a prediction).
        anchor: the event the wait counts from.
        delay: the wait after ``anchor`` [s].
        until: ``anchor + delay`` [s] after the plan's start, when ``anchor``'s time is
            fixed before any observation (its DC window one instant); else NaN.
    """

    release: str
    anchor: str
    delay: float  # [s]
    until: float  # [s], NaN: anchor not fixed

    def describe(self) -> str:
        """``waits for ball_arrives or until 1.8 s`` (or ``until launch + 1.3 s``)."""
        if math.isnan(self.until):
            return f"waits for {self.release} or until {self.anchor} + {self.delay:.6g} s"
        return f"waits for {self.release} or until {self.until + 0.0:.6g} s"


@dataclass(frozen=True)
class DCWindow:
    """An event's window before any observation, relative to the plan's start [s].

    Attributes:
        requirement: ``(lo, hi)`` the plan's constraints allow, each contingent link read
            as a constraint (the STN projection; ``QualitativeControlPlan.window``).
        dc: ``(lo, hi)`` where the event can happen when the plan is dispatched on its DC
            network (:mod:`chekhov_run.core.dcnetwork`); the requirement window for a plan
            without contingent links.
        contingent: the world picks when it happens.
        waits: its waits (an executable event only).
    """

    requirement: tuple[float, float]
    dc: tuple[float, float]
    contingent: bool = False
    waits: tuple[WaitUntil, ...] = ()


def dc_windows(net: DCNetwork) -> Bounds | None:
    """Return each DC event's window [ticks] before any observation, the start at 0.

    The start (``names[0]``) happens at 0, nothing before it; then every ordinary edge,
    every link as its range ``[l, u]`` after its activation and every wait as
    ``lb_W ≥ min(lb_anchor + δ, lb_release)``, propagated to a fixpoint.

    Returns:
        ``(lb, ub)`` per event of ``net.names``, or None when no time fits (a network that
        is not DC).
    """
    m = len(net.names)
    out = [list(edges) for edges in net.out]
    for link in net.links:
        out[link.activation].append((link.contingent, link.hi))
        out[link.contingent].append((link.activation, -link.lo))
    lb: list[float] = [0.0] * m
    ub: list[float] = [INF] * m
    ub[0] = 0.0
    waits = [(w, a, r, d) for w in range(m) for a, r, d in net.waits[w]]
    for _ in range(len(waits) + 2):
        bounds = tighten(out, lb, ub)
        if bounds is None:
            return None
        moved = False
        for w, anchor, release, delay in waits:
            floor = min(lb[anchor] + delay, lb[release])
            if floor > lb[w]:
                lb[w] = floor
                moved = True
        if not moved:
            return bounds
    return tighten(out, lb, ub)  # every bound so far holds; more passes would only tighten


def event_windows(qcp: PlanNetwork) -> dict[str, DCWindow] | None:
    """Return every plan event's :class:`DCWindow` [s], in event order.

    None when the plan's DC network leaves no time to some event (a damaged file: the
    compiler stores only DC networks).
    """
    start = qcp.events[0]
    requirement = {e: _plus_zero(qcp.window(start, e)) for e in qcp.events}
    if not qcp.contingent:
        return {e: DCWindow(requirement[e], requirement[e]) for e in qcp.events}
    net = network_of(qcp)
    bounds = dc_windows(net)
    if bounds is None:
        return None

    def seconds(t: float) -> float:
        return t / net.tps if math.isfinite(t) else t

    contingent = net.contingent
    windows: dict[str, DCWindow] = {}
    for i, name in enumerate(qcp.events):
        waits = []
        for anchor, release, delay in net.waits[i]:
            lo, hi = bounds[anchor]
            until = seconds(lo + delay) if lo == hi else math.nan
            waits.append(WaitUntil(net.names[release], net.names[anchor], delay / net.tps, until))
        lo, hi = bounds[i]
        windows[name] = DCWindow(
            requirement[name], (seconds(lo), seconds(hi)), i in contingent, tuple(waits)
        )
    return windows


def _plus_zero(window: tuple[float, float]) -> tuple[float, float]:
    """``window`` with ``-0.0`` made ``0.0``."""
    return window[0] + 0.0, window[1] + 0.0
