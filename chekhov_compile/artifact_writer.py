"""Writer of the qualitative control plan (QCP) HDF5 artifact, atomically and deterministically.

The layout's names live in :mod:`chekhov_run.io.layout`; the reader is :func:`chekhov_run.load`.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from chekhov_compile.exceptions import ArtifactWriteError
from chekhov_compile.flowtubes.controllability import ChainTubes, ShiftedTubes, tube_shape
from chekhov_compile.footholds import Frames
from chekhov_compile.provenance import options_json
from chekhov_compile.stn import seconds_to_ticks
from chekhov_run.io import layout
from chekhov_run.io.atomic import atomic_output

if TYPE_CHECKING:
    from chekhov_compile.compiler import CompiledPlan
    from chekhov_compile.contingent import Contingency
    from chekhov_compile.footholds import CompiledFoothold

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
    n = len(network.event_names)
    from_start = np.array([network.window_seconds(0, i) for i in range(n)]).reshape(n, 2)
    _dataset(f, layout.FROM_START, from_start, compress=n > 512)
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
    if compiled.activities:
        _write_activities(f, compiled)
    _write_footholds(f, compiled.footholds)


def _write_footholds(f: h5py.File, footholds: Sequence[CompiledFoothold]) -> None:
    """Write the foothold table (``footholds/…``): F rows, F = 0 for a plan without any."""
    count = len(footholds)
    _text_dataset(f, layout.FOOTHOLD_NAME, [h.name for h in footholds])
    _text_dataset(f, layout.FOOTHOLD_LANDING, [h.landing for h in footholds])
    regions = np.array([h.region for h in footholds], dtype=np.float64).reshape(count, 2, 2)
    asked = np.array([h.region_asked for h in footholds], dtype=np.float64).reshape(count, 2, 2)
    nominal = np.array([h.nominal for h in footholds], dtype=np.float64).reshape(count, 2)
    _dataset(f, layout.FOOTHOLD_REGION, regions)
    _dataset(f, layout.FOOTHOLD_REGION_ASKED, asked)
    _dataset(f, layout.FOOTHOLD_NOMINAL, nominal)
    _text_dataset(f, layout.FOOTHOLD_SWING, [",".join(h.swing) for h in footholds])
    _text_dataset(f, layout.FOOTHOLD_NOTE, [h.note for h in footholds])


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


def _ragged_rows(arrays: list[np.ndarray], width: int) -> tuple[np.ndarray, np.ndarray]:
    """Return ``arrays`` stacked, and the (len + 1,) offsets of each one's rows."""
    offsets = np.zeros(len(arrays) + 1, dtype=np.int64)
    np.cumsum([len(a) for a in arrays], out=offsets[1:])
    shape = (0, width) if width else (0,)
    values = np.concatenate(arrays) if arrays and offsets[-1] else np.zeros(shape)
    return values, offsets


