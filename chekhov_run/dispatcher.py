"""The runtime dispatcher: schedule a plan's events and steer its SISO channels in their tubes.

Every control period Δ, at ``t = n Δ``, the dispatcher (Hofmann & Williams, "Dispatcher"):

1. **Transition.** An event fires when the windows allow it (:class:`EventWindows`:
   every event it must follow has happened and ``t ≥ lb``) and every activity finishing
   at it is inside its tube goal, ``N x ≤ h``; it fires as early as that holds (or, with
   ``early_margin``, not before its target ``T`` unless that deep inside), or at
   ``t = ub`` regardless (forced; but an activity then outside its goal aborts the run).
   Its time is propagated along its dispatchable edges,
   the support mode follows the swinging feet, and the activities it starts are
   initialised.
2. **Initialisation.** The activities finishing at one event share one target time
   ``T``: the dispatcher picks ``T`` in the event's window and a tube per activity that
   maximise the smallest section margin ``min_a min_i (h_i − N_i x_a)`` of
   ``CS_a(T − t)``, the states from which the tube's goal is reachable in ``T − t``
   (Theorem 1). A tube of a fan-out serves some successor durations ``j``; it is
   admissible only when ``T + j`` lies in the successor's finish window, and fan-outs
   whose successors end at one event agree on its time. Then it sets the gains and
   solves the setpoint QP of Fig. 9 for the remaining time.
3. **Monitoring.** With ``r = T − t`` left, the state must lie in ``CS(r)``. If it does
   not, the dispatcher re-times the event (beyond the paper): any ``T'`` of the event's
   current window whose sections contain every finishing activity's state; if none
   exists it aborts with a report. If the predicted end state
   ``x(T) = Φ(r) x + γ(r) v`` (``v = kp·y_set + kd·yd_set``, setpoints held) leaves the
   tube goal, the QP is solved again (``resolve="on_exit"``, the paper's rule), or it is
   solved every tick (``resolve="every_tick"``).

Plant coordinates: plan value = plant value − ``origin[system]`` (positions only), so a
plan written relative to a standing pose runs on a plant measured in the world frame.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from chekhov_run.artifact import ActivityPlan, QualitativeControlPlan
from chekhov_run.exceptions import DispatchError
from chekhov_run.plants.base import ObservedEvent, Plant, Support
from chekhov_run.schedule import EventWindows
from chekhov_run.setpoint import DEFAULT_SOLVER, choose_setpoint, polygon_halfplanes
from chekhov_run.siso import transition

__all__ = [
    "AbortReport",
    "ActivityRecord",
    "DispatchError",
    "Dispatcher",
    "EventRecord",
    "Retiming",
    "RunReport",
    "RunTrace",
    "StateJump",
    "initial_states",
    "jump_schedule",
    "support_for",
]

Resolve = Literal["on_exit", "every_tick"]
FOOT_PREFIXES = ("left_foot_", "right_foot_")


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
    """

    name: str
    time: float
    window: tuple[float, float]
    static_window: tuple[float, float]
    forced: bool = False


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
        plant_time_total: wall time spent in ``plant.advance`` [s].
        abort: the reason, when ``status == "aborted"``.
        observed: what the plant reported (kind, time [s], subject, detail).
        origin: the plant position of each system's plan origin [m].
        resolve: the QP rule, ``on_exit`` or ``every_tick``.
        disturbances: the state jumps applied, with the time they were applied.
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
    observed: tuple[ObservedEvent, ...] = ()
    origin: Mapping[str, float] = field(default_factory=dict)
    resolve: str = "on_exit"
    disturbances: tuple[StateJump, ...] = ()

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


@dataclass(frozen=True)
class StateJump:
    """A disturbance: a jump of one system's state at a given time (ideal plant).

    Attributes:
        system: the plan system (mapped to its plant channel).
        time: when [s]; applied at the first tick at or after it, before measuring.
        dy: position jump [m].
        dyd: velocity jump [m/s].
    """

    system: str
    time: float
    dy: float
    dyd: float

    @classmethod
    def parse(cls, text: str) -> StateJump:
        """Parse ``SYSTEM:TIME:DY:DYD`` (e.g. ``cm_y:0.4:0:0.3``).

        Raises:
            ValueError: not four fields, or a field is not a finite number.
        """
        parts = text.split(":")
        if len(parts) != 4:
            raise ValueError(
                f"push {text!r}: expected SYSTEM:TIME:DY:DYD (time [s], jumps [m], [m/s]), "
                "e.g. cm_y:0.4:0:0.3"
            )
        try:
            t, dy, dyd = (float(v) for v in parts[1:])
        except ValueError:
            raise ValueError(
                f"push {text!r}: TIME, DY and DYD must be numbers (SYSTEM:TIME:DY:DYD)"
            ) from None
        if not all(math.isfinite(v) for v in (t, dy, dyd)) or t < 0:
            raise ValueError(f"push {text!r}: TIME must be >= 0 and every field finite")
        return cls(parts[0], t, dy, dyd)


def jump_schedule(jumps: Sequence[StateJump]) -> Callable[[Dispatcher], None]:
    """Return a ``before_tick`` hook that applies each jump once, at its tick.

    Args:
        jumps: the disturbances.

    Returns:
        The hook for :meth:`Dispatcher.run`.
    """
    pending = sorted(jumps, key=lambda j: j.time)

    def hook(d: Dispatcher) -> None:
        while pending and pending[0].time <= d.now + 1e-9:
            j = pending.pop(0)
            d.disturb(j.system, j.dy, j.dyd)

    return hook


