"""Reader of the qualitative control plan (QCP) HDF5 artifact: the runtime's input.

This module is the public contract that the runtime and external checks use. It imports
neither pydantic nor ``chekhov_compile``; it reads everything into memory and closes the
file, so the returned object is plain numpy and Python.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from chekhov_run.core.dcnetwork import DCWindow, event_windows
from chekhov_run.exceptions import ArtifactError
from chekhov_run.io import layout
from chekhov_run.io.vetting import filter_names, vet_file

if TYPE_CHECKING:
    import h5py


@dataclass(frozen=True)
class QualitativeControlPlan:
    """A compiled plan, as loaded from its HDF5 file.

    Attributes:
        path: the file it was read from.
        format_version: the layout version of the file.
        plan_name: the plan's ``name``.
        control_period: dispatcher tick Δ [s].
        ticks_per_second: resolution of the exact temporal arithmetic [1/s].
        plan_text: the source YAML, exactly as compiled.
        plan_sha256: hex sha256 of ``plan_text`` (UTF-8).
        events: event names in index order; ``events[0]`` is the plan's start.
        distance: (n, n) [s]; ``distance[i, j]`` is the tightest upper bound on t_j − t_i
            (``+inf`` where unbounded). Its diagonal is 0.
        leaders: (n,) index of each event's rigid-component leader.
        offsets: (n,) [s] t_i − t_leader(i).
        dispatchable_edges: the minimal dispatchable graph as ``(from, to, weight)``:
            t_to − t_from ≤ weight [s].
        activities: the activities by name, in plan order.
        tube_method: how the cross sections were computed: "exact" polygons, or "lp",
            the paper's LP slicing (an inner approximation).
        tube_kind: which sections: "stepwise" (viable: the states from which setpoints
            re-chosen every control period reach the goal) or "constant" (the paper's:
            one constant setpoint).
        contingent: the contingent links, in plan order (empty: none); the world picks
            when their ``to_event`` happens. ``dispatchable_edges`` treats each as the
            ordinary constraint ``[lo, hi]`` (the STN projection).
        waits: the dynamically controllable network's waits: ``waiter`` may not happen
            before ``anchor + delay`` unless ``release`` has happened.
        dc_events: the events of the dynamically controllable network: ``events``, then
            one prediction event per link predicted ahead (``ContingentLink.prediction``);
            empty without contingent links.
        dc_edges: that network's ordinary edges ``(from, to, weight)``: t_to − t_from ≤
            weight [s], the requirements and every edge the DC check derived.
    """

    path: Path
    format_version: int
    plan_name: str
    control_period: float
    ticks_per_second: int
    plan_text: str
    plan_sha256: str
    events: list[str]
    distance: np.ndarray
    leaders: np.ndarray
    offsets: np.ndarray
    dispatchable_edges: list[tuple[str, str, float]]
    activities: Mapping[str, ActivityPlan]
    tube_method: str = "exact"
    tube_kind: str = "stepwise"
    contingent: tuple[ContingentLink, ...] = ()
    waits: tuple[Wait, ...] = ()
    dc_events: tuple[str, ...] = ()
    dc_edges: tuple[tuple[str, str, float], ...] = ()

    def event_index(self, name: str) -> int:
        """Return the index of event ``name``.

        Raises:
            KeyError: the plan has no such event (the message lists the events).
        """
        try:
            return self.events.index(name)
        except ValueError:
            raise KeyError(
                f"no event {name!r} in plan {self.plan_name!r}; events are: "
                + ", ".join(self.events)
            ) from None

    def window(self, from_event: str, to_event: str) -> tuple[float, float]:
        """Return the tightest bounds (lo, hi) [s] on t(to_event) − t(from_event).

        lo = −D[to, from], hi = D[from, to].
        """
        i, j = self.event_index(from_event), self.event_index(to_event)
        return float(-self.distance[j, i]), float(self.distance[i, j])

    def dc_windows(self) -> dict[str, DCWindow]:
        """Return every event's window before any observation [s from the start], in order.

        Each :class:`~chekhov_run.core.dcnetwork.DCWindow` holds the requirement window
        (:meth:`window` from ``events[0]``), the window the dynamically controllable
        network leaves (where the event can happen when dispatched: the dispatcher's own
        network, :func:`~chekhov_run.core.dcnetwork.network_of`) and the event's waits.
        Without contingent links both windows are the same.

        Raises:
            ArtifactError: the stored DC network leaves some event no time.
        """
        windows = event_windows(self)
        if windows is None:
            raise ArtifactError(
                f"{self.path}: damaged plan file: {layout.CONTINGENT}: its dynamically "
                "controllable network leaves some event no time"
            )
        return windows


@dataclass(frozen=True)
class ContingentLink:
    """A contingent link: the world picks t(to_event) − t(from_event) in [lo, hi].

    Attributes:
        constraint: its index in the plan's ``constraints``.
        from_event: the event that starts the uncontrollable duration.
        to_event: the contingent event, which the plant reports.
        lo: shortest duration [s].
        hi: longest duration [s].
        lead: the plant predicts ``to_event`` this long before its predicted time [s];
            NaN: observed only when it happens.
        accuracy: the prediction's worst error [s]; NaN without a prediction.
        prediction: the prediction event of the DC network (``dc_events``), or None.
    """

    constraint: int
    from_event: str
    to_event: str
    lo: float  # [s]
    hi: float  # [s]
    lead: float  # [s]
    accuracy: float  # [s]
    prediction: str | None


@dataclass(frozen=True)
class Wait:
    """``waiter`` may not happen before ``anchor + delay`` unless ``release`` has happened.

    Attributes:
        waiter: the executable event that waits.
        anchor: the event the wait counts from: a link's ``from_event``, or its
            prediction event.
        release: the contingent event (or prediction event) whose occurrence ends the wait.
        delay: the wait after ``anchor`` [s].
        delay_ticks: the same in exact integer ticks.
        link: index in ``QualitativeControlPlan.contingent`` of the link it comes from.
    """

    waiter: str
    anchor: str
    release: str
    delay: float  # [s]
    delay_ticks: int
    link: int

    def describe(self) -> str:
        """Return the wait in words, e.g. ``foot waits until launch + 1.3 s unless ball ...``."""
        return (
            f"{self.waiter} waits until {self.anchor} + {self.delay:.6g} s unless "
            f"{self.release} has happened"
        )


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
        tube_goals: per tube, its goal polygon (k, 2).
        serves: (p, 3) rows (tube, successor tube, successor step): ending in that tube's
            goal lets the successor's tube finish after successor step·Δ.
        tube_kind: "stepwise" or "constant", as the plan's.
        area_loss: (T,) per tube, the largest share of a section's area the compiler's
            inward simplification removed (0 for constant sections).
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
    tube_goals: list[np.ndarray]
    serves: np.ndarray
    _section_vertices: np.ndarray
    _section_offsets: np.ndarray
    tube_kind: str = "stepwise"
    area_loss: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_tubes(self) -> int:
        """Number of flow tubes (fan-out goals)."""
        return len(self.tube_goals)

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
        vertices, offsets = self._section_vertices.view(), self._section_offsets.view()
        vertices.flags.writeable = False
        offsets.flags.writeable = False
        return vertices, offsets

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
        return self._section_vertices[
            self._section_offsets[index] : self._section_offsets[index + 1]
        ].copy()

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


def load(path: str | Path) -> QualitativeControlPlan:
    """Load a qualitative control plan written by ``qsp-compile``.

    Args:
        path: the ``.qcp.h5`` file.

    Returns:
        The plan, fully in memory.

    Raises:
        ArtifactError: the file is missing, not HDF5 (truncated or foreign), not a Chekhov
            plan, of another format version, or inconsistent with itself.
    """
    path = Path(path)
    if not path.is_file():
        raise ArtifactError(f"{path}: no such file")
    import h5py  # here, not at import: `qcp-run --help` stays fast

    try:
        handle = h5py.File(path, "r")
    except OSError as exc:
        raise ArtifactError(
            f"{path}: not a readable HDF5 file (truncated or foreign): {_one_line(exc)}"
        ) from exc
    with handle:
        try:
            vet_file(path, handle)  # links, storage, shapes: before any data is read
            return _read(path, handle)
        # h5py raises these for metadata or data that a flipped byte or a cut damaged.
        except (OSError, RuntimeError, KeyError, ValueError, TypeError, IndexError) as exc:
            raise ArtifactError(f"{path}: damaged plan file: {_one_line(exc)}") from exc


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _read(path: Path, f: h5py.File) -> QualitativeControlPlan:
    fmt = f.attrs.get(layout.ATTR_FORMAT)
    if isinstance(fmt, bytes):
        fmt = fmt.decode()
    if fmt != layout.FORMAT:
        raise ArtifactError(
            f"{path}: not a Chekhov qualitative control plan "
            f"(attribute {layout.ATTR_FORMAT!r} is {fmt!r}, expected {layout.FORMAT!r})"
        )
    version = int(f.attrs.get(layout.ATTR_FORMAT_VERSION, -1))
    if version > layout.FORMAT_VERSION:
        raise ArtifactError(
            f"{path}: format version {version} is newer than this reader supports "
            f"({layout.FORMAT_VERSION}); upgrade chekhov"
        )
    if version < layout.FORMAT_VERSION:
        raise ArtifactError(
            f"{path}: format version {version} is older than this reader supports "
            f"({layout.FORMAT_VERSION}); recompile the plan with qsp-compile"
        )
    verify_checksums(path, f)
    try:
        plan_text = f[layout.PLAN_SOURCE].asstr()[()]
        events = list(f[layout.EVENTS].asstr()[:])
        distance = np.array(f[layout.DISTANCE], dtype=np.float64)
        leaders = np.array(f[layout.LEADERS], dtype=np.int64)
        offsets = np.array(f[layout.OFFSETS], dtype=np.float64)
        edges_from = np.array(f[layout.EDGES_FROM], dtype=np.int64)
        edges_to = np.array(f[layout.EDGES_TO], dtype=np.int64)
        edges_weight = np.array(f[layout.EDGES_WEIGHT], dtype=np.float64)
        plan_sha256 = _text(f.attrs[layout.ATTR_PLAN_SHA256])
        plan_name = _text(f.attrs[layout.ATTR_PLAN_NAME])
        control_period = float(f.attrs[layout.ATTR_CONTROL_PERIOD])
        ticks_per_second = int(f.attrs[layout.ATTR_TICKS_PER_SECOND])
    except (KeyError, OSError, ValueError, TypeError) as exc:
        raise ArtifactError(f"{path}: damaged or incomplete plan file: {exc}") from exc

    n = len(events)
    if not (math.isfinite(control_period) and 0 < control_period <= 1 and ticks_per_second > 0):
        raise ArtifactError(
            f"{path}: damaged plan file: control period {control_period} [s], "
            f"{ticks_per_second} ticks per second (attributes {layout.ATTR_CONTROL_PERIOD!r}, "
            f"{layout.ATTR_TICKS_PER_SECOND!r}: a finite period in (0, 1] s)"
        )
    if distance.shape != (n, n) or leaders.shape != (n,) or offsets.shape != (n,):
        raise ArtifactError(
            f"{path}: damaged plan file: {n} events but distance {distance.shape}, "
            f"leaders {leaders.shape}, offsets {offsets.shape}"
        )
    # +inf in the distance matrix is meaningful (t_j - t_i unbounded); NaN and -inf are not.
    if (
        np.isnan(distance).any()
        or np.isneginf(distance).any()
        or not np.isfinite(offsets).all()
        or not np.isfinite(edges_weight).all()
    ):
        raise ArtifactError(
            f"{path}: damaged plan file: NaN or infinite times in the network "
            f"({layout.DISTANCE}: NaN or -inf; {layout.OFFSETS}, {layout.EDGES_WEIGHT}: not finite)"
        )
    if n and (leaders.min() < 0 or leaders.max() >= n):
        raise ArtifactError(f"{path}: damaged plan file: a rigid-component leader is missing")
    if not (len(edges_from) == len(edges_to) == len(edges_weight)):
        raise ArtifactError(f"{path}: damaged plan file: edge arrays of unequal length")
    if len(edges_from) and (
        min(edges_from.min(), edges_to.min()) < 0 or max(edges_from.max(), edges_to.max()) >= n
    ):
        raise ArtifactError(f"{path}: damaged plan file: edge refers to a missing event")
    if hashlib.sha256(plan_text.encode()).hexdigest() != plan_sha256:
        raise ArtifactError(f"{path}: damaged plan file: plan source does not match its sha256")
    edges = [
        (events[i], events[j], float(w))
        for i, j, w in zip(edges_from.tolist(), edges_to.tolist(), edges_weight, strict=True)
    ]
    tube_kind = _text(f.attrs.get(layout.ATTR_TUBE_KIND, ""))
    if tube_kind not in ("stepwise", "constant"):
        raise ArtifactError(
            f"{path}: damaged plan file: attribute {layout.ATTR_TUBE_KIND!r} is "
            f"{tube_kind!r}, expected 'stepwise' or 'constant'"
        )
    contingency = _Contingency()
    if layout.CONTINGENT in f:
        contingency = _read_contingency(path, f, events, ticks_per_second)
    activities: dict[str, ActivityPlan] = {}
    if layout.ACTIVITIES in f:
        group = f[layout.ACTIVITIES]
        for key in sorted(group):
            activity = _read_activity(path, group[key], control_period, set(events), tube_kind)
            activities[activity.name] = activity
    return QualitativeControlPlan(
        path=path,
        format_version=version,
        plan_name=plan_name,
        control_period=control_period,
        ticks_per_second=ticks_per_second,
        plan_text=plan_text,
        plan_sha256=plan_sha256,
        events=events,
        distance=distance,
        leaders=leaders,
        offsets=offsets,
        dispatchable_edges=edges,
        activities=activities,
        tube_method=_text(f.attrs.get(layout.ATTR_TUBE_METHOD, "exact")),
        tube_kind=tube_kind,
        contingent=contingency.links,
        waits=contingency.waits,
        dc_events=contingency.events,
        dc_edges=contingency.edges,
    )


def verify_checksums(path: object, f: h5py.File) -> None:
    """Read every dataset of ``f`` once, so that HDF5 verifies each chunk's fletcher32 sum.

    Every non-empty array dataset of a plan file carries the checksum (the writer puts it
    on each); the metadata is checksummed by HDF5 itself (``layout.LIBVER``).

    Raises:
        ArtifactError: a dataset without the checksum, or one whose data fails it, named.
    """
    import h5py

    datasets: list[h5py.Dataset] = []
    f.visititems(lambda _, obj: datasets.append(obj) if isinstance(obj, h5py.Dataset) else None)
    for dataset in datasets:
        shape = dataset.shape or ()
        if not shape or 0 in shape:
            continue  # scalar (the plan source, under plan_sha256) or empty: nothing to sum
        if layout.FILTER_FLETCHER32 not in filter_names(dataset.id.get_create_plist()):
            raise ArtifactError(
                f"{path}: damaged plan file: dataset {dataset.name} has no "
                f"{layout.FILTER_FLETCHER32} checksum"
            )
        try:
            dataset.id.read(h5py.h5s.ALL, h5py.h5s.ALL, np.empty(shape, dtype=dataset.id.dtype))
        except OSError as exc:
            raise ArtifactError(
                f"{path}: damaged plan file: dataset {dataset.name} fails its "
                f"{layout.FILTER_FLETCHER32} checksum: {_one_line(exc)}"
            ) from exc


@dataclass(frozen=True)
class _Contingency:
    links: tuple[ContingentLink, ...] = ()
    waits: tuple[Wait, ...] = ()
    events: tuple[str, ...] = ()
    edges: tuple[tuple[str, str, float], ...] = ()


def _read_contingency(
    path: Path, f: h5py.File, events: list[str], ticks_per_second: int
) -> _Contingency:
    """Read and check ``temporal/contingent``: links, waits and the DC network's edges."""

    def ints(name: str) -> np.ndarray:
        return np.array(f[name], dtype=np.int64).reshape(-1)

    def floats(name: str) -> np.ndarray:
        return np.array(f[name], dtype=np.float64).reshape(-1)

    def damaged(what: str) -> ArtifactError:
        return ArtifactError(f"{path}: damaged plan file: {layout.CONTINGENT}: {what}")

    try:
        dc_events = list(f[layout.CONT_EVENTS].asstr()[:])
        constraint = ints(layout.CONT_LINK_CONSTRAINT)
        link_from, link_to = ints(layout.CONT_LINK_FROM), ints(layout.CONT_LINK_TO)
        lo, hi = floats(layout.CONT_LINK_MIN), floats(layout.CONT_LINK_MAX)
        lo_ticks, hi_ticks = ints(layout.CONT_LINK_MIN_TICKS), ints(layout.CONT_LINK_MAX_TICKS)
        lead, accuracy = floats(layout.CONT_LINK_LEAD), floats(layout.CONT_LINK_ACCURACY)
        prediction = ints(layout.CONT_LINK_PREDICTION)
        waiter, anchor = ints(layout.CONT_WAIT_WAITER), ints(layout.CONT_WAIT_ANCHOR)
        release, link = ints(layout.CONT_WAIT_RELEASE), ints(layout.CONT_WAIT_LINK)
        delay, delay_ticks = floats(layout.CONT_WAIT_DELAY), ints(layout.CONT_WAIT_DELAY_TICKS)
        edge_from, edge_to = ints(layout.CONT_EDGES_FROM), ints(layout.CONT_EDGES_TO)
        weight = floats(layout.CONT_EDGES_WEIGHT)
        weight_ticks = ints(layout.CONT_EDGES_WEIGHT_TICKS)
    except (KeyError, OSError, ValueError, TypeError) as exc:
        raise damaged(f"incomplete: {_one_line(exc)}") from exc
    n, m = len(events), len(dc_events)
    k = len(constraint)
    if dc_events[:n] != events or m > n + k or len(set(dc_events)) != m:
        raise damaged("its events are not the plan's events and one prediction per link")
    columns = (link_from, link_to, lo, hi, lo_ticks, hi_ticks, lead, accuracy, prediction)
    if k == 0 or any(len(c) != k for c in columns):
        raise damaged("link arrays of unequal length (or no link)")
    observed = ~np.isnan(lead)
    if (
        constraint.min() < 0
        or min(link_from.min(), link_to.min()) < 0
        or max(link_from.max(), link_to.max()) >= n
        or np.any(link_from == link_to)
        or len(set(link_to.tolist())) != k
        or not (np.isfinite(lo).all() and np.isfinite(hi).all())
        or np.any(lo < 0)
        or np.any(lo_ticks >= hi_ticks)
        or not np.allclose(lo, lo_ticks / ticks_per_second, rtol=0, atol=1e-9)
        or not np.allclose(hi, hi_ticks / ticks_per_second, rtol=0, atol=1e-9)
        or not np.array_equal(observed, ~np.isnan(accuracy))
        or not np.isfinite(lead[observed]).all()
        or not np.isfinite(accuracy[observed]).all()
        or np.any(accuracy[observed] <= 0)
        or np.any(accuracy[observed] > lead[observed])
        or np.any(lead[observed] > lo[observed])
        or not np.array_equal(prediction >= 0, observed)
        or sorted(prediction[observed].tolist()) != list(range(n, m))
    ):
        raise damaged("a contingent link has bounds, events or a prediction out of range")
    if len({len(waiter), len(anchor), len(release), len(link), len(delay), len(delay_ticks)}) != 1:
        raise damaged("wait arrays of unequal length")
    if len(waiter) and (
        waiter.min() < 0
        or waiter.max() >= n
        or min(anchor.min(), release.min()) < 0
        or max(anchor.max(), release.max()) >= m
        or link.min() < 0
        or link.max() >= k
        or not np.isfinite(delay).all()
        or not np.allclose(delay, delay_ticks / ticks_per_second, rtol=0, atol=1e-9)
    ):
        raise damaged("a wait refers to a missing event or link, or has no finite delay")
    if len({len(edge_from), len(edge_to), len(weight), len(weight_ticks)}) != 1:
        raise damaged("edge arrays of unequal length")
    if len(edge_from) and (
        min(edge_from.min(), edge_to.min()) < 0
        or max(edge_from.max(), edge_to.max()) >= m
        or not np.isfinite(weight).all()
        or not np.allclose(weight, weight_ticks / ticks_per_second, rtol=0, atol=1e-9)
    ):
        raise damaged("an edge refers to a missing event or has no finite weight")
    links = tuple(
        ContingentLink(
            constraint=int(constraint[i]),
            from_event=events[link_from[i]],
            to_event=events[link_to[i]],
            lo=float(lo[i]),
            hi=float(hi[i]),
            lead=float(lead[i]),
            accuracy=float(accuracy[i]),
            prediction=dc_events[prediction[i]] if prediction[i] >= 0 else None,
        )
        for i in range(k)
    )
    waits = tuple(
        Wait(
            waiter=events[waiter[i]],
            anchor=dc_events[anchor[i]],
            release=dc_events[release[i]],
            delay=float(delay[i]),
            delay_ticks=int(delay_ticks[i]),
            link=int(link[i]),
        )
        for i in range(len(waiter))
    )
    edges = tuple(
        (dc_events[i], dc_events[j], float(w))
        for i, j, w in zip(edge_from.tolist(), edge_to.tolist(), weight, strict=True)
    )
    return _Contingency(links, waits, tuple(dc_events), edges)


