"""The qualitative state plan (QSP) users write: pydantic models, loading and validation."""

from __future__ import annotations

import difflib
import hashlib
import math
import types
import typing
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Union

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Strict,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic.json_schema import JsonDict
from pydantic_core import PydanticCustomError

from chekhov_compile.exceptions import PlanError, PlanIssue
from chekhov_compile.yaml_source import Loc, YamlLoadError, YamlSource, format_loc, load_yaml
from chekhov_run import geometry

__all__ = [
    "MAX_ACTIVITIES",
    "MAX_BOUND",
    "MAX_CONSTRAINTS",
    "MAX_CONTROL_PERIOD",
    "MAX_EVENTS",
    "MAX_PATH_CONSTRAINTS",
    "MAX_SOURCE_BYTES",
    "MAX_SYSTEMS",
    "MAX_VERTICES",
    "MIN_CONTROL_PERIOD",
    "Activity",
    "BoxRegion",
    "Constraint",
    "PathConstraint",
    "Plan",
    "PlanDocument",
    "PolygonRegion",
    "Region",
    "SetpointLimits",
    "System",
    "load_plan",
    "parse_plan",
    "path_constraint_rows",
    "reference_problems",
    "region_vertices",
    "setpoint_bounds",
]

# Size limits. They keep a typo (`control_period: 1e-9`, a generated plan gone wrong)
# from exhausting memory in the compiler, which builds per-tick cross sections and an
# O(events²) distance matrix. Each appears in the error text that enforces it.
MIN_CONTROL_PERIOD = 1e-4  # [s]
MAX_CONTROL_PERIOD = 1.0  # [s]
MAX_EVENTS = 10_000
MAX_SYSTEMS = 1_000
MAX_ACTIVITIES = 2_000
MAX_CONSTRAINTS = 100_000
MAX_VERTICES = 64  # per polygon region
MAX_PATH_CONSTRAINTS = 64  # per activity
MAX_BOUND = 1e6  # [s] largest finite temporal bound: keeps integer ticks far from overflow
MAX_SOURCE_BYTES = 64 * 2**20  # largest plan file read
MAX_NAME_LENGTH = 64

_NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_.\-]*$"
# Relative tolerance (of the polygon's extent) under which a point counts as lying on
# the hull boundary: user-typed collinear points are accepted, a real dent is not.
_HULL_TOL = 1e-9

# ---------------------------------------------------------------------------------------
# Scalar types


def _check_not_nan(value: float) -> float:
    if math.isnan(value):
        raise PydanticCustomError("chekhov_nan", "expected a number, got .nan")
    return value


#: A name of an event, a system, an activity or the plan.
Name = Annotated[
    str,
    Strict(),
    Field(pattern=_NAME_PATTERN, max_length=MAX_NAME_LENGTH),
]
#: A finite float; ints are accepted, strings and booleans are not.
FiniteFloat = Annotated[float, Strict(), Field(allow_inf_nan=False)]
#: A float that may be ±infinity (YAML `.inf`, `-.inf`), never NaN.
ExtendedFloat = Annotated[float, Strict(), AfterValidator(_check_not_nan)]


def _check_interval(value: tuple[float, float]) -> tuple[float, float]:
    lo, hi = value
    if lo > hi:
        raise PydanticCustomError(
            "chekhov_interval",
            "lower bound {lo} is greater than upper bound {hi}",
            {"lo": _show(lo), "hi": _show(hi)},
        )
    return value


#: A closed interval [lo, hi] with finite lo ≤ hi.
Interval = Annotated[tuple[FiniteFloat, FiniteFloat], AfterValidator(_check_interval)]


def _check_open_interval(value: tuple[float, float]) -> tuple[float, float]:
    lo, hi = _check_interval(value)
    if lo == hi:
        raise PydanticCustomError(
            "chekhov_empty_interval",
            "empty interval [{lo}, {hi}]: a region needs lo < hi (use a thin box for a "
            "nearly exact state)",
            {"lo": _show(lo), "hi": _show(hi)},
        )
    return value


#: An interval of a region side: finite lo < hi.
RegionInterval = Annotated[tuple[FiniteFloat, FiniteFloat], AfterValidator(_check_open_interval)]

# ---------------------------------------------------------------------------------------
# Models


def _no_default(schema: JsonDict) -> None:
    # JSON has no infinity: an infinite default would be written as null, which reads as
    # "no bound given"; the field description states the default instead.
    schema.pop("default", None)


