"""Dynamic controllability of temporal networks with contingent links (STNUs), in integer ticks.

A contingent link ``A => C in [l, u]`` (``0 <= l < u < inf``) lets the world choose when
``C`` happens, between ``l`` and ``u`` after ``A``; the executive only observes it. A Simple
Temporal Network with Uncertainty (STNU) is *dynamically controllable* (DC) if some
execution strategy that sees the past, never the future, meets every requirement
constraint ``lo <= t_j - t_i <= hi`` whatever the contingent durations turn out to be.

**Algorithm.** Morris's cubic DC check (P. Morris, "Dynamic controllability and
dispatchability relationships", CPAIOR 2014, LNCS 8451) in its *dispatchable* variant, the
one CSTNU-Tool calls ``Morris2014Dispatchable``: besides deciding DC it inserts the edges it
derives, so that for a DC network the result is a dispatchable extended STNU (ordinary
edges plus waits; every STN projection is dispatchable). It works on the labelled distance
graph (LDG): a requirement gives ordinary edges ``i -> j: hi`` and ``j -> i: -lo``; a link
``A => C in [l, u]`` gives the lower-case edge ``A -> C: c:l`` and the upper-case edge
``C -> A: C:-u``. Morris (2006) showed that an STNU is DC iff its LDG has no
*semi-reducible negative cycle*: one that the reduction rules

- no case: ``X -a-> Y -b-> Z`` gives ``X -(a+b)-> Z``;
- upper case: ``X -a-> Y -C:b-> A`` gives ``X -C:(a+b)-> A`` (a *wait*);
- lower case: ``A -c:l-> C -b-> Z`` with ``b < 0`` gives ``A -(l+b)-> Z``;
- cross case: ``A -c:l-> C -D:b-> Z`` with ``b < 0``, ``D != C`` gives ``A -D:(l+b)-> Z``;
- label removal: ``X -C:b-> A`` with ``b >= -l`` gives ``X -b-> A``

turn into a negative cycle without lower-case edges. Morris 2014 finds one by
backpropagation: for each *negative node* ``X`` (one with a negative ordinary or an
upper-case edge coming in), a Dijkstra search backwards from ``X`` over non-negative edges,
seeded with ``X``'s negative incoming edges, applies all five rules at once: prepending a
non-negative ordinary edge is the no-case or upper-case rule, prepending a lower-case edge
to a negative suffix (its *moat*) is the lower-case or cross-case rule, and a distance that
reaches ``>= 0`` (or ``>= -l`` under the label ``C``) is label removal. A negative node met
on the way at negative distance is processed first, recursively, so that the non-negative
edges it generates are in place; meeting a node whose processing is still under way closes
a semi-reducible negative cycle, and the network is not DC. A lower-case edge is
*unsuitable* when the search started from its own link's upper-case edge (a contingent
duration cannot be its own moat). Without normal form a node can carry several kinds of
negative incoming edges, so each negative node ``X`` runs one upper-case pass per link it
activates, then one ordinary pass, as in CSTNU-Tool's dispatchable variant:

- upper-case pass for link ``c``, seeded with ``C_c -> X: C:-u_c``. A node ``U`` settled
  at distance ``d``: ``d >= 0`` gives the ordinary edge ``U -> X: d`` (upper case + label
  removal), not extended; ``-l_c <= d < 0`` gives the ordinary negative edge ``U -> X: d``
  (label removal), not extended (the ordinary pass takes it as a seed); ``d < -l_c`` gives
  the wait ``U -> X: C:d`` ("``U`` waits until ``X + (-d)`` unless ``C`` has happened"),
  extended, with ``c``'s own lower-case edge unsuitable.
- ordinary pass, seeded with every negative ordinary edge into ``X`` (including those just
  inserted): ``U`` at ``d`` gives the ordinary edge ``U -> X: d``; extended when ``d < 0``.

**Complexity.** At most ``n + k`` passes (``k`` links), each a Dijkstra search over the
edges into the settled nodes; with the at most ``n (n + k)`` inserted edges this is
``O((n + k)(m + n^2 + n log n)) = O(n m + n^3)`` for ``k <= n`` (Morris 2014: ``O(n^3)``).
The searches stay local in practice: one stops where a path's distance turns non-negative.

**Semantics.** The LDG characterization is that of Morris (2006): an executable event may
happen at the very instant it observes a contingent event (a wait "until ``A + w`` unless
``C`` has happened" releases its event at ``t_C``). An executive that reacts one control
period ``Δ`` later needs ``Δ`` of slack wherever the plan relies on that.

**Early observation.** :func:`with_prediction` splits a link whose finish is predicted
ahead of time (a ball's arrival from its measured speed): see its docstring for the rule.

Times are integer ticks of 1 / ``TICKS_PER_SECOND`` s (:mod:`chekhov_compile.stn`),
held in Python ints: every comparison is exact. :class:`ContingentLink` is defined in
:mod:`chekhov_compile.stn` (shared with the errors that name it) and importable from here.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import NoReturn

from chekhov_compile.exceptions import NotControllableError
from chekhov_compile.stn import (
    LOWER,
    TICKS_PER_SECOND,
    UPPER,
    ContingentLink,
    TemporalConstraint,
    format_ticks,
    seconds_to_ticks,
)

__all__ = [
    "ContingentLink",
    "DispatchableSTNU",
    "Wait",
    "check_dynamic_controllability",
    "with_prediction",
]

# Edge kinds of the labelled distance graph.
_ORDINARY = 0
_LOWER_CASE = 1
_UPPER_CASE = 2

# Where an edge came from: a requirement bound, a contingent link, or a derivation.
_FROM_REQUIREMENT = 0
_FROM_LINK = 1
_DERIVED = 2

# Processing status of a negative node.
_UNVISITED = 0
_ACTIVE = 1
_DONE = 2


@dataclass(frozen=True)
class Wait:
    """``waiter`` may not happen before ``activation + delay`` unless ``contingent`` has.

    The upper-case edge ``waiter -> activation: C:-delay`` of the labelled distance graph.

    Attributes:
        waiter: index of the executable event that waits.
        activation: index of the link's activation event.
        contingent: index of the link's contingent event.
        link: index of the link in :attr:`DispatchableSTNU.links`.
        delay_ticks: the wait after the activation [ticks], ``> lo`` of the link.
    """

    waiter: int
    activation: int
    contingent: int
    link: int
    delay_ticks: int


@dataclass(frozen=True, eq=False)
class DispatchableSTNU:
    """A dynamically controllable network in dispatchable form: ordinary edges and waits.

    Attributes:
        event_names: the events, in index order.
        links: the contingent links, as given.
        link_ticks: ``(lo, hi)`` of each link [ticks].
        edges: ``(i, j, weight)`` meaning ``t_j - t_i <= weight`` [ticks], sorted: the
            requirement edges and every edge the check derived (tightest per pair).
        waits: the waits not already implied by a parallel ordinary edge, sorted.
        timings: wall-clock time of each stage [s].
    """

    event_names: tuple[str, ...]
    links: tuple[ContingentLink, ...]
    link_ticks: tuple[tuple[int, int], ...]
    edges: tuple[tuple[int, int, int], ...]
    waits: tuple[Wait, ...]
    timings: Mapping[str, float] = field(default_factory=dict)

    @property
    def num_events(self) -> int:
        """Number of events ``n``."""
        return len(self.event_names)

    @property
    def contingent_events(self) -> frozenset[int]:
        """Indices of the events the world schedules."""
        return frozenset(link.contingent for link in self.links)

    def describe(self, max_edges: int | None = 20) -> str:
        """Return the network in words: its links, its waits, then its edges.

        Args:
            max_edges: list at most this many ordinary edges (None: all).

        Returns:
            Several lines of text, times in seconds.
        """
        names = self.event_names
        lines = [
            f"dynamically controllable: {self.num_events} events "
            f"({len(self.contingent_events)} contingent), {len(self.links)} contingent "
            f"links, {len(self.edges)} edges, {len(self.waits)} waits"
        ]
        for link, (lo, hi) in zip(self.links, self.link_ticks, strict=True):
            lines.append(
                f"  contingent: {names[link.contingent]} happens {format_ticks(lo)} to "
                f"{format_ticks(hi)} s after {names[link.activation]} ({link.label})"
            )
        for w in self.waits:
            lines.append(
                f"  wait: {names[w.waiter]} waits until {names[w.activation]} + "
                f"{format_ticks(w.delay_ticks)} s unless {names[w.contingent]} has happened"
            )
        shown = self.edges if max_edges is None else self.edges[:max_edges]
        for i, j, weight in shown:
            lines.append(f"  edge: t({names[j]}) - t({names[i]}) <= {format_ticks(weight)} s")
        if len(shown) < len(self.edges):
            lines.append(f"  ... and {len(self.edges) - len(shown)} more edges")
        return "\n".join(lines)


def check_dynamic_controllability(
    event_names: Sequence[str],
    constraints: Sequence[TemporalConstraint],
    links: Sequence[ContingentLink],
) -> DispatchableSTNU:
    """Decide dynamic controllability and return the dispatchable network with its waits.

    Args:
        event_names: the events, in index order.
        constraints: requirements ``lo <= t(to_event) - t(from_event) <= hi`` [s]
            (``±inf`` allowed); parallel ones are intersected.
        links: contingent links ``activation => contingent in [lo, hi]`` [s].

    Returns:
        The dispatchable network (Morris 2014, dispatchable variant).

    Raises:
        NotControllableError: no strategy meets the constraints whatever the durations; the
            message and ``cycle`` name the constraints and links of a semi-reducible
            negative cycle.
        ValueError: malformed input: an unknown event, a NaN bound, ``lo = +inf`` or
            ``hi = -inf``, a link with ``lo < 0``, ``hi <= lo`` or ``hi = inf`` (in ticks),
            from an event to itself, an event that finishes two links, or links that form
            a cycle.
    """
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    names = tuple(event_names)
    link_ticks = _validate_links(len(names), links)
    graph = _Graph(len(names), constraints, links, link_ticks)
    timings["edges"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    graph.run()
    timings["dc"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    edges, waits = graph.output()
    timings["output"] = time.perf_counter() - t0
    return DispatchableSTNU(
        event_names=names,
        links=tuple(links),
        link_ticks=tuple(link_ticks),
        edges=tuple(edges),
        waits=tuple(waits),
        timings=timings,
    )


def with_prediction(
    event_names: Sequence[str],
    constraints: Sequence[TemporalConstraint],
    links: Sequence[ContingentLink],
    link: int,
    lead: float,
    accuracy: float,
    name: str | None = None,
) -> tuple[list[str], list[TemporalConstraint], list[ContingentLink]]:
    """Model a contingent event that is predicted ``lead`` ahead to within ``±accuracy``.

    The rule: a link ``A => B in [l, u]`` whose finish the plant predicts, ``L`` = ``lead``
    before the predicted time ``p`` and with ``|t_B - p| <= a`` (``accuracy``), becomes two
    links through a new observable contingent event ``P`` (the prediction, at ``p - L``):

        ``A => P in [l - L, u - L]``  and  ``P => B in [L - a, L + a]``.

    Every arrival the original link allows is still possible (``B - A`` now ranges over
    ``[l - a, u + a]``, a superset), so a DC verdict on the result is sound for the plant
    that keeps this promise. Needs ``0 < a <= L <= l``: the prediction comes no earlier
    than the activation and no later than the arrival.

    Args:
        event_names: the events.
        constraints: the requirements [s].
        links: the contingent links [s].
        link: index of the link whose finish is predicted.
        lead: ``L``, how long before the predicted arrival the prediction is available [s].
        accuracy: ``a``, the prediction's worst error [s].
        name: the prediction event's name (default ``"<B>.predicted"``).

    Returns:
        ``(event_names, constraints, links)`` with ``P`` appended as the last event and the
        link replaced, in place, by ``A => P``, with ``P => B`` appended after the others.

    Raises:
        ValueError: ``link`` is out of range, or the numbers break ``0 < a <= L <= l``, or
            ``name`` is taken.
    """
    if not 0 <= link < len(links):
        raise ValueError(f"link index {link} is out of range, expected 0..{len(links) - 1}")
    old = links[link]
    label = old.label
    if not (0 < accuracy <= lead <= old.lo):
        raise ValueError(
            f"{label}: a prediction needs 0 < accuracy <= lead <= the link's shortest "
            f"duration, got accuracy {accuracy} s, lead {lead} s, shortest {old.lo} s"
        )
    names = list(event_names)
    p_name = name if name is not None else f"{names[old.contingent]}.predicted"
    if p_name in names:
        raise ValueError(f"{label}: an event named {p_name!r} already exists")
    p = len(names)
    names.append(p_name)
    new_links = list(links)
    new_links[link] = ContingentLink(
        old.activation, p, old.lo - lead, old.hi - lead, f"{label} (predicted {lead} s ahead)"
    )
    new_links.append(
        ContingentLink(
            p,
            old.contingent,
            lead - accuracy,
            lead + accuracy,
            f"{label} (prediction ±{accuracy} s)",
        )
    )
    return names, list(constraints), new_links


# ---------------------------------------------------------------------------------------
# Input


def _validate_links(n: int, links: Sequence[ContingentLink]) -> list[tuple[int, int]]:
    """Check the links; return their ``(lo, hi)`` in ticks.

    Raises:
        ValueError: see :func:`check_dynamic_controllability`.
    """
    ticks: list[tuple[int, int]] = []
    finishes: dict[int, ContingentLink] = {}
    for link in links:
        for end in (link.activation, link.contingent):
            if not 0 <= end < n:
                raise ValueError(
                    f"{link.label}: event index {end} is out of range, expected 0..{n - 1}"
                )
        if link.activation == link.contingent:
            raise ValueError(f"{link.label}: a contingent link needs two different events")
        if any(math.isnan(b) or math.isinf(b) for b in (link.lo, link.hi)):
            raise ValueError(
                f"{link.label}: a contingent link needs finite bounds, got [{link.lo}, {link.hi}]"
            )
        lo, hi = seconds_to_ticks(link.lo), seconds_to_ticks(link.hi)
        assert isinstance(lo, int) and isinstance(hi, int)
        if not 0 <= lo < hi:
            raise ValueError(
                f"{link.label}: a contingent link needs 0 <= min < max (in "
                f"{TICKS_PER_SECOND} ticks/s), got [{link.lo}, {link.hi}] s"
            )
        if link.contingent in finishes:
            raise ValueError(
                f"{link.label}: its contingent event is already the finish of "
                f"{finishes[link.contingent].label}; an event can finish one link only"
            )
        finishes[link.contingent] = link
        ticks.append((lo, hi))
    # Following activations back from a contingent event must reach an executable one.
    for start in finishes:
        seen = {start}
        v = finishes[start].activation
        while v in finishes:
            if v in seen:
                raise ValueError(
                    f"{finishes[start].label}: contingent links form a cycle; each chain of "
                    "links must start at an event the executive schedules"
                )
            seen.add(v)
            v = finishes[v].activation
    return ticks


# ---------------------------------------------------------------------------------------
# The labelled distance graph and Morris's backpropagation


class _Graph:
    """The labelled distance graph, the edges derived so far, and the search state.

    Edges live in parallel lists indexed by edge id. A derived edge keeps the *path node*
    of its derivation: path nodes form linked lists ``(edge, next)`` that spell the path of
    edges the search followed, so a cycle can be expanded into the plan's own constraints.
    """

    def __init__(
        self,
        n: int,
        constraints: Sequence[TemporalConstraint],
        links: Sequence[ContingentLink],
        link_ticks: list[tuple[int, int]],
    ) -> None:
        self.n = n
        self.constraints = constraints
        self.links = links
        self.link_ticks = link_ticks
        self.src: list[int] = []
        self.dst: list[int] = []
        self.weight: list[int] = []
        self.kind: list[int] = []
        self.link_of: list[int] = []  # link index of a labelled edge, else -1
        self.origin: list[int] = []  # _FROM_REQUIREMENT, _FROM_LINK or _DERIVED
        self.tag: list[int] = []  # 2 * constraint + is_lower | link | path node
        self.alive: list[bool] = []  # False once a tighter parallel ordinary edge exists
        # Edges into each node that a search may prepend (non-negative ordinary and
        # lower-case), and the negative ordinary edges that seed its ordinary pass. A
        # negative edge found by an ordinary pass is output only: no later search uses it.
        self.extend_in: list[list[int]] = [[] for _ in range(n)]
        self.seeds: list[list[int]] = [[] for _ in range(n)]
        self.best: dict[tuple[int, int], int] = {}  # tightest ordinary edge per pair
        self.waits: dict[tuple[int, int], int] = {}  # (waiter, link) -> tightest delay d < -l
        self.path_edge: list[int] = []
        self.path_next: list[int] = []
        self.status = [_UNVISITED] * n
        self.trail: list[tuple[int, int]] = []  # (source, path node) of each open recursion
        self.activates: list[list[int]] = [[] for _ in range(n)]
        self.upper_edge: list[int] = []
        self.is_contingent = [False] * n
        for k, c in enumerate(constraints):
            self._add_requirement(k, c)
        for i, (link, (lo, hi)) in enumerate(zip(links, link_ticks, strict=True)):
            self.activates[link.activation].append(i)
            self.is_contingent[link.contingent] = True
            self._new_edge(link.activation, link.contingent, lo, _LOWER_CASE, i, _FROM_LINK, i)
            e = self._new_edge(link.contingent, link.activation, -hi, _UPPER_CASE, i, _FROM_LINK, i)
            self.upper_edge.append(e)
        self.negative = [
            bool(self.activates[v]) or any(self.alive[e] for e in self.seeds[v]) for v in range(n)
        ]

    # -- edges

    def _new_edge(self, u: int, v: int, w: int, kind: int, link: int, origin: int, tag: int) -> int:
        e = len(self.src)
        self.src.append(u)
        self.dst.append(v)
        self.weight.append(w)
        self.kind.append(kind)
        self.link_of.append(link)
        self.origin.append(origin)
        self.tag.append(tag)
        self.alive.append(True)
        if kind == _LOWER_CASE or (kind == _ORDINARY and w >= 0):
            self.extend_in[v].append(e)
        return e

    def _add_requirement(self, k: int, c: TemporalConstraint) -> None:
        for end in (c.from_event, c.to_event):
            if not 0 <= end < self.n:
                raise ValueError(
                    f"{c.label}: event index {end} is out of range, expected 0..{self.n - 1}"
                )
        if math.isnan(c.lo) or math.isnan(c.hi):
            raise ValueError(f"{c.label}: bounds must be numbers, got [{c.lo}, {c.hi}]")
        if c.lo == math.inf or c.hi == -math.inf:
            raise ValueError(f"{c.label}: expected lo < +inf and hi > -inf, got [{c.lo}, {c.hi}]")
        lo, hi = seconds_to_ticks(c.lo), seconds_to_ticks(c.hi)
        if c.from_event == c.to_event:
            # t_i - t_i = 0 must lie in [lo, hi]; the constraint adds no edge otherwise.
            if isinstance(hi, int) and hi < 0:
                self._raise([(c, UPPER, hi)], -hi)
            if isinstance(lo, int) and lo > 0:
                self._raise([(c, LOWER, lo)], lo)
            return
        if isinstance(hi, int):
            self._add_ordinary(c.from_event, c.to_event, hi, _FROM_REQUIREMENT, 2 * k)
        if isinstance(lo, int):
            self._add_ordinary(c.to_event, c.from_event, -lo, _FROM_REQUIREMENT, 2 * k + 1)

    def _add_ordinary(
        self, u: int, v: int, w: int, origin: int, tag: int, seed: bool = True
    ) -> None:
        """Record the ordinary edge ``u -> v: w`` if it is tighter than the current one."""
        if u == v:
            return  # a non-negative self-loop says nothing; a negative one is caught earlier
        old = self.best.get((u, v))
        if old is None or w < self.weight[old]:
            if old is not None:
                self.alive[old] = False
            e = self._new_edge(u, v, w, _ORDINARY, -1, origin, tag)
            self.best[(u, v)] = e
            if w < 0 and seed:
                self.seeds[v].append(e)

    def _new_path_node(self, edge: int, nxt: int) -> int:
        self.path_edge.append(edge)
        self.path_next.append(nxt)
        return len(self.path_edge) - 1

    # -- the search

    def run(self) -> None:
        """Process every negative node (Morris 2014's ``determineDC``).

        Recursion is an explicit stack of generators, so deep chains of negative nodes do
        not hit Python's recursion limit.

        Raises:
            NotControllableError: a semi-reducible negative cycle was found.
        """
        for root in range(self.n):
            if not self.negative[root] or self.status[root] != _UNVISITED:
                continue
            self.status[root] = _ACTIVE
            stack: list[tuple[int, Iterator[int]]] = [(root, self._process(root))]
            while stack:
                source, frame = stack[-1]
                u = next(frame, None)
                if u is None:
                    self.status[source] = _DONE
                    stack.pop()
                elif self.status[u] == _ACTIVE:
                    self._raise_cycle(u)
                else:
                    self.status[u] = _ACTIVE
                    stack.append((u, self._process(u)))

    def _process(self, x: int) -> Iterator[int]:
        """Every pass of ``x``; yields each negative node that must be processed first."""
        for c in self.activates[x]:
            yield from self._pass(x, c)
        yield from self._pass(x, None)

    def _pass(self, x: int, label: int | None) -> Iterator[int]:
        """One backward Dijkstra search to ``x``: upper-case for link ``label``, or ordinary."""
        dist: dict[int, int] = {}  # tentative distance to ``x``
        via: dict[int, int] = {}  # node -> the edge it reaches ``x`` by
        node: dict[int, int] = {}  # settled node -> its path node
        heap: list[tuple[int, int]] = []
        src, weight, kind, link_of, alive = (
            self.src,
            self.weight,
            self.kind,
            self.link_of,
            self.alive,
        )
        push = heapq.heappush
        lo, own = 0, -1
        restates: set[int] = set()  # contingent events of links ``x`` activates
        if label is not None:
            e = self.upper_edge[label]
            dist[src[e]], via[src[e]] = weight[e], e
            heap.append((weight[e], src[e]))
            lo = self.link_ticks[label][0]
            own = self.links[label].contingent
        else:
            restates = {self.links[c].contingent for c in self.activates[x]}
            for e in self.seeds[x]:
                v = src[e]
                if alive[e] and (v not in dist or weight[e] < dist[v]):
                    dist[v], via[v] = weight[e], e
                    push(heap, (weight[e], v))
        while heap:
            d, u = heapq.heappop(heap)
            if u in node or d != dist[u]:
                continue
            e = via[u]
            pn = self._new_path_node(e, node.get(self.dst[e], -1))
            node[u] = pn
            if d >= 0:
                self._add_ordinary(u, x, d, _DERIVED, pn)
                continue
            if self.negative[u] and self.status[u] != _DONE:
                self.trail.append((x, pn))
                yield u
                self.trail.pop()
            if label is None:
                if u not in restates:  # a link's own C -> A edge only restates the link
                    self._add_ordinary(u, x, d, _DERIVED, pn, seed=False)
            elif u != own:
                if d >= -lo:
                    self._add_ordinary(u, x, d, _DERIVED, pn)
                    continue
                key = (u, label)
                if key not in self.waits or d < self.weight[self.waits[key]]:
                    self.waits[key] = self._new_wait(u, x, d, label, pn)
            for e in self.extend_in[u]:
                if not alive[e]:
                    continue  # superseded by a tighter parallel edge
                if kind[e] == _LOWER_CASE and link_of[e] == label:
                    continue  # unsuitable: a duration cannot be its own moat
                v = src[e]
                nd = d + weight[e]
                if v not in node and (v not in dist or nd < dist[v]):
                    dist[v], via[v] = nd, e
                    push(heap, (nd, v))

    def _new_wait(self, u: int, x: int, d: int, link: int, pn: int) -> int:
        """Record the wait ``u -> x: C:d`` as an edge no search follows."""
        e = len(self.src)
        self.alive.append(True)
        self.src.append(u)
        self.dst.append(x)
        self.weight.append(d)
        self.kind.append(_UPPER_CASE)
        self.link_of.append(link)
        self.origin.append(_DERIVED)
        self.tag.append(pn)
        return e

    # -- results

    def output(self) -> tuple[list[tuple[int, int, int]], list[Wait]]:
        """The dispatchable network: every tightest ordinary edge, and the waits that add."""
        edges = sorted((u, v, self.weight[e]) for (u, v), e in self.best.items())
        waits = []
        for (u, c), e in sorted(self.waits.items()):
            if self.is_contingent[u]:
                continue  # the executive cannot make a contingent event wait
            a = self.links[c].activation
            d = self.weight[e]
            parallel = self.best.get((u, a))
            if parallel is None or d < self.weight[parallel]:
                waits.append(Wait(u, a, self.links[c].contingent, c, -d))
        return edges, waits

    def _expand(self, path_node: int) -> list[int]:
        """The original edges a derivation path stands for, in path order."""
        out: list[int] = []
        stack = [path_node]  # path nodes still to spell, innermost last
        while stack:
            pn = stack.pop()
            if pn < 0:
                continue
            stack.append(self.path_next[pn])
            e = self.path_edge[pn]
            if self.origin[e] == _DERIVED:
                stack.append(self.tag[e])
            else:
                out.append(e)
        return out

    def _raise_cycle(self, u: int) -> NoReturn:
        """Raise for the cycle closed by meeting ``u`` while it is still being processed."""
        start = max(i for i, (source, _) in enumerate(self.trail) if source == u)
        edges: list[int] = []
        for _, pn in reversed(self.trail[start:]):
            edges.extend(self._expand(pn))
        entries: list[tuple[TemporalConstraint | ContingentLink, str, int]] = []
        for e in edges:
            if self.origin[e] == _FROM_REQUIREMENT:
                k, is_lower = divmod(self.tag[e], 2)
                w = self.weight[e]
                entries.append(
                    (self.constraints[k], LOWER, -w)
                    if is_lower
                    else (self.constraints[k], UPPER, w)
                )
            else:
                c = self.tag[e]
                lo, hi = self.link_ticks[c]
                entries.append(
                    (self.links[c], LOWER, lo)
                    if self.kind[e] == _LOWER_CASE
                    else (self.links[c], UPPER, hi)
                )
        total = sum(self.weight[e] for e in edges)
        self._raise(entries, -total)

    def _raise(
        self, entries: list[tuple[TemporalConstraint | ContingentLink, str, int]], excess: int
    ) -> NoReturn:
        """Raise :class:`NotControllableError` naming ``(item, direction, bound [ticks])``."""
        assert excess > 0, "not a negative cycle"

        # Start at the item the user listed first (requirements before links), so the
        # report does not depend on which negative node the search met first.
        def rank(entry: tuple[TemporalConstraint | ContingentLink, str, int]) -> tuple[int, int]:
            item = entry[0]
            if isinstance(item, ContingentLink):
                return 1, _index(self.links, item)
            return 0, _index(self.constraints, item)

        first = min(range(len(entries)), key=lambda k: rank(entries[k]))
        entries = entries[first:] + entries[:first]
        parts: list[str] = []
        seen: set[tuple[int, str]] = set()
        for item, direction, bound in entries:
            if (id(item), direction) in seen:
                continue
            seen.add((id(item), direction))
            parts.append(_describe_bound(item, direction, bound))
        contingent = any(isinstance(item, ContingentLink) for item, _, _ in entries)
        if contingent:
            why = (
                "whatever the executive does, the world can pick durations within the "
                "contingent links that break them by"
            )
        else:
            why = "no contingent link is involved: they contradict each other by"
        message = (
            f"not dynamically controllable: {', '.join(parts)}: {why} {format_ticks(excess)} s"
        )
        raise NotControllableError(
            message,
            cycle=[(item, direction) for item, direction, _ in entries],
            excess_ticks=excess,
            excess_seconds=excess / TICKS_PER_SECOND,
        )


def _index(items: Sequence[object], item: object) -> int:
    return next(k for k, other in enumerate(items) if other is item)


def _describe_bound(item: TemporalConstraint | ContingentLink, direction: str, bound: int) -> str:
    if isinstance(item, ContingentLink):
        if direction == LOWER:
            return f"{item.label} (contingent) may take as little as {format_ticks(bound)} s"
        return f"{item.label} (contingent) may take as long as {format_ticks(bound)} s"
    if direction == UPPER:
        return f"{item.label} allows at most {format_ticks(bound)} s"
    return f"{item.label} requires at least {format_ticks(bound)} s"
