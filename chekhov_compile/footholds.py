"""Foothold regions in the compiler: frames, widened goals, the proof for every landing.

A plan's ``footholds`` list landings that may be anywhere in a region around their
nominal point (``docs/walking.md``, "Foothold regions"). Landing ``j`` is offset by
``δ_j ∈ R_j`` from its nominal point, relative to the landing before it; an activity of
frame ``j`` (``activities[*].foothold``) runs translated by ``Δ_j = δ_1 + … + δ_j``
along its system's axis, exactly (the SISO law is translation invariant), so it is
compiled once in the nominal frame. What changes at compile time are the activities
that end at landing ``j`` without being in its frame (``region_of == j``): the single
support before it (its successor is in frame ``j``) and the swings. Their goal ``G``
becomes ``G ⊕ R_j[axis] = {s + (d, 0) : s ∈ G, d ∈ [lo, hi]}``, whose tube (the *region
tube*) the dispatcher keeps the state in; the tube towards ``G`` itself (the *nominal
tube*) is kept too, to choose the landing with.

Theorem 1 for every landing (:func:`prove`): a state ``s`` in ``G ⊕ R`` has some
``d ∈ R`` with ``s − (d, 0) ∈ G ⊆ S_succ`` (the successor's start section, in its own
frame); the region tube's durations contain the nominal tube's; a swing reaches its
landing moved by every ``d`` (checked at both ends of the region: convexity gives the
rest). Where a check fails the compiler halves that region along that axis, a few
rounds, and says so (:class:`CompiledFoothold.note`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from chekhov_compile.exceptions import PlanError, PlanIssue
from chekhov_compile.flowtubes import polygon
from chekhov_compile.flowtubes.controllability import controllable_durations
from chekhov_compile.flowtubes.tubes import ActivityTubes, Widening
from chekhov_compile.plan import Plan, PlanDocument, region_vertices
from chekhov_compile.temporal import TemporalNetwork

#: How many times a region may be halved before the compile gives up.
MAX_SHRINK_ROUNDS = 4
#: Axis codes of ``activities/axis``.
AXES = {"x": 0, "y": 1}
# Relative tolerance of the containment checks (as the compiler's Theorem 1 uses).
_REL_TOL = 1e-9


@dataclass(frozen=True)
class Frames:
    """What a plan's footholds mean for each activity, by name.

    Attributes:
        axis: 0 (x), 1 (y) or −1 (none), from its system.
        frame: the index of its foothold (its frame), −1 for none (frame 0).
        region_of: ``j`` when its goal is widened by landing ``j``'s region (a swing of
            foothold ``j``, or an activity with an axis whose successor is in frame
            ``j`` and itself is not), else −1.
        swings: the footholds' swing activities.
    """

    axis: dict[str, int]
    frame: dict[str, int]
    region_of: dict[str, int]
    swings: frozenset[str]


def plan_frames(plan: Plan) -> Frames:
    """Return every activity's axis, frame and widening landing (validation made them sound)."""
    index = plan.foothold_index()
    by_name = {a.name: a for a in plan.activities}
    axis = {a.name: AXES.get(plan.systems[a.system].axis or "", -1) for a in plan.activities}
    frame = {a.name: -1 if a.foothold is None else index[a.foothold] for a in plan.activities}
    region_of = dict.fromkeys(frame, -1)
    for j, foothold in enumerate(plan.footholds):
        for name in foothold.swing:
            region_of[name] = j
    for a in plan.activities:
        if a.next is not None and axis[a.name] >= 0:
            ahead = frame[by_name[a.next].name]
            if ahead != frame[a.name]:
                region_of[a.name] = ahead
    swings = frozenset(name for f in plan.footholds for name in f.swing)
    return Frames(axis=axis, frame=frame, region_of=region_of, swings=swings)


def asked_regions(plan: Plan) -> np.ndarray:
    """Return the plan's regions, ``(F, 2, 2)`` [m]: ``[[x_lo, x_hi], [y_lo, y_hi]]``."""
    rows = [[list(f.region.x), list(f.region.y)] for f in plan.footholds]
    return np.array(rows, dtype=np.float64).reshape(len(rows), 2, 2)


def widening(frames: Frames, regions: np.ndarray) -> Widening:
    """Return the goals to widen: each ``region_of`` activity by its landing's offsets."""
    offsets = {
        name: (float(regions[j, frames.axis[name], 0]), float(regions[j, frames.axis[name], 1]))
        for name, j in frames.region_of.items()
        if j >= 0
    }
    return Widening(offsets=offsets, swings=frames.swings)


