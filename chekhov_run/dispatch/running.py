"""One running activity as the dispatcher sees it: its sections, dynamics, tube and record."""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from chekhov_run.core import timing
from chekhov_run.core.geometry import Sections, halfplanes, margin
from chekhov_run.core.siso import transition
from chekhov_run.core.steering import StepRows, paper_input, split_input
from chekhov_run.dispatch.config import CLOSED_FORM, GOAL_MARGIN, DispatchConfig
from chekhov_run.dispatch.records import ActivityRecord
from chekhov_run.io.artifact import ActivityPlan

__all__ = ["RunningActivity", "prepare_shapes"]


@dataclass(frozen=True, eq=False)
class _Geometry:
    """What the dispatcher derives from an activity's artifact data, once per loaded plan."""

    sections: Sections
    phi: np.ndarray  # (K + 1, 2, 2) Φ(kΔ)
    gamma: np.ndarray  # (K + 1, 2) γ(kΔ)
    goals: list[tuple[np.ndarray, np.ndarray]]  # H-form of each tube's goal
    centres: list[np.ndarray]  # each tube goal's vertex mean: the paper's setpoint aims at it
    depths: list[float]  # each centre's margin in its goal [m]
    empty: list[bool]  # each tube goal is degenerate (contains nothing)
    middle_input: float  # v of the setpoint box's middle (fixed setpoints at their value)
    plan_goal: tuple[np.ndarray, np.ndarray]  # H-form of the plan's goal
    steps: StepRows | None  # the per-tick law's rows (stepwise sections only)


#: Tube shapes whose geometry is kept (a walk has a few dozen, :mod:`chekhov_run.io.activities`).
GEOMETRY_CAPACITY = 128
# A campaign runs one loaded plan hundreds of times: a shape's H-forms (seconds for the
# ten-step walk's 44) are computed once per loaded plan; every activity of the shape
# translates them (a vector addition) instead of computing its own.
_SHAPES: OrderedDict[tuple[int, int], tuple[object, _Geometry]] = OrderedDict()


def _shape_geometry(plan: ActivityPlan, shape: int | None = None) -> _Geometry:
    """Return the geometry of ``plan``'s tube shape, untranslated (computed once, kept).

    ``shape``: another shape of the same activity (its nominal tubes), default its own.
    """
    index = plan.shape if shape is None else shape
    key = (id(plan.store), index)
    found = _SHAPES.get(key)
    if found is not None and found[0] is plan.store:
        _SHAPES.move_to_end(key)
        return found[1]
    tubes = plan.store.tubes(index, 0.0)
    n_tubes = plan.store.n_tubes(index)
    sections = Sections(tubes.vertices, tubes.offsets, (n_tubes, plan.n_steps + 1))
    phi, gamma = transition(plan.kp, plan.kd, plan.durations)
    steps = None
    if plan.tube_kind == "stepwise" and plan.n_steps >= 1:
        steps = StepRows(sections.normals, sections.offsets, phi[1], gamma[1])
    goals = [halfplanes(g) for g in tubes.goals]
    centres = [np.mean(g, axis=0) for g in tubes.goals]
    geometry = _Geometry(
        sections,
        phi,
        gamma,
        goals,
        centres,
        [margin(n, h, c) for (n, h), c in zip(goals, centres, strict=True)],
        [bool(np.isneginf(h).any()) for _, h in goals],
        math.nan,
        (np.zeros((0, 2)), np.zeros(0)),
        steps,
    )
    _SHAPES[key] = (plan.store, geometry)
    while len(_SHAPES) > GEOMETRY_CAPACITY:
        _SHAPES.popitem(last=False)
    return geometry


def prepare_shapes(plans: Iterable[ActivityPlan]) -> int:
    """Derive the geometry of the tube shapes of ``plans``, the first :data:`GEOMETRY_CAPACITY`.

    Before a run: a shape's H-forms cost up to tens of milliseconds (a swing with many
    tubes), its translation to one activity well under one. Returns the shapes prepared.
    """
    first: dict[tuple[int, int], ActivityPlan] = {}
    for plan in plans:
        first.setdefault((id(plan.store), plan.shape), plan)
        if plan.nominal_shape >= 0:
            first.setdefault((id(plan.store), plan.nominal_shape), plan)
        if len(first) >= GEOMETRY_CAPACITY:
            break
    for (_, index), plan in first.items():
        _shape_geometry(plan, index)
    return len(first)


