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

import math
import time
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import numpy.typing as npt

from chekhov_run.core import timing
from chekhov_run.core.schedule import EventWindows
from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.contingency import ContingentWindows, take_in
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.dispatch.records import AbortReport, EventRecord, Retiming, RunReport, RunTrace
from chekhov_run.dispatch.reporting import record_tick, report_of, trace_of
from chekhov_run.dispatch.running import RunningActivity
from chekhov_run.dispatch.targets import schedule, score_ticks
from chekhov_run.exceptions import DispatchError, PlantError, SolverError
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.base import EventListener, ObservedEvent, Plant

__all__ = ["Dispatcher"]

ZERO_STEP = np.zeros(1, dtype=np.int64)  # the sections with no time left: the tube goals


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
    ) -> None:
        self.qcp = qcp
        self.plant = plant
        self.config = config or DispatchConfig()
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
        for a in qcp.activities.values():
            if not (math.isfinite(a.kp) and math.isfinite(a.kd)):
                raise DispatchError(
                    f"plan {qcp.plan_name!r}: activity {a.name} asks {a.system} for gains "
                    f"the plant cannot realize: kp = {a.kp} [1/s²], kd = {a.kd} [1/s] "
                    "(expected finite gains)"
                )
        self.systems = tuple(systems)
        self.origin = {s: float((origin or {}).get(s, 0.0)) for s in systems}
        self.index = {name: i for i, name in enumerate(qcp.events)}
        # A contingent plan runs on its DC network; every other plan on its STN, as ever.
        self.contingency = ContingentWindows(qcp) if qcp.contingent else None
        self.windows: EventWindows | ContingentWindows = self.contingency or EventWindows(
            len(qcp.events),
            [(self.index[a], self.index[b], w) for a, b, w in qcp.dispatchable_edges],
            tolerance=self.config.window_tolerance,
        )
        self._listener = plant if isinstance(plant, EventListener) else None
        self._plant_t0 = float(plant.time)  # [s] plant time of the dispatcher's tick 0
        self._seen = 0  # observations taken in so far
        self._act = {name: RunningActivity(a) for name, a in qcp.activities.items()}  # by name
        for r in self._act.values():
            a = r.plan
            if a.n_tubes > 1 and a.successor is not None and a.serves.size:
                serve = np.zeros((a.n_tubes, int(a.serves[:, 2].max()) + 1), dtype=bool)
                serve[a.serves[:, 0], a.serves[:, 2]] = True
                sf = qcp.activities[str(a.successor)].finish
                isf, ifin = self.index[sf], self.index[a.finish]
                span = (-float(qcp.distance[isf, ifin]), float(qcp.distance[ifin, isf]))
                r.fanout = timing.FanOut(serve, sf, span)
        self.finishing: dict[str, list[str]] = {e: [] for e in qcp.events}
        self.starting: dict[str, list[str]] = {e: [] for e in qcp.events}
        for name, a in qcp.activities.items():
            self.finishing[a.finish].append(name)
            self.starting[a.start].append(name)
        # The channels whose activities end / start at each event (the plant's gate).
        self._ending = {
            e: [self.channel[qcp.activities[n].system] for n in self.finishing[e]]
            for e in qcp.events
        }
        self._beginning = {
            e: [self.channel[qcp.activities[n].system] for n in self.starting[e]]
            for e in qcp.events
        }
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
        self._trace: list[tuple[float, list[float], float, list[int]]] = []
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

    def running(self, name: str) -> RunningActivity:
        """Return the bookkeeping of activity ``name`` (its sections, tube, setpoint).

        Raises:
            KeyError: no such activity.
        """
        return self._act[name]

    def disturb(self, system: str, dy: float = 0.0, dyd: float = 0.0) -> None:
        """Jump a system's state now (``Plant.jump``: the ideal plant can, the biped not).

        Raises:
            DispatchError: unknown system.
            PlantError: the plant cannot jump states.
        """
        if system not in self.channel:
            raise DispatchError(
                f"cannot disturb {system!r}: the plan's systems are {', '.join(self.systems)}"
            )
        self.plant.jump(self.channel[system], dy, dyd)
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
            try:
                self.step()
            except PlantError as exc:
                # A command the plant refuses mid-run (a support switch it cannot make)
                # ends the run as an abort with a report, not a traceback.
                self._abort("", "", None, math.nan, f"the plant refused a command: {exc}")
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
            self.observed.extend(self.plant.advance(self.dt))
            self.plant_time += time.perf_counter() - started
            self.tick += 1
            # A plant that can fall (the biped) says so; nothing is left to dispatch then.
            if self.plant.fallen:
                self._abort("", "", None, math.nan, "the plant reports a fall")
            elif fault := self.plant.fault:
                self._abort("", "", None, math.nan, f"the plant reports a fault: {fault}")
        return self.report()

    def step(self) -> None:
        """Dispatch one tick at ``now``: events, initialisation, monitoring; record it.

        The caller advances the plant by Δ and increments :attr:`tick` (as :meth:`run`
        does).
        """
        started = time.perf_counter()
        states = {s: self.state(s) for s in self.systems}
        for s, x in states.items():
            if not (math.isfinite(x[0]) and math.isfinite(x[1])):
                # Every decision below compares the state with polygons: NaN fails them all.
                self._abort(
                    self.driver[s] or "",
                    "",
                    x,
                    math.nan,
                    f"the plant measured a non-finite state of {s} (channel "
                    f"{self.channel[s]}): y = {x[0] + self.origin[s]:g} m, y' = {x[1]:g} m/s",
                )
                break
        if self.status == "running" and self.tick == 0 and not self.fired:
            self._fire(0, states, forced=False)
        if self.status == "running" and self.contingency is not None:
            take_in(self, states)
        if self.status == "running":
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
                        outside = [(m, g) for m, g in outside if g < -self.config.tolerance]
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
            if self.contingency is not None and self.contingency.is_contingent(i):
                continue  # the world's: overdue is ContingentWindows.overdue's to say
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

        The plant must agree (a swing foot's touchdown); each must be running and inside
        the goal of one of its tubes; members whose fan-outs feed successors ending at
        one event must pick tubes serving one common successor finish time inside that
        event's window.
        """
        if not members:
            return True
        event = self._act[members[0]].plan.finish
        if not self.plant.may_finish(self._ending[event], self._beginning[event]):
            return False
        tolerance = self.config.tolerance
        for m in members:
            r = self._act[m]
            if not r.active or r.plan_goal_margin(states[r.plan.system]) < -tolerance:
                return False
        now = np.array([self.tick])
        # Before the target, an early finish needs a margin (robustness: a state that has
        # just crossed into its goal hands its successor a state on a section's edge).
        early = self.tick < self.target.get(event, self.tick)
        need = self.config.early_margin if early else -tolerance
        if early and not self.starting[event]:  # the plan's end: no handover to protect
            need = min(need, self.config.terminal_margin)
        if early and not math.isfinite(need):
            return False
        # No joint choice beats a member's own best tube goal: a cheap test first.
        for m in members:
            r = self._act[m]
            if np.max(r.sections.margins(states[r.plan.system], ZERO_STEP)) < need:
                return False
        joint = score_ticks(self, members, states, now)
        if joint.score[0] < need:
            joint = score_ticks(self, members, states, now, free=True)
        if joint.score[0] < need:
            return False
        for m in members:
            self._act[m].tube = int(joint.tubes[m][0])
        return True

    def _fire(self, i: int, states: dict[str, np.ndarray], *, forced: bool) -> None:
        event = self.qcp.events[i]
        window = self.windows.window(i)
        self.windows.execute(i, self.now)
        self.fired.append(
            EventRecord(event, self.now, window, self.qcp.window(self.qcp.events[0], event), forced)
        )
        if self._listener is not None:
            self._listener.event_fired(event, self._plant_t0 + self.now)
        self.target.pop(event, None)
        self._hand_over(event, states)

    def _hand_over(self, event: str, states: dict[str, np.ndarray]) -> None:
        """At ``event``: stop the activities finishing there, start and initialise the next."""
        for name in self.finishing[event]:
            r = self._act[name]
            r.active, r.done = False, True
            r.finish_tick = self.tick
            r.end_state = _pair(states[r.plan.system])
            if self.driver[r.plan.system] == name:
                self.driver[r.plan.system] = None
        new = self.starting[event]
        for name in new:
            r = self._act[name]
            r.active, r.start_tick = True, self.tick
            r.start_state = _pair(states[r.plan.system])
            self.driver[r.plan.system] = name
            self.plant.set_gains(self.channel[r.plan.system], r.plan.kp, r.plan.kd)
        self.plant.set_activities(
            [self.channel[s] for s, d in self.driver.items() if d is not None],
            [self.channel[self._act[n].plan.system] for n in new],
        )
        # Latest finish first: a fan-out's tube choice may depend on a later event's target.
        groups = sorted(
            {self._act[n].plan.finish for n in new},
            key=lambda e: -self._window(e)[1],
        )
        for finish in groups:
            joining = [n for n in new if self._act[n].plan.finish == finish]
            if not schedule(self, finish, states, reason="init", cause=joining[0]):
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
                    r.unreachable = False

    # -- contingent events and windows --------------------------------------------------

    def _window(self, event: str) -> tuple[float, float]:
        """Return the window [s] of ``event`` its target is chosen in.

        On a contingent plan, where the events still to come let it happen
        (:meth:`ContingentWindows.planning_window`); else its window.
        """
        i = self.index[event]
        if self.contingency is not None:
            return self.contingency.planning_window(i)
        return self.windows.window(i)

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
        """Set the paper's constant setpoint of ``name`` for its remaining time (Fig. 9).

        Constant sections only (stepwise ones steer with :meth:`_steer`): in closed form
        (:func:`chekhov_run.core.steering.paper_input`) or, with ``config.solver`` a qpsolvers
        backend, by the QP of :mod:`chekhov_run.core.setpoint`; the setpoints go to the plant.
        """
        r = self._act[name]
        a = r.plan
        x = states[a.system]
        left = self.target[a.finish] - self.tick
        if r.geometry.empty[r.tube]:
            return self._fail(
                a.finish,
                [name],
                states,
                -math.inf,
                f"activity {name}: tube {r.tube} has an empty goal",
            )
        started = time.perf_counter()
        r.qp_solves += 1
        try:
            choice = r.paper_setpoint(r.tube, x, left, self.dt, self.config)
        except SolverError as exc:
            return self._solver_failed(name, states, left, exc)
        if choice is None:
            return False
        v, u = choice
        self.qp_times.append(time.perf_counter() - started)
        r.v = v
        self._apply(r, v, u)
        return True

    def _steer(self, name: str, states: dict[str, np.ndarray], left: int) -> None:
        """Apply the per-tick law of stepwise sections (:meth:`RunningActivity.steer`)."""
        r = self._act[name]
        if r.geometry.empty[r.tube]:
            self._fail(
                r.plan.finish,
                [name],
                states,
                -math.inf,
                f"activity {name}: tube {r.tube} has an empty goal",
            )
            return
        try:
            choice = r.steer(states[r.plan.system], left, self.dt, self.config, self.qp_times)
        except SolverError as exc:
            self._solver_failed(name, states, left, exc)
            return
        if choice is not None:
            self._apply(r, *choice)

    def _solver_failed(
        self, name: str, states: dict[str, np.ndarray], left: int, exc: SolverError
    ) -> bool:
        """Abort on a setpoint solver's fault (not an infeasible goal: no re-timing helps)."""
        r = self._act[name]
        margin = r.sections.margin(r.tube, max(left, 0), states[r.plan.system])
        return self._fail(
            r.plan.finish,
            [name],
            states,
            margin,
            f"activity {name}: the setpoint QP failed with {left * self.dt:g} s left: {exc}",
        )

    def _apply(self, r: RunningActivity, v: float, u: tuple[float, float]) -> None:
        """Send the setpoints ``u = (y_set, yd_set)`` of input ``v`` to the plant."""
        system = r.plan.system
        r.v_applied = v
        self.setpoints[system] = u
        self.plant.set_setpoints(self.channel[system], u[0] + self.origin[system], u[1])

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
            elif (margin := r.sections.margin(r.tube, left, x)) < -self.config.tolerance:
                if not self.config.retime:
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
            if not schedule(self, finish, states, reason=reason, cause=cause):
                return
        for name, r in self._act.items():
            if not r.active:
                continue
            x = states[r.plan.system]
            left = self.target[r.plan.finish] - now
            if left < 0:
                continue
            if r.stepwise:
                if left >= 1:
                    self._steer(name, states, left)
                    if self.status != "running":
                        return
                continue
            need = self.config.resolve == "every_tick" or not math.isfinite(r.v)
            if not need:
                predicted = r.phi[left] @ x + r.gamma[left] * r.v
                need = r.goal_margin(predicted) < -self.config.tolerance
            if need and not self._solve(name, states):
                if self.status != "running":
                    return
                # The QP failed on the edge of the section: re-time once, then give up.
                if not schedule(
                    self,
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
        record_tick(self, states, elapsed)

    def trace(self) -> RunTrace:
        """Return the per-tick trace so far."""
        return trace_of(self)

    def report(self) -> RunReport:
        """Return the report of the run so far."""
        return report_of(self)


def _pair(x: np.ndarray) -> tuple[float, float]:
    return float(x[0]), float(x[1])
