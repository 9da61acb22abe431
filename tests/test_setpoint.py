"""The setpoint QP built matrix by matrix, solved, and the aim-then-relax rule."""

from __future__ import annotations

import numpy as np
import pytest

from chekhov_run.core.geometry import halfplanes
from chekhov_run.core.setpoint import (
    SetpointChoice,
    SetpointFailure,
    aim_setpoint,
    build_setpoint_qp,
    choose_setpoint,
    solve_setpoint_qp,
)
from chekhov_run.core.siso import transition

GOAL = np.array([[0.09, -0.01], [0.11, -0.01], [0.11, 0.01], [0.09, 0.01]])  # [m], [m/s]
WIDE = np.array([[0.07, -0.05], [0.13, -0.05], [0.13, 0.05], [0.07, 0.05]])  # [m], [m/s]
KP, KD = 12.0, 7.0


def test_the_qp_predicts_with_phi_and_gamma_and_keeps_the_goal_rows() -> None:
    normals, offsets = halfplanes(GOAL)
    x0 = np.array([0.0, 0.0])
    qp = build_setpoint_qp(
        KP,
        KD,
        x0,
        1.5,
        normals,
        offsets,
        GOAL.mean(axis=0),
        (-0.2, 0.2),
        (0.0, 0.0),
        shrink=1e-3,
    )
    phi, gamma = transition(KP, KD, np.array([1.5]))
    assert qp.free == (0,)  # yd_set has equal limits: fixed
    np.testing.assert_allclose(qp.p0, phi[0] @ x0)
    np.testing.assert_allclose(qp.jacobian, np.outer(gamma[0], [KP, KD]))
    assert qp.problem is not None
    np.testing.assert_allclose(qp.problem.G, normals @ qp.jacobian[:, [0]])
    np.testing.assert_allclose(qp.problem.h, offsets - normals @ qp.p0 - 1e-3)
    assert qp.problem.lb.tolist() == [-0.2] and qp.problem.ub.tolist() == [0.2]
    np.testing.assert_allclose(qp.problem.P, qp.problem.P.T)
    assert np.all(np.linalg.eigvalsh(qp.problem.P) > 0)


def test_a_reachable_goal_gives_setpoints_whose_prediction_is_inside() -> None:
    normals, offsets = halfplanes(GOAL)
    qp = build_setpoint_qp(
        KP, KD, [0.0, 0.0], 1.5, normals, offsets, GOAL.mean(axis=0), (-0.2, 0.2), (0.0, 0.0)
    )
    choice = solve_setpoint_qp(qp)
    assert isinstance(choice, SetpointChoice)
    assert np.all(normals @ choice.predicted <= offsets + 1e-9)
    np.testing.assert_allclose(choice.predicted, qp.predict(np.array([choice.y_set, 0.0])))


def test_an_unreachable_goal_says_why() -> None:
    normals, offsets = halfplanes(GOAL)
    # Setpoints limited to ±1 cm cannot bring the CM to 0.1 m.
    qp = build_setpoint_qp(
        KP, KD, [0.0, 0.0], 1.5, normals, offsets, GOAL.mean(axis=0), (-0.01, 0.01), (0.0, 0.0)
    )
    failure = solve_setpoint_qp(qp)
    assert isinstance(failure, SetpointFailure)
    assert failure.infeasible
    assert failure.message == "the daqp solver found no setpoint keeping the prediction in the goal"


def test_fixed_setpoints_are_not_a_decision() -> None:
    normals, offsets = halfplanes(GOAL)
    qp = build_setpoint_qp(
        KP, KD, [0.1, 0.0], 2.0, normals, offsets, GOAL.mean(axis=0), (0.1, 0.1), (0.0, 0.0)
    )
    assert qp.problem is None and qp.free == ()
    choice = solve_setpoint_qp(qp)
    assert isinstance(choice, SetpointChoice)
    assert (choice.y_set, choice.yd_set) == (0.1, 0.0)


def test_aim_setpoint_aims_inside_when_it_can_and_relaxes_when_not() -> None:
    deep = aim_setpoint(KP, KD, [0.0, 0.0], 2.0, WIDE, (-0.2, 0.2), (0.0, 0.0), aim_margin=5e-3)
    assert deep is not None
    normals, offsets = halfplanes(WIDE)
    assert np.min(offsets - normals @ deep.predicted) >= 5e-3 - 1e-9
    # The 1 cm deep goal caps the aim at 5 mm: its shrunk goal is a point, out of reach,
    # so the aim is relaxed to the goal itself.
    edge = aim_setpoint(KP, KD, [0.0, 0.0], 1.5, GOAL, (-0.2, 0.2), (0.0, 0.0), aim_margin=5e-3)
    assert edge is not None
    normals, offsets = halfplanes(GOAL)
    assert np.min(offsets - normals @ edge.predicted) >= -1e-9


@pytest.mark.parametrize("remaining", [1.5, 2.0, 3.0])
def test_choose_and_aim_agree_without_an_aim(remaining: float) -> None:
    normals, offsets = halfplanes(WIDE)
    a = choose_setpoint(
        KP,
        KD,
        [0.02, 0.0],
        remaining,
        normals,
        offsets,
        WIDE.mean(axis=0),
        (-0.3, 0.3),
        (-0.1, 0.1),
    )
    b = aim_setpoint(KP, KD, [0.02, 0.0], remaining, WIDE, (-0.3, 0.3), (-0.1, 0.1), aim_margin=0)
    assert a is not None and b is not None
    np.testing.assert_allclose([a.y_set, a.yd_set], [b.y_set, b.yd_set])
