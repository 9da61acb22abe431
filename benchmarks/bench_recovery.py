"""Falls after an abort on the MuJoCo biped, with ``--on-abort none``, ``stand`` and ``step``.

The paper's ten-step walk (`plans/walk-10-steps-paper.yaml`) on constant sections, one 0.1 s
pelvis push per run, each run as ``qcp-run run ART --plant biped --push SYS:T:0:DYD
--on-abort POLICY`` does it (the CLI's wiring and :func:`chekhov_run.wiring.finish_run`):

- issue 8's set: 0.1 m/s (4 N·s on the 40 kg robot, within the capture bound of
  DESIGN.md §8), laterally and forward, both signs, at 1.3 / 3.1 / 4.9 / 6.7 s (16);
- larger: lateral, magnitudes drawn uniformly in [0.2, 0.4] m/s (8–16 N·s, beyond the
  bound; seed 9), both signs, at the same times (8).

Prints per run the abort, the fall and the lead under each policy, then how many aborted
runs fell under each. ~5 min on this machine.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_file
from chekhov_run import load
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.dispatch.records import RunReport
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.plants.biped.recovery import ON_ABORT, OnAbort
from chekhov_run.wiring import build_plant, default_config, finish_run, schedule_biped_pushes

PLAN = Path(__file__).resolve().parent.parent / "plans" / "walk-10-steps-paper.yaml"
TIMES = (1.3, 3.1, 4.9, 6.7)  # [s]
SPEEDS = (0.2, 0.4)  # [m/s] the range of the drawn CM velocity jumps
SEED = 9


def issue8_pushes() -> list[StateJump]:
    """Return issue 8's 16 pushes of 0.1 m/s: lateral and forward, both signs, 4 times."""
    return [
        StateJump(system, t, 0.0, sign * 0.1)
        for system in ("cm_y", "cm_x")
        for t in TIMES
        for sign in (1.0, -1.0)
    ]


def large_pushes(seed: int = SEED) -> list[StateJump]:
    """Return the 8 seeded lateral pushes: both signs at each of the 4 times."""
    rng = np.random.default_rng(seed)
    out = []
    for t in TIMES:
        for sign in (1.0, -1.0):
            speed = float(rng.uniform(*SPEEDS))
            out.append(StateJump("cm_y", t, 0.0, round(sign * speed, 3)))
    return out


def run_pushed(qcp: QualitativeControlPlan, jump: StateJump, on_abort: OnAbort) -> RunReport:
    """Dispatch the walk on the biped under one push, then the recovery after an abort."""
    plant, origin = build_plant("biped", qcp, None)
    schedule_biped_pushes(plant, [jump])
    dispatcher = Dispatcher(qcp, plant, default_config("biped"), origin=origin)
    return finish_run(dispatcher.run(), plant, on_abort)


def measure(qcp: QualitativeControlPlan, jumps: list[StateJump]) -> None:
    """Run each push under each policy; print the runs and the falls of the aborted ones."""
    falls = dict.fromkeys(ON_ABORT, 0)
    aborted = dict.fromkeys(ON_ABORT, 0)
    for jump in jumps:
        line = [f"{jump.system}:{jump.time:g}:0:{jump.dyd:+.3f}"]
        for policy in ON_ABORT:
            r = run_pushed(qcp, jump, policy)
            if r.abort is None:
                # No abort, no recovery: the other policy would run the same.
                line.append(f"succeeded, fell {r.fell}")
                break
            aborted[policy] += 1
            falls[policy] += r.fell
            lead = ""
            if r.fall_time is not None and r.abort_lead is not None:
                lead = f" at {r.fall_time:.3f} s, lead {r.abort_lead:+.3f} s"
            line.append(f"{policy}: abort {r.abort.time:.3f} s, fell {r.fell}{lead}")
        print("    " + "; ".join(line), flush=True)
    for policy in ON_ABORT:
        print(f"  --on-abort {policy}: {falls[policy]} of {aborted[policy]} aborted runs fell")


def main() -> None:
    """Run both push sets under each policy; print the falls of the aborted runs."""
    with tempfile.TemporaryDirectory() as tmp:
        qcp = load(write_artifact(Path(tmp) / "walk.qcp.h5", compile_file(PLAN, tubes="constant")))
    started = time.perf_counter()
    print("issue 8's pushes, 0.1 m/s (4 N·s), lateral and forward:")
    measure(qcp, issue8_pushes())
    print(f"lateral pushes of {SPEEDS[0]}–{SPEEDS[1]} m/s (seed {SEED}):")
    measure(qcp, large_pushes())
    print(f"  {time.perf_counter() - started:.0f} s wall", flush=True)


if __name__ == "__main__":
    main()
