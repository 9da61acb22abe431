"""The qualitative state plan (QSP) users write: models, loading and validation.

The modules, in the order a plan file goes through them: :mod:`.yaml_source` (safe YAML
with the position of every node), :mod:`.models` (the pydantic models, with
:mod:`.convex` for polygon regions and :mod:`.limits` for sizes), :mod:`.references`
(names and references), :mod:`.messages` (pydantic errors in our words, via
:mod:`.text`), :mod:`.causes` (one likely cause said before the many problems it
explains) and :mod:`.loading` (file → :class:`PlanDocument`). :mod:`.writing` goes the other way, a
model (and its comments) → YAML text, for the plans the generators build
(:mod:`chekhov_compile.gait`, :mod:`chekhov_compile.kick`). :mod:`.schema` writes
the JSON Schema (``python -m chekhov_compile.plan.schema OUTPUT.json``).
"""

from chekhov_compile.plan.limits import (
    MAX_ACTIVITIES,
    MAX_BOUND,
    MAX_CONSTRAINTS,
    MAX_CONTROL_PERIOD,
    MAX_EVENTS,
    MAX_PATH_CONSTRAINTS,
    MAX_SOURCE_BYTES,
    MAX_SYSTEMS,
    MAX_VERTICES,
    MIN_CONTROL_PERIOD,
)
from chekhov_compile.plan.loading import PlanDocument, load_plan, parse_plan
from chekhov_compile.plan.models import (
    Activity,
    BoxRegion,
    Constraint,
    Foothold,
    FootholdRegion,
    Name,
    Observation,
    PathConstraint,
    Plan,
    PolygonRegion,
    Region,
    SetpointLimits,
    System,
    path_constraint_rows,
    region_vertices,
    setpoint_bounds,
)
from chekhov_compile.plan.references import reference_problems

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
    "Foothold",
    "FootholdRegion",
    "Name",
    "Observation",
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
