"""Tests of the runtime event windows: propagation, enablement, and greedy dispatching."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from stn_reference import random_consistent_network

from chekhov_compile.temporal import TemporalConstraint, compile_network
from chekhov_run.core.schedule import EventWindows, ScheduleError

INF = math.inf
TOL = 1e-9  # [s]


def chain_sway() -> EventWindows:
    """start -> shifted in [0.5, 1.2] s, shifted -> finish in [1.5, 3.0] s, start at 0."""
    net = compile_network(
        ["start", "shifted", "finish"],
        [
            TemporalConstraint(0, 1, 0.5, 1.2, "constraints[0] (start -> shifted)"),
            TemporalConstraint(1, 2, 1.5, 3.0, "constraints[1] (shifted -> finish)"),
        ],
    )
    return EventWindows(3, net.dispatchable_edges_seconds, start_event=0)


def test_start_event_propagates_to_its_neighbours_only() -> None:
    windows = chain_sway()
    assert windows.executed_time(0) == 0.0
    assert windows.window(1) == (0.5, 1.2)
    # finish is no neighbour of start in the dispatchable graph: it waits for shifted.
    assert windows.window(2) == (-INF, INF)
    assert windows.waits_for(2) == [1]
    assert not windows.enabled(1, 0.4)
    assert windows.enabled(1, 0.5)
    assert not windows.enabled(2, 10.0)
    assert windows.deadline() == 1.2


def test_execute_narrows_the_followers_window() -> None:
    windows = chain_sway()
    windows.execute(1, 1.0)
    assert windows.window(2) == (2.5, 4.0)
    assert windows.enabled(2, 2.5) and not windows.enabled(2, 2.4)
    assert windows.enabled_events(3.0) == [2]
    assert windows.pending_events() == [2]
    windows.execute(2, 4.0)
    assert windows.pending_events() == [] and windows.deadline() == INF


def test_execute_outside_the_window_says_by_how_much() -> None:
    windows = chain_sway()
    with pytest.raises(ScheduleError) as info:
        windows.execute(1, 1.25)
    assert str(info.value) == (
        "event 1 at 1.250000 s is late by 50.000 ms: its window is [0.500000, 1.200000] s"
    )
    with pytest.raises(ScheduleError, match=r"^event 1 at 0.400000 s is early by 100.000 ms"):
        windows.execute(1, 0.4)
    assert not windows.is_executed(1)  # a refused execution changes nothing
    windows.execute(1, 1.2 + 1e-12)  # float rounding within the tolerance is accepted


def test_execute_before_a_predecessor_or_twice_is_refused() -> None:
    windows = chain_sway()
    with pytest.raises(ScheduleError) as info:
        windows.execute(2, 2.0)
    assert str(info.value) == "event 2 must follow events [1], which have not happened yet"
    with pytest.raises(ScheduleError, match=r"^event 0 already happened at 0.000000 s$"):
        windows.execute(0, 0.0)


def test_rigid_member_has_a_point_window() -> None:
    net = compile_network(
        ["a", "b", "c"],
        [TemporalConstraint(0, 1, 0.0, 2.0, "ab"), TemporalConstraint(1, 2, 0.5, 0.5, "bc")],
    )
    windows = EventWindows(3, net.dispatchable_edges_seconds, start_event=0)
    windows.execute(1, 1.5)
    assert windows.window(2) == (2.0, 2.0)


def test_bad_edges_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"edge \(0, 3, 1.0\) must join two of events 0..1"):
        EventWindows(2, [(0, 3, 1.0)])


def greedy_dispatch(
    windows: EventWindows, rng: np.random.Generator, start: float = 0.0
) -> list[float]:
    """Execute every event: at each step an enabled event at a random time in its window.

    Time never goes back, and never passes the earliest deadline of a pending event.
    Times land on the window ends a third of the time each, to test exact boundaries.
    """
    now = start
    while windows.pending_events():
        deadline = windows.deadline()
        choices = [
            i
            for i in windows.pending_events()
            if windows.enabled(i, max(now, windows.window(i)[0]))
            and windows.window(i)[0] <= deadline + TOL
        ]
        assert choices, f"dispatch stuck at {now} s: no enabled event before {deadline} s"
        i = choices[int(rng.integers(len(choices)))]
        lb, ub = windows.window(i)
        lo = max(now, lb)
        hi = min(ub, deadline, lo + 3.0)  # unbounded windows: wait up to 3 s
        assert hi >= lo - TOL
        u = rng.random()
        t = lo if u < 1 / 3 or hi <= lo else hi if u < 2 / 3 else float(rng.uniform(lo, hi))
        windows.execute(i, t)
        now = t
    return [windows.executed_time(i) or 0.0 for i in range(windows.n_events)]


def assert_schedule_meets(times: list[float], constraints: list[TemporalConstraint]) -> None:
    for con in constraints:
        gap = times[con.to_event] - times[con.from_event]
        assert con.lo - 1e-6 <= gap <= con.hi + 1e-6, (con, gap)


@settings(derandomize=True, max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 30),
    edges_per_event=st.floats(0.5, 8.0),
    rigid_fraction=st.sampled_from([0.0, 0.1, 0.4]),
    grid=st.sampled_from([0.1, 0.001]),
)
def test_greedy_dispatch_never_violates_a_constraint(
    seed: int, n: int, edges_per_event: float, rigid_fraction: float, grid: float
) -> None:
    rng = np.random.default_rng(seed)
    names, constraints, _ = random_consistent_network(
        rng, n, edges_per_event, grid=grid, rigid_fraction=rigid_fraction
    )
    net = compile_network(names, constraints)
    windows = EventWindows(n, net.dispatchable_edges_seconds)
    times = greedy_dispatch(windows, rng)
    assert_schedule_meets(times, constraints)


@pytest.mark.parametrize("seed", range(3))
def test_greedy_dispatch_of_a_larger_network_from_its_start(seed: int) -> None:
    rng = np.random.default_rng(seed)
    names, constraints, _ = random_consistent_network(rng, 300)
    # Event 0 comes first in the hidden schedule: pin every event after it.
    constraints += [TemporalConstraint(0, i, 0.0, INF, f"after start {i}") for i in range(1, 300)]
    net = compile_network(names, constraints)
    windows = EventWindows(300, net.dispatchable_edges_seconds, start_event=0)
    times = greedy_dispatch(windows, rng)
    assert_schedule_meets(times, constraints)


def test_simultaneous_rigid_member_waits_for_its_leader() -> None:
    net = compile_network(
        ["a", "b", "c"],
        [TemporalConstraint(2, 1, 0, 0, "same"), TemporalConstraint(0, 1, 1, 2, "ab")],
    )
    windows = EventWindows(3, net.dispatchable_edges_seconds, start_event=0)
    assert windows.waits_for(2) == [1] and windows.waits_for(1) == [0]
    assert not windows.enabled(2, 1.5)
    windows.execute(1, 1.5)
    assert windows.window(2) == (1.5, 1.5) and windows.enabled(2, 1.5)
