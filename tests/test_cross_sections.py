"""Tests of the exact cross sections, the LP baseline, path constraints and shifting."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from tube_problems import GOALS, SYSTEMS, goals, simulate_reaches, systems, v_limits

from chekhov_compile.flowtubes import cross_sections as cs
from chekhov_compile.flowtubes import lp_slicing, polygon
from chekhov_run.core import siso

SETTINGS = settings(derandomize=True, max_examples=150, deadline=None)
DURATIONS = np.array([0.0, 0.01, 0.1, 0.35, 0.7, 1.0])  # [s]


def check_exact(
    kp: float, kd: float, goal: np.ndarray, v_lim: tuple[float, float], d: np.ndarray
) -> None:
    """Assert every property of exact sections; the oracle simulates forward."""
    sec = cs.compute_cross_sections(kp, kd, goal, v_lim, d)
    assert len(sec) == len(d) and sec.offsets[0] == 0 and sec.offsets[-1] == len(sec.vertices)
    for k, dk in enumerate(d):
        p = sec.polygon(k)
        scale = 1.0 + float(np.max(np.abs(p)))
        assert len(goal) <= len(p) <= len(goal) + 2
        assert polygon.is_convex(p), (k, p)
        np.testing.assert_array_equal(polygon.canonical_order(p), p)
        gaps = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
        assert np.min(gaps) > 1e-13 * scale  # no repeated vertex
        # Every vertex is feasible: some admissible v lands in the goal.
        for x0 in p:
            assert simulate_reaches(kp, kd, goal, v_lim, x0, dk), (k, x0)
        # 1e-6 outside the middle of every edge is infeasible.
        normals, offsets = polygon.halfplanes(p)
        mids = 0.5 * (p + np.roll(p, -1, axis=0))
        for mid, n in zip(mids, normals, strict=True):
            assert not simulate_reaches(kp, kd, goal, v_lim, mid + 1e-6 * scale * n, dk, tol=0.0)
        # H-form and V-form agree.
        assert np.all(sec.normals[k] @ p.T - sec.h[k][:, None] <= 1e-12 * scale)
        h_poly = polygon.halfplane_intersection(sec.normals[k], sec.h[k])
        assert polygon.area(h_poly) == pytest.approx(polygon.area(p), rel=1e-9)
        assert sec.contains(p.mean(axis=0))[k]


@pytest.mark.slow
@SETTINGS
@given(systems(), goals(), v_limits())
def test_exact_sections_are_convex_ccw_feasible_and_tight(
    system: tuple[float, float], goal: np.ndarray, v_lim: tuple[float, float]
) -> None:
    check_exact(system[0], system[1], goal, v_lim, DURATIONS)


@pytest.mark.parametrize("system", SYSTEMS, ids=[s.name for s in SYSTEMS])
@pytest.mark.parametrize("goal_name", sorted(GOALS))
def test_exact_sections_in_every_regime(system: object, goal_name: str) -> None:
    kp, kd = system.kp, system.kd  # type: ignore[attr-defined]
    check_exact(kp, kd, GOALS[goal_name], (-1.0, 2.0), DURATIONS)


def test_section_at_zero_duration_is_the_goal() -> None:
    g = GOALS["hexagon"]
    sec = cs.compute_cross_sections(25.0, 10.0, g, (-1.0, 1.0), [0.0])
    np.testing.assert_array_equal(sec.polygon(0), polygon.canonical_order(g))


def test_degenerate_input_interval_gives_a_mapped_translate_without_repeats() -> None:
    g = GOALS["box"]
    d = np.array([0.2, 0.5])
    sec = cs.compute_cross_sections(-13.0, 0.0, g, (0.4, 0.4), d)
    phi, gamma = siso.transition(-13.0, 0.0, d)
    for k in range(len(d)):
        expected = np.linalg.solve(phi[k], (g - gamma[k] * 0.4).T).T
        np.testing.assert_allclose(sec.polygon(k), polygon.canonical_order(expected), atol=1e-14)


def test_segment_parallel_to_a_goal_edge_merges_collinear_vertices() -> None:
    # kp = kd = 0 (no input effect beyond a double integrator with v = 0): gamma(d) = (d^2/2, d).
    # A goal with an edge along gamma(1) = (0.5, 1): the sum has |G| + 2 - 2 vertices.
    g = np.array([[0.0, 0.0], [0.5, 1.0], [0.0, 1.0], [-0.5, 0.0]])[[0, 1, 2, 3]]
    g = np.array([[-0.5, 0.0], [0.0, 0.0], [0.5, 1.0], [0.0, 1.0]])
    sec = cs.compute_cross_sections(0.0, 0.0, g, (-1.0, 1.0), [1.0])
    assert len(sec.polygon(0)) == 4
    check_exact(0.0, 0.0, g, (-1.0, 1.0), np.array([1.0]))


def test_margins_measure_the_distance_to_the_boundary() -> None:
    sec = cs.compute_cross_sections(25.0, 10.0, GOALS["box"], (-1.0, 1.0), [0.0])
    np.testing.assert_allclose(sec.margins([0.0, 0.0]), [0.05])
    np.testing.assert_allclose(sec.margins([0.2, 0.0]), [-0.1])
    np.testing.assert_array_equal(sec.contains([0.2, 0.0], tol=0.1), [True])


def test_goal_must_be_a_convex_ccw_polygon() -> None:
    with pytest.raises(
        ValueError, match=r"^the goal must be a convex polygon in counter-clockwise order$"
    ):
        cs.compute_cross_sections(1.0, 1.0, GOALS["box"][::-1], (0.0, 1.0), [1.0])
    with pytest.raises(
        ValueError, match=r"^the input interval must be finite with lo <= hi, got \(0.0, inf\)$"
    ):
        cs.compute_cross_sections(1.0, 1.0, GOALS["box"], (0.0, np.inf), [1.0])


@pytest.mark.slow
@SETTINGS
@given(systems(), goals(), v_limits(), st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)))
def test_shifting_the_goal_equals_recomputation(
    system: tuple[float, float],
    goal: np.ndarray,
    v_lim: tuple[float, float],
    delta: tuple[float, float],
) -> None:
    kp, kd = system
    sec = cs.compute_cross_sections(kp, kd, goal, v_lim, DURATIONS)
    phi, _ = siso.transition(kp, kd, DURATIONS)
    shifted = cs.shift_sections(sec, phi, delta, kd=kd)
    direct = cs.compute_cross_sections(kp, kd, goal + np.array(delta), v_lim, DURATIONS)
    scale = 1.0 + np.max(np.abs(direct.vertices))
    np.testing.assert_array_equal(shifted.offsets, direct.offsets)
    for k in range(len(DURATIONS)):
        assert_same_polygon(shifted.polygon(k), direct.polygon(k), 1e-11 * scale)
    np.testing.assert_allclose(shifted.h, direct.h, rtol=0, atol=1e-11 * scale)
    # Without kd, det Phi is computed: the error grows with the condition number of Phi.
    loose = cs.shift_sections(sec, phi, delta)
    cond = np.linalg.cond(phi)  # (n,)
    for k in range(len(DURATIONS)):
        assert_same_polygon(loose.polygon(k), direct.polygon(k), 1e-13 * cond[k] * scale)


def assert_same_polygon(a: np.ndarray, b: np.ndarray, atol: float) -> None:
    """Assert equal cyclic vertex sequences (a tie in the lowest y may rotate the start)."""
    assert a.shape == b.shape
    errors = [np.max(np.abs(np.roll(a, r, axis=0) - b)) for r in range(len(a))]
    assert min(errors) <= atol, (a, b)


@pytest.mark.parametrize("system", SYSTEMS[:6], ids=[s.name for s in SYSTEMS[:6]])
def test_lp_baseline_lies_inside_the_exact_section_and_improves_with_slices(system: object) -> None:
    kp, kd = system.kp, system.kd  # type: ignore[attr-defined]
    d = np.array([0.05, 0.4, 0.9])
    g = GOALS["hexagon"]
    exact = cs.compute_cross_sections(kp, kd, g, (-1.0, 2.0), d)
    areas = []
    for n_slices in (3, 5, 9):
        lp = lp_slicing.lp_cross_sections(kp, kd, g, (-1.0, 2.0), d, n_slices)
        for k in range(len(d)):
            p, e = lp.polygon(k), exact.polygon(k)
            assert len(p) >= 3
            assert polygon.contains(e, p, 1e-6 * (1.0 + np.max(np.abs(e)))).all()
        areas.append(
            [polygon.area(lp.polygon(k)) / polygon.area(exact.polygon(k)) for k in range(len(d))]
        )
    a = np.array(areas)
    assert np.all(a <= 1.0 + 1e-6) and np.all(np.diff(a, axis=0) >= -1e-6)
    assert np.all(a[-1] > 0.8)


def test_lp_slicer_rejects_a_single_slice() -> None:
    slicer = lp_slicing.LpSlicer(GOALS["box"], (-1.0, 1.0))
    with pytest.raises(ValueError, match=r"^n_slices must be >= 2, got 1$"):
        slicer.section(np.eye(2), np.array([0.0, 0.1]), 1)


# --- path constraints --------------------------------------------------------------------


def path_violation(
    kp: float,
    kd: float,
    goal: np.ndarray,
    boxes: np.ndarray,
    path: cs.PathConstraints,
    dt: float,
    k_last: int,
    x0: np.ndarray,
) -> float:
    """Return min over admissible u of the largest constraint violation (LP oracle)."""
    phi, gamma = siso.transition(kp, kd, dt * np.arange(k_last + 1))
    b = np.array([kp, kd])
    rows_u, rhs = [], []
    gn, gh = polygon.halfplanes(goal)
    for n, h in zip(gn, gh, strict=True):
        rows_u.append((n @ gamma[k_last]) * b)
        rhs.append(h - n @ phi[k_last] @ x0)
    for k in range(k_last + 1):
        for a, lo, hi in zip(path.rows, path.lo, path.hi, strict=True):
            cu = (a[:2] @ gamma[k]) * b + a[2:]
            cx = a[:2] @ phi[k] @ x0
            if np.isfinite(hi):
                rows_u.append(cu)
                rhs.append(hi - cx)
            if np.isfinite(lo):
                rows_u.append(-cu)
                rhs.append(cx - lo)
    a_ub = np.hstack([np.array(rows_u), -np.ones((len(rows_u), 1))])
    res = linprog(
        [0, 0, 1], A_ub=a_ub, b_ub=rhs, bounds=[tuple(boxes[0]), tuple(boxes[1]), (None, None)]
    )
    assert res.status == 0
    return float(res.x[2])


def zmp_rows(kp: float, kd: float, omega2: float, lo: float, hi: float) -> cs.PathConstraints:
    """ZMP of a PD-controlled CM: zmp = y - y''/omega^2, y'' = kp (y_set - y) + kd (yd_set - y')."""
    return cs.PathConstraints.build(
        [[1 + kp / omega2, kd / omega2, -kp / omega2, -kd / omega2]], [lo], [hi]
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    "yd_set_limits", [(0.0, 0.0), (-0.3, 0.3)], ids=["fixed_yd_set", "free_yd_set"]
)
def test_path_sections_are_exact_under_a_zmp_constraint(yd_set_limits: tuple[float, float]) -> None:
    kp, kd, dt, k_last = 20.0, 8.0, 0.05, 12
    goal = GOALS["box"] + np.array([0.05, 0.0])
    boxes = np.array([(-0.1, 0.15), yd_set_limits])
    path = zmp_rows(kp, kd, 13.0, -0.06, 0.12)
    sec = cs.path_cross_sections(kp, kd, goal, tuple(boxes[0]), tuple(boxes[1]), path, dt, k_last)
    v_lim = siso.input_interval(kp, kd, tuple(boxes[0]), tuple(boxes[1]))
    free = cs.compute_cross_sections(kp, kd, goal, v_lim, sec.durations)
    strict_somewhere = False
    for k in range(k_last + 1):
        p = sec.polygon(k)
        assert len(p) >= 3 and polygon.is_convex(p)
        scale = 1.0 + np.max(np.abs(p))
        assert polygon.contains(free.polygon(k), p, 1e-9 * scale).all()
        strict_somewhere |= polygon.area(p) < polygon.area(free.polygon(k)) * (1 - 1e-6)
        for x0 in p:
            assert path_violation(kp, kd, goal, boxes, path, dt, k, x0) <= 1e-9 * scale
        normals, _ = polygon.halfplanes(p)
        mids = 0.5 * (p + np.roll(p, -1, axis=0))
        for mid, n in zip(mids, normals, strict=True):
            assert path_violation(kp, kd, goal, boxes, path, dt, k, mid + 1e-6 * scale * n) > 0.0
    assert strict_somewhere  # the path constraint does cut the tube


def test_path_sections_without_rows_equal_the_exact_sections() -> None:
    kp, kd = -13.0, 0.0
    path = cs.PathConstraints.build(np.zeros((0, 4)), [], [])
    sec = cs.path_cross_sections(kp, kd, GOALS["triangle"], (-0.1, 0.1), (0.0, 1.0), path, 0.1, 8)
    exact = cs.compute_cross_sections(kp, kd, GOALS["triangle"], (-1.3, 1.3), sec.durations)
    np.testing.assert_array_equal(sec.offsets, exact.offsets)
    np.testing.assert_allclose(sec.vertices, exact.vertices, atol=1e-10)


def test_path_sections_are_empty_where_the_constraint_excludes_everything() -> None:
    path = cs.PathConstraints.build([[1.0, 0.0, 0.0, 0.0]], [5.0], [6.0])  # y in [5, 6] always
    sec = cs.path_cross_sections(4.0, 5.0, GOALS["box"], (-0.1, 0.1), (0.0, 0.0), path, 0.1, 3)
    assert list(sec.counts) == [0, 0, 0, 0]
    assert not sec.contains([0.0, 0.0]).any()


def test_path_constraints_reject_reversed_bounds() -> None:
    with pytest.raises(ValueError, match=r"^path constraints need lo <= hi on every row$"):
        cs.PathConstraints.build([[1.0, 0.0, 0.0, 0.0]], [1.0], [0.0])


def test_sections_from_polygons_round_trip() -> None:
    polys = [GOALS["box"], polygon.EMPTY, GOALS["hexagon"]]
    sec = cs.sections_from_polygons([0.0, 0.1, 0.2], polys)
    assert list(sec.counts) == [4, 0, 6]
    np.testing.assert_array_equal(sec.contains([0.0, 0.0]), [True, False, False])


def test_overflowing_sections_name_the_duration() -> None:
    with pytest.raises(
        ValueError,
        match=r"^cross sections overflow from d = 100 s \(e\^\(A d\) beyond floating point\); "
        r"shorten the horizon$",
    ):
        cs.compute_cross_sections(25.0, 10.0, GOALS["box"], (0.0, 1.0), [1.0, 100.0])


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.integers(min_value=0, max_value=2**31 - 1))
def test_fourier_motzkin_equals_vertex_enumeration(seed: int) -> None:
    from chekhov_compile.flowtubes import polygon
    from chekhov_compile.flowtubes.cross_sections import _eliminate_scalar, _project_polytope

    rng = np.random.default_rng(seed)
    # A random bounded polytope in (x, y', u): random rows around the origin, a box on u.
    rows = rng.normal(size=(int(rng.integers(4, 12)), 3))
    rhs = rng.uniform(0.5, 1.5, size=len(rows))
    box = np.array([[0, 0, 1.0], [0, 0, -1.0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])
    m = np.vstack([rows, box])
    f = np.concatenate([rhs, [1.0, 1.0, 3.0, 3.0, 3.0, 3.0]])
    outer = polygon.box((-3.0, 3.0), (-3.0, 3.0))
    fm = _eliminate_scalar(m, f, outer)
    qh = _project_polytope(m, f, np.ones(3), np.zeros(3))
    assert len(fm) >= 3 and len(qh) >= 3  # the origin is strictly inside
    assert polygon.area(fm) == pytest.approx(polygon.area(qh), rel=1e-9)
    assert np.all(polygon.contains(qh, fm, tol=1e-9)) and np.all(polygon.contains(fm, qh, tol=1e-9))
