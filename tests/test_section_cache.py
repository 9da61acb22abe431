"""Translated tubes served by the cache equal tubes computed afresh."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from chekhov_compile.flowtubes import polygon
from chekhov_compile.flowtubes.controllability import ChainActivity, activity_sections
from chekhov_compile.flowtubes.section_cache import SectionCache
from chekhov_run.core.siso import input_interval


def lipm_step(shift: float, steps: int = 80) -> tuple[ChainActivity, np.ndarray]:
    kp, kd = -13.3, 0.0
    y_set = (-0.05 + shift, 0.05 + shift)
    goal = polygon.box((0.02 + shift, 0.04 + shift), (-0.1, 0.2))
    act = ChainActivity(
        name="cm_x",
        goal=goal,
        kp=kp,
        kd=kd,
        v_limits=input_interval(kp, kd, y_set, (0.0, 0.0)),
        durations=np.arange(steps + 1) * 0.01,
        admissible=np.ones(steps + 1, dtype=bool),
        y_set_limits=y_set,
        yd_set_limits=(0.0, 0.0),
        control_period=0.01,
    )
    return act, goal


@pytest.mark.parametrize(("shift", "steps"), [(0.2, 80), (0.4, 80), (0.6, 50), (0.0, 30)])
def test_a_translated_tube_equals_the_recomputed_one(shift: float, steps: int) -> None:
    cache = SectionCache()
    first, goal = lipm_step(0.0)
    cache.sections(first, goal)
    act, moved = lipm_step(shift, steps)
    reused = cache.sections(act, moved)
    fresh = activity_sections(act, moved)
    assert cache.reused == 1 and cache.computed == 1
    np.testing.assert_array_equal(reused.offsets, fresh.offsets)
    np.testing.assert_allclose(reused.vertices, fresh.vertices, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(reused.h, fresh.h, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(reused.normals, fresh.normals, atol=1e-12)


def test_other_limits_or_a_longer_horizon_are_computed_afresh() -> None:
    cache = SectionCache()
    act, goal = lipm_step(0.0, steps=40)
    cache.sections(act, goal)
    wider = dataclasses.replace(act, y_set_limits=(-0.06, 0.05))
    cache.sections(wider, goal)
    longer, _ = lipm_step(0.0, steps=60)
    cache.sections(longer, goal)
    assert cache.computed == 3 and cache.reused == 0
