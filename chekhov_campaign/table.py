"""The campaign's results on disk: an HDF5 table, one row per run, appended as batches finish.

Layout (``runs.h5``): one resizable 1-D dataset per column of its :class:`Schema` at the
root, and the attributes ``format`` (the schema's), ``version`` and ``rows``, the number of
rows committed. A row is one executor's run in one trial (and bin, and artifact), keyed by
``campaign`` (the campaign's hash, :func:`~chekhov_campaign.campaign.campaign_hash`) and
the schema's ``key``. A trial's rows are appended together, so a trial is on disk whole or
not at all. The schemas: :data:`~.ideal.IDEAL`, :data:`~.biped_campaign.BIPED`,
:data:`~.kick_campaign.KICK`.

An append opens the file, writes the rows past ``rows``, flushes, then raises ``rows`` and
closes it. A process killed in between leaves ``rows`` at the last whole batch: the rows
past it are ignored and overwritten by the next append, so a SIGKILL loses at most the
batch being written. The file is created complete (written beside, then renamed).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any, TypeVar

import h5py
import numpy as np

from chekhov_run.exceptions import CampaignError
from chekhov_run.io.atomic import atomic_output

__all__ = [
    "TEXT",
    "Schema",
    "append_records",
    "create_table",
    "read_records",
    "record_of",
    "result_of",
]

_TEXT = h5py.string_dtype("utf-8")
_CHUNK = 1024  # rows per chunk
#: Columns holding text (decoded on reading).
TEXT = _TEXT


@dataclass(frozen=True)
class Schema:
    """A kind of results table: its format name, version, columns and row key.

    Attributes:
        format: the ``format`` attribute of its files.
        version: the ``version`` attribute.
        columns: the columns and their types; ``campaign`` and ``run`` among them.
        key: the columns naming a row within a campaign (the first of duplicates wins).
        trial: the columns naming a trial (a leading part of ``key``): a trial's rows
            are appended together, so it is on disk whole or not at all.
    """

    format: str
    version: int
    columns: Mapping[str, Any]
    key: tuple[str, ...]
    trial: tuple[str, ...] = ("run",)


LOCK_WAIT = 10.0  # [s] to wait for a file another process has open


def create_table(path: Path, schema: Schema) -> None:
    """Create an empty results table at ``path`` (atomically: never a half file).

    Raises:
        OSError: the folder is missing or not writable.
    """
    with atomic_output(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = schema.format
        f.attrs["version"] = schema.version
        f.attrs["rows"] = 0
        for name, dtype in schema.columns.items():
            f.create_dataset(name, shape=(0,), maxshape=(None,), dtype=dtype, chunks=(_CHUNK,))


def _open(path: Path, mode: str, schema: Schema) -> h5py.File:
    """Open a results table, checking that it is one.

    A file another process holds open (HDF5 locks it: someone reading the results) is
    tried again for up to :data:`LOCK_WAIT`.
    """
    deadline = time.monotonic() + LOCK_WAIT
    while True:
        try:
            f = h5py.File(path, mode)
            break
        except OSError as exc:
            if "lock" in str(exc).lower() and time.monotonic() < deadline:
                time.sleep(0.05)
                continue
            error = exc
        raise CampaignError(
            f"{path}: cannot open the campaign's results ({error}); if it is damaged, move it "
            "away to start the campaign over"
        ) from error
    found = f.attrs.get("format")
    found = found.decode() if isinstance(found, bytes) else found
    missing = [c for c in schema.columns if c not in f]
    if (
        found != schema.format
        or f.attrs.get("version") != schema.version
        or missing
        or "rows" not in f.attrs
    ):
        f.close()
        raise CampaignError(
            f"{path}: not a campaign results file of format {schema.format!r} version "
            f"{schema.version} (format {found!r}, missing columns {missing}); choose another "
            "output folder"
        )
    return f


def append_records(path: Path, records: Sequence[Mapping[str, Any]], schema: Schema) -> None:
    """Append rows given as ``{column: value}`` and commit them (flushed, then counted).

    Raises:
        CampaignError: the file is not a results table of ``schema`` or cannot be opened.
    """
    if not records:
        return
    with _open(path, "r+", schema) as f:
        n = int(f.attrs["rows"])
        k = len(records)
        for name, dtype in schema.columns.items():
            dataset = f[name]
            dataset.resize((n + k,))  # drops an uncommitted tail left by a killed append
            dataset[n : n + k] = np.array([r[name] for r in records], dtype=dtype)
        f.flush()  # the rows are on disk before they are counted
        f.attrs["rows"] = n + k
        f.flush()


def read_records(path: Path, campaign: str, schema: Schema) -> list[dict[str, Any]]:
    """Return the committed rows of ``campaign`` as dicts, in file order, text decoded.

    Of rows with the same ``schema.key`` only the first is kept.

    Raises:
        CampaignError: the file is not a results table of ``schema`` or cannot be opened.
    """
    with _open(path, "r", schema) as f:
        n = int(f.attrs["rows"])
        data = {name: f[name][:n] for name in schema.columns}
    keep = np.flatnonzero(data["campaign"] == campaign.encode("ascii"))
    out: list[dict[str, Any]] = []
    seen: set[tuple[Any, ...]] = set()
    for i in keep:
        record = {c: _value(data[c][i], schema.columns[c]) for c in schema.columns}
        key = tuple(record[c] for c in schema.key)
        if key in seen:
            continue
        seen.add(key)
        out.append(record)
    return out


def _value(cell: Any, dtype: Any) -> Any:
    """A cell as a Python value: text decoded, numbers as int or float."""
    if dtype is _TEXT or dtype == "S64":
        return _text(cell)
    if np.issubdtype(np.dtype(dtype), np.integer):
        return int(cell)
    return float(cell)


def _text(value: object) -> str:
    """Decode an HDF5 string cell."""
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


ResultT = TypeVar("ResultT")


def record_of(result: Any, flags: tuple[str, ...] = ()) -> dict[str, Any]:
    """Return a run's result (a dataclass with a ``trial`` field) as a row ``{column: value}``.

    Its fields are the columns, ``trial`` written as ``run`` and the boolean ``flags`` as
    1 / 0 (``campaign`` and ``seed`` are the store's to add).
    """
    record = asdict(result)
    record["run"] = record.pop("trial")
    for name in flags:
        record[name] = int(record[name])
    return record


def result_of(
    cls: Callable[..., ResultT], row: Mapping[str, Any], flags: tuple[str, ...] = ()
) -> ResultT:
    """Return a row written by :func:`record_of` as the result (dataclass ``cls``) it records."""
    names = [f.name for f in fields(cls) if f.name != "trial"]  # type: ignore[arg-type]
    values = {name: row[name] for name in names}
    values.update({name: bool(row[name]) for name in flags})
    return cls(trial=int(row["run"]), **values)
