"""The pydantic models of the qualitative state plan (QSP) users write, and their arrays."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Strict,
    Tag,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic.json_schema import JsonDict
from pydantic_core import PydanticCustomError

from chekhov_compile.plan.convex import convex_vertices
from chekhov_compile.plan.limits import (
    MAX_ACTIVITIES,
    MAX_BOUND,
    MAX_CONSTRAINTS,
    MAX_CONTROL_PERIOD,
    MAX_EVENTS,
    MAX_NAME_LENGTH,
    MAX_PATH_CONSTRAINTS,
    MAX_SYSTEMS,
    MAX_VERTICES,
    MIN_CONTROL_PERIOD,
)
from chekhov_compile.plan.references import reference_problems
from chekhov_compile.plan.text import show
from chekhov_compile.plan.yaml_source import format_loc
from chekhov_compile.stn import TICKS_PER_SECOND, seconds_to_ticks

_NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_.\-]*$"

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
            {"lo": show(lo), "hi": show(hi)},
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
            {"lo": show(lo), "hi": show(hi)},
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
    axis: Literal["x", "y"] | None = Field(
        default=None,
        description="The ground axis its position y is along (x forward, y left), for "
        "foothold regions: an activity of a foothold's frame runs translated by that "
        "landing's offset along it. Omitted: the system never moves with a landing "
        "(e.g. a swing foot's height).",
    )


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
        hull = convex_vertices(self.vertices)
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


def _other_event(
    earlier: str, error_type: str, message: str
) -> Callable[[type, str, ValidationInfo], str]:
    """Return a field validator: the event differs from the field ``earlier``'s event.

    Args:
        earlier: the field validated before, holding the other event.
        error_type: the pydantic error type raised.
        message: the error text, with ``{event}`` for the repeated event.
    """

    def check(cls: type, event: str, info: ValidationInfo) -> str:
        if event == info.data.get(earlier):
            raise PydanticCustomError(error_type, message, {"event": event})
        return event

    return check


def _check_order(lo: float, hi: float, defaulted_min: bool) -> None:
    if lo > hi:
        if defaulted_min:
            raise PydanticCustomError(
                "chekhov_bounds",
                "min (default {lo}) is greater than max {hi}; give min explicitly",
                {"lo": show(lo), "hi": show(hi)},
            )
        raise PydanticCustomError(
            "chekhov_bounds",
            "min {lo} is greater than max {hi}",
            {"lo": show(lo), "hi": show(hi)},
        )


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
UNION_TAGS = frozenset({"box", "polygon"})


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
    foothold: Name | None = Field(
        default=None,
        description="The foothold whose landing this activity's numbers are relative to "
        "(its frame: written in the nominal frame, run translated by the landings' offsets "
        "so far along its system's axis). Omitted: none (the plan's start frame).",
    )

    _has_duration = field_validator("finish")(
        _other_event(
            "start",
            "chekhov_same_events",
            "finish is the start event '{event}'; an activity needs two different events",
        )
    )


def _ticks(t: float) -> int:
    """``t`` [s] in the temporal compiler's integer ticks, rounded as it rounds them."""
    ticks = seconds_to_ticks(t)
    assert isinstance(ticks, int), "only finite times are converted"
    return ticks