def _geometry(plan: ActivityPlan, offset: float = 0.0, nominal: bool = False) -> _Geometry:
    """Return ``plan``'s geometry: its shape's moved by ``(shift + offset, 0)``.

    A half-plane ``n · x ≤ h`` moved by ``(δ, 0)`` is ``n · x ≤ h + n_y δ``: the normals,
    Φ and γ are the shape's, the offsets (sections, tube goals) move, and so do the goal
    centres; the margins of the centres do not. ``offset`` [m] is the landing's of the
    activity's foothold frame (the plan's goal moves by it too); ``nominal``: the
    activity's nominal tubes (``nominal_shape``) instead of its own.
    """
    shape = _shape_geometry(plan, plan.nominal_shape if nominal else None)
    delta = plan.shift + offset
    move = np.array([delta, 0.0])
    sections, goals, centres, steps = shape.sections, shape.goals, shape.centres, shape.steps
    if delta != 0.0:
        sections = sections.translated(delta)
        goals = [(n, h + n[:, 0] * delta) for n, h in goals]
        centres = [c + move for c in centres]
        if steps is not None:
            steps = steps.translated(sections.offsets)
    plan_goal = halfplanes(plan.goal)
    if offset != 0.0:
        plan_goal = (plan_goal[0], plan_goal[1] + plan_goal[0][:, 0] * offset)
    return _Geometry(
        sections,
        shape.phi,
        shape.gamma,
        goals,
        centres,
        shape.depths,
        shape.empty,
        _middle_input(plan) + plan.kp * offset,
        plan_goal,
        steps,
    )


