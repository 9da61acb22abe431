"""The ten-step walk: full compile time, sections per second and artifact size.

The plan is the generator's output for ten steps at a 10 ms control period (the same
text as ``plans/walk-10-steps.yaml`` when the defaults are used). Compile times are
medians of several runs; the artifact is written once and its size reported. The exact
method's cross sections are also timed per section, and the paper's LP slicing on the
two-step walk for the ratio (measured in the same run).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_document
from chekhov_compile.gait import GaitParameters, generate_gait
from chekhov_compile.plan import parse_plan

REPEATS = 5


def _median_compile(text: str, method: str, repeats: int) -> tuple[float, object]:
    document = parse_plan(text, "<walk>")
    times = []
    compiled = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        compiled = compile_document(document, method=method)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), compiled


def main() -> None:
    """Print the walk's compile time, section rate and artifact size."""
    rows = []
    for steps, method, repeats in ((10, "exact", REPEATS), (2, "exact", REPEATS), (2, "lp", 1)):
        text = generate_gait(GaitParameters(steps=steps), f"walk-{steps}-steps")
        seconds, compiled = _median_compile(text, method, repeats)
        sections = sum(r.tubes.n_sections for r in compiled.activities)  # type: ignore[attr-defined]
        with tempfile.TemporaryDirectory() as folder:
            t0 = time.perf_counter()
            path = write_artifact(Path(folder) / "walk.qcp.h5", compiled)  # type: ignore[arg-type]
            write_s = time.perf_counter() - t0
            size = path.stat().st_size
        rows.append((steps, method, seconds, sections, write_s, size))
    print(
        f"{'steps':>5} {'method':>6} {'compile [s]':>12} {'sections':>9} "
        f"{'sections/s':>11} {'write [s]':>10} {'artifact [MB]':>14}"
    )
    for steps, method, seconds, sections, write_s, size in rows:
        print(
            f"{steps:>5} {method:>6} {seconds:>12.3f} {sections:>9} "
            f"{sections / seconds:>11.3g} {write_s:>10.3f} {size / 1e6:>14.2f}"
        )
    exact2 = next(r for r in rows if r[0] == 2 and r[1] == "exact")
    lp2 = next(r for r in rows if r[0] == 2 and r[1] == "lp")
    print(
        f"two-step walk, LP slicing / exact compile time: {lp2[2] / exact2[2]:.1f}x "
        f"(targets: ten steps <= 2 s, artifact <= 20 MB)"
    )


if __name__ == "__main__":
    main()