class Observation(_Model):
    """How the plant observes a contingent event ahead of time: predicted ``lead`` before it.

    The plant reports a predicted time ``p`` of the contingent event ``lead`` seconds
    before ``p``, and the event then happens within ``p ± accuracy``. The compiler checks
    dynamic controllability under that promise (``chekhov_compile.dc.with_prediction``):
    it needs ``0 < accuracy ≤ lead ≤ min`` of the link.
    """

    lead: FiniteFloat = Field(
        description="How long before the predicted time the prediction is known [s], "
        "> 0, at least `accuracy` and at most the link's `min`."
    )
    accuracy: FiniteFloat = Field(
        description="The prediction's worst error [s], > 0: the event happens within "
        "± accuracy of the predicted time."
    )

    @field_validator("lead", "accuracy")
    @classmethod
    def _positive(cls, value: float, info: ValidationInfo) -> float:
        if value <= 0:
            raise PydanticCustomError(
                "chekhov_observation",
                "{field} must be > 0 [s], got {value}",
                {"field": info.field_name, "value": show(value)},
            )
        return value

    @model_validator(mode="after")
    def _ordered(self) -> Observation:
        if self.accuracy > self.lead:
            raise PydanticCustomError(
                "chekhov_observation",
                "accuracy {accuracy} [s] is larger than lead {lead} [s]; a prediction needs "
                "0 < accuracy ≤ lead (it comes no later than the earliest time it allows)",
                {"accuracy": show(self.accuracy), "lead": show(self.lead)},
            )
        if _ticks(self.lead - self.accuracy) >= _ticks(self.lead + self.accuracy):
            raise PydanticCustomError(
                "chekhov_observation",
                "accuracy {accuracy} [s] is below the compiler's time resolution of "
                "{resolution} [s]",
                {"accuracy": show(self.accuracy), "resolution": show(1 / TICKS_PER_SECOND)},
            )
        return self


