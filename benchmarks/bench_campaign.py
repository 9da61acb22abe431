"""Robustness campaign: the dispatcher against baselines under seeded state jumps (ideal plant).

For each plan and magnitude bin, every executor of :mod:`chekhov_campaign` meets the
same seeded disturbances (one jump per run on a random ``cm_*`` system at a random time);
the table gives success / clean abort / silent failure rates. Then the worst-timed jumps,
at the tick an event fires, which expose forced firings. The plans are compiled from
``plans/`` into a temporary folder; trials fan out over two local processes.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections import Counter
from pathlib import Path

from chekhov_campaign import (
    EXECUTORS,
    OUTCOMES,
    CampaignResult,
    Kind,
    run_campaign,
    run_event_jumps,
)
from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_file
from chekhov_run import load
from chekhov_run.io.artifact import QualitativeControlPlan

PLANS = Path(__file__).resolve().parent.parent / "plans"
SEED = 20261214
WORKERS = max(1, min(2, os.cpu_count() or 1))

# (plan, kind, bins [m/s] or [m], runs per bin), each with stepwise and with constant
# sections: ~3 min on two cores. CHEKHOV_CAMPAIGN=full runs the campaign of
# docs/robustness.md (~15 min).
QUICK: tuple[tuple[str, Kind, tuple[float, ...], int], ...] = (
    ("sway", "velocity", (0.3, 1.0), 20),
    ("walk-2-steps", "velocity", (0.05, 0.2), 30),
    ("walk-10-steps", "velocity", (0.1,), 8),
)
FULL: tuple[tuple[str, Kind, tuple[float, ...], int], ...] = (
    ("sway", "velocity", (0.1, 0.3, 0.5, 1.0), 100),
    ("sway", "position", (0.01, 0.05, 0.1), 60),
    ("walk-2-steps", "velocity", (0.02, 0.05, 0.1, 0.2, 0.3), 100),
    ("walk-10-steps", "velocity", (0.05, 0.1, 0.2), 40),
)
TUBES = ("stepwise", "constant")


def _load(folder: Path, name: str, tubes: str) -> QualitativeControlPlan:
    out = folder / f"{name}-{tubes}.qcp.h5"
    return load(write_artifact(out, compile_file(PLANS / f"{name}.yaml", tubes=tubes)))


def _summary(result: CampaignResult) -> None:
    """Print each executor's success with its Wilson interval beside the viability bound."""
    for m in result.magnitudes:
        cells = []
        for e in result.executors:
            r = result.rates(e, m)
            lo, hi = r.success_interval
            cells.append(f"{e} {r.success:.0%} [{lo:.0%}, {hi:.0%}]")
        viable = result.viable_share(m)
        bound = "" if viable != viable else f"; viable at the jump {viable:.0%}"
        print(f"  {m:g}: " + ", ".join(cells) + bound)


def _notes(result: CampaignResult) -> None:
    """Print what the table hides: paired comparisons, re-timed runs, silent failures."""
    print(
        "  paired (trial, bin) losses, A failed where B succeeded: retiming/no_retiming "
        f"{result.dominance('retiming', 'no_retiming')}, retiming/fixed "
        f"{result.dominance('retiming', 'fixed')}, retiming_target/fixed "
        f"{result.dominance('retiming_target', 'fixed')}, fixed/retiming_target "
        f"{result.dominance('fixed', 'retiming_target')}"
    )
    retimed = ", ".join(
        f"{m:g}: {result.rates('retiming', m).retimed:.2f}" for m in result.magnitudes
    )
    print(f"  fraction of 'retiming' runs re-timed at least once, by bin: {retimed}")
    silent = [r for r in result.results if r.outcome == "silent failure" and r.executor != "fixed"]
    for r in silent[:2]:
        print(f"  silent failure of {r.executor}: {r.jump} -> {r.reason}")


def main() -> None:
    """Run the campaigns and print their tables."""
    full = os.environ.get("CHEKHOV_CAMPAIGN", "") == "full"
    campaigns = FULL if full else QUICK
    print(
        f"seed {SEED}, {WORKERS} worker process(es), {'full' if full else 'quick'} campaign; "
        "cells: success / clean abort / silent failure"
    )
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        names = dict.fromkeys(c[0] for c in campaigns)
        plans = {(n, t): _load(folder, n, t) for n in names for t in TUBES}
        for (name, tubes), qcp in plans.items():
            print(f"  plan {name} ({tubes}): sha256 {qcp.plan_sha256[:12]} of plans/{name}.yaml")
        for name, kind, bins, runs in campaigns:
            for tubes in TUBES:
                started = time.perf_counter()
                qcp = plans[name, tubes]
                result = run_campaign(qcp, bins, runs, SEED, kind=kind, workers=WORKERS)
                print(f"--tubes {tubes}: " + result.table())
                _summary(result)
                _notes(result)
                print(f"  {time.perf_counter() - started:.1f} s wall\n", flush=True)
        print("Jumps of 0.05 m/s at the tick an event fires (centre start, every cm_* and sign):")
        for name, tubes in (("sway", "stepwise"), ("walk-2-steps", "stepwise")):
            results = run_event_jumps(plans[name, tubes], 0.05)
            for executor in EXECUTORS:
                count = Counter(r.outcome for r in results if r.executor == executor)
                n = sum(count.values())
                cells = " / ".join(f"{count[o]}" for o in OUTCOMES)
                print(f"  {name:>13} {executor:>16}: {cells} of {n}")
            forced = [r for r in results if r.executor == "retiming" and "outside" in r.reason]
            if forced:
                print(f"  e.g. retiming: {forced[0].jump} -> {forced[0].reason}")


if __name__ == "__main__":
    main()
