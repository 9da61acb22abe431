"""The minimal dispatchable graph: rigid components contracted, dominated APSP edges dropped.

Called by :func:`chekhov_compile.temporal.compile_network` on the exact APSP matrix ``D``
[ticks]; the dominance rules are in :mod:`chekhov_compile.temporal`'s docstring.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from chekhov_compile.stn import EdgeList

# Working arrays are cut into blocks of about k * k / _BLOCK_FRACTION elements (at least
# _MIN_BLOCK), so the peak memory stays a small multiple of the n x n APSP matrix.
_BLOCK_FRACTION = 8
_MIN_BLOCK = 1 << 14
_WAVE_FRACTION = 32  # the waves' index arrays are many: smaller chunks


def rigid_components(dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return each event's rigid-component leader and its offset ``t_i - t_leader`` [ticks].

    Without negative cycles, ``i ~ j  <=>  D[i, j] + D[j, i] = 0`` is an equivalence; the
    first ``j`` of row ``i`` with a zero sum (``j = i`` at the latest, ``D[i, i] = 0``)
    names ``i``'s component. The leader is the component's earliest member, the lowest
    index among simultaneous ones: every other member then happens at or after it, so a
    dispatcher can fire the members once the leader (which carries all the component's
    constraints to the rest of the plan) has happened. Rows go in blocks to bound memory.
    """
    n = dist.shape[0]
    first = np.empty(n, dtype=np.int64)
    block = _block_rows(n)
    for r0 in range(0, n, block):
        r1 = min(n, r0 + block)
        rigid = (dist[r0:r1, :] + dist[:, r0:r1].T) == 0  # (block, n)
        first[r0:r1] = np.argmax(rigid, axis=1)
    index = np.arange(n)
    after_first = dist[first, index].astype(np.int64)  # t_i - t_first = D[first, i]
    # Sort by (component, time, index): each component's head is its leader.
    order = np.lexsort((index, after_first, first))
    head = np.ones(n, dtype=bool)
    head[1:] = first[order][1:] != first[order][:-1]
    leader_of_first = np.empty(n, dtype=np.int64)
    leader_of_first[first[order][head]] = order[head]
    leaders = leader_of_first[first]
    offsets = after_first - after_first[leaders]  # t_i - t_leader >= 0
    return leaders, offsets


def dispatchable_edges(
    dist: np.ndarray, edges: EdgeList, leaders: np.ndarray, offsets: np.ndarray
) -> list[tuple[int, int, int]]:
    """Return the minimal dispatchable graph as sorted ``(i, j, weight [ticks])``."""
    n = dist.shape[0]
    lead = np.flatnonzero(leaders == np.arange(n))  # (k,) sorted event indices
    k = len(lead)
    position = np.full(n, -1, dtype=np.int64)
    position[lead] = np.arange(k)
    # The APSP among leaders; a view of D itself when nothing is rigid (saves a matrix).
    sub = dist if k == n else dist[np.ix_(lead, lead)]  # (k, k)

    # The distance graph contracted onto the leaders: t_v - t_u <= w becomes
    # t_Lv - t_Lu <= w + off_u - off_v. Edges inside a component vanish.
    cu = position[leaders[edges.src]]
    cv = position[leaders[edges.dst]]
    cw = edges.weight + offsets[edges.src] - offsets[edges.dst]
    between = cu != cv
    cu, cv, cw = cu[between], cv[between], cw[between]
    keep_a, keep_b = _undominated(sub, cu, cv, cw)

    result = [
        (int(lead[a]), int(lead[b]), int(sub[a, b])) for a, b in zip(keep_a, keep_b, strict=True)
    ]
    for m in np.flatnonzero(leaders != np.arange(n)):
        leader, off = int(leaders[m]), int(offsets[m])
        result.append((leader, int(m), off))
        result.append((int(m), leader, -off))
    result.sort()
    return result


