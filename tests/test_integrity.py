"""Integrity: every dataset of an artifact is checksummed, and a flipped byte is refused.

A byte flipped inside a dataset's stored chunks fails its fletcher32 checksum; one in the
metadata fails HDF5's own metadata checksums (``layout.LIBVER``) or the reader's checks;
one elsewhere (unused bytes) changes nothing: the plan then loads equal to the original.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import CompiledPlans

from chekhov_run import load
from chekhov_run.exceptions import ArtifactError
from chekhov_run.io import layout
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan

QCP_RUN = Path(sys.executable).parent / "qcp-run"

#: A child process's loop: ``qcp-run info PATH`` for every path argument, through the CLI's
#: own app; prints ``{path: [exit code, stderr, the exception's type or null]}`` as JSON.
RUN_INFO = """
import json, sys
from typer.testing import CliRunner
from chekhov_run.cli import app
runner = CliRunner()
runs = {}
for path in sys.argv[1:]:
    result = runner.invoke(app, ["info", path])
    bug = result.exception is not None and not isinstance(result.exception, SystemExit)
    runs[path] = [result.exit_code, result.stderr, type(result.exception).__name__ if bug else None]
print(json.dumps(runs))
"""
QSP_COMPILE = Path(sys.executable).parent / "qsp-compile"
SECTIONS = f"/{layout.SHAPES}/0000/{layout.TUBE_SECTION_VERTICES}"


@pytest.fixture(scope="module")
def good(compiled_plans: CompiledPlans) -> Path:
    return compiled_plans.artifact("one-activity")


def dataset_ranges(path: Path) -> dict[str, list[tuple[int, int]]]:
    """Return each dataset's stored bytes as [start, end) file offsets, from h5py's low level."""
    ranges: dict[str, list[tuple[int, int]]] = {}

    def visit(name: str, obj: object) -> None:
        if not isinstance(obj, h5py.Dataset):
            return
        dsid = obj.id
        spans: list[tuple[int, int]] = []
        if obj.chunks is not None:
            for i in range(dsid.get_num_chunks()):
                info = dsid.get_chunk_info(i)
                spans.append((info.byte_offset, info.byte_offset + info.size))
        elif dsid.get_offset() is not None:
            offset = dsid.get_offset()
            spans.append((offset, offset + dsid.get_storage_size()))
        ranges["/" + name] = spans

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return ranges


def in_dataset(ranges: dict[str, list[tuple[int, int]]], offset: int) -> str | None:
    for name, spans in ranges.items():
        if any(lo <= offset < hi for lo, hi in spans):
            return name
    return None


def global_heaps(data: bytes) -> list[tuple[int, int]]:
    """Return the global heap collections' [start, end): where variable-length text lives.

    A collection starts with ``GCOL``, a version byte, 3 reserved bytes and its size (8
    bytes, little-endian), the format specification's section III.E.
    """
    spans = []
    start = data.find(b"GCOL")
    while start >= 0:
        size = int.from_bytes(data[start + 8 : start + 16], "little")
        spans.append((start, start + size))
        start = data.find(b"GCOL", start + 1)
    return spans


def same(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (a != a and b != b)
    if dataclasses.is_dataclass(a) and type(a) is type(b):  # NaN fields: equal when both NaN
        return all(same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def assert_same_plan(loaded: QualitativeControlPlan, original: QualitativeControlPlan) -> None:
    """Every field of the plan and of each activity, its tubes, every array element, is equal."""
    for f in dataclasses.fields(QualitativeControlPlan):
        if f.name in ("path", "activities") or not f.compare:
            continue
        assert same(getattr(loaded, f.name), getattr(original, f.name)), f.name
    assert list(loaded.activities) == list(original.activities)
    for name, activity in original.activities.items():
        other: ActivityPlan = loaded.activities[name]
        for f in dataclasses.fields(ActivityPlan):
            if f.name != "store":  # the file's shape cache: its tubes are compared below
                assert same(getattr(other, f.name), getattr(activity, f.name)), (name, f.name)
        tubes = ("tube_goals", "serves", "area_loss")
        for tube in tubes:
            assert same(getattr(other, tube), getattr(activity, tube)), (name, tube)
        assert same(other.packed_sections(), activity.packed_sections()), name


@pytest.mark.parametrize("plan", ["one-activity", "contingent-wait"])
def test_every_non_empty_dataset_has_a_fletcher32_checksum(
    plan: str, compiled_plans: CompiledPlans
) -> None:
    with h5py.File(compiled_plans.artifact(plan), "r") as f:
        # Superblock 3 (libver v110): checksummed superblock and version 2 object headers.
        assert f.id.get_create_plist().get_version()[0] == 3
        unprotected = []

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Dataset) and not obj.fletcher32:
                if obj.shape and obj.size:
                    unprotected.append(name)
                elif obj.shape:  # empty: no stored byte a flip could change
                    assert obj.id.get_storage_size() == 0, name
            if hasattr(obj, "attrs"):
                for key, value in obj.attrs.items():
                    # Text attributes live in the checksummed object header, not the heap.
                    assert not isinstance(value, str), (name, key)

        f.visititems(visit)
        assert unprotected == []
        assert f[layout.PLAN_SOURCE].shape == ()  # the one scalar: under plan_sha256


@pytest.mark.parametrize(
    "dataset",
    [
        SECTIONS,  # gzip-compressed, several chunks
        "/" + layout.EVENTS,  # fixed-length text
        "/" + layout.EDGES_WEIGHT_TICKS,  # stored, but not otherwise read by the loader
        "/" + layout.ACT_ALLOWED,  # uint8
        "/" + layout.ACT_SHIFT,  # an activity's translation of its shape
    ],
)
def test_a_flip_in_a_dataset_names_it(dataset: str, good: Path, tmp_path: Path) -> None:
    (lo, hi), *_ = dataset_ranges(good)[dataset]
    data = bytearray(good.read_bytes())
    data[(lo + hi) // 2] ^= 0x01
    path = tmp_path / "flip.qcp.h5"
    path.write_bytes(bytes(data))
    with pytest.raises(ArtifactError) as info:
        load(path)
    message = str(info.value)
    assert message.startswith(f"{path}: damaged plan file: dataset {dataset} fails its")
    assert "fletcher32" in message and "\n" not in message
    for command in ([str(QCP_RUN), "info"], [str(QSP_COMPILE), "check", "--samples", "5"]):
        result = subprocess.run([*command, str(path)], capture_output=True, text=True, timeout=120)
        assert result.returncode == 1 and result.stdout == "", (command, result)
        lines = result.stderr.splitlines()
        assert len(lines) == 1 and lines[0].endswith(message), (command, result.stderr)


def test_a_dataset_without_its_checksum_is_refused(good: Path, tmp_path: Path) -> None:
    path = Path(shutil.copy(good, tmp_path / "bare.qcp.h5"))
    with h5py.File(path, "r+") as f:
        data = f[SECTIONS][()]
        del f[SECTIONS]
        f.create_dataset(SECTIONS, data=data)
    with pytest.raises(ArtifactError, match=f"dataset {SECTIONS} has no fletcher32 checksum"):
        load(path)


@pytest.mark.parametrize(
    ("filters", "code"),
    [({"scaleoffset": 0}, 6), ({"compression": 32001, "allow_unknown_filter": True}, 32001)],
    ids=["scale-offset (lossy)", "blosc (a plugin library)"],
)
def test_another_filter_is_refused_before_any_read(
    filters: dict[str, object], code: int, good: Path, tmp_path: Path
) -> None:
    path = Path(shutil.copy(good, tmp_path / "filtered.qcp.h5"))
    with h5py.File(path, "r+") as f:
        data = f[SECTIONS][()]
        del f[SECTIONS]
        f.create_dataset(SECTIONS, data=data, **filters)  # type: ignore[arg-type]
    with pytest.raises(ArtifactError, match=f"refused: {SECTIONS} uses HDF5 filter {code};"):
        load(path)


@pytest.mark.slow
@pytest.mark.parametrize("plan", ["one-activity", "contingent-wait"])
def test_100_flipped_bytes_are_refused_or_provably_harmless(
    plan: str, compiled_plans: CompiledPlans, tmp_path: Path
) -> None:
    good = compiled_plans.artifact(plan)
    original = load(good)
    data = good.read_bytes()
    ranges = dataset_ranges(good)
    heaps = global_heaps(data)
    rng = np.random.default_rng(22)
    positions = sorted(rng.choice(len(data), size=100, replace=False).tolist())
    outcomes: Counter[str] = Counter()
    paths = []
    for offset in positions:
        path = tmp_path / f"flip-{offset}.qcp.h5"
        flipped = bytearray(data)
        flipped[offset] ^= 0xFF
        path.write_bytes(bytes(flipped))
        paths.append(path)
    # ``qcp-run info`` on every copy in one child process (an interpreter per copy costs a
    # third of a second): a hang on any copy trips the child's timeout, a traceback shows
    # as an exception other than the CLI's own exit.
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    done = subprocess.run(
        [sys.executable, "-c", RUN_INFO, *map(str, paths)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    runs = json.loads(done.stdout)
    for offset, path in zip(positions, paths, strict=True):
        exit_code, stderr, exception = runs[str(path)]
        assert exception is None, (offset, exception, stderr)
        where = in_dataset(ranges, offset)
        place = "dataset" if where else "metadata or unused"
        if any(lo <= offset < hi for lo, hi in heaps):
            place = "global heap (the plan source's text)"
        try:
            loaded = load(path)
        except ArtifactError as exc:
            message = str(exc)
            assert "\n" not in message and message.startswith(str(path)), (offset, message)
            assert exit_code == 1 and stderr.splitlines() == [message], (offset, stderr)
            if where is not None and where != "/" + layout.PLAN_SOURCE:
                assert f"dataset {where} fails its fletcher32 checksum" in message, message
            outcomes[f"{place}: refused"] += 1
        else:
            # Loaded: then the byte must lie outside every dataset and change nothing.
            assert where is None, (offset, where)
            assert exit_code == 0, (offset, stderr)
            assert_same_plan(loaded, original)
            outcomes[f"{place}: loaded, equal to the original"] += 1
    stored = sum(hi - lo for spans in ranges.values() for lo, hi in spans)
    print(
        f"\n{plan}: {len(data)} bytes ({stored} in datasets, heaps {heaps}), 100 flips: {outcomes}"
    )
    assert sum(outcomes.values()) == 100
    assert outcomes["dataset: refused"] > 0
