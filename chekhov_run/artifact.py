"""Reader of the qualitative control plan (QCP) HDF5 artifact: the runtime's input.

This module is the public contract that the runtime and external checks use. It imports
neither pydantic nor ``chekhov_compile``; it reads everything into memory and closes the
file, so the returned object is plain numpy and Python.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from chekhov_run import layout
from chekhov_run.exceptions import ArtifactError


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
    try:
        handle = h5py.File(path, "r")
    except OSError as exc:
        raise ArtifactError(
            f"{path}: not a readable HDF5 file (truncated or foreign): {exc}"
        ) from exc
    with handle:
        return _read(path, handle)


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
    try:
        plan_text = f[layout.PLAN_SOURCE].asstr()[()]
        events = list(f[layout.EVENTS].asstr()[:])
        distance = np.array(f[layout.DISTANCE], dtype=np.float64)
        leaders = np.array(f[layout.LEADERS], dtype=np.int64)
        offsets = np.array(f[layout.OFFSETS], dtype=np.float64)
        edges_from = np.array(f[layout.EDGES_FROM], dtype=np.int64)
        edges_to = np.array(f[layout.EDGES_TO], dtype=np.int64)
        edges_weight = np.array(f[layout.EDGES_WEIGHT], dtype=np.float64)
        plan_sha256 = str(f.attrs[layout.ATTR_PLAN_SHA256])
        plan_name = str(f.attrs[layout.ATTR_PLAN_NAME])
        control_period = float(f.attrs[layout.ATTR_CONTROL_PERIOD])
        ticks_per_second = int(f.attrs[layout.ATTR_TICKS_PER_SECOND])
    except (KeyError, OSError, ValueError, TypeError) as exc:
        raise ArtifactError(f"{path}: damaged or incomplete plan file: {exc}") from exc

    n = len(events)
    if distance.shape != (n, n) or leaders.shape != (n,) or offsets.shape != (n,):
        raise ArtifactError(
            f"{path}: damaged plan file: {n} events but distance {distance.shape}, "
            f"leaders {leaders.shape}, offsets {offsets.shape}"
        )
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
    )
