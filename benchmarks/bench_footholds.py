"""The dispatcher's tick with foothold choice, beside the same walk without regions.

The ten-step walk (``plans/walk-10-steps.yaml``) and the same walk with foothold regions
(``plans/walk-10-steps-regions.yaml``, ``qsp-compile gait --foothold-region 0.08,0.05``),
compiled here, dispatched on the ideal plant from the init regions' centres, undisturbed
and with a lateral state jump during a swing (the regions walk's landing then moves; the
fixed-foothold walk aborts there, so its ticks are those up to the abort).
Per run: the dispatcher's work per 10 ms tick, mean, median and max (the plant excluded).
The two plans run in turns, ``REPEATS`` pairs per case, so that a slow spell of a shared
host falls on both; the ratios (regions over fixed) are the medians of the pairs' ratios,
of the mean tick and of the median tick. A tick the host preempts costs milliseconds and
moves the mean, not the median: on a loaded host the median tick's ratio is the steadier
number (``make bench``, or ``python -m benchmarks footholds``).
"""

from __future__ import annotations

import statistics
import tempfile
from pathlib import Path

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_file
from chekhov_run import load
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump, jump_schedule
from chekhov_run.dispatch.records import RunReport
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.plants.registry import initial_states

PLANS = Path(__file__).resolve().parent.parent / "plans"
REPEATS = 5  # pairs of runs per case
#: The disturbed case: a lateral CM velocity jump during the fourth swing [s, m/s] (3.13–3.59
#: s, the fixed walk's timing, which the regions walk keeps until a landing is needed); the
#: regions walk steps aside and walks on, the fixed-foothold walk aborts there.
JUMP = StateJump("cm_y", 3.3, 0.0, -0.25)


def _run(qcp: QualitativeControlPlan, seed: int | None, jumps: list[StateJump]) -> RunReport:
    plant = IdealPlant(initial_states(qcp, seed))
    dispatcher = Dispatcher(qcp, plant)
    return dispatcher.run(before_tick=jump_schedule(jumps) if jumps else None)


def _paired(
    fixed: QualitativeControlPlan, regions: QualitativeControlPlan, jumps: list[StateJump]
) -> tuple[list[RunReport], list[RunReport]]:
    """``REPEATS`` runs of each plan, in turns (fixed, regions, fixed, …)."""
    pairs = [(_run(fixed, None, jumps), _run(regions, None, jumps)) for _ in range(REPEATS)]
    return [a for a, _ in pairs], [b for _, b in pairs]


def _ratio(regions: list[RunReport], fixed: list[RunReport], field: str) -> float:
    """Median over the pairs of ``regions.field / fixed.field``."""
    return statistics.median(
        getattr(r, field) / getattr(f, field) for r, f in zip(regions, fixed, strict=True)
    )


def main() -> None:
    """Print the tick's mean and max with and without foothold regions, and the ratio."""
    plans = {"fixed footholds": "walk-10-steps", "foothold regions": "walk-10-steps-regions"}
    with tempfile.TemporaryDirectory() as folder:
        loaded = {}
        for label, name in plans.items():
            path = write_artifact(
                Path(folder) / f"{name}.qcp.h5", compile_file(PLANS / f"{name}.yaml")
            )
            loaded[label] = load(path)
        pushed = f"centres, {JUMP.system} {JUMP.dyd:+g} m/s at {JUMP.time:g} s"
        cases: tuple[tuple[str, list[StateJump]], ...] = (("centres", []), (pushed, [JUMP]))
        print(
            f"{'plan':>17} {'start':>32} {'status':>10} {'landings moved':>15} "
            f"{'tick mean [us]':>15} {'median [us]':>12} {'max [ms]':>9}"
        )
        ratios = []
        for case, jumps in cases:
            fixed_runs, regions_runs = _paired(
                loaded["fixed footholds"], loaded["foothold regions"], jumps
            )
            runs = {"fixed footholds": fixed_runs, "foothold regions": regions_runs}
            for label, reports in runs.items():
                report = reports[0]
                moved = sum(1 for r in report.landings if any(r.offset)) if report.landings else 0
                landings = f"{moved}/{len(report.landings)}" if report.landings else "-"
                mean = statistics.median(r.tick_time_mean for r in reports)
                median = statistics.median(r.tick_time_median for r in reports)
                peak = max(r.tick_time_max for r in reports)
                print(
                    f"{label:>17} {case:>32} {report.status:>10} {landings:>15} "
                    f"{mean * 1e6:>15.0f} {median * 1e6:>12.0f} {peak * 1e3:>9.2f}"
                )
            ratios.append(
                (
                    case,
                    _ratio(regions_runs, fixed_runs, "tick_time_mean"),
                    _ratio(regions_runs, fixed_runs, "tick_time_median"),
                )
            )
        for case, of_mean, of_median in ratios:
            print(
                f"{case}: with foothold choice / without, median of {REPEATS} pairs: "
                f"mean tick {of_mean:.2f}x, median tick {of_median:.2f}x"
            )


if __name__ == "__main__":
    main()
