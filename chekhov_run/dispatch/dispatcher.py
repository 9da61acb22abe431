"""The runtime dispatcher: schedule a plan's events and steer its SISO channels in their tubes.

Every control period Δ, at ``t = n Δ``, the dispatcher (Hofmann & Williams, "Dispatcher"):

1. **Transition.** An event fires when the windows allow it (:class:`EventWindows`:
   every event it must follow has happened and ``t ≥ lb``), the plant agrees
   (``Plant.may_finish``: the biped waits for a swing foot's touchdown) and every activity
   finishing at it is inside its tube goal, ``N x ≤ h``; it fires as early as that holds
   (``DispatchConfig.fire = "greedy"``) or not before its target ``T``
   (``"target"``), or at ``t = ub`` regardless (forced; but an activity then outside its
   goal aborts the run). Its time is propagated along its dispatchable edges, the plant
   is told which channels are driven now (``Plant.set_activities``: the biped's support
   mode follows the swinging feet), and the activities it starts are initialised.
2. **Initialisation.** The activities finishing at one event share one target time
   ``T``: the dispatcher picks ``T`` in the event's window and a tube per activity that
   maximise the smallest section margin ``min_a min_i (h_i − N_i x_a)`` of
   ``CS_a(T − t)``, the states from which the tube's goal is reachable in ``T − t``
   (Theorem 1; the choice itself is :mod:`chekhov_run.core.timing`). Then it sets the gains
   and solves the setpoint QP of Fig. 9 for the remaining time
   (:func:`chekhov_run.core.setpoint.aim_setpoint`).
3. **Monitoring.** With ``r = T − t`` left, the state must lie in ``CS(r)``. If it does
   not, the dispatcher re-times the event (beyond the paper): any ``T'`` of the event's
   current window whose sections contain every finishing activity's state; if none
   exists it aborts with a report. If the predicted end state
   ``x(T) = Φ(r) x + γ(r) v`` (``v = kp·y_set + kd·yd_set``, setpoints held) leaves the
   tube goal, the QP is solved again (``resolve="on_exit"``, the paper's rule), or it is
   solved every tick (``resolve="every_tick"``).

The dispatcher is the loop: measure, let the executor act, record, advance the plant, stop
when the plan is done, the plant falls, faults or refuses a command, or no progress is made.
What it acts with is an executor strategy: :class:`~chekhov_run.dispatch.adaptive.AdaptiveExecutor`
(the steps above; by default) or, given a :class:`~chekhov_run.dispatch.fixed.FixedSchedule`,
:class:`~chekhov_run.dispatch.fixed.FixedExecutor` (every event at its fixed tick: a
baseline). Both work on one :class:`~chekhov_run.dispatch.state.DispatchState`, the run's
mutable state, and the plan's fixed tables, :class:`~chekhov_run.dispatch.state.DispatchPlan`.
Records and the report are :mod:`chekhov_run.dispatch.records`; the options one
:class:`~chekhov_run.dispatch.config.DispatchConfig`.

**Contingent events.** A plan with contingent links is dispatched on its dynamically
controllable network (:class:`~chekhov_run.dispatch.contingency.ContingentWindows`: waits, the
world's events reported by the plant, predictions); the dispatcher never schedules a
contingent event, and acts on an observation at the tick after it (the reaction slack of
:mod:`chekhov_run.dispatch.contingency`). Targets are chosen in the windows the contingent events
still to come allow (``planning_window``), and chosen again when an observation moves a
window past one.

Plant coordinates: plan value = plant value − ``origin[system]`` (positions only), so a
plan written relative to a standing pose runs on a plant measured in the world frame.
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable, Mapping
from typing import Protocol

import numpy as np

from chekhov_run.core.schedule import EventWindows
from chekhov_run.dispatch.adaptive import AdaptiveExecutor
from chekhov_run.dispatch.channels import PlantView
from chekhov_run.dispatch.config import CLOSED_FORM, DispatchConfig
from chekhov_run.dispatch.contingency import ContingentWindows
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.dispatch.fixed import FixedExecutor, FixedSchedule
from chekhov_run.dispatch.records import AbortReport, EventRecord, Retiming, RunReport, RunTrace
from chekhov_run.dispatch.reporting import record_tick, report_of, trace_of
from chekhov_run.dispatch.running import RunningActivity, prepare_shapes
from chekhov_run.dispatch.state import DispatchPlan, DispatchState, StopWords
from chekhov_run.exceptions import DispatchError, PlantError
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.base import EventListener, ObservedEvent, Plant

__all__ = ["Dispatcher", "Executor"]


class Executor(Protocol):
    """What the loop runs at each tick: the events, then the setpoints.

    Attributes:
        stop_words: how a run the plant ends is worded.
        max_time: the default of :meth:`Dispatcher.run`'s ``max_time`` [s] (None: the
            plan's latest finite window bound plus one second).
    """

    @property
    def stop_words(self) -> StopWords:
        """How a run the plant ends is worded."""
        ...

    @property
    def max_time(self) -> float | None:
        """The default run length [s] (None: the plan's)."""
        ...

    def tick(self, states: dict[str, np.ndarray]) -> None:
        """Act at ``state.now`` on the measured ``states`` (plan coordinates, (2,) each)."""
        ...


class Dispatcher:
    """Dispatch a qualitative control plan on a plant, one control period at a time.

    Args:
        qcp: the compiled plan.
        plant: anything implementing :class:`~chekhov_run.plants.base.Plant`.
        config: the options (:data:`~chekhov_run.dispatch.config.PRESETS`); default: greedy firing,
            re-timing, ``on_exit`` QP.
        channels: plant channel of each plan system (default: the system's own name).
        origin: plant position of each system's plan origin [m] (default 0): the plan sees
            ``y − origin``, the plant gets ``y_set + origin``.
        schedule: run the fixed-schedule executor on these event ticks and tubes
            (:class:`~chekhov_run.dispatch.fixed.FixedExecutor`) instead of the flow-tube
            one (:class:`~chekhov_run.dispatch.adaptive.AdaptiveExecutor`).

    Raises:
        DispatchError: a plan system has no plant channel, or an activity's gains are not
            finite (no plant realizes them).
    """

    def __init__(
        self,
        qcp: QualitativeControlPlan,
        plant: Plant,
        config: DispatchConfig | None = None,
        *,
        channels: Mapping[str, str] | None = None,
        origin: Mapping[str, float] | None = None,
        schedule: FixedSchedule | None = None,
    ) -> None:
        started = time.perf_counter()
        self.qcp = qcp
        self.plant = plant
        self.config = config or DispatchConfig()
        self.plan = DispatchPlan.of(qcp, plant.channels, channels, origin)
        self.dispatch_state = DispatchState.start(self.plan, self.config, float(plant.time))
        self._prepare_start()
        self.view = PlantView(plant, self.plan)
        self.executor: Executor
        if schedule is None:
            listener = plant if isinstance(plant, EventListener) else None
            self.executor = AdaptiveExecutor(
                self.plan, self.config, self.dispatch_state, self.view, listener
            )
        else:
            self.executor = FixedExecutor(
                schedule, self.plan, self.config, self.dispatch_state, self.view
            )
        self.dispatch_state.startup_time = time.perf_counter() - started

    def _prepare_start(self) -> None:
        """Prepare what the first ticks need, so that none of it runs inside a tick.

        Every tube shape's geometry (:func:`~chekhov_run.dispatch.running.prepare_shapes`:
        a walk has a few dozen shapes, so that preparing a later activity between ticks
        is a translation, well under a millisecond); the geometry of the activities
        starting at the first event and of those starting when they finish (later ones
        are prepared between ticks, :meth:`DispatchState.prefetch`); and the setpoint QP's
        backend when one is configured (imported on first use else).
        """
        plan, state = self.plan, self.dispatch_state
        prepare_shapes(self.qcp.activities.values())
        first = plan.starting[self.qcp.events[0]] if self.qcp.events else []
        for name in first:
            state.activities[name].prepare()
        for name in first:
            for successor in plan.starting[state.activities[name].plan.finish]:
                state.activities[successor].prepare()
        if self.config.solver != CLOSED_FORM:
            import chekhov_run.core.setpoint  # noqa: F401  (qpsolvers: seconds to import)

    # -- the plan's tables and the run's state, as attributes ------------------------------

    @property
    def dt(self) -> float:
        """The control period Δ [s]."""
        return self.plan.dt

    @property
    def systems(self) -> tuple[str, ...]:
        """The plan's systems."""
        return self.plan.systems

    @property
    def channel(self) -> Mapping[str, str]:
        """Plant channel of each system."""
        return self.plan.channel

    @property
    def origin(self) -> Mapping[str, float]:
        """Plant position of each system's plan origin [m]."""
        return self.plan.origin

    @property
    def index(self) -> Mapping[str, int]:
        """Each event's index in ``qcp.events``."""
        return self.plan.index

    @property
    def finishing(self) -> Mapping[str, list[str]]:
        """Per event, the activities finishing at it."""
        return self.plan.finishing

    @property
    def starting(self) -> Mapping[str, list[str]]:
        """Per event, the activities starting at it."""
        return self.plan.starting

    @property
    def windows(self) -> EventWindows | ContingentWindows:
        """The event windows (the plan's STN, or its DC network)."""
        return self.dispatch_state.windows

    @property
    def contingency(self) -> ContingentWindows | None:
        """The DC network's windows of a contingent plan, else None."""
        return self.dispatch_state.contingency

    @property
    def tick(self) -> int:
        """The current tick ``n`` (``now = n Δ``)."""
        return self.dispatch_state.tick

    @tick.setter
    def tick(self, value: int) -> None:
        self.dispatch_state.tick = value

    @property
    def now(self) -> float:
        """The dispatcher's clock, ``tick · Δ`` [s]."""
        return self.dispatch_state.now

    @property
    def status(self) -> str:
        """``running``, ``succeeded`` or ``aborted``."""
        return self.dispatch_state.status

    @property
    def abort(self) -> AbortReport | None:
        """Why the run aborted (None while it has not)."""
        return self.dispatch_state.abort

    @property
    def fired(self) -> list[EventRecord]:
        """The events that happened, in order."""
        return self.dispatch_state.fired

    @property
    def retimings(self) -> list[Retiming]:
        """Every change of a target."""
        return self.dispatch_state.retimings

    @property
    def observed(self) -> list[ObservedEvent]:
        """What the plant reported, in order."""
        return self.dispatch_state.observed

    @property
    def target(self) -> dict[str, int]:
        """Target tick of each finish event whose activities run."""
        return self.dispatch_state.target

    @property
    def setpoints(self) -> dict[str, tuple[float, float]]:
        """Per system, the setpoints ``(y_set [m], yd_set [m/s])`` in force (plan coordinates)."""
        return self.dispatch_state.setpoints

    @property
    def driver(self) -> dict[str, str | None]:
        """Per system, the activity driving it (None: none)."""
        return self.dispatch_state.driver

    @property
    def disturbances(self) -> list[StateJump]:
        """The state jumps applied (a caller may add the pushes a plant delivers itself)."""
        return self.dispatch_state.disturbances

    @property
    def qp_times(self) -> list[float]:
        """Wall time of each setpoint solve [s]."""
        return self.dispatch_state.qp_times

    @property
    def tick_times(self) -> list[float]:
        """Wall time of each tick's dispatch [s]."""
        return self.dispatch_state.tick_times

    @property
    def plant_time(self) -> float:
        """Wall time spent advancing the plant [s]."""
        return self.dispatch_state.plant_time

    # -- measurements ---------------------------------------------------------------------

    def state(self, system: str) -> np.ndarray:
        """Return the measured state (y, y') of ``system`` in plan coordinates, (2,)."""
        return self.view.state(system)

    def running(self, name: str) -> RunningActivity:
        """Return the bookkeeping of activity ``name`` (its sections, tube, setpoint).

        Raises:
            KeyError: no such activity.
        """
        return self.dispatch_state.activities[name]

    def disturb(self, system: str, dy: float = 0.0, dyd: float = 0.0) -> None:
        """Jump a system's state now (``Plant.jump``: the ideal plant can, the biped not).

        Raises:
            DispatchError: unknown system.
            PlantError: the plant cannot jump states.
        """
        if system not in self.plan.channel:
            raise DispatchError(
                f"cannot disturb {system!r}: the plan's systems are {', '.join(self.systems)}"
            )
        self.view.jump(system, dy, dyd)
        self.disturbances.append(StateJump(system, self.now, float(dy), float(dyd)))

    # -- the loop -------------------------------------------------------------------------

    def run(
        self,
        *,
        before_tick: Callable[[Dispatcher], None] | None = None,
        max_time: float | None = None,  # [s]
    ) -> RunReport:
        """Dispatch until every event has fired or the run aborts.

        Args:
            before_tick: called at each tick before the dispatcher measures (disturbances).
            max_time: give up (abort) after this simulated time [s]; default: the
                executor's (the fixed schedule's last tick plus one second), else the
                latest finite window bound of the plan plus one second.

        Returns:
            The report.
        """
        started = time.perf_counter()
        state = self.dispatch_state
        if max_time is None:
            max_time = self.executor.max_time
        if max_time is None:
            max_time = self._default_max_time()
        limit = int(math.ceil(max_time / self.dt - 1e-9))
        # The run's objects allocated so far (the plan, the geometry) leave the collector's
        # view: a full collection over them, which grows with the plan, would land in a tick
        # (26 ms on a 100-step walk). Counted as start-up; the objects return at the end.
        gc.collect()
        gc.freeze()
        state.startup_time += time.perf_counter() - started
        try:
            self._loop(before_tick, max_time, limit)
        finally:
            gc.unfreeze()
        return self.report()

    def _loop(
        self, before_tick: Callable[[Dispatcher], None] | None, max_time: float, limit: int
    ) -> None:
        """Tick until the run ends or reaches tick ``limit``; prepare what comes between ticks."""
        state, words = self.dispatch_state, self.executor.stop_words
        while state.running:
            if before_tick is not None:
                before_tick(self)
            try:
                self.step()
            except PlantError as exc:
                # A command the plant refuses mid-run (a support switch it cannot make)
                # ends the run as an abort with a report, not a traceback.
                self._plant_stop(words.refused, str(exc))
            if not state.running:
                break
            if state.tick >= limit:
                pending = [self.qcp.events[i] for i in state.windows.pending_events()]
                state.stop(
                    "",
                    pending[0] if pending else "",
                    None,
                    math.nan,
                    f"no progress by {max_time:g} s; pending events: {', '.join(pending)}",
                )
                break
            started = time.perf_counter()
            if state.prefetch():
                state.prefetch_time_max = max(
                    state.prefetch_time_max, time.perf_counter() - started
                )
            started = time.perf_counter()
            state.observed.extend(self.plant.advance(self.dt))
            state.plant_time += time.perf_counter() - started
            state.tick += 1
            # A plant that can fall (the biped) says so; nothing is left to dispatch then.
            if self.plant.fallen:
                self._plant_stop(words.fell, "")
            elif fault := self.plant.fault:
                self._plant_stop(words.faulted, fault)

    def step(self) -> None:
        """Dispatch one tick at ``now``: measure, let the executor act, record the tick.

        The caller advances the plant by Δ and increments :attr:`tick` (as :meth:`run`
        does).
        """
        started = time.perf_counter()
        states = {s: self.view.state(s) for s in self.systems}
        self.executor.tick(states)
        elapsed = time.perf_counter() - started
        self.dispatch_state.tick_times.append(elapsed)
        record_tick(self.plan, self.dispatch_state, states, elapsed)

    def _default_max_time(self) -> float:
        """The plan's latest finite window bound plus one second [s].

        Without one: the longest activity's duration plus one second.
        """
        ubs = [self.qcp.window(self.qcp.events[0], e)[1] for e in self.qcp.events]
        finite = [u for u in ubs if math.isfinite(u)]
        longest = max((a.n_steps for a in self.qcp.activities.values()), default=0)
        return (max(finite) if finite else longest * self.dt) + 1.0

    def _plant_stop(self, words: str, detail: str) -> None:
        """End the run as an abort the plant caused, worded by the executor."""
        state = self.dispatch_state
        message = words.format(now=state.now, plant_time=self.plant.time, detail=detail)
        state.stop("", "", None, math.nan, message)

    # -- results --------------------------------------------------------------------------

    def trace(self) -> RunTrace:
        """Return the per-tick trace so far."""
        return trace_of(self.plan, self.dispatch_state)

    def report(self) -> RunReport:
        """Return the report of the run so far."""
        return report_of(self.plan, self.config, self.dispatch_state, type(self.plant).__name__)
