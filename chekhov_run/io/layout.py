"""Names of the HDF5 qualitative control plan (QCP) layout, shared by writer and reader.

The layout is documented for people in ``schemas/qcp-layout.md``; this module is the one
place the code spells it. Bump :data:`FORMAT_VERSION` on any change a reader would notice.
"""

from __future__ import annotations

FORMAT = "chekhov-qcp"
FORMAT_VERSION = 6
#: HDF5 file-format versions the writer uses (``h5py.File(..., libver=LIBVER)``): version 2
#: object headers, superblock 3 and chunk indices, whose metadata HDF5 checksums.
LIBVER = ("v110", "v110")

# Filters an artifact's datasets may use: every non-empty array dataset has FLETCHER32
# (a checksum of every chunk, verified on read), the big ones also SHUFFLE and DEFLATE.
# Any other filter (szip, n-bit, scale-offset, a plugin library HDF5 would load) is refused.
FILTER_DEFLATE = "deflate"
FILTER_SHUFFLE = "shuffle"
FILTER_FLETCHER32 = "fletcher32"

# Root attributes.
ATTR_FORMAT = "format"
ATTR_FORMAT_VERSION = "format_version"
ATTR_PLAN_NAME = "plan_name"
ATTR_CONTROL_PERIOD = "control_period"  # [s]
ATTR_TICKS_PER_SECOND = "ticks_per_second"  # temporal arithmetic resolution [1/s]
ATTR_PLAN_SHA256 = "plan_sha256"
ATTR_COMPILER = "compiler"
ATTR_TUBE_METHOD = "tube_method"  # "exact" or "lp" (the paper's inner approximation)
ATTR_TUBE_KIND = "tube_kind"  # "stepwise" (viable: setpoint re-chosen every tick) or "constant"
ATTR_PLAN_MODEL_SHA256 = "plan_model_sha256"  # hex sha256 of the normalised plan (version 4)
ATTR_COMPILE_OPTIONS = "compile_options"  # JSON: method, tubes, the compiler's limits (4)

# The source plan.
PLAN_SOURCE = "plan/source"  # the YAML text, exactly as read

# The temporal network.
EVENTS = "temporal/events"  # (n,) names in index order; events[0] is the plan's start
# (n, 2) [s]: (lo, hi) of t_i - t_start, the plan start's row and column of the APSP matrix
# D (lo = -D[i, 0], hi = D[0, i]). Version 4 stored all of D (n x n); any other entry is a
# shortest path of the dispatchable graph (chekhov_run.io.artifact.QualitativeControlPlan.window).
FROM_START = "temporal/from_start"
LEADERS = "temporal/leaders"  # (n,) rigid-component leader of each event
OFFSETS = "temporal/offsets"  # (n,) [s]: t_i - t_leader(i), fixed inside a rigid component
EDGES_FROM = "temporal/edges/from"  # (m,) event index
EDGES_TO = "temporal/edges/to"  # (m,) event index
EDGES_WEIGHT = "temporal/edges/weight"  # (m,) [s]: t_to - t_from <= weight
EDGES_WEIGHT_TICKS = "temporal/edges/weight_ticks"  # (m,) the same, exact integer ticks

# Contingent links and the dynamically controllable network: only in the files of plans
# with contingent links (a file without this group has none, so other files are as before).
CONTINGENT = "temporal/contingent"
# The DC network's events: temporal/events, then one "<event> (predicted)" per link
# observed early; the indices below (except links/from, links/to, waits/waiter) are into it.
CONT_EVENTS = "temporal/contingent/events"  # (n + p,) str
CONT_LINK_CONSTRAINT = "temporal/contingent/links/constraint"  # (k,) the plan constraint
CONT_LINK_FROM = "temporal/contingent/links/from"  # (k,) activation event (temporal/events)
CONT_LINK_TO = "temporal/contingent/links/to"  # (k,) contingent event (temporal/events)
CONT_LINK_MIN = "temporal/contingent/links/min"  # (k,) [s] shortest duration
CONT_LINK_MAX = "temporal/contingent/links/max"  # (k,) [s] longest duration
CONT_LINK_MIN_TICKS = "temporal/contingent/links/min_ticks"  # (k,) the same, integer ticks
CONT_LINK_MAX_TICKS = "temporal/contingent/links/max_ticks"  # (k,) the same, integer ticks
CONT_LINK_LEAD = "temporal/contingent/links/lead"  # (k,) [s] prediction lead, NaN: none
CONT_LINK_ACCURACY = "temporal/contingent/links/accuracy"  # (k,) [s] its accuracy, NaN: none
CONT_LINK_PREDICTION = "temporal/contingent/links/prediction"  # (k,) its prediction event, -1
CONT_WAIT_WAITER = "temporal/contingent/waits/waiter"  # (w,) the waiting event (temporal/events)
CONT_WAIT_ANCHOR = "temporal/contingent/waits/anchor"  # (w,) the event the wait counts from
CONT_WAIT_RELEASE = "temporal/contingent/waits/release"  # (w,) contingent event ending it
CONT_WAIT_LINK = "temporal/contingent/waits/link"  # (w,) row of links/ it comes from
CONT_WAIT_DELAY = "temporal/contingent/waits/delay"  # (w,) [s] after the anchor
CONT_WAIT_DELAY_TICKS = "temporal/contingent/waits/delay_ticks"  # (w,) the same, integer ticks
CONT_EDGES_FROM = "temporal/contingent/edges/from"  # (q,) DC network edge source
CONT_EDGES_TO = "temporal/contingent/edges/to"  # (q,) edge target
CONT_EDGES_WEIGHT = "temporal/contingent/edges/weight"  # (q,) [s]: t_to - t_from <= weight
CONT_EDGES_WEIGHT_TICKS = "temporal/contingent/edges/weight_ticks"  # (q,) the same, ticks

