"""The ten-step walk: full compile time, sections per second and artifact size.

The plan is the generator's output for ten steps at a 10 ms control period (the same
text as ``plans/walk-10-steps.yaml``). Compile times are medians of several runs; the
artifact is written once and its size reported. The paper's LP slicing is compiled on the
sway plan for the ratio (measured in the same run), and tried on the two-step walk: its
inner approximation of the swing foot's long, thin sections misses the init region, so it
cannot show the walk controllable where the exact sections do.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_document
from chekhov_compile.exceptions import CompileError
from chekhov_compile.gait import GaitParameters, generate_gait
from chekhov_compile.plan import parse_plan

REPEATS = 5


def _median_compile(
    text: str, method: str, repeats: int, tubes: str = "stepwise"
) -> tuple[float, object]:
    document = parse_plan(text, "<walk>")
    times = []
    compiled = None
    # The paper's LP slicing approximates its constant sections only.
    tubes = "constant" if method == "lp" else tubes
    for _ in range(repeats):
        t0 = time.perf_counter()
        compiled = compile_document(document, method=method, tubes=tubes)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), compiled


def main() -> None:
    """Print the walk's compile time, section rate and artifact size."""
    rows = []
    sway = (Path(__file__).resolve().parent.parent / "plans" / "sway.yaml").read_text()
    walk = {n: generate_gait(GaitParameters(steps=n), f"walk-{n}-steps") for n in (2, 10)}
    cases = (
        ("walk-10", walk[10], "exact", REPEATS, "stepwise"),
        ("walk-10", walk[10], "exact", REPEATS, "constant"),
        ("walk-2", walk[2], "exact", REPEATS, "stepwise"),
        ("sway", sway, "exact", REPEATS, "constant"),
        ("sway", sway, "lp", 1, "constant"),
    )
    for label, text, method, repeats, tubes in cases:
        seconds, compiled = _median_compile(text, method, repeats, tubes)
        sections = sum(r.tubes.n_sections for r in compiled.activities)  # type: ignore[attr-defined]
        with tempfile.TemporaryDirectory() as folder:
            t0 = time.perf_counter()
            path = write_artifact(Path(folder) / "walk.qcp.h5", compiled)  # type: ignore[arg-type]
            write_s = time.perf_counter() - t0
            size = path.stat().st_size
        rows.append((label, f"{method}/{tubes[:5]}", seconds, sections, write_s, size))
    print(
        f"{'plan':>8} {'method/kind':>14} {'compile [s]':>12} {'sections':>9} "
        f"{'sections/s':>11} {'write [s]':>10} {'artifact [MB]':>14}"
    )
    for label, method, seconds, sections, write_s, size in rows:
        print(
            f"{label:>8} {method:>14} {seconds:>12.3f} {sections:>9} "
            f"{sections / seconds:>11.3g} {write_s:>10.3f} {size / 1e6:>14.2f}"
        )
    exact, lp = rows[3], rows[4]
    print(
        f"sway, LP slicing / exact constant sections compile time: {lp[2] / exact[2]:.1f}x "
        "(targets: ten steps <= 2 s, artifact <= 30 MB with stepwise sections)"
    )
    try:
        _median_compile(walk[2], "lp", 1)
        print("two-step walk with LP slicing: compiles")
    except CompileError as exc:
        print(f"two-step walk with LP slicing: does not compile: {exc}")


if __name__ == "__main__":
    main()
