"""The choice of an event's target time: score candidate finish ticks, pick one, say why not.

Pure functions over numpy arrays, with no dispatcher state: the activities finishing at
one event share one target tick ``T``; for each candidate ``T`` their states are scored
by the smallest section margin ``min_a max_t (h − N x_a)`` over their tubes ``t`` of
``CS_t(T − now)`` (Theorem 1: the goal is reachable in ``T − now`` iff the state is in
the section). A tube of a fan-out serves some successor durations ``j``; it counts only
when ``T + j`` lies in the successor's finish window, and fan-outs whose successors end
at one event agree on its tick.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "FanOut",
    "JointScore",
    "Member",
    "NoTarget",
    "candidate_ticks",
    "choose_target",
    "joint_score",
    "successor_ticks",
    "window_edges",
]

TICK_SLACK = 1e-6  # [ticks] window bounds within this of a tick count as that tick
SPAN_SLACK = 1e-9  # [s] slack of the network's bounds on a successor's duration


@dataclass(frozen=True)
class FanOut:
    """Which successor durations each tube of a fan-out serves.

    Attributes:
        serve: (n_tubes, J + 1) ``serve[t, j]``: tube ``t`` serves the successor duration
            ``j Δ``.
        successor_finish: the event at which the successor finishes.
        span: the network's bounds ``(lo, hi)`` on ``t(successor_finish) − t(finish)`` [s].
    """

    serve: np.ndarray
    successor_finish: str
    span: tuple[float, float]
    by_duration: tuple[np.ndarray, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # The tubes serving each successor duration j: a loop over j beats a
        # (tubes, n, S) cube when tubes and candidate ticks are many (a ten-step walk).
        tubes = tuple(np.flatnonzero(self.serve[:, j]) for j in range(self.serve.shape[1]))
        object.__setattr__(self, "by_duration", tubes)


@dataclass(frozen=True)
class Member:
    """One activity finishing at the event, scored at the candidate ticks.

    Attributes:
        name: the activity.
        margins: (n_tubes, n) margin of its state in each tube's section ``CS_t(T − now)``
            at each candidate tick ``T`` [m].
        fanout: its fan-out, or None (its tubes then need no agreement).
    """

    name: str
    margins: np.ndarray
    fanout: FanOut | None = None


@dataclass(frozen=True)
class JointScore:
    """The candidate ticks scored for all members together.

    Attributes:
        score: (n,) the smallest member margin per candidate tick [m].
        tubes: per member, (n,) the tube to use at each tick.
        best: per member, (n,) its own best margin per tick [m] (ignoring the others).
    """

    score: np.ndarray
    tubes: dict[str, np.ndarray]
    best: dict[str, np.ndarray]


@dataclass(frozen=True)
class NoTarget:
    """Why no candidate tick works: the member to blame and what went wrong.

    Attributes:
        culprit: the activity to report.
        margin: its best margin over the candidates [m] (negative: outside every section).
        detail: a short explanation ("each alone could, not together: ...").
    """

    culprit: str
    margin: float
    detail: str


def _first_tick(bound: float, dt: float) -> int:
    """The first tick at or after ``bound`` [s]."""
    return int(math.ceil(bound / dt - TICK_SLACK))


def _last_tick(bound: float, dt: float) -> int:
    """The last tick at or before ``bound`` [s]."""
    return int(math.floor(bound / dt + TICK_SLACK))


def window_edges(window: tuple[float, float], dt: float) -> tuple[int, int]:
    """Return the first and last tick of an event's window ``(lb, ub)`` [s].

    An infinite bound gives a tick no target reaches (±2⁶²).
    """
    lb, ub = window
    first = _first_tick(lb, dt) if math.isfinite(lb) else -(2**62)
    last = _last_tick(ub, dt) if math.isfinite(ub) else 2**62
    return first, last


def candidate_ticks(now: int, window: tuple[float, float], horizon: int, dt: float) -> np.ndarray:
    """Return the ticks an event may be targeted at: after ``now``, in its window.

    Args:
        now: the current tick (the event cannot fire at it any more).
        window: the event's window ``(lb, ub)`` [s] (either may be infinite).
        horizon: the members' fewest compiled steps: targets beyond ``now + horizon``
            have no section.
        dt: the control period Δ [s].

    Returns:
        (n,) the candidate ticks, ascending (empty when none).
    """
    first, last = window_edges(window, dt)
    return np.arange(max(now + 1, first), min(now + horizon, last) + 1)


def successor_ticks(
    ticks: np.ndarray,
    longest: int,
    window: tuple[float, float],
    dt: float,
    fixed: int | None = None,
) -> np.ndarray:
    """Return the ticks a fan-out's successor finish may take, given the candidate ``ticks``.

    Args:
        ticks: (n,) candidate ticks of the event.
        longest: the largest successor duration any member serves [ticks].
        window: the successor finish event's window ``(lb, ub)`` [s].
        dt: the control period Δ [s].
        fixed: its target tick when already chosen (another running activity finishes
            there); None lets it be re-timed.

    Returns:
        (S,) the successor finish ticks, ascending (empty when none).
    """
    first, last = window_edges(window, dt)
    out = np.arange(max(int(ticks[0]), first), min(int(ticks[-1]) + longest, last) + 1)
    if fixed is not None:
        out = out[out == fixed]
    return out


def joint_score(
    members: Sequence[Member],
    ticks: np.ndarray,
    dt: float,
    successors: Mapping[str, np.ndarray],
) -> JointScore:
    """Score each candidate tick for all ``members`` together.

    A member without fan-out takes its best tube at each tick. Members whose fan-outs
    feed successors ending at the same event ``sf`` pick one tick ``S`` of
    ``successors[sf]`` together: tube ``t`` counts at ``(T, S)`` only if it serves the
    successor duration ``S − T`` and that lies within the network's span.

    Args:
        members: the activities finishing at the event, with their margins.
        ticks: (n,) the candidate ticks.
        dt: the control period Δ [s].
        successors: per successor finish event, its candidate ticks
            (:func:`successor_ticks`).

    Returns:
        The joint score.
    """
    n = len(ticks)
    rows = np.arange(n)
    score = np.full(n, np.inf)
    tubes: dict[str, np.ndarray] = {}
    best: dict[str, np.ndarray] = {}
    groups: dict[str, list[Member]] = {}
    for m in members:
        if m.fanout is None:
            tubes[m.name] = np.argmax(m.margins, axis=0)
            best[m.name] = m.margins[tubes[m.name], rows]
            score = np.minimum(score, best[m.name])
        else:
            groups.setdefault(m.fanout.successor_finish, []).append(m)
    for sf, items in groups.items():
        candidates = successors[sf]
        if not len(candidates):
            for m in items:
                tubes[m.name] = np.zeros(n, dtype=np.int64)
                best[m.name] = np.full(n, -np.inf)
            score[:] = -np.inf
            continue
        group = np.full((n, len(candidates)), np.inf)
        per: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for m in items:
            assert m.fanout is not None
            fan = m.fanout
            lo, hi = fan.span
            n_j = fan.serve.shape[1]
            # best[j, i]: the member's best margin at tick i among the tubes serving j.
            best_j = np.full((n_j, n), -np.inf)
            tube_j = np.zeros((n_j, n), dtype=np.int64)
            for jj, serving in enumerate(fan.by_duration):
                if len(serving):
                    sub = m.margins[serving]  # (k, n)
                    arg = np.argmax(sub, axis=0)
                    best_j[jj] = sub[arg, rows]
                    tube_j[jj] = serving[arg]
            j = candidates[None, :] - ticks[:, None]  # (n, S) successor steps
            span = j * dt  # [s]
            ok = (j >= 0) & (j < n_j) & (span >= lo - SPAN_SLACK) & (span <= hi + SPAN_SLACK)
            jc = np.clip(j, 0, n_j - 1)
            value = np.where(ok, best_j[jc, rows[:, None]], -np.inf)  # (n, S)
            tube = tube_j[jc, rows[:, None]]  # (n, S)
            per[m.name] = (tube, value)
            group = np.minimum(group, value)
        pick = np.argmax(group, axis=1)  # (n,) the successor finish per tick
        for name, (tube, value) in per.items():
            tubes[name] = tube[rows, pick]
            best[name] = value.max(axis=1)
        score = np.minimum(score, group[rows, pick])
    # In the members' order: a diagnosis blames the first of equals.
    order = [m.name for m in members]
    return JointScore(score, {k: tubes[k] for k in order}, {k: best[k] for k in order})


def choose_target(
    ticks: np.ndarray,
    joint: JointScore,
    old: int | None,
    tolerance: float,
    dt: float,
    *,
    edges: tuple[int, int] | None = None,
    edge_ticks: int = 0,
) -> int | NoTarget:
    """Pick the index of the target tick in ``ticks``, or say why none works.

    Keeps ``old`` when every member's state lies in a section for it. Otherwise, when
    re-timing (``old`` set), the tick nearest ``old`` among those with at least half the
    best margin: a small error moves the event a little, not to the far end of its
    window, and the new section is not left at once. At initialisation, the tick of the
    largest margin; but when that tick lies within ``edge_ticks`` of the window's ends
    ``edges``, the tick of the largest margin at least ``edge_ticks`` inside them, if it
    has at least half the best margin. A window's end is where some constraint of the
    plan is tight: an event fired there leaves a successor none of its temporal slack
    (the kick plan's ``apex_1`` at the last tick of its window left ``touchdown_1`` a
    window of one tick, and the first deviation aborted the walk).

    Args:
        ticks: (n,) candidate ticks.
        joint: their joint score.
        old: the current target tick, or None at initialisation.
        tolerance: slack of the containment tests [m].
        dt: the control period Δ [s] (for the diagnosis's times).
        edges: the first and last tick of the event's window (:func:`window_edges`).
        edge_ticks: how many ticks an initial target keeps from ``edges`` when it can.

    Returns:
        The index into ``ticks``, or a :class:`NoTarget`.
    """
    score, best = joint.score, joint.best
    lo, hi = int(ticks[0]), int(ticks[-1])
    if old is not None and lo <= old <= hi and score[old - lo] >= -tolerance:
        return old - lo
    top = float(np.max(score))
    if old is not None and top >= -tolerance:
        good = np.flatnonzero(score >= max(0.5 * top, -tolerance))
        return int(good[np.argmin(np.abs(ticks[good] - old))])
    choice = int(np.argmax(score))
    best_margin = float(score[choice])
    if edges is not None and edge_ticks > 0 and best_margin > tolerance:
        first, last = edges[0] + edge_ticks, edges[1] - edge_ticks
        if not first <= ticks[choice] <= last:
            inner = np.flatnonzero(
                (ticks >= first) & (ticks <= last) & (score >= 0.5 * best_margin)
            )
            if inner.size:
                return int(inner[np.argmax(score[inner])])
    if best_margin >= -tolerance:
        return choice
    names = list(best)
    culprit = min(names, key=lambda m: float(np.max(best[m])))
    own = float(np.max(best[culprit]))
    if own >= -tolerance:
        culprit = min(names, key=lambda m: float(best[m][choice]))
        if best[culprit][choice] >= -tolerance:
            detail = (
                "each alone could, not together: their successors would need different finish times"
            )
        else:
            detail = (
                f"each alone could, not together: at the best time "
                f"{ticks[choice] * dt:g} s {culprit} has margin "
                f"{best[culprit][choice] * 1e3:.3g} mm"
            )
    else:
        detail = f"best margin of {culprit}: {own * 1e3:.3g} mm"
    return NoTarget(culprit, own, detail)
