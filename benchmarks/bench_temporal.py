"""Temporal network compiler: compile time, peak memory, and speed-up over a naive baseline.

Random consistent networks with ~6 distance-graph edges per event (a hidden schedule on
a 0.1 s grid, bounds containing its differences, some rigid and some one-sided). The
baseline, measured in the same run, is networkx's Floyd-Warshall plus the O(n^3) triangle
filter of ``tests/stn_reference.py`` (skipped above N = 1000). The machine is shared and
noisy: times are medians.
"""

from __future__ import annotations

import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from stn_reference import naive_compile, random_consistent_network  # noqa: E402

from chekhov_compile.temporal import TemporalConstraint, compile_network  # noqa: E402
from chekhov_run.core.schedule import EventWindows  # noqa: E402

SIZES = (100, 1000, 3000)
REPEATS = {100: 15, 1000: 5, 3000: 3}
BASELINE_REPEATS = {100: 3, 1000: 1}
EDGES_PER_EVENT = 6.0


def _median_time(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _peak_bytes(fn) -> int:  # type: ignore[no-untyped-def]
    tracemalloc.start()
    tracemalloc.reset_peak()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def _dispatch_step_us(n: int, edges: list[tuple[int, int, float]], events: list[int]) -> float:
    """Median time of one ``execute`` (check and local propagation) [µs]."""
    windows = EventWindows(n, edges)
    steps = []
    now = 0.0
    for i in events:
        lb, ub = windows.window(i)
        t = max(now, lb)
        t0 = time.perf_counter()
        windows.execute(i, t)
        steps.append(time.perf_counter() - t0)
        now = t
    return statistics.median(steps) * 1e6


def _dispatch_order(n: int, constraints: list[TemporalConstraint]) -> list[int]:
    """An execution order that respects the hidden schedule: earliest lower bound first."""
    net = compile_network([f"e{i}" for i in range(n)], constraints)
    windows = EventWindows(n, net.dispatchable_edges_seconds)
    order = []
    now = 0.0
    while windows.pending_events():
        ready = [i for i in windows.pending_events() if windows.enabled(i, INF_TIME)]
        i = min(ready, key=lambda j: (max(now, windows.window(j)[0]), windows.window(j)[1]))
        now = max(now, windows.window(i)[0])
        windows.execute(i, now)
        order.append(i)
    return order


INF_TIME = float("inf")


def _measure(n: int) -> tuple:  # type: ignore[type-arg]
    rng = np.random.default_rng(n)
    names, constraints, _ = random_consistent_network(rng, n, EDGES_PER_EVENT)
    net = compile_network(names, constraints)  # warm-up, and the result we report
    stage_runs: dict[str, list[float]] = {key: [] for key in net.timings}

    def run() -> None:
        result = compile_network(names, constraints)
        for key, value in result.timings.items():
            stage_runs[key].append(value)

    ours = _median_time(run, REPEATS[n])
    stages = {key: statistics.median(values) for key, values in stage_runs.items()}
    peak = _peak_bytes(lambda: compile_network(names, constraints)) / (n * n * 8)
    edges = sum(int(np.isfinite(c.hi)) + int(np.isfinite(c.lo)) for c in constraints)
    baseline = None
    if n in BASELINE_REPEATS:
        times = []
        for _ in range(BASELINE_REPEATS[n]):
            t0 = time.perf_counter()
            naive_edges = naive_compile(n, constraints)
            times.append(time.perf_counter() - t0)
            assert naive_edges == net.dispatchable_edges, "the baseline disagrees"
        baseline = statistics.median(times)
    step = None
    if n <= 1000:
        order = _dispatch_order(n, constraints)
        step = _dispatch_step_us(n, net.dispatchable_edges_seconds, order)
    return n, edges, len(net.dispatchable_edges), ours, stages, peak, baseline, step


def main() -> None:
    print(
        f"{'N':>5} {'edges':>6} {'disp.':>6} {'compile [ms]':>13} {'apsp [ms]':>10} "
        f"{'filter [ms]':>12} {'peak [n²·8B]':>13} {'naive [ms]':>11} {'speed-up':>9} "
        f"{'execute [µs]':>13}",
        flush=True,
    )
    for size in SIZES:
        n, edges, kept, ours, stages, peak, baseline, step = _measure(size)
        naive = f"{baseline * 1e3:11.0f}" if baseline is not None else f"{'skipped':>11}"
        ratio = f"{baseline / ours:8.1f}x" if baseline is not None else f"{'-':>9}"
        step_s = f"{step:13.1f}" if step is not None else f"{'-':>13}"
        print(
            f"{n:5d} {edges:6d} {kept:6d} {ours * 1e3:13.1f} {stages['apsp'] * 1e3:10.1f} "
            f"{stages['filter'] * 1e3:12.1f} {peak:13.2f} {naive} {ratio} {step_s}",
            flush=True,
        )
    print(
        "edges: distance-graph edges; disp.: dispatchable edges; compile: median wall time "
        "of compile_network (edges, APSP, rigid components, dominance filter); peak: "
        "tracemalloc peak / one n x n float64 matrix; naive: networkx floyd_warshall_numpy "
        "+ O(n^3) triangle filter, same run; execute: median EventWindows.execute (window "
        "check + local propagation)."
    )


if __name__ == "__main__":
    main()
