"""Writer of the qualitative control plan (QCP) HDF5 artifact, atomically and deterministically.

The layout's names live in :mod:`chekhov_run.io.layout`; the reader is :func:`chekhov_run.load`.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from chekhov_compile.exceptions import ArtifactWriteError
from chekhov_compile.provenance import options_json
from chekhov_compile.stn import seconds_to_ticks
from chekhov_run.io import layout
from chekhov_run.io.atomic import atomic_output

if TYPE_CHECKING:
    from chekhov_compile.compiler import CompiledPlan
    from chekhov_compile.contingent import Contingency
    from chekhov_compile.flowtubes.tubes import ActivityTubes

COMPILER_NAME = "chekhov qsp-compile 0.1.0"


def write_artifact(path: str | Path, compiled: CompiledPlan) -> Path:
    """Write ``compiled`` to ``path`` atomically: a temporary file in the same folder, then rename.

    An interrupted write never leaves a partial file at ``path``, and an existing file
    there is replaced only once the new one is complete.

    Args:
        path: the output ``.qcp.h5`` file.
        compiled: the compiled plan.

    Returns:
        The output path.

    Raises:
        ArtifactWriteError: the folder does not exist or is not writable.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise ArtifactWriteError(f"{path}: output folder {folder} does not exist")
    try:
        with atomic_output(path) as tmp, h5py.File(tmp, "w", libver=layout.LIBVER) as f:
            _fill(f, compiled)
            _inline_text_attributes(f)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise ArtifactWriteError(f"{path}: cannot write in {folder}: {reason}") from exc
    return path


def _dataset(group: h5py.Group, name: str, data: object, *, compress: bool = False) -> None:
    """Create dataset ``name`` with a fletcher32 checksum on every chunk (when it has data).

    HDF5 filters need chunked storage, which an empty or scalar dataset cannot have: an
    empty one holds no bytes (its shape is in the checksummed object header), and the only
    scalar one, the plan source, is covered by the ``plan_sha256`` attribute.
    """
    array = np.asarray(data)
    if array.size == 0 or array.ndim == 0:
        group.create_dataset(name, data=array)
        return
    extra = {"compression": "gzip", "compression_opts": 4, "shuffle": True} if compress else {}
    group.create_dataset(name, data=array, fletcher32=True, **extra)


def _text_dataset(f: h5py.File, name: str, values: list[str]) -> None:
    """Write ``values`` as fixed-length UTF-8 (variable-length text cannot be filtered)."""
    encoded = [v.encode() for v in values]
    width = max((len(v) for v in encoded), default=1) or 1
    data = np.array(encoded, dtype=h5py.string_dtype("utf-8", width))
    if data.size == 0:
        f.create_dataset(name, data=data)
        return
    f.create_dataset(name, data=data, fletcher32=True)


def _inline_text_attributes(f: h5py.File) -> None:
    """Store every text attribute as fixed-length UTF-8, inside its checksummed object header.

    h5py writes a ``str`` attribute as variable-length text, whose bytes live in the
    global heap, which HDF5 does not checksum.
    """
    objects: list[h5py.HLObject] = [f]
    f.visit(lambda name: objects.append(f[name]))
    for obj in objects:
        for key in sorted(obj.attrs):
            value = obj.attrs[key]
            if isinstance(value, str):
                encoded = value.encode()
                dtype = h5py.string_dtype("utf-8", max(len(encoded), 1))
                obj.attrs.create(key, np.array(encoded, dtype=dtype))