class Constraint(_Model):
    """A temporal constraint ``min ≤ t(to) − t(from) ≤ max`` [s], or a contingent link.

    With ``contingent: true`` the world, not the executive, chooses when ``to`` happens,
    between ``min`` and ``max`` after ``from``; the executive observes it when it happens,
    or earlier as ``observation`` says.
    """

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

    contingent: Annotated[bool, Strict()] = Field(
        default=False,
        description="true: a contingent link: the world picks t(to) − t(from) in "
        "[min, max] (finite, 0 ≤ min < max) and `to` is an event the plant reports. "
        "Default false (the executive schedules both events).",
    )
    observation: Observation | None = Field(
        default=None,
        description="Contingent links only: the plant predicts `to` `lead` [s] ahead "
        "within ± `accuracy` [s]. Omitted: `to` is observed when it happens.",
    )

    _two_events = field_validator("to_event")(
        _other_event(
            "from_event",
            "chekhov_self_constraint",
            "to is the from event '{event}'; a constraint needs two different events",
        )
    )

    _bound_direction = field_validator("min", "max")(_check_bound_direction)

    @field_validator("min", "max")
    @classmethod
    def _bound_size(cls, bound: float, info: ValidationInfo) -> float:
        if math.isfinite(bound) and abs(bound) > MAX_BOUND:
            raise PydanticCustomError(
                "chekhov_bound_size",
                "{field} {bound} [s] is beyond ±{limit} [s] (MAX_BOUND); use .inf or -.inf "
                "for no bound",
                {"field": info.field_name, "bound": show(bound), "limit": f"{MAX_BOUND:.0f}"},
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
        if self.contingent:
            self._check_contingent()
        elif self.observation is not None:
            raise PydanticCustomError(
                "chekhov_contingent",
                "observation is for contingent links only (add contingent: true, or drop "
                "observation)",
            )
        return self

    def _check_contingent(self) -> None:
        """The bounds of a contingent link: finite, ``0 ≤ min < max`` in integer ticks."""
        if not (math.isfinite(self.min) and math.isfinite(self.max)):
            raise PydanticCustomError(
                "chekhov_contingent",
                "a contingent link needs finite min and max [s] (the world picks "
                "t(to) − t(from) in [min, max]), got [{lo}, {hi}]",
                {"lo": show(self.min), "hi": show(self.max)},
            )
        if self.min < 0:
            raise PydanticCustomError(
                "chekhov_contingent",
                "a contingent link needs 0 ≤ min [s] (to after from), got min {lo}",
                {"lo": show(self.min)},
            )
        if _ticks(self.min) >= _ticks(self.max):
            raise PydanticCustomError(
                "chekhov_contingent",
                "a contingent link needs min < max [s] (at least {resolution} [s] apart), "
                "got [{lo}, {hi}]; a fixed duration is an ordinary constraint (drop "
                "contingent)",
                {
                    "lo": show(self.min),
                    "hi": show(self.max),
                    "resolution": show(1 / TICKS_PER_SECOND),
                },
            )
        seen = self.observation
        if seen is not None and seen.lead > self.min:
            raise PydanticCustomError(
                "chekhov_contingent",
                "observation lead {lead} [s] is longer than the link's min {lo} [s]: the "
                "prediction would come before '{event}' happens (needs lead ≤ min)",
                {"lead": show(seen.lead), "lo": show(self.min), "event": self.from_event},
            )
        if seen is not None and _ticks(self.min - seen.lead) >= _ticks(self.max - seen.lead):
            raise PydanticCustomError(  # max − min of a few µs, lost in the subtraction
                "chekhov_contingent",
                "a contingent link needs min < max [s] (at least {resolution} [s] apart "
                "once the observation lead is taken off), got [{lo}, {hi}]",
                {
                    "lo": show(self.min),
                    "hi": show(self.max),
                    "resolution": show(1 / TICKS_PER_SECOND),
                },
            )


def _check_offsets(value: tuple[float, float]) -> tuple[float, float]:
    lo, hi = _check_interval(value)
    if not lo <= 0.0 <= hi:
        raise PydanticCustomError(
            "chekhov_foothold_region",
            "a foothold region's offsets [{lo}, {hi}] [m] must contain 0 (the nominal landing)",
            {"lo": show(lo), "hi": show(hi)},
        )
    return value


#: The offsets [lo, hi] [m] a landing may take along one axis: lo ≤ 0 ≤ hi.
Offsets = Annotated[tuple[FiniteFloat, FiniteFloat], AfterValidator(_check_offsets)]


class FootholdRegion(_Model):
    """Where a landing may be, as offsets from its nominal point: a box in (x, y) [m]."""

    x: Offsets = Field(description="Forward offsets [lo, hi] [m], lo ≤ 0 ≤ hi.")
    y: Offsets = Field(description="Lateral offsets [lo, hi] [m] (y left), lo ≤ 0 ≤ hi.")

    def along(self, axis: str) -> tuple[float, float]:
        """Return the offsets [lo, hi] [m] along ``axis`` (``"x"`` or ``"y"``)."""
        return self.x if axis == "x" else self.y


class Foothold(_Model):
    """A landing that may be anywhere in a region around its nominal point.

    The offset is relative to where the landing before it actually was (footholds are in
    landing order); every activity of its frame (``activities[*].foothold``) runs
    translated by the sum of the offsets so far.
    """

    name: Name = Field(description="Unique foothold name.")
    landing: Name = Field(description="The event at which the swing foot is down.")
    swing: list[Name] = Field(
        min_length=1,
        max_length=2,
        description="The activities whose goal is the landing (the swing foot's "
        "horizontal channels), each finishing at `landing` on a system with an axis.",
    )
    region: FootholdRegion = Field(description="The offsets the landing may take [m].")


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
    footholds: list[Foothold] = Field(
        default_factory=list,
        max_length=MAX_EVENTS,
        description="Foothold regions, in landing order: landings the executive may move "
        'within a region (docs/walking.md, "Foothold regions"). Omitted: none.',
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
                {"value": show(value), "limit": show(MIN_CONTROL_PERIOD)},
            )
        if value > MAX_CONTROL_PERIOD:
            raise PydanticCustomError(
                "chekhov_period",
                "control period {value} [s] is too large: the maximum is {limit} [s] "
                "(MAX_CONTROL_PERIOD)",
                {"value": show(value), "limit": show(MAX_CONTROL_PERIOD)},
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

    def foothold_index(self) -> dict[str, int]:
        """Return the index of each foothold in ``footholds``."""
        return {f.name: index for index, f in enumerate(self.footholds)}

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
# Arrays the compiler reads from the models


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
