"""Biped benchmark: per-tick cost breakdown and real-time factor of the stepping scenario."""

from __future__ import annotations

import dataclasses
import os
import statistics
import tempfile
import time
from pathlib import Path

import mujoco
import qpsolvers

from chekhov_run.plants import ChannelState
from chekhov_run.plants.biped.plant import BipedConfig, BipedPlant
from chekhov_run.plants.biped.wbc import WbcConfig
from chekhov_run.testing import scenarios
from chekhov_run.testing.harness import (
    ChannelDrive,
    TrackingReport,
    measure_tracking,
    measure_zmp_limit,
)

#: Steps of the walk whose lift-offs are measured.
LIFTOFF_STEPS = 2

#: (backend, control period [s]) pairs. Issue 9's target: daqp at 1 kHz with the
#: controller costing at most 4 physics steps (ctrl/mj_step <= 4); daqp at 500 Hz is the
#: lower control rate the walks also succeed at (physics stays at 1 kHz).
RUNS = [
    ("daqp", 0.001),
    ("daqp", 0.002),
    ("quadprog", 0.001),
    ("clarabel", 0.001),
    ("daqp", 0.004),
    ("clarabel", 0.004),
]
#: Runs per configuration; the medians are printed (the machine is shared and noisy).
REPEATS = 3
#: Set (to anything) to print only the cost table: ``BENCH_BIPED_COSTS_ONLY=1 python -m
#: benchmarks biped`` skips the lift-offs, the tracking and the ZMP limits.
COSTS_ONLY = "BENCH_BIPED_COSTS_ONLY"


def bare_step_cost(n: int = 3000) -> float:
    """Cost of one ``mj_step`` of the standing biped with zero torques [s] (the floor)."""
    plant = BipedPlant()
    m, d = plant.model, plant.data
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / n


def run(solver: str, period: float) -> dict[str, float]:
    """Run the stepping scenario once; return per-tick costs [µs] and the real-time factor."""
    plant = BipedPlant(BipedConfig(control_period=period, wbc=WbcConfig(solver=solver)))
    t0 = time.perf_counter()
    result = scenarios.step(plant)
    wall = time.perf_counter() - t0
    tt = plant.times
    steps, ticks = tt.steps, max(tt.ticks, 1)
    return {
        "physics_per_step": tt.physics / steps * 1e6,
        "build_per_tick": tt.build / ticks * 1e6,
        "solve_per_tick": tt.solve / ticks * 1e6,
        "rest_per_step": tt.rest / steps * 1e6,
        "controller_per_step": (tt.build + tt.solve + tt.rest) / steps * 1e6,
        "rtf": plant.time / wall,
        "fallbacks": float(plant.fallbacks),
        "ok": float(not result.fallen and plant.support == "double"),
        "cm_error_mm": result.cm_error * 1e3,
    }


def tracking() -> list[tuple[str, TrackingReport]]:
    """Follow the SISO laws channel by channel: CM (PD and LIPM form), then the swing foot."""
    out: list[tuple[str, TrackingReport]] = []
    plant = BipedPlant()
    for rep in scenarios.sway(plant, "left", 2.0).values():
        out.append(("sway 10 cm, PD 12/7", rep))
    plant = BipedPlant()  # from standing: the ZMP the feedback asks stays in the support
    kp = plant.lipm_kp()
    target = plant.state("cm_y").y + 0.05

    def zmp_feedback(t: float, s: ChannelState) -> tuple[float, float]:
        y, yd = s.y, s.yd
        return y + (9.0 * (y - target) + 6.0 * yd) / -kp, 0.0

    lipm = measure_tracking(plant, {"cm_y": ChannelDrive(kp, 0.0, zmp_feedback)}, 1.0)
    out.append(("LIPM 5 cm, ZMP fdbk", lipm["cm_y"]))
    plant = BipedPlant()
    scenarios.sway(plant, "left", 1.5)
    plant.set_support("left")
    home = {c: plant.state(c).y for c in ("right_foot_x", "right_foot_y", "right_foot_z")}
    lift = {c: ChannelDrive(400.0, 40.0, y) for c, y in home.items()}
    lift["right_foot_z"] = ChannelDrive(400.0, 40.0, home["right_foot_z"] + 0.05)
    for rep in measure_tracking(plant, lift, 0.35).values():
        out.append(("swing: lift 5 cm", rep))
    move = dict(lift, right_foot_x=ChannelDrive(400.0, 40.0, home["right_foot_x"] + 0.2))
    for rep in measure_tracking(plant, move, 0.45).values():
        out.append(("swing: 20 cm forward", rep))
    return out


