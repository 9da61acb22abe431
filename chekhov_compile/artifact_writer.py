"""Writer of the qualitative control plan (QCP) HDF5 artifact, atomically and deterministically.

The layout's names live in :mod:`chekhov_run.layout`; the reader is :func:`chekhov_run.load`.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from chekhov_compile.exceptions import CompileError
from chekhov_run import layout

if TYPE_CHECKING:
    from chekhov_compile.compiler import CompiledPlan

COMPILER_NAME = "chekhov qsp-compile 0.1.0"


class ArtifactWriteError(CompileError):
    """The output file could not be written (the previous file, if any, is untouched)."""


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
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise ArtifactWriteError(f"{path}: cannot write in {folder}: {exc.strerror}") from exc
    os.close(fd)
    try:
        with h5py.File(tmp_name, "w") as f:
            _fill(f, compiled)
        with open(tmp_name, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp_name, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp_name)
        raise
    return path


def _text_dataset(f: h5py.File, name: str, values: str | list[str]) -> None:
    f.create_dataset(name, data=values, dtype=h5py.string_dtype())


def _fill(f: h5py.File, compiled: CompiledPlan) -> None:
    network = compiled.network
    f.attrs[layout.ATTR_FORMAT] = layout.FORMAT
    f.attrs[layout.ATTR_FORMAT_VERSION] = layout.FORMAT_VERSION
    f.attrs[layout.ATTR_PLAN_NAME] = compiled.plan_name
    f.attrs[layout.ATTR_CONTROL_PERIOD] = float(compiled.control_period)
    f.attrs[layout.ATTR_TICKS_PER_SECOND] = int(compiled.ticks_per_second)
    f.attrs[layout.ATTR_PLAN_SHA256] = hashlib.sha256(compiled.plan_text.encode()).hexdigest()
    f.attrs[layout.ATTR_COMPILER] = COMPILER_NAME

    _text_dataset(f, layout.PLAN_SOURCE, compiled.plan_text)
    _text_dataset(f, layout.EVENTS, list(network.event_names))
    compress = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
    distance = np.asarray(network.distance_seconds, dtype=np.float64)  # (n, n) [s]
    f.create_dataset(
        layout.DISTANCE, data=distance, **(compress if distance.size > 1024 else {})
    )
    f.create_dataset(layout.LEADERS, data=np.asarray(network.leaders, dtype=np.int64))
    tps = compiled.ticks_per_second
    f.create_dataset(
        layout.OFFSETS, data=np.asarray(network.offsets_ticks, dtype=np.float64) / tps
    )
    edges = network.dispatchable_edges
    f.create_dataset(layout.EDGES_FROM, data=np.array([e[0] for e in edges], dtype=np.int64))
    f.create_dataset(layout.EDGES_TO, data=np.array([e[1] for e in edges], dtype=np.int64))
    ticks = np.array([e[2] for e in edges], dtype=np.int64)
    f.create_dataset(layout.EDGES_WEIGHT_TICKS, data=ticks)
    f.create_dataset(layout.EDGES_WEIGHT, data=ticks.astype(np.float64) / tps)
