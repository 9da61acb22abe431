"""Test oracles for dynamic controllability: an exhaustive game, a naive rule closure, generators.

Networks here are plain integers: a requirement is ``(i, j, lo, hi)`` meaning
``lo <= t_j - t_i <= hi`` (``None`` for an infinite bound), a contingent link is
``(a, c, lo, hi)``. :func:`to_api` turns them into the inputs of
:func:`chekhov_compile.dc.check_dynamic_controllability` (one unit = one second).

- :func:`brute_force_dc` decides DC by searching the execution game exhaustively.
- :func:`closure_dc` is the naive baseline: the five reduction rules of Morris &
  Muscettola (2005) / Morris (2006) applied to the whole network, with a full
  Floyd-Warshall APSP after every round, until nothing changes.
- :func:`random_dc_network` draws large networks that are DC by construction.
"""

from __future__ import annotations

import math
from functools import cache
from itertools import chain, combinations

import numpy as np
from scipy.sparse.csgraph import NegativeCycleError, csgraph_from_dense, floyd_warshall

from chekhov_compile.dc import ContingentLink
from chekhov_compile.temporal import TemporalConstraint

Requirement = tuple[int, int, int | None, int | None]
Link = tuple[int, int, int, int]


def to_api(
    n: int, requirements: list[Requirement], links: list[Link]
) -> tuple[list[str], list[TemporalConstraint], list[ContingentLink]]:
    """Return ``(event_names, constraints, links)`` for the checker; one unit is 1 s."""
    names = [f"e{i}" for i in range(n)]
    constraints = [
        TemporalConstraint(
            i,
            j,
            -math.inf if lo is None else float(lo),
            math.inf if hi is None else float(hi),
            f"constraints[{k}] (e{i} -> e{j})",
        )
        for k, (i, j, lo, hi) in enumerate(requirements)
    ]
    contingent = [
        ContingentLink(a, c, float(lo), float(hi), f"links[{k}] (e{a} => e{c})")
        for k, (a, c, lo, hi) in enumerate(links)
    ]
    return names, constraints, contingent


def _subsets(items: list[int]) -> list[tuple[int, ...]]:
    return list(chain.from_iterable(combinations(items, r) for r in range(len(items) + 1)))


def game_horizon(requirements: list[Requirement], links: list[Link]) -> int:
    """``H``: the sum of every finite bound's magnitude, requirements and links."""
    total = sum(abs(b) for _, _, lo, hi in requirements for b in (lo, hi) if b is not None)
    return total + sum(hi for _, _, _, hi in links)


