"""The activities of a plan file: one table, and tube shapes read on first use.

An activity's tubes are one of the file's tube *shapes* moved by ``(shift, 0)``
(``chekhov_run.io.layout``: the compiler stores each distinct shape once). The table —
names, events, gains, limits, windows, goals, durations — is read whole at load; the
shapes through :class:`ShapeStore`, which reads a shape's group when an activity first
needs it and keeps the most recently used ones (a bounded cache), so that a thousand-step
walk holds only the tubes of the steps it is in. ``load`` reads and checks every shape
once (a damaged file is refused before a run starts), keeping what fits the cache.
"""

from __future__ import annotations

import functools
import math
import os
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from chekhov_run.exceptions import ArtifactError
from chekhov_run.io import layout

if TYPE_CHECKING:
    import h5py

__all__ = ["ActivityPlan", "ShapeStore", "TubeShape", "Tubes", "read_activities"]

#: Shapes kept in memory (a walk has a few dozen: every one of a long walk's steps is a
#: translate of a few).
SHAPE_CAPACITY = 128
#: Activities whose translated tubes are kept (a ten-step walk has 72 activities).
TUBE_CAPACITY = 256


@dataclass(frozen=True, eq=False)
class TubeShape:
    """One stored tube shape, as read: every tube's goal, sections and fan-out rows.

    Attributes:
        goal_vertices: (g, 2) every tube's goal, one after the other.
        goal_offsets: (T + 1,) where each goal starts.
        section_vertices: (m, 2) every cross section, row-major over (tube, step).
        section_offsets: (T (K + 1) + 1,) where each section starts.
        serves: (p, 3) rows (tube, successor tube, successor step).
        area_loss: (T,) per tube.
    """

    goal_vertices: np.ndarray
    goal_offsets: np.ndarray
    section_vertices: np.ndarray
    section_offsets: np.ndarray
    serves: np.ndarray
    area_loss: np.ndarray

    @property
    def n_tubes(self) -> int:
        """Number of tubes."""
        return len(self.goal_offsets) - 1


@dataclass(frozen=True, eq=False)
class Tubes:
    """One activity's tubes: its shape moved by ``(shift, 0)``, read-only arrays.

    The goals are moved at once (a few small polygons); the section vertices only when
    first asked for (a copy of the shape's, up to megabytes): the dispatcher reads the
    shape's H-forms and moves those, and needs the goals alone.

    Attributes:
        shape: the stored shape.
        shift: δ [m].
        goals: per tube, its goal (k, 2).
    """

    shape: TubeShape
    shift: float
    goals: list[np.ndarray]

    @property
    def serves(self) -> np.ndarray:
        """(p, 3) the fan-out rows (translation-free)."""
        return self.shape.serves

    @property
    def offsets(self) -> np.ndarray:
        """(T (K + 1) + 1,) where each section starts."""
        return self.shape.section_offsets

    @property
    def area_loss(self) -> np.ndarray:
        """(T,)."""
        return self.shape.area_loss

    @functools.cached_property
    def vertices(self) -> np.ndarray:
        """(m, 2) every cross section's vertices, moved."""
        if self.shift == 0.0:
            return self.shape.section_vertices
        moved = self.shape.section_vertices.copy()
        moved[:, 0] += self.shift
        return _frozen(moved)


