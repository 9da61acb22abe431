"""Temporal network compiler: exact APSP, rigid components and the minimal dispatchable graph.

A temporal constraint ``lo <= t_j - t_i <= hi`` becomes two edges of the distance graph,
``i -> j`` of weight ``hi`` and ``j -> i`` of weight ``-lo``. The all-pairs shortest-path
matrix ``D`` of that graph is the minimal network: ``D[i, j]`` is the tightest upper bound
on ``t_j - t_i`` and ``-D[j, i]`` the tightest lower bound. The plan is consistent iff the
graph has no negative cycle.

The minimal dispatchable graph (Muscettola, Morris & Tsamardinos 1998; Tsamardinos,
Muscettola & Morris 1998) keeps only the APSP edges a dispatcher needs when it propagates
each executed event's time to its neighbours: rigid components (``D[i, j] + D[j, i] = 0``)
are contracted onto one leader each, then every dominated edge between leaders is
dropped. An edge ``A -> B`` is

- upper-dominated (``D[A, B] >= 0``) if some ``C != A, B`` has
  ``D[A, C] + D[C, B] = D[A, B]`` and ``D[C, B] >= 0``;
- lower-dominated (``D[A, B] < 0``) if some ``C != A, B`` has
  ``D[A, C] + D[C, B] = D[A, B]`` and ``D[A, C] < 0``.

Both steps live in :mod:`chekhov_compile.dispatchable`. Every equality above is tested
exactly: times are resolved to integer ticks of 1 / ``TICKS_PER_SECOND`` s, held in
float64 (exact below 2**53) so that scipy's csgraph routines can compute the APSP.

:class:`TemporalConstraint`, ``TICKS_PER_SECOND``, :func:`seconds_to_ticks` and
:func:`format_ticks` are defined in :mod:`chekhov_compile.stn` (which the errors and
:mod:`chekhov_compile.dc` share without importing this module) and importable from here.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NoReturn

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import NegativeCycleError as _ScipyNegativeCycleError
from scipy.sparse.csgraph import floyd_warshall, johnson

from chekhov_compile.dispatchable import dispatchable_edges, rigid_components
from chekhov_compile.exceptions import NegativeCycleError
from chekhov_compile.stn import (
    LOWER,
    TICKS_PER_SECOND,
    UPPER,
    EdgeList,
    TemporalConstraint,
    format_ticks,
    seconds_to_ticks,
)

__all__ = [
    "TICKS_PER_SECOND",
    "TemporalConstraint",
    "TemporalNetwork",
    "compile_network",
    "format_ticks",
    "seconds_to_ticks",
]

# float64 holds every integer below 2**53 exactly; every path length must stay below it.
_EXACT_LIMIT = 2**53


@dataclass(frozen=True, eq=False)
class TemporalNetwork:
    """A compiled temporal network: the minimal network and its minimal dispatchable graph.

    Attributes:
        event_names: the events, in index order.
        distance_ticks: ``(n, n)`` float64 holding exact integers [ticks];
            ``D[i, j]`` is the tightest upper bound on ``t_j - t_i`` (``+inf``: unbounded).
        leaders: ``(n,)`` int64, the rigid-component leader of each event: the earliest
            member of its component, the lowest index among simultaneous ones (a leader
            is its own leader; an event in no rigid component leads itself).
        offsets_ticks: ``(n,)`` int64, ``t_i - t_leader(i) >= 0`` [ticks], fixed.
        edges: the intersected distance-graph edges the network was compiled from.
        timings: wall-clock time of each compile stage [s] (``filter`` once
            :attr:`dispatchable_edges` was asked for).
    """

    event_names: tuple[str, ...]
    distance_ticks: np.ndarray
    leaders: np.ndarray
    offsets_ticks: np.ndarray
    edges: EdgeList
    timings: dict[str, float] = field(default_factory=dict)

    @functools.cached_property
    def dispatchable_edges(self) -> list[tuple[int, int, int]]:
        """The minimal dispatchable graph as ``(i, j, weight)``: ``t_j - t_i <= weight`` [ticks].

        Sorted: the undominated edges between leaders, plus for every non-leader member
        ``m`` of leader ``l`` the rigid pair ``(l, m, off_m)`` and ``(m, l, -off_m)``.
        Filtered when first asked for: the compiler's intermediate networks (the plan's
        own, the rounds of the dynamics' fixpoint) need only their distances.
        """
        t0 = time.perf_counter()
        result = dispatchable_edges(
            self.distance_ticks, self.edges, self.leaders, self.offsets_ticks
        )
        self.timings["filter"] = time.perf_counter() - t0
        return result

    @property
    def num_events(self) -> int:
        """Number of events ``n``."""
        return len(self.event_names)

    @property
    def distance_seconds(self) -> np.ndarray:
        """``(n, n)`` APSP matrix ``D / TICKS_PER_SECOND`` [s] (a new array)."""
        return self.distance_ticks / TICKS_PER_SECOND

    @property
    def dispatchable_edges_seconds(self) -> list[tuple[int, int, float]]:
        """The dispatchable edges ``(i, j, weight)`` with ``t_j - t_i <= weight`` [s]."""
        return [(i, j, w / TICKS_PER_SECOND) for i, j, w in self.dispatchable_edges]

    def window_ticks(self, i: int, j: int) -> tuple[float, float]:
        """Return the tightest bounds ``(-D[j, i], D[i, j])`` on ``t_j - t_i`` [ticks]."""
        return float(-self.distance_ticks[j, i]), float(self.distance_ticks[i, j])

    def window_seconds(self, i: int, j: int) -> tuple[float, float]:
        """Return the tightest bounds ``(lo, hi)`` on ``t_j - t_i`` [s].

        Args:
            i: index of the event measured from.
            j: index of the event measured to.

        Returns:
            ``(-D[j, i], D[i, j]) / TICKS_PER_SECOND``; ``lo`` may be ``-inf``, ``hi`` ``+inf``.
        """
        lo, hi = self.window_ticks(i, j)
        return lo / TICKS_PER_SECOND, hi / TICKS_PER_SECOND


def compile_network(
    event_names: Sequence[str], constraints: Sequence[TemporalConstraint]
) -> TemporalNetwork:
    """Compile simple temporal constraints into the minimal dispatchable network.

    Args:
        event_names: the events, in index order.
        constraints: ``lo <= t(to_event) - t(from_event) <= hi`` each [s]; parallel
            constraints between the same pair are intersected.

    Returns:
        The APSP matrix, rigid components and minimal dispatchable graph.

    Raises:
        NegativeCycleError: (an ``InconsistentPlanError``) the constraints contradict each
            other; the message and ``cycle`` name the constraints of one negative cycle.
        ValueError: a constraint names an unknown event, has a NaN bound, ``lo = +inf``
            or ``hi = -inf``, or the plan spans too long for exact arithmetic.
    """
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    names = tuple(event_names)
    n = len(names)
    edges = _build_edges(n, constraints)
    timings["edges"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    dist = _shortest_paths(n, edges, constraints)  # (n, n) [ticks]
    timings["apsp"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    leaders, offsets = rigid_components(dist)
    timings["rigid"] = time.perf_counter() - t0

    for array in (dist, leaders, offsets):
        array.flags.writeable = False
    return TemporalNetwork(
        event_names=names,
        distance_ticks=dist,
        leaders=leaders,
        offsets_ticks=offsets,
        edges=edges,
        timings=timings,
    )


# ---------------------------------------------------------------------------------------
# Distance graph and inconsistency reports


def _build_edges(n: int, constraints: Sequence[TemporalConstraint]) -> EdgeList:
    """Turn the constraints into intersected distance-graph edges in integer ticks.

    Raises:
        NegativeCycleError: a constraint contradicts itself (``lo > hi``, or a constraint
            of an event on itself that excludes 0), or two constraints contradict each
            other directly (a negative cycle of two edges).
        ValueError: see :func:`compile_network`.
    """
    src: list[int] = []
    dst: list[int] = []
    weight: list[int] = []
    origin: list[int] = []
    lower: list[bool] = []
    for k, c in enumerate(constraints):
        for end in (c.from_event, c.to_event):
            if not 0 <= end < n:
                raise ValueError(
                    f"{c.label}: event index {end} is out of range, expected 0..{n - 1}"
                )
        if math.isnan(c.lo) or math.isnan(c.hi):
            raise ValueError(f"{c.label}: bounds must be numbers, got [{c.lo}, {c.hi}]")
        if c.lo == math.inf or c.hi == -math.inf:
            raise ValueError(f"{c.label}: expected lo < +inf and hi > -inf, got [{c.lo}, {c.hi}]")
        lo, hi = seconds_to_ticks(c.lo), seconds_to_ticks(c.hi)
        if lo > hi:
            assert isinstance(lo, int) and isinstance(hi, int)  # infinite ones can't cross
            _raise_cycle([(c, LOWER, lo), (c, UPPER, hi)])
        if c.from_event == c.to_event:
            # t_i - t_i = 0 must lie in [lo, hi]; it adds no edge otherwise.
            if isinstance(hi, int) and hi < 0:
                _raise_cycle([(c, UPPER, hi)])
            if isinstance(lo, int) and lo > 0:
                _raise_cycle([(c, LOWER, lo)])
            continue
        if isinstance(hi, int):
            src.append(c.from_event)
            dst.append(c.to_event)
            weight.append(hi)
            origin.append(k)
            lower.append(False)
        if isinstance(lo, int):
            src.append(c.to_event)
            dst.append(c.from_event)
            weight.append(-lo)
            origin.append(k)
            lower.append(True)

    total = sum(abs(w) for w in weight)
    if total >= _EXACT_LIMIT:
        raise ValueError(
            f"the constraints span {format_ticks(total)} s in total, more than exact "
            f"float64 arithmetic allows at {TICKS_PER_SECOND} ticks/s "
            f"({format_ticks(_EXACT_LIMIT)} s)"
        )

    src_a = np.asarray(src, dtype=np.int64)
    dst_a = np.asarray(dst, dtype=np.int64)
    w_a = np.asarray(weight, dtype=np.float64)
    origin_a = np.asarray(origin, dtype=np.int64)
    lower_a = np.asarray(lower, dtype=bool)
    # Intersect parallel edges: keep the smallest weight per (src, dst); on a tie the
    # constraint listed first names it, so messages do not depend on sorting details.
    key = src_a * max(n, 1) + dst_a
    order = np.lexsort((origin_a, w_a, key))
    key = key[order]
    first = np.ones(len(key), dtype=bool)
    first[1:] = key[1:] != key[:-1]
    keep = order[first]
    edges = EdgeList(src_a[keep], dst_a[keep], w_a[keep], origin_a[keep], lower_a[keep])
    _check_two_cycles(n, edges, constraints)
    return edges


def _check_two_cycles(n: int, edges: EdgeList, constraints: Sequence[TemporalConstraint]) -> None:
    """Raise on the first pair of edges ``i -> j -> i`` of negative total weight.

    A direct contradiction between two constraints on the same pair is the commonest
    mistake; naming it here gives the shortest possible report.
    """
    if len(edges.src) == 0:
        return
    key = edges.src * n + edges.dst  # sorted ascending by construction
    reverse = edges.dst * n + edges.src
    pos = np.searchsorted(key, reverse)
    pos = np.minimum(pos, len(key) - 1)
    has_reverse = key[pos] == reverse
    total = np.where(has_reverse, edges.weight + edges.weight[pos], 0.0)
    bad = np.flatnonzero(total < 0)
    if len(bad) == 0:
        return
    e = int(bad[0])
    _raise_edge_cycle([e, int(pos[e])], edges, constraints)


def _shortest_paths(
    n: int, edges: EdgeList, constraints: Sequence[TemporalConstraint]
) -> np.ndarray:
    """Return the APSP matrix ``D`` (n, n) [ticks] of the distance graph.

    Raises:
        NegativeCycleError: the graph has a negative cycle (named in the message).
    """
    if n == 0:
        return np.zeros((0, 0))
    graph = sp.csr_matrix((edges.weight, (edges.src, edges.dst)), shape=(n, n))
    # The edges are already unique, so no duplicate is summed; scipy keeps explicitly
    # stored zeros of a sparse graph as zero-weight edges (rigid constraints need them).
    m = len(edges.src)
    # Cost models fitted on this project's 2-core machine: Floyd-Warshall ~0.45 ns * n^3,
    # Johnson ~14 ns * n * (m + n log2 n). Johnson wins on sparse plans above ~300 events.
    dense = n**2 < 31 * (m + n * math.log2(n + 1))
    try:
        dist = floyd_warshall(graph, directed=True) if dense else johnson(graph, directed=True)
    except _ScipyNegativeCycleError as exc:
        cycle = _find_negative_cycle(n, edges)
        _raise_edge_cycle(cycle, edges, constraints, cause=exc)
    return np.ascontiguousarray(dist, dtype=np.float64)


def _find_negative_cycle(n: int, edges: EdgeList) -> list[int]:
    """Return the edge indices of one negative cycle, following the edges backwards.

    Bellman-Ford from a virtual source joined to every event by a 0 edge, all edges
    relaxed at once each round (Jacobi order, vectorized). Each event remembers the edge
    that last improved it; any cycle of these predecessor edges is negative. After
    ``n + 1`` rounds with a negative cycle present, walking the predecessors back from an
    event improved in the last round must close a cycle; in practice one closes much
    earlier, so the walk is tried every few rounds.

    Returns:
        Edge indices ``[e_0, e_1, ...]`` with ``dst[e_{k+1}] == src[e_k]``: the walk
        backwards along the cycle (each edge's source is the next edge's destination).
    """
    order = np.argsort(edges.dst, kind="stable")
    src = edges.src[order]
    dst = edges.dst[order]
    w = edges.weight[order]
    starts = np.flatnonzero(np.r_[True, dst[1:] != dst[:-1]])
    targets = dst[starts]
    group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(dst)]))
    dist = np.zeros(n)
    pred = np.full(n, -1, dtype=np.int64)  # index into the sorted edges
    improved_any = np.zeros(0, dtype=np.int64)
    for rnd in range(1, n + 2):
        cand = dist[src] + w
        best = np.minimum.reduceat(cand, starts)
        improved = best < dist[targets]
        if not improved.any():
            break
        hit = np.flatnonzero(improved[group] & (cand == best[group]))
        _, first = np.unique(group[hit], return_index=True)
        chosen = hit[first]
        improved_any = dst[chosen]
        dist[improved_any] = cand[chosen]
        pred[improved_any] = chosen
        if rnd % 16 == 0 or rnd == n + 1:
            cycle = _predecessor_cycle(int(improved_any[0]), pred, src)
            if cycle is not None:
                return [int(order[e]) for e in cycle]
    raise AssertionError("scipy reported a negative cycle that Bellman-Ford did not find")


def _predecessor_cycle(start: int, pred: np.ndarray, src: np.ndarray) -> list[int] | None:
    """Walk predecessor edges back from ``start``; return the cycle's edges, or None."""
    seen: dict[int, int] = {}
    walk: list[int] = []
    v = start
    while v not in seen:
        e = int(pred[v])
        if e < 0:
            return None
        seen[v] = len(walk)
        walk.append(e)
        v = int(src[e])
    return walk[seen[v] :]