def initial_states(
    qcp: QualitativeControlPlan, seed: int | None = None
) -> dict[str, tuple[float, float]]:
    """Return a start state per system inside its first activity's init region.

    The centre (vertex mean) of the region, or with ``seed`` a point drawn uniformly in
    it (seeded rejection sampling in its bounding box). A system whose first activity has
    no init region starts at rest at 0. A system whose first activity starts after the
    plan's start is idle until then (the ideal plant integrates it freely), so it starts
    at rest, at the region's centre position, when that is inside the region.

    Args:
        qcp: the plan.
        seed: seed of the draw; None for the centres.

    Returns:
        ``(y [m], y' [m/s])`` per system.
    """
    rng = np.random.default_rng(seed) if seed is not None else None
    first: dict[str, ActivityPlan] = {}
    for a in qcp.activities.values():
        if a.predecessor is None and a.system not in first:
            first[a.system] = a
    out: dict[str, tuple[float, float]] = {}
    for system, a in first.items():
        if a.init is None or len(a.init) < 3:
            out[system] = (0.0, 0.0)
            continue
        point = a.init.mean(axis=0)
        normals, offsets = _halfplanes(a.init)
        if a.start != qcp.events[0]:
            still = np.array([point[0], 0.0])
            if normals is not None and np.all(normals @ still <= offsets + 1e-12):
                point = still
        elif rng is not None:
            lo, hi = a.init.min(axis=0), a.init.max(axis=0)
            for _ in range(1000):
                candidate = rng.uniform(lo, hi)
                if normals is not None and np.all(normals @ candidate <= offsets):
                    point = candidate
                    break
        out[system] = (float(point[0]), float(point[1]))
    return out


def support_for(active_systems: Sequence[str]) -> Support:
    """Return the support mode implied by the systems that have a running activity.

    A foot channel (``left_foot_*``, ``right_foot_*``) with an activity is swinging, so
    the robot stands on the other foot; with no foot, or both feet, driven: ``double``.

    Args:
        active_systems: systems with a running activity.

    Returns:
        ``left``, ``right`` or ``double``.
    """
    left = any(s.startswith("left_foot_") for s in active_systems)
    right = any(s.startswith("right_foot_") for s in active_systems)
    if left and not right:
        return "right"
    if right and not left:
        return "left"
    return "double"


class _Sections:
    """H-form of every cross section of one activity, padded for vectorised margins.

    ``margins(x)[t, k] = min_i (h[t, k, i] − N[t, k, i] · x)``; an empty or degenerate
    section has margin −inf.
    """

    def __init__(self, a: ActivityPlan) -> None:
        n_t, n_k = a.n_tubes, a.n_steps + 1
        # All sections at once from the reader's packed arrays (one vertex array plus
        # offsets): calling section() 50 000 times costs seconds on the ten-step walk.
        vertices, offsets = a.packed_sections()  # (V, 2), (n_t · n_k + 1,)
        counts = np.diff(offsets)  # (P,)
        n_poly = len(counts)
        rows = max(3, int(counts.max(initial=0)))
        poly = np.repeat(np.arange(n_poly), counts)  # (V,) polygon of each vertex
        slot = np.arange(len(vertices)) - offsets[:-1][poly]  # (V,) its index in it
        following = np.arange(len(vertices)) + 1
        last = offsets[1:][counts > 0] - 1
        following[last] = offsets[:-1][counts > 0]  # close each polygon
        edges = vertices[following] - vertices  # (V, 2)
        length = np.linalg.norm(edges, axis=1)
        ok = length > 1e-12  # zero-length edges say nothing
        normals = np.zeros_like(edges)
        normals[ok] = np.stack([edges[ok, 1], -edges[ok, 0]], axis=1) / length[ok, None]
        h = np.where(ok, np.einsum("ij,ij->i", normals, vertices), np.inf)
        packed_n = np.zeros((n_poly, rows, 2))  # padded rows: 0 · x ≤ inf
        packed_h = np.full((n_poly, rows), np.inf)
        packed_n[poly, slot] = normals
        packed_h[poly, slot] = h
        packed_h[counts < 3, 0] = -np.inf  # empty or degenerate: contains nothing
        self.normals: np.ndarray = packed_n.reshape(n_t, n_k, rows, 2)
        self.offsets: np.ndarray = packed_h.reshape(n_t, n_k, rows)

    def margins(self, x: np.ndarray, steps: np.ndarray | None = None) -> np.ndarray:
        """Return (n_tubes, n) margins of ``x`` in the sections of ``steps`` (all: K + 1) [m]."""
        if steps is None:
            return np.min(self.offsets - self.normals @ x, axis=-1)
        return np.min(self.offsets[:, steps] - self.normals[:, steps] @ x, axis=-1)

    def margin(self, tube: int, step: int, x: np.ndarray) -> float:
        """Return the margin of ``x`` in one section [m]."""
        return float(np.min(self.offsets[tube, step] - self.normals[tube, step] @ x))


def _halfplanes(poly: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
    """Return (N, h) of a CCW polygon, dropping zero-length edges; N is None if degenerate."""
    if len(poly) >= 2:
        keep = np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1) > 1e-12
        poly = poly[keep]
    if len(poly) < 3:
        return None, np.zeros(0)
    normals, offsets, _ = polygon_halfplanes(poly)
    return normals, offsets


