"""A quick kick campaign: the walk-and-kick plan on the biped with the ball, a few trials.

What the kick campaign (``KickCampaign``) does for ``qcp-run campaign build/kick.qcp.h5
--plant biped --ball --runs 2 --outside-runs 1 --seed 1`` (model errors on, ``--on-abort step``,
every executor: retiming, no_retiming, fixed), on 2 local processes into a fresh folder.
Prints the table and the throughput in runs per minute (a run: one executor in one
trial), the reference run included. ~25 s on this machine (9 runs).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from chekhov_campaign.backends import LocalBackend
from chekhov_campaign.kick import KickSpec
from chekhov_campaign.kick_campaign import KickCampaign
from chekhov_campaign.store import run_stored_campaign
from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_file
from chekhov_run import load

PLAN = Path(__file__).resolve().parent.parent / "plans" / "walk-and-kick.yaml"
SPEC = KickSpec(runs=2, outside_runs=1, seed=1)


def main() -> None:
    """Run the small campaign on 2 workers; print its table and runs/min."""
    with tempfile.TemporaryDirectory() as tmp:
        qcp = load(write_artifact(Path(tmp) / "kick.qcp.h5", compile_file(PLAN)))
        runs = (SPEC.runs + SPEC.outside_runs) * len(SPEC.executors)
        started = time.perf_counter()
        stored = run_stored_campaign(
            KickCampaign(qcp, SPEC), Path(tmp) / "campaign", LocalBackend(2)
        )
        elapsed = time.perf_counter() - started  # [s], the reference run included
        print(stored.summary["table"])
        print(
            f"2 workers: {runs} runs in {elapsed:.1f} s, {60 * runs / elapsed:.1f} runs/min",
            flush=True,
        )


if __name__ == "__main__":
    main()