def _fill(f: h5py.File, compiled: CompiledPlan) -> None:
    network = compiled.network
    f.attrs[layout.ATTR_FORMAT] = layout.FORMAT
    f.attrs[layout.ATTR_FORMAT_VERSION] = layout.FORMAT_VERSION
    f.attrs[layout.ATTR_PLAN_NAME] = compiled.plan_name
    f.attrs[layout.ATTR_CONTROL_PERIOD] = float(compiled.control_period)
    f.attrs[layout.ATTR_TICKS_PER_SECOND] = int(compiled.ticks_per_second)
    f.attrs[layout.ATTR_PLAN_SHA256] = hashlib.sha256(compiled.plan_text.encode()).hexdigest()
    f.attrs[layout.ATTR_COMPILER] = COMPILER_NAME
    f.attrs[layout.ATTR_TUBE_METHOD] = compiled.method
    f.attrs[layout.ATTR_TUBE_KIND] = compiled.tube_kind
    f.attrs[layout.ATTR_PLAN_MODEL_SHA256] = compiled.plan_model_sha256
    f.attrs[layout.ATTR_COMPILE_OPTIONS] = options_json(compiled.method, compiled.tube_kind)

    # The one scalar dataset: variable-length text, covered by plan_sha256.
    f.create_dataset(layout.PLAN_SOURCE, data=compiled.plan_text, dtype=h5py.string_dtype())
    _text_dataset(f, layout.EVENTS, list(network.event_names))
    distance = np.asarray(network.distance_seconds, dtype=np.float64)  # (n, n) [s]
    _dataset(f, layout.DISTANCE, distance, compress=distance.size > 1024)
    _dataset(f, layout.LEADERS, np.asarray(network.leaders, dtype=np.int64))
    tps = compiled.ticks_per_second
    _dataset(f, layout.OFFSETS, np.asarray(network.offsets_ticks, dtype=np.float64) / tps)
    edges = network.dispatchable_edges
    _dataset(f, layout.EDGES_FROM, np.array([e[0] for e in edges], dtype=np.int64))
    _dataset(f, layout.EDGES_TO, np.array([e[1] for e in edges], dtype=np.int64))
    ticks = np.array([e[2] for e in edges], dtype=np.int64)
    _dataset(f, layout.EDGES_WEIGHT_TICKS, ticks)
    _dataset(f, layout.EDGES_WEIGHT, ticks.astype(np.float64) / tps)
    if compiled.contingency is not None:
        _write_contingency(f, compiled.contingency, tps)
    for i, result in enumerate(compiled.activities):
        _write_activity(f.create_group(f"{layout.ACTIVITIES}/{i:04d}"), result, compiled)


def _ticks(seconds: float) -> int:
    ticks = seconds_to_ticks(seconds)
    assert isinstance(ticks, int), "a contingent link's bounds are finite"
    return ticks


def _write_contingency(f: h5py.File, contingency: Contingency, tps: int) -> None:
    """Write the contingent links, the DC network's waits and edges (``temporal/contingent``)."""
    links, network = contingency.links, contingency.network
    _text_dataset(f, layout.CONT_EVENTS, list(network.event_names))

    def ints(name: str, values: list[int]) -> None:
        _dataset(f, name, np.array(values, dtype=np.int64))

    def seconds(name: str, values: list[float]) -> None:
        _dataset(f, name, np.array(values, dtype=np.float64))

    ints(layout.CONT_LINK_CONSTRAINT, [link.constraint for link in links])
    ints(layout.CONT_LINK_FROM, [link.activation for link in links])
    ints(layout.CONT_LINK_TO, [link.contingent for link in links])
    seconds(layout.CONT_LINK_MIN, [link.lo for link in links])
    seconds(layout.CONT_LINK_MAX, [link.hi for link in links])
    ints(layout.CONT_LINK_MIN_TICKS, [_ticks(link.lo) for link in links])
    ints(layout.CONT_LINK_MAX_TICKS, [_ticks(link.hi) for link in links])
    seconds(layout.CONT_LINK_LEAD, [link.lead for link in links])
    seconds(layout.CONT_LINK_ACCURACY, [link.accuracy for link in links])
    ints(layout.CONT_LINK_PREDICTION, list(contingency.predictions))
    waits = network.waits
    ints(layout.CONT_WAIT_WAITER, [w.waiter for w in waits])
    ints(layout.CONT_WAIT_ANCHOR, [w.activation for w in waits])
    ints(layout.CONT_WAIT_RELEASE, [w.contingent for w in waits])
    ints(layout.CONT_WAIT_LINK, [contingency.link_of[w.link] for w in waits])
    delays = np.array([w.delay_ticks for w in waits], dtype=np.int64)
    _dataset(f, layout.CONT_WAIT_DELAY_TICKS, delays)
    _dataset(f, layout.CONT_WAIT_DELAY, delays.astype(np.float64) / tps)
    edges = network.edges
    ints(layout.CONT_EDGES_FROM, [e[0] for e in edges])
    ints(layout.CONT_EDGES_TO, [e[1] for e in edges])
    weights = np.array([e[2] for e in edges], dtype=np.int64)
    _dataset(f, layout.CONT_EDGES_WEIGHT_TICKS, weights)
    _dataset(f, layout.CONT_EDGES_WEIGHT, weights.astype(np.float64) / tps)


