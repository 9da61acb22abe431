"""Names of the HDF5 qualitative control plan (QCP) layout, shared by writer and reader.

The layout is documented for people in ``schemas/qcp-layout.md``; this module is the one
place the code spells it. Bump :data:`FORMAT_VERSION` on any change a reader would notice.
"""

from __future__ import annotations

FORMAT = "chekhov-qcp"
FORMAT_VERSION = 1

# Root attributes.
ATTR_FORMAT = "format"
ATTR_FORMAT_VERSION = "format_version"
ATTR_PLAN_NAME = "plan_name"
ATTR_CONTROL_PERIOD = "control_period"  # [s]
ATTR_TICKS_PER_SECOND = "ticks_per_second"  # temporal arithmetic resolution [1/s]
ATTR_PLAN_SHA256 = "plan_sha256"
ATTR_COMPILER = "compiler"

# The source plan.
PLAN_SOURCE = "plan/source"  # the YAML text, exactly as read

# The temporal network.
EVENTS = "temporal/events"  # (n,) names in index order; events[0] is the plan's start
DISTANCE = "temporal/distance"  # (n, n) [s]: D[i, j] = tightest upper bound on t_j - t_i
LEADERS = "temporal/leaders"  # (n,) rigid-component leader of each event
OFFSETS = "temporal/offsets"  # (n,) [s]: t_i - t_leader(i), fixed inside a rigid component
EDGES_FROM = "temporal/edges/from"  # (m,) event index
EDGES_TO = "temporal/edges/to"  # (m,) event index
EDGES_WEIGHT = "temporal/edges/weight"  # (m,) [s]: t_to - t_from <= weight
EDGES_WEIGHT_TICKS = "temporal/edges/weight_ticks"  # (m,) the same, exact integer ticks
