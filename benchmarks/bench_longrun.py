"""Long missions: what a walk of N steps costs to compile, to store, to load and to run.

One row per walk length (``qsp-compile gait --steps N``; 10, 100 and 1 000 steps), the
table of issue 24: compile time and peak RSS, artifact size, ``qcp-run run``'s peak RSS on
the ideal plant, ``load()`` time, the dispatcher's start-up, tick mean / max and overruns
(ticks longer than the control period). Every step runs in a subprocess of its own, so
that each peak RSS (``wait4``'s ``ru_maxrss``) is that run's alone; a step that takes
longer than the row's time limit, or more memory than the limit, is reported as such
instead of hanging (or swapping) the machine.

Environment (``make bench`` or ``python -m benchmarks longrun``):

- ``LONGRUN_STEPS``: the walk lengths, comma-separated (default ``10,100,1000``);
- ``LONGRUN_BIPED=1``: also run the biped (MuJoCo; about 3 s of wall time per step);
- ``LONGRUN_TIMEOUT``: seconds allowed to each subprocess (default 300);
- ``LONGRUN_MEMORY_MB``: address space allowed to each subprocess [MB] (default 4096).
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

STEPS = tuple(int(n) for n in os.environ.get("LONGRUN_STEPS", "10,100,1000").split(","))
BIPED = os.environ.get("LONGRUN_BIPED", "") not in ("", "0")
TIMEOUT = float(os.environ.get("LONGRUN_TIMEOUT", "300"))  # [s] per subprocess
MEMORY_MB = int(os.environ.get("LONGRUN_MEMORY_MB", "4096"))  # [MB] per subprocess

LOAD_TIME = (
    "import sys, time\n"
    "from chekhov_run.io.artifact import load\n"
    "t0 = time.perf_counter()\n"
    "load(sys.argv[1])\n"
    "print(time.perf_counter() - t0)\n"
)


@dataclass(frozen=True)
class Outcome:
    """One subprocess: how it ended, its wall time [s], peak RSS [MB] and output."""

    status: str  # "ok", "failed (exit N)", "timeout", "out of memory"
    wall: float  # [s]
    peak_rss: float  # [MB]
    stdout: str

    @property
    def ok(self) -> bool:
        """Whether it exited 0."""
        return self.status == "ok"


def _limit_memory() -> None:  # runs in the child, before exec
    limit = MEMORY_MB * 2**20
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def measure(args: list[str], ok_codes: tuple[int, ...] = (0,)) -> Outcome:
    """Run ``args`` in a subprocess with the time and memory limits; wait for it alone.

    ``os.wait4`` gives the child's own resource use: its ``ru_maxrss`` [kB on Linux] is
    the peak RSS of that run, not of every child so far.
    """
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        started = time.perf_counter()
        child = subprocess.Popen(args, stdout=out, stderr=err, preexec_fn=_limit_memory)
        status = None
        while status is None:
            pid, code, usage = os.wait4(child.pid, os.WNOHANG)
            if pid:
                status = code
                break
            if time.perf_counter() - started > TIMEOUT:
                child.send_signal(signal.SIGKILL)
                _, _, usage = os.wait4(child.pid, 0)
                child.returncode = -9
                return Outcome("timeout", TIMEOUT, usage.ru_maxrss / 1024, "")
            time.sleep(0.05)
        wall = time.perf_counter() - started
        child.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        text, errors = out.read().decode(), err.read().decode()
    rss = usage.ru_maxrss / 1024  # [MB]
    if child.returncode in ok_codes:
        return Outcome("ok", wall, rss, text)
    if "memory" in errors.lower():  # MemoryError, "Cannot allocate memory", mmap failures
        return Outcome("out of memory", wall, rss, text)
    return Outcome(f"failed (exit {child.returncode})", wall, rss, text)


def _python(*args: str) -> list[str]:
    return [sys.executable, *args]


def row(steps: int, folder: Path) -> dict[str, str]:
    """Measure one walk length; every cell as printed."""
    cells = {"steps": str(steps)}
    plan = folder / f"walk-{steps}.yaml"
    artifact = folder / f"walk-{steps}.qcp.h5"
    made = measure(_python("-m", "chekhov_compile", "gait", "--steps", str(steps), "-o", str(plan)))
    if not made.ok:
        cells["compile"] = f"gait: {made.status}"
        return cells
    built = measure(_python("-m", "chekhov_compile", str(plan), "-o", str(artifact)))
    cells["compile"] = f"{built.wall:.1f} s" if built.ok else built.status
    cells["compile RSS"] = f"{built.peak_rss:.0f} MB"
    if not built.ok:
        return cells
    cells["artifact"] = f"{artifact.stat().st_size / 1e6:.1f} MB"
    loaded = measure(_python("-c", LOAD_TIME, str(artifact)))
    cells["load()"] = f"{float(loaded.stdout):.2f} s" if loaded.ok else loaded.status
    for plant in ("ideal", "biped") if BIPED else ("ideal",):
        report = folder / f"walk-{steps}-{plant}.json"
        ran = measure(
            _python("-m", "chekhov_run", "run", str(artifact), "--plant", plant)
            + ["--report", str(report)],
            ok_codes=(0, 3),  # an abort is a run too: its report says so
        )
        key = "" if plant == "ideal" else " (biped)"
        cells[f"run RSS{key}"] = f"{ran.peak_rss:.0f} MB" if ran.ok else ran.status
        if not ran.ok:
            continue
        r = json.loads(report.read_text())
        startup = r.get("startup_time")  # absent in reports of older runtimes
        cells[f"start-up{key}"] = f"{startup:.3f} s" if startup is not None else "-"
        cells[f"tick mean / max{key}"] = (
            f"{r['tick_time_mean'] * 1e6:.0f} us / {r['tick_time_max'] * 1e3:.2f} ms"
        )
        cells[f"overruns{key}"] = str(r["overruns"]) + (
            "" if r["status"] == "succeeded" else " ABORTED"
        )
    return cells


def main() -> None:
    """Print the table, one row per walk length, as each row is measured."""
    columns = ["steps", "compile", "compile RSS", "artifact", "run RSS", "load()", "start-up"]
    columns += ["tick mean / max", "overruns"]
    if BIPED:
        columns += ["run RSS (biped)", "start-up (biped)", "tick mean / max (biped)"]
        columns += ["overruns (biped)"]
    print(
        f"walks of N steps, ideal plant{' and biped' if BIPED else ''}; each step in a "
        f"subprocess limited to {TIMEOUT:g} s and {MEMORY_MB} MB"
    )
    print(" | ".join(columns))
    with tempfile.TemporaryDirectory() as folder:
        for steps in STEPS:
            cells = row(steps, Path(folder))
            print(" | ".join(cells.get(c, "-") for c in columns), flush=True)


if __name__ == "__main__":
    main()
