"""Campaigns into a folder: every run a row of ``runs.h5``, resumed, on any backend.

:func:`run_stored_campaign` runs a :class:`~.campaign.Campaign` into a folder. Each
finished task's rows go to the results table ``runs.h5`` (:mod:`.table`) at once, keyed
by the campaign's hash (:func:`~.campaign.campaign_hash`) and the trial; the same call
again skips the trials already there, so an interrupted campaign resumes (what a changed
``--runs`` does: :mod:`.campaign`). At the end ``summary.json`` (and the campaign's plot)
is written from the rows read back, so a resumed campaign's summary is the uninterrupted
one's. A folder holds campaigns of one kind only (the table's format is the campaign's).
"""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

from chekhov_campaign.backends import Backend, LocalBackend, batch_size
from chekhov_campaign.campaign import Campaign, campaign_hash
from chekhov_campaign.table import append_records, create_table, read_records
from chekhov_campaign.traces import Keep, TraceKeeping
from chekhov_run.exceptions import CampaignError
from chekhov_run.io.atomic import atomic_output

__all__ = ["RUNS_FILE", "SUMMARY_FILE", "StoredCampaign", "run_stored_campaign", "write_summary"]

RUNS_FILE = "runs.h5"
SUMMARY_FILE = "summary.json"

ResultT = TypeVar("ResultT")


@dataclass(frozen=True)
class StoredCampaign(Generic[ResultT]):
    """A campaign run into a folder.

    Attributes:
        results: every run, read back from the table, in the campaign's order (its
            trials' order; a trial's rows as its run function returned them).
        summary: ``summary.json``'s content; ``summary["table"]`` the printed table.
        campaign: the campaign's hash.
        skipped: trials found on disk and not run again.
        ran: trials run by this call.
        batch_size: trials per task (0 when nothing was left to run).
        runs_path: the results table.
        summary_path: ``summary.json``.
        plot_path: the summary's plot, None for a campaign without one.
        report_path: ``report.html`` (:mod:`.report`), None when not written.
    """

    results: tuple[ResultT, ...]
    summary: dict[str, Any]
    campaign: str
    skipped: int
    ran: int
    batch_size: int
    runs_path: Path
    summary_path: Path
    plot_path: Path | None
    report_path: Path | None = None


def write_summary(out: Path, summary: Mapping[str, Any]) -> Path:
    """Write ``out/summary.json`` atomically (no NaN: the summaries hold None instead)."""
    path = out / SUMMARY_FILE
    with atomic_output(path) as tmp:
        tmp.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


