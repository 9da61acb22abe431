"""What a run leaves behind: event, activity and re-timing records, the report, the trace."""

from __future__ import annotations

import math
from array import array
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.plants.base import ObservedEvent

__all__ = [
    "AbortReport",
    "ActivityRecord",
    "CaptureStepReport",
    "EventRecord",
    "LandingRecord",
    "PredictionRecord",
    "RecoveryReport",
    "Retiming",
    "RunReport",
    "RunTrace",
    "TraceBuffer",
]


@dataclass(frozen=True)
class EventRecord:
    """When an event fired.

    Attributes:
        name: the event.
        time: when it fired [s].
        window: its window ``(lb, ub)`` [s] just before it fired.
        static_window: its window relative to the plan's start in the compiled network [s].
        forced: it fired at ``ub`` before it was ready (a touchdown not yet seen, or no
            common tube for the successors); an activity outside its goal aborts instead.
        contingent: the world's event, observed by the plant, never scheduled; ``time``
            is when it happened (the dispatcher acted at the next tick), ``window`` the
            one it had to happen in.
    """

    name: str
    time: float
    window: tuple[float, float]
    static_window: tuple[float, float]
    forced: bool = False
    contingent: bool = False


@dataclass(frozen=True)
class PredictionRecord:
    """A plant's prediction of a contingent event that counted (its prediction event).

    Attributes:
        event: the contingent event predicted.
        time: when its prediction event happened, ``predicted − lead`` [s].
        noticed: the tick the dispatcher acted on it [s] (at most one period later, unless
            the plant predicted late).
        made: when the plant made the prediction [s].
        predicted: the predicted time [s].
        accuracy: the accuracy it claimed [s]; the event had to happen within
            ``predicted ± accuracy``.
        actual: when the event happened [s] (NaN: not yet).
    """

    event: str
    time: float
    noticed: float
    made: float
    predicted: float
    accuracy: float
    actual: float = math.nan

    @property
    def error(self) -> float:
        """``actual − predicted`` [s] (NaN before the event)."""
        return self.actual - self.predicted

    def but_actual(self, actual: float) -> PredictionRecord:
        """Return a copy with the event's actual time [s]."""
        return replace(self, actual=float(actual))


@dataclass(frozen=True)
class Retiming:
    """A change of an event's target time while its activities run.

    Attributes:
        time: when it was decided [s].
        event: the finish event re-timed.
        old: the previous target [s].
        new: the new target [s].
        cause: the activity whose check failed.
        reason: ``left section`` (state outside ``CS(r)``), ``waiting`` (target reached but
            the event could not fire yet) or ``qp infeasible``.
        margin: the cause's section margin at the old target before re-timing [m]
            (negative: outside).
    """

    time: float
    event: str
    old: float
    new: float
    cause: str
    reason: str
    margin: float


@dataclass(frozen=True)
class ActivityRecord:
    """What happened to one activity.

    Attributes:
        name: the activity.
        system: its SISO system.
        start_time: when it started [s] (NaN if it never did).
        finish_time: when its finish event fired [s] (NaN if it did not).
        initial_duration: the goal duration chosen at initialisation [s].
        duration: ``finish_time − start_time`` [s].
        tube: the tube in force at the finish (or at the abort).
        initial_tube: the tube chosen at initialisation.
        initial_margin: the start state's margin in its chosen section [m].
        retimings: how many times its finish event was re-timed while it ran.
        qp_solves: setpoint QPs solved for it.
        start_state: (y, y') at the start.
        end_state: (y, y') at the finish.
        offset: the landing offset of its foothold frame along its axis [m]: it ran
            translated by it (0: no frame, or a system without an axis).
        landing: for an activity whose goal a landing's region widened, the offset of
            that landing it finished at [m]: its plan goal counts moved by
            ``offset + landing`` (0 for the others).
    """

    name: str
    system: str
    start_time: float
    finish_time: float
    initial_duration: float
    duration: float
    tube: int
    initial_tube: int
    initial_margin: float
    retimings: int
    qp_solves: int
    start_state: tuple[float, float]
    end_state: tuple[float, float]
    offset: float = 0.0
    landing: float = 0.0


