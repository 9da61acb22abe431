"""The ten-step walk on the MuJoCo biped under one pelvis push, with each tube kind.

The push set of issue 8 (and DESIGN.md §8): one 0.1 s pelvis push delivering a CM
velocity jump of 0.05 or 0.1 m/s (2 or 4 N·s on the 40 kg robot), at 1.3 / 3.1 / 4.9 /
6.7 s, laterally (cm_y) and forward (cm_x), both signs: 16 runs per magnitude, as
``qcp-run run ART --plant biped --push cm_y:T:0:DYD`` does them (the CLI's wiring and the
biped's preset, target firing). The stepwise artifact compiled from plans/walk-10-steps.yaml,
the constant one from plans/walk-10-steps-paper.yaml (the paper's ±1 cm lift-off regions).
Deterministic (no seed: the standing start). ~2 min per kind on this machine.
"""

from __future__ import annotations

import tempfile
import time
from collections import Counter
from pathlib import Path

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_file
from chekhov_run import load
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.wiring import build_plant, default_config, schedule_biped_pushes

PLANS = {
    "stepwise": Path(__file__).resolve().parent.parent / "plans" / "walk-10-steps.yaml",
    "constant": Path(__file__).resolve().parent.parent / "plans" / "walk-10-steps-paper.yaml",
}
TIMES = (1.3, 3.1, 4.9, 6.7)  # [s]
MAGNITUDES = (0.05, 0.1)  # [m/s]


def main() -> None:
    """Run the push set with stepwise and constant sections; print the outcomes."""
    with tempfile.TemporaryDirectory() as tmp:
        for tubes in ("stepwise", "constant"):
            out = Path(tmp) / f"{tubes}.qcp.h5"
            qcp = load(write_artifact(out, compile_file(PLANS[tubes], tubes=tubes)))
            started = time.perf_counter()
            plant, origin = build_plant("biped", qcp, None)
            report = Dispatcher(qcp, plant, default_config("biped"), origin=origin).run()
            undisturbed = "succeeds"
            if report.abort is not None:
                undisturbed = f"aborts: {report.abort.message}"
            print(f"--tubes {tubes}: undisturbed walk {undisturbed}")
            for magnitude in MAGNITUDES:
                outcomes: Counter[str] = Counter()
                reasons: list[str] = []
                for system in ("cm_y", "cm_x"):
                    for t in TIMES:
                        for sign in (1.0, -1.0):
                            plant, origin = build_plant("biped", qcp, None)
                            d = Dispatcher(qcp, plant, default_config("biped"), origin=origin)
                            jump = StateJump(system, t, 0.0, sign * magnitude)
                            schedule_biped_pushes(plant, [jump])
                            r = d.run()
                            key = f"{system} {'ok' if r.succeeded else 'abort'}"
                            outcomes[key] += 1
                            if not r.succeeded and r.abort is not None and len(reasons) < 2:
                                reasons.append(f"{jump}: {r.abort.message[:140]}")
                ok = sum(v for k, v in outcomes.items() if k.endswith("ok"))
                print(
                    f"  {magnitude:g} m/s ({magnitude * 40.1:.1f} N·s): {ok} of 16 succeed "
                    f"(lateral {outcomes['cm_y ok']}/8, forward {outcomes['cm_x ok']}/8)"
                )
                for reason in reasons:
                    print(f"    e.g. {reason}")
            print(f"  {time.perf_counter() - started:.0f} s wall", flush=True)


if __name__ == "__main__":
    main()
