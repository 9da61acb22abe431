"""The campaign's results on disk: an HDF5 table, one row per run, appended as batches finish.

Layout (``runs.h5``): one resizable 1-D dataset per column (:data:`COLUMNS`) at the root,
and the attributes ``format`` (:data:`FORMAT`), ``version`` and ``rows``, the number of
rows committed. A row is one executor's run in one bin of one trial, keyed by
``(campaign, run, magnitude, executor)``: ``campaign`` the campaign's hash
(:func:`~chekhov_campaign.driver.campaign_hash`), ``run`` the trial's index. A trial's
rows are appended together, so a run is on disk whole or not at all.

An append opens the file, writes the rows past ``rows``, flushes, then raises ``rows`` and
closes it. A process killed in between leaves ``rows`` at the last whole batch: the rows
past it are ignored and overwritten by the next append, so a SIGKILL loses at most the
batch being written. The file is created complete (written beside, then renamed).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from chekhov_campaign.runner import RunResult
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.exceptions import CampaignError
from chekhov_run.io.atomic import atomic_output

__all__ = [
    "COLUMNS",
    "FORMAT",
    "IDEAL",
    "Row",
    "Schema",
    "append_records",
    "append_rows",
    "create_table",
    "read_records",
    "read_rows",
]

FORMAT = "chekhov-campaign-runs"
VERSION = 1
_TEXT = h5py.string_dtype("utf-8")
#: The columns and their types; ``viable`` is 1 / 0, or −1 when unknown.
COLUMNS: dict[str, Any] = {
    "campaign": "S64",  # hex sha256 of the campaign's options
    "run": np.int64,  # the trial's index
    "seed": np.int64,  # the campaign seed: the run drew from SeedSequence([seed, run])
    "start_seed": np.int64,  # seed of its start state (initial_states(qcp, start_seed))
    "magnitude": np.float64,  # the bin [m/s] or [m]
    "executor": _TEXT,
    "system": _TEXT,  # the jumped system
    "jump_time": np.float64,  # [s]
    "dy": np.float64,  # [m]
    "dyd": np.float64,  # [m/s]
    "outcome": _TEXT,
    "reason": _TEXT,
    "retimings": np.int64,
    "viable": np.int8,
}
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
    """

    format: str
    version: int
    columns: Mapping[str, Any]
    key: tuple[str, ...]


#: The ideal plant's campaigns (:class:`Row`).
IDEAL = Schema(FORMAT, VERSION, COLUMNS, ("run", "magnitude", "executor"))
LOCK_WAIT = 10.0  # [s] to wait for a file another process has open


@dataclass(frozen=True)
class Row:
    """One row: a run's result with its campaign and seeds.

    Attributes:
        campaign: the campaign's hash.
        seed: the campaign seed (the run drew from ``SeedSequence([seed, result.trial])``).
        start_seed: the seed of its start state.
        result: the run.
    """

    campaign: str
    seed: int
    start_seed: int
    result: RunResult


def create_table(path: Path, schema: Schema = IDEAL) -> None:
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


def _open(path: Path, mode: str, schema: Schema = IDEAL) -> h5py.File:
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


def append_rows(path: Path, rows: Sequence[Row]) -> None:
    """Append ``rows`` to the table and commit them (flushed before ``rows`` is raised).

    Raises:
        CampaignError: the file is not a results table or cannot be opened.
    """
    records = []
    for row in rows:
        r = row.result
        values = (
            row.campaign.encode("ascii"),
            r.trial,
            row.seed,
            row.start_seed,
            r.magnitude,
            r.executor,
            r.jump.system,
            r.jump.time,
            r.jump.dy,
            r.jump.dyd,
            r.outcome,
            r.reason,
            r.retimings,
            -1 if r.viable is None else int(r.viable),
        )
        records.append(dict(zip(COLUMNS, values, strict=True)))
    append_records(path, records, IDEAL)


def read_rows(path: Path, campaign: str) -> list[Row]:
    """Return the committed rows of ``campaign``, in file order (the first of duplicates).

    Raises:
        CampaignError: the file is not a results table or cannot be opened.
    """
    out: list[Row] = []
    for record in read_records(path, campaign, IDEAL):
        viable = record["viable"]
        result = RunResult(
            trial=record["run"],
            magnitude=record["magnitude"],
            executor=record["executor"],
            jump=StateJump(record["system"], record["jump_time"], record["dy"], record["dyd"]),
            outcome=record["outcome"],
            reason=record["reason"],
            retimings=record["retimings"],
            viable=None if viable < 0 else bool(viable),
        )
        out.append(Row(campaign, record["seed"], record["start_seed"], result))
    return out


def _text(value: object) -> str:
    """Decode an HDF5 string cell."""
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)
