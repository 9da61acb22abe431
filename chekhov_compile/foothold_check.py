"""``qsp-compile check`` of foothold regions: frames, Minkowski goals, Theorem 1 per landing.

Format 6 artifacts carry, per activity, its axis, its frame and the landing whose region
widened its goal, with the nominal tubes beside the region tubes, and a ``footholds/``
table (``chekhov_run/io/layout.py``). The checks here (:func:`check_footholds`) rebuild
what they must be from the plan source the artifact holds and verify, for every activity
whose goal a region ``[lo, hi]`` widened:

- each region tube's goal is its nominal tube's goal ⊕ ``[lo, hi] × {0}`` (the exact
  Minkowski sum), with the same successors;
- Theorem 1 in the successor's frame: each nominal goal lies inside the successor's
  section it serves, so a state of the region goal, moved back by the landing, is in the
  successor's start section;
- from its start region, the region tubes allow every duration of its allowed ones the
  nominal tubes allow (the region tube's durations contain the nominal's);
- a swing: its nominal landing moved by ``lo`` and by ``hi`` lies inside its ``y_set``
  limits, and from its whole start region both are reachable at every duration the
  dynamics are said to allow (sections recomputed here; convexity gives every landing
  between).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from chekhov_compile.exceptions import PlanError
from chekhov_compile.flowtubes import polygon
from chekhov_compile.flowtubes.controllability import (
    ChainActivity,
    activity_sections,
    controllable_durations,
)
from chekhov_compile.footholds import Frames, asked_regions, plan_frames, same_polygon
from chekhov_compile.plan import Plan, parse_plan
from chekhov_run.io import layout
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan

CONTAINMENT_TOL = 1e-7  # relative slack on containment (as the other checks)


@dataclass
class FootholdReport:
    """What :func:`check_footholds` verified.

    Attributes:
        footholds: foothold rows checked against the plan.
        minkowski: region tube goals checked to be their nominal goal ⊕ the region.
        landings: (nominal goal, successor section) and (start region, section)
            containments of Theorem 1 for every landing.
        failures: one line per failed check.
    """

    footholds: int = 0
    minkowski: int = 0
    landings: int = 0
    failures: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class _Columns:
    axis: np.ndarray
    frame: np.ndarray
    region_of: np.ndarray
    nominal_shape: np.ndarray
    names: list[str]
    landings: list[str]
    region: np.ndarray
    region_asked: np.ndarray
    swing: list[str]


def _read(path: Path) -> _Columns:
    with h5py.File(path, "r") as f:

        def text(name: str) -> list[str]:
            return [str(v) for v in f[name].asstr()[()]]

        return _Columns(
            axis=np.asarray(f[layout.ACT_AXIS][()], dtype=np.int64),
            frame=np.asarray(f[layout.ACT_FOOTHOLD][()], dtype=np.int64),
            region_of=np.asarray(f[layout.ACT_REGION_OF][()], dtype=np.int64),
            nominal_shape=np.asarray(f[layout.ACT_NOMINAL_SHAPE][()], dtype=np.int64),
            names=text(layout.FOOTHOLD_NAME),
            landings=text(layout.FOOTHOLD_LANDING),
            region=np.asarray(f[layout.FOOTHOLD_REGION][()], dtype=np.float64),
            region_asked=np.asarray(f[layout.FOOTHOLD_REGION_ASKED][()], dtype=np.float64),
            swing=text(layout.FOOTHOLD_SWING),
        )


def _inside(vertices: np.ndarray, region: np.ndarray) -> bool:
    return polygon.inside(vertices, region, CONTAINMENT_TOL)


def widened(qcp: QualitativeControlPlan) -> frozenset[str]:
    """Return the activities whose goals a foothold region widened (``region_of`` ≥ 0).

    Their region tubes' goals are checked against the translates of the successor's
    sections here, not against the sections themselves. Read from the loaded artifact
    (its loader checked the columns' shapes and ranges).
    """
    return frozenset(name for name, a in qcp.activities.items() if a.region_of >= 0)


def check_footholds(qcp: QualitativeControlPlan) -> FootholdReport:
    """Run the foothold checks on a loaded artifact (see the module).

    Args:
        qcp: the loaded artifact (its path is read again for the format-6 columns).

    Returns:
        The report; its ``failures`` are empty when every check passed.
    """
    report = FootholdReport()
    try:
        columns = _read(qcp.path)
    except (KeyError, OSError, ValueError, TypeError) as exc:
        report.failures.append(f"foothold columns unreadable: {' '.join(str(exc).split())}")
        return report
    try:
        plan = parse_plan(qcp.plan_text, str(qcp.path)).plan
    except PlanError as exc:
        report.failures.append(f"the plan source does not load: {str(exc).splitlines()[0]}")
        return report
    frames = plan_frames(plan)
    activities = list(qcp.activities.values())
    if not _frames_match(columns, frames, activities, report):
        return report
    _check_table(plan, columns, report)
    if report.failures:
        return report
    done: set[tuple[object, ...]] = set()
    for row, a in enumerate(activities):
        j = int(columns.region_of[row])
        nominal = int(columns.nominal_shape[row])
        if j < 0:
            if nominal != -1:
                report.failures.append(
                    f"activity {a.name}: has a nominal tube shape {nominal} but no region"
                )
            continue
        if nominal < 0:
            report.failures.append(
                f"activity {a.name}: widened by {columns.names[j]} but has no nominal tube"
            )
            continue
        axis = int(columns.axis[row])
        offsets = (float(columns.region[j, axis, 0]), float(columns.region[j, axis, 1]))
        view = dataclasses.replace(a, shape=nominal)
        key = (a.shape, nominal, offsets, a.name in frames.swings, _relative(a))
        if key in done and a.successor is None:
            continue
        done.add(key)
        _check_widened(qcp, a, view, offsets, a.name in frames.swings, report)
    return report


def _relative(a: ActivityPlan) -> bytes | None:
    if a.init is None:
        return None
    return np.round(a.init - np.array([a.shift, 0.0]), 12).tobytes()


def _frames_match(
    columns: _Columns, frames: Frames, activities: list[ActivityPlan], report: FootholdReport
) -> bool:
    """Whether the axis, frame and region columns are what the plan says (one row each)."""
    n = len(activities)
    for label, values in (
        ("activities/axis", columns.axis),
        ("activities/foothold", columns.frame),
        ("activities/region_of", columns.region_of),
        ("activities/nominal_shape", columns.nominal_shape),
    ):
        if values.shape != (n,):
            report.failures.append(f"{label} has shape {values.shape}, expected ({n},)")
    if report.failures:
        return False
    for row, a in enumerate(activities):
        for label, values, expected in (
            ("axis", columns.axis, frames.axis[a.name]),
            ("foothold", columns.frame, frames.frame[a.name]),
            ("region_of", columns.region_of, frames.region_of[a.name]),
        ):
            if int(values[row]) != expected:
                report.failures.append(
                    f"activity {a.name}: activities/{label} is {int(values[row])}, the plan "
                    f"says {expected}"
                )
    return not report.failures


def _check_table(plan: Plan, columns: _Columns, report: FootholdReport) -> None:
    """The ``footholds/`` rows: the plan's names, landings, swings and regions."""
    count = len(plan.footholds)
    if len(columns.names) != count or columns.region.shape != (count, 2, 2):
        report.failures.append(
            f"footholds/ has {len(columns.names)} rows (region {columns.region.shape}), the "
            f"plan has {count} footholds"
        )
        return
    asked = asked_regions(plan)
    for j, foothold in enumerate(plan.footholds):
        report.footholds += 1
        got = (columns.names[j], columns.landings[j], columns.swing[j])
        expected = (foothold.name, foothold.landing, ",".join(foothold.swing))
        if got != expected:
            report.failures.append(f"footholds row {j}: {got} is not the plan's {expected}")
        if not np.array_equal(columns.region_asked[j], asked[j]):
            report.failures.append(
                f"{foothold.name}: footholds/region_asked {columns.region_asked[j].tolist()} is "
                f"not the plan's {asked[j].tolist()}"
            )
        region = columns.region[j]
        inside = (
            np.all(region[:, 0] <= 0.0)
            and np.all(region[:, 1] >= 0.0)
            and np.all(region[:, 0] >= asked[j][:, 0])
            and np.all(region[:, 1] <= asked[j][:, 1])
        )
        if not inside:
            report.failures.append(
                f"{foothold.name}: footholds/region {region.tolist()} does not hold 0 or is "
                f"not inside the region asked {asked[j].tolist()}"
            )


def _check_widened(
    qcp: QualitativeControlPlan,
    a: ActivityPlan,
    nominal: ActivityPlan,
    offsets: tuple[float, float],
    swing: bool,
    report: FootholdReport,
) -> None:
    """The checks of one widened activity (``nominal``: the same activity, nominal tubes)."""
    lo, hi = offsets
    region_goals, nominal_goals = a.tube_goals, nominal.tube_goals
    if len(region_goals) != len(nominal_goals) or not np.array_equal(a.serves, nominal.serves):
        report.failures.append(
            f"activity {a.name}: its nominal tubes are not one per region tube with the same "
            "successors"
        )
        return
    for t, (wide, narrow) in enumerate(zip(region_goals, nominal_goals, strict=True)):
        report.minkowski += 1
        if not _inside(narrow, a.goal):
            report.failures.append(
                f"activity {a.name}: nominal tube {t}'s goal is not inside its goal"
            )
        if not same_polygon(wide, polygon.sum_with_segment(narrow, lo, hi), CONTAINMENT_TOL):
            report.failures.append(
                f"activity {a.name}: tube {t}'s goal is not its nominal goal ⊕ "
                f"[{lo:g}, {hi:g}] m (the foothold region)"
            )
    if a.successor is not None and len(a.serves):
        successor = qcp.activities[a.successor]
        for t, s, k in a.serves.tolist():
            report.landings += 1
            if not _inside(nominal_goals[t], successor.section(s, k)):
                report.failures.append(
                    f"activity {a.name}: nominal tube {t}'s goal is not inside "
                    f"{successor.name}'s section at {successor.durations[k]:g} s: a landing "
                    "may leave the successor outside its start section"
                )
    if a.init is None:
        return
    for k in np.flatnonzero(a.allowed):
        report.landings += 1
        narrow_ok = any(_inside(a.init, nominal.section(t, int(k))) for t in range(a.n_tubes))
        wide_ok = any(_inside(a.init, a.section(t, int(k))) for t in range(a.n_tubes))
        if narrow_ok and not wide_ok:
            report.failures.append(
                f"activity {a.name}: at {a.durations[k]:g} s the nominal tube holds its "
                "start region and the region tube does not"
            )
    if swing:
        _check_every_landing(qcp, a, nominal_goals, offsets, report)


def _check_every_landing(
    qcp: QualitativeControlPlan,
    a: ActivityPlan,
    nominal_goals: list[np.ndarray],
    offsets: tuple[float, float],
    report: FootholdReport,
) -> None:
    """A swing reaches its landing moved by both ends of the region, at every allowed duration."""
    assert a.init is not None
    goal = nominal_goals[0]
    centre = 0.5 * (float(goal[:, 0].min()) + float(goal[:, 0].max()))
    y_lo, y_hi = a.y_set_limits
    eps = CONTAINMENT_TOL * (1.0 + max(abs(centre), abs(y_lo), abs(y_hi)))
    if centre + offsets[0] < y_lo - eps or centre + offsets[1] > y_hi + eps:
        report.failures.append(
            f"activity {a.name}: its landings [{centre + offsets[0]:g}, "
            f"{centre + offsets[1]:g}] m leave its y_set limits [{y_lo:g}, {y_hi:g}] m"
        )
    act = ChainActivity(
        name=a.name,
        goal=goal,
        kp=a.kp,
        kd=a.kd,
        v_limits=a.v_limits,
        durations=np.asarray(a.durations, dtype=np.float64),
        admissible=np.ones(len(a.durations), dtype=bool),
        y_set_limits=a.y_set_limits,
        yd_set_limits=a.yd_set_limits,
        control_period=a.control_period,
        kind=qcp.tube_kind,
    )
    reach = np.zeros(len(a.durations), dtype=bool)
    for narrow in nominal_goals:
        both = np.ones(len(a.durations), dtype=bool)
        for d in offsets:
            sections = activity_sections(act, narrow + np.array([d, 0.0]))
            both &= controllable_durations(a.init, sections, CONTAINMENT_TOL)
        reach |= both
    missing = np.flatnonzero(np.asarray(a.allowed, dtype=bool) & ~reach)
    report.landings += int(np.count_nonzero(a.allowed))
    if len(missing):
        report.failures.append(
            f"activity {a.name}: from its start region it cannot reach every landing of its "
            f"region in {a.durations[missing[0]]:g} s, a duration the dynamics are said to allow"
        )


def describe_footholds(qcp: QualitativeControlPlan) -> str:
    """Return ``qsp-compile inspect``'s foothold lines ("" for a plan without footholds).

    One line per foothold: its landing, nominal point, region as compiled (and as asked,
    when shrunk), swings and the activities its region widened, then what was shrunk.
    Read from the loaded artifact (``qcp.footholds`` and the activity table).
    """
    if not qcp.footholds:
        return ""
    lines = [
        f"footholds: {len(qcp.footholds)} landing regions (offsets from the nominal landing, "
        "relative to the landing before; Theorem 1 holds for every landing in them)"
    ]
    for j, foothold in enumerate(qcp.footholds):
        region, asked = np.array(foothold.region), np.array(foothold.region_asked)
        text = f"x {_bounds(region[0])}, y {_bounds(region[1])} m"
        if not np.array_equal(region, asked):
            text += f" (asked x {_bounds(asked[0])}, y {_bounds(asked[1])})"
        widened = [n for n, a in qcp.activities.items() if a.region_of == j]
        frame = sum(1 for a in qcp.activities.values() if a.foothold == j)
        lines.append(
            f"  {foothold.name}: at {foothold.landing}, nominal ({foothold.nominal[0]:g}, "
            f"{foothold.nominal[1]:g}) m, region {text}; swing {','.join(foothold.swing)}; "
            f"widened goals: {', '.join(widened) or 'none'}; {frame} activities in its frame"
        )
    lines += [f"  {f.note}" for f in qcp.footholds if f.note]
    return "\n".join(lines)


def _bounds(pair: np.ndarray) -> str:
    lo, hi = float(pair[0]), float(pair[1])
    return f"±{hi:g}" if lo == -hi else f"[{lo:g}, {hi:g}]"
