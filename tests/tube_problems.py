"""Reference problems for the flow-tube numerics: hard SISO cases, systems, goals, oracles."""

from __future__ import annotations

from decimal import Decimal, getcontext
from typing import NamedTuple

import numpy as np
from hypothesis import strategies as st

from chekhov_run.core import siso


class System(NamedTuple):
    """A SISO system and the regime it exercises."""

    name: str
    kp: float  # [1/s^2]
    kd: float  # [1/s]


#: One system per damping regime (kd^2/4 - kp > 0 overdamped, < 0 underdamped).
SYSTEMS = [
    System("overdamped", 4.0, 5.0),
    System("underdamped", 25.0, 2.0),
    System("critical", 25.0, 10.0),
    System("near_critical", 25.0 * (1 + 1e-8), 10.0),
    System("lipm", -13.0, 0.0),
    System("unstable_damped", -5.0, 1.5),
    System("first_order_velocity", 0.0, 4.0),
    System("double_integrator", 0.0, 0.0),
    System("undamped", 9.0, 0.0),
    System("negative_damping", 4.0, -0.5),
]


def hard_cases() -> list[tuple[float, float, float]]:
    """Return ``(kp, kd, t)`` triples around every singular or cancelling regime."""
    cases = []
    for kd in (0.0, 1e-8, 0.3, 2.0, 10.0, 40.0, -0.5, -3.0):
        crit = kd * kd / 4
        kps = [
            0.0,
            1e-10,
            -1e-6,
            crit,
            crit * (1 + 1e-8),
            crit * (1 - 1e-8),
            crit + 1e-8,
            crit - 1e-8,
            0.5 * crit,
            3 * crit,
            1.0,
            25.0,
            -13.0,
            -100.0,
        ]
        for kp in kps:
            for t in (0.0, 1e-9, 1e-4, 0.01, 0.1, 0.5, 1.0, 2.0, 5.0, 20.0):
                cases.append((kp, kd, t))
    return cases


def expm_reference(
    kp: float, kd: float, t: float, digits: int = 50
) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(Phi, gamma)`` from Van Loan's 3x3 matrix exponential in ``digits`` decimals.

    Scaling and squaring with a Taylor series in ``Decimal``: slow, but exact to far more
    digits than a double holds, so it arbitrates where ``scipy.linalg.expm`` itself errs.
    """
    getcontext().prec = digits + 10
    m = [[0.0, 1.0, 0.0], [-kp, -kd, 1.0], [0.0, 0.0, 0.0]]
    a = [[Decimal(repr(float(x))) * Decimal(repr(float(t))) for x in row] for row in m]
    norm = max(sum(abs(x) for x in row) for row in a)
    squarings = 0
    while norm > Decimal("0.01"):
        norm /= 2
        squarings += 1
    a = [[x / (Decimal(2) ** squarings) for x in row] for row in a]
    e = [[Decimal(int(i == j)) for j in range(3)] for i in range(3)]
    term = [row[:] for row in e]
    for k in range(1, 40):
        term = [
            [sum(term[i][q] * a[q][j] for q in range(3)) / k for j in range(3)] for i in range(3)
        ]
        e = [[e[i][j] + term[i][j] for j in range(3)] for i in range(3)]
    for _ in range(squarings):
        e = [[sum(e[i][q] * e[q][j] for q in range(3)) for j in range(3)] for i in range(3)]
    out = np.array([[float(x) for x in row] for row in e])
    return out[:2, :2], out[:2, 2]


def regular_polygon(
    n: int, centre: tuple[float, float], radii: tuple[float, float], angle: float = 0.0
) -> np.ndarray:
    """Return a CCW ``n``-gon inscribed in an axis-aligned ellipse."""
    th = angle + 2 * np.pi * np.arange(n) / n
    return np.stack([centre[0] + radii[0] * np.cos(th), centre[1] + radii[1] * np.sin(th)], axis=1)


#: Goals of several shapes (a box is a polygon): [m, m/s].
GOALS = {
    "box": np.array([[-0.1, -0.05], [0.1, -0.05], [0.1, 0.05], [-0.1, 0.05]]),
    "triangle": np.array([[0.0, -0.2], [0.3, 0.1], [-0.1, 0.2]]),
    "hexagon": regular_polygon(6, (0.2, 0.0), (0.05, 0.3), 0.3),
}


def simulate_reaches(
    kp: float,
    kd: float,
    goal: np.ndarray,
    v_limits: tuple[float, float],
    x0: np.ndarray,
    d: float,
    tol: float = 1e-9,
) -> bool:
    """Return whether some ``v`` in the limits brings ``x0`` into ``goal`` after ``d`` [s].

    The oracle: the 1-D interval of admissible ``v`` (one bound per goal edge), then a
    forward prediction with the middle of that interval, checked against the goal edges
    with tolerance ``tol`` times the goal's scale.
    """
    from chekhov_compile.flowtubes import polygon

    phi, gamma = siso.transition(kp, kd, [d])
    normals, offsets = polygon.halfplanes(goal)
    scale = 1.0 + float(np.max(np.abs(goal)))
    lo, hi = siso.feasible_inputs(phi[0], gamma[0], x0, normals, offsets - tol * scale, v_limits)
    if lo > hi:
        # The exact point may sit on the boundary: accept the best v within tolerance.
        lo, hi = siso.feasible_inputs(
            phi[0], gamma[0], x0, normals, offsets + tol * scale, v_limits
        )
        if lo > hi:
            return False
    v = min(max(0.5 * (lo + hi), v_limits[0]), v_limits[1])
    x = siso.predict(kp, kd, x0, v, [d])[0]
    return bool(np.all(normals @ x - offsets <= tol * scale))


@st.composite
def systems(draw: st.DrawFn) -> tuple[float, float]:
    """Draw ``(kp, kd)`` from every regime, including exact critical damping and kp = 0."""
    regime = draw(st.sampled_from(["over", "under", "critical", "unstable", "singular", "any"]))
    kd = draw(st.floats(-1.0, 12.0))
    crit = kd * kd / 4
    if regime == "over":
        kp = draw(st.floats(0.0, 1.0)) * crit
    elif regime == "under":
        kp = crit + draw(st.floats(0.01, 60.0))
    elif regime == "critical":
        kp = crit * (1 + draw(st.sampled_from([0.0, 1e-9, -1e-9, 1e-5])))
    elif regime == "unstable":
        kp = -draw(st.floats(0.1, 20.0))
    elif regime == "singular":
        kp = 0.0
        kd = draw(st.sampled_from([0.0, kd]))
    else:
        kp = draw(st.floats(-20.0, 60.0))
    return kp, kd


@st.composite
def goals(draw: st.DrawFn) -> np.ndarray:
    """Draw a convex CCW goal polygon (3 to 8 vertices) around a random centre."""
    n = draw(st.integers(3, 8))
    cy = draw(st.floats(-0.5, 0.5))
    cyd = draw(st.floats(-0.5, 0.5))
    ry = draw(st.floats(0.02, 0.3))
    ryd = draw(st.floats(0.02, 0.5))
    angle = draw(st.floats(0.0, 6.28))
    return regular_polygon(n, (cy, cyd), (ry, ryd), angle)


@st.composite
def v_limits(draw: st.DrawFn) -> tuple[float, float]:
    """Draw an input interval ``[v_lo, v_hi]`` [m/s^2], sometimes a single point."""
    lo = draw(st.floats(-5.0, 5.0))
    width = draw(st.sampled_from([0.0, draw(st.floats(0.01, 10.0))]))
    return lo, lo + width
