"""Viable (stepwise) cross sections against DESIGN.md §4b's numbers and an LP over setpoints."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from chekhov_compile.flowtubes import cross_sections as cs
from chekhov_compile.flowtubes import polygon
from chekhov_compile.flowtubes.stepwise import (
    simplify_inward,
    stepwise_batch,
    stepwise_cross_sections,
)
from chekhov_run.core.siso import input_interval, transition

# LIPM rest goal of DESIGN.md §4b: kp = -g/z, ZMP (y_set) within 5 cm.
KP, KD, DT = -13.08, 0.0, 0.01
REST = polygon.box((-0.005, 0.005), (-0.01, 0.01))
V_ZMP = input_interval(KP, KD, (-0.05, 0.05), (0.0, 0.0))


def lp_margin(
    kp: float,
    kd: float,
    goal: np.ndarray,
    boxes: np.ndarray,
    x0: np.ndarray,
    k: int,
    path: cs.PathConstraints | None = None,
) -> float:
    """Return the best margin in ``goal`` after ``k`` ticks over setpoint sequences (an LP).

    Variables: ``(y_set, yd_set)`` for each of the ``k`` ticks (and one more at the end if
    path rows must hold there) and the margin ``s``; the state is affine in them through
    the exact ``Φ(Δ)``, ``γ(Δ)``. Independent of the recursion: no polygon is formed.
    """
    phi, gamma = transition(kp, kd, np.array([DT]))
    phi, gamma = phi[0], gamma[0]
    b = np.array([kp, kd])
    n_u = k + (1 if path is not None else 0)
    nv = 2 * n_u + 1
    # x_i = c_i + m_i z (z: the setpoints, then s).
    c, m = np.asarray(x0, dtype=float), np.zeros((2, nv))
    rows, rhs = [], []

    def path_rows(i: int) -> None:
        assert path is not None
        for row, lo, hi in zip(path.rows, path.lo, path.hi, strict=True):
            coef = row[:2] @ m
            coef[2 * i : 2 * i + 2] += row[2:]
            const = row[:2] @ c
            if np.isfinite(hi):
                rows.append(coef), rhs.append(hi - const)
            if np.isfinite(lo):
                rows.append(-coef), rhs.append(const - lo)

    for i in range(k):
        if path is not None:
            path_rows(i)
        m = phi @ m
        m[:, 2 * i : 2 * i + 2] += np.outer(gamma, b)
        c = phi @ c
    if path is not None:
        path_rows(k)
    normals, offsets = polygon.halfplanes(goal)
    for n_i, h_i in zip(normals, offsets, strict=True):
        coef = n_i @ m
        coef[-1] = 1.0
        rows.append(coef), rhs.append(h_i - n_i @ c)
    cost = np.zeros(nv)
    cost[-1] = -1.0
    bounds = [tuple(boxes[j % 2]) for j in range(2 * n_u)] + [(None, 1.0)]
    res = linprog(cost, A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds, method="highs")
    if res.status == 2:  # path rows no setpoint sequence meets, whatever the margin
        return -np.inf
    assert res.status == 0, res.message
    return float(-res.fun)


def _widths(sections: cs.CrossSections, times: tuple[float, ...]) -> list[float]:
    return [polygon.width(sections.polygon(round(t / DT))) for t in times]


TIMES = (0.1, 0.3, 0.5, 1.0)


@pytest.mark.parametrize(("tol", "rel"), [(0.0, 2e-3), (1e-4, 3e-3)], ids=["exact", "default"])
def test_lipm_rest_goal_widths_match_the_independent_reference(tol: float, rel: float) -> None:
    # DESIGN.md §4b: 1.39 / 3.61 / 6.14 / 9.02 cm stepwise, 1.10 / 1.26 / 1.37 / 1.47 cm
    # constant (rounded to 0.01 cm: hence the tolerance; the simplification at 1e-4 of the
    # area per vertex loses ~0.1 % of the width at 1 s).
    steps = stepwise_cross_sections(KP, KD, REST, V_ZMP, DT, 100, tol=tol, max_vertices=10**4)
    assert _widths(steps, TIMES) == pytest.approx([0.0139, 0.0361, 0.0614, 0.0902], rel=rel)
    const = cs.compute_cross_sections(KP, KD, REST, V_ZMP, np.arange(101) * DT)
    assert _widths(const, TIMES) == pytest.approx([0.0110, 0.0126, 0.0137, 0.0147], rel=5e-3)


def test_default_simplification_keeps_few_vertices_and_little_area() -> None:
    exact = stepwise_cross_sections(KP, KD, REST, V_ZMP, DT, 150, tol=0.0, max_vertices=10**4)
    steps = stepwise_cross_sections(KP, KD, REST, V_ZMP, DT, 150)
    assert exact.counts[-1] > 200 and steps.counts.max() <= 48
    assert 0.0 < steps.area_loss < 0.01 and exact.area_loss == 0.0
    for k in range(0, 151, 10):
        inner, outer = steps.polygon(k), exact.polygon(k)
        scale = 1.0 + np.max(np.abs(outer))
        assert polygon.contains(outer, inner, 1e-12 * scale).all()  # inward only
        assert polygon.area(inner) >= 0.99 * polygon.area(outer)


def test_stepwise_sections_hold_the_constant_ones() -> None:
    steps = stepwise_cross_sections(KP, KD, REST, V_ZMP, DT, 80, tol=0.0, max_vertices=10**4)
    const = cs.compute_cross_sections(KP, KD, REST, V_ZMP, steps.durations)
    np.testing.assert_allclose(steps.polygon(0), polygon.canonical_order(REST))
    for k in range(81):
        scale = 1.0 + np.max(np.abs(steps.polygon(k)))
        assert polygon.contains(steps.polygon(k), const.polygon(k), 1e-9 * scale).all()


@pytest.mark.parametrize(
    ("kp", "kd", "goal"),
    [
        (KP, KD, REST),
        (100.0, 20.0, polygon.box((0.18, 0.22), (-0.05, 0.05))),  # a PD swing foot
        (4.0, -1.0, np.array([[0.0, -0.1], [0.1, 0.0], [0.05, 0.1], [-0.05, 0.05]])),
    ],
    ids=["lipm", "pd", "unstable_pd"],
)
def test_vertices_inside_are_reachable_by_setpoint_sequences_and_outside_not(
    kp: float, kd: float, goal: np.ndarray
) -> None:
    boxes = np.array([(-0.05, 0.25), (0.0, 0.0)])
    v = input_interval(kp, kd, tuple(boxes[0]), tuple(boxes[1]))
    steps = stepwise_cross_sections(kp, kd, goal, v, DT, 30, tol=0.0, max_vertices=10**4)
    for k in (1, 5, 17, 30):
        p = steps.polygon(k)
        centre = p.mean(axis=0)
        scale = float(np.max(np.ptp(p, axis=0)))
        for x in p[:: max(1, len(p) // 8)]:
            inward = x + 1e-6 * (centre - x)
            outward = x - 1e-4 * (centre - x)
            assert lp_margin(kp, kd, goal, boxes, inward, k) >= -1e-12 * scale
            assert lp_margin(kp, kd, goal, boxes, outward, k) < 0.0


@pytest.mark.parametrize("tol", [0.0, 1e-4], ids=["exact", "default"])
def test_a_translated_goal_translates_every_section_by_phi_inverse_delta(tol: float) -> None:
    delta = np.array([0.03, -0.02])
    kw = {"tol": tol, "max_vertices": 10**4 if tol == 0.0 else 48}
    steps = stepwise_cross_sections(KP, KD, REST, V_ZMP, DT, 60, **kw)
    moved = stepwise_cross_sections(KP, KD, REST + delta, V_ZMP, DT, 60, **kw)
    phi, _ = transition(KP, KD, steps.durations)
    shift = np.linalg.solve(phi, np.broadcast_to(delta, (len(phi), 2))[..., None])[..., 0]
    if tol == 0.0:  # the exact recursion commutes with the translation
        np.testing.assert_array_equal(moved.counts, steps.counts)
        expected = steps.vertices + np.repeat(shift, steps.counts, axis=0)
        np.testing.assert_allclose(moved.vertices, expected, rtol=0.0, atol=1e-12)
        return
    # Simplified: rounding may tip a greedy choice, so equal up to what simplification
    # removes (DESIGN.md §4b's shifting stays exact for the sets it approximates).
    for k in range(61):
        a, b = steps.polygon(k) + shift[k], moved.polygon(k)
        thin = 1e-2 * polygon.width(a)
        assert polygon.contains(a, b, thin).all() and polygon.contains(b, a, thin).all()
        assert polygon.area(b) == pytest.approx(polygon.area(a), rel=2e-3)


def test_a_batch_of_goals_gives_each_goal_its_own_sections() -> None:
    goals = [REST, REST + [0.01, 0.0], polygon.box((-0.01, 0.02), (-0.05, 0.0))]
    together = stepwise_batch(KP, KD, goals, V_ZMP, DT, 40)
    for goal, got in zip(goals, together, strict=True):
        alone = stepwise_cross_sections(KP, KD, goal, V_ZMP, DT, 40)
        np.testing.assert_array_equal(got.offsets, alone.offsets)
        np.testing.assert_allclose(got.vertices, alone.vertices, atol=1e-15)
        for k in range(41):
            assert polygon.is_convex(got.polygon(k))
            assert got.margins(got.polygon(k).mean(axis=0))[k] > 0.0


def test_inward_simplification_is_a_subset_without_collinear_vertices() -> None:
    square = np.array([[0, 0], [0.5, 0], [1, 0], [1, 1], [0.5, 1 + 1e-7], [0, 1]], dtype=float)
    out = simplify_inward(square, tol=1e-4)
    np.testing.assert_array_equal(out, [[0, 0], [1, 0], [1, 1], [0, 1]])
    circle = np.stack([np.cos(np.linspace(0, 2 * np.pi, 200, endpoint=False))] * 2, axis=1)
    circle[:, 1] = np.sin(np.linspace(0, 2 * np.pi, 200, endpoint=False))
    capped = simplify_inward(circle, tol=0.0, max_vertices=12)
    assert len(capped) == 12
    assert polygon.contains(circle, capped, 1e-12).all()


def zmp_rows(kp: float, kd: float, omega2: float, lo: float, hi: float) -> cs.PathConstraints:
    """ZMP of a PD-controlled CM: zmp = y - y''/omega^2, y'' = kp (y_set - y) + kd (yd_set - y')."""
    return cs.PathConstraints.build(
        [[1 + kp / omega2, kd / omega2, -kp / omega2, -kd / omega2]], [lo], [hi]
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "yd_set_limits", [(0.0, 0.0), (-0.3, 0.3)], ids=["fixed_yd_set", "free_yd_set"]
)
def test_path_constraints_are_eliminated_exactly_at_every_step(
    yd_set_limits: tuple[float, float],
) -> None:
    kp, kd, k_last = 20.0, 8.0, 12
    goal = polygon.box((0.0, 0.1), (-0.1, 0.1)) + np.array([0.05, 0.0])
    boxes = np.array([(-0.1, 0.15), yd_set_limits])
    path = zmp_rows(kp, kd, 13.0, -0.06, 0.12)
    v = input_interval(kp, kd, tuple(boxes[0]), tuple(boxes[1]))
    kw = {"tol": 0.0, "max_vertices": 10**4}
    got = stepwise_cross_sections(
        kp, kd, goal, v, DT, k_last, path=path, y_set_limits=tuple(boxes[0]),
        yd_set_limits=tuple(boxes[1]), **kw,
    )  # fmt: skip
    free = stepwise_cross_sections(kp, kd, goal, v, DT, k_last, **kw)
    strict = False
    for k in range(k_last + 1):
        p = got.polygon(k)
        assert len(p) >= 3 and polygon.is_convex(p)
        scale = float(np.max(np.ptp(p, axis=0)))
        assert polygon.contains(free.polygon(k), p, 1e-9 * scale).all()
        strict |= polygon.area(p) < polygon.area(free.polygon(k)) * (1 - 1e-6)
        centre = p.mean(axis=0)
        for x in p[:: max(1, len(p) // 6)]:
            inward, outward = x + 1e-6 * (centre - x), x - 1e-4 * (centre - x)
            assert lp_margin(kp, kd, goal, boxes, inward, k, path) >= -1e-10 * scale
            assert lp_margin(kp, kd, goal, boxes, outward, k, path) < 0.0
    assert strict  # the ZMP rows do cut the sections


def test_path_constraints_that_exclude_everything_leave_empty_sections() -> None:
    path = cs.PathConstraints.build([[1.0, 0.0, 0.0, 0.0]], [5.0], [6.0])
    got = stepwise_cross_sections(
        4.0, 5.0, REST, (-0.4, 0.4), DT, 3, path=path, y_set_limits=(-0.1, 0.1),
        yd_set_limits=(0.0, 0.0),
    )  # fmt: skip
    assert list(got.counts) == [0, 0, 0, 0]
    assert not got.contains([0.0, 0.0]).any()
