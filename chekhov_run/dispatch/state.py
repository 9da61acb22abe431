"""What the dispatch loop knows: the plan's fixed tables and the run's mutable state.

:class:`DispatchPlan` is what the loop derives from a compiled plan once, and never
changes: the systems and their plant channels, the plan origin, the activities finishing
and starting at each event. :class:`DispatchState` is everything a run changes, tick by
tick: the event windows, the running activities, the targets, the records, the trace rows,
the setpoints and the timings. The executors (:mod:`chekhov_run.dispatch.adaptive`,
:mod:`chekhov_run.dispatch.fixed`), the target choice (:mod:`chekhov_run.dispatch.targets`),
the intake of observations (:mod:`chekhov_run.dispatch.intake`) and the reports
(:mod:`chekhov_run.dispatch.reporting`) take both and update the state through its
attributes and methods.
"""

from __future__ import annotations

import bisect
import collections
import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from chekhov_run.core import timing
from chekhov_run.core.schedule import EventWindows
from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.contingency import ContingentWindows
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.dispatch.landings import Landings
from chekhov_run.dispatch.records import AbortReport, EventRecord, Retiming, TraceBuffer
from chekhov_run.dispatch.running import RunningActivity
from chekhov_run.exceptions import DispatchError
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.base import ObservedEvent

__all__ = ["DispatchPlan", "DispatchState", "StopWords", "TraceRow", "pair"]

#: One tick of the trace: time [s], (y, y', y_set, yd_set, margin) per system, the tick's
#: wall time [s], the index of each system's driving activity (-1: none), the (tube, step) of
#: each margin's section (-1: none). The run keeps them in a :class:`TraceBuffer`.
TraceRow = tuple[float, list[float], float, list[int], list[tuple[int, int]]]


@dataclass(frozen=True)
class StopWords:
    """How an executor words a run that the plant ends (``str.format`` templates).

    Each may use ``now`` (the dispatcher's clock [s]), ``plant_time`` (the plant's clock
    [s]) and ``detail`` (the plant's own words).

    Attributes:
        refused: the plant refused a command (a :class:`~chekhov_run.exceptions.PlantError`).
        fell: the plant reports a fall.
        faulted: the plant reports a fault.
    """

    refused: str
    fell: str
    faulted: str


@dataclass(frozen=True, eq=False)
class DispatchPlan:
    """What the loop reads from a plan and never changes.

    Attributes:
        qcp: the compiled plan.
        dt: the control period Δ [s].
        systems: the plan's systems, in the order of their first activity.
        channel: plant channel of each system.
        origin: plant position of each system's plan origin [m]: plan value = plant value
            − origin.
        index: each event's index in ``qcp.events``.
        finishing: per event, the activities finishing at it (plan order).
        starting: per event, the activities starting at it (plan order).
        ending_systems: per event, the system of each activity finishing at it.
        starting_systems: per event, the system of each activity starting at it.
        static_window: per event, its window relative to the plan's start in the compiled
            network [s].
        activity_index: each activity's index in ``qcp.activities`` (the trace's).
    """

    qcp: QualitativeControlPlan
    dt: float
    systems: tuple[str, ...]
    channel: Mapping[str, str]
    origin: Mapping[str, float]
    index: Mapping[str, int]
    finishing: Mapping[str, list[str]]
    starting: Mapping[str, list[str]]
    ending_systems: Mapping[str, list[str]]
    starting_systems: Mapping[str, list[str]]
    static_window: Mapping[str, tuple[float, float]]
    activity_index: Mapping[str, int]

    @classmethod
    def of(
        cls,
        qcp: QualitativeControlPlan,
        plant_channels: Collection[str],
        channels: Mapping[str, str] | None = None,
        origin: Mapping[str, float] | None = None,
    ) -> DispatchPlan:
        """Derive the tables of ``qcp`` for a plant offering ``plant_channels``.

        Raises:
            DispatchError: a plan system has no plant channel, or an activity's gains are
                not finite (no plant realizes them).
        """
        systems = list(dict.fromkeys(a.system for a in qcp.activities.values()))
        wanted = dict(channels or {})
        channel = {s: wanted.get(s, s) for s in systems}
        available = tuple(plant_channels)
        missing = [s for s in systems if channel[s] not in available]
        if missing:
            raise DispatchError(
                f"plan {qcp.plan_name!r} drives systems the plant lacks: "
                + ", ".join(f"{s} (channel {channel[s]})" for s in missing)
                + f"; plan systems: {', '.join(systems)}; plant channels: {', '.join(available)}"
            )
        for a in qcp.activities.values():
            if not (math.isfinite(a.kp) and math.isfinite(a.kd)):
                raise DispatchError(
                    f"plan {qcp.plan_name!r}: activity {a.name} asks {a.system} for gains "
                    f"the plant cannot realize: kp = {a.kp} [1/s²], kd = {a.kd} [1/s] "
                    "(expected finite gains)"
                )
        finishing: dict[str, list[str]] = {e: [] for e in qcp.events}
        starting: dict[str, list[str]] = {e: [] for e in qcp.events}
        for name, a in qcp.activities.items():
            finishing[a.finish].append(name)
            starting[a.start].append(name)
        return cls(
            qcp=qcp,
            dt=qcp.control_period,
            systems=tuple(systems),
            channel=channel,
            origin={s: float((origin or {}).get(s, 0.0)) for s in systems},
            index={name: i for i, name in enumerate(qcp.events)},
            finishing=finishing,
            starting=starting,
            ending_systems={e: [qcp.activities[n].system for n in finishing[e]] for e in finishing},
            starting_systems={e: [qcp.activities[n].system for n in starting[e]] for e in starting},
            static_window={e: qcp.window(qcp.events[0], e) for e in qcp.events},
            activity_index={name: i for i, name in enumerate(qcp.activities)},
        )


