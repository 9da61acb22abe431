"""One chain of activities: its fan-out flow tubes and which durations they make controllable.

Works on plain numbers (:class:`ChainActivity`), not on the plan: :func:`chain_tubes`
computes a chain's tubes from its last activity back (each predecessor's goal clipped to
the successor's sections, once per successor duration); :func:`controllable_durations`
is Theorem 1 (a start region inside ``CS(d)``); :func:`controllable_sequences` lists the
combinations of durations a chain can take together from a start region. The plan-wide
loop that feeds these durations back into the temporal network is
:mod:`chekhov_compile.flowtubes.tubes`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from chekhov_compile.exceptions import FanOutError, UncontrollableActivityError
from chekhov_compile.flowtubes import polygon
from chekhov_compile.flowtubes.cross_sections import (
    CrossSections,
    PathConstraints,
    compute_cross_sections,
    path_cross_sections,
)
from chekhov_compile.flowtubes.lp_slicing import lp_cross_sections
from chekhov_compile.flowtubes.stepwise import stepwise_batch, stepwise_cross_sections

__all__ = [
    "MAX_FANOUT_SECTIONS",
    "TUBE_KINDS",
    "ActivityTubeSet",
    "ChainActivity",
    "ChainTubes",
    "DurationWindow",
    "ShiftedTubes",
    "Tube",
    "activity_sections",
    "activity_sections_many",
    "chain_tubes",
    "check_controllable",
    "controllable_durations",
    "controllable_sequences",
    "tube_shape",
    "duration_window",
    "uncontrollable_message",
]

#: Most cross sections (summed over every tube of a chain) the fan-out may compute: about
#: 2e6 x (6 vertices x 2 + 8 H-rows x 3) doubles ~ 0.6 GB in memory and ~20 s of numpy.
MAX_FANOUT_SECTIONS = 2_000_000

#: Kinds of cross sections: ``"stepwise"``, the viable sections under a setpoint re-chosen
#: every control period (:mod:`.stepwise`), or ``"constant"``, the paper's sections under
#: one constant setpoint.
TUBE_KINDS = ("stepwise", "constant")

# Relative tolerance (times 1 + the largest coordinate) of the containment test: a start
# region that is exactly a cross section, up to rounding, counts as inside it.
_REL_TOL = 1e-9


def controllable_durations(
    init_vertices: npt.ArrayLike, sections: CrossSections, tol: float = _REL_TOL
) -> np.ndarray:
    """Return which remaining durations are controllable from a start region (Theorem 1).

    A convex start region ``r`` can finish in the goal after ``d`` iff ``r`` is a subset of
    ``CS(d)``, iff every vertex of ``r`` satisfies ``CS(d)``'s H-form (both convex).

    Args:
        init_vertices: the start region's vertices (or a single state), shape ``(k, 2)``.
        sections: the tube's cross sections.
        tol: relative tolerance, times ``1 + max |coordinate|``, on the edge distances.

    Returns:
        Boolean mask over ``sections.durations``, shape ``(n,)``.
    """
    r = np.atleast_2d(np.asarray(init_vertices, dtype=float))  # (k, 2)
    eps = tol * (1.0 + float(np.max(np.abs(r))))
    slack = np.einsum("nrj,kj->nrk", sections.normals, r) - sections.h[..., None]  # (n, r, k)
    return np.all(slack <= eps, axis=(1, 2))


class DurationWindow(NamedTuple):
    """The controllable durations of an activity as a window, with its gaps.

    Attributes:
        first: shortest controllable duration [s], None if there is none.
        last: longest controllable duration [s], None if there is none.
        contiguous: whether every grid duration between ``first`` and ``last`` is
            controllable.
        gaps: maximal runs of uncontrollable grid durations inside the window, each as
            ``(lo, hi)`` [s] of the first and last missing duration.
    """

    first: float | None
    last: float | None
    contiguous: bool
    gaps: tuple[tuple[float, float], ...]


def duration_window(durations: npt.ArrayLike, mask: npt.ArrayLike) -> DurationWindow:
    """Return the window spanned by the controllable durations and the gaps inside it.

    Args:
        durations: grid of durations [s], increasing, shape ``(n,)``.
        mask: which are controllable, shape ``(n,)``.

    Returns:
        The window; ``first = last = None`` and ``contiguous = False`` when none is.
    """
    d = np.asarray(durations, dtype=float).ravel()
    ok = np.asarray(mask, dtype=bool).ravel()
    if len(d) != len(ok):
        raise ValueError(f"{len(d)} durations but a mask of {len(ok)}")
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return DurationWindow(None, None, False, ())
    lo, hi = int(idx[0]), int(idx[-1])
    inner = ~ok[lo : hi + 1]
    gaps: list[tuple[float, float]] = []
    if np.any(inner):
        # Run boundaries of the missing durations: +1 where a run starts, -1 after it ends.
        edges = np.diff(np.concatenate([[0], inner.astype(np.int8), [0]]))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
        gaps = [(float(d[lo + a]), float(d[lo + b])) for a, b in zip(starts, ends, strict=True)]
    return DurationWindow(float(d[lo]), float(d[hi]), not gaps, tuple(gaps))


def _seconds(x: float) -> str:
    """Return ``x`` rounded to 6 significant digits, written as a float (``3.0``, ``1.03``)."""
    return repr(float(f"{x:.6g}"))


def _interval(lo: float, hi: float) -> str:
    return f"[{_seconds(lo)}, {_seconds(hi)}] s"


def uncontrollable_message(
    activity: str, requested: tuple[float, float], window: DurationWindow, horizon: float
) -> str:
    """Return the one-line explanation that no requested duration is controllable.

    Example: ``activity shift_back: no duration in [0.3, 0.5] s reaches the goal from its
    init region; the dynamics allow [1.03, 3] s``.

    Args:
        activity: the activity's name.
        requested: the duration window the plan allows ``(lo, hi)`` [s].
        window: the controllable window over the whole computed horizon.
        horizon: the longest duration examined [s].

    Returns:
        The message.
    """
    head = (
        f"activity {activity}: no duration in {_interval(*requested)} reaches the goal "
        "from its init region; "
    )
    if window.first is None or window.last is None:
        return head + f"the dynamics allow no duration up to {_seconds(horizon)} s"
    text = head + f"the dynamics allow {_interval(window.first, window.last)}"
    if window.gaps:
        text += " except " + ", ".join(_interval(a, b) for a, b in window.gaps)
    return text


def check_controllable(
    activity: str,
    init_vertices: npt.ArrayLike,
    sections: CrossSections,
    requested: tuple[float, float],
) -> tuple[np.ndarray, DurationWindow]:
    """Return the controllable durations inside the requested window, or raise.

    ``sections`` should reach beyond the requested window (up to a horizon), so that the
    error can say which durations the dynamics do allow.

    Args:
        activity: the activity's name (for the message).
        init_vertices: the start region's vertices, shape ``(k, 2)``.
        sections: cross sections over a grid of durations.
        requested: the plan's duration window ``(lo, hi)`` [s].

    Returns:
        ``(mask, window)``: the mask over ``sections.durations`` restricted to the requested
        window, and that window of controllable durations (with gaps, if any).

    Raises:
        UncontrollableActivityError: if no duration of the requested window is controllable.
    """
    d = sections.durations
    full = controllable_durations(init_vertices, sections)
    # Half a grid step of slack: the window's bounds are on the grid up to rounding.
    step = float(np.min(np.diff(d))) if len(d) > 1 else 0.0
    inside = (d >= requested[0] - 0.5 * step) & (d <= requested[1] + 0.5 * step)
    mask = full & inside
    if not np.any(mask):
        window = duration_window(d, full)
        allowed = (
            None if window.first is None or window.last is None else (window.first, window.last)
        )
        horizon = float(d[-1]) if len(d) else 0.0
        raise UncontrollableActivityError(
            uncontrollable_message(activity, requested, window, horizon),
            activity=activity,
            requested=(float(requested[0]), float(requested[1])),
            allowed=allowed,
        )
    return mask, duration_window(d, mask)


@dataclass(frozen=True, eq=False)
class ChainActivity:
    """One activity of a chain on one SISO system, as plain numbers.

    Attributes:
        name: the activity's name (for messages).
        goal: its goal polygon, convex, CCW, shape ``(m, 2)`` [m, m/s].
        kp: position gain [1/s^2].
        kd: velocity gain [1/s].
        v_limits: ``(v_lo, v_hi)`` of ``v = kp y_set + kd yd_set`` [m/s^2].
        durations: remaining durations of its sections ``0, Delta, ...`` [s], ``(n,)``.
        admissible: which of ``durations`` may be its total duration (its window from the
            temporal network), shape ``(n,)``.
        explicit_goal: the goal was given by the plan as a sufficient region: the
            predecessor's goal is not intersected with this activity's sections (that ends
            the fan-out); this activity's goal must instead lie inside a section of its
            successor (Theorem 1).
        y_set_limits: ``(lo, hi)`` of ``y_set`` [m]; needed with ``path`` only.
        yd_set_limits: ``(lo, hi)`` of ``yd_set`` [m/s]; needed with ``path`` only.
        path: path constraints held at every control step, or None; then the sections
            come from ``path_cross_sections`` and ``durations`` must be ``k Delta``,
            ``k = 0..K``.
        control_period: ``Delta`` [s]; needed with ``path`` or stepwise sections.
        method: ``"exact"`` (the default: exact polygons) or ``"lp"``, the paper's LP
            slicing (an inner approximation of constant sections; a baseline to compare
            against). Activities with path constraints always use their exact projection.
        lp_slices: number of y0 slices of the LP method.
        kind: ``"constant"`` (the default here: the paper's sections, which need no
            control period) or ``"stepwise"`` (the viable sections ``S_k``; the compiler's
            default, see :data:`TUBE_KINDS`).
        widen: ``(lo, hi)`` [m]: every tube goal (the goal, or its fan-out clips) is
            widened to ``G ⊕ {(d, 0) : lo ≤ d ≤ hi}`` (a foothold region: the successor
            runs translated by the landing), and the tubes towards ``G`` itself are kept
            as :attr:`ChainTubes.nominal`; None (the default): no widening.
        every_landing: with ``widen``, a swing: the durations it may take are only those
            from which the nominal goal moved by every ``d`` of ``widen`` is reachable
            (checked at ``lo`` and ``hi``: the reachable (start, goal) pairs of a linear
            system under convex input limits form a convex set, so both ends give every
            ``d`` between them). Default False.
    """

    name: str
    goal: np.ndarray
    kp: float
    kd: float
    v_limits: tuple[float, float]
    durations: np.ndarray
    admissible: np.ndarray
    explicit_goal: bool = False
    y_set_limits: tuple[float, float] | None = None
    yd_set_limits: tuple[float, float] | None = None
    path: PathConstraints | None = None
    control_period: float | None = None
    method: str = "exact"
    lp_slices: int = 8
    kind: str = "constant"
    widen: tuple[float, float] | None = None
    every_landing: bool = False


def _grid_steps(act: ChainActivity, has_path: bool) -> tuple[float, int]:
    """Return ``(Delta, K)`` of an activity whose durations must be ``0, Delta, ..., K Delta``."""
    needs = "path constraints" if has_path else "stepwise sections"
    if act.control_period is None or (
        has_path and (act.y_set_limits is None or act.yd_set_limits is None)
    ):
        raise ValueError(
            f"activity {act.name}: path constraints need y_set_limits, yd_set_limits and "
            "control_period"
            if has_path
            else f"activity {act.name}: stepwise sections need control_period"
        )
    d = np.asarray(act.durations, dtype=float)
    dt = float(act.control_period)
    n_steps = len(d) - 1
    if not np.allclose(d, np.arange(n_steps + 1) * dt, rtol=0.0, atol=1e-9):
        raise ValueError(
            f"activity {act.name}: with {needs} the durations must be 0, "
            f"{dt:g}, ..., {n_steps * dt:g} s"
        )
    return dt, n_steps


def activity_sections(act: ChainActivity, goal: npt.ArrayLike) -> CrossSections:
    """Return the cross sections of ``act`` into ``goal`` over ``act.durations``.

    By ``act.kind``: ``"constant"`` gives the paper's sections, exact
    (``compute_cross_sections``) or by LP slicing without path constraints, and
    ``path_cross_sections`` with them; ``"stepwise"`` gives the viable sections
    (``stepwise_cross_sections``, path constraints eliminated at every step). Path
    constraints and stepwise sections need the grid ``k Delta``, ``k = 0..K``.

    Args:
        act: the activity.
        goal: the goal polygon, convex, CCW, shape ``(m, 2)``.

    Returns:
        The sections.

    Raises:
        ValueError: an unknown kind, stepwise sections asked of the LP method, path
            constraints without setpoint limits, a missing control period, or durations
            that are not the grid ``0, Delta, ..., K Delta``.
    """
    if act.kind not in TUBE_KINDS:
        raise ValueError(
            f"activity {act.name}: unknown tube kind {act.kind!r}, not in {TUBE_KINDS}"
        )
    has_path = act.path is not None and len(act.path.rows) > 0
    if act.kind == "constant" and not has_path:
        if act.method == "lp":
            return lp_cross_sections(
                act.kp, act.kd, goal, act.v_limits, act.durations, n_slices=act.lp_slices
            )
        return compute_cross_sections(act.kp, act.kd, goal, act.v_limits, act.durations)
    if act.kind == "stepwise" and act.method != "exact":
        raise ValueError(
            f"activity {act.name}: stepwise sections are exact polygons; the LP method "
            "computes constant sections only"
        )
    dt, n_steps = _grid_steps(act, has_path)
    if act.kind == "stepwise":
        return stepwise_cross_sections(
            act.kp,
            act.kd,
            goal,
            act.v_limits,
            dt,
            n_steps,
            path=act.path if has_path else None,
            y_set_limits=act.y_set_limits,
            yd_set_limits=act.yd_set_limits,
        )
    assert act.path is not None and act.y_set_limits is not None  # checked above
    assert act.yd_set_limits is not None
    return path_cross_sections(
        act.kp, act.kd, goal, act.y_set_limits, act.yd_set_limits, act.path, dt, n_steps
    )


def activity_sections_many(act: ChainActivity, goals: Sequence[np.ndarray]) -> list[CrossSections]:
    """Return :func:`activity_sections` for several goals, stepwise ones computed together.

    Stepwise sections without path constraints share every step's operations over the
    goals (:func:`chekhov_compile.flowtubes.stepwise.stepwise_batch`); anything else is
    computed goal by goal.
    """
    has_path = act.path is not None and len(act.path.rows) > 0
    if act.kind != "stepwise" or has_path or act.method != "exact" or len(goals) < 2:
        return [activity_sections(act, g) for g in goals]
    dt, n_steps = _grid_steps(act, has_path)
    return stepwise_batch(act.kp, act.kd, goals, act.v_limits, dt, n_steps)


@dataclass(frozen=True, eq=False)
class Tube:
    """One flow tube of an activity, for one goal.

    Attributes:
        goal: the goal it was computed for, shape ``(m, 2)``: the activity's own goal, or
            that goal clipped to a cross section of the successor.
        sections: its cross sections over the activity's ``durations``.
        successors: the ``(successor tube index, successor duration index)`` pairs this
            goal serves: ending in ``goal`` at that moment lets the successor finish in its
            own tube after that duration. Empty for the chain's last activity.
    """

    goal: np.ndarray
    sections: CrossSections
    successors: tuple[tuple[int, int], ...] = field(default=())


@dataclass(frozen=True, eq=False)
class ChainTubes:
    """Every tube of one activity of a chain (the fan-out index is in ``Tube.successors``).

    Attributes:
        activity: the activity's name.
        tubes: its tubes.
        nominal: for an activity whose goals were widened by a foothold region
            (``ChainActivity.widen``), the tubes towards the un-widened goals, one per
            tube in the same order with the same successors; None otherwise.
    """

    activity: str
    tubes: tuple[Tube, ...]
    nominal: ChainTubes | None = None

    @property
    def n_sections(self) -> int:
        """Total number of cross sections over the tubes."""
        return sum(len(t.sections) for t in self.tubes)


@dataclass(frozen=True, eq=False)
class ShiftedTubes:
    """An activity's tubes that are another activity's moved by ``(shift, 0)``: held once.

    A walk repeats one step's activities translated forward; their tubes are the first
    step's, translated exactly (:mod:`.section_cache`). The compiler keeps the one
    :class:`ChainTubes` and a shift per activity, and the artifact stores it so
    (``shapes/``), which keeps a long plan's memory and file to the size of its distinct
    steps.

    Attributes:
        activity: the activity's name.
        base: the tubes it is a translate of.
        shift: ``δ`` [m]: goal, sections and setpoint limits are the base's plus ``(δ, 0)``.
    """

    activity: str
    base: ChainTubes
    shift: float

    @property
    def tubes(self) -> tuple[Tube, ...]:
        """The tubes, translated (made on every call: not held)."""
        move = np.array([self.shift, 0.0])
        return tuple(
            Tube(
                goal=t.goal + move,
                sections=t.sections.translated(self.shift),
                successors=t.successors,
            )
            for t in self.base.tubes
        )

    @property
    def n_sections(self) -> int:
        """Total number of cross sections over the tubes."""
        return self.base.n_sections

    @property
    def nominal(self) -> ShiftedTubes | None:
        """The base's nominal tubes (a widened goal's), moved by the same shift; or None."""
        if self.base.nominal is None:
            return None
        return ShiftedTubes(self.activity, self.base.nominal, self.shift)


#: An activity's tubes as the compiler holds them: its own, or another's translated.
ActivityTubeSet = ChainTubes | ShiftedTubes


def tube_shape(tubes: ActivityTubeSet) -> ChainTubes:
    """Return the tubes held in memory (and stored once in the artifact) behind ``tubes``."""
    return tubes.base if isinstance(tubes, ShiftedTubes) else tubes


def chain_tubes(
    activities: Sequence[ChainActivity],
    budget: int = MAX_FANOUT_SECTIONS,
    sections: Callable[[ChainActivity, list[np.ndarray]], list[CrossSections]] | None = None,
) -> list[ChainTubes]:
    """Return the flow tubes of a chain of activities, last to first (fan-out).

    The last activity has one tube, into its goal. Going backwards, for each tube ``T`` of
    the successor ``S`` and each admissible duration ``d2`` of ``S``, the predecessor's
    goal is ``G_P`` clipped to ``CS_{S,T}(d2)`` (empty intersections drop that ``d2``);
    the predecessor's tube is computed once per distinct goal. An ``explicit_goal`` keeps
    ``G_P`` whole: its single tube serves the ``(T, d2)`` whose section contains ``G_P``.
    Activities with path constraints get exact path-constrained sections (slower: one
    vertex enumeration per section, ``O(r K^2)`` per tube).

    Args:
        activities: the chain in execution order (each is the predecessor of the next).
        budget: most cross sections to compute over all tubes.
        sections: computes the sections of an activity's tubes, one per goal,
            ``activity_sections_many`` by default (the compiler passes a cache that reuses
            translated tubes).

    Returns:
        One ``ChainTubes`` per activity, in execution order.

    Raises:
        FanOutError: if the chain needs more than ``budget`` cross sections.
        UncontrollableActivityError: if some activity's goal meets no admissible section of
            its successor.
    """
    if not activities:
        return []
    used = 0
    result: list[ChainTubes] = []
    succ: ChainActivity | None = None
    succ_tubes: ChainTubes | None = None
    for act in reversed(activities):
        goals: list[np.ndarray] = []
        serves: list[list[tuple[int, int]]] = []
        if succ is None or succ_tubes is None:
            goals, serves = [polygon.canonical_order(act.goal)], [[]]
        elif act.explicit_goal:
            pairs = [
                (t, int(j))
                for t, tube in enumerate(succ_tubes.tubes)
                for j in np.flatnonzero(
                    controllable_durations(act.goal, tube.sections) & succ.admissible
                )
            ]
            if not pairs:
                raise UncontrollableActivityError(
                    f"activity {succ.name}: no admissible duration reaches its goal from the "
                    f"explicit goal region of {act.name}; enlarge the durations of "
                    f"{succ.name} or shrink that goal region",
                    activity=succ.name,
                    requested=_admissible_range(succ),
                    allowed=None,
                )
            goals, serves = [polygon.canonical_order(act.goal)], [pairs]
        else:
            index: dict[bytes, int] = {}
            whole = polygon.simplify(act.goal)  # what clip_convex returns for a goal inside
            for t, tube in enumerate(succ_tubes.tubes):
                inside = _clearly_inside(act.goal, tube.sections)
                for j in np.flatnonzero(succ.admissible):
                    section = tube.sections.polygon(int(j))
                    if inside[j]:
                        clipped = whole
                    elif act.kind == "stepwise":
                        # Many-vertex sections: clipping them by the goal's few edges is
                        # cheaper than the other way round (the same set).
                        clipped = polygon.clip_convex(section, act.goal)
                    else:
                        clipped = polygon.clip_convex(act.goal, section)
                    if len(clipped) < 3:
                        continue
                    key = clipped.tobytes()
                    if key not in index:
                        index[key] = len(goals)
                        goals.append(clipped)
                        serves.append([])
                    serves[index[key]].append((t, int(j)))
            if not goals:
                raise UncontrollableActivityError(
                    f"activity {act.name}: its goal region meets no cross section of "
                    f"{succ.name} for any admissible duration in "
                    f"{_interval(*_admissible_range(succ))}; widen the goal region of "
                    f"{act.name} or the durations of {succ.name}",
                    activity=act.name,
                    requested=_admissible_range(succ),
                    allowed=None,
                )
        needed = used + len(goals) * len(act.durations)
        if needed > budget:
            raise FanOutError(
                f"activity {act.name}: the fan-out needs {needed} cross sections "
                f"({len(goals)} goals x {len(act.durations)} durations here), over the "
                f"budget of {budget}; give {act.name} an explicit goal region (it ends the "
                f"fan-out), or tighten the duration bounds of "
                f"{succ.name if succ is not None else act.name} or of {act.name}",
                activity=act.name,
                needed=needed,
                budget=budget,
            )
        compute = activity_sections_many if sections is None else sections
        nominal = None
        if act.widen is not None:
            lo, hi = act.widen
            needed += len(goals) * len(act.durations)
            nominal_computed = compute(act, goals)
            nominal = ChainTubes(
                activity=act.name,
                tubes=tuple(
                    Tube(goal=goal, sections=sec, successors=tuple(pairs))
                    for goal, sec, pairs in zip(goals, nominal_computed, serves, strict=True)
                ),
            )
            goals = [polygon.sum_with_segment(goal, lo, hi) for goal in goals]
        used = needed
        computed = compute(act, goals)
        tubes = tuple(
            Tube(goal=goal, sections=sec, successors=tuple(pairs))
            for goal, sec, pairs in zip(goals, computed, serves, strict=True)
        )
        succ_tubes = ChainTubes(activity=act.name, tubes=tubes, nominal=nominal)
        succ = act
        result.append(succ_tubes)
    return result[::-1]


def _clearly_inside(vertices: np.ndarray, sections: CrossSections) -> np.ndarray:
    """Return which sections hold ``vertices`` with room to spare, shape ``(n,)``.

    The margin asked for (``1e-10`` relative) is far above the ``1e-12`` under which
    :func:`polygon.clip_convex` counts a point as on an edge, so there the clip would
    return the polygon unchanged: the test only saves the clip's work.
    """
    eps = 1e-10 * (1.0 + float(np.max(np.abs(vertices))))
    slack = np.einsum("nrj,kj->nrk", sections.normals, vertices) - sections.h[..., None]
    return np.all(slack <= -eps, axis=(1, 2)) & (sections.counts >= 3)


def _admissible_range(act: ChainActivity) -> tuple[float, float]:
    d = np.asarray(act.durations)[np.asarray(act.admissible, dtype=bool)]
    return (float(d[0]), float(d[-1])) if len(d) else (float("nan"), float("nan"))


def controllable_sequences(
    init_vertices: npt.ArrayLike,
    activities: Sequence[ChainActivity],
    chain: Sequence[ChainTubes],
) -> np.ndarray:
    """Return every controllable combination of durations of a chain from a start region.

    Theorem 1 on the first activity's tubes (admissible durations only), then the fan-out
    index back to the last activity: row ``(i_1, ..., i_L)`` means that starting anywhere
    in the region, activity ``l`` can take ``durations[i_l]`` for every ``l``.

    Args:
        init_vertices: the first activity's start region, shape ``(k, 2)``.
        activities: the chain, as given to ``chain_tubes``.
        chain: the result of ``chain_tubes``.

    Returns:
        Duration indices, shape ``(c, L)``, sorted lexicographically.
    """
    n_act = len(chain)
    rows: list[tuple[int, ...]] = []

    def paths(level: int, tube: int) -> list[tuple[int, ...]]:
        # Successor duration choices reachable from a tube of activity ``level``.
        t = chain[level].tubes[tube]
        if level == n_act - 1:
            return [()]
        out: list[tuple[int, ...]] = []
        for succ_tube, j in t.successors:
            out.extend((j, *rest) for rest in paths(level + 1, succ_tube))
        return out

    first = activities[0]
    for i, tube in enumerate(chain[0].tubes):
        mask = controllable_durations(init_vertices, tube.sections) & first.admissible
        if not np.any(mask):
            continue
        tails = paths(0, i)
        rows.extend((int(j), *tail) for j in np.flatnonzero(mask) for tail in tails)
    if not rows:
        return np.zeros((0, n_act), dtype=np.int64)
    return np.unique(np.array(rows, dtype=np.int64), axis=0)
