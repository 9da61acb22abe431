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
from chekhov_run.io.activities import ActivityPlan, read_activities
from chekhov_run.io.footholds import Foothold, read_footholds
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
        from_start: (n, 2) [s]: the tightest bounds (lo, hi) on t_i − t(events[0]).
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
        footholds: the landings whose place the dispatcher chooses in a region, in
            landing order (empty: every footstep is a point), ``docs/walking.md``.
    """

    path: Path
    format_version: int
    plan_name: str
    control_period: float
    ticks_per_second: int
    plan_text: str
    plan_sha256: str
    events: list[str]
    from_start: np.ndarray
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
    footholds: tuple[Foothold, ...] = ()
    _rows: dict[int, np.ndarray] = field(default_factory=dict, repr=False, compare=False)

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

        lo = −D[to, from], hi = D[from, to], with ``D`` the network's shortest paths: from
        the plan's start they are stored (:attr:`from_start`); any other pair is two
        shortest paths of the minimal dispatchable graph, which has the same distances as
        the whole network (:func:`chekhov_run.core.schedule.shortest_paths`).
        """
        i, j = self.event_index(from_event), self.event_index(to_event)
        if i == 0:
            return float(self.from_start[j, 0]), float(self.from_start[j, 1])
        if j == 0:
            return -float(self.from_start[i, 1]), -float(self.from_start[i, 0])
        forward = self._distances_from(i)
        backward = self._distances_from(j)
        return -float(backward[i]), float(forward[j])

    def _distances_from(self, source: int) -> np.ndarray:
        """Return ``D[source, :]`` [s], computed once per source and kept."""
        if source not in self._rows:
            self.prepare_windows([self.events[source]])
        return self._rows[source]

    def prepare_windows(self, from_events: list[str]) -> None:
        """Compute the shortest paths from (and, reversed, to) ``from_events`` at once.

        :meth:`window` then answers pairs starting or ending at them without a search:
        one call for many events costs one pass of the C search per event, not Python's.
        """
        sources = sorted({self.event_index(e) for e in from_events} - set(self._rows))
        if sources:
            rows = _shortest_paths(self, sources)
            for source, row in zip(sources, rows, strict=True):
                self._rows[source] = row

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


def _shortest_paths(qcp: QualitativeControlPlan, sources: list[int]) -> np.ndarray:
    """Return ``D[sources, :]`` [s]: shortest paths of the minimal dispatchable graph.

    The graph has the whole network's distances (dominated edges only were dropped) but
    negative weights; with the potentials ``p(x) = −D[x, 0]`` (the earliest time of ``x``,
    finite for every event: none comes before the start) every reduced weight
    ``w(u, v) + p(u) − p(v)`` is ``≥ 0`` (the triangle inequality ``D[u, 0] ≤ w(u, v) +
    D[v, 0]``), so Dijkstra's search applies (Johnson 1977). All in integer ticks: exact.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    tps = qcp.ticks_per_second
    n = len(qcp.events)
    index = {e: i for i, e in enumerate(qcp.events)}
    u = np.array([index[a] for a, _, _ in qcp.dispatchable_edges], dtype=np.int64)
    v = np.array([index[b] for _, b, _ in qcp.dispatchable_edges], dtype=np.int64)
    w = np.round(np.array([x for _, _, x in qcp.dispatchable_edges]) * tps)
    potential = np.round(qcp.from_start[:, 0] * tps)  # [ticks] = −D[x, 0]
    reduced = w + potential[u] - potential[v]
    # Parallel edges would be summed by the sparse matrix: keep the smallest of each pair.
    order = np.lexsort((reduced, v, u))
    first = np.ones(len(order), dtype=bool)
    first[1:] = (u[order][1:] != u[order][:-1]) | (v[order][1:] != v[order][:-1])
    keep = order[first]
    graph = csr_matrix((reduced[keep], (u[keep], v[keep])), shape=(n, n))
    rows = np.atleast_2d(dijkstra(graph, directed=True, indices=sources))
    return (rows - potential[sources][:, None] + potential[None, :]) / tps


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
    verified = verify_checksums(path, f)
    try:
        plan_text = f[layout.PLAN_SOURCE].asstr()[()]
        events = list(f[layout.EVENTS].asstr()[:])
        from_start = np.array(f[layout.FROM_START], dtype=np.float64)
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
    if from_start.shape != (n, 2) or leaders.shape != (n,) or offsets.shape != (n,):
        raise ArtifactError(
            f"{path}: damaged plan file: {n} events but from_start {from_start.shape}, "
            f"leaders {leaders.shape}, offsets {offsets.shape}"
        )
    # An event may have no latest time (+inf); no NaN, no -inf upper, no +inf lower bound.
    if (
        np.isnan(from_start).any()
        or np.isneginf(from_start[:, 1]).any()
        or np.isposinf(from_start[:, 0]).any()
        or not np.isfinite(offsets).all()
        or not np.isfinite(edges_weight).all()
    ):
        raise ArtifactError(
            f"{path}: damaged plan file: NaN or infinite times in the network "
            f"({layout.FROM_START}: NaN or infinite the wrong way; {layout.OFFSETS}, "
            f"{layout.EDGES_WEIGHT}: not finite)"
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
    activities = read_activities(path, f, control_period, events, tube_kind, verified)
    footholds = read_footholds(path, f, verified, events, activities)
    return QualitativeControlPlan(
        path=path,
        format_version=version,
        plan_name=plan_name,
        control_period=control_period,
        ticks_per_second=ticks_per_second,
        plan_text=plan_text,
        plan_sha256=plan_sha256,
        events=events,
        from_start=from_start,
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
        footholds=footholds,
    )


def verify_checksums(path: object, f: h5py.File) -> dict[str, np.ndarray]:
    """Read every dataset of ``f`` once, so that HDF5 verifies each chunk's fletcher32 sum.

    Every non-empty array dataset of a plan file carries the checksum (the writer puts it
    on each); the metadata is checksummed by HDF5 itself (``layout.LIBVER``).

    Returns:
        What was read, by dataset name (``activities/kp``; not the scalar plan source
        nor empty datasets), for the readers: nothing is read twice.

    Raises:
        ArtifactError: a dataset without the checksum, or one whose data fails it, named.
    """
    import h5py

    datasets: list[h5py.Dataset] = []
    f.visititems(lambda _, obj: datasets.append(obj) if isinstance(obj, h5py.Dataset) else None)
    read: dict[str, np.ndarray] = {}
    for dataset in datasets:
        shape = dataset.shape or ()
        if not shape or 0 in shape:
            continue  # scalar (the plan source, under plan_sha256) or empty: nothing to sum
        if layout.FILTER_FLETCHER32 not in filter_names(dataset.id.get_create_plist()):
            raise ArtifactError(
                f"{path}: damaged plan file: dataset {dataset.name} has no "
                f"{layout.FILTER_FLETCHER32} checksum"
            )
        array = np.empty(shape, dtype=dataset.id.dtype)
        try:
            dataset.id.read(h5py.h5s.ALL, h5py.h5s.ALL, array)
        except OSError as exc:
            raise ArtifactError(
                f"{path}: damaged plan file: dataset {dataset.name} fails its "
                f"{layout.FILTER_FLETCHER32} checksum: {_one_line(exc)}"
            ) from exc
        read[str(dataset.name).lstrip("/")] = array
    return read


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


def _pair(value: object) -> tuple[float, float]:
    array = np.asarray(value, dtype=np.float64).reshape(2)
    return float(array[0]), float(array[1])


def _text(value: object) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)