def _window(value: tuple[float | None, float | None]) -> np.ndarray:
    lo, hi = value
    return np.array([np.nan if lo is None else lo, np.nan if hi is None else hi])


def _write_activity(g: h5py.Group, result: ActivityTubes, compiled: CompiledPlan) -> None:
    """Write one activity's attributes, windows and tubes (layout: ``chekhov_run.io.layout``)."""
    activity = result.activity
    a = g.attrs
    a[layout.ACT_NAME] = activity.name
    a[layout.ACT_SYSTEM] = activity.system
    a[layout.ACT_START] = activity.start
    a[layout.ACT_FINISH] = activity.finish
    a[layout.ACT_PREDECESSOR] = result.predecessor or ""
    a[layout.ACT_SUCCESSOR] = activity.next or ""
    a[layout.ACT_KP] = result.kp
    a[layout.ACT_KD] = result.kd
    a[layout.ACT_Y_SET_LIMITS] = np.array(result.y_set_limits)
    a[layout.ACT_YD_SET_LIMITS] = np.array(result.yd_set_limits)
    a[layout.ACT_V_LIMITS] = np.array(result.v_limits)
    a[layout.ACT_PLAN_WINDOW] = np.array(result.plan_window)
    a[layout.ACT_DYNAMICS_WINDOW] = _window((result.dynamics.first, result.dynamics.last))
    a[layout.ACT_KEPT_WINDOW] = np.array(result.kept)
    a[layout.ACT_CONTROLLABLE_WINDOW] = np.array(
        compiled.network.window_seconds(result.start_index, result.finish_index)
    )
    a[layout.ACT_JOINT_WINDOW] = (
        np.array([np.nan, np.nan]) if result.joint is None else np.array(result.joint[2:])
    )
    a[layout.ACT_NOTE] = result.note or ""
    a[layout.ACT_AREA_LOSS] = np.array([t.sections.area_loss for t in result.tubes.tubes])
    _dataset(g, layout.ACT_GOAL, result.goal)
    if result.init is not None:
        _dataset(g, layout.ACT_INIT, result.init)
    _dataset(g, layout.ACT_DURATIONS, result.durations)
    _dataset(g, layout.ACT_ALLOWED, result.allowed.astype(np.uint8))

    tubes = result.tubes.tubes
    goal_offsets = np.zeros(len(tubes) + 1, dtype=np.int64)
    np.cumsum([len(t.goal) for t in tubes], out=goal_offsets[1:])
    _dataset(g, layout.TUBE_GOAL_VERTICES, np.concatenate([t.goal for t in tubes]))
    _dataset(g, layout.TUBE_GOAL_OFFSETS, goal_offsets)
    vertices = np.concatenate([t.sections.vertices for t in tubes]).reshape(-1, 2)
    offsets = [np.zeros(1, dtype=np.int64)]
    base = 0
    for t in tubes:
        offsets.append(np.asarray(t.sections.offsets[1:], dtype=np.int64) + base)
        base += int(t.sections.offsets[-1])
    big = len(vertices) > 1024
    _dataset(g, layout.TUBE_SECTION_VERTICES, vertices, compress=big)
    _dataset(g, layout.TUBE_SECTION_OFFSETS, np.concatenate(offsets), compress=big)
    serves = np.array(
        [(i, s, j) for i, t in enumerate(tubes) for s, j in t.successors], dtype=np.int64
    ).reshape(-1, 3)
    _dataset(g, layout.TUBE_SERVES, serves)
