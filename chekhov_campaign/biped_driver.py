"""Biped campaigns into a folder: every run a row of ``runs.h5``, resumed, on local processes.

The layout and the resumption are the ideal campaign's (:mod:`.driver`, :mod:`.table`):
one row per (run, bin, tube kind, executor), keyed by the campaign's hash, a trial's rows
appended together once it has run in every bin; the same command again skips the runs on
disk. The table's format is :data:`BIPED` (its own columns: heading, fall, abort lead…),
so a folder holds either ideal or biped campaigns. ``summary.json`` and ``success.png``
(:mod:`.biped_summary`) are written from the rows read back, so a resumed campaign writes
the uninterrupted one's summary.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

import numpy as np

from chekhov_campaign.biped import (
    BIPED_EXECUTORS,
    BipedReference,
    BipedRunResult,
    biped_trials,
    reference_of,
    result_record,
    run_biped_batch,
)
from chekhov_campaign.biped_summary import biped_summary, plot_success
from chekhov_campaign.driver import RUNS_FILE, SUMMARY_FILE
from chekhov_campaign.runner import map_tasks
from chekhov_campaign.table import TEXT, Schema, append_records, create_table, read_records
from chekhov_run.exceptions import CampaignError
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.io.atomic import atomic_output

Result = TypeVar("Result")

__all__ = [
    "StoredRuns",
    "write_summary",
    "BIPED",
    "PLOT_FILE",
    "BipedSpec",
    "StoredBipedCampaign",
    "biped_campaign_hash",
    "check_artifacts",
    "run_stored_biped_campaign",
]

PLOT_FILE = "success.png"
#: The biped campaigns' table: one row per run of one executor on one artifact in one bin.
BIPED = Schema(
    format="chekhov-biped-campaign-runs",
    version=1,
    columns={
        "campaign": "S64",  # hex sha256 of the campaign's options and artifacts
        "run": np.int64,  # the trial's index: it drew from SeedSequence([seed, run])
        "seed": np.int64,  # the campaign seed
        "impulse": np.float64,  # the bin [N·s]
        "executor": TEXT,
        "tubes": TEXT,  # the artifact's tube kind
        "heading": np.float64,  # [deg], 0 = +x forward, 90 = +y left
        "push_time": np.float64,  # [s]
        "outcome": TEXT,
        "reason": TEXT,
        "fell": np.int8,
        "fall_time": np.float64,  # [s], NaN: no fall
        "abort_time": np.float64,  # [s], NaN: no abort
        "abort_lead": np.float64,  # fall − abort [s], NaN: not both
        "retimings": np.int64,
        "events": np.int64,  # events fired
        "model_error": TEXT,  # JSON of the trial's ModelError, "" for the nominal robot
    },
    key=("run", "impulse", "tubes", "executor"),
)


@dataclass(frozen=True)
class BipedSpec:
    """The options that define a biped campaign (its hash covers them and the artifacts).

    Attributes:
        impulses: the bins: pelvis push impulses [N·s], ≥ 0 (0: no push).
        runs: trials per bin.
        seed: the campaign seed.
        executors: which of :data:`~.biped.BIPED_EXECUTORS`.
        model_errors: draw a model error per trial (else the nominal robot).
        on_abort: ``stand`` or ``none``: what runs for 3 s after an abort.
    """

    impulses: tuple[float, ...]
    runs: int
    seed: int
    executors: tuple[str, ...] = BIPED_EXECUTORS
    model_errors: bool = True
    on_abort: str = "stand"

    def check(self) -> None:
        """Check the options.

        Raises:
            ValueError: no bin, a bin not finite or negative, bins repeated, fewer than 1
                run, a seed outside [0, 2^63), an unknown or repeated executor, an unknown
                ``on_abort``.
        """
        if not self.impulses or not all(math.isfinite(j) and j >= 0 for j in self.impulses):
            raise ValueError(f"impulses must be finite and ≥ 0 [N·s]; got {list(self.impulses)}")
        if len(set(self.impulses)) != len(self.impulses):
            raise ValueError(f"impulses must differ; got {list(self.impulses)}")
        if self.runs < 1:
            raise ValueError(f"runs must be at least 1; got {self.runs}")
        check_robot_options(self.seed, self.executors, self.on_abort, "biped")


def check_robot_options(seed: int, executors: Sequence[str], on_abort: str, campaign: str) -> None:
    """Check the options a biped and a kick campaign share.

    Args:
        seed: the campaign seed, in [0, 2^63).
        executors: distinct names of :data:`~.biped.BIPED_EXECUTORS`, at least one.
        on_abort: ``stand`` or ``none``.
        campaign: ``biped`` or ``kick``, for the messages.

    Raises:
        ValueError: naming the first option that is wrong.
    """
    if not 0 <= seed < 2**63:
        raise ValueError(f"seed must be in [0, 2^63); got {seed}")
    unknown = [e for e in executors if e not in BIPED_EXECUTORS]
    if unknown:
        raise ValueError(
            f"unknown {campaign} executors {unknown}; available: {', '.join(BIPED_EXECUTORS)}"
        )
    if not executors or len(set(executors)) != len(executors):
        raise ValueError(f"executors must be distinct and not none; got {executors}")
    if on_abort not in ("stand", "none"):
        raise ValueError(f"on_abort must be stand or none; got {on_abort!r}")


def check_artifacts(artifacts: Sequence[QualitativeControlPlan]) -> None:
    """Check that the artifacts compare: one plan, one artifact per tube kind.

    Raises:
        CampaignError: none, different plans, or two artifacts of one tube kind.
    """
    if not artifacts:
        raise CampaignError("a biped campaign needs an artifact")
    plans = {(q.plan_name, q.plan_sha256) for q in artifacts}
    if len(plans) > 1:
        names = ", ".join(sorted(f"{n} ({h[:12]})" for n, h in plans))
        raise CampaignError(
            f"the artifacts must be compiled from one plan to compare tube kinds; got {names}"
        )
    kinds = [q.tube_kind for q in artifacts]
    if len(set(kinds)) != len(kinds):
        raise CampaignError(
            f"one artifact per tube kind (compile with --tubes stepwise / constant); got {kinds}"
        )


def biped_campaign_hash(artifacts: Sequence[QualitativeControlPlan], spec: BipedSpec) -> str:
    """Return the hex sha256 naming a biped campaign: artifacts, options, the plant.

    Not the number of runs: run ``i`` draws from ``SeedSequence([seed, i])`` whatever the
    count, so a larger ``--runs`` extends a campaign and a smaller one summarizes its
    first runs (a ten-step campaign of hours can be stopped and summarized).
    """
    key = {
        "plant": "biped",
        "artifacts": [[q.plan_sha256, q.tube_kind] for q in artifacts],
        "impulses": [float(j).hex() for j in spec.impulses],
        "executors": list(spec.executors),
        "seed": spec.seed,
        "model_errors": spec.model_errors,
        "on_abort": spec.on_abort,
    }
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


@dataclass(frozen=True)
class StoredRuns(Generic[Result]):
    """A biped campaign (pushes, or the kick's ball) run into a folder.

    Attributes:
        results: every run, read back, in the campaign's order (pushes: run, bin,
            artifact, executor; the kick: set, trial, executor).
        summary: ``summary.json``'s content.
        campaign: the campaign's hash.
        skipped: trials found on disk and not run again.
        ran: trials run by this call.
        runs_path: the results table.
        summary_path: ``summary.json``.
        plot_path: the PNG of the summary.
    """

    results: tuple[Result, ...]
    summary: dict[str, Any]
    campaign: str
    skipped: int
    ran: int
    runs_path: Path
    summary_path: Path
    plot_path: Path


StoredBipedCampaign = StoredRuns[BipedRunResult]


def write_summary(out: Path, summary: dict[str, Any]) -> Path:
    """Write ``out/summary.json`` atomically (no NaN: the summaries hold None instead)."""
    path = out / SUMMARY_FILE
    with atomic_output(path) as tmp:
        tmp.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


def run_stored_biped_campaign(
    artifacts: Sequence[QualitativeControlPlan],
    spec: BipedSpec,
    out: Path,
    workers: int = 1,
    *,
    say: Callable[[str], None] = lambda line: None,
    progress: Callable[[int, int], None] = lambda done, total: None,
) -> StoredBipedCampaign:
    """Run a biped campaign into ``out``, resuming from the runs already in ``out/runs.h5``.

    First the undisturbed run of each artifact (:func:`~.biped.reference_of`, in this
    process); then one task per trial on ``workers`` local processes.

    Args:
        artifacts: the plan, one artifact per tube kind.
        spec: the campaign.
        out: the folder (created).
        workers: local processes.
        say: receives one-line status messages.
        progress: receives ``(trials done, trials)`` after each trial written.

    Returns:
        The campaign, read back from disk; ``summary.json`` and ``success.png`` written.

    Raises:
        ValueError: bad options (:meth:`BipedSpec.check`), or an artifact whose undisturbed
            walk aborts.
        CampaignError: artifacts that do not compare, a damaged or foreign table, runs
            missing at the end.
        OSError: ``out`` cannot be written.
    """
    spec.check()
    check_artifacts(artifacts)
    artifacts = tuple(artifacts)
    out.mkdir(parents=True, exist_ok=True)
    path = out / RUNS_FILE
    if not path.exists():
        create_table(path, BIPED)
    campaign = biped_campaign_hash(artifacts, spec)
    drawn = biped_trials(spec.runs, spec.seed, spec.model_errors)
    per_run = len(spec.impulses) * len(artifacts) * len(spec.executors)
    done = _complete_runs(read_records(path, campaign, BIPED), per_run, spec.runs)
    if done:
        say(
            f"resuming campaign {campaign[:12]}: {len(done)} of {spec.runs} runs already in "
            f"{path}, skipped"
        )
    todo = [t for t in drawn if t.index not in done]
    progress(len(done), spec.runs)
    if todo:
        say(
            "undisturbed reference runs: "
            + ", ".join(f"{q.plan_name} ({q.tube_kind})" for q in artifacts)
        )
        references = tuple(_reference(q) for q in artifacts)
        say(
            f"{len(todo)} runs × {per_run} (bins × tube kinds × executors) on "
            f"{'this process' if workers <= 1 else f'{workers} local processes'}"
        )
        count = len(done)
        impulses, executors = tuple(float(j) for j in spec.impulses), tuple(spec.executors)
        tasks: list[tuple[Any, ...]] = [([t], impulses, executors, spec.on_abort) for t in todo]
        for results in map_tasks(run_biped_batch, (artifacts, references), tasks, workers):
            records = []
            for r in results:
                record = result_record(r)
                record.update(campaign=campaign.encode("ascii"), seed=spec.seed)
                records.append(record)
            append_records(path, records, BIPED)
            count += len({r.trial for r in results})
            progress(count, spec.runs)
    rows = read_records(path, campaign, BIPED)
    missing = sorted(set(range(spec.runs)) - _complete_runs(rows, per_run, spec.runs))
    if missing:
        raise CampaignError(f"{path}: runs {missing[:10]} missing after the campaign ran")
    ordered = _ordered(rows, artifacts, spec)
    summary = biped_summary(artifacts, spec, ordered, campaign)
    summary_path = write_summary(out, summary)
    plot_path = out / PLOT_FILE
    plot_success(summary, plot_path)
    return StoredRuns(
        ordered,
        summary,
        campaign,
        len(done),
        spec.runs - len(done),
        path,
        summary_path,
        plot_path,
    )


def _reference(qcp: QualitativeControlPlan) -> BipedReference:
    try:
        return reference_of(qcp)
    except ValueError as exc:
        raise CampaignError(
            f"{qcp.plan_name} ({qcp.tube_kind}): the undisturbed walk on the biped does not "
            f"succeed, so nothing can be compared: {exc}"
        ) from exc


def _complete_runs(rows: Sequence[dict[str, Any]], per_run: int, runs: int) -> set[int]:
    """Return the runs with a row for every bin, artifact and executor."""
    counts = Counter(int(row["run"]) for row in rows)
    return {run for run, n in counts.items() if n == per_run and 0 <= run < runs}


def _ordered(
    rows: Sequence[dict[str, Any]],
    artifacts: Sequence[QualitativeControlPlan],
    spec: BipedSpec,
) -> tuple[BipedRunResult, ...]:
    """The rows as results, by run, bin, artifact (as given) and executor."""
    bins = {j: i for i, j in enumerate(spec.impulses)}
    kinds = {q.tube_kind: i for i, q in enumerate(artifacts)}
    executors = {e: i for i, e in enumerate(spec.executors)}
    results = sorted(
        (
            BipedRunResult(
                trial=int(row["run"]),
                impulse=float(row["impulse"]),
                executor=str(row["executor"]),
                tubes=str(row["tubes"]),
                heading=float(row["heading"]),
                push_time=float(row["push_time"]),
                outcome=str(row["outcome"]),
                reason=str(row["reason"]),
                fell=bool(row["fell"]),
                fall_time=float(row["fall_time"]),
                abort_time=float(row["abort_time"]),
                abort_lead=float(row["abort_lead"]),
                retimings=int(row["retimings"]),
                events=int(row["events"]),
                model_error=str(row["model_error"]),
            )
            for row in rows
            if row["impulse"] in bins
            and row["tubes"] in kinds
            and row["executor"] in executors
            and 0 <= int(row["run"]) < spec.runs
        ),
        key=lambda r: (r.trial, bins[r.impulse], kinds[r.tubes], executors[r.executor]),
    )
    return tuple(results)