# Activities: one table, a row per activity in plan order, a dataset per column (version 4
# had one group per activity). Ragged columns are a values dataset plus (A + 1,) offsets:
# activity a's rows are values[offsets[a]:offsets[a + 1]].
ACTIVITIES = "activities"
ACT_NAME = "activities/name"  # (A,) text
ACT_SYSTEM = "activities/system"  # (A,) text
ACT_START = "activities/start"  # (A,) text: event name
ACT_FINISH = "activities/finish"  # (A,) text: event name
ACT_PREDECESSOR = "activities/predecessor"  # (A,) text: activity name, "" for none
ACT_SUCCESSOR = "activities/successor"  # (A,) text: activity name, "" for none
ACT_NOTE = "activities/note"  # (A,) text: what was done with the durations, "" for nothing
ACT_KP = "activities/kp"  # (A,) [1/s²]
ACT_KD = "activities/kd"  # (A,) [1/s]
ACT_Y_SET_LIMITS = "activities/y_set_limits"  # (A, 2)
ACT_YD_SET_LIMITS = "activities/yd_set_limits"  # (A, 2)
ACT_V_LIMITS = "activities/v_limits"  # (A, 2) of v = kp y_set + kd yd_set
ACT_PLAN_WINDOW = "activities/plan_window"  # (A, 2) [s] finish - start, the plan's constraints
ACT_DYNAMICS_WINDOW = "activities/dynamics_window"  # (A, 2) [s] span of the allowed durations
ACT_KEPT_WINDOW = "activities/kept_window"  # (A, 2) [s] the interval added to the network
ACT_CONTROLLABLE_WINDOW = "activities/controllable_window"  # (A, 2) [s] after propagating
ACT_JOINT_WINDOW = "activities/joint_window"  # (A, 2) [s] t(successor's finish) - t(start)
# (A, 2) [s]: the network's (lo, hi) of t(successor's finish) - t(finish), NaN: no successor
ACT_SUCCESSOR_WINDOW = "activities/successor_window"
ACT_GOAL_VERTICES = "activities/goal_vertices"  # (g, 2) the plan's goal regions, CCW
ACT_GOAL_OFFSETS = "activities/goal_offsets"  # (A + 1,)
ACT_INIT_VERTICES = "activities/init_vertices"  # (i, 2) the start regions Theorem 1 used
ACT_INIT_OFFSETS = "activities/init_offsets"  # (A + 1,): an empty range is "none"
ACT_STEP_OFFSETS = "activities/step_offsets"  # (A + 1,): activity a has K_a + 1 steps
ACT_DURATIONS = "activities/durations"  # (sum (K + 1),) [s] remaining durations k Δ
ACT_ALLOWED = "activities/allowed"  # (sum (K + 1),) uint8: the dynamics allow this duration
# Tubes are stored once per shape (``shapes/0000``, …): an activity's tubes are its shape's
# moved by (shift, 0) — goals, sections; its setpoint limits are the shape's owner's plus
# shift (the compiler reuses tubes by exact translation: chekhov_compile.flowtubes.section_cache).
ACT_SHAPE = "activities/shape"  # (A,) int64 index of its shape
ACT_SHIFT = "activities/shift"  # (A,) [m] the translation δ along the position axis
# Foothold regions (version 6; docs/walking.md, "Foothold regions"). Every activity has a
# row; a plan without footholds has F = 0 and -1 everywhere.
ACT_AXIS = "activities/axis"  # (A,) int8: its system's axis, 0 = x, 1 = y, -1 = none
ACT_FOOTHOLD = "activities/foothold"  # (A,) int64: its frame, row of footholds/, -1 = none
# (A,) int64: j when its goal was widened by landing j's region (the single supports
# before it and its swings), else -1
ACT_REGION_OF = "activities/region_of"
# (A,) int64: for those activities, the shape of the nominal tube (towards the un-widened
# goal; its shift is the activity's shift), else -1. ``shape`` is the region tube.
ACT_NOMINAL_SHAPE = "activities/nominal_shape"
FOOTHOLDS = "footholds"
FOOTHOLD_NAME = "footholds/name"  # (F,) text
FOOTHOLD_LANDING = "footholds/landing"  # (F,) text: the landing event's name
# (F, 2, 2) [m]: [[x_lo, x_hi], [y_lo, y_hi]] offsets of the landing, as compiled (after
# any shrink); region_asked: as the plan asked
FOOTHOLD_REGION = "footholds/region"
FOOTHOLD_REGION_ASKED = "footholds/region_asked"
FOOTHOLD_NOMINAL = "footholds/nominal"  # (F, 2) [m]: nominal landing (x, y) of the sole centre
FOOTHOLD_SWING = "footholds/swing"  # (F,) text: its swing activities' names joined by ","
FOOTHOLD_NOTE = "footholds/note"  # (F,) text: what was shrunk and why, "" for nothing
SHAPES = "shapes"
SHAPE_AREA_LOSS = "area_loss"  # (T,) largest share of a section's area simplification removed
TUBE_GOAL_VERTICES = "goal_vertices"  # (g, 2) every tube's goal, CCW, ragged
TUBE_GOAL_OFFSETS = "goal_offsets"  # (T + 1,)
TUBE_SECTION_VERTICES = "section_vertices"  # (m, 2) every cross section, CCW
TUBE_SECTION_OFFSETS = "section_offsets"  # (T (K + 1) + 1,): tube t, step k at t(K+1)+k
TUBE_SERVES = "serves"  # (p, 3) int64 rows (tube, successor tube, successor step)
