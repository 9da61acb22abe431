"""Dynamic controllability check: time and ratio to a naive rule closure, in the same run.

Random networks that are DC by construction (``tests/dc_reference.random_dc_network``:
a hidden schedule, 10 % of the events contingent, each with a follower that must react
to it, ~3 requirements per event, mostly between events close in time). Ours is
``chekhov_compile.dc.check_dynamic_controllability`` (Morris 2014, dispatchable variant,
pure Python, including the dispatchable output). The baseline is
``dc_reference.closure_dc``: the five reduction rules applied to the whole network with a
full Floyd-Warshall APSP (scipy, compiled) after every round, until a fixpoint; it only
decides DC and builds no dispatchable network. Both must say DC. The machine is shared and
noisy: times are medians.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from dc_reference import closure_dc, random_dc_network, to_api  # noqa: E402

from chekhov_compile.dc import check_dynamic_controllability  # noqa: E402

SIZES = (100, 1000)
REPEATS = {100: 9, 1000: 3}
BASELINE_REPEATS = {100: 9, 1000: 1}  # the 1000-event baseline is sampled once
CONTINGENT_FRACTION = 0.1


def _median_time(fn, repeats: int) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _measure(n: int) -> tuple:  # type: ignore[type-arg]
    rng = np.random.default_rng(n)
    size, requirements, links = random_dc_network(rng, n, CONTINGENT_FRACTION)
    args = to_api(size, requirements, links)
    net = check_dynamic_controllability(*args)  # warm-up, and the result we report
    ours = _median_time(lambda: check_dynamic_controllability(*args), REPEATS[n])
    verdict = []
    baseline = _median_time(
        lambda: verdict.append(closure_dc(size, requirements, links)), BASELINE_REPEATS[n]
    )
    assert all(verdict), "the baseline says the network is not DC"
    return n, len(requirements), len(links), len(net.edges), len(net.waits), ours, baseline


def main() -> None:
    print(
        f"{'N':>5} {'reqs':>5} {'links':>5} {'edges out':>9} {'waits':>6} {'ours [ms]':>10} "
        f"{'naive [ms]':>11} {'naive/ours':>11}",
        flush=True,
    )
    for size in SIZES:
        n, reqs, links, edges, waits, ours, baseline = _measure(size)
        print(
            f"{n:5d} {reqs:5d} {links:5d} {edges:9d} {waits:6d} {ours * 1e3:10.1f} "
            f"{baseline * 1e3:11.1f} {baseline / ours:10.2f}x",
            flush=True,
        )
    print(
        "reqs: requirement constraints; edges out / waits: the dispatchable network's "
        "ordinary edges and waits; ours: median of check_dynamic_controllability "
        f"({', '.join(f'{REPEATS[s]} runs at N={s}' for s in SIZES)}); naive: rule closure "
        "with a full scipy Floyd-Warshall after every round, DC verdict only "
        f"({', '.join(f'{BASELINE_REPEATS[s]} at N={s}' for s in SIZES)}; sampled once at "
        "N=1000), same run, same networks."
    )


if __name__ == "__main__":
    main()