def _write_activities(f: h5py.File, compiled: CompiledPlan) -> None:
    """Write the activity table (``activities/…``) and each distinct tube shape once."""
    results = compiled.activities
    network = compiled.network
    by_name = {r.name: r for r in results}
    shapes: dict[int, int] = {}  # id(base tubes) -> shape index
    bases: list[ChainTubes] = []
    shape_of, shift_of, nominal_of = [], [], []

    def shape_index(base: ChainTubes) -> int:
        if id(base) not in shapes:
            shapes[id(base)] = len(bases)
            bases.append(base)
        return shapes[id(base)]

    for r in results:
        base = tube_shape(r.tubes)
        shift = r.tubes.shift if isinstance(r.tubes, ShiftedTubes) else 0.0
        shape_of.append(shape_index(base))
        shift_of.append(shift)
    for r in results:  # nominal tubes after every region tube: old plans' shapes unchanged
        nominal = tube_shape(r.tubes).nominal
        nominal_of.append(-1 if nominal is None else shape_index(nominal))

    def text(name: str, values: list[str]) -> None:
        _text_dataset(f, name, values)

    def column(name: str, values: object, dtype: type = np.float64) -> None:
        _dataset(f, name, np.asarray(values, dtype=dtype), compress=len(results) > 64)

    text(layout.ACT_NAME, [r.activity.name for r in results])
    text(layout.ACT_SYSTEM, [r.activity.system for r in results])
    text(layout.ACT_START, [r.activity.start for r in results])
    text(layout.ACT_FINISH, [r.activity.finish for r in results])
    text(layout.ACT_PREDECESSOR, [r.predecessor or "" for r in results])
    text(layout.ACT_SUCCESSOR, [r.activity.next or "" for r in results])
    text(layout.ACT_NOTE, [r.note or "" for r in results])
    column(layout.ACT_KP, [r.kp for r in results])
    column(layout.ACT_KD, [r.kd for r in results])
    column(layout.ACT_Y_SET_LIMITS, [r.y_set_limits for r in results])
    column(layout.ACT_YD_SET_LIMITS, [r.yd_set_limits for r in results])
    column(layout.ACT_V_LIMITS, [r.v_limits for r in results])
    column(layout.ACT_PLAN_WINDOW, [r.plan_window for r in results])
    column(
        layout.ACT_DYNAMICS_WINDOW,
        [_window((r.dynamics.first, r.dynamics.last)) for r in results],
    )
    column(layout.ACT_KEPT_WINDOW, [r.kept for r in results])
    column(
        layout.ACT_CONTROLLABLE_WINDOW,
        [network.window_seconds(r.start_index, r.finish_index) for r in results],
    )
    column(
        layout.ACT_JOINT_WINDOW,
        [(np.nan, np.nan) if r.joint is None else r.joint[2:] for r in results],
    )
    column(
        layout.ACT_SUCCESSOR_WINDOW,
        [
            (np.nan, np.nan)
            if r.activity.next is None
            else network.window_seconds(r.finish_index, by_name[r.activity.next].finish_index)
            for r in results
        ],
    )
    goals, goal_offsets = _ragged_rows([np.asarray(r.goal, dtype=np.float64) for r in results], 2)
    column(layout.ACT_GOAL_VERTICES, goals)
    column(layout.ACT_GOAL_OFFSETS, goal_offsets, np.int64)
    inits = [np.zeros((0, 2)) if r.init is None else np.asarray(r.init) for r in results]
    init_vertices, init_offsets = _ragged_rows(inits, 2)
    column(layout.ACT_INIT_VERTICES, init_vertices)
    column(layout.ACT_INIT_OFFSETS, init_offsets, np.int64)
    durations, step_offsets = _ragged_rows([np.asarray(r.durations) for r in results], 0)
    column(layout.ACT_STEP_OFFSETS, step_offsets, np.int64)
    column(layout.ACT_DURATIONS, durations)
    allowed, _ = _ragged_rows([np.asarray(r.allowed) for r in results], 0)
    column(layout.ACT_ALLOWED, allowed.astype(np.uint8), np.uint8)
    column(layout.ACT_SHAPE, shape_of, np.int64)
    column(layout.ACT_SHIFT, shift_of)
    frames = compiled.frames
    names = [r.name for r in results]
    if frames is None:  # a CompiledPlan built by hand: no footholds
        frames = Frames(
            {n: -1 for n in names}, {n: -1 for n in names}, {n: -1 for n in names}, frozenset()
        )
    column(layout.ACT_AXIS, [frames.axis[n] for n in names], np.int8)
    column(layout.ACT_FOOTHOLD, [frames.frame[n] for n in names], np.int64)
    column(layout.ACT_REGION_OF, [frames.region_of[n] for n in names], np.int64)
    column(layout.ACT_NOMINAL_SHAPE, nominal_of, np.int64)
    for k, base in enumerate(bases):
        _write_shape(f.create_group(f"{layout.SHAPES}/{k:04d}"), base)


def _write_shape(g: h5py.Group, base: ChainTubes) -> None:
    """Write one tube shape: every tube's goal, cross sections and fan-out rows."""
    tubes = base.tubes
    _dataset(g, layout.SHAPE_AREA_LOSS, np.array([t.sections.area_loss for t in tubes]))
    goal_offsets = np.zeros(len(tubes) + 1, dtype=np.int64)
    np.cumsum([len(t.goal) for t in tubes], out=goal_offsets[1:])
    _dataset(g, layout.TUBE_GOAL_VERTICES, np.concatenate([t.goal for t in tubes]))
    _dataset(g, layout.TUBE_GOAL_OFFSETS, goal_offsets)
    vertices = np.concatenate([t.sections.vertices for t in tubes]).reshape(-1, 2)
    offsets = [np.zeros(1, dtype=np.int64)]
    start = 0
    for t in tubes:
        offsets.append(np.asarray(t.sections.offsets[1:], dtype=np.int64) + start)
        start += int(t.sections.offsets[-1])
    big = len(vertices) > 1024
    _dataset(g, layout.TUBE_SECTION_VERTICES, vertices, compress=big)
    _dataset(g, layout.TUBE_SECTION_OFFSETS, np.concatenate(offsets), compress=big)
    serves = np.array(
        [(i, s, j) for i, t in enumerate(tubes) for s, j in t.successors], dtype=np.int64
    ).reshape(-1, 3)
    _dataset(g, layout.TUBE_SERVES, serves)
