"""``make demo``: compile every plan, check it, and dispatch plans on both plants.

Usage: ``python -m chekhov_compile.demo [BUILD_DIR] [--plans DIR]``; the plans are the
``*.yaml`` files of ``DIR``, by default ``./plans`` (``make demo`` runs at the top of the
repository; an installed package does not carry the plans). Writes ``BUILD_DIR/*.qcp.h5``,
pictures of the sway plan's flow tubes, and runs (``qcp-run run``, each in its own
process so that MuJoCo's GL backend can be chosen before it is imported): the two-step
walk on the ideal plant, then the sway plan, the ten-step walk and the walk to a rolling
ball and its kick on the MuJoCo biped (with videos when offscreen rendering works).
"""

from __future__ import annotations

import argparse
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
from chekhov_run.io.summary import describe

#: When the demo's ball reaches the kick point [s after the start]: the middle of
#: walk-and-kick's contingent window, start => ball_arrives in [2.352, 3.248] s.
KICK_ARRIVAL = 2.8

#: Where the plans are when ``--plans`` is not given, relative to the current folder.
DEFAULT_PLANS = Path("plans")


def find_plans(plans: Path | None = None) -> Path:
    """Return the folder of plans to run: ``plans``, else ``./plans``.

    Args:
        plans: the folder given by the user, or None for :data:`DEFAULT_PLANS`.

    Returns:
        The folder; it holds at least one ``*.yaml`` plan.

    Raises:
        FileNotFoundError: no such folder, or no plan in it; the message says what to pass.
    """
    folder = DEFAULT_PLANS if plans is None else plans
    where = f"{folder}" if plans is not None else f"{folder}/ in {Path.cwd()}"
    how = "pass --plans DIR (a folder of *.yaml plans, such as a clone's plans/)"
    if not folder.is_dir():
        raise FileNotFoundError(
            f"no plans folder: {where} does not exist; run from the top of the repository or {how}"
        )
    if not any(folder.glob("*.yaml")):
        raise FileNotFoundError(f"no plans: {where} holds no *.yaml file; {how}")
    return folder


def run_demo(build: Path, plans: Path | None = None) -> int:
    """Compile each plan of ``plans`` into ``build`` and print its summary; return the exit code.

    Args:
        build: the output folder (created).
        plans: the folder of ``*.yaml`` plans; None: ``./plans`` (see :func:`find_plans`).

    Returns:
        The exit code: 0 when every plan compiled, checked and ran.

    Raises:
        FileNotFoundError: no plans folder, or no plan in it.
    """
    plans = find_plans(plans)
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
    from chekhov_run.plants.biped.render import find_backend

    status = 0
    names = ("walk-10-steps", "walk-2-steps", "sway", "walk-and-kick")
    walk10, walk2, sway, kick = (build / f"{n}.qcp.h5" for n in names)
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
    if kick.is_file():
        # The ball comes at the middle of its contingent window (docs/kick.md).
        args = [*biped(kick, "walk-and-kick-biped", "side"), "--ball-arrival", f"{KICK_ARRIVAL}"]
        status |= _qcp_run(args, env) != 0
    return int(status)


def main(argv: list[str] | None = None) -> int:
    """Run the demo from the command line; a missing plans folder is a one-line error.

    Args:
        argv: the arguments after the program name (default: ``sys.argv[1:]``).

    Returns:
        The exit code: 0 on success, 1 when a step failed or no plans were found.
    """
    parser = argparse.ArgumentParser(
        prog="python -m chekhov_compile.demo",
        description="Compile and check every plan, draw the sway plan's tubes, run plans.",
    )
    parser.add_argument(
        "build",
        nargs="?",
        type=Path,
        default=Path("build"),
        metavar="BUILD_DIR",
        help="output folder [build]",
    )
    parser.add_argument(
        "--plans", type=Path, default=None, metavar="DIR", help="folder of *.yaml plans [./plans]"
    )
    args = parser.parse_args(argv)
    try:
        return run_demo(args.build, args.plans)
    except FileNotFoundError as exc:
        print(f"demo: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
