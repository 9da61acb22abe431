"""What a campaign is: a spec, the hash naming it, the table of its runs, its summary.

A campaign runs seeded *trials* of one plan (or of one plan's artifacts, one per tube
kind) with several executors and writes one row per run. Three campaigns are instances of
:class:`Campaign`: the ideal plant's state jumps (:class:`~.ideal.IdealCampaign`), the
biped's pelvis pushes (:class:`~.biped_campaign.BipedCampaign`) and the kick with the
real ball (:class:`~.kick_campaign.KickCampaign`). :func:`~.store.run_stored_campaign`
runs any of them into a folder, resumed, on any :class:`~.backends.Backend`.

**The hash rule** (:func:`campaign_hash`, one for all three). A campaign is named by the
hex sha256 of the JSON (keys sorted) of:

- ``plant``: which campaign (``ideal``, ``biped``, ``biped+ball``);
- the artifacts: each one's ``plan_sha256`` and ``tube_kind`` (:meth:`Campaign.plan_key`);
- every field of the spec (:func:`spec_key`), floats written exactly (``float.hex``),
  **except** the fields the spec lists in ``NOT_HASHED``: the trial counts (``runs``, the
  kick's ``outside_runs``) and what only the summary reads (the kick's arrival ``bins``).

The counts are left out because trial ``i`` draws from ``SeedSequence([seed, i])``
(``[seed, i, 1]`` for the kick's outside set), whatever the count: resuming with a larger
``--runs`` keeps the trials already on disk and runs only the new ones; a smaller
``--runs`` runs nothing and summarizes the first ``runs`` trials (the rows of the others
stay in ``runs.h5``, unread). Any other change (a bin, an executor, the seed, the jump
kind, model errors, ``--on-abort``, another artifact) changes what a run does, so it names
another campaign, whose rows live beside the first one's in the same table.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol, TypeVar

from chekhov_campaign.table import Schema

__all__ = ["Campaign", "Spec", "campaign_hash", "spec_key"]

TrialT = TypeVar("TrialT")
ResultT = TypeVar("ResultT")


class Spec(Protocol):
    """The options that define a campaign (a frozen dataclass).

    Attributes:
        NOT_HASHED: the fields the hash leaves out (the counts; summary-only fields).
        runs: trials (of the inside set, for the kick).
        seed: the campaign seed.
    """

    NOT_HASHED: ClassVar[frozenset[str]]

    @property
    def runs(self) -> int:
        """Trials (the kick: inside its window)."""
        ...

    @property
    def seed(self) -> int:
        """The campaign seed, in [0, 2^63)."""
        ...

    def check(self) -> None:
        """Raise ValueError naming the first option that is wrong."""
        ...


class Campaign(Protocol[TrialT, ResultT]):
    """One kind of campaign: its draws, its run function, its rows and its summary.

    The store (:func:`~.store.run_stored_campaign`) asks it, in this order: the hash's
    parts (:attr:`plant`, :meth:`plan_key`, :attr:`spec`), every trial wanted
    (:meth:`trials`), the run function with its shared arguments (:meth:`prepare`, only
    when trials are left to run), each task's arguments (:meth:`task`), each result's row
    (:meth:`record`) and back (:meth:`result`), then the summary and its plot.

    Attributes:
        plant: the hash's ``plant``: ``ideal``, ``biped`` or ``biped+ball``.
        schema: the table of its runs (``runs.h5``); ``schema.trial`` names a trial.
        unit: what a trial is called in messages (``runs``, ``trials``).
        row_axes: what the rows of one trial run over, for the log.
        task_size: trials per task, None to time the first trial (:func:`~.backends.batch_size`).
    """

    plant: ClassVar[str]
    schema: ClassVar[Schema]
    unit: ClassVar[str]
    row_axes: ClassVar[str]
    task_size: ClassVar[int | None]

    @property
    def spec(self) -> Spec:
        """The campaign's options."""
        ...

    @property
    def rows_per_trial(self) -> int:
        """Rows a finished trial has in the table."""
        ...

    def plan_key(self) -> dict[str, Any]:
        """The artifacts' part of the hash: their ``plan_sha256`` and ``tube_kind``."""
        ...

    def trials(self) -> Sequence[TrialT]:
        """Every trial of the campaign, in the summary's order."""
        ...

    def trial_key(self, trial: TrialT) -> tuple[Any, ...]:
        """The trial's values of ``schema.trial``."""
        ...

    def prepare(
        self, say: Callable[[str], None]
    ) -> tuple[Callable[..., list[ResultT]], tuple[Any, ...]]:
        """Return the run function and its shared arguments (reference runs made here).

        The store calls it as ``function(*shared, *task(batch), traces)``: its last
        argument is a :class:`~.traces.TraceKeeping` or None (which traces to keep).
        """
        ...

    def task(self, batch: Sequence[TrialT]) -> tuple[Any, ...]:
        """The run function's arguments after the shared ones, for a batch of trials."""
        ...

    def record(self, result: ResultT) -> dict[str, Any]:
        """A result as a row ``{column: value}``, without ``campaign`` and ``seed``."""
        ...

    def result(self, row: Mapping[str, Any]) -> ResultT:
        """A row read back as a result."""
        ...

    def summary(self, results: Sequence[ResultT], campaign: str) -> dict[str, Any]:
        """``summary.json``'s content (JSON-ready, no NaN), ``table`` the printed table."""
        ...

    def plot(self, summary: Mapping[str, Any], out: Path) -> Path | None:
        """Draw the summary into ``out``; return the file (None: no plot)."""
        ...


def _exact(value: Any) -> Any:
    """A spec value as JSON: floats exact (``float.hex``), tuples as lists."""
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, tuple | list):
        return [_exact(v) for v in value]
    return value


def spec_key(spec: Spec) -> dict[str, Any]:
    """Return the spec's part of the hash: every field but those in ``NOT_HASHED``.

    Raises:
        TypeError: ``spec`` is not a dataclass.
    """
    if not is_dataclass(spec):
        raise TypeError(f"a campaign spec is a dataclass; got {type(spec).__name__}")
    return {
        f.name: _exact(getattr(spec, f.name)) for f in fields(spec) if f.name not in spec.NOT_HASHED
    }


def campaign_hash(campaign: Campaign[Any, Any]) -> str:
    """Return the hex sha256 naming a campaign (the module's hash rule).

    ``sha256(json({"plant": …, **plan_key, **spec_key}, sort_keys=True))``.
    """
    key = {"plant": campaign.plant, **campaign.plan_key(), **spec_key(campaign.spec)}
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()
