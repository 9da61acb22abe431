"""Campaigns that outlive their process: batched, on local processes or Dask, resumed.

:func:`run_stored_campaign` runs a campaign (the runs of :func:`~.runner.run_campaign`)
into a folder: each finished batch of trials goes to the results table ``runs.h5``
(:mod:`.table`) at once, keyed by the campaign's hash (:func:`campaign_hash`) and the run
index; the same call again skips the runs already there, so an interrupted campaign
resumes. At the end ``summary.json`` holds the outcomes per executor and bin with their
Wilson intervals, the viability share and the printed table, all read back from the
table: a resumed campaign's summary is the uninterrupted one's.

Where the batches run is a :class:`Backend`: :class:`LocalBackend` (this process, or
forked local processes) or, through :func:`open_backend`, a ``dask.distributed`` cluster
(:mod:`.dask_`, the only module that imports dask). Each run draws from its own
``SeedSequence([seed, run])`` (:func:`~.trials.trials`), so the results do not depend on
the backend, the batching or the order in which batches finish.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import time
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from chekhov_campaign.executors import EXECUTORS
from chekhov_campaign.judge import OUTCOMES
from chekhov_campaign.runner import (
    CampaignResult,
    RunResult,
    check_options,
    map_batches,
    run_batch,
)
from chekhov_campaign.table import Row, append_rows, create_table, read_rows
from chekhov_campaign.trials import Kind, Trial, trials
from chekhov_run.exceptions import CampaignError
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.io.atomic import atomic_output

__all__ = [
    "LOCAL_CLUSTER",
    "RUNS_FILE",
    "SUMMARY_FILE",
    "TASK_SECONDS",
    "Backend",
    "CampaignSpec",
    "LocalBackend",
    "StoredCampaign",
    "batch_size",
    "campaign_hash",
    "campaign_summary",
    "open_backend",
    "parse_address",
    "progress_bar",
    "run_stored_campaign",
]

RUNS_FILE = "runs.h5"
SUMMARY_FILE = "summary.json"
#: The shortest task [s]: Dask spends ~1 ms per task, and huge graphs stall its scheduler.
TASK_SECONDS = 0.1
#: ``--dask local:N``: a LocalCluster of N workers.
LOCAL_CLUSTER = "local:"
#: Batches per worker at least, when the campaign is too small for TASK_SECONDS batches.
_BATCHES_PER_WORKER = 4


@dataclass(frozen=True)
class CampaignSpec:
    """The options that define a campaign (its hash covers them and the plan).

    Attributes:
        magnitudes: the bins, [m/s] (``velocity``) or [m] (``position``).
        runs: trials per bin.
        seed: the campaign seed.
        kind: ``velocity`` or ``position`` jumps.
        executors: the executors compared.
    """

    magnitudes: tuple[float, ...]
    runs: int
    seed: int
    kind: Kind = "velocity"
    executors: tuple[str, ...] = tuple(EXECUTORS)

    def check(self) -> None:
        """Check the options.

        Raises:
            ValueError: no bin, a bin not finite and positive, fewer than 1 run, a
                negative seed, an unknown kind or executor, no executor or one twice.
        """
        if not self.magnitudes or not all(math.isfinite(m) and m > 0 for m in self.magnitudes):
            raise ValueError(f"bins must be finite and positive; got {list(self.magnitudes)}")
        if len(set(self.magnitudes)) != len(self.magnitudes):
            raise ValueError(f"bins must differ; got {list(self.magnitudes)}")
        if self.runs < 1:
            raise ValueError(f"runs must be at least 1; got {self.runs}")
        if not 0 <= self.seed < 2**63:  # SeedSequence takes no negative entropy
            raise ValueError(f"seed must be in [0, 2^63); got {self.seed}")
        if not self.executors or len(set(self.executors)) != len(self.executors):
            raise ValueError(f"executors must be distinct and not none; got {self.executors}")
        check_options(self.kind, self.executors)


def campaign_hash(qcp: QualitativeControlPlan, spec: CampaignSpec) -> str:
    """Return the hex sha256 naming a campaign: the plan's hash and tube kind, the options."""
    key = {
        "plan_sha256": qcp.plan_sha256,
        "tube_kind": qcp.tube_kind,
        "bins": [float(m).hex() for m in spec.magnitudes],  # exact, not a rounded print
        "kind": spec.kind,
        "executors": list(spec.executors),
        "runs": spec.runs,
        "seed": spec.seed,
    }
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


class Backend(Protocol):
    """Where a campaign's batches run."""

    @property
    def workers(self) -> int:
        """Processes that run batches at once."""
        ...

    @property
    def description(self) -> str:
        """One line saying where, for the log."""
        ...

    def map(
        self, qcp: QualitativeControlPlan, batches: Sequence[Sequence[Trial]], spec: CampaignSpec
    ) -> Iterator[list[RunResult]]:
        """Run the batches; yield each one's results as it finishes."""
        ...