def check_order(document: PlanDocument, network: TemporalNetwork) -> None:
    """Refuse a plan whose footholds land out of order, or whose frames start before landing.

    Args:
        document: the plan (for the file:line of each problem).
        network: the plan's own temporal network.

    Raises:
        PlanError: an activity of frame ``j`` may start before landing ``j``, or landing
            ``j`` may come before landing ``j − 1``; every problem at its position.
    """
    plan = document.plan
    index = plan.event_index()
    issues: list[PlanIssue] = []

    def issue(loc: tuple[str | int, ...], message: str) -> None:
        path = ".".join(f"[{p}]" if isinstance(p, int) else p for p in loc).replace(".[", "[")
        issues.append(PlanIssue(path, message, *(document.position(loc) or (None, None))))

    for j, foothold in enumerate(plan.footholds[1:], start=1):
        before = plan.footholds[j - 1].landing
        lo, _ = network.window_seconds(index[before], index[foothold.landing])
        if not lo > 0:
            issue(
                ("footholds", j, "landing"),
                f"landing '{foothold.landing}' of {foothold.name} may come {-lo:g} s before "
                f"'{before}', the landing listed before it (footholds are in landing order)",
            )
    landing = {f.name: f.landing for f in plan.footholds}
    for k, activity in enumerate(plan.activities):
        if activity.foothold is None:
            continue
        event = landing[activity.foothold]
        lo, _ = network.window_seconds(index[event], index[activity.start])
        if lo < 0:
            issue(
                ("activities", k, "foothold"),
                f"activity '{activity.name}' is in the frame of {activity.foothold}, but its "
                f"start '{activity.start}' may come {-lo:g} s before that landing "
                f"'{event}'; an activity of a foothold's frame starts at or after its landing",
            )
    if issues:
        raise PlanError(document.source, issues)


@dataclass(frozen=True)
class CompiledFoothold:
    """One foothold as compiled (``footholds/`` in the artifact).

    Attributes:
        name: the foothold's name.
        landing: its landing event.
        region: ``(2, 2)`` [m] ``[[x_lo, x_hi], [y_lo, y_hi]]`` as compiled (after any shrink).
        region_asked: ``(2, 2)`` [m] as the plan asked.
        nominal: ``(2,)`` [m] the nominal landing point (x, y) of the sole centre, the
            centre of its swings' goals along their axes (NaN where no swing has that axis).
        swing: its swing activities.
        note: what was shrunk and why, "" for nothing.
    """

    name: str
    landing: str
    region: np.ndarray
    region_asked: np.ndarray
    nominal: np.ndarray
    swing: tuple[str, ...]
    note: str


def compiled_footholds(
    plan: Plan, frames: Frames, regions: np.ndarray, notes: Sequence[str]
) -> tuple[CompiledFoothold, ...]:
    """Return the footholds with the regions compiled and the notes of their shrinks."""
    asked = asked_regions(plan)
    by_name = {a.name: a for a in plan.activities}
    out = []
    for j, foothold in enumerate(plan.footholds):
        nominal = np.full(2, np.nan)
        for name in foothold.swing:
            axis = frames.axis[name]
            goal = region_vertices(by_name[name].goal)
            nominal[axis] = 0.5 * (float(goal[:, 0].min()) + float(goal[:, 0].max()))
        out.append(
            CompiledFoothold(
                name=foothold.name,
                landing=foothold.landing,
                region=regions[j].copy(),
                region_asked=asked[j].copy(),
                nominal=nominal,
                swing=tuple(foothold.swing),
                note=notes[j],
            )
        )
    return tuple(out)


@dataclass(frozen=True)
class Failure:
    """A check of Theorem 1 for every landing that failed: which region, which axis, why."""

    foothold: int
    axis: int
    reason: str


def _tol(*arrays: np.ndarray) -> float:
    return _REL_TOL * (1.0 + max(float(np.max(np.abs(a))) for a in arrays if a.size))


def prove(results: Sequence[ActivityTubes], frames: Frames, regions: np.ndarray) -> list[Failure]:
    """Check Theorem 1 for every landing in the regions; return what fails (empty: proved).

    For every activity widened by landing ``j``'s region ``[lo, hi]`` on its axis:

    - every region tube's goal is the nominal tube's goal ⊕ ``[lo, hi] × {0}`` (exact,
      to rounding);
    - with a successor (the single support before a landing): every nominal goal lies in
      the successor's start section it serves (``G ⊆ S_succ``, in the successor's frame);
    - from its start region, every duration of its kept window the nominal tubes allow,
      the region tubes allow too (the region tube's durations contain the nominal's);
    - a swing: its landing's nominal point moved by ``lo`` and by ``hi`` lies inside its
      ``y_set`` limits (a stable PD can hold the foot there). Its durations were cut to
      those that reach every landing (:func:`~chekhov_compile.flowtubes.tubes.compile_tubes`).

    Args:
        results: the compiled activities.
        frames: the plan's frames.
        regions: ``(F, 2, 2)`` the regions compiled.
    """
    by_name = {r.name: r for r in results}
    failures: list[Failure] = []
    for r in results:
        j = frames.region_of[r.name]
        if j < 0:
            continue
        axis = frames.axis[r.name]
        offsets = (float(regions[j, axis, 0]), float(regions[j, axis, 1]))
        successor = None if r.activity.next is None else by_name[r.activity.next]
        for reason in _activity_failures(r, offsets, successor, r.name in frames.swings):
            failures.append(Failure(j, axis, f"{r.name}: {reason}"))
    return failures


