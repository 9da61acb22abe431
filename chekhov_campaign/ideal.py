"""The ideal plant's campaign into a folder: state jumps on the exact SISO channels.

:class:`IdealCampaign` is the :class:`~.campaign.Campaign` of
``qcp-run campaign ART`` (``docs/robustness.md``): the trials of
:func:`~.trials.trials`, each run in every bin with every executor
(:func:`~.runner.run_batch`), one row of :data:`IDEAL` per run, and ``summary.json``:
the outcomes per executor and bin with their Wilson intervals, the viability share and the
printed table. :func:`~.store.run_stored_campaign` runs it into a folder, resumed, on
local processes or Dask (:mod:`.backends`); the runs are batched (the first one timed),
since an ideal-plant trial takes milliseconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from chekhov_campaign.executors import EXECUTORS
from chekhov_campaign.judge import OUTCOMES
from chekhov_campaign.runner import (
    CampaignResult,
    RunResult,
    check_options,
    json_number,
    run_batch,
)
from chekhov_campaign.table import TEXT, Schema
from chekhov_campaign.trials import Kind, Trial, trials
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.io.artifact import QualitativeControlPlan

__all__ = [
    "IDEAL",
    "IdealCampaign",
    "IdealSpec",
    "campaign_result",
    "campaign_summary",
]

#: The ideal plant's table: one row per run of one executor in one bin of one trial;
#: ``viable`` is 1 / 0, or −1 when unknown.
IDEAL = Schema(
    format="chekhov-campaign-runs",
    version=1,
    columns={
        "campaign": "S64",  # hex sha256 of the campaign (campaign_hash)
        "run": np.int64,  # the trial's index
        "seed": np.int64,  # the campaign seed: the run drew from SeedSequence([seed, run])
        "start_seed": np.int64,  # seed of its start state (initial_states(qcp, start_seed))
        "magnitude": np.float64,  # the bin [m/s] or [m]
        "executor": TEXT,
        "system": TEXT,  # the jumped system
        "jump_time": np.float64,  # [s]
        "dy": np.float64,  # [m]
        "dyd": np.float64,  # [m/s]
        "outcome": TEXT,
        "reason": TEXT,
        "retimings": np.int64,
        "viable": np.int8,
    },
    key=("run", "magnitude", "executor"),
)


@dataclass(frozen=True)
class IdealSpec:
    """The options that define an ideal-plant campaign (hashed: all but ``runs``).

    Attributes:
        magnitudes: the bins, [m/s] (``velocity``) or [m] (``position``).
        runs: trials per bin (not hashed: :mod:`.campaign`).
        seed: the campaign seed.
        kind: ``velocity`` or ``position`` jumps.
        executors: the executors compared.
    """

    NOT_HASHED: ClassVar[frozenset[str]] = frozenset({"runs"})

    magnitudes: tuple[float, ...]
    runs: int
    seed: int
    kind: Kind = "velocity"
    executors: tuple[str, ...] = tuple(EXECUTORS)

    def __post_init__(self) -> None:
        object.__setattr__(self, "magnitudes", tuple(float(m) for m in self.magnitudes))
        object.__setattr__(self, "executors", tuple(str(e) for e in self.executors))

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


@dataclass(frozen=True)
class IdealCampaign:
    """State jumps on the ideal plant: a :class:`~.campaign.Campaign`.

    Attributes:
        qcp: the plan.
        spec: the options.
    """

    plant: ClassVar[str] = "ideal"
    schema: ClassVar[Schema] = IDEAL
    unit: ClassVar[str] = "runs"
    row_axes: ClassVar[str] = "bins × executors"
    task_size: ClassVar[int | None] = None  # milliseconds a trial: batched, timed

    qcp: QualitativeControlPlan
    spec: IdealSpec

    @property
    def rows_per_trial(self) -> int:
        """One row per bin and executor."""
        return len(self.spec.magnitudes) * len(self.spec.executors)

    def plan_key(self) -> dict[str, Any]:
        """The plan's hash and tube kind."""
        return {"artifact": [self.qcp.plan_sha256, self.qcp.tube_kind]}

    @cached_property
    def _drawn(self) -> list[Trial]:
        return trials(self.qcp, self.spec.runs, self.spec.seed)

    def trials(self) -> list[Trial]:
        """The trials of :func:`~.trials.trials` (start seed, system, time, sign)."""
        return self._drawn

    def trial_key(self, trial: Trial) -> tuple[int]:
        """The trial's ``run``."""
        return (trial.index,)

    def prepare(
        self, say: Callable[[str], None]
    ) -> tuple[Callable[..., list[RunResult]], tuple[Any, ...]]:
        """:func:`~.runner.run_batch` on the plan (no reference run to make here)."""
        return run_batch, (self.qcp,)

    def task(self, batch: Sequence[Trial]) -> tuple[Any, ...]:
        """The batch, the bins, the kind and the executors."""
        return list(batch), self.spec.magnitudes, self.spec.kind, self.spec.executors

    def record(self, result: RunResult) -> dict[str, Any]:
        """The run as a row of :data:`IDEAL` (its trial's start seed included)."""
        return {
            "run": result.trial,
            "start_seed": self._drawn[result.trial].start_seed,
            "magnitude": result.magnitude,
            "executor": result.executor,
            "system": result.jump.system,
            "jump_time": result.jump.time,
            "dy": result.jump.dy,
            "dyd": result.jump.dyd,
            "outcome": result.outcome,
            "reason": result.reason,
            "retimings": result.retimings,
            "viable": -1 if result.viable is None else int(result.viable),
        }

    def result(self, row: Mapping[str, Any]) -> RunResult:
        """A row of :data:`IDEAL` as the run it records."""
        viable = row["viable"]
        return RunResult(
            trial=row["run"],
            magnitude=row["magnitude"],
            executor=row["executor"],
            jump=StateJump(row["system"], row["jump_time"], row["dy"], row["dyd"]),
            outcome=row["outcome"],
            reason=row["reason"],
            retimings=row["retimings"],
            viable=None if viable < 0 else bool(viable),
        )

    def summary(self, results: Sequence[RunResult], campaign: str) -> dict[str, Any]:
        """:func:`campaign_summary` of the runs."""
        return campaign_summary(self.qcp, campaign_result(self.qcp, self.spec, results), campaign)

    def plot(self, summary: Mapping[str, Any], out: Path) -> Path | None:
        """No plot: the table says it all."""
        return None


def campaign_result(
    qcp: QualitativeControlPlan, spec: IdealSpec, results: Sequence[RunResult]
) -> CampaignResult:
    """Return the runs (in (run, bin, executor) order) as a :class:`~.runner.CampaignResult`."""
    return CampaignResult(
        plan_name=qcp.plan_name,
        seed=spec.seed,
        kind=spec.kind,
        magnitudes=spec.magnitudes,
        runs=spec.runs,
        executors=spec.executors,
        results=tuple(results),
    )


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
                    "success": json_number(rates.success),
                    "clean_abort": json_number(rates.clean_abort),
                    "silent_failure": json_number(rates.silent_failure),
                    "retimed": json_number(rates.retimed),
                    "success_interval": [json_number(lo), json_number(hi)],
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
            {"bin": m, "share": json_number(result.viable_share(m))} for m in result.magnitudes
        ],
        "table": result.table(),
    }
