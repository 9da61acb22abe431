"""``qsp-compile check`` on the ten-step walk's artifact, and what the checksums cost.

Prints: the check's wall time (median of a few runs of the real command, each in its own
process) and its peak memory (the process's largest resident set); the artifact's size
with the integrity protection (format 4: fletcher32 on every dataset, checksummed
metadata) and with the storage of format 3 (the same datasets, no fletcher32, HDF5's
earliest file format); and ``chekhov_run.load`` on each, interleaved in one run (the
format-3 copy loaded without the checksum pass, as the reader of format 3 did).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from unittest import mock

import h5py

import chekhov_run.io.artifact
from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_file
from chekhov_run import load

PLAN = Path(__file__).resolve().parent.parent / "plans" / "walk-10-steps.yaml"
CHECK_RUNS = 3
LOAD_RUNS = 7
QSP_COMPILE = Path(sys.executable).parent / "qsp-compile"


def unprotected_copy(source: Path, target: Path) -> None:
    """Write ``source``'s datasets and attributes as format 3 stored them: no fletcher32."""
    with h5py.File(source, "r") as src, h5py.File(target, "w") as out:

        def copy(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Group):
                group = out.require_group(name)
                group.attrs.update(obj.attrs)
            elif isinstance(obj, h5py.Dataset):
                big = obj.compression is not None
                extra = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
                out.create_dataset(name, data=obj[()], dtype=obj.dtype, **(extra if big else {}))
                out[name].attrs.update(obj.attrs)

        out.attrs.update(src.attrs)
        src.visititems(copy)


def check_once(path: Path) -> tuple[float, float]:
    """Run ``qsp-compile check`` once; return (wall time [s], peak resident memory [MB])."""
    t0 = time.perf_counter()
    process = subprocess.Popen(
        [str(QSP_COMPILE), "check", str(path)], stdout=subprocess.DEVNULL, env=os.environ.copy()
    )
    _, status, usage = os.wait4(process.pid, 0)
    seconds = time.perf_counter() - t0
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        raise SystemExit(f"qsp-compile check {path} exited {process.returncode}")
    return seconds, usage.ru_maxrss / 1024  # Linux reports kilobytes


def time_load(path: Path, runs: int, loader: Callable[[Path], object]) -> list[float]:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        loader(path)
        times.append(time.perf_counter() - t0)
    return times


def main() -> None:
    """Print the check's time and memory, the artifact's sizes and load times."""
    compiled = compile_file(PLAN)
    with tempfile.TemporaryDirectory() as folder:
        protected = write_artifact(Path(folder) / "walk.qcp.h5", compiled)
        bare = Path(folder) / "walk-format3.qcp.h5"
        unprotected_copy(protected, bare)
        runs = [check_once(protected) for _ in range(CHECK_RUNS)]
        seconds = statistics.median(t for t, _ in runs)
        peak = max(m for _, m in runs)
        print(
            f"qsp-compile check walk-10-steps: {seconds:.2f} s wall (median of {CHECK_RUNS}, "
            f"the process with its imports), peak memory {peak:.0f} MB resident"
        )
        size, old_size = protected.stat().st_size, bare.stat().st_size
        print(
            f"artifact: {size / 1e6:.2f} MB with checksums, {old_size / 1e6:.2f} MB without "
            f"(ratio {size / old_size:.3f})"
        )
        new, old = [], []
        skip = mock.patch.object(chekhov_run.io.artifact, "verify_checksums", lambda p, f: None)
        for _ in range(LOAD_RUNS):  # interleaved, so that drift hits both alike
            new += time_load(protected, 1, load)
            with skip:
                old += time_load(bare, 1, load)
        t_new, t_old = statistics.median(new), statistics.median(old)
        print(
            f"load: {t_new * 1e3:.0f} ms with checksums (every dataset verified), "
            f"{t_old * 1e3:.0f} ms without (median of {LOAD_RUNS}; ratio {t_new / t_old:.2f})"
        )


if __name__ == "__main__":
    main()
