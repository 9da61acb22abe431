"""Size limits of a plan, each named in the error text that enforces it."""

from __future__ import annotations

# They keep a typo (`control_period: 1e-9`, a generated plan gone wrong) from exhausting
# memory in the compiler, which builds per-tick cross sections and an O(events²) distance
# matrix.
MIN_CONTROL_PERIOD = 1e-4  # [s]
MAX_CONTROL_PERIOD = 1.0  # [s]
MAX_EVENTS = 10_000
MAX_SYSTEMS = 1_000
MAX_ACTIVITIES = 10_000
MAX_CONSTRAINTS = 100_000
MAX_VERTICES = 64  # per polygon region
MAX_PATH_CONSTRAINTS = 64  # per activity
MAX_BOUND = 1e6  # [s] largest finite temporal bound: keeps integer ticks far from overflow
MAX_SOURCE_BYTES = 64 * 2**20  # largest plan file read
MAX_NAME_LENGTH = 64
