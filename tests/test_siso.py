"""Tests of the closed-form SISO transition against matrix exponentials and ODE integration."""

from __future__ import annotations

import ast
import inspect

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from tube_problems import SYSTEMS, expm_reference, hard_cases, systems

from chekhov_run.core import siso

SETTINGS = settings(derandomize=True, max_examples=200, deadline=None)


def van_loan(kp: float, kd: float, t: float) -> tuple[np.ndarray, np.ndarray]:
    m = np.array([[0.0, 1.0, 0.0], [-kp, -kd, 1.0], [0.0, 0.0, 0.0]])
    e = scipy.linalg.expm(m * t)
    return e[:2, :2], e[:2, 2]


def rel_err(a: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(a - ref)) / max(float(np.max(np.abs(ref))), 1e-300))


def test_transition_matches_the_50_digit_reference_to_1e12_on_hard_cases_up_to_2s() -> None:
    # The reference is the 50-digit one: scipy's expm is itself ~1e-12 off here (2.2e-12 at
    # kp = 1200, kd = 40, t = 2 s with scipy 1.17), more than we are (8.7e-14).
    cases = [c for c in hard_cases() if c[2] <= 2.0]
    kps, kds, ts = zip(*cases, strict=True)
    worst = worst_expm = 0.0
    for kp, kd, t in cases:
        phi, gamma = siso.transition(kp, kd, [t])
        phi_ref, gamma_ref = expm_reference(kp, kd, t)
        worst = max(worst, rel_err(phi[0], phi_ref), rel_err(gamma[0], gamma_ref))
        phi_expm, gamma_expm = van_loan(kp, kd, t)
        worst_expm = max(worst_expm, rel_err(phi_expm, phi_ref), rel_err(gamma_expm, gamma_ref))
    assert worst < 1e-12, worst
    # A sanity check of the reference, loose enough for any scipy release.
    assert worst_expm < 1e-9, worst_expm
    assert 0.0 in kps and 0.0 in kds and 0.0 in ts


@pytest.mark.parametrize(
    ("kp", "kd", "t"),
    [
        (25.0, 10.0, 20.0),  # exactly critical, long
        (25.0 * (1 + 1e-8), 10.0, 5.0),  # 1e-8 off critical
        (25.0 * (1 - 1e-8), 10.0, 20.0),
        (400.000004, 40.0, 20.0),  # near critical, e^{-400}
        (1e-10, -3.0, 20.0),  # kp ~ 0, unstable eigenvalue 3
        (0.0, 4.0, 20.0),  # kp = 0: first-order velocity system
        (0.0, 0.0, 20.0),  # double integrator
        (-13.0, 0.0, 5.0),  # LIPM
        (-100.0, -0.5, 20.0),  # strongly unstable
        (75.0, 10.0, 20.0),
    ],
)
def test_transition_matches_50_digit_reference_where_expm_loses_digits(
    kp: float, kd: float, t: float
) -> None:
    phi, gamma = siso.transition(kp, kd, [t])
    phi_ref, gamma_ref = expm_reference(kp, kd, t)
    assert rel_err(phi[0], phi_ref) < 1e-12
    assert rel_err(gamma[0], gamma_ref) < 1e-12


def test_transition_is_smooth_through_critical_damping() -> None:
    t = np.linspace(0.0, 3.0, 31)
    base_phi, base_gamma = siso.transition(25.0, 10.0, t)
    for eps in (1e-14, -1e-14, 1e-10, -1e-10):
        phi, gamma = siso.transition(25.0 * (1 + eps), 10.0, t)
        # d/dkp of the solution is O(t^2): a relative change eps in kp moves it ~ 25 eps t^2.
        assert np.max(np.abs(phi - base_phi)) < 1e-12 + 25 * abs(eps) * 10
        assert np.max(np.abs(gamma - base_gamma)) < 1e-12 + 25 * abs(eps) * 10


def test_transition_of_zero_duration_is_identity_and_zero_input() -> None:
    for system in SYSTEMS:
        phi, gamma = siso.transition(system.kp, system.kd, 0.0)
        assert phi.shape == (1, 2, 2) and gamma.shape == (1, 2)
        assert np.array_equal(phi[0], np.eye(2)), system.name
        assert np.array_equal(gamma[0], np.zeros(2)), system.name


def test_double_integrator_and_lipm_closed_forms() -> None:
    t = np.array([0.3, 1.7])
    phi, gamma = siso.transition(0.0, 0.0, t)
    np.testing.assert_allclose(phi[:, 0, 1], t, rtol=1e-15)
    np.testing.assert_allclose(gamma, np.stack([t * t / 2, t], 1), rtol=1e-15)
    w = np.sqrt(13.0)
    phi, gamma = siso.transition(-13.0, 0.0, t)
    np.testing.assert_allclose(phi[:, 0, 0], np.cosh(w * t), rtol=1e-15)
    np.testing.assert_allclose(phi[:, 1, 0], w * np.sinh(w * t), rtol=1e-14)
    np.testing.assert_allclose(gamma[:, 0], (np.cosh(w * t) - 1) / 13.0, rtol=1e-14)