class _Model(BaseModel):
    """Base of the plan models: unknown fields are errors, validated models are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


class System(_Model):
    """A SISO system ``y'' = kp (y_set − y) + kd (yd_set − y')``; kp, kd may have any sign."""

    description: str | None = Field(default=None, description="What the system controls.")
    kp: FiniteFloat = Field(
        description="Position gain [1/s²]. Any sign: the linear inverted pendulum is "
        "kp = −g/z with y_set the ZMP."
    )
    kd: FiniteFloat = Field(description="Velocity gain [1/s]. Any sign.")


class SetpointLimits(_Model):
    """Constant box limits on the inputs (y_set, yd_set) over an activity."""

    y: Interval = Field(description="Limits [lo, hi] of the position setpoint y_set [m or rad].")
    ydot: Interval = Field(
        description="Limits [lo, hi] of the velocity setpoint yd_set [m/s or rad/s]; "
        "[0, 0] pins it."
    )

    @property
    def lower(self) -> np.ndarray:
        """Lower limits (y_set, yd_set), shape (2,)."""
        return np.array([self.y[0], self.ydot[0]], dtype=np.float64)

    @property
    def upper(self) -> np.ndarray:
        """Upper limits (y_set, yd_set), shape (2,)."""
        return np.array([self.y[1], self.ydot[1]], dtype=np.float64)


class BoxRegion(_Model):
    """An axis-aligned box in the (y, y') phase plane, of positive area."""

    y: RegionInterval = Field(description="Position range [lo, hi] [m or rad], lo < hi.")
    ydot: RegionInterval = Field(description="Velocity range [lo, hi] [m/s or rad/s], lo < hi.")


class PolygonRegion(_Model):
    """A convex polygon in the (y, y') phase plane, given by its vertices in any order.

    Validation keeps the corners only (repeated points and points on an edge are
    dropped) and orders them counter-clockwise from the lowest y (then lowest y').
    """

    vertices: list[tuple[FiniteFloat, FiniteFloat]] = Field(
        min_length=3,
        max_length=MAX_VERTICES,
        description="Vertices [y, y'] ([m, m/s] or [rad, rad/s]) of a convex polygon of "
        "positive area, in any order; stored counter-clockwise.",
    )

    @model_validator(mode="before")
    @classmethod
    def _not_both_forms(cls, data: Any) -> Any:
        if isinstance(data, Mapping) and ("y" in data or "ydot" in data):
            raise PydanticCustomError(
                "chekhov_region_forms",
                "a region is either a box {y, ydot} or a polygon {vertices}, not both",
            )
        return data

    @model_validator(mode="after")
    def _convex_ccw(self) -> PolygonRegion:
        # A model-level check, so that errors point at the region (`goal`), not its list.
        hull = _convex_vertices(self.vertices)
        if hull != self.vertices:
            # Still inside validation: nothing has seen (or hashed) the model yet, so
            # replacing the field bypasses `frozen` harmlessly; pydantic does not support
            # returning a new instance from a model validator called through __init__.
            object.__setattr__(self, "vertices", hull)
        return self


def _check_bound_direction(cls: type, bound: float, info: ValidationInfo) -> float:
    """Reject the infinity that makes a bound unsatisfiable (min = .inf, max = -.inf)."""
    if info.field_name == "min" and bound == math.inf:
        raise PydanticCustomError("chekhov_bounds", "min cannot be .inf (use -.inf for no bound)")
    if info.field_name == "max" and bound == -math.inf:
        raise PydanticCustomError("chekhov_bounds", "max cannot be -.inf (use .inf for no bound)")
    return bound


def _region_tag(data: Any) -> str | None:
    if isinstance(data, Mapping):
        return "polygon" if "vertices" in data else "box"
    if isinstance(data, BoxRegion):
        return "box"
    if isinstance(data, PolygonRegion):
        return "polygon"
    return None


#: A convex region of the phase plane: a box or a polygon.
Region = Annotated[
    Union[Annotated[BoxRegion, Tag("box")], Annotated[PolygonRegion, Tag("polygon")]],  # noqa: UP007
    Discriminator(
        _region_tag,
        custom_error_type="chekhov_region",
        custom_error_message="expected a region: a box {y: [lo, hi], ydot: [lo, hi]} or a "
        "polygon {vertices: [[y, ydot], ...]}",
    ),
]
# Tags pydantic inserts in error locations of a Region; they are not written in the YAML.
_UNION_TAGS = frozenset({"box", "polygon"})


class PathConstraint(_Model):
    """A linear inequality ``min ≤ y·y + ydot·y' + y_set·y_set + yd_set·yd_set ≤ max``.

    It must hold at every control step of the activity (e.g. the ZMP inside the support).
    """

    y: FiniteFloat = Field(default=0.0, description="Coefficient of the position y.")
    ydot: FiniteFloat = Field(default=0.0, description="Coefficient of the velocity y'.")
    y_set: FiniteFloat = Field(default=0.0, description="Coefficient of the setpoint y_set.")
    yd_set: FiniteFloat = Field(default=0.0, description="Coefficient of the setpoint yd_set.")
    min: ExtendedFloat = Field(
        default=-math.inf,
        description="Lower bound; default -.inf. At least one of min, max is finite.",
        json_schema_extra=_no_default,
    )
    max: ExtendedFloat = Field(
        default=math.inf,
        description="Upper bound; default .inf. At least one of min, max is finite.",
        json_schema_extra=_no_default,
    )

    _bound_direction = field_validator("min", "max")(_check_bound_direction)

    @model_validator(mode="after")
    def _meaningful(self) -> PathConstraint:
        if not any((self.y, self.ydot, self.y_set, self.yd_set)):
            raise PydanticCustomError(
                "chekhov_path_zero",
                "a path constraint needs a non-zero coefficient (y, ydot, y_set or yd_set)",
            )
        if not (math.isfinite(self.min) or math.isfinite(self.max)):
            raise PydanticCustomError(
                "chekhov_bounds", "a path constraint needs a finite min or max"
            )
        _check_order(self.min, self.max, defaulted_min=False)
        return self

    @property
    def coefficients(self) -> np.ndarray:
        """Coefficients (y, y', y_set, yd_set), shape (4,)."""
        return np.array([self.y, self.ydot, self.y_set, self.yd_set], dtype=np.float64)


class Activity(_Model):
    """An activity: drive one system from its start event to its finish event into a goal."""

    name: Name = Field(description="Unique activity name.")
    description: str | None = Field(default=None, description="What the activity does.")
    system: Name = Field(description="The system it drives (a key of `systems`).")
    start: Name = Field(description="Event at which the activity starts.")
    finish: Name = Field(description="Event at which it finishes (different from `start`).")
    setpoint_limits: SetpointLimits = Field(
        description="Box limits of the setpoints (y_set, yd_set) over the activity."
    )
    init: Region | None = Field(
        default=None,
        description="Region the state must be in at the start; omitted: wherever the "
        "predecessor's goal (or the initial state) puts it.",
    )
    goal: Region = Field(description="Region the state must reach at the finish event.")
    next: Name | None = Field(
        default=None,
        description="Successor activity on the same system, starting at this activity's "
        "finish event. An activity has at most one predecessor.",
    )
    path_constraints: list[PathConstraint] = Field(
        default_factory=list,
        max_length=MAX_PATH_CONSTRAINTS,
        description="Linear inequalities in (y, y', y_set, yd_set) that hold at every "
        "control step.",
    )

    @field_validator("finish")
    @classmethod
    def _has_duration(cls, finish: str, info: ValidationInfo) -> str:
        if finish == info.data.get("start"):
            raise PydanticCustomError(
                "chekhov_same_events",
                "finish is the start event '{event}'; an activity needs two different events",
                {"event": finish},
            )
        return finish


class Constraint(_Model):
    """A temporal constraint ``min ≤ t(to) − t(from) ≤ max`` [s]."""

    # Editors then flag a constraint without bounds, as validation does.
    model_config = ConfigDict(
        json_schema_extra={"anyOf": [{"required": ["min"]}, {"required": ["max"]}]}
    )

    # Field names avoid the keyword `from`; YAML (and the schema) use the aliases.
    from_event: Name = Field(alias="from", description="Earlier event of the difference.")
    to_event: Name = Field(alias="to", description="Later event of the difference.")
    min: ExtendedFloat = Field(
        default=0.0,
        description="Least t(to) − t(from) [s]; may be -.inf. Default 0 (`to` not before "
        "`from`). Give at least one of min, max.",
    )
    max: ExtendedFloat = Field(
        default=math.inf,
        description="Largest t(to) − t(from) [s]; may be .inf (the default). Give at "
        "least one of min, max.",
        json_schema_extra=_no_default,
    )

    @field_validator("to_event")
    @classmethod
    def _two_events(cls, to: str, info: ValidationInfo) -> str:
        if to == info.data.get("from_event"):
            raise PydanticCustomError(
                "chekhov_self_constraint",
                "to is the from event '{event}'; a constraint needs two different events",
                {"event": to},
            )
        return to

    _bound_direction = field_validator("min", "max")(_check_bound_direction)

    @field_validator("min", "max")
    @classmethod
    def _bound_size(cls, bound: float, info: ValidationInfo) -> float:
        if math.isfinite(bound) and abs(bound) > MAX_BOUND:
            raise PydanticCustomError(
                "chekhov_bound_size",
                "{field} {bound} [s] is beyond ±{limit} [s] (MAX_BOUND); use .inf or -.inf "
                "for no bound",
                {"field": info.field_name, "bound": _show(bound), "limit": f"{MAX_BOUND:.0f}"},
            )
        return bound

    @model_validator(mode="after")
    def _ordered(self) -> Constraint:
        # After field validation, so that a misspelt `mx` is reported as such.
        if not {"min", "max"} & self.model_fields_set:
            raise PydanticCustomError(
                "chekhov_no_bounds",
                "a constraint needs min or max [s] (min defaults to 0, max to .inf)",
            )
        _check_order(self.min, self.max, defaulted_min="min" not in self.model_fields_set)
        return self


class Plan(_Model):
    """A qualitative state plan: events, systems, activities and temporal constraints."""

    model_config = ConfigDict(title="Chekhov qualitative state plan (QSP)")

    name: Name = Field(description="Plan name.")
    description: str | None = Field(default=None, description="What the plan does.")
    control_period: FiniteFloat = Field(
        default=0.01,
        description=f"Dispatcher tick [s], between {MIN_CONTROL_PERIOD:g} and "
        f"{MAX_CONTROL_PERIOD:g}; cross sections are computed at every multiple.",
    )
    events: list[Name] = Field(
        min_length=1,
        max_length=MAX_EVENTS,
        description="Unique event names. The first one is the plan's start (time 0 [s]).",
    )
    systems: dict[Name, System] = Field(
        default_factory=dict,
        max_length=MAX_SYSTEMS,
        description="SISO systems by name: y'' = kp (y_set − y) + kd (yd_set − y').",
    )
    activities: list[Activity] = Field(
        default_factory=list,
        max_length=MAX_ACTIVITIES,
        description="Activities, each driving one system between two events.",
    )
    constraints: list[Constraint] = Field(
        default_factory=list,
        max_length=MAX_CONSTRAINTS,
        description="Temporal constraints min ≤ t(to) − t(from) ≤ max [s].",
    )

    @field_validator("control_period")
    @classmethod
    def _period_in_range(cls, value: float) -> float:
        if value < MIN_CONTROL_PERIOD:
            raise PydanticCustomError(
                "chekhov_period",
                "control period {value} [s] is too small: the minimum is {limit} [s] "
                "(MIN_CONTROL_PERIOD)",
                {"value": _show(value), "limit": _show(MIN_CONTROL_PERIOD)},
            )
        if value > MAX_CONTROL_PERIOD:
            raise PydanticCustomError(
                "chekhov_period",
                "control period {value} [s] is too large: the maximum is {limit} [s] "
                "(MAX_CONTROL_PERIOD)",
                {"value": _show(value), "limit": _show(MAX_CONTROL_PERIOD)},
            )
        return value

    @model_validator(mode="after")
    def _references(self, info: ValidationInfo) -> Plan:
        # parse_plan runs the same checks on the raw data (so that they are reported
        # together with structural errors, each at its own position) and says so.
        if isinstance(info.context, Mapping) and info.context.get("references_checked"):
            return self
        problems = reference_problems(self.model_dump(by_alias=True))
        if problems:
            text = "; ".join(f"{format_loc(loc)}: {message}" for loc, message in problems)
            raise PydanticCustomError("chekhov_references", "{problems}", {"problems": text})
        return self

    @property
    def start_event(self) -> str:
        """The plan's start event (time 0 [s]): the first event listed."""
        return self.events[0]

    def event_index(self) -> dict[str, int]:
        """Return the index of each event in ``events``."""
        return {name: index for index, name in enumerate(self.events)}

    def activity(self, name: str) -> Activity:
        """Return the activity called ``name``.

        Raises:
            KeyError: when there is no such activity.
        """
        for activity in self.activities:
            if activity.name == name:
                return activity
        raise KeyError(name)

    def predecessor(self, name: str) -> Activity | None:
        """Return the activity whose successor is ``name``, or None."""
        for activity in self.activities:
            if activity.next == name:
                return activity
        return None


# ---------------------------------------------------------------------------------------
# Geometry helpers for the compiler


def region_vertices(region: BoxRegion | PolygonRegion) -> np.ndarray:
    """Return the vertices of a region, counter-clockwise, as a new array.

    The first vertex has the lowest y, then the lowest y'; the result is deterministic.

    Args:
        region: a validated box or polygon region.

    Returns:
        Vertices [y, y'], shape (k, 2), float64.
    """
    if isinstance(region, BoxRegion):
        (y0, y1), (v0, v1) = region.y, region.ydot
        return np.array([[y0, v0], [y1, v0], [y1, v1], [y0, v1]], dtype=np.float64)  # (4, 2)
    return np.array(region.vertices, dtype=np.float64)  # (k, 2), CCW since validation


def setpoint_bounds(activity: Activity) -> tuple[np.ndarray, np.ndarray]:
    """Return an activity's setpoint limits as arrays.

    Args:
        activity: a validated activity.

    Returns:
        ``(lower, upper)``, each shape (2,) ordered (y_set, yd_set).
    """
    limits = activity.setpoint_limits
    return limits.lower, limits.upper


def path_constraint_rows(activity: Activity) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return an activity's path constraints as ``lo ≤ C @ (y, y', y_set, yd_set) ≤ hi``.

    Args:
        activity: a validated activity.

    Returns:
        ``(C, lo, hi)`` with shapes (m, 4), (m,), (m,); lo may hold -inf, hi +inf.
    """
    rows = activity.path_constraints
    C = np.array([row.coefficients for row in rows], dtype=np.float64).reshape(len(rows), 4)
    lo = np.array([row.min for row in rows], dtype=np.float64)  # (m,)
    hi = np.array([row.max for row in rows], dtype=np.float64)  # (m,)
    return C, lo, hi


def _distance_to_segment(
    p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]
) -> float:
    ab = (b[0] - a[0], b[1] - a[1])
    length2 = ab[0] ** 2 + ab[1] ** 2
    t = 0.0 if length2 == 0 else ((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / length2
    t = min(1.0, max(0.0, t))
    return math.hypot(p[0] - a[0] - t * ab[0], p[1] - a[1] - t * ab[1])


def _distance_to_boundary(p: tuple[float, float], hull: list[tuple[float, float]]) -> float:
    return min(
        _distance_to_segment(p, a, b) for a, b in zip(hull, hull[1:] + hull[:1], strict=True)
    )


def _convex_vertices(vertices: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Check that points are the vertices of a convex polygon; return its corners CCW."""
    points = [(float(y), float(v)) for y, v in vertices]
    ys = [p[0] for p in points]
    vs = [p[1] for p in points]
    tol = _HULL_TOL * max(max(ys) - min(ys), max(vs) - min(vs))
    hull = [(float(y), float(v)) for y, v in geometry.convex_hull(points)]
    # Drop corners that are only rounding away from their neighbours' edge: a point
    # typed on an edge (0.1 + 0.2 ...) must not become a vertex with a 180° angle.
    removed = True
    while removed and len(hull) >= 3:
        removed = False
        for i in range(len(hull)):
            if _distance_to_segment(hull[i], hull[i - 1], hull[(i + 1) % len(hull)]) <= tol:
                del hull[i]
                removed = True
                break
    if len(hull) < 3:
        raise PydanticCustomError(
            "chekhov_degenerate",
            "polygon has zero area: its vertices are repeated or collinear",
        )
    start = hull.index(min(hull))
    hull = hull[start:] + hull[:start]  # from the lowest y, then the lowest y'
    corners = set(hull)
    for index, p in enumerate(points):
        if p not in corners and _distance_to_boundary(p, hull) > tol:
            raise PydanticCustomError(
                "chekhov_not_convex",
                "polygon is not convex: vertices[{index}] {point} lies inside the others",
                {"index": index, "point": f"[{_show(p[0])}, {_show(p[1])}]"},
            )
    return hull


