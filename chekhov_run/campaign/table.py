"""The campaign's results on disk: an HDF5 table, one row per run, appended as batches finish.

Layout (``runs.h5``): one resizable 1-D dataset per column (:data:`COLUMNS`) at the root,
and the attributes ``format`` (:data:`FORMAT`), ``version`` and ``rows``, the number of
rows committed. A row is one executor's run in one bin of one trial, keyed by
``(campaign, run, magnitude, executor)``: ``campaign`` the campaign's hash
(:func:`~chekhov_run.campaign.driver.campaign_hash`), ``run`` the trial's index. A trial's
rows are appended together, so a run is on disk whole or not at all.

An append opens the file, writes the rows past ``rows``, flushes, then raises ``rows`` and
closes it. A process killed in between leaves ``rows`` at the last whole batch: the rows
past it are ignored and overwritten by the next append, so a SIGKILL loses at most the
batch being written. The file is created complete (written beside, then renamed).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from chekhov_run.atomic import atomic_output
from chekhov_run.campaign.runner import RunResult
from chekhov_run.disturbances import StateJump
from chekhov_run.exceptions import CampaignError

__all__ = ["COLUMNS", "FORMAT", "Row", "append_rows", "create_table", "read_rows"]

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


def create_table(path: Path) -> None:
    """Create an empty results table at ``path`` (atomically: never a half file).

    Raises:
        OSError: the folder is missing or not writable.
    """
    with atomic_output(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["version"] = VERSION
        f.attrs["rows"] = 0
        for name, dtype in COLUMNS.items():
            f.create_dataset(name, shape=(0,), maxshape=(None,), dtype=dtype, chunks=(_CHUNK,))


def _open(path: Path, mode: str) -> h5py.File:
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
    missing = [c for c in COLUMNS if c not in f]
    if found != FORMAT or f.attrs.get("version") != VERSION or missing or "rows" not in f.attrs:
        f.close()
        raise CampaignError(
            f"{path}: not a campaign results file of version {VERSION} (format {found!r}, "
            f"missing columns {missing}); choose another output folder"
        )
    return f


def append_rows(path: Path, rows: Sequence[Row]) -> None:
    """Append ``rows`` to the table and commit them (flushed before ``rows`` is raised).

    Raises:
        CampaignError: the file is not a results table or cannot be opened.
    """
    if not rows:
        return
    columns: dict[str, list[Any]] = {name: [] for name in COLUMNS}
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
        for name, value in zip(COLUMNS, values, strict=True):
            columns[name].append(value)
    with _open(path, "r+") as f:
        n = int(f.attrs["rows"])
        k = len(rows)
        for name, dtype in COLUMNS.items():
            dataset = f[name]
            dataset.resize((n + k,))  # drops an uncommitted tail left by a killed append
            dataset[n : n + k] = np.array(columns[name], dtype=dtype)
        f.flush()  # the rows are on disk before they are counted
        f.attrs["rows"] = n + k
        f.flush()


def read_rows(path: Path, campaign: str) -> list[Row]:
    """Return the committed rows of ``campaign``, in file order (the first of duplicates).

    Raises:
        CampaignError: the file is not a results table or cannot be opened.
    """
    with _open(path, "r") as f:
        n = int(f.attrs["rows"])
        data = {name: f[name][:n] for name in COLUMNS}
    keep = np.flatnonzero(data["campaign"] == campaign.encode("ascii"))
    out: list[Row] = []
    seen: set[tuple[int, float, str]] = set()
    for i in keep:
        text = {c: _text(data[c][i]) for c in ("executor", "system", "outcome", "reason")}
        key = (int(data["run"][i]), float(data["magnitude"][i]), text["executor"])
        if key in seen:
            continue
        seen.add(key)
        viable = int(data["viable"][i])
        result = RunResult(
            trial=key[0],
            magnitude=key[1],
            executor=text["executor"],
            jump=StateJump(
                text["system"],
                float(data["jump_time"][i]),
                float(data["dy"][i]),
                float(data["dyd"][i]),
            ),
            outcome=text["outcome"],
            reason=text["reason"],
            retimings=int(data["retimings"][i]),
            viable=None if viable < 0 else bool(viable),
        )
        out.append(Row(campaign, int(data["seed"][i]), int(data["start_seed"][i]), result))
    return out


def _text(value: object) -> str:
    """Decode an HDF5 string cell."""
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)
