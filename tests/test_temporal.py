"""Tests of the temporal network compiler: hand-checked networks, reports, properties."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from stn_reference import (
    distance_matrix,
    edges_matrix,
    floyd_warshall_reference,
    min_plus_square,
    random_consistent_network,
    reference_dispatchable_edges,
)

from chekhov_compile.exceptions import InconsistentPlanError, NegativeCycleError
from chekhov_compile.temporal import (
    TICKS_PER_SECOND,
    TemporalConstraint,
    compile_network,
    format_ticks,
    seconds_to_ticks,
)

INF = math.inf
S = TICKS_PER_SECOND  # ticks per second, for readable expectations


def c(i: int, j: int, lo: float, hi: float, label: str) -> TemporalConstraint:
    return TemporalConstraint(from_event=i, to_event=j, lo=lo, hi=hi, label=label)


def sway_constraints() -> list[TemporalConstraint]:
    return [
        c(0, 1, 0.5, 1.2, "constraints[0] (start -> shifted)"),
        c(0, 2, 1.5, 3.0, "constraints[1] (start -> finish)"),
    ]


# --- units ---------------------------------------------------------------------------


def test_seconds_to_ticks_rounds_to_the_microsecond_and_keeps_infinities() -> None:
    assert seconds_to_ticks(1.2) == 1_200_000
    assert seconds_to_ticks(0.1 + 0.2) == 300_000
    assert seconds_to_ticks(-0.5) == -500_000
    assert seconds_to_ticks(1e-7) == 0
    assert seconds_to_ticks(INF) == INF
    assert seconds_to_ticks(-INF) == -INF
    assert isinstance(seconds_to_ticks(3.0), int)
    with pytest.raises(ValueError, match="NaN"):
        seconds_to_ticks(math.nan)


def test_format_ticks_is_exact_decimal_seconds() -> None:
    assert format_ticks(1_200_000) == "1.2"
    assert format_ticks(2_000_000) == "2"
    assert format_ticks(-200_000) == "-0.2"
    assert format_ticks(1) == "0.000001"
    assert format_ticks(0) == "0"


# --- hand-checked networks -----------------------------------------------------------


def test_sway_example_distances_windows_and_edges() -> None:
    net = compile_network(["start", "shifted", "finish"], sway_constraints())
    expected = np.array(
        [
            [0.0, 1.2, 3.0],
            [-0.5, 0.0, 2.5],
            [-1.5, -0.3, 0.0],
        ]
    )
    assert np.array_equal(net.distance_ticks, np.round(expected * S))
    assert np.allclose(net.distance_seconds, expected, rtol=0, atol=1e-12)
    assert net.window_seconds(0, 1) == (0.5, 1.2)
    assert net.window_seconds(0, 2) == (1.5, 3.0)
    assert net.window_seconds(1, 2) == pytest.approx((0.3, 2.5), abs=1e-12)
    assert net.leaders.tolist() == [0, 1, 2]
    assert net.offsets_ticks.tolist() == [0, 0, 0]
    # shifted -> finish (2.5) is upper-dominated via start, finish -> shifted (-0.3)
    # lower-dominated via start: only the start edges remain.
    assert net.dispatchable_edges == [
        (0, 1, 1_200_000),
        (0, 2, 3_000_000),
        (1, 0, -500_000),
        (2, 0, -1_500_000),
    ]
    assert net.dispatchable_edges_seconds[0] == (0, 1, 1.2)
    assert net.event_names == ("start", "shifted", "finish")
    assert set(net.timings) == {"edges", "apsp", "rigid", "filter"}


def test_sway_as_a_chain_keeps_only_the_chain() -> None:
    net = compile_network(
        ["start", "shifted", "finish"],
        [
            c(0, 1, 0.5, 1.2, "constraints[0] (start -> shifted)"),
            c(1, 2, 1.5, 3.0, "constraints[1] (shifted -> finish)"),
        ],
    )
    assert net.window_seconds(0, 2) == (2.0, 4.2)
    assert net.dispatchable_edges == [
        (0, 1, 1_200_000),
        (1, 0, -500_000),
        (1, 2, 3_000_000),
        (2, 1, -1_500_000),
    ]


def test_redundant_constraint_across_a_chain_is_dominated() -> None:
    net = compile_network(
        ["a", "b", "c"],
        [c(0, 1, 1.0, 2.0, "ab"), c(1, 2, 1.0, 2.0, "bc"), c(0, 2, 0.0, 10.0, "ac")],
    )
    assert net.window_seconds(0, 2) == (2.0, 4.0)
    assert net.dispatchable_edges == [
        (0, 1, 2 * S),
        (1, 0, -1 * S),
        (1, 2, 2 * S),
        (2, 1, -1 * S),
    ]


def test_chain_middle_edge_dominated_by_a_tighter_detour() -> None:
    # a -> b -> c -> d, where the middle edge b -> c is implied both ways by the
    # detour b -> x -> c: D[b, c] = 2 = D[b, x] + D[x, c], D[c, b] = -1 = D[c, x] + D[x, b].
    net = compile_network(
        ["a", "b", "c", "d", "x"],
        [
            c(0, 1, 1, 1.5, "ab"),
            c(1, 2, 0, 5, "bc"),
            c(2, 3, 1, 1.5, "cd"),
            c(1, 4, 0.5, 1, "bx"),
            c(4, 2, 0.5, 1, "xc"),
        ],
    )
    d = net.distance_ticks
    assert d[1, 2] == 2 * S and d[2, 1] == -1 * S
    pairs = {(i, j) for i, j, _ in net.dispatchable_edges}
    assert (1, 2) not in pairs and (2, 1) not in pairs
    assert {(1, 4), (4, 1), (4, 2), (2, 4)} <= pairs


def test_rigid_pair_is_contracted_onto_its_earliest_member() -> None:
    net = compile_network(
        ["a", "b", "c"],
        [c(2, 1, 1.0, 1.0, "cb rigid"), c(0, 2, 0.0, 2.0, "ac")],
    )
    # t_b = t_c + 1: c comes first, so c leads {b, c} and b is 1 s after it.
    assert net.leaders.tolist() == [0, 2, 2]
    assert net.offsets_ticks.tolist() == [0, 1 * S, 0]
    assert net.window_seconds(0, 1) == (1.0, 3.0)
    assert net.dispatchable_edges == [
        (0, 2, 2 * S),
        (1, 2, -1 * S),
        (2, 0, 0),
        (2, 1, 1 * S),
    ]


def test_simultaneous_rigid_members_are_led_by_the_lowest_index() -> None:
    net = compile_network(["a", "b", "c"], [c(2, 1, 0, 0, "same"), c(0, 1, 1, 2, "ab")])
    assert net.leaders.tolist() == [0, 1, 1]
    assert net.offsets_ticks.tolist() == [0, 0, 0]


def test_zero_duration_rigid_constraint_is_an_edge() -> None:
    # scipy treats explicit zeros of a sparse graph as edges: t_a == t_b must hold.
    net = compile_network(["a", "b", "c"], [c(0, 1, 0, 0, "same"), c(1, 2, 1, 2, "bc")])
    assert net.leaders.tolist() == [0, 0, 2]
    assert net.window_seconds(0, 2) == (1.0, 2.0)
    assert (0, 1, 0) in net.dispatchable_edges and (1, 0, 0) in net.dispatchable_edges


def test_parallel_constraints_are_intersected() -> None:
    net = compile_network(
        ["a", "b"],
        [c(0, 1, 0, 5, "loose"), c(0, 1, 1, 3, "tight hi"), c(1, 0, -4, -2, "tight lo")],
    )
    assert net.window_seconds(0, 1) == (2.0, 3.0)
    assert net.dispatchable_edges == [(0, 1, 3 * S), (1, 0, -2 * S)]


def test_one_sided_and_unconstrained_events_have_infinite_distances() -> None:
    net = compile_network(["a", "b", "c"], [c(0, 1, 1.0, INF, "after")])
    assert net.window_seconds(0, 1) == (1.0, INF)
    assert net.window_seconds(0, 2) == (-INF, INF)
    assert net.dispatchable_edges == [(1, 0, -1 * S)]


def test_empty_and_single_event_networks() -> None:
    empty = compile_network([], [])
    assert empty.distance_ticks.shape == (0, 0) and empty.dispatchable_edges == []
    one = compile_network(["only"], [c(0, 0, -1, 1, "self, harmless")])
    assert one.distance_ticks.tolist() == [[0.0]] and one.dispatchable_edges == []


def test_network_arrays_are_read_only() -> None:
    net = compile_network(["start", "shifted", "finish"], sway_constraints())
    with pytest.raises(ValueError):
        net.distance_ticks[0, 1] = 0.0


# --- inconsistent plans --------------------------------------------------------------


def test_inconsistent_plan_names_the_cycle() -> None:
    constraints = [
        c(0, 1, 1.2, INF, "constraints[0] (start -> shifted)"),
        c(1, 2, 2.0, INF, "constraints[1] (shifted -> finish)"),
        c(0, 2, -INF, 3.0, "constraints[2] (start -> finish)"),
    ]
    with pytest.raises(InconsistentPlanError) as info:
        compile_network(["start", "shifted", "finish"], constraints)
    assert str(info.value) == (
        "inconsistent timing: constraints[0] (start -> shifted) requires at least 1.2 s, "
        "constraints[1] (shifted -> finish) requires at least 2 s, "
        "constraints[2] (start -> finish) allows at most 3 s: together they contradict by 0.2 s"
    )
    err = info.value
    assert isinstance(err, NegativeCycleError)
    assert err.cycle == [
        (constraints[0], "lower"),
        (constraints[1], "lower"),
        (constraints[2], "upper"),
    ]
    assert err.excess_seconds == pytest.approx(0.2, abs=1e-12)
    assert err.excess_ticks == 200_000


def test_an_event_forced_before_the_start_is_inconsistent(tmp_path: Path) -> None:
    # The executive starts the plan at its first event: nothing can happen earlier (this
    # compiled, then crashed the dispatcher when it fired the start).
    from chekhov_compile.compiler import compile_file

    plan = tmp_path / "before.yaml"
    plan.write_text(
        "name: before-start\nevents: [start, a]\n"
        "constraints:\n  - {from: a, to: start, min: 0.5, max: 1.0}\n"
    )
    with pytest.raises(InconsistentPlanError) as info:
        compile_file(plan)
    assert str(info.value) == (
        "inconsistent timing: constraints[0] (a -> start) requires at least 0.5 s, "
        "the plan's start (start -> a: no event before it) requires at least 0 s: together "
        "they contradict by 0.5 s"
    )


def test_constraint_with_lo_above_hi_is_a_cycle_of_one() -> None:
    bad = c(0, 1, 2.0, 1.5, "constraints[3] (start -> finish)")
    with pytest.raises(NegativeCycleError) as info:
        compile_network(["start", "finish"], [c(0, 1, 0, 9, "fine"), bad])
    assert str(info.value) == (
        "inconsistent timing: constraints[3] (start -> finish) requires at least 2 s "
        "and allows at most 1.5 s: it contradicts itself by 0.5 s"
    )
    assert info.value.cycle == [(bad, "lower"), (bad, "upper")]


def test_self_constraint_excluding_zero_contradicts_itself() -> None:
    with pytest.raises(NegativeCycleError) as info:
        compile_network(["a"], [c(0, 0, 0.5, 1.0, "wait on itself")])
    assert str(info.value) == (
        "inconsistent timing: wait on itself requires at least 0.5 s: "
        "it contradicts itself by 0.5 s"
    )


def test_two_parallel_constraints_in_conflict_name_the_tightest_bounds() -> None:
    constraints = [
        c(0, 1, 0, 1, "c0 (a -> b)"),
        c(0, 1, 0, 7, "c1 (a -> b)"),
        c(0, 1, 2, 5, "c2 (a -> b)"),
    ]
    with pytest.raises(NegativeCycleError) as info:
        compile_network(["a", "b"], constraints)
    assert str(info.value) == (
        "inconsistent timing: c0 (a -> b) allows at most 1 s, "
        "c2 (a -> b) requires at least 2 s: together they contradict by 1 s"
    )


def _assert_is_cycle(err: NegativeCycleError) -> None:
    """The reported entries chain into a closed walk whose weight is -excess."""
    ends = []
    total: float = 0
    for con, direction in err.cycle:
        if direction == "upper":
            ends.append((con.from_event, con.to_event))
            total += seconds_to_ticks(con.hi)
        else:
            ends.append((con.to_event, con.from_event))
            total -= seconds_to_ticks(con.lo)
    # Reported in walk order against the distance-graph edges: each edge's source is
    # the destination of the next one.
    for (src, _), (_, dst_next) in zip(ends, ends[1:] + ends[:1], strict=True):
        assert src == dst_next
    assert total == -err.excess_ticks < 0


@pytest.mark.parametrize("seed", range(6))
def test_long_negative_cycle_is_found_and_chains(seed: int) -> None:
    rng = np.random.default_rng(seed)
    names, constraints, _ = random_consistent_network(rng, 60, 4.0)
    net = compile_network(names, constraints)
    d = net.distance_ticks
    finite = np.argwhere(np.isfinite(d) & (np.abs(d) > 0))
    i, j = (int(x) for x in finite[rng.integers(len(finite))])
    extra = c(i, j, d[i, j] / S + 0.3, INF, "the extra constraint")
    with pytest.raises(NegativeCycleError) as info:
        compile_network(names, [*constraints, extra])
    err = info.value
    # Any negative cycle closes through the extra constraint and some path i -> j no
    # shorter than D[i, j]: it contradicts by at most 0.3 s.
    assert 0 < err.excess_ticks <= 300_000
    assert extra in [con for con, _ in err.cycle]
    _assert_is_cycle(err)
    assert str(err).startswith("inconsistent timing: ")
    assert str(err).endswith(f": together they contradict by {format_ticks(err.excess_ticks)} s")


def test_bad_constraints_are_rejected_with_the_label() -> None:
    with pytest.raises(ValueError, match=r"^bad: event index 5 is out of range, expected 0..1$"):
        compile_network(["a", "b"], [c(0, 5, 0, 1, "bad")])
    with pytest.raises(ValueError, match="bad: bounds must be numbers"):
        compile_network(["a", "b"], [c(0, 1, math.nan, 1, "bad")])
    with pytest.raises(ValueError, match=r"bad: expected lo < \+inf and hi > -inf"):
        compile_network(["a", "b"], [c(0, 1, INF, INF, "bad")])
    with pytest.raises(ValueError, match="more than exact float64 arithmetic allows"):
        compile_network(["a", "b"], [c(0, 1, 0, 2.0**53 / S, "huge")])


# --- properties over random consistent networks --------------------------------------


def check_network(n: int, constraints: list[TemporalConstraint], hidden: np.ndarray) -> None:
    names = [f"e{i}" for i in range(n)]
    net = compile_network(names, constraints)
    d = net.distance_ticks
    # The APSP equals the Floyd-Warshall recurrence, is idempotent under min-plus
    # squaring (so it obeys the triangle inequality) and admits the hidden schedule.
    assert np.array_equal(d, floyd_warshall_reference(distance_matrix(n, constraints)))
    assert np.array_equal(min_plus_square(d), d)
    assert (d[:, None, :] <= d[:, :, None] + d[None, :, :]).all()  # D[i,k] <= D[i,j] + D[j,k]
    ticks = np.round(hidden * S)
    assert (ticks[None, :] - ticks[:, None] <= d).all()
    # Rigid components: the leader is the earliest member (lowest index among equals),
    # offsets are exact differences.
    for i in range(n):
        leader = int(net.leaders[i])
        assert d[i, leader] + d[leader, i] == 0
        assert net.offsets_ticks[i] == d[leader, i] == ticks[i] - ticks[leader]
        assert net.offsets_ticks[i] > 0 or leader <= i
    # The dispatchable graph keeps the same APSP and equals the naive triangle filter.
    edges = net.dispatchable_edges
    assert edges == sorted(edges) and len(set((i, j) for i, j, _ in edges)) == len(edges)
    assert np.array_equal(floyd_warshall_reference(edges_matrix(n, edges)), d)
    assert edges == reference_dispatchable_edges(d)


@pytest.mark.slow
@settings(derandomize=True, max_examples=400, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 40),
    edges_per_event=st.floats(0.5, 10.0),
    rigid_fraction=st.sampled_from([0.0, 0.05, 0.3]),
    grid=st.sampled_from([0.1, 1.0, 0.001]),
)
def test_random_networks_match_the_oracles(
    seed: int, n: int, edges_per_event: float, rigid_fraction: float, grid: float
) -> None:
    rng = np.random.default_rng(seed)
    _, constraints, hidden = random_consistent_network(
        rng, n, edges_per_event, grid=grid, rigid_fraction=rigid_fraction
    )
    check_network(n, constraints, hidden)


@pytest.mark.parametrize(("seed", "n"), [(0, 120), (1, 150), (2, 400)])
def test_larger_networks_match_the_oracles(seed: int, n: int) -> None:
    # n = 400 with ~6 edges per event takes the Johnson path, the smaller ones Floyd-Warshall.
    rng = np.random.default_rng(seed)
    _, constraints, hidden = random_consistent_network(rng, n)
    names = [f"e{i}" for i in range(n)]
    net = compile_network(names, constraints)
    d = net.distance_ticks
    assert np.array_equal(d, floyd_warshall_reference(distance_matrix(n, constraints)))
    assert np.array_equal(floyd_warshall_reference(edges_matrix(n, net.dispatchable_edges)), d)
    assert net.dispatchable_edges == reference_dispatchable_edges(d)


def test_compile_is_deterministic_and_independent_of_constraint_order() -> None:
    rng = np.random.default_rng(7)
    names, constraints, _ = random_consistent_network(rng, 80)
    first = compile_network(names, constraints)
    again = compile_network(names, list(reversed(constraints)))
    assert np.array_equal(first.distance_ticks, again.distance_ticks)
    assert np.array_equal(first.leaders, again.leaders)
    assert first.dispatchable_edges == again.dispatchable_edges


@pytest.mark.parametrize(
    ("rigid_fraction", "one_sided_fraction", "chain_fraction"),
    [(1.0, 0.0, 0.5), (0.0, 1.0, 0.3), (0.0, 0.0, 1.0), (0.5, 0.5, 0.9), (0.0, 0.3, 0.0)],
)
def test_extreme_network_shapes_match_the_oracles(
    rigid_fraction: float, one_sided_fraction: float, chain_fraction: float
) -> None:
    for seed in range(4):
        rng = np.random.default_rng(seed)
        _, constraints, hidden = random_consistent_network(
            rng,
            50,
            4.0,
            rigid_fraction=rigid_fraction,
            one_sided_fraction=one_sided_fraction,
            chain_fraction=chain_fraction,
        )
        check_network(50, constraints, hidden)


def test_walking_plan_shape_matches_the_oracles() -> None:
    # A sequence of steps, each [0.7, 1.0] s, with a shift inside each step, a deadline
    # on every pair of steps and one on the whole walk: deep chains of tight paths.
    names = ["start"]
    constraints = []
    for k in range(20):
        begin = len(names) - 1
        names += [f"shift{k}", f"land{k}"]
        shift, land = begin + 1, begin + 2
        constraints += [
            c(begin, shift, 0.2, 0.5, f"step{k} shift"),
            c(shift, land, 0.3, 0.6, f"step{k} swing"),
            c(begin, land, 0.7, 1.0, f"step{k} duration"),
        ]
        if k >= 1:
            constraints.append(c(begin - 2, land, 1.4, 2.0, f"steps{k - 1}-{k}"))
    constraints.append(c(0, len(names) - 1, 0.0, 18.0, "whole walk"))
    n = len(names)
    net = compile_network(names, constraints)
    d = net.distance_ticks
    assert np.array_equal(d, floyd_warshall_reference(distance_matrix(n, constraints)))
    assert np.array_equal(floyd_warshall_reference(edges_matrix(n, net.dispatchable_edges)), d)
    assert net.dispatchable_edges == reference_dispatchable_edges(d)