def _check_order(lo: float, hi: float, defaulted_min: bool) -> None:
    if lo > hi:
        if defaulted_min:
            raise PydanticCustomError(
                "chekhov_bounds",
                "min (default {lo}) is greater than max {hi}; give min explicitly",
                {"lo": _show(lo), "hi": _show(hi)},
            )
        raise PydanticCustomError(
            "chekhov_bounds",
            "min {lo} is greater than max {hi}",
            {"lo": _show(lo), "hi": _show(hi)},
        )


# ---------------------------------------------------------------------------------------
# Cross-reference checks


def _list_names(names: Iterable[str], limit: int = 20) -> str:
    names = list(names)
    if not names:
        return "(none)"
    shown = ", ".join(names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return shown


def _unknown(kind: str, plural: str, name: str, known: Mapping[str, Any]) -> str:
    if not known:
        return f"unknown {kind} '{name}'; the plan has no {plural}"
    message = f"unknown {kind} '{name}'; {plural} are: {_list_names(known)}"
    if len(known) > 20:
        close = difflib.get_close_matches(name, list(known), n=1)
        if close:
            message = (
                f"unknown {kind} '{name}' (did you mean '{close[0]}'?); "
                + message.split("; ", 1)[1]
            )
    return message


def reference_problems(data: Any) -> list[tuple[Loc, str]]:
    """Check names and references of plan-shaped data; return (field path, message) pairs.

    Works on raw (unvalidated) data too: malformed parts are skipped, since structural
    validation reports them. Checks unique event and activity names, that activities and
    constraints name known events and systems, and the successor (`next`) rules.

    Args:
        data: a mapping shaped like a plan (from YAML, or ``Plan.model_dump(by_alias=True)``).

    Returns:
        The problems found, in document order.
    """
    if not isinstance(data, Mapping):
        return []
    problems: list[tuple[Loc, str]] = []

    events: dict[str, int] | None = None
    raw_events = data.get("events")
    # An empty or oversized list is reported as such; checking names against it would
    # only repeat that once per reference.
    if isinstance(raw_events, list) and 0 < len(raw_events) <= MAX_EVENTS:
        events = {}
        for index, name in enumerate(raw_events):
            if not isinstance(name, str):
                continue
            if name in events:
                problems.append(
                    (("events", index), f"duplicate event '{name}' (also events[{events[name]}])")
                )
            else:
                events[name] = index

    raw_systems = data.get("systems", {})
    systems = raw_systems if isinstance(raw_systems, Mapping) else None

    def check_event(loc: Loc, name: Any) -> None:
        if events is not None and isinstance(name, str) and name not in events:
            problems.append((loc, _unknown("event", "events", name, events)))

    raw_activities = data.get("activities", [])
    records: dict[str, int] = {}  # activity name -> index of its first definition
    activities: list[tuple[int, Mapping[str, Any]]] = []
    if isinstance(raw_activities, list) and len(raw_activities) <= MAX_ACTIVITIES:
        for index, activity in enumerate(raw_activities):
            if not isinstance(activity, Mapping):
                continue
            activities.append((index, activity))
            name = activity.get("name")
            if isinstance(name, str):
                if name in records:
                    problems.append(
                        (
                            ("activities", index, "name"),
                            f"duplicate activity '{name}' (also activities[{records[name]}])",
                        )
                    )
                else:
                    records[name] = index
            system = activity.get("system")
            if systems is not None and isinstance(system, str) and system not in systems:
                problems.append(
                    (
                        ("activities", index, "system"),
                        _unknown("system", "systems", system, systems),
                    )
                )
            check_event(("activities", index, "start"), activity.get("start"))
            check_event(("activities", index, "finish"), activity.get("finish"))

    by_index = dict(activities)
    predecessor: dict[str, int] = {}
    successor: dict[int, int] = {}
    for index, activity in activities:
        target = activity.get("next")
        if not isinstance(target, str):
            continue
        loc: Loc = ("activities", index, "next")
        name = activity.get("name")
        if target not in records:
            problems.append((loc, _unknown("activity", "activities", target, records)))
            continue
        if target == name:
            problems.append((loc, f"activity '{target}' cannot be its own successor"))
            continue
        other = by_index[records[target]]
        # An unknown system or finish event is reported already; comparing it would only
        # add a second message about the same typo.
        known_systems = systems is None or (
            other.get("system") in systems and activity.get("system") in systems
        )
        known_finish = events is None or activity.get("finish") in events
        if known_systems and other.get("system") != activity.get("system"):
            problems.append(
                (
                    loc,
                    f"successor '{target}' runs on system '{other.get('system')}', but a "
                    f"successor must run on this activity's system '{activity.get('system')}'",
                )
            )
        elif known_finish and other.get("start") != activity.get("finish"):
            problems.append(
                (
                    loc,
                    f"successor '{target}' starts at event '{other.get('start')}', but a "
                    f"successor must start at this activity's finish event "
                    f"'{activity.get('finish')}'",
                )
            )
        elif target in predecessor:
            first = predecessor[target]
            problems.append(
                (
                    loc,
                    f"activity '{target}' already has predecessor "
                    f"'{by_index[first].get('name')}' (activities[{first}]); an activity has "
                    "at most one predecessor",
                )
            )
        else:
            predecessor[target] = index
            successor[index] = records[target]

    # Each activity has at most one successor and one predecessor here, so the chains
    # are paths or simple cycles; report each cycle once, at its first activity.
    seen: set[int] = set()
    for index, _ in activities:
        if index in seen or index not in successor:
            continue
        chain = [index]
        members = {index}
        current = index
        while current in successor and successor[current] not in members:
            current = successor[current]
            chain.append(current)
            members.add(current)
        seen |= members
        if current in successor and successor[current] == index:
            names = [str(by_index[i].get("name")) for i in [*chain, index]]
            problems.append(
                (("activities", min(chain), "next"), "successor cycle: " + " -> ".join(names))
            )

    raw_constraints = data.get("constraints", [])
    if isinstance(raw_constraints, list) and len(raw_constraints) <= MAX_CONSTRAINTS:
        for index, constraint in enumerate(raw_constraints):
            if isinstance(constraint, Mapping):
                check_event(("constraints", index, "from"), constraint.get("from"))
                check_event(("constraints", index, "to"), constraint.get("to"))
    return problems


# ---------------------------------------------------------------------------------------
# Loading


@dataclass(frozen=True)
class PlanDocument:
    """A validated plan with its source text and the YAML position of every field.

    Attributes:
        plan: the validated plan.
        text: the exact source text.
        source: the path (or name) of the source, as given.
    """

    plan: Plan
    text: str
    source: str
    _yaml: YamlSource = field(repr=False, compare=False)

    @property
    def sha256(self) -> str:
        """Hex SHA-256 of the source text encoded as UTF-8."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()

    def position(self, loc: tuple[str | int, ...]) -> tuple[int, int] | None:
        """Return 1-based (line, column) of the YAML node at a field path.

        Args:
            loc: field path such as ``("activities", 0, "goal")``. A mapping entry is
                located at its key, a sequence item at the item.

        Returns:
            The position of the node, or of its nearest ancestor written in the file;
            None when nothing is known (an empty document).
        """
        return self._yaml.position(loc)


def load_plan(path: str | Path) -> PlanDocument:
    """Read and validate a plan file.

    Args:
        path: the YAML file.

    Returns:
        The validated plan with its text and node positions.

    Raises:
        PlanError: with every problem found, each at its ``file:line:col``: the file
            cannot be read, is not UTF-8, is not YAML, or is not a valid plan.
    """
    source = str(path)
    try:
        with open(path, "rb") as stream:
            raw = stream.read(MAX_SOURCE_BYTES + 1)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise PlanError(source, [PlanIssue("", f"cannot read the plan file: {reason}")]) from exc
    if len(raw) > MAX_SOURCE_BYTES:
        raise PlanError(
            source,
            [
                PlanIssue(
                    "", f"the plan file is larger than {MAX_SOURCE_BYTES} bytes (MAX_SOURCE_BYTES)"
                )
            ],
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise PlanError(
            source, [PlanIssue("", f"the plan file is not UTF-8 text (byte {exc.start})")]
        ) from exc
    return parse_plan(text, source)


def parse_plan(text: str, source: str = "<plan>") -> PlanDocument:
    """Validate a plan given as YAML text.

    Args:
        text: the YAML source.
        source: name used in error messages (usually the file path).

    Returns:
        The validated plan with its text and node positions.

    Raises:
        PlanError: with every problem found, sorted by position.
    """
    try:
        yaml_source = load_yaml(text)
    except YamlLoadError as exc:
        raise PlanError(source, [exc.issue]) from None
    data = yaml_source.data
    if not isinstance(data, dict):
        found = "an empty document" if data is None else f"{_kind(data)}"
        issue = PlanIssue(
            "",
            f"a plan must be a YAML mapping (name: ..., events: [...], ...); found {found}",
            *(yaml_source.position(()) or (None, None)),
        )
        raise PlanError(source, [issue])

    issues = list(yaml_source.issues)
    taken: set[str] = set()
    plan: Plan | None = None
    try:
        plan = Plan.model_validate(data, context={"references_checked": True})
    except ValidationError as exc:
        for error in exc.errors():
            issue = _issue_from_error(error, yaml_source)
            taken.add(issue.path)
            issues.append(issue)
    for loc, message in reference_problems(data):
        path = format_loc(loc)
        if path not in taken:
            issues.append(PlanIssue(path, message, *(yaml_source.position(loc) or (None, None))))
    if issues or plan is None:
        issues.sort(key=lambda i: (i.line is None, i.line or 0, i.column or 0))
        raise PlanError(source, issues)
    return PlanDocument(plan=plan, text=text, source=source, _yaml=yaml_source)


# ---------------------------------------------------------------------------------------
# Pydantic errors rewritten for humans


def _show(value: Any) -> str:
    """Render a value the way it is written in YAML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        if math.isinf(value):
            return ".inf" if value > 0 else "-.inf"
        return repr(value)
    if isinstance(value, str):
        return f"'{value}'"
    if value is None:
        return "null"
    return repr(value)


def _kind(value: Any) -> str:
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "null"
    if isinstance(value, str):
        return f"text '{value}'" if len(value) <= 40 else "text"
    return _show(value)


def _normalize(loc: tuple[Any, ...], yaml_source: YamlSource) -> tuple[Loc, bool]:
    """Drop pydantic's union tags from an error location; say if it was a dict key."""
    out: list[str | int] = []
    is_key = False
    for part in loc:
        if part == "[key]":
            is_key = True
            continue
        candidate = (*out, part)
        if part in _UNION_TAGS and candidate not in yaml_source.positions:
            continue
        out.append(part)
    return tuple(out), is_key


def _model_at(loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """Return the model validated at a raw pydantic error location (tags included)."""
    annotation: Any = Plan
    for part in loc:
        annotation = _step(annotation, part)
        if annotation is None:
            return None
    model = _unwrap(annotation, None)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _unwrap(annotation: Any, tag: str | None) -> Any:
    while True:
        origin = typing.get_origin(annotation)
        if origin is Annotated:
            annotation = typing.get_args(annotation)[0]
        elif origin is Union or origin is types.UnionType:
            members = [a for a in typing.get_args(annotation) if a is not type(None)]
            if tag is not None:
                for member in members:
                    meta = getattr(member, "__metadata__", ())
                    if any(isinstance(m, Tag) and m.tag == tag for m in meta):
                        return member
            if len(members) != 1:
                return annotation
            annotation = members[0]
        else:
            return annotation


def _step(annotation: Any, part: Any) -> Any:
    current = _unwrap(annotation, part if isinstance(part, str) else None)
    if isinstance(part, str) and part in _UNION_TAGS and current is not _unwrap(annotation, None):
        return current
    if isinstance(current, type) and issubclass(current, BaseModel):
        for name, info in current.model_fields.items():
            if part in (name, info.alias):
                return info.annotation
        return None
    origin = typing.get_origin(current)
    args = typing.get_args(current)
    if origin in (list, tuple) and isinstance(part, int) and args:
        return args[0]
    if origin is dict and args:
        return args[1]
    return None


def _field_names(model: type[BaseModel]) -> list[str]:
    return [info.alias or name for name, info in model.model_fields.items()]


_LIMIT_NAMES = {
    "events": ("event(s)", "MAX_EVENTS"),
    "systems": ("systems", "MAX_SYSTEMS"),
    "activities": ("activities", "MAX_ACTIVITIES"),
    "constraints": ("constraints", "MAX_CONSTRAINTS"),
    "vertices": ("vertices", "MAX_VERTICES"),  # the only lists with a minimum: events, these
    "path_constraints": ("path constraints", "MAX_PATH_CONSTRAINTS"),
}


def _message(error: Any, loc: Loc, is_key: bool) -> str:
    """Rewrite one pydantic error dict for a human, or keep its message."""
    kind: str = error["type"]
    value = error.get("input")
    ctx = error.get("ctx") or {}
    last = loc[-1] if loc else None
    rewrites: dict[str, Callable[[], str]] = {
        "missing": lambda: f"missing required field '{last}'",
        "extra_forbidden": lambda: _extra_message(error, str(last)),
        "finite_number": lambda: f"expected a finite number, got {_show(value)}",
        "float_type": lambda: f"expected a number, got {_kind(value)}",
        "float_parsing": lambda: f"expected a number, got {_kind(value)}",
        "string_type": lambda: f"expected a name or text, got {_kind(value)}",
        "string_pattern_mismatch": lambda: (
            f"invalid name {_show(value)}: use letters, digits, '_', '-' or '.', starting "
            f"with a letter or '_', at most {MAX_NAME_LENGTH} characters"
        ),
        "string_too_long": lambda: (
            f"invalid name: longer than {MAX_NAME_LENGTH} characters (MAX_NAME_LENGTH)"
        ),
        "list_type": lambda: f"expected a list, got {_kind(value)}",
        "tuple_type": lambda: f"expected a pair [lo, hi] or [y, ydot], got {_kind(value)}",
        "dict_type": lambda: f"expected a mapping, got {_kind(value)}",
        "model_type": lambda: f"expected a mapping, got {_kind(value)}",
        "model_attributes_type": lambda: f"expected a mapping, got {_kind(value)}",
        "too_short": lambda: _length_message(loc, ctx, short=True),
        "too_long": lambda: _length_message(loc, ctx, short=False),
    }
    if kind in rewrites:
        message = rewrites[kind]()
    else:
        message = str(error["msg"])
        if kind == "value_error" and message.startswith("Value error, "):
            message = message.removeprefix("Value error, ")
    if is_key:
        message = f"invalid key: {message}"
    return message


def _extra_message(error: Any, name: str) -> str:
    model = _model_at(tuple(error["loc"])[:-1])
    if model is None:
        return f"unknown field '{name}'"
    allowed = _field_names(model)
    close = difflib.get_close_matches(name, allowed, n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return f"unknown field '{name}'{hint}; allowed fields are: {', '.join(allowed)}"


def _length_message(loc: Loc, ctx: Mapping[str, Any], short: bool) -> str:
    field_name = next((p for p in reversed(loc) if isinstance(p, str)), "")
    actual = ctx.get("actual_length")
    if isinstance(loc[-1] if loc else None, str) and field_name in _LIMIT_NAMES:
        what, constant = _LIMIT_NAMES[field_name]
        if short:
            return f"expected at least {ctx.get('min_length')} {what}, got {actual}"
        return f"{actual} {what} exceed the limit of {ctx.get('max_length')} ({constant})"
    # A pair: an interval [lo, hi] or a vertex [y, ydot].
    return f"expected a pair of numbers, got {actual} items"


def _issue_from_error(error: Any, yaml_source: YamlSource) -> PlanIssue:
    loc, is_key = _normalize(tuple(error["loc"]), yaml_source)
    message = _message(error, loc, is_key)
    line, column = yaml_source.position(loc) or (None, None)
    return PlanIssue(format_loc(loc), message, line, column)