def run_stored_campaign(
    campaign: Campaign[Any, ResultT],
    out: Path,
    backend: Backend | None = None,
    *,
    batch: int | None = None,
    say: Callable[[str], None] = lambda line: None,
    progress: Callable[[int, int], None] = lambda done, total: None,
    keep_traces: Keep | str = Keep.failures,
    report: bool = True,
) -> StoredCampaign[ResultT]:
    """Run a campaign into ``out``, resuming from the trials already in ``out/runs.h5``.

    The trials left run in tasks of ``batch`` trials (default: the campaign's
    ``task_size``; None: the first trial left is timed in this process, its results
    kept, and the rest go out in tasks of :func:`~.backends.batch_size`).

    Args:
        campaign: the campaign.
        out: the folder (created); it may hold other campaigns' runs of the same kind.
        backend: where tasks run (default: this process).
        batch: trials per task (default: the campaign's).
        say: receives one-line status messages (resumed trials, tasks).
        progress: receives ``(trials done, trials)`` after each task written.
        keep_traces: whose traces the runs of this call keep as ``out/runs/<run-id>/run.h5``
            (:mod:`.traces`): ``failures`` (default), ``all`` or ``none``. Trials
            resumed from disk are not run again, so they keep none.
        report: write ``out/report.html`` (:mod:`.report`) after the summary.

    Returns:
        The campaign, read back from disk; ``summary.json`` (the plot, the report) written.

    Raises:
        ValueError: bad options (the spec's ``check``), or a plan the campaign cannot run.
        CampaignError: the results table is damaged or foreign, a reference run fails, or
            trials are missing at the end.
        OSError: ``out`` cannot be written.
    """
    campaign.spec.check()
    keep = Keep(keep_traces)
    traces = None if keep is Keep.none else TraceKeeping(str(out.resolve()), keep.value)
    drawn = campaign.trials()
    name = campaign_hash(campaign)
    backend = backend or LocalBackend()
    out.mkdir(parents=True, exist_ok=True)
    path = out / RUNS_FILE
    if not path.exists():
        create_table(path, campaign.schema)
    wanted = {campaign.trial_key(t): i for i, t in enumerate(drawn)}
    done = _complete(campaign, read_records(path, name, campaign.schema)) & wanted.keys()
    if done:
        say(
            f"resuming campaign {name[:12]}: {len(done)} of {len(drawn)} {campaign.unit} "
            f"already in {path}, skipped"
        )
    todo = [t for t in drawn if campaign.trial_key(t) not in done]
    progress(len(done), len(drawn))
    size = 0
    if todo:
        function, shared = campaign.prepare(say)
        count = len(done)

        def write(results: Sequence[ResultT]) -> None:
            nonlocal count
            records = [campaign.record(r) for r in results]
            for record in records:
                record.update(campaign=name.encode("ascii"), seed=campaign.spec.seed)
            append_records(path, records, campaign.schema)
            count += len(_trials_of(campaign, records))
            progress(count, len(drawn))

        size = batch or campaign.task_size or 0
        if not size:  # time the first trial here
            start = time.perf_counter()
            write(function(*shared, *campaign.task(todo[:1]), traces))
            todo = todo[1:]
            size = batch_size(time.perf_counter() - start, len(todo), backend.workers)
        tasks = [(*campaign.task(todo[i : i + size]), traces) for i in range(0, len(todo), size)]
        if tasks:
            say(
                f"{len(todo)} {campaign.unit} × {campaign.rows_per_trial} ({campaign.row_axes}) "
                f"in {len(tasks)} tasks of up to {size} on {backend.description}"
            )
        for finished in backend.map(function, shared, tasks):
            write(finished)
    rows = read_records(path, name, campaign.schema)
    missing = sorted(wanted.keys() - _complete(campaign, rows))
    if missing:
        raise CampaignError(
            f"{path}: {campaign.unit} {missing[:10]} missing after the campaign ran"
        )
    kept = [row for row in rows if _trial_of(campaign, row) in wanted]
    kept.sort(key=lambda row: wanted[_trial_of(campaign, row)])  # stable: a trial's own order
    results = tuple(campaign.result(row) for row in kept)
    summary = campaign.summary(results, name)
    summary_path = write_summary(out, summary)
    plot_path = campaign.plot(summary, out)
    report_path = None
    if report:
        from chekhov_campaign.report import write_campaign_report

        report_path = write_campaign_report(campaign, out, summary, results, plot_path, say)
    return StoredCampaign(
        results=results,
        summary=summary,
        campaign=name,
        skipped=len(done),
        ran=len(drawn) - len(done),
        batch_size=size,
        runs_path=path,
        summary_path=summary_path,
        plot_path=plot_path,
        report_path=report_path,
    )


def _trial_of(campaign: Campaign[Any, Any], row: Mapping[str, Any]) -> tuple[Any, ...]:
    """The row's trial: its values of ``schema.trial``."""
    return tuple(row[c] for c in campaign.schema.trial)


def _trials_of(campaign: Campaign[Any, Any], rows: Iterable[Mapping[str, Any]]) -> set[Any]:
    return {_trial_of(campaign, row) for row in rows}


def _complete(campaign: Campaign[Any, Any], rows: Iterable[Mapping[str, Any]]) -> set[Any]:
    """The trials with all their rows (one per bin, artifact and executor)."""
    counts = Counter(_trial_of(campaign, row) for row in rows)
    return {trial for trial, n in counts.items() if n == campaign.rows_per_trial}
