"""The biped's support state machine, without MuJoCo's contacts: counts of corners per step."""

from __future__ import annotations

import numpy as np
import pytest

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.base import ObservedEvent
from chekhov_run.plants.biped.footing import Footing
from chekhov_run.plants.biped.support import ZmpPolygon

STEP = 0.001  # [s] a physics step


def _footing(events: list[ObservedEvent]) -> Footing:
    return Footing(
        {"left": True, "right": True},
        debounce_steps=3,
        touchdown_corners=2,
        stance_loss_tolerance=0.005,
        events=events,
    )


def _run(f: Footing, downs: list[tuple[int, int]], t0: float = 0.0) -> list[tuple[str | None, str]]:
    return [f.observe({"left": a, "right": b}, t0 + k * STEP) for k, (a, b) in enumerate(downs)]


def test_a_swing_lands_when_enough_corners_touch_and_reports_each_change_once() -> None:
    events: list[ObservedEvent] = []
    f = _footing(events)
    f.command("left", 0.0)  # stand on the left foot: the right one swings
    assert (f.support, f.stance(), f.swing_since) == ("left", ("left",), 0.0)
    _run(f, [(4, 0)] * 5, 0.001)  # the right sole leaves the floor
    assert f.airborne["right"] and not f.contact["right"]
    f.command("double", 0.1)  # commanded, not in force before the touchdown
    assert (f.commanded, f.support) == ("double", "left")
    landed = _run(f, [(4, 1), (4, 2)], 0.2)
    assert landed == [(None, ""), ("right", "")]  # 2 corners confirm double support
    assert f.support == "double" and not f.airborne["right"]
    kinds = [(e.kind, e.time, e.subject) for e in events]
    # The lift-off is dated from its first step (debounced over 3 steps).
    assert kinds == [
        ("support", 0.0, "left"),
        ("liftoff", 0.001, "right"),
        ("support", pytest.approx(0.201), "double"),
    ]


def test_a_contact_change_shorter_than_the_debounce_is_not_one() -> None:
    events: list[ObservedEvent] = []
    f = _footing(events)
    _run(f, [(4, 0), (4, 0), (4, 4), (4, 0), (4, 0), (4, 4)])
    assert events == [] and f.contact["right"]


def test_a_stance_foot_off_the_floor_past_the_tolerance_is_a_fault() -> None:
    f = _footing([])
    out = _run(f, [(0, 4)] * 9)
    faults = [fault for _, fault in out]
    # Off since step 0 (debounced at step 2); 5 ms off at step 5: the fault from then on.
    assert faults[:5] == [""] * 5
    assert faults[5] == (
        "the left foot lost its contact at 0.000 s in double support "
        "(no sole corner on the floor for 5 ms)"
    )


def test_single_supports_switch_only_through_double_support() -> None:
    f = _footing([])
    f.command("left", 0.0)
    with pytest.raises(PlantError, match=r"^cannot switch from left support to right support"):
        f.command("right", 0.1)
    with pytest.raises(PlantError, match=r"^unknown support 'none'; available: double, left"):
        f.command("none", 0.1)  # type: ignore[arg-type]


def test_the_zmp_polygon_is_rebuilt_only_when_a_stance_corner_moved() -> None:
    corners = {"left": [0, 1, 2, 3], "right": [4, 5, 6, 7]}
    square = np.array([[0, 0], [0.2, 0], [0.2, 0.1], [0, 0.1]] * 2, dtype=float)
    sites = np.column_stack([square, np.zeros(8)])  # (8, 3)
    poly = ZmpPolygon(corners, margin_double=0.01, margin_single=0.02)
    first = poly.update(("left",), 0, sites)
    assert poly.builds == 1
    assert first.min(axis=0) == pytest.approx([0.02, 0.02])  # the single support's margin
    poly.update(("left",), 10, sites + 1e-6)  # due, but moved by 1 µm: kept
    assert poly.builds == 1
    poly.update(("left",), 20, sites + 1e-3)  # moved by 1 mm: rebuilt
    assert poly.builds == 2
    assert len(poly.lines) == 4
