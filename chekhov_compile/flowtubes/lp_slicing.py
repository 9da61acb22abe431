"""The paper's LP slicing of cross sections: the baseline (``qsp-compile --method lp``).

Each section is the convex hull of LP extreme points over a few ``y0`` slices, an inner
approximation of the exact polygon of :func:`~chekhov_compile.flowtubes.cross_sections.
compute_cross_sections` (clarabel, presolve off, one solver reused per goal).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from chekhov_compile.flowtubes import polygon
from chekhov_compile.flowtubes.cross_sections import (
    CrossSections,
    _check_goal,
    _check_v,
    sections_from_polygons,
)
from chekhov_run.core.siso import transition

__all__ = ["LpSlicer", "lp_cross_sections"]


class LpSlicer:
    """The paper's inner approximation of a cross section by LP slicing (the baseline).

    Variables ``z = (y0, y0', v)``; constraints ``N_G (Phi x0 + gamma v) <= h_G``,
    ``v_lo <= v <= v_hi`` and, for a slice, ``y0 = c``. Two LPs give ``min/max y0``; at
    ``n_slices`` regular positions between them (ends included) two LPs give
    ``min/max y0'``; the polygon is the hull of those points. One clarabel solver is built
    once and only its data are updated (presolve off, structural zeros kept), so an LP costs
    a few tens of microseconds. Interior-point solutions are feasible to ~1e-8 only.

    Attributes:
        n_solves: LPs solved so far.
    """

    def __init__(self, goal: npt.ArrayLike, v_limits: tuple[float, float]) -> None:
        """Build the solver for one goal polygon and input interval.

        Args:
            goal: goal polygon ``G``, convex, CCW, shape ``(m, 2)`` [m, m/s].
            v_limits: ``(v_lo, v_hi)`` [m/s^2], finite.
        """
        # Imported here: only the baseline needs clarabel and scipy.sparse.
        import clarabel
        from scipy import sparse

        g = _check_goal(goal)
        self._gn, self._gh = polygon.halfplanes(g)  # (m, 2), (m,)
        v_lo, v_hi = _check_v(v_limits)
        m = len(g)
        self._m = m
        rows = 1 + m + 2  # slice equality, goal rows, v bounds
        dense = np.zeros((rows, 3))
        dense[0, 0] = 1.0
        dense[1 : 1 + m, :] = 1.0  # placeholder values, same sparsity as every update
        dense[1 + m, 2], dense[2 + m, 2] = 1.0, -1.0
        a = sparse.csc_matrix(np.ones((rows, 3)))  # fully dense pattern, zeros kept
        a.data[:] = dense.T.ravel()
        self._a_data = a.data.copy()
        self._b = np.zeros(rows)
        self._b[1 : 1 + m] = self._gh
        self._b[1 + m], self._b[2 + m] = v_hi, -v_lo
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False
        settings.input_sparse_dropzeros = False
        self._solver = clarabel.DefaultSolver(
            sparse.csc_matrix((3, 3)),
            np.zeros(3),
            a,
            self._b.copy(),
            [clarabel.ZeroConeT(1), clarabel.NonnegativeConeT(m + 2)],
            settings,
        )
        self._ok = {clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved}
        self.n_solves = 0

    def _solve(self, q: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        self._solver.update(q=q, b=b)
        sol = self._solver.solve()
        self.n_solves += 1
        return np.asarray(sol.x) if sol.status in self._ok else None

    def section(self, phi: npt.ArrayLike, gamma: npt.ArrayLike, n_slices: int = 8) -> np.ndarray:
        """Return the LP inner approximation of one cross section.

        Args:
            phi: ``Phi(d)``, shape ``(2, 2)``.
            gamma: ``gamma(d)``, shape ``(2,)``.
            n_slices: number of ``y0`` positions (``>= 2``, both ends included).

        Returns:
            CCW polygon, shape ``(k, 2)``; ``EMPTY`` if the LPs failed.
        """
        if n_slices < 2:
            raise ValueError(f"n_slices must be >= 2, got {n_slices}")
        f = np.asarray(phi, dtype=float).reshape(2, 2)
        gam = np.asarray(gamma, dtype=float).reshape(2)
        m = self._m
        a = self._a_data.reshape(3, -1).copy()  # (3 columns, rows) column-major data
        a[:2, 1 : 1 + m] = (self._gn @ f).T
        a[2, 1 : 1 + m] = self._gn @ gam
        b = self._b.copy()
        points: list[np.ndarray] = []
        # min/max y0: the slice row is switched off (0 = 0).
        a[0, 0] = 0.0
        self._solver.update(A=a.ravel())
        lo = self._solve(np.array([1.0, 0.0, 0.0]), b)
        hi = self._solve(np.array([-1.0, 0.0, 0.0]), b)
        if lo is None or hi is None:
            return polygon.EMPTY.copy()
        points += [lo[:2], hi[:2]]
        a[0, 0] = 1.0
        self._solver.update(A=a.ravel())
        for c in np.linspace(lo[0], hi[0], n_slices):
            b[0] = c
            for sign in (1.0, -1.0):
                x = self._solve(np.array([0.0, sign, 0.0]), b)
                if x is not None:
                    points.append(x[:2])
        return polygon.convex_hull(np.array(points))


def lp_cross_sections(
    kp: float,
    kd: float,
    goal: npt.ArrayLike,
    v_limits: tuple[float, float],
    durations: npt.ArrayLike,
    n_slices: int = 8,
) -> CrossSections:
    """Return the paper's LP inner approximations of the cross sections (baseline mode).

    Args:
        kp: position gain [1/s^2].
        kd: velocity gain [1/s].
        goal: goal polygon, convex, CCW, shape ``(m, 2)`` [m, m/s].
        v_limits: ``(v_lo, v_hi)`` [m/s^2].
        durations: remaining durations [s], shape ``(n,)``.
        n_slices: ``y0`` positions per section (ends included).

    Returns:
        The sections; each polygon lies inside the exact one (up to the LP tolerance).
    """
    d = np.atleast_1d(np.asarray(durations, dtype=float)).ravel()
    phi, gamma = transition(kp, kd, d)
    slicer = LpSlicer(goal, v_limits)
    polys = [slicer.section(phi[k], gamma[k], n_slices) for k in range(len(d))]
    return sections_from_polygons(d, polys)
