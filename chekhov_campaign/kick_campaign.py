"""The kick campaign into a folder: the walk and kick with the real ball, resumed.

:class:`KickCampaign` is the :class:`~.campaign.Campaign` of
``qcp-run campaign ART --plant biped --ball`` (``docs/kick.md``): the inside and the
outside trials of :func:`~.kick.kick_trials`, each run with every executor
(:func:`~.kick.run_kick_batch`), one row of :data:`KICK` per run, and ``summary.json``
with ``kick_campaign.png`` (:mod:`.kick_summary`). Before the first trial, the undisturbed
run with the ball at the window's middle is made in this process
(:func:`~.kick.kick_reference_of`: the fixed schedule). One trial per task.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from chekhov_campaign.biped_campaign import robot_key
from chekhov_campaign.kick import (
    KickRunResult,
    KickSpec,
    KickTrial,
    Set,
    arrival_window,
    kick_reference_of,
    kick_trials,
    run_kick_batch,
)
from chekhov_campaign.kick_summary import kick_summary, plot_kick
from chekhov_campaign.table import TEXT, Schema, record_of, result_of
from chekhov_run.io.artifact import QualitativeControlPlan

__all__ = ["KICK", "PLOT_FILE", "KickCampaign"]

PLOT_FILE = "kick_campaign.png"
#: The kick campaigns' table: one row per run of one executor in one trial of one set.
KICK = Schema(
    format="chekhov-kick-campaign-runs",
    version=1,
    columns={
        "campaign": "S64",  # hex sha256 of the campaign (campaign_hash)
        "run": np.int64,  # the trial's index in its set
        "seed": np.int64,  # the campaign seed
        "set": TEXT,  # inside / outside the window
        "executor": TEXT,
        "arrival": np.float64,  # the drawn arrival [s]
        "lateral_offset": np.float64,  # [m]
        "outcome": TEXT,  # one of BIPED_OUTCOMES
        "reason": TEXT,
        "kicked": np.int8,
        "ball_speed": np.float64,  # after the foot [m/s], NaN: never touched
        "ball_direction": np.float64,  # [deg] from +x, NaN likewise
        "ball_arrival": np.float64,  # the actual crossing [s], NaN: none during the run
        "kick_time": np.float64,  # when the kick event fired [s], NaN: it did not
        "fell": np.int8,
        "fall_time": np.float64,  # [s], NaN: no fall
        "abort_time": np.float64,  # [s], NaN: no abort
        "abort_lead": np.float64,  # fall − abort [s], NaN: not both
        "retimings": np.int64,
        "events": np.int64,  # events fired
        "model_error": TEXT,  # JSON of the trial's ModelError, "" for the nominal robot
    },
    key=("set", "run", "executor"),
    trial=("set", "run"),
)


@dataclass(frozen=True)
class KickCampaign:
    """The walk and kick with the real ball: a :class:`~.campaign.Campaign`.

    Attributes:
        qcp: the kick plan (a contingent link to ``ball_arrives``: :func:`~.kick.arrival_window`).
        spec: the options.
    """

    plant: ClassVar[str] = "biped+ball"
    schema: ClassVar[Schema] = KICK
    unit: ClassVar[str] = "trials"
    row_axes: ClassVar[str] = "executors"
    task_size: ClassVar[int | None] = 1

    qcp: QualitativeControlPlan
    spec: KickSpec

    @property
    def rows_per_trial(self) -> int:
        """One row per executor."""
        return len(self.spec.executors)

    def plan_key(self) -> dict[str, Any]:
        """The plan's hash and tube kind; the robot, if given.

        A described robot (``spec.robot``) is keyed by its name and its description
        file's sha256 (:func:`~.biped_campaign.robot_key`); the home biped adds nothing
        (the hash its kick campaigns always had).
        """
        key: dict[str, Any] = {"artifact": [self.qcp.plan_sha256, self.qcp.tube_kind]}
        if self.spec.robot is not None:
            key["robot"] = robot_key(self.spec.robot)
        return key

    @cached_property
    def _drawn(self) -> list[KickTrial]:
        window = arrival_window(self.qcp)
        spec = self.spec
        sets: tuple[tuple[Set, int], ...] = (("inside", spec.runs), ("outside", spec.outside_runs))
        return [
            trial
            for which, runs in sets
            for trial in kick_trials(
                runs,
                spec.seed,
                window,
                which,
                model_errors=spec.model_errors,
                margin=spec.outside_margin,
                offset=spec.lateral_offset,
            )
        ]

    def trials(self) -> list[KickTrial]:
        """The inside trials, then the outside ones (:func:`~.kick.kick_trials`).

        Raises:
            CampaignError: the plan has no ball window (:func:`~.kick.arrival_window`).
        """
        return self._drawn

    def trial_key(self, trial: KickTrial) -> tuple[str, int]:
        """The trial's ``set`` and ``run``."""
        return (trial.set, trial.index)

    def prepare(
        self, say: Callable[[str], None]
    ) -> tuple[Callable[..., list[KickRunResult]], tuple[Any, ...]]:
        """Make the undisturbed run with the ball at the window's middle; the run function.

        Raises:
            CampaignError: that run aborts (no fixed schedule).
        """
        say(f"undisturbed reference run: {self.qcp.plan_name}, the ball at the window's middle")
        return run_kick_batch, (self.qcp, kick_reference_of(self.qcp, self.spec.robot))

    def task(self, batch: Sequence[KickTrial]) -> tuple[Any, ...]:
        """The batch, the executors, ``on_abort`` and the robot."""
        return list(batch), self.spec.executors, self.spec.on_abort, self.spec.robot

    def record(self, result: KickRunResult) -> dict[str, Any]:
        """The run as a row of :data:`KICK`."""
        return record_of(result, ("kicked", "fell"))

    def result(self, row: Mapping[str, Any]) -> KickRunResult:
        """A row of :data:`KICK` as the run it records."""
        return result_of(KickRunResult, row, ("kicked", "fell"))

    def summary(self, results: Sequence[KickRunResult], campaign: str) -> dict[str, Any]:
        """:func:`~.kick_summary.kick_summary` of the runs."""
        return kick_summary(self.qcp, self.spec, results, campaign)

    def plot(self, summary: Mapping[str, Any], out: Path) -> Path:
        """Write ``kick_campaign.png`` (:func:`~.kick_summary.plot_kick`)."""
        path = out / PLOT_FILE
        plot_kick(dict(summary), path)
        return path
