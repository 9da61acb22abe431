"""Test oracles for the temporal network: random consistent networks and naive O(n^3) filters.

Everything here is deliberately simple and slow: the Floyd-Warshall recurrence in numpy,
rigid components from the definition, and the dominance rules tested against every
intermediate event. ``benchmarks/bench_temporal.py`` uses the same code as its baseline.
"""

from __future__ import annotations

import math

import numpy as np

from chekhov_compile.temporal import TICKS_PER_SECOND, TemporalConstraint

INF = math.inf


def random_consistent_network(
    rng: np.random.Generator,
    n: int,
    edges_per_event: float = 6.0,
    *,
    grid: float = 0.1,  # [s]
    rigid_fraction: float = 0.05,
    one_sided_fraction: float = 0.2,
    chain_fraction: float = 0.3,
) -> tuple[list[str], list[TemporalConstraint], np.ndarray]:
    """Draw a hidden schedule, then constraints whose bounds contain its differences.

    Times and slacks lie on a coarse grid, so many paths tie exactly (the case a
    tolerance-based filter gets wrong). About ``edges_per_event * n`` distance-graph
    edges: two-sided constraints give two, one-sided ones one.

    Args:
        rng: the random generator (seed it).
        n: number of events.
        edges_per_event: distance-graph edges per event, on average.
        grid: resolution of the hidden times and slacks [s].
        rigid_fraction: share of constraints with ``lo == hi``.
        one_sided_fraction: share of constraints with an infinite bound.
        chain_fraction: share of constraints between events adjacent in time.

    Returns:
        ``(event_names, constraints, hidden_times [s])``; event 0 is at time 0 and first.
    """
    steps = rng.integers(0, 6, size=n)  # grid steps between consecutive events, some 0
    steps[0] = 0
    order = np.r_[0, 1 + rng.permutation(n - 1)] if n > 1 else np.zeros(1, dtype=np.int64)
    hidden_steps = np.empty(n, dtype=np.int64)
    hidden_steps[order] = np.cumsum(steps)
    hidden = hidden_steps * grid  # (n,) [s]
    names = [f"e{i}" for i in range(n)]
    constraints: list[TemporalConstraint] = []
    if n < 2:
        return names, constraints, hidden
    n_constraints = max(1, round(edges_per_event * n / 2))
    for k in range(n_constraints):
        if rng.random() < chain_fraction:
            pos = int(rng.integers(0, n - 1))
            i, j = int(order[pos]), int(order[pos + 1])
        else:
            i, j = (int(x) for x in rng.choice(n, size=2, replace=False))
        diff = int(hidden_steps[j] - hidden_steps[i])
        u = rng.random()
        if u < rigid_fraction:
            lo_steps: float = diff
            hi_steps: float = diff
        else:
            lo_steps = diff - int(rng.integers(0, 8))
            hi_steps = diff + int(rng.integers(0, 8))
            if u < rigid_fraction + one_sided_fraction:
                if rng.random() < 0.5:
                    lo_steps = -INF
                else:
                    hi_steps = INF
        constraints.append(
            TemporalConstraint(
                from_event=i,
                to_event=j,
                lo=lo_steps * grid,
                hi=hi_steps * grid,
                label=f"constraints[{k}] ({names[i]} -> {names[j]})",
            )
        )
    return names, constraints, hidden


def distance_matrix(n: int, constraints: list[TemporalConstraint]) -> np.ndarray:
    """Return the direct distance-graph weights (n, n) [ticks], intersected, no paths."""
    weights = np.full((n, n), INF)
    np.fill_diagonal(weights, 0.0)
    for c in constraints:
        if c.hi < INF:
            hi = round(c.hi * TICKS_PER_SECOND)
            weights[c.from_event, c.to_event] = min(weights[c.from_event, c.to_event], hi)
        if c.lo > -INF:
            lo = round(c.lo * TICKS_PER_SECOND)
            weights[c.to_event, c.from_event] = min(weights[c.to_event, c.from_event], -lo)
    return weights


def floyd_warshall_reference(weights: np.ndarray) -> np.ndarray:
    """Return the APSP of a dense weight matrix by the Floyd-Warshall recurrence.

    Raises:
        ValueError: the graph has a negative cycle.
    """
    dist = np.array(weights, dtype=np.float64)
    for k in range(dist.shape[0]):
        np.minimum(dist, dist[:, k : k + 1] + dist[k : k + 1, :], out=dist)
    if (np.diag(dist) < 0).any():
        raise ValueError("negative cycle")
    return dist


