"""Stepwise (viable) against constant (the paper's) sections, the same plans in the same run.

Per shipped plan and kind: the mean and smallest section area and the thinnest width over
every non-empty section of every tube (also at 0.5 s and 1 s left, where the tubes the
runs hug differ), and the largest area loss of the inward
simplification; the ten-step walk's controllable windows of one and two steps (the paper:
[0.7, 1.0] and [1.4, 2.0] s); its compile time (median of a few runs, target <= 2 s) and
artifact size (target <= 30 MB) with stepwise sections.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import CompiledPlan, compile_document
from chekhov_compile.flowtubes import polygon
from chekhov_compile.plan import load_plan

PLANS = Path(__file__).resolve().parent.parent / "plans"
NAMES = ("one-activity", "sway", "walk-2-steps", "walk-10-steps")
REPEATS = 3


AT = (0.5, 1.0)  # [s] remaining times of the thinnest widths also reported


def _shape_stats(compiled: CompiledPlan) -> tuple[float, ...]:
    """Return mean area, smallest area, thinnest width (also at ``AT``), largest area loss.

    Over every non-empty section with at least one step left (step 0 is the goal).
    """
    areas, widths, loss = [], [], 0.0
    at: dict[float, list[float]] = {t: [] for t in AT}
    for r in compiled.activities:
        for tube in r.tubes.tubes:
            loss = max(loss, tube.sections.area_loss)
            for k in range(1, len(tube.sections)):
                p = tube.sections.polygon(k)
                if len(p) >= 3:
                    areas.append(polygon.area(p))
                    widths.append(polygon.width(p))
                    for t in AT:
                        if abs(tube.sections.durations[k] - t) < 1e-9:
                            at[t].append(widths[-1])
    thin_at = [min(at[t], default=float("nan")) for t in AT]
    return (float(np.mean(areas)), float(np.min(areas)), float(np.min(widths)), *thin_at, loss)


def _window(compiled: CompiledPlan, a: str, b: str) -> tuple[float, float]:
    events = list(compiled.network.event_names)
    return compiled.network.window_seconds(events.index(a), events.index(b))


def main() -> None:
    """Print the comparison table, the walk's windows, compile time and artifact size."""
    print(
        f"{'plan':>14} {'kind':>9} {'mean area':>10} {'min area':>10} {'thinnest':>9} "
        f"{'@0.5 s':>9} {'@1 s':>9} {'area loss':>9} {'compile [s]':>11}"
    )
    compiled: dict[tuple[str, str], CompiledPlan] = {}
    seconds: dict[tuple[str, str], float] = {}
    for name in NAMES:
        document = load_plan(PLANS / f"{name}.yaml")
        for kind in ("stepwise", "constant"):
            times = []
            for _ in range(REPEATS):
                t0 = time.perf_counter()
                compiled[name, kind] = compile_document(document, tubes=kind)
                times.append(time.perf_counter() - t0)
            seconds[name, kind] = statistics.median(times)
            mean, least, thin, half, whole, loss = _shape_stats(compiled[name, kind])
            print(
                f"{name:>14} {kind:>9} {mean:>10.3g} {least:>10.3g} {thin * 1e3:>7.3g}mm "
                f"{half * 1e3:>7.3g}mm {whole * 1e3:>7.3g}mm {loss:>9.2g} "
                f"{seconds[name, kind]:>11.3f}"
            )
        s, c = (_shape_stats(compiled[name, k]) for k in ("stepwise", "constant"))
        print(
            f"{'':>14} {'ratio':>9} {s[0] / c[0]:>10.3g} {s[1] / c[1]:>10.3g} "
            f"{s[2] / c[2]:>8.3g}x {s[3] / c[3]:>8.3g}x {s[4] / c[4]:>8.3g}x"
        )
    walk = "walk-10-steps"
    for kind in ("stepwise", "constant"):
        one = _window(compiled[walk, kind], "touchdown_4", "touchdown_5")
        two = _window(compiled[walk, kind], "touchdown_4", "touchdown_6")
        print(
            f"{walk} {kind}: one step [{one[0]:g}, {one[1]:g}] s, two steps "
            f"[{two[0]:g}, {two[1]:g}] s (the paper: [0.7, 1.0] and [1.4, 2.0] s)"
        )
    with tempfile.TemporaryDirectory() as folder:
        for kind in ("stepwise", "constant"):
            path = write_artifact(Path(folder) / f"{kind}.qcp.h5", compiled[walk, kind])
            print(
                f"{walk} {kind}: compile {seconds[walk, kind]:.2f} s (target <= 2 s), "
                f"artifact {path.stat().st_size / 1e6:.1f} MB (target <= 30 MB)"
            )


if __name__ == "__main__":
    main()