@SETTINGS
@given(systems(), st.floats(0.0, 1.5), st.floats(0.0, 1.5))
def test_transition_obeys_the_semigroup_law(
    system: tuple[float, float], t1: float, t2: float
) -> None:
    kp, kd = system
    phi, gamma = siso.transition(kp, kd, [t1, t2, t1 + t2])
    # Phi(t1 + t2) = Phi(t2) Phi(t1); gamma(t1 + t2) = Phi(t2) gamma(t1) + gamma(t2).
    scale = 1.0 + np.max(np.abs(phi))
    np.testing.assert_allclose(phi[2], phi[1] @ phi[0], rtol=0, atol=1e-13 * scale**2)
    np.testing.assert_allclose(
        gamma[2], phi[1] @ gamma[0] + gamma[1], rtol=0, atol=1e-13 * scale**2
    )


@SETTINGS
@given(systems(), st.floats(0.0, 2.0))
def test_transition_matches_expm_on_random_systems(system: tuple[float, float], t: float) -> None:
    kp, kd = system
    phi, gamma = siso.transition(kp, kd, [t])
    phi_ref, gamma_ref = van_loan(kp, kd, t)
    if max(rel_err(phi[0], phi_ref), rel_err(gamma[0], gamma_ref)) >= 1e-12:
        # expm itself is off by ~1e-12 for e^{8} and beyond: ask the 50-digit reference.
        phi_ref, gamma_ref = expm_reference(kp, kd, t)
        assert max(rel_err(phi[0], phi_ref), rel_err(gamma[0], gamma_ref)) < 1e-13


def test_predict_matches_ode_integration() -> None:
    for system in SYSTEMS:
        x0, v = np.array([0.1, -0.3]), 0.7
        d = np.array([0.0, 0.25, 0.8])
        x = siso.predict(system.kp, system.kd, x0, v, d)
        sol = solve_ivp(
            lambda _t, s, kp=system.kp, kd=system.kd, v=v: [s[1], -kp * s[0] - kd * s[1] + v],
            (0.0, 0.8),
            x0,
            t_eval=d,
            rtol=1e-12,
            atol=1e-14,
        )
        np.testing.assert_allclose(x, sol.y.T, rtol=1e-8, atol=1e-10, err_msg=system.name)


def test_predict_broadcasts_states_and_inputs() -> None:
    x = siso.predict(4.0, 5.0, [[0.0, 0.0], [1.0, 0.0]], [1.0, 0.0], [0.5, 0.5])
    single = siso.predict(4.0, 5.0, [1.0, 0.0], 0.0, 0.5)
    assert x.shape == (2, 2) and single.shape == (1, 2)
    np.testing.assert_array_equal(x[1], single[0])


def test_input_interval_follows_the_signs_of_the_gains() -> None:
    assert siso.input_interval(25.0, 10.0, (-0.1, 0.2), (-1.0, 1.0)) == (-12.5, 15.0)
    assert siso.input_interval(-13.0, 0.0, (-0.1, 0.2), (-np.inf, np.inf)) == pytest.approx(
        (-2.6, 1.3)
    )
    assert siso.input_interval(0.0, -2.0, (-np.inf, np.inf), (0.0, 1.0)) == (-2.0, 0.0)
    assert siso.input_interval(0.0, 0.0, (0.0, 1.0), (0.0, 1.0)) == (0.0, 0.0)
    assert siso.input_interval(1.0, 0.0, (-np.inf, 0.0), (0.0, 0.0))[0] == -np.inf


def test_input_interval_rejects_reversed_limits() -> None:
    with pytest.raises(ValueError, match=r"^y_set limits must satisfy lo <= hi, got \[1.0, 0.0\]$"):
        siso.input_interval(1.0, 1.0, (1.0, 0.0), (0.0, 0.0))


def test_feasible_inputs_lands_in_the_goal() -> None:
    normals = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    offsets = np.array([0.1, 0.1, 0.05, 0.05])
    phi, gamma = siso.transition(25.0, 10.0, [0.6])
    lo, hi = siso.feasible_inputs(phi[0], gamma[0], [0.15, 0.0], normals, offsets, (-10.0, 10.0))
    assert lo <= hi
    for v in (lo, hi, 0.5 * (lo + hi)):
        x = siso.predict(25.0, 10.0, [0.15, 0.0], v, 0.6)[0]
        assert np.all(normals @ x <= offsets + 1e-12)
    # Far away: no input reaches it.
    lo, hi = siso.feasible_inputs(phi[0], gamma[0], [50.0, 0.0], normals, offsets, (-10.0, 10.0))
    assert lo > hi


def test_siso_imports_neither_the_compiler_nor_pydantic() -> None:
    tree = ast.parse(inspect.getsource(siso))
    names = {
        alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.Import)
        for alias in node.names
    }
    names |= {node.module or "" for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert not any(n.startswith(("chekhov_compile", "pydantic")) for n in names), names