@dataclass(frozen=True)
class LandingRecord:
    """Where a landing of a foothold region was, relative to its nominal point.

    Offsets are along (x, y) [m], relative to the nominal landing moved by the landings
    before it (``Δ_{j−1}``): ``docs/walking.md``, "Foothold regions".

    Attributes:
        foothold: the foothold's name.
        event: its landing event.
        time: when the event fired [s].
        offset: ``δ_j``, the landing the dispatcher chose in the region, along (x, y):
            the frame of the activities after it moves by it.
        measured: where the swing foot was at the landing, the same way (it differs from
            ``offset`` by at most the swing goal's tolerance); NaN on an axis without a
            swing activity.
        total: ``Δ_j = Δ_{j−1} + δ_j`` (x, y).
        region: the region ``((x_lo, x_hi), (y_lo, y_hi))``.
        tolerance: the swing goal's half-width in position per axis (x, y) [m].
        inside: ``measured`` lies in the region within ``tolerance`` on every axis.
        moves: how many times the choice moved during the swing.
    """

    foothold: str
    event: str
    time: float
    offset: tuple[float, float]
    measured: tuple[float, float]
    total: tuple[float, float]
    region: tuple[tuple[float, float], tuple[float, float]]
    tolerance: tuple[float, float]
    inside: bool
    moves: int = 0


@dataclass(frozen=True)
class AbortReport:
    """Why a run stopped before the plan's end.

    Attributes:
        time: when [s].
        activity: the activity that failed ("" when the cause is an event alone).
        event: the event concerned.
        state: its state (y, y') in plan coordinates (NaN when not applicable).
        margin: the best section margin found over the admissible durations [m]
            (negative: the state is outside every one of them).
        message: one line saying what happened.
    """

    time: float
    activity: str
    event: str
    state: tuple[float, float]
    margin: float
    message: str


@dataclass(frozen=True)
class CaptureStepReport:
    """One capture step the recovery took (``--on-abort step``), world frame.

    Attributes:
        foot: the swing foot, ``left`` or ``right``.
        lift_off: when its swing began (single support commanded) [s].
        touchdown: when its landing confirmed double support [s], None if it did not.
        duration: the swing's planned time [s].
        capture_point: ξ = c + ċ/ω when the step was decided, (x, y) [m].
        predicted: ξ predicted at the landing, (x, y) [m] (its last re-plan).
        target: where the sole was sent, (x, y) [m] (its last re-plan).
        landed: where the sole's centre was at the touchdown, (x, y) [m], None if it did
            not land.
        cross: 0 for a step on the swing foot's own side; +1 (−1) for a cross-over in
            front of (behind) the stance foot.
    """

    foot: str
    lift_off: float
    touchdown: float | None
    duration: float
    capture_point: tuple[float, float]
    predicted: tuple[float, float]
    target: tuple[float, float]
    landed: tuple[float, float] | None
    cross: int = 0


@dataclass(frozen=True)
class RecoveryReport:
    """What happened after an abort, once the dispatcher had stopped.

    Attributes:
        policy: ``step`` (``stand``, with up to six capture steps first when the capture
            point cannot be held over the support), ``stand`` (put the swing foot down,
            bring the CM to rest over the support) or ``none`` (the setpoints the
            dispatcher left are held).
        start: when the recovery took over [s].
        duration: how long it ran [s]: the full duration, or until the robot fell.
        fell: the robot fell meanwhile (or had fallen before it started).
        fall_time: when it fell [s], None if it did not.
        support: the support mode in force at the end (``""`` on a plant without feet).
        cm_speed: the horizontal CM speed at the end [m/s] (NaN without CM channels).
        observed: what the plant reported meanwhile.
        steps: the capture steps taken (``step``), in order; none for the others.
    """

    policy: str
    start: float
    duration: float
    fell: bool
    fall_time: float | None
    support: str
    cm_speed: float
    observed: tuple[ObservedEvent, ...] = ()
    steps: tuple[CaptureStepReport, ...] = ()

    @property
    def recovered(self) -> bool:
        """Whether the robot stood for the whole recovery."""
        return not self.fell