def _undominated(
    dist: np.ndarray, esrc: np.ndarray, edst: np.ndarray, ew: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Return the pairs ``(a, b)`` of the APSP edges ``a -> b`` that no ``c`` dominates.

    ``dist`` (k, k) is the APSP among rigid-component leaders, so every cycle is strictly
    positive; ``esrc, edst, ew`` are the edges of the contracted distance graph whose APSP
    it is. A vertex ``c`` has ``D[a, c] + D[c, b] = D[a, b]`` iff it lies on a shortest
    a-to-b path of that sparse graph, so dominance follows the edges of shortest paths:

    - upper: let ``GU[s, b]`` say that some ``c != b`` on a shortest s-to-b path, ``c = s``
      included, has ``D[c, b] >= 0``. Then ``a -> b`` is upper-dominated iff a first edge
      ``a -> s`` of a shortest path (``w + D[s, b] = D[a, b]``), ``s != b``, has
      ``GU[s, b]``; and ``GU[a, b] = (D[a, b] >= 0) or upper_dominated[a, b]``.
    - lower, mirrored on last edges: ``GL[a, p]``: some ``c != a`` on a shortest a-to-p path,
      ``c = p`` included, has ``D[a, c] < 0``. ``a -> b`` is lower-dominated iff a last
      edge ``p -> b`` (``D[a, p] + w = D[a, b]``), ``p != a``, has ``GL[a, p]``;
      ``GL[a, b] = (D[a, b] < 0) or lower_dominated[a, b]``.

    One dense sweep over the sparse edges, vectorized over the other end, applies the sign
    parts of ``GU`` and ``GL`` (and seeds each recursion with the other rule's witness
    next to the ends: ``c = s`` for lower, ``c = p`` for upper). The rest propagates as
    waves: an entry of ``GU`` (``GL``) that flips to True is pushed back along the edges
    into its source (out of its destination), once. Cost O(m k) for the sweep plus
    O(deg) per flip, instead of the O(k^3) triangle test; exact.
    """
    k = dist.shape[0]
    if k == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    block = _block_rows(k)
    upper_dom = np.zeros((k, k), dtype=bool)
    lower_dom = np.zeros((k, k), dtype=bool)

    by_src = np.argsort(esrc, kind="stable")  # first edges a -> s, grouped by a
    for e0, e1 in _group_blocks(esrc[by_src], block):
        a, s, w = esrc[by_src[e0:e1]], edst[by_src[e0:e1]], ew[by_src[e0:e1]]
        row_s = dist[s, :]  # (e, k): D[s, b]
        row_a = dist[a, :]  # (e, k): D[a, b]
        tight = ((row_s + w[:, None]) == row_a) & (row_a < math.inf)
        tight[np.arange(len(a)), s] = False  # c = s must differ from b
        _or_rows_by_group(upper_dom, a, tight & (row_s >= 0))
        _or_rows_by_group(lower_dom, a, tight & (w < 0)[:, None])  # c = s, D[a, s] = w < 0
    # Last edges p -> b, grouped by b. The test runs down columns of D, so it goes by
    # blocks of rows a (contiguous) against all edges at once: column gathers within a
    # block of rows stay in cache.
    by_dst = np.argsort(edst, kind="stable")
    p, b, w = esrc[by_dst], edst[by_dst], ew[by_dst]
    starts = np.flatnonzero(np.r_[True, b[1:] != b[:-1]]) if len(b) else b
    targets = b[starts]
    seed = (w >= 0)[None, :]  # c = p is an upper witness when D[p, b] = w >= 0
    rows = max(1, max(k * k // _BLOCK_FRACTION, _MIN_BLOCK) // max(len(p), 1))
    edge_index = np.arange(len(p))
    for r0 in range(0, k if len(p) else 0, rows):
        r1 = min(k, r0 + rows)
        band = dist[r0:r1]  # (r, k) view
        col_p = band[:, p]  # (r, m): D[a, p]
        col_b = band[:, b]  # (r, m): D[a, b]
        tight = ((col_p + w[None, :]) == col_b) & (col_b < math.inf)
        own = (p >= r0) & (p < r1)
        tight[p[own] - r0, edge_index[own]] = False  # c = p must differ from a
        lower_dom[r0:r1, targets] |= np.logical_or.reduceat(tight & (col_p < 0), starts, axis=1)
        upper_dom[r0:r1, targets] |= np.logical_or.reduceat(tight & seed, starts, axis=1)

    # Flipped entries so far: GU True where D < 0, GL True where D >= 0. Frontiers are
    # boolean matrices (they dedupe for free); pairs are drawn from them in row blocks.
    negative = dist < 0
    frontier_u = upper_dom & negative
    frontier_l = lower_dom & ~negative
    del negative
    limit = max(k * k // _WAVE_FRACTION, _MIN_BLOCK)  # neighbours expanded per chunk
    into = _adjacency(edst, esrc, ew, k)  # in-edges of s: (a, w) for a -> s
    out_of = _adjacency(esrc, edst, ew, k)  # out-edges of p: (b, w) for p -> b
    rows_u: np.ndarray = np.asarray(frontier_u.any(axis=1))
    while rows_u.any():
        frontier_u, rows_u = _wave(dist, upper_dom, frontier_u, rows_u, into, limit, upper=True)
    rows_l: np.ndarray = np.asarray(frontier_l.any(axis=1))
    while rows_l.any():
        frontier_l, rows_l = _wave(dist, lower_dom, frontier_l, rows_l, out_of, limit, upper=False)

    candidate = np.isfinite(dist)
    candidate &= ~np.where(dist >= 0, upper_dom, lower_dom)
    del upper_dom, lower_dom
    np.fill_diagonal(candidate, False)
    pa, pb = np.nonzero(candidate)
    return pa, pb


_Adjacency = tuple[np.ndarray, np.ndarray, np.ndarray]  # CSR: indptr, neighbour, weight


def _adjacency(key: np.ndarray, other: np.ndarray, weight: np.ndarray, k: int) -> _Adjacency:
    """Return the edges grouped by ``key`` as CSR arrays ``(indptr, other, weight)``."""
    order = np.argsort(key, kind="stable")
    indptr = np.zeros(k + 1, dtype=np.int64)
    np.cumsum(np.bincount(key, minlength=k), out=indptr[1:])
    return indptr, other[order], weight[order]


def _expand(
    nodes: np.ndarray, adjacency: _Adjacency, limit: int
) -> list[tuple[slice, np.ndarray, np.ndarray, np.ndarray]]:
    """Expand each node into its CSR neighbours, in chunks of about ``limit`` items.

    Returns:
        Per chunk: the slice of ``nodes`` it covers, and for every neighbour the position
        of its node within the chunk, the neighbour and the edge weight.
    """
    indptr, other, weight = adjacency
    counts = indptr[nodes + 1] - indptr[nodes]
    ends = np.cumsum(counts)
    chunks = []
    i0 = 0
    while i0 < len(nodes):
        base = ends[i0 - 1] if i0 else 0
        i1 = max(i0 + 1, int(np.searchsorted(ends, base + limit, side="right")))
        c = counts[i0:i1]
        owner = np.repeat(np.arange(i1 - i0), c)
        idx = np.repeat(indptr[nodes[i0:i1]] - (np.cumsum(c) - c), c) + np.arange(c.sum())
        chunks.append((slice(i0, i1), owner, other[idx], weight[idx]))
        i0 = i1
    return chunks


def _wave(
    dist: np.ndarray,
    dominated: np.ndarray,
    frontier: np.ndarray,
    frontier_rows: np.ndarray,
    adjacency: _Adjacency,
    limit: int,
    *,
    upper: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """Push every flipped entry of ``frontier`` one edge further; return the next frontier.

    ``frontier_rows`` marks the rows of ``frontier`` holding a True (late waves are
    sparse: only those rows are scanned). Returns the next frontier and its rows.

    Upper: a flipped ``GU[s, b]`` reaches every first edge ``a -> s`` (``adjacency`` =
    in-edges) with ``w + D[s, b] = D[a, b]``: ``a -> b`` is upper-dominated, and
    ``GU[a, b]`` flips where ``D[a, b] < 0``. Lower: a flipped ``GL[a, p]`` reaches every
    last edge ``p -> b`` (out-edges) with ``D[a, p] + w = D[a, b]``: ``a -> b`` is
    lower-dominated, and ``GL[a, b]`` flips where ``D[a, b] >= 0``.
    """
    k = dist.shape[0]
    following = np.zeros_like(frontier)
    following_rows = np.zeros(k, dtype=bool)
    active = np.flatnonzero(frontier_rows)
    rows = max(1, limit // k)
    for r0 in range(0, len(active), rows):
        block = active[r0 : r0 + rows]
        fi, fj = np.nonzero(frontier[block])
        fi = block[fi]
        # Upper pushes from s = fi (pair (s, b) = (fi, fj)); lower from p = fj.
        nodes = fi if upper else fj
        for part, owner, other, w in _expand(nodes, adjacency, limit):
            i, j = fi[part][owner], fj[part][owner]
            if upper:
                a, b = other, j
                tight = w + dist[i, j] == dist[a, b]
            else:
                a, b = i, other
                tight = dist[i, j] + w == dist[a, b]
            ok = tight & (a != b)
            a, b = a[ok], b[ok]
            ok = ~dominated[a, b]
            a, b = a[ok], b[ok]
            dominated[a, b] = True
            d_ab = dist[a, b]
            flips = d_ab < 0 if upper else d_ab >= 0
            following[a[flips], b[flips]] = True
            following_rows[a[flips]] = True
    return following, following_rows


def _block_rows(k: int) -> int:
    """Rows of length ``k`` per working block: about ``k / _BLOCK_FRACTION``."""
    return max(1, max(k * k // _BLOCK_FRACTION, _MIN_BLOCK) // max(k, 1))


def _group_blocks(keys: npt.NDArray[np.int64], block: int) -> list[tuple[int, int]]:
    """Cut sorted ``keys`` into runs of about ``block`` items that never split a key."""
    if len(keys) == 0:
        return []
    bounds = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    cuts = [0]
    for b in bounds[1:]:
        if b - cuts[-1] >= block:
            cuts.append(int(b))
    cuts.append(len(keys))
    return list(zip(cuts[:-1], cuts[1:], strict=False))


def _or_rows_by_group(
    out: np.ndarray, keys: np.ndarray, hit: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``out[key] |= OR of the rows of hit with that key`` (keys sorted).

    Returns:
        ``(k,)`` bool each: the rows and the columns of ``out`` that gained a True.
    """
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    targets = keys[starts]
    merged = np.logical_or.reduceat(hit, starts, axis=0)
    gained = merged & ~out[targets, :]
    out[targets, :] |= merged
    rows = np.zeros(out.shape[0], dtype=bool)
    rows[targets] = gained.any(axis=1)
    return rows, gained.any(axis=0)