@dataclass(frozen=True)
class LocalBackend:
    """Batches in this process (1 worker) or in forked local processes.

    Attributes:
        workers: local processes.
    """

    workers: int = 1

    @property
    def description(self) -> str:
        """Say where the batches run."""
        if self.workers <= 1:
            return "this process"
        return f"{self.workers} local processes"

    def map(
        self, qcp: QualitativeControlPlan, batches: Sequence[Sequence[Trial]], spec: CampaignSpec
    ) -> Iterator[list[RunResult]]:
        """Run the batches; yield each one's results as it finishes."""
        return map_batches(qcp, batches, spec.magnitudes, spec.kind, spec.executors, self.workers)


@contextlib.contextmanager
def open_backend(workers: int = 1, dask: str | None = None) -> Iterator[Backend]:
    """Yield the backend of ``qcp-run campaign``: local processes, or a Dask cluster.

    Args:
        workers: local processes (without ``dask``).
        dask: a scheduler's address (``tcp://host:8786``), or ``local:N`` for a
            ``LocalCluster`` of N single-threaded worker processes on loopback, closed
            on exit. Imports dask only then.

    Yields:
        The backend.

    Raises:
        ValueError: a malformed address (:func:`parse_address`).
        CampaignError: dask is not installed, or no scheduler answers at the address.
    """
    if dask is None:
        yield LocalBackend(workers)
        return
    try:
        from chekhov_campaign import dask_
    except ImportError as exc:
        raise CampaignError(
            f"--dask needs dask.distributed ({exc}); "
            "install it with: pip install 'chekhov[cluster]'"
        ) from exc
    with dask_.connect(dask) as backend:
        yield backend


def parse_address(text: str) -> tuple[str, int]:
    """Split ``--dask``: ``("", N)`` for ``local:N``, else ``(address, 0)``.

    Raises:
        ValueError: ``local:`` without a positive worker count, or an empty address.
    """
    text = text.strip()
    if text.startswith(LOCAL_CLUSTER):
        count = text[len(LOCAL_CLUSTER) :]
        if not count.isdigit() or int(count) < 1:
            raise ValueError(f"--dask {text!r}: expected local:N with N ≥ 1 workers, e.g. local:2")
        return "", int(count)
    if not text:
        raise ValueError("--dask: expected a scheduler address (tcp://host:8786) or local:N")
    return text, 0


def batch_size(trial_seconds: float, remaining: int, workers: int) -> int:
    """Return the trials per task: ≥ :data:`TASK_SECONDS` each, unless that idles a worker.

    Args:
        trial_seconds: one trial's measured time [s].
        remaining: trials to run.
        workers: processes running batches at once.

    Returns:
        A batch size ≥ 1.
    """
    by_time = math.ceil(TASK_SECONDS / max(trial_seconds, 1e-6))
    by_balance = math.ceil(remaining / (_BATCHES_PER_WORKER * max(workers, 1)))
    return max(1, min(by_time, by_balance))


@dataclass(frozen=True)
class StoredCampaign:
    """A campaign run into a folder.

    Attributes:
        result: every run, read back from the table, in (run, bin, executor) order.
        campaign: the campaign's hash.
        skipped: runs found on disk and not run again.
        ran: runs run by this call.
        batch_size: trials per task (0 when nothing was left to run).
        runs_path: the results table.
        summary_path: ``summary.json``.
    """

    result: CampaignResult
    campaign: str
    skipped: int
    ran: int
    batch_size: int
    runs_path: Path
    summary_path: Path


def run_stored_campaign(
    qcp: QualitativeControlPlan,
    spec: CampaignSpec,
    out: Path,
    backend: Backend | None = None,
    *,
    batch: int | None = None,
    say: Callable[[str], None] = lambda line: None,
    progress: Callable[[int, int], None] = lambda done, total: None,
) -> StoredCampaign:
    """Run a campaign into ``out``, resuming from the runs already in ``out/runs.h5``.

    Without ``batch``, the first run left is timed in this process (its results are
    kept) and the rest go out in batches of :func:`batch_size`.

    Args:
        qcp: the plan.
        spec: the campaign.
        out: the folder (created); it may hold other campaigns' runs.
        backend: where batches run (default: this process).
        batch: trials per task (default: measured).
        say: receives one-line status messages (resumed runs, batching).
        progress: receives ``(runs done, runs)`` after each batch written.

    Returns:
        The campaign, read back from disk; ``summary.json`` written.

    Raises:
        ValueError: bad options (:meth:`CampaignSpec.check`).
        CampaignError: the results table is damaged or foreign, or runs are missing at
            the end.
        OSError: ``out`` cannot be written.
    """
    spec.check()
    backend = backend or LocalBackend()
    out.mkdir(parents=True, exist_ok=True)
    path = out / RUNS_FILE
    if not path.exists():
        create_table(path)
    campaign = campaign_hash(qcp, spec)
    drawn = trials(qcp, spec.runs, spec.seed)
    done = _complete_runs(read_rows(path, campaign), spec)
    skipped = len(done)
    if skipped:
        say(
            f"resuming campaign {campaign[:12]}: {skipped} of {spec.runs} runs already in "
            f"{path}, skipped"
        )
    todo = [t for t in drawn if t.index not in done]
    progress(skipped, spec.runs)
    size = 0
    if todo:
        count = skipped

        def write(results: list[RunResult]) -> None:
            nonlocal count
            append_rows(
                path, [Row(campaign, spec.seed, drawn[r.trial].start_seed, r) for r in results]
            )
            count += len({r.trial for r in results})
            progress(count, spec.runs)

        if batch is None:
            start = time.perf_counter()
            write(run_batch(qcp, todo[:1], spec.magnitudes, spec.kind, spec.executors))
            todo = todo[1:]
            batch = batch_size(time.perf_counter() - start, len(todo), backend.workers)
        size = max(1, batch)
        batches = [todo[i : i + size] for i in range(0, len(todo), size)]
        if batches:
            say(
                f"{len(todo)} runs in {len(batches)} tasks of up to {size} on {backend.description}"
            )
        for results in backend.map(qcp, batches, spec):
            write(results)
    rows = read_rows(path, campaign)
    missing = sorted(set(range(spec.runs)) - _complete_runs(rows, spec))
    if missing:
        raise CampaignError(f"{path}: runs {missing[:10]} missing after the campaign ran")
    result = _campaign_result(qcp, spec, rows)
    summary_path = out / SUMMARY_FILE
    with atomic_output(summary_path) as tmp:
        text = json.dumps(campaign_summary(qcp, result, campaign), indent=2, allow_nan=False)
        tmp.write_text(text + "\n", encoding="utf-8")
    return StoredCampaign(result, campaign, skipped, spec.runs - skipped, size, path, summary_path)