def edges_matrix(n: int, edges: list[tuple[int, int, float]]) -> np.ndarray:
    """Return the dense weight matrix (n, n) of a list of edges ``(i, j, w)``."""
    weights = np.full((n, n), INF)
    np.fill_diagonal(weights, 0.0)
    for i, j, w in edges:
        weights[i, j] = min(weights[i, j], w)
    return weights


def min_plus_square(dist: np.ndarray) -> np.ndarray:
    """Return ``(D ⊗ D)[i, j] = min_k D[i, k] + D[k, j]``."""
    return np.min(dist[:, :, None] + dist[None, :, :], axis=1)


def rigid_leaders(dist: np.ndarray) -> np.ndarray:
    """Return each event's leader: its rigid component's earliest member, lowest index first.

    Rigid: ``D[i, j] + D[j, i] == 0``; earliest: the smallest ``t_j - t_i = D[i, j]``
    (``argmin`` returns the first, lowest-index, of equal minima).
    """
    rigid = (dist + dist.T) == 0
    return np.argmin(np.where(rigid, dist, INF), axis=1)


def triangle_filter(dist: np.ndarray) -> set[tuple[int, int]]:
    """Return the undominated pairs of an APSP matrix, by the rules tested on every ``c``.

    Upper: ``D[a, b] >= 0`` is dominated if some ``c != a, b`` has
    ``D[a, c] + D[c, b] == D[a, b]`` and ``D[c, b] >= 0``. Lower: ``D[a, b] < 0`` is
    dominated if some ``c != a, b`` has ``D[a, c] < 0`` and the same equality.
    O(n^3) time, O(n^2) memory (one source at a time).
    """
    n = dist.shape[0]
    kept: set[tuple[int, int]] = set()
    nonneg = dist >= 0
    for a in range(n):
        # through[c, b]: D[a, c] + D[c, b] == D[a, b], with c != a and c != b
        through = (dist[a, :, None] + dist) == dist[a, None, :]
        through[a, :] = False
        np.fill_diagonal(through, False)
        upper = (through & nonneg).any(axis=0)
        lower = (through & (dist[a, :, None] < 0)).any(axis=0)
        dominated = np.where(nonneg[a], upper, lower)
        candidate = np.isfinite(dist[a]) & ~dominated
        candidate[a] = False
        kept.update((a, int(b)) for b in np.flatnonzero(candidate))
    return kept


def reference_dispatchable_edges(dist: np.ndarray) -> list[tuple[int, int, int]]:
    """Return the minimal dispatchable graph from the definitions (the naive oracle).

    Rigid components are contracted onto their lowest-index member, the naive triangle
    filter runs on the leaders' APSP, and each member gets its two rigid edges.
    """
    n = dist.shape[0]
    leaders = rigid_leaders(dist)
    lead = [i for i in range(n) if leaders[i] == i]
    sub = dist[np.ix_(lead, lead)]
    edges = [(lead[a], lead[b], int(sub[a, b])) for a, b in triangle_filter(sub)]
    for m in range(n):
        if leaders[m] != m:
            off = int(dist[leaders[m], m])
            edges += [(int(leaders[m]), m, off), (m, int(leaders[m]), -off)]
    return sorted(edges)


def naive_compile(n: int, constraints: list[TemporalConstraint]) -> list[tuple[int, int, int]]:
    """Return the dispatchable edges by networkx Floyd-Warshall and the triangle filter."""
    import networkx as nx

    graph = nx.DiGraph()
    graph.add_nodes_from(range(n))
    weights = distance_matrix(n, constraints)
    rows, cols = np.nonzero(np.isfinite(weights) & ~np.eye(n, dtype=bool))
    graph.add_weighted_edges_from(
        (int(i), int(j), float(weights[i, j])) for i, j in zip(rows, cols, strict=True)
    )
    dist = nx.floyd_warshall_numpy(graph, nodelist=range(n))
    leaders = rigid_leaders(dist)
    lead = np.flatnonzero(leaders == np.arange(n))
    sub = dist[np.ix_(lead, lead)]
    edges = [(int(lead[a]), int(lead[b]), int(sub[a, b])) for a, b in triangle_filter(sub)]
    for m in np.flatnonzero(leaders != np.arange(n)):
        off = int(dist[leaders[m], m])
        edges += [(int(leaders[m]), int(m), off), (int(m), int(leaders[m]), -off)]
    return sorted(edges)
