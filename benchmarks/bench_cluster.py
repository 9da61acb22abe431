"""Campaign throughput: runs per minute on local processes and on a Dask LocalCluster.

One campaign (sway, stepwise sections, 2 velocity bins, every executor: a run is 8
executor runs) through :func:`chekhov_campaign.store.run_stored_campaign` into a
fresh folder per backend, with 1 and 2 workers: the local pool (1 worker: this process)
and ``--dask local:N`` (N single-threaded worker processes). The times include writing
runs.h5 and summary.json, not the cluster's start (printed apart). ~1 minute on 2 cores.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from chekhov_campaign.backends import open_backend
from chekhov_campaign.ideal import IdealCampaign, IdealSpec
from chekhov_campaign.store import SUMMARY_FILE, run_stored_campaign
from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_file
from chekhov_run import load

PLANS = Path(__file__).resolve().parent.parent / "plans"
SPEC = IdealSpec(magnitudes=(0.3, 1.0), runs=int(os.environ.get("CHEKHOV_BENCH_RUNS", 40)), seed=3)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        qcp = load(write_artifact(folder / "sway.qcp.h5", compile_file(PLANS / "sway.yaml")))
        print(
            f"sway, {SPEC.runs} runs x {len(SPEC.magnitudes)} bins x {len(SPEC.executors)} "
            f"executors, seed {SPEC.seed}; {os.cpu_count()} cores"
        )
        print(f"{'backend':>22} | {'workers':>7} | {'start [s]':>9} | {'run [s]':>7} | runs/min")
        rates: dict[tuple[str, int], float] = {}
        summaries: set[bytes] = set()
        for workers in (1, 2):
            for name in ("local", "dask"):
                out = folder / f"{name}-{workers}"
                start = time.perf_counter()
                dask = f"local:{workers}" if name == "dask" else None
                with open_backend(workers if dask is None else 1, dask) as backend:
                    started = time.perf_counter()
                    run_stored_campaign(IdealCampaign(qcp, SPEC), out, backend)
                    seconds = time.perf_counter() - started
                rates[name, workers] = SPEC.runs / seconds * 60.0
                summaries.add((out / SUMMARY_FILE).read_bytes())
                label = "local pool" if name == "local" else "Dask LocalCluster"
                print(
                    f"{label:>22} | {workers:>7} | {started - start:>9.2f} | {seconds:>7.2f} | "
                    f"{rates[name, workers]:>8.0f}"
                )
        for workers in (1, 2):
            ratio = rates["dask", workers] / rates["local", workers]
            print(f"Dask / local, {workers} worker(s): {ratio:.2f}")
        for name in ("local", "dask"):
            print(f"{name}: 2 workers / 1 worker: {rates[name, 2] / rates[name, 1]:.2f}")
        print(f"the same summary.json on all four: {'yes' if len(summaries) == 1 else 'NO'}")


if __name__ == "__main__":
    main()