def _complete_runs(rows: Sequence[Row], spec: CampaignSpec) -> set[int]:
    """Return the runs with a row for every bin and executor."""
    per_run = len(spec.magnitudes) * len(spec.executors)
    counts = Counter(
        row.result.trial
        for row in rows
        if row.result.magnitude in spec.magnitudes and row.result.executor in spec.executors
    )
    return {run for run, n in counts.items() if n == per_run and 0 <= run < spec.runs}


def _campaign_result(
    qcp: QualitativeControlPlan, spec: CampaignSpec, rows: Sequence[Row]
) -> CampaignResult:
    """Order rows as :func:`~.runner.run_campaign` does: by run, bin, executor."""
    bins = {m: i for i, m in enumerate(spec.magnitudes)}
    executors = {e: i for i, e in enumerate(spec.executors)}
    results = sorted(
        (row.result for row in rows),
        key=lambda r: (r.trial, bins[r.magnitude], executors[r.executor]),
    )
    return CampaignResult(
        plan_name=qcp.plan_name,
        seed=spec.seed,
        kind=spec.kind,
        magnitudes=spec.magnitudes,
        runs=spec.runs,
        executors=spec.executors,
        results=tuple(results),
    )


def _finite(value: float) -> float | None:
    """JSON has no NaN: unknown is null."""
    return value if math.isfinite(value) else None


def campaign_summary(
    qcp: QualitativeControlPlan, result: CampaignResult, campaign: str
) -> dict[str, Any]:
    """Return ``summary.json``'s content: outcomes per executor and bin, intervals, table.

    Args:
        qcp: the plan.
        result: the campaign.
        campaign: its hash.

    Returns:
        A JSON-ready dict: the options, per (executor, bin) the counts and rates with the
        success's Wilson 95 % interval, per bin the viability share (null: unknown), and
        the text table.
    """
    cells = []
    for executor in result.executors:
        for m in result.magnitudes:
            rows = [r for r in result.results if r.executor == executor and r.magnitude == m]
            rates = result.rates(executor, m)
            lo, hi = rates.success_interval
            cells.append(
                {
                    "executor": executor,
                    "bin": m,
                    "n": rates.n,
                    "counts": {o: sum(r.outcome == o for r in rows) for o in OUTCOMES},
                    "success": _finite(rates.success),
                    "clean_abort": _finite(rates.clean_abort),
                    "silent_failure": _finite(rates.silent_failure),
                    "retimed": _finite(rates.retimed),
                    "success_interval": [_finite(lo), _finite(hi)],
                }
            )
    return {
        "campaign": campaign,
        "plan": qcp.plan_name,
        "plan_sha256": qcp.plan_sha256,
        "tube_kind": qcp.tube_kind,
        "kind": result.kind,
        "bins": list(result.magnitudes),
        "runs": result.runs,
        "seed": result.seed,
        "executors": list(result.executors),
        "cells": cells,
        "viable_share": [
            {"bin": m, "share": _finite(result.viable_share(m))} for m in result.magnitudes
        ],
        "table": result.table(),
    }


@contextlib.contextmanager
def progress_bar(enabled: bool) -> Iterator[Callable[[int, int], None]]:
    """Yield a ``progress(done, total)`` callback drawing a rich bar (a no-op if disabled).

    Args:
        enabled: draw it (the CLI: when standard error is a terminal).

    Yields:
        The callback for :func:`run_stored_campaign`.
    """
    if not enabled:
        yield lambda done, total: None
        return
    from rich.console import Console
    from rich.progress import Progress

    with Progress(console=Console(stderr=True)) as bar:
        task = bar.add_task("runs", total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update