@dataclass(frozen=True)
class RunReport:
    """The outcome of a dispatch.

    Attributes:
        plan_name: the plan.
        plant: the plant's class name.
        status: ``succeeded`` or ``aborted``.
        time: simulated time at the end [s].
        control_period: Δ [s].
        events: the events that fired, in firing order.
        activities: one record per activity, in plan order.
        retimings: every re-timing, in order.
        qp_solves: setpoint QPs solved.
        qp_time_total: their total solve time [s].
        qp_time_max: the longest [s] (the first solve of a process pays the backend's
            warm-up).
        qp_time_median: the median [s].
        ticks: control ticks dispatched.
        tick_time_mean: mean wall time of the dispatcher's work per tick [s] (plant excluded).
        tick_time_max: the longest [s].
        overruns: ticks whose dispatcher work exceeded ``tick_budget`` (counted only: the
            ticks stay on their grid).
        overrun_max: the largest excess of a tick's work over the budget [s] (0: none).
        tick_budget: the budget [s] (the control period unless configured).
        tick_time_median: the median wall time of a tick's work [s].
        startup_time: wall time from the dispatcher's construction to its first tick [s]:
            the plan's tables, the first activities' geometry, the QP backend (the
            artifact's loading not included).
        prefetch_time_max: the longest preparation of an activity's geometry between two
            ticks [s] (outside the ticks' work; 0: none was needed).
        peak_rss: the process's peak resident memory at the report [MB] (``ru_maxrss``;
            the loaded plan and the plant included; NaN where unknown).
        plant_time_total: wall time spent in ``plant.advance`` [s].
        abort: the reason, when ``status == "aborted"``.
        observed: what the plant reported (kind, time [s], subject, detail).
        origin: the plant position of each system's plan origin [m].
        resolve: the QP rule, ``on_exit`` or ``every_tick``.
        disturbances: the state jumps applied, with the time they were applied.
        fell: the plant fell, during the dispatch or the recovery after an abort.
        fall_time: when it first fell [s], None if it did not.
        abort_lead: ``fall_time − abort.time`` [s] (negative: the abort came after the
            fall), None when the run did not fall or did not abort.
        recovered: after an abort, whether the robot stood for the recovery's duration
            (whatever the policy: with ``none`` it says whether it stood on its own);
            None without an abort.
        recovery: what happened after the abort (``qcp-run run --on-abort``), None
            without an abort or before the recovery was run.
        predictions: the predictions of contingent events that counted, in order.
        landings: each landing of a foothold region, in order (empty: the plan has no
            foothold regions).
        stance_couplings: double-support ticks whose two CM setpoints the dispatcher
            moved into the hull of the two soles instead of leaving the pair to the
            plant's projection (plans with footholds; ``docs/dispatcher.md``).
    """

    plan_name: str
    plant: str
    status: str
    time: float
    control_period: float
    events: tuple[EventRecord, ...]
    activities: tuple[ActivityRecord, ...]
    retimings: tuple[Retiming, ...]
    qp_solves: int
    qp_time_total: float
    qp_time_max: float
    qp_time_median: float
    ticks: int
    tick_time_mean: float
    tick_time_max: float
    plant_time_total: float
    abort: AbortReport | None
    overruns: int = 0
    overrun_max: float = 0.0
    tick_budget: float = math.nan
    tick_time_median: float = math.nan
    startup_time: float = math.nan
    prefetch_time_max: float = 0.0
    peak_rss: float = math.nan
    observed: tuple[ObservedEvent, ...] = ()
    origin: Mapping[str, float] = field(default_factory=dict)
    resolve: str = "on_exit"
    disturbances: tuple[StateJump, ...] = ()
    fell: bool = False
    fall_time: float | None = None
    abort_lead: float | None = None
    recovered: bool | None = None
    recovery: RecoveryReport | None = None
    predictions: tuple[PredictionRecord, ...] = ()
    landings: tuple[LandingRecord, ...] = ()
    stance_couplings: int = 0

    @property
    def succeeded(self) -> bool:
        """Whether every event fired."""
        return self.status == "succeeded"

    def event_time(self, name: str) -> float:
        """Return when event ``name`` fired [s].

        Raises:
            KeyError: it did not fire.
        """
        for record in self.events:
            if record.name == name:
                return record.time
        raise KeyError(f"event {name!r} did not fire; fired: {[e.name for e in self.events]}")

    def activity(self, name: str) -> ActivityRecord:
        """Return the record of activity ``name``.

        Raises:
            KeyError: no such activity.
        """
        for record in self.activities:
            if record.name == name:
                return record
        raise KeyError(f"no activity {name!r}; activities: {[a.name for a in self.activities]}")

    def to_dict(self) -> dict[str, Any]:
        """Return the report as JSON-ready plain Python (NaN and inf become None)."""
        return _plain(asdict(self))


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return _plain(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@dataclass(frozen=True)
class RunTrace:
    """The per-tick trace of a run, in plan coordinates.

    Attributes:
        time: (n,) tick times [s].
        systems: the systems, in column order.
        y: (n, m) positions [m].
        yd: (n, m) velocities [m/s].
        y_set: (n, m) position setpoints in force over the tick [m].
        yd_set: (n, m) velocity setpoints [m/s].
        margin: (n, m) the state's margin in its activity's section ``CS(T − t)`` after
            the tick's decisions [m] (NaN when no activity drives the system).
        active: (n, m) index of the activity driving each system (−1: none), into
            ``activities``.
        activities: activity names.
        tick_time: (n,) wall time of the dispatcher's work at each tick [s].
        tube: (n, m) the tube of the section ``margin`` is measured in (−1: none; None:
            not recorded, a log of an older runtime).
        step: (n, m) that section's step, the ticks left ``T − t`` (−1: none).
        artifact: the path of the artifact the run dispatched ("": not recorded).
    """

    time: np.ndarray
    systems: tuple[str, ...]
    y: np.ndarray
    yd: np.ndarray
    y_set: np.ndarray
    yd_set: np.ndarray
    margin: np.ndarray
    active: np.ndarray
    activities: tuple[str, ...]
    tick_time: np.ndarray
    tube: np.ndarray | None = None
    step: np.ndarray | None = None
    artifact: str = ""

    @classmethod
    def from_rows(
        cls,
        rows: Sequence[
            tuple[float, Sequence[float], float, Sequence[int], Sequence[tuple[int, int]]]
        ],
        systems: tuple[str, ...],
        activities: tuple[str, ...],
        artifact: str = "",
    ) -> RunTrace:
        """Build the trace from the dispatcher's per-tick rows.

        Args:
            rows: per tick ``(time [s], 5 m values: (y, y', y_set, yd_set, margin) per
                system, wall time [s], m indices of the active activity, m (tube, step)
                of the margin's section)``.
            systems: the m systems, in column order.
            activities: the activity names the indices refer to.
            artifact: the dispatched artifact's path.
        """
        n, m = len(rows), len(systems)
        where = np.array([row[4] for row in rows], dtype=np.int64).reshape(n, m, 2)
        data = np.array([row[1] for row in rows]).reshape(n, m, 5)
        return cls(
            time=np.array([row[0] for row in rows]),
            systems=systems,
            y=data[:, :, 0],
            yd=data[:, :, 1],
            y_set=data[:, :, 2],
            yd_set=data[:, :, 3],
            margin=data[:, :, 4],
            active=np.array([row[3] for row in rows], dtype=np.int64).reshape(n, m),
            activities=activities,
            tick_time=np.array([row[2] for row in rows]),
            tube=where[:, :, 0],
            step=where[:, :, 1],
            artifact=artifact,
        )


class TraceBuffer:
    """The per-tick trace while a run goes on, in flat typed arrays.

    Per tick ``2 + 5 m`` doubles (time [s], the tick's wall time [s], then (y, y', y_set,
    yd_set, margin) per system) and ``3 m`` integers (the active activity per system, then
    the (tube, step) of each margin's section): about ``64 m`` bytes, and no Python object
    a tick (a tuple of floats would cost ~25 times that and grow the collector's work).

    Args:
        systems: the m systems, in column order.
    """

    def __init__(self, systems: Sequence[str]) -> None:
        self.systems = tuple(systems)
        self._real = array("d")
        self._index = array("q")
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def append(
        self,
        time: float,
        values: Sequence[float],
        elapsed: float,
        active: Sequence[int],
        section: Sequence[tuple[int, int]],
    ) -> None:
        """Add one tick (the arguments as :meth:`RunTrace.from_rows` takes a row's)."""
        m = len(self.systems)
        if len(values) != 5 * m or len(active) != m or len(section) != m:
            raise ValueError(f"a trace row needs 5, 1 and 2 numbers for each of {m} systems")
        self._real.append(time)
        self._real.append(elapsed)
        self._real.extend(values)
        self._index.extend(active)
        for tube, step in section:
            self._index.append(tube)
            self._index.append(step)
        self._n += 1

    def trace(self, activities: tuple[str, ...], artifact: str = "") -> RunTrace:
        """Return the trace so far (copies: the buffer may go on growing)."""
        n, m = self._n, len(self.systems)
        real = np.array(self._real, dtype=np.float64).reshape(n, 2 + 5 * m)
        index = np.array(self._index, dtype=np.int64).reshape(n, 3 * m)
        data = real[:, 2:].reshape(n, m, 5)
        where = index[:, m:].reshape(n, m, 2)
        return RunTrace(
            time=real[:, 0].copy(),
            systems=self.systems,
            y=data[:, :, 0],
            yd=data[:, :, 1],
            y_set=data[:, :, 2],
            yd_set=data[:, :, 3],
            margin=data[:, :, 4],
            active=index[:, :m].copy(),
            activities=activities,
            tick_time=real[:, 1].copy(),
            tube=where[:, :, 0],
            step=where[:, :, 1],
            artifact=artifact,
        )
