"""The biped's push campaign into a folder: pelvis pushes and model errors on the MuJoCo biped.

:class:`BipedCampaign` is the :class:`~.campaign.Campaign` of
``qcp-run campaign ART... --plant biped``: the trials of :func:`~.biped.biped_trials`,
each run in every impulse bin with every executor on every artifact (tube kinds of one
plan, or variants of one walk: :func:`check_artifacts`; :func:`~.biped.run_biped_batch`),
one row of :data:`BIPED` per run, and ``summary.json`` with ``success.png``
(:mod:`.biped_summary`). Before the first trial, the undisturbed run of each artifact is
made in this process (:func:`~.biped.reference_of`: the fixed schedule and the walk's
length). One trial per task: a trial takes seconds.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from chekhov_campaign.biped import (
    BipedReference,
    BipedRunResult,
    BipedSpec,
    BipedTrial,
    artifact_labels,
    biped_trials,
    reference_of,
    run_biped_batch,
)
from chekhov_campaign.biped_summary import biped_summary, plot_success
from chekhov_campaign.table import TEXT, Schema, record_of, result_of
from chekhov_run.exceptions import CampaignError, ChekhovRunError
from chekhov_run.io.artifact import QualitativeControlPlan

__all__ = [
    "BIPED",
    "PLOT_FILE",
    "BipedCampaign",
    "check_artifacts",
]

PLOT_FILE = "success.png"
#: The biped campaigns' table: one row per run of one executor on one artifact in one bin.
BIPED = Schema(
    format="chekhov-biped-campaign-runs",
    version=1,
    columns={
        "campaign": "S64",  # hex sha256 of the campaign (campaign_hash)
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


def check_artifacts(artifacts: Sequence[QualitativeControlPlan]) -> None:
    """Check that the artifacts compare: one walk, each artifact with its own column.

    One plan compiled per tube kind (``--tubes stepwise`` / ``constant``), or variants of
    one walk: plans of the same events (with and without foothold regions, ``qsp-compile
    gait --foothold-region``; the last step ahead or together, ``--final-step``), told
    apart by their labels (:func:`~.biped.artifact_labels`: ``stepwise`` and
    ``stepwise+regions``; two plans of one kind by their names).

    Raises:
        CampaignError: none, plans of different events, or two artifacts of one label (one
            plan's kind twice, or two plans of one kind and one name).
    """
    if not artifacts:
        raise CampaignError("a biped campaign needs an artifact")
    plans = {(q.plan_name, q.plan_sha256) for q in artifacts}
    if len(plans) > 1 and len({tuple(q.events) for q in artifacts}) > 1:
        names = ", ".join(sorted(f"{n} ({h[:12]})" for n, h in plans))
        raise CampaignError(
            f"the artifacts must be one plan, or variants of one walk with the same events, "
            f"to compare; got {names}"
        )
    labels = artifact_labels(artifacts)
    if len(set(labels)) != len(labels):
        raise CampaignError(
            f"two artifacts share a column: {labels} (one plan's tube kind given twice, or two "
            "plans of one kind with one name: compile one with --tubes stepwise / constant, "
            "or name the variants apart, qsp-compile gait --name)"
        )


@dataclass(frozen=True)
class BipedCampaign:
    """Pelvis pushes on the biped: a :class:`~.campaign.Campaign`.

    Attributes:
        artifacts: the plan per tube kind, or variants of one walk (:func:`check_artifacts`).
        spec: the options.
    """

    plant: ClassVar[str] = "biped"
    schema: ClassVar[Schema] = BIPED
    unit: ClassVar[str] = "runs"
    row_axes: ClassVar[str] = "bins × tube kinds × executors"
    task_size: ClassVar[int | None] = 1

    artifacts: tuple[QualitativeControlPlan, ...]
    spec: BipedSpec

    def __post_init__(self) -> None:
        check_artifacts(self.artifacts)

    @property
    def rows_per_trial(self) -> int:
        """One row per bin, artifact and executor."""
        return len(self.spec.impulses) * len(self.artifacts) * len(self.spec.executors)

    def plan_key(self) -> dict[str, Any]:
        """Each artifact's plan hash and tube kind, in the order given; the robot, if given.

        A described robot (``spec.robot``) is keyed by its name and its description
        file's sha256 (:func:`robot_key`): a campaign resumed on another robot, or on an
        edited description, is another campaign. The home biped adds nothing (the hash
        its campaigns always had).
        """
        key: dict[str, Any] = {"artifacts": [[q.plan_sha256, q.tube_kind] for q in self.artifacts]}
        if self.spec.robot is not None:
            key["robot"] = robot_key(self.spec.robot)
        return key

    @cached_property
    def _drawn(self) -> list[BipedTrial]:
        return biped_trials(self.spec.runs, self.spec.seed, self.spec.model_errors)

    def trials(self) -> list[BipedTrial]:
        """The trials of :func:`~.biped.biped_trials` (heading, time, model error)."""
        return self._drawn

    def trial_key(self, trial: BipedTrial) -> tuple[int]:
        """The trial's ``run``."""
        return (trial.index,)

    def prepare(
        self, say: Callable[[str], None]
    ) -> tuple[Callable[..., list[BipedRunResult]], tuple[Any, ...]]:
        """Make each artifact's undisturbed run; return :func:`~.biped.run_biped_batch`.

        Raises:
            CampaignError: an artifact's undisturbed walk aborts (nothing to compare).
        """
        labels = artifact_labels(self.artifacts)
        say(
            "undisturbed reference runs: "
            + ", ".join(f"{q.plan_name} ({k})" for q, k in zip(self.artifacts, labels, strict=True))
        )
        references = tuple(
            _reference(q, self.spec.robot, k) for q, k in zip(self.artifacts, labels, strict=True)
        )
        return run_biped_batch, (self.artifacts, references)

    def task(self, batch: Sequence[BipedTrial]) -> tuple[Any, ...]:
        """The batch, the impulses, the executors, ``on_abort`` and the robot."""
        spec = self.spec
        return list(batch), spec.impulses, spec.executors, spec.on_abort, spec.robot

    def record(self, result: BipedRunResult) -> dict[str, Any]:
        """The run as a row of :data:`BIPED`."""
        return record_of(result, ("fell",))

    def result(self, row: Mapping[str, Any]) -> BipedRunResult:
        """A row of :data:`BIPED` as the run it records."""
        return result_of(BipedRunResult, row, ("fell",))

    def summary(self, results: Sequence[BipedRunResult], campaign: str) -> dict[str, Any]:
        """:func:`~.biped_summary.biped_summary` of the runs."""
        return biped_summary(self.artifacts, self.spec, results, campaign)

    def plot(self, summary: Mapping[str, Any], out: Path) -> Path:
        """Write ``success.png`` (:func:`~.biped_summary.plot_success`)."""
        path = out / PLOT_FILE
        plot_success(dict(summary), path)
        return path


def robot_key(robot: str) -> dict[str, str]:
    """Return a described robot's part of a campaign's hash: its name and file's sha256.

    Raises:
        CampaignError: a name no shipped description has, or a file that cannot be read.
    """
    from chekhov_run.plants.biped.loading import description_path

    try:
        path = description_path(robot)
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
    except (ChekhovRunError, OSError) as exc:
        raise CampaignError(f"--robot {robot}: {exc}") from None
    return {"robot": robot, "description_sha256": digest}


def _reference(qcp: QualitativeControlPlan, robot: str | None, label: str) -> BipedReference:
    try:
        return reference_of(qcp, robot, label)
    except ValueError as exc:
        raise CampaignError(
            f"{qcp.plan_name} ({label}): the undisturbed walk on the biped does not succeed, "
            f"so nothing can be compared: {exc}"
        ) from exc