@dataclass(eq=False)
class DispatchState:
    """Everything a run changes: windows, activities, targets, records, setpoints, timings.

    Attributes:
        dt: the control period Δ [s] (the clock's unit).
        windows: the event windows (the plan's STN, or its DC network).
        contingency: ``windows`` when the plan has contingent links, else None.
        activities: the bookkeeping of every activity, by name (plan order).
        upcoming: activities to prepare (:meth:`RunningActivity.prepare`) before they
            start, in the order they are expected: the successors of those that started.
        startup_time: wall time from the dispatcher's construction to its first tick [s].
        prefetch_time_max: the longest preparation between two ticks [s].
        live: the activities running now, in plan order (:meth:`begin`, :meth:`end`): what
            a tick steers, without a pass over every activity of the plan.
        target: target tick of each finish event whose activities run.
        tick: the current tick ``n`` (``now = n Δ``).
        status: ``running``, ``succeeded`` or ``aborted``.
        abort: why the run aborted (None while it has not).
        fired: the events that happened, in order (the world's ones included).
        retimings: every change of a target.
        observed: what the plant reported, in order.
        seen: how many of ``observed`` the contingent windows have taken in.
        plant_t0: the plant's time at tick 0 [s].
        setpoints: per system, ``(y_set [m], yd_set [m/s])`` in force, plan coordinates.
        driver: per system, the activity driving it (None: none).
        disturbances: the state jumps applied.
        rows: the trace so far, one row per tick (flat arrays: nothing a tick for the
            collector, ~64 bytes a system).
        qp_times: wall time of each setpoint solve [s].
        tick_times: wall time of each tick's dispatch [s].
        plant_time: wall time spent advancing the plant [s].
        landings: the landings of a plan with foothold regions (None: it has none).
        stance_couplings: double-support ticks whose two CM setpoints the dispatcher moved
            into the hull of the two soles (``AdaptiveExecutor._couple_stance``).
    """

    dt: float
    windows: EventWindows | ContingentWindows
    contingency: ContingentWindows | None
    activities: dict[str, RunningActivity]
    setpoints: dict[str, tuple[float, float]]
    driver: dict[str, str | None]
    plant_t0: float = 0.0
    target: dict[str, int] = field(default_factory=dict)
    tick: int = 0
    status: str = "running"
    abort: AbortReport | None = None
    fired: list[EventRecord] = field(default_factory=list)
    retimings: list[Retiming] = field(default_factory=list)
    observed: list[ObservedEvent] = field(default_factory=list)
    seen: int = 0
    disturbances: list[StateJump] = field(default_factory=list)
    rows: TraceBuffer = field(default_factory=lambda: TraceBuffer(()))
    qp_times: list[float] = field(default_factory=list)
    tick_times: list[float] = field(default_factory=list)
    plant_time: float = 0.0
    upcoming: collections.deque[str] = field(default_factory=collections.deque)
    startup_time: float = 0.0
    prefetch_time_max: float = 0.0
    live: list[str] = field(default_factory=list)
    order: dict[str, int] = field(default_factory=dict)  # each activity's plan index
    landings: Landings | None = None
    stance_couplings: int = 0

    @classmethod
    def start(cls, plan: DispatchPlan, config: DispatchConfig, plant_t0: float) -> DispatchState:
        """Return the state of a run at tick 0: no event fired, no activity running.

        A contingent plan runs on its DC network; every other plan on its STN. An activity
        with several tubes feeding a successor gets its fan-out (which successor durations
        each tube serves, and the window of the successor's finish relative to its own).
        """
        qcp = plan.qcp
        contingency = ContingentWindows(qcp) if qcp.contingent else None
        windows = contingency or EventWindows(
            len(qcp.events),
            [(plan.index[a], plan.index[b], w) for a, b, w in qcp.dispatchable_edges],
            tolerance=config.window_tolerance,
        )
        activities = {name: RunningActivity(a) for name, a in qcp.activities.items()}
        for r in activities.values():
            a = r.plan
            if a.n_tubes > 1 and a.successor is not None and a.serves.size:
                serve = np.zeros((a.n_tubes, int(a.serves[:, 2].max()) + 1), dtype=bool)
                serve[a.serves[:, 0], a.serves[:, 2]] = True
                sf = qcp.activities[str(a.successor)].finish
                r.fanout = timing.FanOut(serve, sf, a.successor_window)
        return cls(
            dt=plan.dt,
            windows=windows,
            contingency=contingency,
            activities=activities,
            setpoints={s: (math.nan, math.nan) for s in plan.systems},
            driver={s: None for s in plan.systems},
            plant_t0=plant_t0,
            order={name: k for k, name in enumerate(activities)},
            rows=TraceBuffer(plan.systems),
            landings=Landings(qcp, activities, config.tolerance) if qcp.footholds else None,
        )

    def begin(self, name: str) -> RunningActivity:
        """Mark activity ``name`` running from this tick; return its bookkeeping."""
        r = self.activities[name]
        r.active, r.start_tick = True, self.tick
        if name not in self.live:
            bisect.insort(self.live, name, key=self.order.__getitem__)
        return r

    def end(self, name: str) -> RunningActivity:
        """Mark activity ``name`` finished at this tick; return its bookkeeping."""
        r = self.activities[name]
        r.active, r.done, r.finish_tick = False, True, self.tick
        if name in self.live:
            self.live.remove(name)
        r.release()  # memory stays bounded by what runs and what comes next
        return r

    def expect(self, names: Sequence[str]) -> None:
        """Queue activities ``names`` to be prepared before they start (:meth:`prefetch`)."""
        self.upcoming.extend(n for n in names if not self.activities[n].prepared)

    def prefetch(self, budget: int = 1) -> int:
        """Prepare up to ``budget`` queued activities not yet prepared; return how many.

        Between ticks, outside the dispatcher's measured work: an activity's geometry
        (milliseconds for a swing with many tubes) is then ready when its event fires.
        """
        done = 0
        while self.upcoming and done < budget:
            name = self.upcoming.popleft()
            r = self.activities[name]
            if not r.prepared and not r.done:
                if self.landings is not None:  # translated by its frame's landing, if known
                    r.move_to(self.landings.frame_offset(name))
                r.prepare()
                done += 1
        return done

    def landed(self, event: str) -> None:
        """After the landing ``event``: activities of its frame prepared before it, again.

        Their geometry was translated by the landing offset known then; those that start
        later are prepared again between the ticks to come (:meth:`prefetch`), so that no
        tick pays their translation (those starting at ``event`` move at their start).
        """
        assert self.landings is not None
        for name in self.landings.frame_members(event):
            r = self.activities[name]
            if r.prepared and not r.active and not r.done:
                r.release()
                self.upcoming.append(name)

    def running_activities(self) -> list[tuple[str, RunningActivity]]:
        """Return the running activities ``(name, bookkeeping)``, in plan order."""
        return [(name, self.activities[name]) for name in self.live]

    @property
    def now(self) -> float:
        """The dispatcher's clock, ``tick · Δ`` [s]."""
        return round(self.tick * self.dt, 9)

    @property
    def running(self) -> bool:
        """Whether the run goes on (neither succeeded nor aborted)."""
        return self.status == "running"

    def stop(
        self, activity: str, event: str, state: npt.ArrayLike | None, margin: float, message: str
    ) -> None:
        """Abort the run now, with a report naming the activity, event, state and margin."""
        xy = pair(np.asarray(state)) if state is not None else (math.nan, math.nan)
        self.abort = AbortReport(self.now, activity, event, xy, float(margin), message)
        self.status = "aborted"

    def fail(
        self,
        finish: str,
        members: Sequence[str],
        states: Mapping[str, np.ndarray],
        margin: float,
        message: str,
    ) -> bool:
        """Abort for the activities ``members`` finishing at ``finish``; return False.

        The report names the first member and its state (none when ``members`` is empty).
        """
        name = members[0] if members else ""
        state = states[self.activities[name].plan.system] if name else None
        self.stop(name, finish, state, margin, message)
        return False


def pair(x: np.ndarray) -> tuple[float, float]:
    """Return a state (2,) as a pair of floats ``(y, y')``."""
    return float(x[0]), float(x[1])