def brute_force_dc(
    n: int, requirements: list[Requirement], links: list[Link], horizon: int | None = None
) -> bool:
    """Decide dynamic controllability by exhaustive search of the execution game.

    The game, on integer instants ``t = 0, 1, ..., H``: at each instant the world first
    reveals which contingent events happen now (any whose duration so far lies in its
    link's ``[lo, hi]``; it must at ``hi``), then the executive executes any set of pending
    executable events, having seen those; an activation executed now with ``lo = 0`` lets
    the world reveal its contingent event at this same instant, and the executive move
    again. This is the same-instant reaction of Morris (2006), the semantics under which
    "no semi-reducible negative cycle" characterizes DC. The executive wins if every event
    gets executed and every requirement holds. By translation the first event is at 0.

    Why integer instants and durations are exact here: for integer bounds both answers
    agree with real-valued DC. If the network is DC, the earliest-first dispatch of its
    dispatchable form (integer weights) executes each event at a sum of integers when the
    durations are integers, so an integer strategy exists; the time of an event is then a
    path length of the network, at most ``H`` = :func:`game_horizon`. If it is not DC, the
    semi-reducible negative cycle defeats every strategy, integer ones included, with
    durations set to the links' bounds, which are integers. The test suite also checks
    that doubling ``H`` changes no verdict on a sample.

    Args:
        n: number of events.
        requirements: ``(i, j, lo, hi)``, ``lo <= t_j - t_i <= hi`` (None: unbounded).
        links: ``(a, c, lo, hi)``, contingent ``a => c`` in ``[lo, hi]``.
        horizon: the last instant (default :func:`game_horizon`).

    Returns:
        True iff the executive has a winning strategy.
    """
    link_of = {c: (a, lo, hi) for a, c, lo, hi in links}
    executable = [i for i in range(n) if i not in link_of]
    last = game_horizon(requirements, links) if horizon is None else horizon

    def consistent(times: tuple[int | None, ...]) -> bool:
        for i, j, lo, hi in requirements:
            ti, tj = times[i], times[j]
            if ti is None or tj is None:
                continue
            if (lo is not None and tj - ti < lo) or (hi is not None and tj - ti > hi):
                return False
        return True

    def still_possible(times: tuple[int | None, ...], t: int) -> bool:
        """Can the pending events, all at ``>= t``, still meet the requirements?"""
        for i, j, lo, hi in requirements:
            ti, tj = times[i], times[j]
            if ti is not None and tj is None and hi is not None and t - ti > hi:
                return False
            if ti is None and tj is not None and lo is not None and tj - t < lo:
                return False
        return True

    def fresh_after(times: tuple[int | None, ...], started: tuple[int, ...]) -> frozenset[int]:
        return frozenset(
            c for c, (a, lo, _) in link_of.items() if a in started and lo == 0 and times[c] is None
        )

    @cache
    def world(t: int, times: tuple[int | None, ...], fresh: frozenset[int] | None) -> bool:
        """True iff the executive wins whatever the world reveals now (``fresh``: only those)."""
        forced: list[int] = []
        optional: list[int] = []
        for c, (a, lo, hi) in link_of.items():
            ta = times[a]
            if times[c] is not None or ta is None or t - ta < lo or (fresh and c not in fresh):
                continue
            if fresh is not None and c not in fresh:
                continue
            (forced if t - ta == hi else optional).append(c)
        for extra in _subsets(optional):
            revealed = (*forced, *extra)
            if not revealed:
                if not executive(t, times):
                    return False
                continue
            new = tuple(t if k in revealed else v for k, v in enumerate(times))
            if not consistent(new):
                return False
            more = fresh_after(new, revealed)
            if not (world(t, new, more) if more else executive(t, new)):
                return False
        return True

    @cache
    def executive(t: int, times: tuple[int | None, ...]) -> bool:
        """True iff some set of pending executable events executed now wins."""
        if all(v is not None for v in times):
            return True
        pending = [i for i in executable if times[i] is None]
        started = any(v is not None for v in times)
        for chosen in _subsets(pending):
            if not chosen and not started:
                continue  # the first event happens at 0
            new = tuple(t if k in chosen else v for k, v in enumerate(times))
            if not consistent(new):
                continue
            fresh = fresh_after(new, chosen)
            if fresh:
                if world(t, new, fresh):
                    return True
                continue
            if all(v is not None for v in new):
                return True
            if t < last and still_possible(new, t + 1) and world(t + 1, new, None):
                return True
        return False

    return executive(0, (None,) * n)


# ---------------------------------------------------------------------------------------
# The naive baseline: every rule on the whole network, full APSP after every round


def closure_dc(n: int, requirements: list[Requirement], links: list[Link]) -> bool:
    """Decide DC by closing the network under the reduction rules, with full APSP each round.

    Ordinary distances ``D`` (n, n) and waits ``W`` (n, k) (``W[x, c]``: ``x -> A_c``
    labelled ``C_c``, seeded with the upper-case edges) are closed under no case (APSP of
    ``D``), upper case (``W <- D (min,+) W``), lower case, cross case and label removal,
    until a round changes nothing; the network is DC iff the AllMax projection (waits as
    ordinary edges, every duration at its maximum) is then consistent (Morris & Muscettola
    2005; Morris 2006). Pseudo-polynomial in general; a round costs ``O(n^3)``.

    Returns:
        True iff the network is dynamically controllable.
    """
    k = len(links)
    inf = math.inf
    d = np.full((n, n), inf)
    np.fill_diagonal(d, 0.0)
    for i, j, lo, hi in requirements:
        if hi is not None:
            d[i, j] = min(d[i, j], hi)
        if lo is not None:
            d[j, i] = min(d[j, i], -lo)
    if np.any(np.diag(d) < 0):
        return False
    w = np.full((n, k), inf)
    act = np.array([a for a, _, _, _ in links], dtype=np.int64)
    cont = np.array([c for _, c, _, _ in links], dtype=np.int64)
    low = np.array([lo for _, _, lo, _ in links], dtype=float)
    high = np.array([hi for _, _, _, hi in links], dtype=float)
    w[cont, np.arange(k)] = -high
    for _ in range(10 * (n + k) + 10):
        try:
            d = _apsp(d)  # no case
        except NegativeCycleError:
            return False
        w_old = w.copy()
        d_old = d.copy()
        for c in range(k):  # upper case: x -> y ordinary, y -> A_c wait
            ys = np.flatnonzero(np.isfinite(w[:, c]))
            if len(ys):
                w[:, c] = np.minimum(w[:, c], np.min(d[:, ys] + w[ys, c], axis=1))
        for c in range(k):  # lower case: A_c -c:l-> C_c -(negative)-> z
            row = d[cont[c]]
            neg = row < 0
            d[act[c], neg] = np.minimum(d[act[c], neg], low[c] + row[neg])
            wrow = w[cont[c]].copy()  # cross case: C_c -> A_c' labelled C_c', c' != c
            wrow[c] = inf
            neg = wrow < 0
            w[act[c], neg] = np.minimum(w[act[c], neg], low[c] + wrow[neg])
        removable = w >= -low[None, :]  # label removal
        for c in range(k):
            rows = np.flatnonzero(removable[:, c] & np.isfinite(w[:, c]))
            d[rows, act[c]] = np.minimum(d[rows, act[c]], w[rows, c])
        if np.any(np.diag(d) < 0) or np.any(w[act, np.arange(k)] < 0):
            return False  # a negative self-loop (a wait of A_c on itself never ends)
        if np.array_equal(d, d_old) and np.array_equal(w, w_old):
            break
    else:
        raise AssertionError("the rule closure did not reach a fixpoint")
    allmax = d.copy()
    for c in range(k):
        allmax[:, act[c]] = np.minimum(allmax[:, act[c]], w[:, c])
        allmax[act[c], cont[c]] = min(allmax[act[c], cont[c]], high[c])
    try:
        _apsp(allmax)
    except NegativeCycleError:
        return False
    return True


