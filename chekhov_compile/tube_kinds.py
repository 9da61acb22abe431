"""A compiled activity's sections of either tube kind, the one not compiled computed on the fly.

An artifact holds one kind of sections (``tube_kind``: ``stepwise``, the viable sections
under a setpoint re-chosen every control period, or ``constant``, the paper's). To compare,
:func:`kind_sections` computes the sections of a kind from what the artifact keeps of each
activity: its gains, input interval ``V``, control period and **tube goals** (the plan's
goal ∩ the successor's section, as compiled), with the compiler's own functions
(:func:`~chekhov_compile.flowtubes.controllability.activity_sections_many`); path
constraints come from the plan text embedded in the artifact. A compile with the other
kind would also intersect the goals with the other kind's successor sections and may
find other windows: these sections answer "what would the other kind's tube be around
the same goals", not "what would the other compile be".
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from chekhov_compile.flowtubes.controllability import (
    TUBE_KINDS,
    ChainActivity,
    activity_sections_many,
)
from chekhov_compile.flowtubes.cross_sections import CrossSections, PathConstraints
from chekhov_run.io.artifact import QualitativeControlPlan

__all__ = ["kind_sections", "other_kind"]


def other_kind(kind: str) -> str:
    """Return the tube kind that is not ``kind`` (``stepwise`` ↔ ``constant``).

    Raises:
        ValueError: ``kind`` is not one of :data:`TUBE_KINDS`.
    """
    if kind not in TUBE_KINDS:
        raise ValueError(f"unknown tube kind {kind!r}; the kinds are {', '.join(TUBE_KINDS)}")
    return TUBE_KINDS[1 - TUBE_KINDS.index(kind)]


def _path_constraints(qcp: QualitativeControlPlan, activity: str) -> PathConstraints | None:
    """Return the path constraints of ``activity`` from the embedded plan text, or None."""
    if "path_constraints" not in qcp.plan_text:
        return None  # the plan has none: no need to parse it
    from chekhov_compile.plan import parse_plan, path_constraint_rows

    plan = parse_plan(qcp.plan_text, source=f"{qcp.path} (embedded plan)").plan
    for a in plan.activities:
        if a.name == activity and a.path_constraints:
            rows, lo, hi = path_constraint_rows(a)
            return PathConstraints.build(rows, lo, hi)
    return None


def kind_sections(
    qcp: QualitativeControlPlan,
    activity: str,
    kind: str,
    tubes: Sequence[int] | None = None,
) -> dict[int, CrossSections]:
    """Return sections of ``kind`` into the tube goals of ``activity``, for ``d = kΔ``.

    For the artifact's own kind this recomputes what the compiler stored (the same
    functions, the same goals); for the other kind it is the comparison described in the
    module docstring.

    Args:
        qcp: the compiled plan.
        activity: the activity's name.
        kind: ``"stepwise"`` or ``"constant"``.
        tubes: the tubes to compute (default: every tube).

    Returns:
        Per tube, its sections at remaining durations ``0, Δ, …, KΔ`` (the artifact's
        ``durations``).

    Raises:
        KeyError: no such activity.
        IndexError: a tube out of range.
        ValueError: an unknown kind.
    """
    a = qcp.activities[activity]
    other_kind(kind)  # validates
    chosen = list(range(a.n_tubes)) if tubes is None else [int(t) for t in tubes]
    for t in chosen:
        if not 0 <= t < a.n_tubes:
            raise IndexError(f"activity {activity}: no tube {t}; it has {a.n_tubes} tube(s)")
    act = ChainActivity(
        name=activity,
        goal=a.goal,
        kp=a.kp,
        kd=a.kd,
        v_limits=a.v_limits,
        durations=np.asarray(a.durations, dtype=float),
        admissible=np.asarray(a.allowed, dtype=bool),
        y_set_limits=a.y_set_limits,
        yd_set_limits=a.yd_set_limits,
        path=_path_constraints(qcp, activity),
        control_period=a.control_period,
        kind=kind,
    )
    usable = [t for t in chosen if len(a.tube_goals[t]) >= 3]
    computed = activity_sections_many(act, [a.tube_goals[t] for t in usable])
    return dict(zip(usable, computed, strict=True))
