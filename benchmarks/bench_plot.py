"""``qcp-run plot`` on the ten-step walk's biped log: the wall time a user waits (target ≤ 5 s).

The walk (``plans/walk-10-steps.yaml``) is compiled and run once on the MuJoCo biped with
``--log``; then ``qcp-run plot LOG -o DIR`` runs as a child process (interpreter start,
matplotlib's import, the artifact read, every figure and the page), median of a few runs.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_file

PLAN = Path(__file__).resolve().parent.parent / "plans" / "walk-10-steps.yaml"
REPEATS = 3
TARGET = 5.0  # [s]
QCP_RUN = [sys.executable, "-m", "chekhov_run"]


def main() -> None:
    """Print the plot's median wall time and the figures it wrote."""
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        artifact = write_artifact(tmp / "walk.qcp.h5", compile_file(PLAN))
        log = tmp / "walk.h5"
        run = [*QCP_RUN, "run", str(artifact), "--plant", "biped", "--log", str(log)]
        done = subprocess.run(run, capture_output=True, text=True, check=False)
        if done.returncode not in (0, 3):
            raise SystemExit(f"the walk did not run: {done.stderr}")
        times = []
        for k in range(REPEATS):
            t0 = time.perf_counter()
            subprocess.run(
                [*QCP_RUN, "plot", str(log), "-o", str(tmp / f"plot{k}")],
                check=True,
                capture_output=True,
            )
            times.append(time.perf_counter() - t0)
        pngs = sorted(p.name for p in (tmp / "plot0").glob("*.png"))
    median = statistics.median(times)
    verdict = "within" if median <= TARGET else "OVER"
    print(
        f"qcp-run plot, ten-step walk on the biped: {median:.2f} s median of {REPEATS} "
        f"({verdict} the {TARGET:g} s target); {len(pngs)} figures: {', '.join(pngs)}"
    )
