"""Reuse of computed cross sections: exact translation of a tube along the position axis.

For the SISO law ``y'' = kp (y_set − y) + kd (yd_set − y')`` the state ``(δ, 0)`` with the
setpoints ``(δ, 0)`` is an equilibrium, so moving the goal by ``(δ, 0)`` *and* the y_set
limits by ``δ`` moves every cross section by ``(δ, 0)``:

    Φ(d) (x0 + (δ, 0)) + γ(d) (v + kp δ) = Φ(d) x0 + γ(d) v + (δ, 0).

This is the paper's "incremental shifting of flow tubes", exact here. A walk repeats the
same step translated forward, so most of its tubes are shifts of tubes already computed.
A cached tube also serves any shorter horizon (its first K + 1 sections). The same holds
for the stepwise (viable) sections: the recursion ``S_k = Φ(Δ)⁻¹ (S_{k−1} ⊕ (−γ V))``
commutes with the translation, and the inward simplification depends on area ratios
only. Only exact sections without path constraints are reused; everything else is
computed afresh.

:class:`ChainCache` goes one level up: a whole chain whose activities' goals, setpoint
limits, start region and duration grids are another chain's moved by one ``δ`` has that
chain's tubes moved by ``δ`` (every fan-out goal is a clip of translated polygons), the
same allowed durations and the same fitted windows. The compiler then holds the tubes
once (:class:`~chekhov_compile.flowtubes.controllability.ShiftedTubes`), which is what
keeps a thousand-step walk's memory to the size of its distinct steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from chekhov_compile.flowtubes.controllability import (
    ChainActivity,
    ChainTubes,
    activity_sections_many,
)
from chekhov_compile.flowtubes.cross_sections import CrossSections

_KEY_DIGITS = 12  # [m, m/s] goals and limits equal to 1e-12 share a tube


def _system_key(act: ChainActivity, delta: float) -> tuple[object, ...]:
    """The kind, gains and setpoint limits of ``act``, its ``y_set`` limits less ``δ``."""
    assert act.y_set_limits is not None  # the callers refuse activities without them
    return (
        act.kind,
        act.kp,
        act.kd,
        round(act.y_set_limits[0] - delta, _KEY_DIGITS),
        round(act.y_set_limits[1] - delta, _KEY_DIGITS),
        act.yd_set_limits,
    )


@dataclass
class SectionCache:
    """Cross sections computed so far in one compile, keyed by shape up to translation.

    Attributes:
        computed: tubes computed afresh.
        reused: tubes served by translating (or slicing) a computed one.
    """

    computed: int = 0
    reused: int = 0
    _store: dict[tuple[object, ...], tuple[float, CrossSections]] = field(default_factory=dict)

    def sections(self, act: ChainActivity, goal: npt.ArrayLike) -> CrossSections:
        """Return ``act``'s cross sections into ``goal``, reusing a translate when one exists.

        Args:
            act: the activity (its durations must be the grid 0, Δ, …, K·Δ).
            goal: the goal polygon, convex, CCW, canonical order, shape ``(m, 2)``.

        Returns:
            The sections, as :func:`chekhov_compile.flowtubes.controllability.activity_sections`
            would compute them (up to rounding in the last digits).
        """
        return self.sections_many(act, [np.asarray(goal, dtype=np.float64)])[0]

    def sections_many(self, act: ChainActivity, goals: list[np.ndarray]) -> list[CrossSections]:
        """Return :meth:`sections` for each goal; the ones not cached are computed together."""
        out: list[CrossSections | None] = [None] * len(goals)
        missing: list[tuple[int, tuple[object, ...] | None, float]] = []
        for i, goal in enumerate(goals):
            g = np.asarray(goal, dtype=np.float64)
            key, delta = self._key(act, g)
            found = None if key is None else self._store.get(key)
            if found is not None and len(found[1]) >= len(act.durations):
                self.reused += 1
                out[i] = found[1].translated(delta - found[0], len(act.durations))
            else:
                missing.append((i, key, delta))
        if missing:
            fresh = activity_sections_many(act, [goals[i] for i, _, _ in missing])
            for (i, key, delta), sections in zip(missing, fresh, strict=True):
                self.computed += 1
                out[i] = sections
                if key is not None:
                    self._store[key] = (delta, sections)
        return [s for s in out if s is not None]

    def _key(self, act: ChainActivity, g: np.ndarray) -> tuple[tuple[object, ...] | None, float]:
        """Return the cache key of a goal (None: not reusable) and its translation."""
        has_path = act.path is not None and len(act.path.rows) > 0
        if act.method != "exact" or has_path or act.y_set_limits is None or len(g) == 0:
            return None, 0.0
        durations = np.asarray(act.durations, dtype=np.float64)
        step = float(durations[1] - durations[0]) if len(durations) > 1 else 0.0
        delta = float(g[0, 0])
        shape = np.round(g - np.array([delta, 0.0]), _KEY_DIGITS)
        key = (*_system_key(act, delta), round(step, _KEY_DIGITS), shape.tobytes())
        return key, delta


@dataclass(frozen=True, eq=False)
class ChainOutcome:
    """What one chain's tube work found, in a form that holds for any translate of it.

    Attributes:
        reference: the ``δ`` [m] of the chain it was computed for (:meth:`ChainCache.key`).
        tubes: per activity, its tubes.
        allowed: per activity, (K + 1,) the durations some controllable sequence uses.
        kept_steps: per activity, the kept window (first, last) in control steps.
        sum_steps: per activity, the bounds (steps) on its and its successor's summed
            duration, or None when every pair is controllable together.
        couplings: per activity, the positions (in the chain) of the neighbours whose
            pairs cut its window.
    """

    reference: float
    tubes: tuple[ChainTubes, ...]
    allowed: tuple[np.ndarray, ...]
    kept_steps: tuple[tuple[int, int], ...]
    sum_steps: tuple[tuple[int, int] | None, ...]
    couplings: tuple[tuple[int, ...], ...]


@dataclass
class ChainCache:
    """Chains solved so far in one compile, keyed by their numbers up to a translation.

    Attributes:
        computed: chains solved afresh.
        reused: chains served by a translate of a solved one.
    """

    computed: int = 0
    reused: int = 0
    _store: dict[tuple[object, ...], ChainOutcome] = field(default_factory=dict)

    @staticmethod
    def key(
        acts: Sequence[ChainActivity], init: np.ndarray | None
    ) -> tuple[tuple[object, ...] | None, float]:
        """Return a chain's key (None: not reusable) and its ``δ``.

        ``δ`` is the first vertex's position of the last activity's goal; every goal, the
        start region and every ``y_set`` limit enter the key relative to it, rounded to
        ``1e-12``, with the gains, ``yd_set`` limits, duration grids and admissible masks.
        """
        if not acts or any(
            a.method != "exact"
            or (a.path is not None and len(a.path.rows) > 0)
            or a.y_set_limits is None
            or len(a.goal) == 0
            for a in acts
        ):
            return None, 0.0
        delta = float(np.asarray(acts[-1].goal, dtype=np.float64)[0, 0])
        move = np.array([delta, 0.0])

        def shape(vertices: np.ndarray | None) -> bytes | None:
            if vertices is None:
                return None
            return np.round(np.asarray(vertices, dtype=np.float64) - move, _KEY_DIGITS).tobytes()

        parts: list[object] = [shape(init)]
        for a in acts:
            parts.append(
                (
                    *_system_key(a, delta),
                    a.explicit_goal,
                    a.widen,
                    a.every_landing,
                    a.control_period,
                    len(a.durations),
                    round(float(a.durations[-1]), _KEY_DIGITS),
                    np.asarray(a.admissible, dtype=bool).tobytes(),
                    shape(a.goal),
                )
            )
        return tuple(parts), delta

    def get(self, key: tuple[object, ...] | None) -> ChainOutcome | None:
        """Return the outcome stored under ``key`` (None: none, or not reusable)."""
        found = None if key is None else self._store.get(key)
        if found is not None:
            self.reused += 1
        return found

    def put(self, key: tuple[object, ...] | None, outcome: ChainOutcome) -> None:
        """Store a freshly solved chain's outcome."""
        self.computed += 1
        if key is not None:
            self._store[key] = outcome
