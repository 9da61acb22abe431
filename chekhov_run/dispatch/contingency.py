"""Contingent events at run time: event windows on the dynamically controllable network.

A plan with contingent links (``qcp.contingent``) is dispatched on its DC network
(``qcp.dc_events``, ``qcp.dc_edges``, ``qcp.waits``; Morris 2014, dispatchable form), not on
the STN projection the rest of the plan uses (``dispatchable_edges`` treats a link as the
requirement ``[l, u]``, which would let the executive schedule the world's event).
:class:`ContingentWindows` offers the interface of
:class:`~chekhov_run.core.schedule.EventWindows`, in exact integer ticks of
``1 / qcp.ticks_per_second`` s (the compiler's):

- **Executable events** keep a window ``[lb, ub]``, narrowed by local propagation along
  the DC network's ordinary edges from every event that has happened, executed or
  observed (``ub[y] ≤ t_x + w(x → y)``, ``lb[y] ≥ t_x − w(y → x)``). One is enabled once
  every event it must follow has happened (a negative edge; a non-positive edge to a
  contingent event; a wait's anchor) and ``now ≥ lb``.
- **Waits** ``(waiter, anchor, release, δ)``: while ``release`` has not happened, the
  waiter's ``lb`` is at least ``t(anchor) + δ``; once it has, the wait is gone (the
  ordinary edges from ``release`` take over).
- **Contingent events** are never executed: the plant reports them
  (:meth:`ContingentWindows.observe`). Each must happen inside its link's window
  ``[t_A + l, t_A + u]`` (or, once predicted, ``[p − a, p + a]``) and inside the window the
  fired events give it; otherwise the run aborts with a message naming it.
- **Predictions** (a link observed early, ``lead`` L, ``accuracy`` a): the DC network has
  a prediction event ``P`` per such link (``A ⇒ P ∈ [l − L, u − L]``, ``P ⇒ B ∈ [L − a,
  L + a]``, :func:`chekhov_compile.dc.with_prediction`). The plant's latest prediction
  ``p`` (claimed accuracy ``acc ≤ a``; a coarser one does not count) makes ``P`` happen at
  ``p − L`` as soon as ``p − now ≤ L``; ``B``'s window is then ``[p − acc, p + acc]``.
  A prediction that the plan cannot meet (outside ``[t_A + l, t_A + u]``, or outside what
  the windows of the executable events tied to ``B`` allow) aborts before ``B`` happens:
  ``ball_arrives predicted at 1.62 s; kick can happen in [2.05, 2.70] s, ...``.

**Reaction slack.** The DC semantics let an executable event happen at the very instant
of an observation. The dispatcher learns what the plant observed during a control period
at the next tick, and acts then: up to one period Δ after the event. Every bound stays
exact (nothing fires outside its window); a plan whose constraints leave an executable
event less than that after an observation (``ub < now`` once the observation is
propagated) aborts, naming the event and its window.

:func:`chekhov_run.dispatch.intake.take_in` is the dispatcher's side: at each tick, the
plant's observations in, the targets an observation moved chosen again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from chekhov_run.core.dcnetwork import network_of, tighten
from chekhov_run.dispatch.records import PredictionRecord
from chekhov_run.exceptions import DispatchError, ScheduleError
from chekhov_run.io.artifact import QualitativeControlPlan

__all__ = ["ContingentWindows"]

INF = math.inf


@dataclass
class _Predicted:
    """A plant's prediction of a contingent event, kept until it counts."""

    made: float  # [s] when the plant made it
    predicted: int  # [ticks]
    accuracy: int  # [ticks]