def _polygon_margin(normals: np.ndarray, offsets: np.ndarray, x: np.ndarray) -> float:
    return float(np.min(offsets - normals @ x))


class _Running:
    """The dispatcher's bookkeeping for one activity (mutable)."""

    def __init__(self, plan: ActivityPlan, sections: _Sections) -> None:
        self.plan = plan
        self.sections = sections
        phi, gamma = transition(plan.kp, plan.kd, plan.durations)
        self.phi = phi  # (K + 1, 2, 2)
        self.gamma = gamma  # (K + 1, 2)
        self.goals = [_halfplanes(g) for g in plan.tube_goals]
        self.plan_goal = _halfplanes(plan.goal)
        # serve[t, j]: tube t serves the successor duration j·Δ (fan-out); None: no fan-out.
        self.serve: np.ndarray | None = None
        self.successor_finish: str | None = None
        if plan.n_tubes > 1 and plan.successor is not None and plan.serves.size:
            self.serve = np.zeros((plan.n_tubes, int(plan.serves[:, 2].max()) + 1), dtype=bool)
            self.serve[plan.serves[:, 0], plan.serves[:, 2]] = True
        self.active = False
        self.done = False
        self.start_tick = -1
        self.finish_tick = -1
        self.tube = 0
        self.initial_tube = 0
        self.initial_steps = -1
        self.initial_margin = math.nan
        self.retimings = 0
        self.qp_solves = 0
        self.v = 0.0  # kp·y_set + kd·yd_set in force
        self.start_state = (math.nan, math.nan)
        self.end_state = (math.nan, math.nan)

    def plan_goal_margin(self, x: np.ndarray) -> float:
        normals, offsets = self.plan_goal
        if normals is None:
            return -math.inf
        return _polygon_margin(normals, offsets, x)

    def goal_margin(self, x: np.ndarray) -> float:
        normals, offsets = self.goals[self.tube]
        if normals is None:
            return -math.inf
        return _polygon_margin(normals, offsets, x)