def liftoff_kicks() -> None:
    """The CM velocity error after each lift-off of the two-step walk, before and after.

    "before": the forward swing's setpoint at most the footprint (``foot_x_reach = 0``)
    and no swing ramp (``swing_ramp = 0``); "after": the defaults. Error: max
    ``|ċ − ċ_law|`` over the 50 ms after each switch to single support
    (:class:`~chekhov_run.testing.harness.LiftoffRecorder`), Z: the ZMP limit bound then.
    """
    # Imported here: only this part of the benchmark needs the compiler.
    from chekhov_compile.artifact_writer import write_artifact
    from chekhov_compile.compiler import compile_document
    from chekhov_compile.gait import GaitParameters, generate_gait
    from chekhov_compile.plan import parse_plan
    from chekhov_run import load
    from chekhov_run.dispatch.dispatcher import Dispatcher
    from chekhov_run.testing.harness import LiftoffRecorder
    from chekhov_run.wiring import biped_origin, default_config

    print(f"lift-off CM velocity error, {LIFTOFF_STEPS}-step walk [mm/s], cm_x/cm_y per lift-off:")
    with tempfile.TemporaryDirectory() as tmp:
        for label, reach, ramp in (("before", 0.0, 0.0), ("after", None, None)):
            params = GaitParameters(steps=LIFTOFF_STEPS)
            if reach is not None:
                params = dataclasses.replace(params, foot_x_reach=reach)
            text = generate_gait(params, "walk")
            compiled = compile_document(parse_plan(text))
            qcp = load(write_artifact(Path(tmp) / f"{label}.qcp.h5", compiled))
            config = BipedConfig() if ramp is None else BipedConfig(swing_ramp=ramp)
            for fire in ("greedy", "target"):
                plant = BipedPlant(config)
                recorder = LiftoffRecorder(window=0.05)
                plant.observers.append(recorder)
                dispatch = dataclasses.replace(default_config("biped"), fire=fire)
                report = Dispatcher(qcp, plant, dispatch, origin=biped_origin(plant)).run()
                kicks = " ".join(
                    f"{k.max_error['cm_x'] * 1e3:.0f}/{k.max_error['cm_y'] * 1e3:.0f}"
                    f"{' Z' if k.zmp_limited else ''}"
                    for k in recorder.kicks()
                )
                rule = "earliest" if fire == "greedy" else "target"
                abort = report.abort
                outcome = "walks" if abort is None else f"aborts at {abort.time:.2f} s"
                print(f"  {label:>6} --fire {rule:>8}: {kicks:<24} {outcome}")


def main() -> None:
    if not os.environ.get(COSTS_ONLY):
        details()
    costs()


def details() -> None:
    """The lift-off errors, the tracking of the SISO laws and the ZMP limits."""
    liftoff_kicks()
    print("tracking of the SISO laws (1 kHz, daqp):")
    print(
        f"{'scenario':>22} {'channel':>13} | {'acc RMS':>12} {'pos RMS':>9} {'pos max':>9}"
        f" {'0.1 s-ahead RMS':>15}"
    )
    for label, rep in tracking():
        print(
            f"{label:>22} {rep.channel:>13} | {rep.rms_acc_error:8.4f}m/s² "
            f"{rep.rms_pos_error * 1e3:6.3f}mm {rep.max_pos_error * 1e3:6.3f}mm"
            f" {rep.rms_horizon_error * 1e3:13.4f}mm"
        )
    print("ZMP limit in LIPM form (y_set = ZMP), offsets from the standing CM:")
    for channel in ("cm_y", "cm_x"):
        for direction in (1, -1):
            z = measure_zmp_limit(BipedPlant, channel, direction)
            print(
                f"  {channel} {'+' if direction > 0 else '-'}: free up to"
                f" {z.largest_free * 1e3:.1f} mm, binds from {z.first_bound * 1e3:.1f} mm;"
                f" measured CoP {z.cop_at_free * 1e3:.1f} mm / {z.cop_at_bound * 1e3:.1f} mm"
            )
    print()


def costs() -> None:
    """Per-tick costs of the stepping scenario per backend and rate (medians of REPEATS)."""
    available = set(qpsolvers.available_solvers)
    floor = bare_step_cost() * 1e6
    print(f"bare mj_step (zero torques): {floor:.1f} [µs]")
    print(
        f"{'backend':>9} {'rate':>7} | {'mj_step':>8} {'build':>8} {'solve':>8} {'rest':>7}"
        f" | {'ctrl/mj_step':>12} {'RTF':>5} {'fallbacks':>9} {'step ok':>7}"
    )
    for solver, period in RUNS:
        if solver not in available:
            print(f"{solver:>9} not installed (pip install 'qpsolvers[{solver}]')")
            continue
        runs = [run(solver, period) for _ in range(REPEATS)]
        r = {k: statistics.median(x[k] for x in runs) for k in runs[0]}
        r["ok"] = float(all(x["ok"] for x in runs))
        # The ratio of each run (both costs measured in the same run), then the median.
        ratio = statistics.median(x["controller_per_step"] / x["physics_per_step"] for x in runs)
        print(
            f"{solver:>9} {1.0 / period:5.0f}Hz | {r['physics_per_step']:6.1f}µs"
            f" {r['build_per_tick']:6.1f}µs {r['solve_per_tick']:6.1f}µs"
            f" {r['rest_per_step']:5.1f}µs | {ratio:12.1f} {r['rtf']:5.2f}"
            f" {int(r['fallbacks']):9d} {'yes' if r['ok'] else 'NO':>7}"
        )
    print(
        f"medians of {REPEATS} runs. mj_step: physics per 1 ms step; build/solve: per"
        " control tick; rest: per step (measurement, SISO laws, ZMP limit, events);"
        " ctrl/mj_step: controller cost per step over physics per step, in the same run;"
        " RTF: simulated seconds per wall second (whole loop)."
    )


if __name__ == "__main__":
    main()
