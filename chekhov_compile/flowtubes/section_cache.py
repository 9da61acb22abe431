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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from chekhov_compile.flowtubes.controllability import ChainActivity, activity_sections_many
from chekhov_compile.flowtubes.cross_sections import CrossSections

_KEY_DIGITS = 12  # [m, m/s] goals and limits equal to 1e-12 share a tube


def _translated(sections: CrossSections, n: int, delta: float) -> CrossSections:
    """Return the first ``n`` sections moved by ``(delta, 0)``."""
    end = int(sections.offsets[n])
    vertices = sections.vertices[:end].copy()
    vertices[:, 0] += delta
    normals = sections.normals[:n]
    return CrossSections(
        durations=sections.durations[:n].copy(),
        vertices=vertices,
        offsets=sections.offsets[: n + 1].copy(),
        normals=normals.copy(),
        h=sections.h[:n] + normals[..., 0] * delta,
        area_loss=sections.area_loss,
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
                out[i] = _translated(found[1], len(act.durations), delta - found[0])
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
        key = (
            act.kind,
            act.kp,
            act.kd,
            round(act.y_set_limits[0] - delta, _KEY_DIGITS),
            round(act.y_set_limits[1] - delta, _KEY_DIGITS),
            act.yd_set_limits,
            round(step, _KEY_DIGITS),
            shape.tobytes(),
        )
        return key, delta