def _raise_edge_cycle(
    cycle_edges: list[int],
    edges: EdgeList,
    constraints: Sequence[TemporalConstraint],
    cause: BaseException | None = None,
) -> NoReturn:
    """Raise :class:`NegativeCycleError` for a cycle given as edges in backward order."""
    # Report bounds in the constraints' own terms: a lower edge weighs -lo.
    entries = [
        (
            int(edges.constraint[e]),
            LOWER if edges.is_lower[e] else UPPER,
            -int(edges.weight[e]) if edges.is_lower[e] else int(edges.weight[e]),
        )
        for e in cycle_edges
    ]
    # Start at the constraint the user listed first, so the report is reproducible.
    start = min(range(len(entries)), key=lambda k: entries[k][0])
    entries = entries[start:] + entries[:start]
    _raise_cycle([(constraints[k], d, b) for k, d, b in entries], cause)


def _raise_cycle(
    entries: list[tuple[TemporalConstraint, str, int]], cause: BaseException | None = None
) -> NoReturn:
    """Raise :class:`NegativeCycleError` naming ``(constraint, direction, bound [ticks])``.

    The cycle's weight is ``sum(hi) - sum(lo)`` over its upper and lower bounds; its
    negation is the excess by which the bounds contradict each other.
    """
    total = sum(b if d == UPPER else -b for _, d, b in entries)
    excess = -total
    assert excess > 0, "not a negative cycle"
    parts = [
        f"{c.label} allows at most {format_ticks(b)} s"
        if d == UPPER
        else f"{c.label} requires at least {format_ticks(b)} s"
        for c, d, b in entries
    ]
    if len({id(c) for c, _, _ in entries}) == 1:
        first = entries[0][0].label
        rest = [p.removeprefix(first + " ") for p in parts[1:]]
        text = " and ".join([parts[0], *rest]) + ": it contradicts itself by "
    else:
        text = ", ".join(parts) + ": together they contradict by "
    message = f"inconsistent timing: {text}{format_ticks(excess)} s"
    raise NegativeCycleError(
        message,
        cycle=[(c, d) for c, d, _ in entries],
        excess_ticks=excess,
        excess_seconds=excess / TICKS_PER_SECOND,
    ) from cause
