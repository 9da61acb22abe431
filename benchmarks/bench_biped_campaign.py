"""A quick biped campaign: the paper's two-step walk, both tube kinds, a few runs per bin.

What ``qcp-run campaign W2-STEPWISE W2-CONSTANT --plant biped --runs 2 --impulses 0,4
--seed 1`` does (model errors on, ``--on-abort step``, every executor), twice: on 1 and
on 2 local processes, each into a fresh folder. Prints the table and the throughput of
each in runs per minute (a run: one executor on one artifact in one bin of one trial),
measured in the same process one after the other, and whether both wrote the same
summary (they must: each trial draws from its own seed). ~1–2 min on this machine.
The walk is ``plans/walk-2-steps-paper.yaml`` (±1 cm lift-off regions): the constant
sections do not walk the shipped plan's wider ones on the biped, and a campaign refuses
an artifact whose undisturbed run aborts.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

from chekhov_campaign.backends import LocalBackend
from chekhov_campaign.biped import BipedSpec
from chekhov_campaign.biped_campaign import BipedCampaign
from chekhov_campaign.store import SUMMARY_FILE, run_stored_campaign
from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_file
from chekhov_run import load

PLAN = Path(__file__).resolve().parent.parent / "plans" / "walk-2-steps-paper.yaml"
SPEC = BipedSpec(impulses=(0.0, 4.0), runs=2, seed=1)


def main() -> None:
    """Run the small campaign on 1 and 2 workers; print the table and runs/min of each."""
    with tempfile.TemporaryDirectory() as tmp:
        artifacts = [
            load(write_artifact(Path(tmp) / f"{k}.qcp.h5", compile_file(PLAN, tubes=k)))
            for k in ("stepwise", "constant")
        ]
        runs = SPEC.runs * len(SPEC.impulses) * len(artifacts) * len(SPEC.executors)
        summaries = []
        for workers in (1, 2):
            out = Path(tmp) / f"workers-{workers}"
            started = time.perf_counter()
            stored = run_stored_campaign(
                BipedCampaign(tuple(artifacts), SPEC), out, LocalBackend(workers)
            )
            elapsed = time.perf_counter() - started  # [s], the two reference runs included
            summaries.append(json.loads((out / SUMMARY_FILE).read_text()))
            if workers == 1:
                print(stored.summary["table"])
            print(
                f"{workers} worker{'s' if workers > 1 else ''}: {runs} runs in {elapsed:.1f} s, "
                f"{60 * runs / elapsed:.1f} runs/min",
                flush=True,
            )
        same = summaries[0] == summaries[1]
        print(f"same summary.json on 1 and 2 workers: {same}")


if __name__ == "__main__":
    main()