def _frozen(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


class ShapeStore:
    """The tube shapes of one plan file, read on first use; the recently used ones kept.

    A shape is read (a partial read: its group only) when an activity needs it and none
    of the last :data:`SHAPE_CAPACITY` used is it; an activity's translated tubes
    (``vertices + (shift, 0)``) are kept for the last :data:`TUBE_CAPACITY` activities.
    A read checks that the file is still the one loaded (size, modification time).

    Args:
        path: the plan file.
        n_steps: per shape, its K (every activity of a shape has K + 1 steps).
    """

    def __init__(self, path: Path, n_steps: dict[int, int]) -> None:
        self.path = path
        self._n_steps = n_steps
        self._n_tubes: dict[int, int] = {}
        self._identity = _identity(path)
        self._shapes: OrderedDict[int, TubeShape] = OrderedDict()
        self._tubes: OrderedDict[tuple[int, float], Tubes] = OrderedDict()
        self.reads = 0  # shape groups read from the file

    @property
    def n_shapes(self) -> int:
        """Number of shapes in the file."""
        return len(self._n_steps)

    def n_tubes(self, shape: int) -> int:
        """Number of tubes of ``shape``."""
        return self._n_tubes[shape]

    def keep(self, index: int, shape: TubeShape) -> None:
        """Hold ``shape`` (just read) as the most recently used."""
        self._n_tubes[index] = shape.n_tubes
        self._shapes[index] = shape
        self._shapes.move_to_end(index)
        while len(self._shapes) > SHAPE_CAPACITY:
            self._shapes.popitem(last=False)

    def shape(self, index: int) -> TubeShape:
        """Return shape ``index``, reading it from the file unless held."""
        found = self._shapes.get(index)
        if found is not None:
            self._shapes.move_to_end(index)
            return found
        if _identity(self.path) != self._identity:
            raise ArtifactError(
                f"{self.path}: the plan file changed on disk since it was loaded; load it again"
            )
        import h5py

        with h5py.File(self.path, "r") as f:
            shape = read_shape(self.path, f, index, self._n_steps[index])
        self.reads += 1
        self.keep(index, shape)
        return shape

    def tubes(self, index: int, shift: float) -> Tubes:
        """Return shape ``index`` moved by ``(shift, 0)``."""
        key = (index, shift)
        found = self._tubes.get(key)
        if found is not None:
            self._tubes.move_to_end(key)
            return found
        shape = self.shape(index)
        goals = _ragged(shape.goal_vertices, shape.goal_offsets)
        for goal in goals:
            goal[:, 0] += shift
        tubes = Tubes(shape=shape, shift=shift, goals=[_frozen(g) for g in goals])
        self._tubes[key] = tubes
        while len(self._tubes) > TUBE_CAPACITY:
            self._tubes.popitem(last=False)
        return tubes


def _identity(path: Path) -> tuple[int, int, int]:
    status = os.stat(path)
    return status.st_ino, status.st_size, status.st_mtime_ns


def _ragged(vertices: np.ndarray, offsets: np.ndarray) -> list[np.ndarray]:
    return [vertices[offsets[i] : offsets[i + 1]].copy() for i in range(len(offsets) - 1)]


def read_shape(
    path: Path,
    f: h5py.File,
    index: int,
    n_steps: int,
    verified: Mapping[str, np.ndarray] | None = None,
) -> TubeShape:
    """Read and check shape ``index`` of ``f`` (every activity of it has ``n_steps`` + 1 steps).

    ``verified`` holds datasets already read (and their checksums verified) by name.

    Raises:
        ArtifactError: the shape is missing, damaged or inconsistent (named).
    """
    name = f"{layout.SHAPES}/{index:04d}"

    def data(key: str, dtype: type) -> np.ndarray:
        found = None if verified is None else verified.get(f"{name}/{key}")
        return np.array(f[f"{name}/{key}"] if found is None else found, dtype=dtype)

    try:
        shape = TubeShape(
            goal_vertices=data(layout.TUBE_GOAL_VERTICES, np.float64),
            goal_offsets=data(layout.TUBE_GOAL_OFFSETS, np.int64),
            section_vertices=data(layout.TUBE_SECTION_VERTICES, np.float64),
            section_offsets=data(layout.TUBE_SECTION_OFFSETS, np.int64),
            serves=data(layout.TUBE_SERVES, np.int64),
            area_loss=data(layout.SHAPE_AREA_LOSS, np.float64),
        )
    except (KeyError, OSError, ValueError, TypeError) as exc:
        raise ArtifactError(f"{path}: damaged plan file: shape {name}: {exc}") from exc
    for key, vertices in (
        (layout.TUBE_GOAL_VERTICES, shape.goal_vertices),
        (layout.TUBE_SECTION_VERTICES, shape.section_vertices),
    ):
        if vertices.ndim != 2 or vertices.shape[1] != 2:
            raise ArtifactError(
                f"{path}: damaged plan file: shape {name}: {key} has shape "
                f"{vertices.shape}, not (k, 2) vertices"
            )
        if not np.isfinite(vertices).all():
            raise ArtifactError(
                f"{path}: damaged plan file: shape {name}: {key} is a vertex array with "
                "NaN or infinite values, not finite"
            )
    if shape.serves.ndim != 2 or shape.serves.shape[1] != 3:
        raise ArtifactError(
            f"{path}: damaged plan file: shape {name}: {layout.TUBE_SERVES} has shape "
            f"{shape.serves.shape}, not (p, 3) rows"
        )
    if shape.area_loss.ndim != 1:
        raise ArtifactError(
            f"{path}: damaged plan file: shape {name}: {layout.SHAPE_AREA_LOSS} has shape "
            f"{shape.area_loss.shape}, not one value per tube"
        )
    if not np.isfinite(shape.area_loss).all():
        raise ArtifactError(
            f"{path}: damaged plan file: shape {name}: {layout.SHAPE_AREA_LOSS} is "
            f"{shape.area_loss.tolist()}, not finite"
        )
    n_tubes = shape.n_tubes
    go, so, serves = shape.goal_offsets, shape.section_offsets, shape.serves

    def damaged(what: str) -> ArtifactError:
        return ArtifactError(f"{path}: damaged plan file: shape {name}: {what}")

    if go.ndim != 1 or n_tubes < 1 or go[0] != 0 or go[-1] != len(shape.goal_vertices):
        raise damaged(f"{layout.TUBE_GOAL_OFFSETS} are not offsets into its goal vertices")
    if np.any(np.diff(go) < 0):
        raise damaged(f"{layout.TUBE_GOAL_OFFSETS} are not ascending")
    if len(shape.area_loss) != n_tubes:
        raise damaged(
            f"{layout.SHAPE_AREA_LOSS} has {len(shape.area_loss)} values for {n_tubes} tubes"
        )
    if so.ndim != 1 or len(so) != n_tubes * (n_steps + 1) + 1:
        raise damaged(
            f"{layout.TUBE_SECTION_OFFSETS} has {so.shape} entries, not the "
            f"{n_tubes * (n_steps + 1) + 1} of {n_tubes} tube(s) of {n_steps + 1} steps"
        )
    if so[0] != 0 or so[-1] != len(shape.section_vertices) or np.any(np.diff(so) < 0):
        raise damaged(
            f"{layout.TUBE_SECTION_OFFSETS} are not ascending offsets from 0 to the "
            f"{len(shape.section_vertices)} section vertices"
        )
    if len(serves) and (serves.min() < 0 or serves[:, 0].max() >= n_tubes):
        raise damaged(f"{layout.TUBE_SERVES} names a tube the shape does not have")
    for array in (
        shape.goal_vertices,
        shape.goal_offsets,
        shape.section_vertices,
        shape.section_offsets,
        shape.serves,
        shape.area_loss,
    ):
        _frozen(array)
    return shape


@dataclass(frozen=True, eq=False)
class ActivityPlan:
    """One activity of a compiled plan: its flow tubes and duration windows.

    Cross section ``k`` of tube ``t`` is the set of states from which the tube's goal can be
    reached in exactly ``k`` control periods: with setpoints re-chosen every period
    (``tube_kind`` "stepwise", the viable sections) or with one constant setpoint
    ("constant", the paper's); tube 0 is the only tube unless the activity fans out over
    its successor's durations.

    Attributes:
        name: the activity's name.
        system: the SISO system it drives.
        start: its start event.
        finish: its finish event.
        predecessor: the activity before it on the same system, or None.
        successor: the activity after it on the same system, or None.
        kp: position gain [1/s²].
        kd: velocity gain [1/s].
        y_set_limits: (lo, hi) of the position setpoint.
        yd_set_limits: (lo, hi) of the velocity setpoint.
        v_limits: (lo, hi) of v = kp·y_set + kd·yd_set.
        control_period: Δ [s].
        plan_window: (lo, hi) [s] of t(finish) − t(start) from the plan's own constraints.
        dynamics_window: (lo, hi) [s] spanned by the durations the dynamics allow
            (NaN when none is known).
        kept_window: (lo, hi) [s] the interval added to the temporal network.
        controllable_window: (lo, hi) [s] of t(finish) − t(start) once the dynamics'
            constraints are added and the whole network is propagated again.
        note: what the compiler did when the allowed durations were not one interval, or
            cut to keep the pairs with its neighbours controllable.
        joint_window: (lo, hi) [s] the bounds the dynamics put on t(successor's finish) −
            t(start), this activity and its successor together (NaN: none needed).
        goal: (k, 2) the plan's goal region, counter-clockwise.
        init: (k, 2) the start region the controllability used, or None.
        durations: (K + 1,) [s] remaining durations k·Δ of the cross sections.
        allowed: (K + 1,) bool, the total durations the dynamics allow.
        successor_window: (lo, hi) [s] of t(successor's finish) − t(finish) in the
            compiled network (NaN without a successor).
        shape: the index of its tube shape in the file (``shapes/``).
        shift: δ [m]: its tubes are the shape's moved by ``(δ, 0)``.
        tube_kind: "stepwise" or "constant", as the plan's.
        axis: the position axis its system moves along with a landing, 0 (x) or 1 (y);
            -1: none (it never moves, e.g. a swing height).
        foothold: its foothold frame, the index of the landing it depends on in
            ``QualitativeControlPlan.footholds`` (-1: frame 0, none): it runs translated
            by that landing's offset along its axis.
        region_of: the landing whose region widened its goal (the single support before
            it and its swings), -1: none. Its tubes (``shape``) reach the goal ⊕ region.
        nominal_shape: for ``region_of`` activities the shape of the nominal tube
            (towards the un-widened goal, moved by ``shift`` too), else -1.

    Its tubes (:attr:`tube_goals`, :attr:`serves`, :meth:`section`, :attr:`area_loss`)
    are read from the file's shape on first use and kept in a bounded cache
    (:class:`ShapeStore`): a long plan holds only the tubes it is using.
    """

    name: str
    system: str
    start: str
    finish: str
    predecessor: str | None
    successor: str | None
    kp: float
    kd: float
    y_set_limits: tuple[float, float]
    yd_set_limits: tuple[float, float]
    v_limits: tuple[float, float]
    control_period: float
    plan_window: tuple[float, float]
    dynamics_window: tuple[float, float]
    kept_window: tuple[float, float]
    controllable_window: tuple[float, float]
    note: str | None
    joint_window: tuple[float, float]
    goal: np.ndarray
    init: np.ndarray | None
    durations: np.ndarray
    allowed: np.ndarray
    successor_window: tuple[float, float]
    shape: int
    shift: float
    store: ShapeStore = field(repr=False)
    tube_kind: str = "stepwise"
    axis: int = -1
    foothold: int = -1
    region_of: int = -1
    nominal_shape: int = -1

    def _tubes(self) -> Tubes:
        return self.store.tubes(self.shape, self.shift)

    @property
    def nominal_tube_goals(self) -> list[np.ndarray]:
        """Per nominal tube, its goal (k, 2) (the un-widened goal; ``region_of`` only).

        Raises:
            ValueError: the activity has no nominal tube (``nominal_shape`` is -1).
        """
        if self.nominal_shape < 0:
            raise ValueError(f"activity {self.name} has no nominal tube (its goal is not widened)")
        return self.store.tubes(self.nominal_shape, self.shift).goals

    @property
    def tube_goals(self) -> list[np.ndarray]:
        """Per tube, its goal polygon (k, 2), counter-clockwise."""
        return self._tubes().goals

    @property
    def serves(self) -> np.ndarray:
        """(p, 3) fan-out rows (tube, successor tube, successor step).

        Ending in that tube's goal lets the successor's tube finish after step·Δ.
        """
        return self.store.shape(self.shape).serves

    @property
    def area_loss(self) -> np.ndarray:
        """(T,) per tube, the largest share of a section's area simplification removed.

        The compiler's inward simplification of stepwise sections; 0 for constant ones.
        """
        return self.store.shape(self.shape).area_loss

    @property
    def n_tubes(self) -> int:
        """Number of flow tubes (fan-out goals)."""
        return self.store.n_tubes(self.shape)

    @property
    def n_steps(self) -> int:
        """K: the longest remaining duration is K·Δ."""
        return len(self.durations) - 1

    def step(self, remaining: float) -> int:
        """Return k such that ``remaining`` = k·Δ.

        Raises:
            ValueError: ``remaining`` is not a multiple of Δ (to 1 µs) or outside [0, K·Δ].
        """
        k = int(round(remaining / self.control_period))
        if abs(k * self.control_period - remaining) > 1e-6 or not 0 <= k <= self.n_steps:
            raise ValueError(
                f"activity {self.name}: remaining time {remaining:g} s is not a multiple of "
                f"the control period {self.control_period:g} s in [0, "
                f"{self.n_steps * self.control_period:g}] s"
            )
        return k

    def tube_for(self, successor_duration: float | None = None) -> int:
        """Return the tube that serves the successor's duration ``successor_duration`` [s].

        Raises:
            ValueError: the activity fans out and no duration is given, or the duration
                is served by no tube (or by several, from different successor tubes).
        """
        if self.n_tubes == 1:
            return 0
        if successor_duration is None:
            raise ValueError(
                f"activity {self.name} has {self.n_tubes} tubes, one per duration of its "
                f"successor {self.successor}; give successor_duration"
            )
        j = int(round(successor_duration / self.control_period))
        rows = self.serves[self.serves[:, 2] == j] if self.serves.size else self.serves
        tubes = sorted(set(rows[:, 0].tolist())) if len(rows) else []
        if abs(j * self.control_period - successor_duration) > 1e-6 or not tubes:
            served = sorted(set(self.serves[:, 2].tolist()))
            lo, hi = served[0] * self.control_period, served[-1] * self.control_period
            raise ValueError(
                f"activity {self.name}: no tube serves the successor duration "
                f"{successor_duration:g} s; the successor {self.successor} may take "
                f"durations in [{lo:g}, {hi:g}] s (multiples of {self.control_period:g} s)"
            )
        if len(tubes) > 1:
            raise ValueError(
                f"activity {self.name}: successor duration {successor_duration:g} s is "
                f"served by tubes {tubes}, one per tube of {self.successor}; choose one"
            )
        return int(tubes[0])

    def packed_sections(self) -> tuple[np.ndarray, np.ndarray]:
        """Return every cross section as read-only (vertices (m, 2), offsets (T·(K+1)+1,)).

        Section ``(tube, step)`` is ``vertices[offsets[i]:offsets[i + 1]]`` with
        ``i = tube·(K + 1) + step``: the layout of the file, for vectorised readers.
        """
        tubes = self._tubes()
        return tubes.vertices, tubes.offsets

    def section(self, tube: int, step: int) -> np.ndarray:
        """Return the cross section of ``tube`` at ``step`` control periods left, (k, 2).

        Raises:
            IndexError: ``tube`` or ``step`` is out of range.
        """
        if not 0 <= tube < self.n_tubes or not 0 <= step <= self.n_steps:
            raise IndexError(
                f"activity {self.name}: no section for tube {tube}, step {step}; it has "
                f"{self.n_tubes} tube(s) and steps 0..{self.n_steps}"
            )
        index = tube * (self.n_steps + 1) + step
        tubes = self._tubes()
        return tubes.vertices[tubes.offsets[index] : tubes.offsets[index + 1]].copy()

    def cross_section(
        self, remaining: float, successor_duration: float | None = None
    ) -> np.ndarray:
        """Return the cross section for ``remaining`` seconds left, counter-clockwise (k, 2).

        Args:
            remaining: time left to the finish [s], a multiple of the control period.
            successor_duration: the successor's duration [s], when the activity fans out.

        Returns:
            The polygon's vertices (empty (0, 2) when no state can make it).
        """
        return self.section(self.tube_for(successor_duration), self.step(remaining))

    def tube_goal(self, successor_duration: float | None = None) -> np.ndarray:
        """Return the goal polygon of the tube serving ``successor_duration`` (k, 2)."""
        return self.tube_goals[self.tube_for(successor_duration)].copy()


def _check_numbers(path: Path, activity: ActivityPlan) -> None:
    """Refuse an activity's non-finite gains, limits, vertices or windows, naming the field.

    Every number must be finite but: ``plan_window``'s lower bound may be ``-inf`` (a plan
    constraint's ``min: -.inf``); ``dynamics_window`` and ``joint_window`` may be NaN in
    both bounds (none known, none needed). No upper bound may be infinite: the compiler
    refuses an activity without a finite longest duration.
    """

    def refuse(name: str, value: object) -> ArtifactError:
        return ArtifactError(
            f"{path}: damaged plan file: activity {activity.name!r}: {name} is {value}, not finite"
        )

    scalars = {"kp": activity.kp, "kd": activity.kd}
    for name, number in scalars.items():
        if not math.isfinite(number):
            raise refuse(name, number)
    pairs = {
        layout.ACT_Y_SET_LIMITS: activity.y_set_limits,
        layout.ACT_YD_SET_LIMITS: activity.yd_set_limits,
        layout.ACT_V_LIMITS: activity.v_limits,
        layout.ACT_KEPT_WINDOW: activity.kept_window,
        layout.ACT_CONTROLLABLE_WINDOW: activity.controllable_window,
    }
    for name, (lo, hi) in pairs.items():
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise refuse(name, f"[{lo}, {hi}]")
    lo, hi = activity.plan_window
    if math.isnan(lo) or lo == math.inf or not math.isfinite(hi):
        raise refuse(layout.ACT_PLAN_WINDOW, f"[{lo}, {hi}]")
    for name, (lo, hi) in {
        layout.ACT_DYNAMICS_WINDOW: activity.dynamics_window,
        layout.ACT_JOINT_WINDOW: activity.joint_window,
    }.items():
        if not (math.isnan(lo) and math.isnan(hi)) and not (
            math.isfinite(lo) and math.isfinite(hi)
        ):
            raise refuse(name, f"[{lo}, {hi}] (finite, or NaN for none)")
    polygons = {
        layout.ACT_GOAL_VERTICES: activity.goal,
        layout.ACT_INIT_VERTICES: activity.init,
    }
    for name, vertices in polygons.items():
        if vertices is None:
            continue
        if vertices.ndim != 2 or vertices.shape[1] != 2:
            raise ArtifactError(
                f"{path}: damaged plan file: activity {activity.name!r}: {name} has shape "
                f"{vertices.shape}, not (k, 2) vertices"
            )
        if not np.isfinite(vertices).all():
            raise refuse(name, "a vertex array with NaN or infinite values")


class _Table:
    """The activity table's columns: from what ``verify_checksums`` read, else the file."""

    def __init__(self, f: h5py.File, verified: Mapping[str, np.ndarray] | None) -> None:
        self.f, self.verified = f, verified or {}

    def array(self, name: str, dtype: type) -> np.ndarray:
        found = self.verified.get(name)
        if found is None:
            return np.array(self.f[name], dtype=dtype)
        return np.asarray(found, dtype=dtype)

    def texts(self, name: str) -> list[str]:
        found = self.verified.get(name)
        if found is None:
            return [str(v) for v in self.f[name].asstr()[:]]
        return [bytes(v).decode() for v in found.tolist()]


def _floats(table: _Table, name: str, n: int, width: int = 0) -> np.ndarray:
    array = table.array(name, np.float64)
    expected = (n, width) if width else (n,)
    if array.shape != expected:
        raise ValueError(f"{name} has shape {array.shape}, expected {expected}")
    return array


def _vertices(table: _Table, name: str) -> np.ndarray:
    array = table.array(name, np.float64)
    if array.ndim != 2 or array.shape[1] != 2:
        raise ValueError(f"{name} has shape {array.shape}, not (k, 2) vertices")
    return array


def _offsets(table: _Table, name: str, n: int, total: int) -> np.ndarray:
    offsets = table.array(name, np.int64)
    if (
        offsets.shape != (n + 1,)
        or offsets[0] != 0
        or offsets[-1] != total
        or np.any(np.diff(offsets) < 0)
    ):
        raise ValueError(f"{name} are not {n + 1} ascending offsets from 0 to {total}")
    return offsets


def _pairs(array: np.ndarray) -> list[tuple[float, float]]:
    return [(float(lo), float(hi)) for lo, hi in array.tolist()]


#: The foothold columns of the activity table (format 6), each -1 where it does not apply.
REGION_COLUMNS = (
    layout.ACT_AXIS,
    layout.ACT_FOOTHOLD,
    layout.ACT_REGION_OF,
    layout.ACT_NOMINAL_SHAPE,
)


def _region_columns(table: _Table, n: int, n_shapes: int) -> dict[str, np.ndarray]:
    """Read the foothold columns: ``axis``, ``foothold``, ``region_of``, ``nominal_shape``.

    Every format-6 file has them (-1 everywhere for a plan without footholds). The ranges
    of ``foothold`` and ``region_of`` (rows of ``footholds/``) are checked by the reader
    of that table (:func:`chekhov_run.io.footholds.read_footholds`).

    Raises:
        KeyError: a column is missing.
        ValueError: a column of the wrong shape, an axis other than -1, 0, 1, a nominal
            shape the file does not have, or a widened goal without its nominal tube or
            axis (whether the columns agree with the plan is ``qsp-compile check``'s).
    """
    columns = {key: table.array(key, np.int64) for key in REGION_COLUMNS}
    for key, column in columns.items():
        if column.shape != (n,):
            raise ValueError(f"{key} has shape {column.shape}, expected ({n},)")
        if n and column.min() < -1:
            raise ValueError(f"{key} holds {int(column.min())}, below -1")
    axis, region_of = columns[layout.ACT_AXIS], columns[layout.ACT_REGION_OF]
    nominal = columns[layout.ACT_NOMINAL_SHAPE]
    if n and axis.max() > 1:
        raise ValueError(f"{layout.ACT_AXIS} holds {int(axis.max())}: an axis is -1, 0 or 1")
    if n and nominal.max() >= n_shapes:
        raise ValueError(f"{layout.ACT_NOMINAL_SHAPE} names a shape the file does not have")
    widened = region_of >= 0
    if np.any(widened & ((nominal < 0) | (axis < 0))):
        raise ValueError(
            f"an activity with a {layout.ACT_REGION_OF} needs a {layout.ACT_NOMINAL_SHAPE} "
            f"and an {layout.ACT_AXIS}"
        )
    return columns


def read_activities(
    path: Path,
    f: h5py.File,
    control_period: float,
    events: list[str],
    tube_kind: str,
    verified: Mapping[str, np.ndarray] | None = None,
) -> dict[str, ActivityPlan]:
    """Read the activity table of ``f`` and check every shape once (keeping what fits).

    ``verified`` holds the datasets already read (checksums verified) by name.

    Raises:
        ArtifactError: a column or a shape is missing, damaged or inconsistent (named).
    """
    if layout.ACTIVITIES not in f:
        return {}
    table = _Table(f, verified)
    try:
        names = table.texts(layout.ACT_NAME)
        n = len(names)
        columns = {
            key: table.texts(key)
            for key in (
                layout.ACT_SYSTEM,
                layout.ACT_START,
                layout.ACT_FINISH,
                layout.ACT_PREDECESSOR,
                layout.ACT_SUCCESSOR,
                layout.ACT_NOTE,
            )
        }
        for key, values in columns.items():
            if len(values) != n:
                raise ValueError(f"{key} has {len(values)} rows, expected {n}")
        kp = _floats(table, layout.ACT_KP, n)
        kd = _floats(table, layout.ACT_KD, n)
        windows = {
            key: _floats(table, key, n, 2)
            for key in (
                layout.ACT_Y_SET_LIMITS,
                layout.ACT_YD_SET_LIMITS,
                layout.ACT_V_LIMITS,
                layout.ACT_PLAN_WINDOW,
                layout.ACT_DYNAMICS_WINDOW,
                layout.ACT_KEPT_WINDOW,
                layout.ACT_CONTROLLABLE_WINDOW,
                layout.ACT_JOINT_WINDOW,
                layout.ACT_SUCCESSOR_WINDOW,
            )
        }
        goal_vertices = _vertices(table, layout.ACT_GOAL_VERTICES)
        goal_offsets = _offsets(table, layout.ACT_GOAL_OFFSETS, n, len(goal_vertices))
        init_vertices = _vertices(table, layout.ACT_INIT_VERTICES)
        init_offsets = _offsets(table, layout.ACT_INIT_OFFSETS, n, len(init_vertices))
        durations = table.array(layout.ACT_DURATIONS, np.float64)
        allowed_flags = table.array(layout.ACT_ALLOWED, np.int64)
        if allowed_flags.size and (allowed_flags.min() < 0 or allowed_flags.max() > 1):
            raise ValueError(f"{layout.ACT_ALLOWED} holds values other than 0 and 1")
        allowed = allowed_flags.astype(bool)
        for name, column in ((layout.ACT_DURATIONS, durations), (layout.ACT_ALLOWED, allowed)):
            if column.ndim != 1:
                raise ValueError(f"{name} has shape {column.shape}, not one value per step")
        step_offsets = _offsets(table, layout.ACT_STEP_OFFSETS, n, len(durations))
        if len(allowed) != len(durations):
            raise ValueError(f"{layout.ACT_ALLOWED} and {layout.ACT_DURATIONS} differ in length")
        shapes = table.array(layout.ACT_SHAPE, np.int64)
        shifts = _floats(table, layout.ACT_SHIFT, n)
        n_shapes = len(f[layout.SHAPES]) if layout.SHAPES in f else 0
        if shapes.shape != (n,):
            raise ValueError(f"{layout.ACT_SHAPE} has shape {shapes.shape}, expected ({n},)")
        if n and (shapes.min() < 0 or shapes.max() >= n_shapes):
            raise ValueError(f"{layout.ACT_SHAPE} names a shape the file does not have")
        regions = _region_columns(table, n, n_shapes)
    except (KeyError, OSError, ValueError, TypeError) as exc:
        raise ArtifactError(f"{path}: damaged plan file: activity table: {exc}") from exc
    if not np.isfinite(shifts).all():
        bad = names[int(np.flatnonzero(~np.isfinite(shifts))[0])]
        raise ArtifactError(
            f"{path}: damaged plan file: activity {bad!r}: {layout.ACT_SHIFT} is "
            f"{shifts[names.index(bad)]}, not finite"
        )
    n_steps: dict[int, int] = {}
    for a in range(n):
        k = int(step_offsets[a + 1] - step_offsets[a]) - 1
        nominal = int(regions[layout.ACT_NOMINAL_SHAPE][a])
        for index in (int(shapes[a]), nominal) if nominal >= 0 else (int(shapes[a]),):
            if n_steps.setdefault(index, k) != k:
                raise ArtifactError(
                    f"{path}: damaged plan file: activity {names[a]!r} has {k + 1} steps, "
                    f"unlike the other activities of its shape {index}"
                )
    # Every shape read and checked once, before any run; the cache keeps the first ones.
    store = ShapeStore(path, n_steps)
    for index in range(n_shapes):
        if index not in n_steps:
            raise ArtifactError(f"{path}: damaged plan file: shape {index} serves no activity")
        store.keep(index, read_shape(path, f, index, n_steps[index], verified))
    known = set(events)
    activities: dict[str, ActivityPlan] = {}
    plan = {key: _pairs(value) for key, value in windows.items()}
    for a, name in enumerate(names):
        s0, s1 = int(step_offsets[a]), int(step_offsets[a + 1])
        i0, i1 = int(init_offsets[a]), int(init_offsets[a + 1])
        activity = ActivityPlan(
            name=name,
            system=columns[layout.ACT_SYSTEM][a],
            start=columns[layout.ACT_START][a],
            finish=columns[layout.ACT_FINISH][a],
            predecessor=columns[layout.ACT_PREDECESSOR][a] or None,
            successor=columns[layout.ACT_SUCCESSOR][a] or None,
            kp=float(kp[a]),
            kd=float(kd[a]),
            y_set_limits=plan[layout.ACT_Y_SET_LIMITS][a],
            yd_set_limits=plan[layout.ACT_YD_SET_LIMITS][a],
            v_limits=plan[layout.ACT_V_LIMITS][a],
            control_period=control_period,
            plan_window=plan[layout.ACT_PLAN_WINDOW][a],
            dynamics_window=plan[layout.ACT_DYNAMICS_WINDOW][a],
            kept_window=plan[layout.ACT_KEPT_WINDOW][a],
            controllable_window=plan[layout.ACT_CONTROLLABLE_WINDOW][a],
            note=columns[layout.ACT_NOTE][a] or None,
            joint_window=plan[layout.ACT_JOINT_WINDOW][a],
            goal=_frozen(goal_vertices[goal_offsets[a] : goal_offsets[a + 1]].copy()),
            init=None if i1 == i0 else _frozen(init_vertices[i0:i1].copy()),
            durations=_frozen(durations[s0:s1].copy()),
            allowed=_frozen(allowed[s0:s1].copy()),
            successor_window=plan[layout.ACT_SUCCESSOR_WINDOW][a],
            shape=int(shapes[a]),
            shift=float(shifts[a]),
            store=store,
            tube_kind=tube_kind,
            axis=int(regions[layout.ACT_AXIS][a]),
            foothold=int(regions[layout.ACT_FOOTHOLD][a]),
            region_of=int(regions[layout.ACT_REGION_OF][a]),
            nominal_shape=int(regions[layout.ACT_NOMINAL_SHAPE][a]),
        )
        _check_numbers(path, activity)
        d = activity.durations
        if (
            len(d) == 0
            or not np.isfinite(d).all()
            or activity.start not in known
            or activity.finish not in known
            or not math.isclose(d[-1], activity.n_steps * control_period, abs_tol=1e-9)
            or (activity.successor is not None and activity.successor not in names)
        ):
            raise ArtifactError(
                f"{path}: damaged plan file: activity {name!r} has inconsistent tube arrays"
            )
        if name in activities:
            raise ArtifactError(f"{path}: damaged plan file: two activities named {name!r}")
        activities[name] = activity
    return activities
