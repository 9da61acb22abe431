"""The traces a campaign keeps: a run's per-tick log, written where its report links it.

``qcp-run campaign ... --keep-traces failures|all|none`` (default ``failures``) keeps the
trace of every run that did not succeed (or of every run, or of none) as
``DIR/runs/<run-id>/run.h5``, in the format of ``qcp-run run --log``
(:func:`chekhov_run.io.runlog.write_log`), so that ``qcp-run plot runs/<run-id>/run.h5
-o runs/<run-id>`` draws it next to it. The run id names a run by its table key
(:func:`run_id`). Keeping a trace only reads the finished run: it changes no result.
The run functions take a :class:`TraceKeeping` (or None) as their last argument; the
store appends it to every task.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from chekhov_run.dispatch.dispatcher import Dispatcher
    from chekhov_run.dispatch.records import RunReport

__all__ = ["RUNS_DIR", "TRACE_FILE", "Keep", "TraceKeeping", "run_id", "trace_path"]

RUNS_DIR = "runs"  # under the campaign folder
TRACE_FILE = "run.h5"  # in runs/<run-id>/
PLOT_FILE = "index.html"  # in runs/<run-id>/, written by qcp-run plot


class Keep(StrEnum):
    """Which runs' traces a campaign keeps."""

    failures = "failures"
    all = "all"
    none = "none"


def _part(value: Any) -> str:
    """One key value in a run id: ints 4 digits, floats ``%g``, text with ``_`` for ``/``, etc."""
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, int) or (hasattr(value, "dtype") and value.dtype.kind in "iu"):
        return f"{int(value):04d}"
    if isinstance(value, float) or (hasattr(value, "dtype") and value.dtype.kind == "f"):
        return f"{float(value):g}"
    return re.sub(r"[^\w.]", "_", str(value))


def run_id(key: Sequence[Any]) -> str:
    """Name a run by its table key (``schema.key``'s values): ``0007-0.05-retiming``."""
    return "-".join(_part(v) for v in key)


def trace_path(out: Path, key: Sequence[Any]) -> Path:
    """Return ``out/runs/<run-id>/run.h5``, where a run's trace is kept."""
    return out / RUNS_DIR / run_id(key) / TRACE_FILE


@dataclass(frozen=True)
class TraceKeeping:
    """Where and which traces a campaign's run functions keep (picklable, for workers).

    Attributes:
        out: the campaign folder (as text); traces go to ``out/runs/<run-id>/run.h5``.
        keep: which runs: :class:`Keep`'s values.
    """

    out: str
    keep: str = Keep.failures.value

    def wants(self, outcome: str) -> bool:
        """Whether a run of this outcome keeps its trace."""
        if self.keep == Keep.all:
            return True
        return self.keep == Keep.failures and outcome != "success"

    def save(
        self,
        key: Sequence[Any],
        outcome: str,
        dispatcher: Dispatcher | None,
        report: RunReport | None = None,
    ) -> None:
        """Write the run's trace if its outcome is wanted (nothing without a dispatcher).

        Args:
            key: the run's table key (``schema.key``'s values, in order).
            outcome: the run's outcome.
            dispatcher: the dispatcher that ran it, finished.
            report: the report to write (default: the dispatcher's; the biped's: the one
                :func:`~chekhov_run.wiring.finish_run` completed).
        """
        if dispatcher is None or not self.wants(outcome):
            return
        from chekhov_run.io.runlog import write_log

        write_log(
            trace_path(Path(self.out), key),
            dispatcher.report() if report is None else report,
            dispatcher.trace(),
        )