class Dispatcher:
    """Dispatch a qualitative control plan on a plant, one control period at a time.

    Args:
        qcp: the compiled plan.
        plant: anything implementing :class:`~chekhov_run.plants.base.Plant`.
        channels: plant channel of each plan system (default: the system's own name).
        origin: plant position of each system's plan origin [m] (default 0): the plan sees
            ``y − origin``, the plant gets ``y_set + origin``.
        resolve: ``on_exit`` (solve the QP when the predicted end state leaves the goal,
            the paper's rule) or ``every_tick``.
        solver: qpsolvers backend of the setpoint QP.
        tolerance: slack of every containment test (sections, goals) [m]: float rounding,
            not model error.
        aim_margin: the QP aims this far inside the goal [m] (less when the goal is
            thinner), so that a handover does not sit on the successor's section edge.
        set_support: command the support mode from the foot activities at each event.
        early_margin: an event may fire before its target only when every finishing
            state is this far inside its tube goal [m]: the default (−tolerance) is the
            greedy rule, "as early as the goals hold"; ``math.inf`` fires at the target
            (where the QP aimed, as deep in the goal as the setpoints allow).
        retime: when a state leaves its section, look for another finish time (beyond
            the paper); False aborts there, as the paper's dispatcher does (a baseline).
        touchdown_gate: an event that ends a foot's swing (an activity on a
            ``<foot>_foot_*`` system finishes there and none on that foot starts) also
            waits until the plant has observed that foot's ``touchdown`` since the swing
            began (the biped: a sole a few mm above the floor is in its goal region but
            does not carry weight yet). The window's end still forces the event.

    Raises:
        DispatchError: a plan system has no plant channel, or an option is invalid.
    """

    def __init__(
        self,
        qcp: QualitativeControlPlan,
        plant: Plant,
        *,
        channels: Mapping[str, str] | None = None,
        origin: Mapping[str, float] | None = None,
        resolve: Resolve = "on_exit",
        solver: str = DEFAULT_SOLVER,
        tolerance: float = 1e-7,  # [m]
        aim_margin: float = 1e-6,  # [m]
        set_support: bool = True,
        touchdown_gate: bool = False,
        retime: bool = True,
        early_margin: float = -1e-7,  # [m]
    ) -> None:
        if resolve not in ("on_exit", "every_tick"):
            raise DispatchError(f"resolve must be 'on_exit' or 'every_tick'; got {resolve!r}")
        self.qcp = qcp
        self.plant = plant
        self.resolve = resolve
        self.solver = solver
        self.tolerance = float(tolerance)
        self.aim_margin = float(aim_margin)
        self.manage_support = set_support
        self.touchdown_gate = touchdown_gate
        self.retime = retime
        self.early_margin = float(early_margin)
        self.dt = qcp.control_period  # [s]
        systems = list(dict.fromkeys(a.system for a in qcp.activities.values()))
        channels = dict(channels or {})
        self.channel = {s: channels.get(s, s) for s in systems}
        available = tuple(plant.channels)
        missing = [s for s in systems if self.channel[s] not in available]
        if missing:
            raise DispatchError(
                f"plan {qcp.plan_name!r} drives systems the plant lacks: "
                + ", ".join(f"{s} (channel {self.channel[s]})" for s in missing)
                + f"; plan systems: {', '.join(systems)}; plant channels: {', '.join(available)}"
            )
        self.systems = tuple(systems)
        self.origin = {s: float((origin or {}).get(s, 0.0)) for s in systems}
        self.index = {name: i for i, name in enumerate(qcp.events)}
        self.windows = EventWindows(
            len(qcp.events),
            [(self.index[a], self.index[b], w) for a, b, w in qcp.dispatchable_edges],
            tolerance=1e-9,
        )
        self._act = {
            name: _Running(a, _Sections(a)) for name, a in qcp.activities.items()
        }  # by activity name
        for r in self._act.values():
            if r.serve is not None:
                r.successor_finish = qcp.activities[str(r.plan.successor)].finish
        self.finishing: dict[str, list[str]] = {e: [] for e in qcp.events}
        self.starting: dict[str, list[str]] = {e: [] for e in qcp.events}
        for name, a in qcp.activities.items():
            self.finishing[a.finish].append(name)
            self.starting[a.start].append(name)
        self.target: dict[str, int] = {}  # finish event -> target tick
        self.tick = 0
        self.status = "running"
        self.abort: AbortReport | None = None
        self.fired: list[EventRecord] = []
        self.retimings: list[Retiming] = []
        self.observed: list[ObservedEvent] = []
        self.qp_times: list[float] = []
        self.tick_times: list[float] = []
        self.disturbances: list[StateJump] = []
        self.plant_time = 0.0
        self.setpoints = {s: (math.nan, math.nan) for s in systems}  # plan coordinates
        self.driver: dict[str, str | None] = {s: None for s in systems}
        self.support: Support | None = None
        # Swing bookkeeping for the touchdown gate: when each foot's swing began, when
        # the plant last saw it touch down [s], and the feet whose swing each event ends.
        self.swing_start: dict[str, float] = {}
        self.touchdown: dict[str, float] = {}
        self.swing_end: dict[str, list[str]] = {}
        for e in qcp.events:
            ending = {_foot(qcp.activities[n].system) for n in self.finishing[e]}
            starting = {_foot(qcp.activities[n].system) for n in self.starting[e]}
            self.swing_end[e] = sorted(f for f in ending - starting if f)
        self._trace: list[tuple[float, np.ndarray, float, np.ndarray]] = []
        self._act_index = {name: i for i, name in enumerate(qcp.activities)}

    # -- measurements ---------------------------------------------------------------------

    @property
    def now(self) -> float:
        """The dispatcher's clock, ``tick · Δ`` [s]."""
        return round(self.tick * self.dt, 9)

    def state(self, system: str) -> np.ndarray:
        """Return the measured state (y, y') of ``system`` in plan coordinates, (2,)."""
        s = self.plant.state(self.channel[system])
        return np.array([s.y - self.origin[system], s.yd])

    def disturb(self, system: str, dy: float = 0.0, dyd: float = 0.0) -> None:
        """Jump a system's state now (the plant must offer ``jump``, as the ideal one does).

        Raises:
            DispatchError: unknown system, or the plant cannot jump states.
        """
        if system not in self.channel:
            raise DispatchError(
                f"cannot disturb {system!r}: the plan's systems are {', '.join(self.systems)}"
            )
        jump = getattr(self.plant, "jump", None)
        if jump is None:
            raise DispatchError(
                f"the {type(self.plant).__name__} cannot jump states; use the ideal plant"
            )
        jump(self.channel[system], dy, dyd)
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
            max_time: give up (abort) after this simulated time [s]; default: the latest
                finite window bound of the plan plus one second.

        Returns:
            The report.
        """
        if max_time is None:
            ubs = [self.qcp.window(self.qcp.events[0], e)[1] for e in self.qcp.events]
            finite = [u for u in ubs if math.isfinite(u)]
            longest = max((a.n_steps for a in self.qcp.activities.values()), default=0)
            max_time = (max(finite) if finite else longest * self.dt) + 1.0
        limit = int(math.ceil(max_time / self.dt - 1e-9))
        while self.status == "running":
            if before_tick is not None:
                before_tick(self)
            self.step()
            if self.status != "running":
                break
            if self.tick >= limit:
                pending = [self.qcp.events[i] for i in self.windows.pending_events()]
                self._abort(
                    "",
                    pending[0] if pending else "",
                    None,
                    math.nan,
                    f"no progress by {max_time:g} s; pending events: {', '.join(pending)}",
                )
                break
            started = time.perf_counter()
            observed = self.plant.advance(self.dt)
            for o in observed:
                if o.kind == "touchdown":
                    self.touchdown[o.subject] = o.time
            self.observed.extend(observed)
            self.plant_time += time.perf_counter() - started
            self.tick += 1
            # A plant that can fall (the biped) says so; nothing is left to dispatch then.
            if getattr(self.plant, "fallen", False):
                self._abort("", "", None, math.nan, "the plant reports a fall")
        return self.report()

    def step(self) -> None:
        """Dispatch one tick at ``now``: events, initialisation, monitoring; record it.

        The caller advances the plant by Δ and increments :attr:`tick` (as :meth:`run`
        does).
        """
        started = time.perf_counter()
        states = {s: self.state(s) for s in self.systems}
        if self.tick == 0 and not self.fired:
            self._fire(0, states, forced=False)
        self._transitions(states)
        if self.status == "running" and not self.windows.pending_events():
            self.status = "succeeded"
        if self.status == "running":
            self._monitor(states)
        elapsed = time.perf_counter() - started
        self.tick_times.append(elapsed)
        self._record(states, elapsed)

    # -- transition -----------------------------------------------------------------------

    def _transitions(self, states: dict[str, np.ndarray]) -> None:
        now = self.now
        progress = True
        while progress and self.status == "running":
            progress = False
            for i in self.windows.enabled_events(now):
                event = self.qcp.events[i]
                lb, ub = self.windows.window(i)
                members = self.finishing[event]
                ready = self._ready(members, states)
                forced = not ready and now >= ub - 1e-9
                if ready or forced:
                    if forced and not all(self._act[m].active for m in members):
                        idle = [m for m in members if not self._act[m].active]
                        self._abort(
                            idle[0],
                            event,
                            None,
                            math.nan,
                            f"event {event} is due at {ub:g} s but activity "
                            f"{idle[0]} finishing at it never started",
                        )
                        return
                    if forced:
                        # The window's end forces the event, but an activity outside its
                        # goal has failed: firing would report success for a plan whose
                        # goal was not reached.
                        outside = [
                            (m, self._act[m].plan_goal_margin(states[self._act[m].plan.system]))
                            for m in members
                        ]
                        outside = [(m, g) for m, g in outside if g < -self.tolerance]
                        if outside:
                            name, margin = min(outside, key=lambda item: item[1])
                            self._abort(
                                name,
                                event,
                                states[self._act[name].plan.system],
                                margin,
                                f"event {event} is due at {ub:g} s but activity {name} "
                                f"is outside its goal (margin {margin:.3g} in (y, y'))",
                            )
                            return
                    self._fire(i, states, forced=forced)
                    progress = True
                    break
        if self.status != "running":
            return
        for i in self.windows.pending_events():
            lb, ub = self.windows.window(i)
            if now > ub + 1e-9:
                event = self.qcp.events[i]
                waits = [
                    self.qcp.events[j]
                    for j in self.windows.waits_for(i)
                    if not self.windows.is_executed(j)
                ]
                self._abort(
                    "",
                    event,
                    None,
                    math.nan,
                    f"event {event} is overdue: its window ends at {ub:g} s and it "
                    f"still waits for {', '.join(waits) or 'nothing'}",
                )
                return

    def _ready(self, members: Sequence[str], states: dict[str, np.ndarray]) -> bool:
        """Whether every activity finishing at one event may finish now.

        Each must be running and inside the goal of one of its tubes; members whose
        fan-outs feed successors ending at one event must pick tubes serving one common
        successor finish time inside that event's window.
        """
        if not members:
            return True
        if self.touchdown_gate:
            event = self._act[members[0]].plan.finish
            for foot in self.swing_end[event]:
                if self.touchdown.get(foot, -math.inf) < self.swing_start.get(foot, math.inf):
                    return False
        for m in members:
            r = self._act[m]
            if not r.active or r.plan_goal_margin(states[r.plan.system]) < -self.tolerance:
                return False
        now = np.array([self.tick])
        event = self._act[members[0]].plan.finish
        # Before the target, an early finish needs a margin (robustness: a state that has
        # just crossed into its goal hands its successor a state on a section's edge).
        early = self.tick < self.target.get(event, self.tick)
        need = self.early_margin if early else -self.tolerance
        if early and not math.isfinite(need):
            return False
        score, tubes, _ = self._joint(members, states, now)
        if score[0] < need:
            score, tubes, _ = self._joint(members, states, now, free=True)
        if score[0] < need:
            return False
        for m in members:
            self._act[m].tube = int(tubes[m][0])
        return True

    def _fire(self, i: int, states: dict[str, np.ndarray], *, forced: bool) -> None:
        event = self.qcp.events[i]
        window = self.windows.window(i)
        self.windows.execute(i, self.now)
        self.fired.append(
            EventRecord(event, self.now, window, self.qcp.window(self.qcp.events[0], event), forced)
        )
        self.target.pop(event, None)
        for name in self.finishing[event]:
            r = self._act[name]
            r.active, r.done = False, True
            r.finish_tick = self.tick
            r.end_state = _pair(states[r.plan.system])
            if self.driver[r.plan.system] == name:
                self.driver[r.plan.system] = None
        new = self.starting[event]
        busy = {_foot(s) for s, d in self.driver.items() if d is not None}
        for name in new:
            foot = _foot(self._act[name].plan.system)
            if foot and foot not in busy:
                self.swing_start[foot] = self.now
        for name in new:
            r = self._act[name]
            r.active, r.start_tick = True, self.tick
            r.start_state = _pair(states[r.plan.system])
            self.driver[r.plan.system] = name
            self.plant.set_gains(self.channel[r.plan.system], r.plan.kp, r.plan.kd)
        if self.manage_support:
            support = support_for([s for s, d in self.driver.items() if d is not None])
            if support != self.support:
                self.plant.set_support(support)
                self.support = support
        # Latest finish first: a fan-out's tube choice may depend on a later event's target.
        groups = sorted(
            {self._act[n].plan.finish for n in new},
            key=lambda e: -self.windows.window(self.index[e])[1],
        )
        for finish in groups:
            joining = [n for n in new if self._act[n].plan.finish == finish]
            if not self._schedule(finish, states, reason="init", cause=joining[0]):
                return
            for name in self.finishing[finish]:
                r = self._act[name]
                if name in new:
                    r.initial_tube = r.tube
                    r.initial_steps = self.target[finish] - r.start_tick
                    r.initial_margin = r.sections.margin(
                        r.tube, self.target[finish] - self.tick, states[r.plan.system]
                    )
                    r.v = math.nan  # monitoring solves the QP this very tick

    # -- initialisation and re-timing -----------------------------------------------------

    def _schedule(
        self,
        finish: str,
        states: dict[str, np.ndarray],
        *,
        reason: str,
        cause: str,
        avoid: int | None = None,
    ) -> bool:
        """Choose the target tick of ``finish`` and each finishing activity's tube.

        Keeps the current target when every member's state lies in a section for it;
        otherwise maximises the smallest margin over the event's window. Returns False
        (after aborting) when no tick of the window works.
        """
        members = [m for m in self.finishing[finish] if self._act[m].active]
        now = self.tick
        lb, ub = self.windows.window(self.index[finish])
        # The event cannot fire at this tick any more (transitions ran): the earliest
        # target is the next one.
        lo = now + 1
        if math.isfinite(lb):
            lo = max(lo, int(math.ceil(lb / self.dt - 1e-6)))
        hi = now + min(self._act[m].plan.n_steps for m in members)
        if math.isfinite(ub):
            hi = min(hi, int(math.floor(ub / self.dt + 1e-6)))
        ticks = np.arange(lo, hi + 1)  # candidate targets
        if not len(ticks):
            return self._fail(
                finish,
                members,
                states,
                -math.inf,
                f"the window [{lb:g}, {ub:g}] s of {finish} leaves no tick after {self.now:g} s",
            )
        score, tubes, best = self._joint(members, states, ticks)
        if avoid is not None:
            score[ticks == avoid] = -np.inf
        if np.max(score) < -self.tolerance:
            # Keeping a successor's finish target is a preference: drop it rather than fail.
            score, tubes, best = self._joint(members, states, ticks, free=True)
            if avoid is not None:
                score[ticks == avoid] = -np.inf
        old = self.target.get(finish)
        if old is not None and lo <= old <= hi and score[old - lo] >= -self.tolerance:
            choice = old - lo
        elif old is not None and np.max(score) >= -self.tolerance:
            # Re-timing: the target nearest the old one among those with at least half
            # the best margin, so that a small error moves the event a little, not to
            # the far end of its window, and the new section is not left at once.
            good = np.flatnonzero(score >= max(0.5 * float(np.max(score)), -self.tolerance))
            choice = int(good[np.argmin(np.abs(ticks[good] - old))])
        else:
            choice = int(np.argmax(score))
            if score[choice] < -self.tolerance:
                culprit = min(members, key=lambda m: float(np.max(best[m])))
                own = float(np.max(best[culprit]))
                if own >= -self.tolerance:
                    culprit = min(members, key=lambda m: float(best[m][choice]))
                    if best[culprit][choice] >= -self.tolerance:
                        detail = (
                            "each alone could, not together: their successors would need "
                            "different finish times"
                        )
                    else:
                        detail = (
                            f"each alone could, not together: at the best time "
                            f"{ticks[choice] * self.dt:g} s {culprit} has margin "
                            f"{best[culprit][choice] * 1e3:.3g} mm"
                        )
                else:
                    detail = f"best margin of {culprit}: {own * 1e3:.3g} mm"
                states_of = "the state of" if len(members) == 1 else "the states of"
                return self._fail(
                    finish,
                    [culprit],
                    states,
                    own,
                    f"no finish time of {finish} in [{ticks[0] * self.dt:g}, "
                    f"{ticks[-1] * self.dt:g}] s has cross sections containing {states_of} "
                    f"{', '.join(members)} ({detail})",
                )
        target = int(ticks[choice])
        for m in members:
            r = self._act[m]
            tube = int(tubes[m][choice])
            if tube != r.tube:
                r.v = math.nan  # a new tube goal: solve the QP again
            r.tube = tube
        self.target[finish] = target
        if old is not None and old != target:
            c = self._act.get(cause)
            margin = (
                c.sections.margin(c.tube, max(old - now, 0), states[c.plan.system])
                if c is not None
                else math.nan
            )
            self.retimings.append(
                Retiming(self.now, finish, old * self.dt, target * self.dt, cause, reason, margin)
            )
            for m in members:
                self._act[m].retimings += 1
                self._act[m].v = math.nan  # new remaining time: solve again
        return True

    def _joint(
        self,
        members: Sequence[str],
        states: dict[str, np.ndarray],
        ticks: np.ndarray,
        *,
        free: bool = False,
    ) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Score each candidate finish tick for all ``members`` together.

        For a member without fan-out, its margin at ``T`` is the one of its section
        ``CS(T − now)``. Members with a fan-out whose successors finish at the same event
        ``sf`` must agree on that event's tick ``S``: tube ``t`` counts at ``(T, S)``
        only if it serves the successor duration ``S − T`` and ``S`` lies in ``sf``'s
        window (and within the network's bounds on ``t(sf) − t(finish)``). When ``sf``
        already has a target (another running activity finishes there), ``S`` is that
        target unless ``free``: then ``sf`` may be re-timed later.

        Returns:
            ``score`` (n,) the smallest member margin per tick [m]; per member the tube
            to use at each tick (n,); per member its own best margin per tick (n,).
        """
        now = self.tick
        steps = ticks - now
        n = len(ticks)
        rows = np.arange(n)
        score = np.full(n, np.inf)
        tubes: dict[str, np.ndarray] = {}
        best: dict[str, np.ndarray] = {}
        groups: dict[str, list[tuple[str, np.ndarray]]] = {}
        for m in members:
            r = self._act[m]
            margins = r.sections.margins(states[r.plan.system], steps)  # (tubes, n)
            if r.serve is None:
                tubes[m] = np.argmax(margins, axis=0)
                best[m] = margins[tubes[m], rows]
                score = np.minimum(score, best[m])
            else:
                groups.setdefault(str(r.successor_finish), []).append((m, margins))
        dist = self.qcp.distance
        for sf, items in groups.items():
            isf = self.index[sf]
            lb, ub = self.windows.window(isf)
            jmax = max(self._act[m].serve.shape[1] - 1 for m, _ in items)  # type: ignore[union-attr]
            s_lo = int(ticks[0])
            if math.isfinite(lb):
                s_lo = max(s_lo, int(math.ceil(lb / self.dt - 1e-6)))
            s_hi = int(ticks[-1]) + jmax
            if math.isfinite(ub):
                s_hi = min(s_hi, int(math.floor(ub / self.dt + 1e-6)))
            candidates = np.arange(s_lo, s_hi + 1)
            fixed = self.target.get(sf)
            if fixed is not None and not free:
                candidates = candidates[candidates == fixed]
            if not len(candidates):
                for m, _ in items:
                    tubes[m] = np.zeros(n, dtype=np.int64)
                    best[m] = np.full(n, -np.inf)
                score[:] = -np.inf
                continue
            group = np.full((n, len(candidates)), np.inf)
            per: dict[str, tuple[np.ndarray, np.ndarray]] = {}
            for m, margins in items:
                r = self._act[m]
                serve = r.serve
                assert serve is not None
                ifin = self.index[r.plan.finish]
                j = candidates[None, :] - ticks[:, None]  # (n, S) successor steps
                span = j * self.dt  # [s]
                ok = (
                    (j >= 0)
                    & (j < serve.shape[1])
                    & (span >= -dist[isf, ifin] - 1e-9)
                    & (span <= dist[ifin, isf] + 1e-9)
                )
                mask = serve[:, np.clip(j, 0, serve.shape[1] - 1)] & ok[None]  # (tubes, n, S)
                cube = np.where(mask, margins[:, :, None], -np.inf)
                tube = np.argmax(cube, axis=0)  # (n, S)
                value = np.take_along_axis(cube, tube[None], axis=0)[0]  # (n, S)
                per[m] = (tube, value)
                group = np.minimum(group, value)
            pick = np.argmax(group, axis=1)  # (n,) the successor finish per tick
            for m, (tube, value) in per.items():
                tubes[m] = tube[rows, pick]
                best[m] = value.max(axis=1)
            score = np.minimum(score, group[rows, pick])
        return score, tubes, best

    def _fail(
        self,
        finish: str,
        members: list[str],
        states: dict[str, np.ndarray],
        margin: float,
        message: str,
    ) -> bool:
        name = members[0] if members else ""
        state = states[self._act[name].plan.system] if name else None
        self._abort(name, finish, state, margin, message)
        return False

    # -- setpoints and monitoring ---------------------------------------------------------

    def _solve(self, name: str, states: dict[str, np.ndarray]) -> bool:
        """Solve the setpoint QP of ``name`` for its remaining time and set the setpoints."""
        r = self._act[name]
        a = r.plan
        x = states[a.system]
        remaining = (self.target[a.finish] - self.tick) * self.dt
        normals, offsets = r.goals[r.tube]
        if normals is None:
            return self._fail(
                a.finish,
                [name],
                states,
                -math.inf,
                f"activity {name}: tube {r.tube} has an empty goal",
            )
        depth = _polygon_margin(normals, offsets, np.mean(a.tube_goals[r.tube], axis=0))
        choice = None
        for aim in (min(self.aim_margin, 0.5 * max(depth, 0.0)), 0.0):
            choice = choose_setpoint(
                a.kp,
                a.kd,
                x,
                remaining,
                normals,
                offsets - aim,
                np.mean(a.tube_goals[r.tube], axis=0),
                a.y_set_limits,
                a.yd_set_limits,
                solver=self.solver,
            )
            if choice is not None:
                break
        r.qp_solves += 1
        if choice is None:
            return False
        self.qp_times.append(choice.solve_time)
        r.v = a.kp * choice.y_set + a.kd * choice.yd_set
        self.setpoints[a.system] = (choice.y_set, choice.yd_set)
        self.plant.set_setpoints(
            self.channel[a.system], choice.y_set + self.origin[a.system], choice.yd_set
        )
        return True

    def _monitor(self, states: dict[str, np.ndarray]) -> None:
        now = self.tick
        # Events whose members need re-timing, with the member that asked and why.
        retime: dict[str, tuple[str, str]] = {}
        for name, r in self._act.items():
            if not r.active or r.start_tick == now:
                continue
            finish = r.plan.finish
            left = self.target[finish] - now
            x = states[r.plan.system]
            if left <= 0:
                retime.setdefault(finish, (name, "waiting"))
            elif (margin := r.sections.margin(r.tube, left, x)) < -self.tolerance:
                if not self.retime:
                    self._abort(
                        name,
                        finish,
                        x,
                        margin,
                        f"activity {name} left its flow tube: margin {margin * 1e3:.3g} mm "
                        f"in its section with {left * self.dt:g} s left (re-timing off)",
                    )
                    return
                retime.setdefault(finish, (name, "left section"))
        for finish, (cause, reason) in retime.items():
            if not self._schedule(finish, states, reason=reason, cause=cause):
                return
        for name, r in self._act.items():
            if not r.active:
                continue
            x = states[r.plan.system]
            left = self.target[r.plan.finish] - now
            if left < 0:
                continue
            need = self.resolve == "every_tick" or not math.isfinite(r.v)
            if not need:
                predicted = r.phi[left] @ x + r.gamma[left] * r.v
                need = r.goal_margin(predicted) < -self.tolerance
            if need and not self._solve(name, states):
                if self.status != "running":
                    return
                # The QP failed on the edge of the section: re-time once, then give up.
                if not self._schedule(
                    r.plan.finish,
                    states,
                    reason="qp infeasible",
                    cause=name,
                    avoid=self.target[r.plan.finish],
                ):
                    return
                if not self._solve(name, states):
                    left = self.target[r.plan.finish] - now
                    self._abort(
                        name,
                        r.plan.finish,
                        x,
                        r.sections.margin(r.tube, max(left, 0), x),
                        f"activity {name}: no admissible setpoint reaches tube "
                        f"{r.tube}'s goal in {left * self.dt:g} s",
                    )
                    return

    # -- results --------------------------------------------------------------------------

    def _abort(
        self, activity: str, event: str, state: npt.ArrayLike | None, margin: float, message: str
    ) -> None:
        xy = _pair(np.asarray(state)) if state is not None else (math.nan, math.nan)
        self.abort = AbortReport(self.now, activity, event, xy, float(margin), message)
        self.status = "aborted"

    def _record(self, states: dict[str, np.ndarray], elapsed: float) -> None:
        x = np.array([states[s] for s in self.systems]).reshape(-1, 2)  # (m, 2)
        u = np.array([self.setpoints[s] for s in self.systems]).reshape(-1, 2)
        active = np.array(
            [
                self._act_index[d] if d is not None else -1
                for d in (self.driver[s] for s in self.systems)
            ],
            dtype=np.int64,
        )
        margin = np.full((len(self.systems), 1), np.nan)
        for i, s in enumerate(self.systems):
            d = self.driver[s]
            if d is None or self.status != "running":
                continue
            r = self._act[d]
            left = self.target.get(r.plan.finish, -1) - self.tick
            if 0 <= left <= r.plan.n_steps:
                margin[i, 0] = r.sections.margin(r.tube, left, states[s])
        self._trace.append((self.now, np.hstack([x, u, margin]), elapsed, active))

    def trace(self) -> RunTrace:
        """Return the per-tick trace so far."""
        n, m = len(self._trace), len(self.systems)
        data = np.array([row[1] for row in self._trace]).reshape(n, m, 5)
        return RunTrace(
            time=np.array([row[0] for row in self._trace]),
            systems=self.systems,
            y=data[:, :, 0],
            yd=data[:, :, 1],
            y_set=data[:, :, 2],
            yd_set=data[:, :, 3],
            margin=data[:, :, 4],
            active=np.array([row[3] for row in self._trace], dtype=np.int64).reshape(n, m),
            activities=tuple(self.qcp.activities),
            tick_time=np.array([row[2] for row in self._trace]),
        )

    def report(self) -> RunReport:
        """Return the report of the run so far."""
        records = []
        for name, r in self._act.items():
            start = r.start_tick * self.dt if r.start_tick >= 0 else math.nan
            finish = r.finish_tick * self.dt if r.finish_tick >= 0 else math.nan
            records.append(
                ActivityRecord(
                    name=name,
                    system=r.plan.system,
                    start_time=start,
                    finish_time=finish,
                    initial_duration=r.initial_steps * self.dt
                    if r.initial_steps >= 0
                    else math.nan,
                    duration=finish - start,
                    tube=r.tube,
                    initial_tube=r.initial_tube,
                    initial_margin=r.initial_margin,
                    retimings=r.retimings,
                    qp_solves=r.qp_solves,
                    start_state=r.start_state,
                    end_state=r.end_state,
                )
            )
        ticks = np.array(self.tick_times) if self.tick_times else np.zeros(1)
        return RunReport(
            plan_name=self.qcp.plan_name,
            plant=type(self.plant).__name__,
            status=self.status if self.status != "running" else "aborted",
            time=self.now,
            control_period=self.dt,
            events=tuple(self.fired),
            activities=tuple(records),
            retimings=tuple(self.retimings),
            qp_solves=len(self.qp_times),
            qp_time_total=float(sum(self.qp_times)),
            qp_time_max=float(max(self.qp_times, default=0.0)),
            qp_time_median=float(np.median(self.qp_times)) if self.qp_times else 0.0,
            ticks=len(self.tick_times),
            tick_time_mean=float(ticks.mean()),
            tick_time_max=float(ticks.max()),
            plant_time_total=self.plant_time,
            abort=self.abort,
            observed=tuple(self.observed),
            origin=dict(self.origin),
            resolve=self.resolve,
            disturbances=tuple(self.disturbances),
        )


def _foot(system: str) -> str:
    """Return ``left``/``right`` for a foot system (``left_foot_z``), else ""."""
    for prefix in FOOT_PREFIXES:
        if system.startswith(prefix):
            return prefix.split("_")[0]
    return ""


def _pair(x: np.ndarray) -> tuple[float, float]:
    return float(x[0]), float(x[1])
