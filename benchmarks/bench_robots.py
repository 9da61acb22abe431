"""Controller cost per 1 kHz tick on each described robot, the home biped beside the T1.

Standing: each robot stands from its stance keyframe under the whole-body QP
(:func:`chekhov_run.plants.biped.standing.stand`). Walking: each walks its own ten-step
plan (:data:`WALKS`, compiled here) under the dispatcher, the nominal robot, from the
first tick to the plan's end; the single supports' QPs have fewer contact forces and
more swing rows than the standing ones. The cost is the wall-clock time of building and
solving one QP [µs], the mean over the run, median of :data:`REPEATS` runs taken in
turns (the machine is shared and noisy). Issue 20's target on the T1: at most 150 µs on
this project's 2-core machine. ``python -m benchmarks robots``.

Walking also prints the median tick of each run (median of the runs): a tick the host
preempts costs milliseconds and moves the mean, not the median, so on a loaded host the
median tick is the steadier number for comparing two versions of the controller.
"""

from __future__ import annotations

import statistics
import tempfile
from pathlib import Path

from chekhov_compile.artifact_writer import write_artifact
from chekhov_compile.compiler import compile_document
from chekhov_compile.plan import parse_plan
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.io.artifact import QualitativeControlPlan, load
from chekhov_run.plants.biped.loading import load_robot
from chekhov_run.plants.biped.plant import BipedPlant
from chekhov_run.plants.biped.standing import stand
from chekhov_run.plants.registry import build_biped
from chekhov_run.wiring import default_config

#: Shipped descriptions measured, the home biped first (the reference).
ROBOTS = ("biped", "booster_t1")
#: Simulated standing time per run [s] (1 000 control ticks per second).
DURATION = 2.0
REPEATS = 3
TARGET = 150.0  # [µs] per tick on the T1 (issue 20)
#: Each robot's own ten-step walk in ``plans/``.
WALKS = {"biped": "walk-10-steps", "booster_t1": "t1-walk-10-steps"}
PLANS = Path(__file__).resolve().parent.parent / "plans"


def _compiled(name: str, folder: Path) -> QualitativeControlPlan:
    text = (PLANS / f"{name}.yaml").read_text(encoding="utf-8")
    compiled = compile_document(parse_plan(text, f"{name}.yaml"))
    return load(write_artifact(folder / f"{name}.qcp.h5", compiled))


def walk_tick_cost(qcp: QualitativeControlPlan, robot: str) -> tuple[float, float]:
    """Walk ``qcp`` once on ``robot`` (the nominal one).

    Returns:
        QP build + solve per tick [s]: the mean over the run and the median tick.
    """
    plant, origin = build_biped(qcp, None, None, None if robot == "biped" else robot)
    ticks: list[float] = []
    last = [0.0]

    def tick_cost(p: BipedPlant) -> None:  # after each physics step: its tick's cost, if any
        spent = p.times.build + p.times.solve
        if spent != last[0]:
            ticks.append(spent - last[0])
            last[0] = spent

    plant.observers.append(tick_cost)
    report = Dispatcher(qcp, plant, default_config("biped"), origin=origin).run()
    if report.status != "succeeded":
        raise RuntimeError(f"{robot} did not walk {qcp.plan_name}: {report.status}")
    times = plant.times
    return (times.build + times.solve) / times.ticks, statistics.median(ticks)


def main() -> None:
    """Print each robot's median QP build + solve cost per tick and its ratio to the home biped."""
    robots = {name: load_robot(name) for name in ROBOTS}
    costs: dict[str, list[float]] = {name: [] for name in ROBOTS}
    for _ in range(REPEATS):  # in turns: a slow moment of the machine hits every robot
        for name, robot in robots.items():
            run = stand(robot, DURATION)
            costs[name].append(run.tick_cost * 1e6)
    _print(f"standing {DURATION:g} s", costs)
    walking: dict[str, list[float]] = {name: [] for name in ROBOTS}
    median_tick: dict[str, list[float]] = {name: [] for name in ROBOTS}
    with tempfile.TemporaryDirectory() as folder:
        plans = {name: _compiled(WALKS[name], Path(folder)) for name in ROBOTS}
        for _ in range(REPEATS):
            for name in ROBOTS:
                mean, median = walk_tick_cost(plans[name], name)
                walking[name].append(mean * 1e6)
                median_tick[name].append(median * 1e6)
    _print("walking its own ten-step plan", walking)
    _print("walking, the median tick of each run", median_tick, target=False)


def _print(what: str, costs: dict[str, list[float]], target: bool = True) -> None:
    home = statistics.median(costs[ROBOTS[0]])
    print(f"QP build + solve per 1 kHz tick, {what}, median of {REPEATS}:")
    for name in ROBOTS:
        cost = statistics.median(costs[name])
        mark = ""
        if target and name == "booster_t1":
            mark = f"  (target <= {TARGET:g} us: {'met' if cost <= TARGET else 'missed'})"
        print(f"  {name:<12} {cost:7.1f} us  x{cost / home:.2f} of the home biped{mark}")


if __name__ == "__main__":
    main()
