"""Event time windows for dispatching a minimal dispatchable temporal graph.

Each event keeps a window ``[lb, ub]`` [s]. When event ``x`` happens at ``t``, only its
own edges of the dispatchable graph are propagated (Muscettola et al. 1998):

- ``ub[y] = min(ub[y], t + w(x -> y))`` for every edge ``x -> y``;
- ``lb[y] = max(lb[y], t - w(y -> x))`` for every edge ``y -> x``.

An event is enabled once every event it must follow has happened: a negative edge
``i -> j`` (``t_j - t_i <= w < 0``) means ``i`` comes strictly after ``j``. Members of a
rigid component happen at or after its leader (its earliest member); a member
simultaneous with the leader (0 edges both ways) follows the lower index, the leader. On a minimal
dispatchable graph, executing enabled events inside their windows, in time order, never
violates a constraint of the plan.

**Per-event cost, not per-plan.** A tick asks which events are enabled, whether any is
overdue and whether all have happened; none of these scans the plan. The events whose
predecessors have all happened (*ready*) wait in a heap keyed by ``lb`` until a query's
``now`` reaches it, then in a small set; upper bounds sit in a heap for :meth:`deadline`;
a count says how many events are still to come. ``lb`` and ``ub`` change only on
:meth:`EventWindows.execute`, along the executed event's own edges, so every structure is
kept up to date there (stale heap entries are dropped when they surface). Results are
those of a scan over every event, in the same (index) order.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable

from chekhov_run.exceptions import ScheduleError

__all__ = ["EventWindows", "ScheduleError"]

INF = math.inf


class EventWindows:
    """Time windows of a plan's events, narrowed as events are executed.

    Times are in seconds on the dispatcher's clock; edges come from the compiled plan,
    exact to the compiler's tick, so the only error here is float rounding of sums,
    absorbed by ``tolerance``.

    Args:
        n_events: number of events.
        edges: dispatchable edges ``(i, j, w)`` meaning ``t_j - t_i <= w`` [s].
        start_event: if given, execute this event at ``start_time`` right away.
        start_time: when the start event happens [s].
        tolerance: slack allowed on window checks for float rounding [s].

    Raises:
        ValueError: an edge names an unknown event or a self loop.
    """

    __slots__ = (
        "_followers",
        "_in",
        "_lb",
        "_left",
        "_out",
        "_pending",
        "_reached",
        "_ready",
        "_time",
        "_ub",
        "_upper",
        "_waits_for",
        "tolerance",
        "visits",
    )

    def __init__(
        self,
        n_events: int,
        edges: Iterable[tuple[int, int, float]],
        start_event: int | None = None,
        start_time: float = 0.0,  # [s]
        tolerance: float = 1e-9,  # [s]
    ) -> None:
        self.tolerance = float(tolerance)
        self._lb = [-INF] * n_events  # [s]
        self._ub = [INF] * n_events  # [s]
        self._time: list[float | None] = [None] * n_events  # [s] once executed
        self._out: list[list[tuple[int, float]]] = [[] for _ in range(n_events)]
        self._in: list[list[tuple[int, float]]] = [[] for _ in range(n_events)]
        waits: list[set[int]] = [set() for _ in range(n_events)]
        zero: set[tuple[int, int]] = set()
        for i, j, w in edges:
            if not (0 <= i < n_events and 0 <= j < n_events) or i == j:
                raise ValueError(f"edge ({i}, {j}, {w}) must join two of events 0..{n_events - 1}")
            self._out[i].append((j, float(w)))
            self._in[j].append((i, float(w)))
            if w < 0:
                waits[i].add(j)
            elif w == 0:
                zero.add((i, j))
        # Simultaneous members of a rigid component (0 edges both ways): the higher index
        # waits for the lower, its leader, which carries the component's constraints.
        for i, j in zero:
            if j < i and (j, i) in zero:
                waits[i].add(j)
        self._waits_for = [sorted(s) for s in waits]
        self._followers: list[list[int]] = [[] for _ in range(n_events)]
        for i, before in enumerate(self._waits_for):
            for j in before:
                self._followers[j].append(i)
        self._pending = [len(before) for before in self._waits_for]
        self._left = n_events  # events not yet executed
        # Ready events (not executed, every event they follow executed) whose lb no query
        # has reached yet, as (lb, i), with stale entries; the others in _reached.
        self._ready: list[tuple[float, int]] = [
            (-INF, i) for i, count in enumerate(self._pending) if count == 0
        ]
        self._reached: set[int] = set()
        # (ub, i) of every finite upper bound set so far, with stale entries.
        self._upper: list[tuple[float, int]] = []
        #: Events looked at by the per-tick queries (a work counter for tests and benches).
        self.visits = 0
        if start_event is not None:
            self.execute(start_event, start_time)

    @property
    def n_events(self) -> int:
        """Number of events."""
        return len(self._lb)

    def window(self, i: int) -> tuple[float, float]:
        """Return event ``i``'s current window ``(lb, ub)`` [s]."""
        return self._lb[i], self._ub[i]

    def planning_window(self, i: int) -> tuple[float, float]:
        """Return where event ``i`` should happen [s], for the choice of its target.

        Its window: every event to come is the dispatcher's, so the window already
        suits them (:meth:`ContingentWindows.planning_window
        <chekhov_run.dispatch.contingency.ContingentWindows.planning_window>` differs).
        """
        return self.window(i)

    def executed_time(self, i: int) -> float | None:
        """Return when event ``i`` happened [s], or None if it has not yet."""
        return self._time[i]

    def is_executed(self, i: int) -> bool:
        """Whether event ``i`` has happened."""
        return self._time[i] is not None

    def waits_for(self, i: int) -> list[int]:
        """Return the events ``i`` must follow (targets of its negative edges)."""
        return list(self._waits_for[i])

    def enabled(self, i: int, now: float) -> bool:
        """Whether event ``i`` may happen at ``now`` [s].

        True iff ``i`` has not happened, every event it must follow has, and
        ``now >= lb[i]``. It does not test ``now <= ub[i]``: an overdue event stays
        enabled so that the caller can see it is late (compare with :meth:`window`).
        """
        return (
            self._time[i] is None and self._pending[i] == 0 and now >= self._lb[i] - self.tolerance
        )

    def enabled_events(self, now: float) -> list[int]:
        """Return every event enabled at ``now`` [s], in index order.

        The ready events whose ``lb`` ``now`` reaches leave the heap for the reached set;
        the reached ones still enabled at ``now`` are returned (``now`` may go back).
        """
        ready, lower, tol = self._ready, self._lb, self.tolerance
        while ready and now >= ready[0][0] - tol:
            lb, i = heapq.heappop(ready)
            self.visits += 1
            if self._time[i] is None and lb == lower[i]:
                self._reached.add(i)
        self.visits += len(self._reached)
        return sorted(i for i in self._reached if now >= lower[i] - tol)

    @property
    def n_pending(self) -> int:
        """How many events have not happened yet."""
        return self._left

    def pending_events(self) -> list[int]:
        """Return the events that have not happened yet, in index order (a scan: O(n))."""
        return [i for i, t in enumerate(self._time) if t is None]

    def deadline(self) -> float:
        """Return the earliest upper bound among events not yet executed [s] (inf if none)."""
        upper = self._upper
        while upper and (
            self._time[upper[0][1]] is not None or upper[0][0] != self._ub[upper[0][1]]
        ):
            heapq.heappop(upper)
            self.visits += 1
        self.visits += 1
        return upper[0][0] if upper else INF

    def first_overdue(self, now: float, slack: float) -> int | None:
        """Return the lowest-index event not executed with ``now > ub + slack``, or None.

        No scan unless one is overdue: ``now > deadline + slack`` first (the run then
        aborts, so the scan happens once).
        """
        if not now > self.deadline() + slack:
            return None
        return next(i for i in self.pending_events() if now > self._ub[i] + slack)

    def execute(self, i: int, t: float) -> None:
        """Record that event ``i`` happened at ``t`` [s] and propagate along its edges.

        ``ub[y] <- min(ub[y], t + w(i -> y))`` and ``lb[y] <- max(lb[y], t - w(y -> i))``.

        Raises:
            ScheduleError: ``i`` already happened, an event it must follow has not, or
                ``t`` lies outside ``[lb[i], ub[i]]`` (by more than ``tolerance``).
        """
        if self._time[i] is not None:
            raise ScheduleError(f"event {i} already happened at {self._time[i]:.6f} s")
        if self._pending[i]:
            missing = [j for j in self._waits_for[i] if self._time[j] is None]
            raise ScheduleError(
                f"event {i} must follow events {missing}, which have not happened yet"
            )
        lb, ub = self._lb[i], self._ub[i]
        if t < lb - self.tolerance:
            raise ScheduleError(
                f"event {i} at {t:.6f} s is early by {(lb - t) * 1e3:.3f} ms: "
                f"its window is [{lb:.6f}, {ub:.6f}] s"
            )
        if t > ub + self.tolerance:
            raise ScheduleError(
                f"event {i} at {t:.6f} s is late by {(t - ub) * 1e3:.3f} ms: "
                f"its window is [{lb:.6f}, {ub:.6f}] s"
            )
        self._time[i] = t
        self._left -= 1
        self._reached.discard(i)
        # Local propagation only: on a dispatchable graph it is as tight as a full pass.
        upper, times, pending = self._ub, self._time, self._pending
        for y, w in self._out[i]:
            if t + w < upper[y]:
                upper[y] = t + w
                if times[y] is None:
                    heapq.heappush(self._upper, (t + w, y))
        lower = self._lb
        for y, w in self._in[i]:
            if t - w > lower[y]:
                lower[y] = t - w
                if times[y] is None and pending[y] == 0:  # ready: wait for the new lb
                    self._reached.discard(y)
                    heapq.heappush(self._ready, (t - w, y))
        for y in self._followers[i]:
            pending[y] -= 1
            if pending[y] == 0 and times[y] is None:
                heapq.heappush(self._ready, (lower[y], y))
