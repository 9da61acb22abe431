"""Exact cross sections vs the paper's LP slicing: sections per second and area captured."""

from __future__ import annotations

import time

import numpy as np

from chekhov_compile.flowtubes import cross_sections as cs
from chekhov_compile.flowtubes import lp_slicing, polygon
from chekhov_run.core import siso

CONTROL_PERIOD = 0.01  # [s]
SLICES = (3, 8, 20)
# (name, kp [1/s^2], kd [1/s], y_set limits [m]): a PD-controlled CM and the LIPM.
SYSTEMS = [
    ("cm_pd", 25.0, 10.0, (-0.05, 0.1)),
    ("lipm", -13.0, 0.0, (-0.05, 0.1)),
    ("underdamped", 40.0, 3.0, (-0.05, 0.1)),
]
GOAL = polygon.box((0.02, 0.06), (-0.05, 0.05))  # [m, m/s]


def _median_time(fn: object, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()  # type: ignore[operator]
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _lp_polygons(slicer: lp_slicing.LpSlicer, phi: np.ndarray, gamma: np.ndarray, n: int) -> list:
    return [slicer.section(phi[k], gamma[k], n) for k in range(len(phi))]


def main() -> None:
    durations_long = np.arange(1000) * CONTROL_PERIOD  # 0 .. 9.99 s
    durations = np.arange(1, 101) * CONTROL_PERIOD  # 0.01 .. 1.0 s: one activity's tube
    print(
        f"goal box y [0.02, 0.06] m x y' [-0.05, 0.05] m/s; control period "
        f"{CONTROL_PERIOD * 1e3:g} ms; {len(durations)} sections per tube "
        f"(d = 0.01 .. 1.0 s) unless noted; medians; exact/LP = speed ratio on the same tube"
    )
    header = (
        f"{'system':<12} {'mode':<14} {'sections/s':>11} {'us/section':>11} "
        f"{'us/LP':>7} {'exact/LP':>9} {'area frac med':>14} {'area frac min':>14}"
    )
    print(header)
    print("-" * len(header))
    for name, kp, kd, y_set in SYSTEMS:
        v = siso.input_interval(kp, kd, y_set, (0.0, 0.0))

        def exact_long(kp: float = kp, kd: float = kd, v: tuple = v) -> None:
            cs.compute_cross_sections(kp, kd, GOAL, v, durations_long)

        def exact_tube(kp: float = kp, kd: float = kd, v: tuple = v) -> None:
            cs.compute_cross_sections(kp, kd, GOAL, v, durations)

        exact_long()  # warm up
        t_long = _median_time(exact_long, 25)
        t_tube = _median_time(exact_tube, 50)
        tube_rate = len(durations) / t_tube
        print(
            f"{name:<12} {'exact':<14} {tube_rate:>11.3g} {t_tube / len(durations) * 1e6:>11.2f}"
            f" {'':>7} {'':>9} {'1':>14} {'1':>14}"
        )
        print(
            f"{'':<12} {'exact (1000 d)':<14} {len(durations_long) / t_long:>11.3g} "
            f"{t_long / len(durations_long) * 1e6:>11.2f}"
        )
        exact = cs.compute_cross_sections(kp, kd, GOAL, v, durations)
        exact_areas = np.array([polygon.area(exact.polygon(k)) for k in range(len(durations))])
        phi, gamma = siso.transition(kp, kd, durations)
        for n_slices in SLICES:
            slicer = lp_slicing.LpSlicer(GOAL, v)
            polys = _lp_polygons(slicer, phi, gamma, n_slices)  # warm up
            slicer.n_solves = 0
            times = []
            for _ in range(3):
                t0 = time.perf_counter()
                polys = _lp_polygons(slicer, phi, gamma, n_slices)
                times.append(time.perf_counter() - t0)
            t_lp = float(np.median(times))
            lp_per = t_lp / (slicer.n_solves / 3) * 1e6
            lp_rate = len(durations) / t_lp
            frac = np.array([polygon.area(p) for p in polys]) / exact_areas
            print(
                f"{'':<12} {f'LP {n_slices} slices':<14} {lp_rate:>11.3g} "
                f"{t_lp / len(durations) * 1e6:>11.1f} {lp_per:>7.1f} "
                f"{tube_rate / lp_rate:>8.0f}x {np.median(frac):>14.3f} {np.min(frac):>14.3f}"
            )
