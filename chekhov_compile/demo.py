"""``make demo``: compile every plan, check it, and dispatch plans on both plants.

Usage: ``python -m chekhov_compile.demo BUILD_DIR``. Writes ``BUILD_DIR/*.qcp.h5``,
pictures of the sway plan's flow tubes, and runs (``qcp-run run``, each in its own
process so that MuJoCo's GL backend can be chosen before it is imported): the two-step
walk on the ideal plant, then the sway plan and the ten-step walk on the MuJoCo biped
(with videos when offscreen rendering works).
"""

from __future__ import annotations

import os
import subprocess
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
        print()
    status |= run_plans(build)
    return status


def _qcp_run(args: list[str], env: dict[str, str] | None = None) -> int:
    """Run ``qcp-run`` in a child process, showing its output; return its exit code."""
    print("$ qcp-run " + " ".join(args), flush=True)
    done = subprocess.run([sys.executable, "-m", "chekhov_run", *args], env=env, check=False)
    print(flush=True)
    return done.returncode


def run_plans(build: Path) -> int:
    """Dispatch the compiled plans on the ideal plant and the biped; return the exit code."""
    from chekhov_run.plants.render import find_backend

    status = 0
    walk10, walk2, sway = (build / f"{n}.qcp.h5" for n in ("walk-10-steps", "walk-2-steps", "sway"))
    backend = find_backend()
    if backend is None:
        print("no offscreen OpenGL backend (make gl): running the biped without videos")
    env = None if backend is None else dict(os.environ, MUJOCO_GL=backend)

    def biped(art: Path, name: str, camera: str) -> list[str]:
        args = ["run", str(art), "--plant", "biped", "--log", str(build / f"{name}.h5")]
        if backend is not None:
            args += ["--video", str(build / name), "--camera", camera]
        return args

    if walk2.is_file():
        status |= _qcp_run(["run", str(walk2), "--plant", "ideal"]) != 0
    if sway.is_file():
        status |= _qcp_run(biped(sway, "sway-biped", "front"), env) != 0
    if walk10.is_file():
        status |= _qcp_run(biped(walk10, "walk-10-steps-biped", "side"), env) != 0
    return int(status)


if __name__ == "__main__":
    sys.exit(run_demo(Path(sys.argv[1] if len(sys.argv) > 1 else "build")))