def _activity_failures(
    r: ActivityTubes,
    offsets: tuple[float, float],
    successor: ActivityTubes | None,
    swing: bool,
) -> list[str]:
    """Return what fails of :func:`prove`'s checks for one widened activity."""
    lo, hi = offsets
    region_tubes, nominal = r.tubes.tubes, r.tubes.nominal
    if nominal is None or len(nominal.tubes) != len(region_tubes):
        return ["no nominal tubes beside the region tubes"]
    reasons: list[str] = []
    for t, (wide, narrow) in enumerate(zip(region_tubes, nominal.tubes, strict=True)):
        if not same_polygon(wide.goal, polygon.sum_with_segment(narrow.goal, lo, hi)):
            reasons.append(f"tube {t}'s goal is not its nominal goal ⊕ [{lo:g}, {hi:g}] m")
            break
    if successor is not None:
        after = successor.tubes.tubes
        outside = [
            t
            for t, narrow in enumerate(nominal.tubes)
            for s, step in narrow.successors
            if not controllable_durations(narrow.goal, after[s].sections, _REL_TOL)[step]
        ]
        if outside:
            reasons.append(
                f"tube {outside[0]}'s goal is not inside {successor.name}'s section it serves"
            )
    if r.init is not None:
        kept = (r.durations >= r.kept[0] - 1e-9) & (r.durations <= r.kept[1] + 1e-9)
        wide_ok = np.zeros(len(r.durations), dtype=bool)
        narrow_ok = np.zeros(len(r.durations), dtype=bool)
        for wide, narrow in zip(region_tubes, nominal.tubes, strict=True):
            wide_ok |= controllable_durations(r.init, wide.sections)
            narrow_ok |= controllable_durations(r.init, narrow.sections)
        missing = kept & narrow_ok & ~wide_ok
        if np.any(missing):
            reasons.append(
                f"the region tube misses {int(missing.sum())} duration(s) the nominal tube "
                f"allows, from {float(r.durations[missing][0]):g} s"
            )
    if swing:
        centre = 0.5 * (float(r.goal[:, 0].min()) + float(r.goal[:, 0].max()))
        y_lo, y_hi = r.y_set_limits
        eps = _tol(np.array([centre, y_lo, y_hi]))
        if centre + lo < y_lo - eps or centre + hi > y_hi + eps:
            reasons.append(
                f"its landings [{centre + lo:g}, {centre + hi:g}] m leave its y_set limits "
                f"[{y_lo:g}, {y_hi:g}] m"
            )
    return reasons


def same_polygon(a: np.ndarray, b: np.ndarray, rel_tol: float = _REL_TOL) -> bool:
    """Whether two convex polygons are the same set, to rounding (each inside the other)."""
    return polygon.inside(a, b, rel_tol) and polygon.inside(b, a, rel_tol)


def shrink(
    regions: np.ndarray, asked: np.ndarray, failures: Sequence[Failure], names: Sequence[str]
) -> tuple[np.ndarray, dict[int, str]]:
    """Halve the regions that failed, towards 0, along the failing axis.

    Returns:
        The new regions and, per foothold shrunk, the note ("foothold_3: region shrunk
        from ±0.05 to ±0.025 m in y: <reason>").
    """
    out = regions.copy()
    notes: dict[int, str] = {}
    reasons: dict[tuple[int, int], str] = {}
    for failure in failures:
        reasons.setdefault((failure.foothold, failure.axis), failure.reason)
    for (j, axis), reason in sorted(reasons.items()):
        out[j, axis] = regions[j, axis] / 2.0
        letter = "xy"[axis]
        notes[j] = (
            f"{names[j]}: region shrunk from {_span(asked[j, axis])} to {_span(out[j, axis])} "
            f"m in {letter}: {reason}"
        )
    return out, notes


def _span(bounds: np.ndarray) -> str:
    lo, hi = float(bounds[0]), float(bounds[1])
    if lo == -hi:
        return f"±{hi:g}"
    return f"[{lo:g}, {hi:g}]"
