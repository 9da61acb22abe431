"""The dispatcher's tick with foothold choice, beside the same walk without regions.

The ten-step walk (``plans/walk-10-steps.yaml``) and the same walk with foothold regions
(``plans/walk-10-steps-regions.yaml``, ``qsp-compile gait --foothold-region 0.08,0.05``),
compiled here, dispatched on the ideal plant from the init regions' centres, undisturbed
and with a lateral state jump during a swing (the regions walk's landing then moves; the
fixed-foothold walk aborts there, so its ticks are those up to the abort).
Per run: the dispatcher's work per 10 ms tick, mean and max (the plant excluded), and
the regions walk's mean over the plain walk's, measured in the same run (``make bench``,
or ``python -m benchmarks footholds``).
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
REPEATS = 3
#: The disturbed case: a lateral CM velocity jump during the fourth swing [s, m/s] (3.13–3.59
#: s, the fixed walk's timing, which the regions walk keeps until a landing is needed); the
#: regions walk steps aside and walks on, the fixed-foothold walk aborts there.
JUMP = StateJump("cm_y", 3.3, 0.0, -0.25)


def _run(qcp: QualitativeControlPlan, seed: int | None, jumps: list[StateJump]) -> RunReport:
    plant = IdealPlant(initial_states(qcp, seed))
    dispatcher = Dispatcher(qcp, plant)
    return dispatcher.run(before_tick=jump_schedule(jumps) if jumps else None)


def _measure(
    qcp: QualitativeControlPlan, seed: int | None, jumps: list[StateJump]
) -> tuple[RunReport, float, float]:
    """Run ``REPEATS`` times: the run of the least mean, the median mean [s], the max [s]."""
    reports = [_run(qcp, seed, jumps) for _ in range(REPEATS)]
    means = [r.tick_time_mean for r in reports]
    best = reports[means.index(min(means))]
    return best, statistics.median(means), max(r.tick_time_max for r in reports)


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
        cases = (("centres", None, []), (pushed, None, [JUMP]))
        print(
            f"{'plan':>17} {'start':>32} {'status':>10} {'landings moved':>15} "
            f"{'tick mean [us]':>15} {'tick max [ms]':>14}"
        )
        means: dict[tuple[str, str], float] = {}
        for case, seed, jumps in cases:
            for label, qcp in loaded.items():
                report, mean, peak = _measure(qcp, seed, jumps)
                moved = sum(1 for r in report.landings if any(r.offset)) if report.landings else 0
                landings = f"{moved}/{len(report.landings)}" if report.landings else "-"
                means[(case, label)] = mean
                print(
                    f"{label:>17} {case:>32} {report.status:>10} {landings:>15} "
                    f"{mean * 1e6:>15.0f} {peak * 1e3:>14.2f}"
                )
        for case, _, _ in cases:
            ratio = means[(case, "foothold regions")] / means[(case, "fixed footholds")]
            print(f"{case}: tick mean with foothold choice / without: {ratio:.2f}x")


if __name__ == "__main__":
    main()
