"""Controller cost per 1 kHz tick on each described robot, the home biped beside the T1.

Each robot stands from its stance keyframe under the whole-body QP
(:func:`chekhov_run.plants.biped.standing.stand`); the cost is the wall-clock time of
building and solving one QP [µs], the mean over the run, median of :data:`REPEATS` runs
taken in turns (the machine is shared and noisy). Issue 20's target on the T1: at most
150 µs on this project's 2-core machine. ``python -m benchmarks robots``.
"""

from __future__ import annotations

import statistics

from chekhov_run.plants.biped.loading import load_robot
from chekhov_run.plants.biped.standing import stand

#: Shipped descriptions measured, the home biped first (the reference).
ROBOTS = ("biped", "booster_t1")
#: Simulated standing time per run [s] (1 000 control ticks per second).
DURATION = 2.0
REPEATS = 3
TARGET = 150.0  # [µs] per tick on the T1 (issue 20)


def main() -> None:
    """Print each robot's median QP build + solve cost per tick and its ratio to the home biped."""
    robots = {name: load_robot(name) for name in ROBOTS}
    costs: dict[str, list[float]] = {name: [] for name in ROBOTS}
    for _ in range(REPEATS):  # in turns: a slow moment of the machine hits every robot
        for name, robot in robots.items():
            run = stand(robot, DURATION)
            costs[name].append(run.tick_cost * 1e6)
    home = statistics.median(costs[ROBOTS[0]])
    print(f"QP build + solve per 1 kHz tick, standing {DURATION:g} s, median of {REPEATS}:")
    for name in ROBOTS:
        cost = statistics.median(costs[name])
        mark = ""
        if name == "booster_t1":
            mark = f"  (target <= {TARGET:g} us: {'met' if cost <= TARGET else 'missed'})"
        print(f"  {name:<12} {cost:7.1f} us  x{cost / home:.2f} of the home biped{mark}")


if __name__ == "__main__":
    main()