def _check_numbers(
    path: Path, activity: ActivityPlan, goal_vertices: np.ndarray, section_vertices: np.ndarray
) -> None:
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
        layout.ACT_GOAL: activity.goal,
        layout.ACT_INIT: activity.init,
        layout.TUBE_GOAL_VERTICES: goal_vertices,
        layout.TUBE_SECTION_VERTICES: section_vertices,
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
    if not np.isfinite(activity.area_loss).all():
        raise refuse(layout.ACT_AREA_LOSS, activity.area_loss.tolist())


def _pair(value: object) -> tuple[float, float]:
    array = np.asarray(value, dtype=np.float64).reshape(2)
    return float(array[0]), float(array[1])


def _text(value: object) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def _ragged(vertices: np.ndarray, offsets: np.ndarray) -> list[np.ndarray]:
    return [vertices[offsets[i] : offsets[i + 1]].copy() for i in range(len(offsets) - 1)]


def _read_activity(
    path: Path, g: h5py.Group, control_period: float, events: set[str], tube_kind: str
) -> ActivityPlan:
    try:
        a = g.attrs
        name = _text(a[layout.ACT_NAME])
        durations = np.array(g[layout.ACT_DURATIONS], dtype=np.float64)
        goal_vertices = np.array(g[layout.TUBE_GOAL_VERTICES], dtype=np.float64)
        goal_offsets = np.array(g[layout.TUBE_GOAL_OFFSETS], dtype=np.int64)
        section_vertices = np.array(g[layout.TUBE_SECTION_VERTICES], dtype=np.float64)
        section_offsets = np.array(g[layout.TUBE_SECTION_OFFSETS], dtype=np.int64)
        serves = np.array(g[layout.TUBE_SERVES], dtype=np.int64).reshape(-1, 3)
        predecessor = _text(a[layout.ACT_PREDECESSOR]) or None
        successor = _text(a[layout.ACT_SUCCESSOR]) or None
        note = _text(a[layout.ACT_NOTE]) or None
        activity = ActivityPlan(
            name=name,
            system=_text(a[layout.ACT_SYSTEM]),
            start=_text(a[layout.ACT_START]),
            finish=_text(a[layout.ACT_FINISH]),
            predecessor=predecessor,
            successor=successor,
            kp=float(a[layout.ACT_KP]),
            kd=float(a[layout.ACT_KD]),
            y_set_limits=_pair(a[layout.ACT_Y_SET_LIMITS]),
            yd_set_limits=_pair(a[layout.ACT_YD_SET_LIMITS]),
            v_limits=_pair(a[layout.ACT_V_LIMITS]),
            control_period=control_period,
            plan_window=_pair(a[layout.ACT_PLAN_WINDOW]),
            dynamics_window=_pair(a[layout.ACT_DYNAMICS_WINDOW]),
            kept_window=_pair(a[layout.ACT_KEPT_WINDOW]),
            controllable_window=_pair(a[layout.ACT_CONTROLLABLE_WINDOW]),
            note=note,
            joint_window=_pair(a.get(layout.ACT_JOINT_WINDOW, [np.nan, np.nan])),
            goal=np.array(g[layout.ACT_GOAL], dtype=np.float64),
            init=np.array(g[layout.ACT_INIT], dtype=np.float64) if layout.ACT_INIT in g else None,
            durations=durations,
            allowed=np.array(g[layout.ACT_ALLOWED], dtype=bool),
            tube_goals=_ragged(goal_vertices, goal_offsets),
            serves=serves,
            _section_vertices=section_vertices,
            _section_offsets=section_offsets,
            tube_kind=tube_kind,
            area_loss=np.array(a[layout.ACT_AREA_LOSS], dtype=np.float64).reshape(-1),
        )
    except (KeyError, OSError, ValueError, TypeError) as exc:
        raise ArtifactError(f"{path}: damaged plan file: activity group {g.name}: {exc}") from exc
    _check_numbers(path, activity, goal_vertices, section_vertices)
    n_tubes = len(goal_offsets) - 1
    expected = n_tubes * len(durations) + 1
    if (
        durations.ndim != 1
        or len(durations) == 0
        or not np.isfinite(durations).all()
        or activity.allowed.shape != durations.shape
        or goal_offsets.ndim != 1
        or section_offsets.ndim != 1
        or n_tubes < 1
        or len(activity.area_loss) != n_tubes
        or len(section_offsets) != expected
        or section_offsets[-1] != len(section_vertices)
        or goal_offsets[-1] != len(goal_vertices)
        or np.any(np.diff(section_offsets) < 0)
        or np.any(np.diff(goal_offsets) < 0)
        or section_offsets[0] != 0
        or goal_offsets[0] != 0
        or (len(serves) and (serves.min() < 0 or serves[:, 0].max() >= n_tubes))
        or activity.start not in events
        or activity.finish not in events
        or not math.isclose(durations[-1], activity.n_steps * control_period, abs_tol=1e-9)
    ):
        raise ArtifactError(
            f"{path}: damaged plan file: activity {name!r} has inconsistent tube arrays"
        )
    return activity
