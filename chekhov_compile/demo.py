"""``make demo``: compile every plan in ``plans/``, check it, and show what was compiled.

Usage: ``python -m chekhov_compile.demo BUILD_DIR``. Writes ``BUILD_DIR/*.qcp.h5`` and,
for the sway plan, pictures of its flow tubes.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.check import check_artifact
from chekhov_compile.compiler import compile_file
from chekhov_compile.exceptions import CompileError
from chekhov_run import load
from chekhov_run.summary import describe

PLANS = Path(__file__).resolve().parent.parent / "plans"


def run_demo(build: Path, plans: Path = PLANS) -> int:
    """Compile each plan of ``plans`` into ``build`` and print its summary; return the exit code."""
    build.mkdir(parents=True, exist_ok=True)
    status = 0
    for plan in sorted(plans.glob("*.yaml")):
        out = build / (plan.stem + ".qcp.h5")
        started = time.perf_counter()
        try:
            compiled = compile_file(plan)
            write_artifact(out, compiled)
        except CompileError as exc:
            print(f"{plan}: FAILED: {exc}", file=sys.stderr)
            status = 1
            continue
        elapsed = time.perf_counter() - started
        print(f"== {plan.name} -> {out}: {compiled.summary()} in {elapsed:.3f} s")
        print(describe(load(out)))
        try:
            print(check_artifact(out, samples=50).summary())
        except CompileError as exc:
            print(f"{out}: CHECK FAILED: {exc}", file=sys.stderr)
            status = 1
        print()
    sway = build / "sway.qcp.h5"
    if sway.is_file():
        from chekhov_compile.plot import plot_initial_sections, plot_tube

        qcp = load(sway)
        pictures = [
            plot_tube(qcp, "shift_left", build / "sway-shift_left-phase.png"),
            plot_tube(qcp, "shift_back", build / "sway-shift_back-3d.png", view="3d"),
            plot_initial_sections(qcp, "shift_left", build / "sway-shift_left-initial.png"),
        ]
        print("flow tube pictures: " + ", ".join(str(p) for p in pictures))
    return status


if __name__ == "__main__":
    sys.exit(run_demo(Path(sys.argv[1] if len(sys.argv) > 1 else "build")))