class RunningActivity:
    """The dispatcher's bookkeeping for one activity (mutable)."""

    def __init__(self, plan: ActivityPlan) -> None:
        self.plan = plan
        self._geometry: _Geometry | None = None  # held from prepare() to release()
        # Sections under a setpoint re-chosen every tick: the per-tick law steers them.
        self.stepwise = plan.tube_kind == "stepwise" and plan.n_steps >= 1
        # The fan-out: which successor durations each tube serves; None: no fan-out.
        self.fanout: timing.FanOut | None = None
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
        self.v = math.nan  # kp·y_set + kd·yd_set of the paper's constant setpoint (NaN: solve)
        self.v_applied = math.nan  # the input on the plant now (stepwise: may differ from v)
        self.unreachable = False  # no constant setpoint reached the goal at the last try
        self.start_state = (math.nan, math.nan)
        self.end_state = (math.nan, math.nan)
        # Foothold regions: the landing offset of its frame along its axis [m] (0: none),
        # and the nominal tubes of an activity whose goal a region widened.
        self.offset = 0.0
        self._nominal: _Geometry | None = None
        # The frame the per-tick law steered in last: None (its own tubes) or the landing
        # offset d [m] its nominal tubes were moved by (a change solves the QP again).
        self.steered: float | None = None
        # The landing offset its goal counts at [m] (activities whose goal a region
        # widened: the dispatcher's choice, :mod:`chekhov_run.dispatch.landings`).
        self.landing = 0.0
        # Such an activity runs in its nominal tubes (the fixed footholds') until its
        # landing is needed (:meth:`widen`), then in its own (region) tubes.
        self.widened = False

    def prepare(self) -> _Geometry:
        """Make the geometry now and hold it until :meth:`release`; return it.

        The dispatcher does it before the activity starts, outside the ticks (a shape's
        first H-forms take milliseconds).
        """
        if self._geometry is None:
            self._geometry = _geometry(self.plan, self.offset)
            if self.plan.nominal_shape >= 0:
                self._nominal = _geometry(self.plan, self.offset, nominal=True)
        return self._geometry

    def move_to(self, offset: float) -> None:
        """Run translated by the landing ``offset`` [m] of its foothold frame, along its axis.

        A geometry prepared with another offset is translated again (well under a
        millisecond); the paper's setpoint is solved again.
        """
        if offset == self.offset:
            return
        self.offset = float(offset)
        if self._geometry is not None:
            self._geometry = None
            self.prepare()
        else:
            self._nominal = None
        self.v = math.nan
        self.unreachable = False

    @property
    def prepared(self) -> bool:
        """Whether the geometry is held (:meth:`prepare`)."""
        return self._geometry is not None

    def release(self) -> None:
        """Let the geometry go (a finished activity's; made again if asked for)."""
        self._geometry = None
        self._nominal = None

    def widen(self) -> bool:
        """Run in its region tubes from now on (True: it ran in its nominal ones until now).

        An activity whose goal a landing's region widened (``nominal_shape`` ≥ 0) starts
        in its nominal tubes, exactly the fixed-foothold walk's (an undisturbed walk keeps
        that walk's timing and setpoints); the dispatcher widens it when its state leaves
        them or its landing moves. The region tubes contain the nominal ones at every
        tick (their goal contains the nominal goal), so the state stays inside; the
        paper's setpoint is solved again.
        """
        if self.widened or self.plan.nominal_shape < 0:
            return False
        self.widened = True
        self.v = math.nan
        self.unreachable = False
        return True

    @property
    def geometry(self) -> _Geometry:
        """Its sections' H-forms, Φ, γ and goals: held once prepared, else made now.

        Made from its shape's (kept, :func:`_shape_geometry`) by a translation, well
        under a millisecond. The nominal tubes' until :meth:`widen` for an activity whose
        goal a landing's region widened.
        """
        if self.plan.nominal_shape >= 0 and not self.widened:
            return self.nominal
        if self._geometry is not None:
            return self._geometry
        return _geometry(self.plan, self.offset)

    @property
    def nominal(self) -> _Geometry:
        """The nominal tubes' geometry (towards the un-widened goal), moved like its own.

        Only for an activity whose goal a landing's region widened (``region_of``).
        """
        if self._nominal is None:
            self._nominal = _geometry(self.plan, self.offset, nominal=True)
        return self._nominal

    def nominal_tube(self) -> int:
        """The nominal tube beside the tube in force (the same index, or the last)."""
        return min(self.tube, self.nominal.sections.normals.shape[0] - 1)

    @property
    def y_set_limits(self) -> tuple[float, float]:
        """``(lo, hi)`` of the position setpoint [m], moved by :attr:`offset`."""
        lo, hi = self.plan.y_set_limits
        return lo + self.offset, hi + self.offset

    @property
    def v_limits(self) -> tuple[float, float]:
        """``(lo, hi)`` of ``v = kp·y_set + kd·yd_set``, moved by ``kp ·`` :attr:`offset`."""
        lo, hi = self.plan.v_limits
        shift = self.plan.kp * self.offset
        return lo + shift, hi + shift

    @property
    def sections(self) -> Sections:
        """H-forms of every cross section."""
        return self.geometry.sections

    @property
    def phi(self) -> np.ndarray:
        """(K + 1, 2, 2) Φ(kΔ)."""
        return self.geometry.phi

    @property
    def gamma(self) -> np.ndarray:
        """(K + 1, 2) γ(kΔ)."""
        return self.geometry.gamma

    @property
    def goals(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """H-form of each tube's goal."""
        return self.geometry.goals

    @property
    def plan_goal(self) -> tuple[np.ndarray, np.ndarray]:
        """H-form of the plan's goal."""
        return self.geometry.plan_goal

    @property
    def steps(self) -> StepRows | None:
        """The per-tick law's rows (stepwise sections only)."""
        return self.geometry.steps

    def steer(
        self,
        x: np.ndarray,
        left: int,
        dt: float,
        config: DispatchConfig,
        solve_times: list[float],
        landing: float | None = None,
    ) -> tuple[float, tuple[float, float]] | None:
        """The per-tick law of stepwise sections: keep the next state in ``S_{left − 1}``.

        The admissible inputs ``{v ∈ V : Φ(Δ) x + γ(Δ) v ∈ S_{left−1}}`` form an interval.
        The paper's constant setpoint when it is in it and keeps the next state at least
        ``config.keep_margin`` inside — solved again (Fig. 9, for the ``left·Δ``
        remaining) when the one held has left the interval, or at every tick with
        ``resolve = "every_tick"`` — so that nominal runs behave as the paper's away from
        the sections' edges; else the input in force if it still keeps that margin; else
        the input whose next state lies deepest in the section.
        When no constant setpoint reaches the goal from here, none is looked for again
        until the target or the tube changes (the caller resets :attr:`v` and :attr:`unreachable`).

        **Towards a chosen landing** (``landing`` = d [m], an activity whose goal a region
        widened): the same law in its *nominal* tubes moved by ``(d, 0)``, with the
        setpoint limits as they are (the stance foot does not move with the landing).
        The law is translation invariant: the next state from ``x`` with input ``v`` is
        in ``S + (d, 0)`` iff the one from ``x − (d, 0)`` with ``v − kp·d`` is in ``S``,
        so it runs on ``x − (d, 0)`` with the input limits moved by ``−kp·d``. The caller
        steers so only when the state is inside those tubes (else in its own).

        Args:
            x: (2,) the state.
            left: ticks to the target, ≥ 1.
            dt: the control period Δ [s].
            config: the dispatcher's options.
            solve_times: where each solve's wall time [s] is appended.
            landing: the landing offset to steer towards in the nominal tubes, or None.

        Returns:
            ``(v, (y_set, yd_set))`` to apply, or None when the input in force stays.
        """
        if landing != self.steered:
            self.steered = landing
            self.v = math.nan  # another frame: the paper's setpoint is solved again
            self.unreachable = False
        geometry, tube, shift, x_in = self._frame(landing, x)
        assert geometry.steps is not None
        step = left - 1
        rows = geometry.steps.at(tube, step, x_in)  # the next section's rows, once this tick
        tol, keep = config.tolerance, config.keep_margin
        lo, hi = self.v_limits
        limits = (lo - shift, hi - shift)
        v = self.v - shift  # inputs below in the frame of x_in (NaN stays NaN)
        admissible = math.isfinite(v) and rows.margin(v) >= -tol
        if (not admissible or config.resolve == "every_tick") and not self.unreachable:
            started = time.perf_counter()
            self.qp_solves += 1
            found = self._paper(geometry, tube, x_in, left, dt, config, limits)
            solve_times.append(time.perf_counter() - started)
            if found is None:
                self.unreachable = True
            else:
                v = found
                self.v = v + shift
                admissible = rows.margin(v) >= -tol
        if not (admissible and (keep <= 0.0 or rows.margin(v) >= keep)):
            # The paper's setpoint is out, or would graze the section: the input in force
            # if it still keeps the margin (no chatter), else the deepest input.
            held = self.v_applied - shift
            if math.isfinite(held) and rows.margin(held) >= max(keep, -tol):
                return None
            v, _ = rows.deepest(limits)
        v += shift
        if v == self.v_applied:
            return None
        a = self.plan
        return v, split_input(v, a.kp, a.kd, self.y_set_limits, a.yd_set_limits)

    def next_margin(self, x: np.ndarray, left: int, v: float) -> float:
        """The next state's margin in ``S_{left − 1}`` under input ``v``, in the tubes it steers in.

        ``Φ(Δ) x + γ(Δ) v`` against the section the per-tick law keeps it in (its own
        tubes, or its nominal ones moved by the landing it steered towards last); −inf
        for an activity without stepwise sections or with no tick left.
        """
        if not self.stepwise or left < 1:
            return -math.inf
        geometry, tube, shift, x_in = self._frame(self.steered, x)
        assert geometry.steps is not None
        return geometry.steps.at(tube, left - 1, x_in).margin(v - shift)

    def _frame(
        self, landing: float | None, x: np.ndarray
    ) -> tuple[_Geometry, int, float, np.ndarray]:
        """The tubes the per-tick law steers in: ``(geometry, tube, kp·d, x − (d, 0))``.

        Its own tubes for ``landing`` None (``d = 0``), else its nominal ones moved by
        ``(d, 0)``, d = ``landing`` [m] (see :meth:`steer`).
        """
        if landing is None:
            return self.geometry, self.tube, 0.0, x
        return (
            self.nominal,
            self.nominal_tube(),
            self.plan.kp * landing,
            x - np.array([landing, 0.0]),
        )

    def paper_setpoint(
        self, tube: int, x: np.ndarray, left: int, dt: float, config: DispatchConfig
    ) -> tuple[float, tuple[float, float]] | None:
        """Return the paper's constant setpoint (Fig. 9) for ``left`` ticks: ``(v, u)``.

        The prediction ``Φ(d) x + γ(d) v`` nearest the tube goal's centre, kept
        ``min(aim_margin, depth / 2)`` inside the goal when it can be, else on it; ``u =
        (y_set, yd_set)``. In closed form (:func:`chekhov_run.core.steering.paper_input`, with
        the activity's Φ, γ and goal H-forms computed once) or, with ``config.solver`` a
        qpsolvers backend, by the QP of :mod:`chekhov_run.core.setpoint`.

        Args:
            tube: the tube in force.
            x: (2,) the state (y, y').
            left: ticks to the target, ``0 ≤ left ≤ K``.
            dt: the control period Δ [s].
            config: the dispatcher's options (``solver``, ``aim_margin``).

        Returns:
            ``(v, (y_set, yd_set))``, or None when no admissible setpoint reaches the goal.

        Raises:
            SolverError: a qpsolvers backend raised or returned a non-finite point.
        """
        plan = self.plan
        if config.solver != CLOSED_FORM:
            from chekhov_run.core.setpoint import aim_setpoint  # qpsolvers only when asked for

            goal = plan.tube_goals[tube]
            if self.offset != 0.0:
                goal = goal + np.array([self.offset, 0.0])
            choice = aim_setpoint(
                plan.kp,
                plan.kd,
                x,
                left * dt,
                goal,
                self.y_set_limits,
                plan.yd_set_limits,
                aim_margin=config.aim_margin,
                solver=config.solver,
            )
            if choice is None:
                return None
            return plan.kp * choice.y_set + plan.kd * choice.yd_set, (
                choice.y_set,
                choice.yd_set,
            )
        v = self._paper(self.geometry, tube, x, left, dt, config, self.v_limits)
        if v is None:
            return None
        return v, split_input(v, plan.kp, plan.kd, self.y_set_limits, plan.yd_set_limits)

    def _paper(
        self,
        g: _Geometry,
        tube: int,
        x: np.ndarray,
        left: int,
        dt: float,
        config: DispatchConfig,
        v_limits: tuple[float, float],
    ) -> float | None:
        """The paper's input ``v`` towards tube ``tube`` of ``g`` (closed form), or None.

        With ``config.solver`` a qpsolvers backend the per-tick law asks
        :meth:`paper_setpoint` (its own tubes) instead.
        """
        if config.solver != CLOSED_FORM and g is self.geometry:
            choice = self.paper_setpoint(tube, x, left, dt, config)
            return None if choice is None else choice[0]
        aim = min(config.aim_margin, 0.5 * max(g.depths[tube], 0.0))
        return paper_input(
            *g.goals[tube],
            g.centres[tube],
            g.phi[left],
            g.gamma[left],
            x,
            v_limits,
            g.middle_input - (self.v_limits[0] - v_limits[0]),
            aims=(aim + GOAL_MARGIN, GOAL_MARGIN) if aim > 0.0 else (GOAL_MARGIN,),
        )

    def plan_goal_margin(self, x: np.ndarray) -> float:
        """Return the margin of ``x`` in the plan's goal region [m] (−inf: degenerate).

        The goal moved by its frame's landing offset and, for an activity whose goal a
        region widened, by the landing chosen in it (:attr:`landing`).
        """
        if self.landing != 0.0:
            x = x - np.array([self.landing, 0.0])
        return margin(*self.plan_goal, x)

    def goal_margin(self, x: np.ndarray) -> float:
        """Return the margin of ``x`` in the goal of the tube in force [m]."""
        return margin(*self.goals[self.tube], x)

    def record(self, dt: float) -> ActivityRecord:
        """Return what happened to the activity so far (times from ticks of ``dt`` [s])."""
        start = self.start_tick * dt if self.start_tick >= 0 else math.nan
        finish = self.finish_tick * dt if self.finish_tick >= 0 else math.nan
        return ActivityRecord(
            name=self.plan.name,
            system=self.plan.system,
            start_time=start,
            finish_time=finish,
            initial_duration=self.initial_steps * dt if self.initial_steps >= 0 else math.nan,
            duration=finish - start,
            tube=self.tube,
            initial_tube=self.initial_tube,
            initial_margin=self.initial_margin,
            retimings=self.retimings,
            qp_solves=self.qp_solves,
            start_state=self.start_state,
            end_state=self.end_state,
            offset=self.offset,
            landing=self.landing,
        )


def _middle_input(plan: ActivityPlan) -> float:
    """``v`` of the setpoint box's middle (fixed setpoints at their value; zero gains 0)."""
    gains = (plan.kp, plan.kd)
    lo = (plan.y_set_limits[0], plan.yd_set_limits[0])
    hi = (plan.y_set_limits[1], plan.yd_set_limits[1])
    return sum(gains[i] * 0.5 * (lo[i] + hi[i]) for i in (0, 1) if gains[i] != 0.0)