def _apsp(d: np.ndarray) -> np.ndarray:
    """Floyd-Warshall of a dense matrix with ``inf`` for no edge (a dense 0 would be none)."""
    return floyd_warshall(csgraph_from_dense(d, null_value=np.inf), directed=True)


# ---------------------------------------------------------------------------------------
# Large random networks that are DC by construction


def random_dc_network(
    rng: np.random.Generator,
    n: int,
    contingent_fraction: float = 0.1,
    constraints_per_event: float = 3.0,
    local_fraction: float = 0.9,
) -> tuple[int, list[Requirement], list[Link]]:
    """Draw a network that a simple dynamic strategy is known to satisfy.

    A hidden schedule, increasing with the event index on an integer grid; a share of the
    events made contingent on an earlier event (link bounds around the hidden duration),
    each followed by a *reactive* executable event that must come 0 to 2 after it (so
    reacting is needed). Every event has an uncertainty radius ``r``: 0 for the free
    events, ``r(A) + hi - lo`` for a contingent event, ``r(C) + 1`` for its follower. The
    requirements, mostly between events at most 8 apart in index (``local_fraction``), the
    rest between random pairs, bound the hidden difference with a slack of at least
    ``r(i) + r(j)``. Executing the free events at their hidden times and each follower 1
    after its contingent event meets them all, whatever the durations: the network is DC.

    Returns:
        ``(n, requirements, links)`` in integer units.
    """
    hidden = np.cumsum(rng.integers(1, 6, size=n))
    hidden -= hidden[0]
    k = round(contingent_fraction * n)
    role = np.zeros(n, dtype=np.int64)  # 0 free, 1 contingent, 2 follower
    chosen: list[int] = []
    for c in rng.permutation(np.arange(2, n - 1)):
        if len(chosen) == k:
            break
        if role[c] == 0 and role[c + 1] == 0:
            role[c], role[c + 1] = 1, 2
            chosen.append(int(c))
    radius = np.zeros(n, dtype=np.int64)
    links: list[Link] = []
    requirements: list[Requirement] = []
    for c in sorted(chosen):
        earlier = np.flatnonzero(role[:c] != 2)
        a = int(rng.choice(earlier))
        dur = int(hidden[c] - hidden[a])
        lo = max(0, dur - int(rng.integers(0, 3)))
        hi = dur + int(rng.integers(1, 4))
        links.append((a, c, lo, hi))
        radius[c] = radius[a] + hi - lo
        hidden[c + 1] = hidden[c] + 1
        radius[c + 1] = radius[c] + 1
        requirements.append((c, c + 1, 0, 2))
    for _ in range(round(constraints_per_event * n)):
        i = int(rng.integers(0, n))
        if rng.random() < local_fraction:  # plans mostly constrain events close in time
            j = int(np.clip(i + rng.integers(1, 9) * rng.choice([-1, 1]), 0, n - 1))
        else:
            j = int(rng.integers(0, n))
        if i == j:
            continue
        diff = int(hidden[j] - hidden[i])
        slack = int(radius[i] + radius[j])
        lo = diff - slack - int(rng.integers(0, 4))
        hi = diff + slack + int(rng.integers(0, 4))
        roll = rng.random()
        requirements.append((i, j, None if roll < 0.15 else lo, None if 0.15 <= roll < 0.3 else hi))
    return n, requirements, links