class ContingentWindows:
    """Windows of a plan's events on its dynamically controllable network.

    The dispatcher's interface is :class:`~chekhov_run.core.schedule.EventWindows`': indices
    are the plan's events (``qcp.events``); prediction events live on past them,
    internally. Times in and out are seconds on the dispatcher's clock; inside, integer
    ticks.

    Args:
        qcp: a compiled plan with contingent links.

    Raises:
        DispatchError: the plan has no contingent links or its DC network names an event
            twice.
    """

    def __init__(self, qcp: QualitativeControlPlan) -> None:
        if not qcp.contingent:
            raise DispatchError(f"plan {qcp.plan_name!r} has no contingent links")
        self.qcp = qcp
        net = network_of(qcp)
        self.network = net
        self.tps = net.tps
        self.names = net.names
        self.n = net.n
        m = len(self.names)
        self.index = {name: k for k, name in enumerate(self.names)}
        self._out = net.out
        self._in = net.into
        # The DC network's links: A => B, or A => P and P => B for a predicted one.
        self.links = list(net.links)
        self.link_into = net.link_into()  # contingent event -> the link it finishes
        self.lead = net.lead  # plan link -> lead [ticks]
        self.accuracy = net.accuracy  # plan link -> the plan's accuracy [ticks]
        self.contingent = net.contingent
        self._waits = net.waits
        self._follow = net.follow
        self._lb: list[float] = [-INF] * m  # [ticks], from the ordinary edges
        self._ub: list[float] = [INF] * m
        self._range: list[tuple[float, float] | None] = [None] * m  # a contingent event's
        self._time: list[int | None] = [None] * m  # [ticks] once it happened
        self._left = self.n  # plan events not yet happened
        self._latest: dict[int, _Predicted] = {}  # plan link -> latest counted prediction
        self._coarse: dict[int, float] = {}  # plan link -> accuracy of a refused one [s]
        self.predictions: list[PredictionRecord] = []
        self._projected: list[tuple[float, float]] | None = None  # planning windows, cached
        # Executable plan events tied to each contingent event by an ordinary edge.
        self._tied: dict[int, list[int]] = {}
        for c in self.contingent:
            ys = {j for j, _ in self._out[c]} | {i for i, _ in self._in[c]}
            self._tied[c] = sorted(y for y in ys if y < self.n and y not in self.contingent)

    # -- units ----------------------------------------------------------------------------

    def ticks(self, t: float) -> int:
        """Return ``t`` [s] in integer ticks (rounded, as the compiler does)."""
        return round(t * self.tps)

    def seconds(self, t: float) -> float:
        """Return ``t`` [ticks] in seconds (``±inf`` unchanged)."""
        return t / self.tps if math.isfinite(t) else t

    def _span(self, lo: float, hi: float) -> str:
        """``[lo, hi] s`` of two tick counts, as messages write windows."""
        return f"[{_fmt(self.seconds(lo))}, {_fmt(self.seconds(hi))}] s"

    # -- the interface of EventWindows ----------------------------------------------------

    @property
    def n_events(self) -> int:
        """Number of plan events."""
        return self.n

    def is_contingent(self, i: int) -> bool:
        """Whether plan event ``i`` is the world's (the plant reports it)."""
        return i in self.contingent

    def _window(self, k: int) -> tuple[float, float]:
        """Window of DC event ``k`` [ticks]: its edges, its waits, its link's range."""
        lb, ub = self._lb[k], self._ub[k]
        for anchor, release, delay in self._waits[k]:
            ta = self._time[anchor]
            if ta is not None and self._time[release] is None:
                lb = max(lb, ta + delay)
        span = self._range[k]
        if span is not None:
            lb, ub = max(lb, span[0]), min(ub, span[1])
        return lb, ub

    def window(self, i: int) -> tuple[float, float]:
        """Return event ``i``'s current window ``(lb, ub)`` [s], waits included."""
        lb, ub = self._window(i)
        return self.seconds(lb), self.seconds(ub)

    def planning_window(self, i: int) -> tuple[float, float]:
        """Return where event ``i`` should happen [s], for the choice of its target.

        The firing rule uses :meth:`window`: bounds from the events that happened. A target
        should also suit the events still to come, so this is the window of ``i`` in the
        network's projection (:meth:`_projection`): every event that happened fixed, every
        contingent event still to come free in its current range ``[c_lo, c_hi]`` (its
        link's, or its prediction's), the waits in force, propagated over all the DC
        network's ordinary edges. An executable event tied to a contingent one by an edge
        first gets the *robust* bounds ``t_i ≤ c_lo + w(c → i)``, ``t_i ≥ c_hi − w(i → c)``
        (a kick aimed there meets the ball wherever it comes in the prediction's
        accuracy), when they leave a consistent projection; else the projection without
        them (a finish that must follow the ball aims where the ball can come); when even
        that is empty, the window.
        """
        if self._projected is None:
            self._projected = self._projection(robust=True) or self._projection(robust=False)
        if self._projected is None:
            lb, ub = self._window(i)
        else:
            lb, ub = self._projected[i]
        return self.seconds(lb), self.seconds(ub)

    def _projection(self, robust: bool) -> list[tuple[float, float]] | None:
        """Bounds [ticks] of every DC event in the projection, or None if it is empty."""
        m = len(self.names)
        lb: list[float] = []
        ub: list[float] = []
        for k in range(m):
            t = self._time[k]
            if t is not None:
                lo, hi = float(t), float(t)
            elif k in self.contingent and self._range[k] is None:
                lo, hi = self._lb[k], self._ub[k]  # its link not yet started
            else:
                lo, hi = self._window(k)
            lb.append(lo)
            ub.append(hi)
        if robust:
            for c in self.contingent:
                if self._time[c] is not None or self._range[c] is None:
                    continue
                clo, chi = lb[c], ub[c]
                for j, w in self._out[c]:
                    if self._time[j] is None and j not in self.contingent:
                        ub[j] = min(ub[j], clo + w)
                for j, w in self._in[c]:
                    if self._time[j] is None and j not in self.contingent:
                        lb[j] = max(lb[j], chi - w)
        return tighten(self._out, lb, ub)

    def executed_time(self, i: int) -> float | None:
        """Return when event ``i`` happened [s], or None if it has not yet."""
        t = self._time[i]
        return None if t is None else self.seconds(t)

    def is_executed(self, i: int) -> bool:
        """Whether event ``i`` has happened (executed or observed)."""
        return self._time[i] is not None

    def waits_for(self, i: int) -> list[int]:
        """Return the plan events ``i`` must follow (prediction events left out)."""
        return [j for j in self._follow[i] if j < self.n]

    def enabled(self, i: int, now: float) -> bool:
        """Whether the dispatcher may execute event ``i`` at ``now`` [s].

        Never for a contingent event; else as :meth:`EventWindows.enabled`, with the waits.
        """
        if i in self.contingent or self._time[i] is not None:
            return False
        if any(self._time[j] is None for j in self._follow[i]):
            return False
        return self.ticks(now) >= self._window(i)[0]

    def enabled_events(self, now: float) -> list[int]:
        """Return every event the dispatcher may execute at ``now`` [s], in index order."""
        return [i for i in range(self.n) if self.enabled(i, now)]

    def pending_events(self) -> list[int]:
        """Return the plan events that have not happened yet (contingent ones included)."""
        return [i for i in range(self.n) if self._time[i] is None]

    @property
    def n_pending(self) -> int:
        """How many plan events have not happened yet (contingent ones included)."""
        return self._left

    def deadline(self) -> float:
        """Return the earliest upper bound among the plan events still to come [s]."""
        return min((self.window(i)[1] for i in self.pending_events()), default=INF)

    def first_overdue(self, now: float, slack: float) -> int | None:
        """Return the lowest-index executable event to come with ``now > ub + slack``.

        Contingent events are left out: :meth:`overdue` names those. A scan over the plan
        events (contingent plans are short; :class:`EventWindows` answers without one).
        """
        for i in self.pending_events():
            if i not in self.contingent and now > self.window(i)[1] + slack:
                return i
        return None

    def execute(self, i: int, t: float) -> None:
        """Record that the dispatcher executed event ``i`` at ``t`` [s]; propagate.

        Raises:
            ScheduleError: ``i`` is contingent or already happened, an event it must
                follow has not, or ``t`` lies outside its window.
        """
        if i in self.contingent:
            raise ScheduleError(f"event {self.names[i]} is contingent: the world schedules it")
        if self._time[i] is not None:
            raise ScheduleError(f"event {self.names[i]} already happened")
        missing = [self.names[j] for j in self._follow[i] if self._time[j] is None]
        if missing:
            raise ScheduleError(
                f"event {self.names[i]} must follow {', '.join(missing)}, not happened yet"
            )
        tick = self.ticks(t)
        lb, ub = self._window(i)
        if not lb <= tick <= ub:
            raise ScheduleError(
                f"event {self.names[i]} at {t:.6f} s is outside its window {self._span(lb, ub)}"
            )
        self._happen(i, tick)

    def _happen(self, k: int, tick: int) -> None:
        """Record that DC event ``k`` happened at ``tick``; propagate along its edges."""
        self._time[k] = tick
        if k < self.n:
            self._left -= 1
        self._projected = None
        for y, w in self._out[k]:
            self._ub[y] = min(self._ub[y], tick + w)
        for y, w in self._in[k]:
            self._lb[y] = max(self._lb[y], tick - w)
        for link in self.links:
            if link.activation == k:
                self._range[link.contingent] = (tick + link.lo, tick + link.hi)

    # -- observations ---------------------------------------------------------------------

    def observe(self, event: str, t: float, now: float) -> str | None:
        """The plant reports that contingent ``event`` happened at ``t`` [s].

        Args:
            event: the event's name (an event that is not contingent is ignored).
            t: when it happened [s], on the dispatcher's clock.
            now: the current tick [s].

        Returns:
            None, or why the run must abort (one line).
        """
        b = self.index.get(event)
        if b is None or b not in self.contingent or self._time[b] is not None:
            return None
        link = self.link_into[b]
        k = link.plan
        plan_link = self.qcp.contingent[k]
        label = self._label(k)
        tick = self.ticks(t)
        a = plan_link.from_event
        ta = self._time[self.index[a]]
        if ta is None:
            return f"{event} happened at {_fmt(t)} s before {a}, which starts its link {label}"
        if plan_link.prediction is not None and self._time[link.activation] is None:
            return (
                f"{event} happened at {_fmt(t)} s before it was predicted: the plan expects a "
                f"prediction {plan_link.lead:g} s ahead ({label}){self._coarse_note(k)}"
            )
        span = self._range[b]
        assert span is not None  # its activation happened
        if not span[0] <= tick <= span[1]:
            rec = next((r for r in reversed(self.predictions) if r.event == event), None)
            if rec is not None:
                return (
                    f"{event} happened at {_fmt(t)} s, predicted at {_fmt(rec.predicted)} s "
                    f"± {rec.accuracy:.3g} s: it missed by {_fmt(abs(t - rec.predicted))} s "
                    f"({label})"
                )
            return (
                f"{event} happened at {_fmt(t)} s, outside its window {self._span(*span)} "
                f"({plan_link.lo:g} to {plan_link.hi:g} s after {a} at "
                f"{_fmt(self.seconds(ta))} s, {label})"
            )
        lb, ub = self._lb[b], self._ub[b]
        if not lb <= tick <= ub:
            return (
                f"{event} happened at {_fmt(t)} s; the events fired so far need it in "
                f"{self._span(lb, ub)} ({label})"
            )
        self._happen(b, tick)
        for rec_index, rec in enumerate(self.predictions):
            if rec.event == event and math.isnan(rec.actual):
                self.predictions[rec_index] = rec.but_actual(t)
        return self._stranded(event, t, now)

    def predict(self, event: str, made: float, predicted: float, accuracy: float) -> None:
        """The plant predicts that contingent ``event`` will happen at ``predicted`` [s].

        Kept until it counts (:meth:`update`); a later one replaces it. Ignored for a link
        the plan does not observe early, once its prediction event has happened, and when
        ``accuracy`` is not within the plan's (it is then named if no prediction comes).

        Args:
            event: the contingent event's name.
            made: when the plant made the prediction [s].
            predicted: the predicted time [s].
            accuracy: the claimed worst error [s].
        """
        b = self.index.get(event)
        if b is None or b not in self.contingent:
            return
        k = self.link_into[b].plan
        if k not in self.lead or self._time[self.link_into[b].activation] is not None:
            return
        if not (math.isfinite(predicted) and math.isfinite(accuracy)) or accuracy < 0:
            return
        if self.ticks(accuracy) > self.accuracy[k]:
            self._coarse[k] = accuracy
            return
        self._latest[k] = _Predicted(round(made, 9), self.ticks(predicted), self.ticks(accuracy))

    def update(self, now: float) -> str | None:
        """At tick ``now`` [s]: let the predictions that are due count (``p − now ≤ lead``).

        Returns:
            None, or why the run must abort (one line).
        """
        tick = self.ticks(now)
        for k, guess in list(self._latest.items()):
            if guess.predicted - tick <= self.lead[k]:
                del self._latest[k]
                message = self._prediction_happens(k, guess, now)
                if message is not None:
                    return message
        return None

    def overdue(self, now: float) -> str | None:
        """Name a contingent event or prediction overdue at tick ``now`` [s], if any.

        Called once every observation of the tick is in.

        Returns:
            None, or why the run must abort (one line).
        """
        tick = self.ticks(now)
        for link in self.links:
            c = link.contingent
            span = self._range[c]
            if self._time[c] is not None or span is None:
                continue
            lb, ub = self._window(c)
            if tick <= ub:
                continue
            k = link.plan
            plan_link = self.qcp.contingent[k]
            event = plan_link.to_event
            if link.prediction < 0 and c < self.n:
                return (
                    f"{event} has not happened by {_fmt(now)} s: the plan expects it in "
                    f"{self._span(lb, ub)} ({self._label(k)})"
                )
            guess = self._latest.get(k)
            if guess is not None:
                return self._unmeetable(k, guess.predicted, now) or (
                    f"{event} predicted at {_fmt(self.seconds(guess.predicted))} s, too late "
                    f"for the plan ({self._label(k)})"
                )
            return (
                f"{event} was not predicted by {_fmt(now)} s: the plan expects a prediction "
                f"{plan_link.lead:g} s ahead of it ({self._label(k)}){self._coarse_note(k)}"
            )
        return None

    def _coarse_note(self, k: int) -> str:
        """Why the plant's predictions of link ``k`` did not count, if they came."""
        coarse = self._coarse.get(k)
        if coarse is None:
            return ""
        return (
            f"; its predictions claimed ±{coarse:.3g} s, the plan needs "
            f"±{self.qcp.contingent[k].accuracy:g} s"
        )

    def _prediction_happens(self, k: int, guess: _Predicted, now: float) -> str | None:
        """Make link ``k``'s prediction event happen at ``predicted − lead``."""
        plan_link = self.qcp.contingent[k]
        p = self.index[str(plan_link.prediction)]
        b = self.index[plan_link.to_event]
        if self._time[self.index[plan_link.from_event]] is None:
            return (
                f"{plan_link.to_event} predicted at {_fmt(self.seconds(guess.predicted))} s "
                f"before {plan_link.from_event}, which starts its link {self._label(k)}"
            )
        message = self._unmeetable(k, guess.predicted, now)
        if message is not None:
            return message
        at = guess.predicted - self.lead[k]
        lb, ub = self._lb[p], self._ub[p]
        if not lb <= at <= ub:
            return (
                f"{plan_link.to_event} predicted at {_fmt(self.seconds(guess.predicted))} s; "
                f"the events fired so far need it predicted {plan_link.lead:g} s ahead in "
                f"{self._span(lb, ub)} ({self._label(k)})"
            )
        self._happen(p, at)
        self._range[b] = (guess.predicted - guess.accuracy, guess.predicted + guess.accuracy)
        self._projected = None
        self.predictions.append(
            PredictionRecord(
                event=plan_link.to_event,
                time=self.seconds(at),
                noticed=now,
                made=guess.made,
                predicted=self.seconds(guess.predicted),
                accuracy=self.seconds(guess.accuracy),
            )
        )
        return self._stranded(f"the prediction of {plan_link.to_event}", self.seconds(at), now)

    def _unmeetable(self, k: int, predicted: int, now: float | None = None) -> str | None:
        """Why the plan cannot meet link ``k``'s event at ``predicted`` [ticks], or None.

        First the executable events tied to it (their windows now, and not before ``now``),
        then the link's own window.
        """
        plan_link = self.qcp.contingent[k]
        event = plan_link.to_event
        b = self.index[event]
        head = f"{event} predicted at {_fmt(self.seconds(predicted))} s"
        floor = -INF if now is None else self.ticks(now)
        for y in self._tied[b]:
            ty = self._time[y]
            lb, ub = (ty, ty) if ty is not None else self._window(y)
            if ty is None:
                lb = max(lb, floor)
            # t_b - t_y <= w(y -> b) and t_y - t_b <= w(b -> y)
            lo, hi = -INF, INF
            for j, w in self._out[b]:
                if j == y:
                    lo = max(lo, lb - w)
            for j, w in self._in[b]:
                if j == y:
                    hi = min(hi, ub + w)
            if not lo <= predicted <= hi:
                return (
                    f"{head}; {self.names[y]} can happen in {self._span(lb, ub)}, which needs "
                    f"{event} in {self._span(lo, hi)}"
                )
        ta = self._time[self.index[plan_link.from_event]]
        if ta is not None:
            lo, hi = ta + self.ticks(plan_link.lo), ta + self.ticks(plan_link.hi)
            if not lo <= predicted <= hi:
                return (
                    f"{head}; {self._label(k)} lets it happen in {self._span(lo, hi)} "
                    f"({plan_link.lo:g} to {plan_link.hi:g} s after {plan_link.from_event} "
                    f"at {_fmt(self.seconds(ta))} s)"
                )
        return None

    def _stranded(self, what: str, t: float, now: float) -> str | None:
        """After ``what`` at ``t`` [s]: an executable event whose window closed, or None."""
        tick = self.ticks(now)
        for y in range(self.n):
            if y in self.contingent or self._time[y] is not None:
                continue
            lb, ub = self._window(y)
            if ub < lb or ub < tick:
                late = (
                    f" and the dispatcher, reacting at {_fmt(now)} s, is too late for it"
                    if lb <= ub
                    else ""
                )
                return (
                    f"after {what} at {_fmt(t)} s, {self.names[y]} can no longer happen: its "
                    f"window is {self._span(lb, ub)}{late}"
                )
        return None

    def _label(self, k: int) -> str:
        link = self.qcp.contingent[k]
        return f"constraints[{link.constraint}] ({link.from_event} -> {link.to_event})"


def _fmt(t: float) -> str:
    """A time [s] for messages: 2 decimals on the 10 ms grid, 3 off it (``1.62``, ``1.734``)."""
    if not math.isfinite(t):
        return str(t)
    text = f"{t:.3f}"
    return text[:-1] if text.endswith("0") else text
