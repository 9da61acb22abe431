"""The flow-tube executor: fire each event when its activities reach their goals, re-time.

The dispatcher's default strategy (Hofmann & Williams, "Dispatcher"), one tick of it per
:meth:`AdaptiveExecutor.tick`:

1. **Transition.** An event fires when the windows allow it (every event it must follow
   has happened and ``t ≥ lb``), the plant agrees (``Plant.may_finish``) and every
   activity finishing at it is inside its tube goal, ``N x ≤ h``; as early as that holds
   (``DispatchConfig.fire = "greedy"``) or not before its target ``T`` (``"target"``), or
   at ``t = ub`` regardless (forced; but an activity then outside its goal aborts the run).
   The activities it starts are handed over (:func:`~chekhov_run.dispatch.targets.hand_over`).
2. **Initialisation** of a target ``T`` and a tube per activity:
   :mod:`chekhov_run.dispatch.targets`.
3. **Monitoring.** With ``r = T − t`` left, the state must lie in ``CS(r)``; if it does
   not, the event is re-timed, or the run aborts when no ``T'`` works. If the predicted
   end state ``x(T) = Φ(r) x + γ(r) v`` (``v = kp·y_set + kd·yd_set``, setpoints held)
   leaves the tube goal, the setpoint QP of Fig. 9 is solved again (``resolve="on_exit"``),
   or it is solved every tick (``resolve="every_tick"``); stepwise sections steer with
   the per-tick law (:meth:`RunningActivity.steer`).

A contingent plan's observations come in first (:func:`~chekhov_run.dispatch.intake.take_in`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from chekhov_run.dispatch.channels import PlantView
from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.intake import take_in
from chekhov_run.dispatch.records import EventRecord
from chekhov_run.dispatch.running import RunningActivity
from chekhov_run.dispatch.stance import Box, coupled_setpoints
from chekhov_run.dispatch.state import DispatchPlan, DispatchState, StopWords
from chekhov_run.dispatch.targets import hand_over, schedule, score_ticks
from chekhov_run.exceptions import SolverError
from chekhov_run.plants.base import EventListener

__all__ = ["AdaptiveExecutor"]

ZERO_STEP = np.zeros(1, dtype=np.int64)  # the sections with no time left: the tube goals

#: How a dispatcher run that the plant ends is reported.
DISPATCHER_WORDS = StopWords(
    refused="the plant refused a command: {detail}",
    fell="the plant reports a fall",
    faulted="the plant reports a fault: {detail}",
)


class AdaptiveExecutor:
    """Dispatch a plan by its flow tubes: greedy or target firing, re-timing, monitoring.

    Args:
        plan: the plan's tables.
        config: the options.
        state: the run's state (updated in place).
        view: the plant, by plan system.
        listener: told of each event the dispatcher fires (a plant that listens), or None.
    """

    stop_words = DISPATCHER_WORDS
    max_time: float | None = None  # the plan's own: its latest finite window bound + 1 s

    def __init__(
        self,
        plan: DispatchPlan,
        config: DispatchConfig,
        state: DispatchState,
        view: PlantView,
        listener: EventListener | None = None,
    ) -> None:
        self.plan = plan
        self.config = config
        self.state = state
        self.view = view
        self.listener = listener

    @property
    def stance_couplings(self) -> int:
        """Double-support ticks whose ZMP pair was moved into the two soles.

        :meth:`_couple_stance` counts them in the run's state; the report has them too.
        """
        return self.state.stance_couplings

    def tick(self, states: dict[str, np.ndarray]) -> None:
        """One tick at ``state.now``: observations, events, initialisation, monitoring."""
        plan, state = self.plan, self.state
        for s, x in states.items():
            if not (math.isfinite(x[0]) and math.isfinite(x[1])):
                # Every decision below compares the state with polygons: NaN fails them all.
                state.stop(
                    state.driver[s] or "",
                    "",
                    x,
                    math.nan,
                    f"the plant measured a non-finite state of {s} (channel "
                    f"{plan.channel[s]}): y = {x[0] + plan.origin[s]:g} m, y' = {x[1]:g} m/s",
                )
                break
        if state.running and state.tick == 0 and not state.fired:
            self._fire(0, states, forced=False)
        if state.running and state.contingency is not None:
            take_in(plan, self.config, state, self.view, states)
        if state.running:
            self._transitions(states)
        if state.running and not state.windows.n_pending:
            state.status = "succeeded"
        if state.running:
            self._monitor(states)

    # -- transition -----------------------------------------------------------------------

    def _transitions(self, states: dict[str, np.ndarray]) -> None:
        plan, state = self.plan, self.state
        windows = state.windows
        now = state.now
        progress = True
        while progress and state.running:
            progress = False
            for i in windows.enabled_events(now):
                event = plan.qcp.events[i]
                lb, ub = windows.window(i)
                members = plan.finishing[event]
                ready = self._ready(members, states)
                forced = not ready and now >= ub - 1e-9
                if not (ready or forced):
                    continue
                if forced and not self._may_force(event, ub, members, states):
                    return
                self._fire(i, states, forced=forced)
                progress = True
                break
        if not state.running:
            return
        # The world's events are left out: overdue is ContingentWindows.overdue's to say.
        late = windows.first_overdue(now, 1e-9)
        if late is not None:
            event = plan.qcp.events[late]
            ub = windows.window(late)[1]
            waits = [
                plan.qcp.events[j] for j in windows.waits_for(late) if not windows.is_executed(j)
            ]
            state.stop(
                "",
                event,
                None,
                math.nan,
                f"event {event} is overdue: its window ends at {ub:g} s and it "
                f"still waits for {', '.join(waits) or 'nothing'}",
            )

    def _may_force(
        self, event: str, ub: float, members: Sequence[str], states: dict[str, np.ndarray]
    ) -> bool:
        """Whether ``event``, due at ``ub`` [s] and not ready, may fire; else abort.

        Every activity finishing at it must run, and be inside its plan goal: firing with
        one outside would report success for a plan whose goal was not reached.
        """
        state = self.state
        idle = [m for m in members if not state.activities[m].active]
        if idle:
            state.stop(
                idle[0],
                event,
                None,
                math.nan,
                f"event {event} is due at {ub:g} s but activity {idle[0]} finishing at it "
                "never started",
            )
            return False
        outside = [
            (m, state.activities[m].plan_goal_margin(states[state.activities[m].plan.system]))
            for m in members
        ]
        outside = [(m, g) for m, g in outside if g < -self.config.tolerance]
        if outside:
            name, margin = min(outside, key=lambda item: item[1])
            state.stop(
                name,
                event,
                states[state.activities[name].plan.system],
                margin,
                f"event {event} is due at {ub:g} s but activity {name} "
                f"is outside its goal (margin {margin:.3g} in (y, y'))",
            )
            return False
        return True

    def _ready(self, members: Sequence[str], states: dict[str, np.ndarray]) -> bool:
        """Whether every activity finishing at one event may finish now.

        The plant must agree (a swing foot's touchdown); each must be running and inside
        the goal of one of its tubes; members whose fan-outs feed successors ending at
        one event must pick tubes serving one common successor finish time inside that
        event's window.
        """
        if not members:
            return True
        plan, state, config = self.plan, self.state, self.config
        event = state.activities[members[0]].plan.finish
        if not self.view.may_finish(plan.ending_systems[event], plan.starting_systems[event]):
            return False
        landings = state.landings
        tubes = {m: state.activities[m].tube for m in members}
        if landings is not None and not landings.ready(event, members, tubes, states):
            return False  # no one landing in the region puts every member in its goal
        tolerance = config.tolerance
        for m in members:
            r = state.activities[m]
            if not r.active or r.plan_goal_margin(states[r.plan.system]) < -tolerance:
                return False
        now = np.array([state.tick])
        # Before the target, an early finish needs a margin (robustness: a state that has
        # just crossed into its goal hands its successor a state on a section's edge).
        early = state.tick < state.target.get(event, state.tick)
        need = config.early_margin if early else -tolerance
        if early and not plan.starting[event]:  # the plan's end: no handover to protect
            need = min(need, config.terminal_margin)
        if early and not math.isfinite(need):
            return False
        # No joint choice beats a member's own best tube goal: a cheap test first.
        for m in members:
            r = state.activities[m]
            if np.max(r.sections.margins(states[r.plan.system], ZERO_STEP)) < need:
                return False
        joint = score_ticks(plan, state, members, states, now)
        if joint.score[0] < need:
            joint = score_ticks(plan, state, members, states, now, free=True)
        if joint.score[0] < need:
            return False
        tubes = {m: int(joint.tubes[m][0]) for m in members}
        if landings is not None and not landings.ready(event, members, tubes, states):
            return False
        for m in members:
            state.activities[m].tube = tubes[m]
        return True

    def _fire(self, i: int, states: dict[str, np.ndarray], *, forced: bool) -> None:
        plan, state = self.plan, self.state
        event = plan.qcp.events[i]
        window = state.windows.window(i)
        state.windows.execute(i, state.now)
        state.fired.append(EventRecord(event, state.now, window, plan.static_window[event], forced))
        if self.listener is not None:
            self.listener.event_fired(event, state.plant_t0 + state.now)
        state.target.pop(event, None)
        if state.landings is not None:
            landing = state.landings.land(event, state.now, states)
            if landing is not None and not landing.inside:
                state.stop("", event, None, math.nan, state.landings.violation(landing))
                return
            if landing is not None and any(landing.offset):
                state.landed(event)  # its frame's activities prepared before: again, later
        hand_over(plan, self.config, state, self.view, event, states)

    # -- setpoints and monitoring ---------------------------------------------------------

    def _solve(self, name: str, states: dict[str, np.ndarray]) -> bool:
        """Set the paper's constant setpoint of ``name`` for its remaining time (Fig. 9).

        Constant sections only (stepwise ones steer with :meth:`_steer`): in closed form
        (:func:`chekhov_run.core.steering.paper_input`) or, with ``config.solver`` a qpsolvers
        backend, by the QP of :mod:`chekhov_run.core.setpoint`; the setpoints go to the plant.
        """
        state = self.state
        r = state.activities[name]
        a = r.plan
        x = states[a.system]
        left = state.target[a.finish] - state.tick
        if r.geometry.empty[r.tube]:
            return state.fail(
                a.finish,
                [name],
                states,
                -math.inf,
                f"activity {name}: tube {r.tube} has an empty goal",
            )
        started = time.perf_counter()
        r.qp_solves += 1
        try:
            choice = r.paper_setpoint(r.tube, x, left, self.plan.dt, self.config)
        except SolverError as exc:
            return self._solver_failed(name, states, left, exc)
        if choice is None:
            return False
        v, u = choice
        state.qp_times.append(time.perf_counter() - started)
        r.v = v
        self._apply(r, v, u)
        return True

    def _steer(self, name: str, states: dict[str, np.ndarray], left: int) -> None:
        """Apply the per-tick law of stepwise sections (:meth:`RunningActivity.steer`)."""
        state = self.state
        r = state.activities[name]
        if r.geometry.empty[r.tube]:
            state.fail(
                r.plan.finish,
                [name],
                states,
                -math.inf,
                f"activity {name}: tube {r.tube} has an empty goal",
            )
            return
        landing = state.landings.steering.get(name) if state.landings is not None else None
        try:
            choice = r.steer(
                states[r.plan.system], left, self.plan.dt, self.config, state.qp_times, landing
            )
        except SolverError as exc:
            self._solver_failed(name, states, left, exc)
            return
        if choice is not None:
            self._apply(r, *choice)

    def _solver_failed(
        self, name: str, states: dict[str, np.ndarray], left: int, exc: SolverError
    ) -> bool:
        """Abort on a setpoint solver's fault (not an infeasible goal: no re-timing helps)."""
        r = self.state.activities[name]
        margin = r.sections.margin(r.tube, max(left, 0), states[r.plan.system])
        return self.state.fail(
            r.plan.finish,
            [name],
            states,
            margin,
            f"activity {name}: the setpoint QP failed with {left * self.plan.dt:g} s left: {exc}",
        )

    def _apply(self, r: RunningActivity, v: float, u: tuple[float, float]) -> None:
        """Send the setpoints ``u = (y_set, yd_set)`` of input ``v`` to the plant."""
        system = r.plan.system
        r.v_applied = v
        self.state.setpoints[system] = u
        self.view.set_setpoints(system, u[0], u[1])

    def _monitor(self, states: dict[str, np.ndarray]) -> None:
        plan, state, config = self.plan, self.state, self.config
        now = state.tick
        # Events whose members need re-timing, with the member that asked and why.
        retime: dict[str, tuple[str, str]] = {}
        live = state.running_activities()  # plan order, as a pass over them all would go
        for name, r in live:
            if r.start_tick == now:
                continue
            finish = r.plan.finish
            left = state.target[finish] - now
            x = states[r.plan.system]
            if left <= 0:
                retime.setdefault(finish, (name, "waiting"))
            elif (margin := r.sections.margin(r.tube, left, x)) < -config.tolerance:
                if state.landings is not None and state.landings.widen(name):
                    # Out of the fixed footholds' tube: on in the landing region's tubes.
                    margin = r.sections.margin(r.tube, left, x)
                    if margin >= -config.tolerance:
                        continue
                if not config.retime:
                    state.stop(
                        name,
                        finish,
                        x,
                        margin,
                        f"activity {name} left its flow tube: margin {margin * 1e3:.3g} mm "
                        f"in its section with {left * plan.dt:g} s left (re-timing off)",
                    )
                    return
                retime.setdefault(finish, (name, "left section"))
        for finish, (cause, reason) in retime.items():
            if not schedule(plan, config, state, finish, states, reason=reason, cause=cause):
                return
            if state.landings is not None and not self._before_landing(finish, states):
                return
        if state.landings is not None:  # where each swing lands, chosen this tick
            state.landings.choose(state.live, state.target, now, states)
        for name, r in live:
            left = state.target[r.plan.finish] - now
            if left < 0:
                continue
            if r.stepwise:
                if left >= 1:
                    self._steer(name, states, left)
                    if not state.running:
                        return
                continue
            if not self._hold_or_solve(name, r, states, left):
                return
        if state.landings is not None:  # the double support's ZMP inside its two soles
            self._couple_stance(states)

    def _neighbour(self, r: RunningActivity, before: bool) -> RunningActivity | None:
        """The activity on ``r``'s system that ends where ``r`` starts (or starts where it ends)."""
        plan = self.plan
        names = plan.finishing[r.plan.start] if before else plan.starting[r.plan.finish]
        for name in names:
            other = self.state.activities[name]
            if other.plan.system == r.plan.system:
                return other
        return None

    def _sole_boxes(self, pair: Sequence[RunningActivity]) -> list[Box] | None:
        """The two soles' ZMP boxes of a double support on ``(cm_x, cm_y)`` (None: not one).

        The back sole: the single supports' before it, as they ran; the front sole: those
        after it, moved by their frame's landing. A double support is an activity whose
        span holds both of its neighbours' on each axis. The final one (to the stop) has
        no single support after it and stays uncoupled: coupled with its front sole taken
        from its own span, it lost runs on the biped (``docs/robustness.md``, "The final
        stop").
        """
        landings = self.state.landings
        back: list[tuple[float, float]] = []
        front: list[tuple[float, float]] = []
        for r in pair:
            before, after = self._neighbour(r, True), self._neighbour(r, False)
            if before is None or after is None:
                return None
            frame = 0.0 if landings is None else landings.frame_offset(after.plan.name)
            shift = frame - after.offset
            lo, hi = after.y_set_limits
            spans = (before.y_set_limits, (lo + shift, hi + shift))
            own = r.y_set_limits
            width = own[1] - own[0]
            if any(b - a >= width for a, b in spans):
                return None
            back.append(spans[0])
            front.append(spans[1])
        return [(back[0], back[1]), (front[0], front[1])]

    def _couple_stance(self, states: dict[str, np.ndarray]) -> None:
        """Send the double support's two CM setpoints as a ZMP its two soles can realise.

        Plans with footholds only (the dispatcher knows the soles from the landings):
        when ``(x_set, y_set)`` lies outside the hull of the two soles' ZMP boxes, the
        setpoint of the channel that keeps the larger margin moves onto the hull
        (:func:`chekhov_run.dispatch.stance.coupled_setpoints`), instead of the plant's
        nearest-point projection taking the lateral ZMP away (``docs/robustness.md``).
        """
        state = self.state
        pair: list[RunningActivity] = []
        for axis in (0, 1):
            found = [
                r
                for _, r in state.running_activities()
                if r.plan.axis == axis and r.plan.kp < 0.0 and r.plan.kd == 0.0 and r.stepwise
            ]
            if len(found) != 1:
                return
            pair.append(found[0])
        boxes = self._sole_boxes(pair)
        if boxes is None:
            return
        lefts = [state.target[r.plan.finish] - state.tick for r in pair]
        setpoints = [state.setpoints.get(r.plan.system) for r in pair]
        if min(lefts) < 1 or any(u is None for u in setpoints):
            return
        xs = [states[r.plan.system] for r in pair]
        zmp = (setpoints[0][0], setpoints[1][0])  # type: ignore[index]

        def margin_of(axis: int, y_set: float) -> float:
            r = pair[axis]
            v = r.plan.kp * y_set + r.plan.kd * setpoints[axis][1]  # type: ignore[index]
            return r.next_margin(xs[axis], lefts[axis], v)

        limits = (pair[0].y_set_limits, pair[1].y_set_limits)
        move = coupled_setpoints(boxes, zmp, limits, margin_of)
        if move is None:
            return
        axis, y_set = move
        r = pair[axis]
        yd_set = setpoints[axis][1]  # type: ignore[index]
        self.state.stance_couplings += 1
        self._apply(r, r.plan.kp * y_set + r.plan.kd * yd_set, (y_set, yd_set))

    def _before_landing(self, finish: str, states: dict[str, np.ndarray]) -> bool:
        """Bring forward what must happen before a landing re-timed earlier; False: aborted.

        A landing's target ``T`` may move earlier (a pushed single support in its region
        tubes); an event still to come that must precede it by at least ``w``
        (``t_e − t_land ≤ −w``, e.g. the swing's apex before its descent's shortest
        time) keeps its own target unless it is re-timed too, to no later than ``T − w``:
        else it fires late and the landing's window no longer holds ``T``.
        """
        plan, state = self.plan, self.state
        if finish not in state.landings.by_event or finish not in state.target:  # type: ignore[union-attr]
            return True
        land = state.target[finish]
        for source, event, weight in plan.qcp.dispatchable_edges:
            if source != finish or weight >= 0.0 or event not in state.target:
                continue
            latest = land + round(weight / plan.dt)
            if state.target[event] <= latest:
                continue
            members = [m for m in plan.finishing[event] if state.activities[m].active]
            if not members:
                continue
            cause = members[0]
            if not schedule(
                plan,
                self.config,
                state,
                event,
                states,
                reason="landing",
                cause=cause,
                latest=latest,
            ):
                return False
        return True

    def _hold_or_solve(
        self, name: str, r: RunningActivity, states: dict[str, np.ndarray], left: int
    ) -> bool:
        """Keep a constant setpoint whose prediction stays in its goal, else solve again.

        When the QP fails on the edge of the section: re-time once, then give up (abort).
        Returns False when the run aborted.
        """
        plan, state, config = self.plan, self.state, self.config
        x = states[r.plan.system]
        need = config.resolve == "every_tick" or not math.isfinite(r.v)
        if not need:
            predicted = r.phi[left] @ x + r.gamma[left] * r.v
            need = r.goal_margin(predicted) < -config.tolerance
        if not need or self._solve(name, states):
            return True
        if not state.running:
            return False
        finish = r.plan.finish
        if not schedule(
            plan,
            config,
            state,
            finish,
            states,
            reason="qp infeasible",
            cause=name,
            avoid=state.target[finish],
        ):
            return False
        if self._solve(name, states):
            return True
        left = state.target[finish] - state.tick
        state.stop(
            name,
            finish,
            x,
            r.sections.margin(r.tube, max(left, 0), x),
            f"activity {name}: no admissible setpoint reaches tube "
            f"{r.tube}'s goal in {left * plan.dt:g} s",
        )
        return False
