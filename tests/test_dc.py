"""Tests of dynamic controllability: the papers' examples, an exhaustive game, dispatching."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dc_reference import (
    Link,
    Requirement,
    brute_force_dc,
    closure_dc,
    game_horizon,
    random_dc_network,
    to_api,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from chekhov_compile.dc import (
    ContingentLink,
    DispatchableSTNU,
    check_dynamic_controllability,
    with_prediction,
)
from chekhov_compile.exceptions import CompileError, InconsistentPlanError, NotControllableError
from chekhov_compile.temporal import TICKS_PER_SECOND, TemporalConstraint, compile_network

INF = math.inf
S = TICKS_PER_SECOND  # ticks per second, for readable expectations


def req(i: int, j: int, lo: float, hi: float, label: str) -> TemporalConstraint:
    return TemporalConstraint(from_event=i, to_event=j, lo=lo, hi=hi, label=label)


def is_dc(n: int, requirements: list[Requirement], links: list[Link]) -> bool:
    try:
        check_dynamic_controllability(*to_api(n, requirements, links))
    except NotControllableError:
        return False
    return True


def edge(net: DispatchableSTNU, i: int, j: int) -> int | None:
    return next((w for a, b, w in net.edges if (a, b) == (i, j)), None)


# ---------------------------------------------------------------------------------------
# Published examples, with the answers the papers state


def hunsberger_triangle(lo: float, hi: float) -> tuple[list[str], list, list]:
    """Hunsberger, "Fixing the semantics for dynamic controllability..." (TIME 2009), Fig. 1.

    ``A => C in [10, 20]``, a requirement ``C - B in [lo, hi]``, and ``B`` after ``A``.
    """
    names = ["A", "C", "B"]
    constraints = [req(2, 1, lo, hi, "C - B"), req(0, 2, 0, INF, "B after A")]
    links = [ContingentLink(0, 1, 10, 20, "A => C")]
    return names, constraints, links


def test_hunsberger_2009_precede_case_tightens_b_to_5_8() -> None:
    """Fig. 1a: ``C - B in [2, 15]``: B must precede C, so ``B - A in [20 - 15, 10 - 2]``."""
    net = check_dynamic_controllability(*hunsberger_triangle(2, 15))
    assert edge(net, 0, 2) == 8 * S
    assert edge(net, 2, 0) == -5 * S
    assert net.waits == ()


def test_hunsberger_2009_unordered_case_waits_until_a_plus_13() -> None:
    """Fig. 1b: ``C - B in [-4, 7]``: B waits until ``A + 13`` unless C has happened."""
    net = check_dynamic_controllability(*hunsberger_triangle(-4, 7))
    assert [(w.waiter, w.activation, w.contingent, w.delay_ticks) for w in net.waits] == [
        (2, 0, 1, 13 * S)
    ]
    assert "B waits until A + 13 s unless C has happened" in net.describe()


def test_describe_says_the_network_in_words() -> None:
    net = check_dynamic_controllability(*hunsberger_triangle(-4, 7))
    assert net.describe() == (
        "dynamically controllable: 3 events (1 contingent), 1 contingent links, 3 edges, "
        "1 waits\n"
        "  contingent: C happens 10 to 20 s after A (A => C)\n"
        "  wait: B waits until A + 13 s unless C has happened\n"
        "  edge: t(B) - t(C) <= 4 s\n"
        "  edge: t(A) - t(B) <= 0 s\n"
        "  edge: t(C) - t(B) <= 7 s"
    )
    assert net.describe(max_edges=1).endswith("  ... and 2 more edges")


def test_precede_case_without_room_names_the_cycle() -> None:
    """Fig. 1a with ``C - B in [2, 9]``: B would need ``B - A in [11, 8]``, short by 3 s."""
    with pytest.raises(NotControllableError) as info:
        check_dynamic_controllability(*hunsberger_triangle(2, 9))
    assert str(info.value) == (
        "not dynamically controllable: C - B requires at least 2 s, C - B allows at most 9 s, "
        "A => C (contingent) may take as long as 20 s, A => C (contingent) may take as "
        "little as 10 s: whatever the executive does, the world can pick durations within "
        "the contingent links that break them by 3 s"
    )
    assert [(item.label, side) for item, side in info.value.cycle] == [
        ("C - B", "lower"),
        ("C - B", "upper"),
        ("A => C", "upper"),
        ("A => C", "lower"),
    ]
    assert info.value.excess_ticks == 3 * S
    assert info.value.excess_seconds == 3.0
    assert isinstance(info.value, CompileError)


def test_hunsberger_2009_counter_example_is_not_dc() -> None:
    """Fig. 2: ``Z => C0 in [2, 3]``, ``Z => C in [10, 20]``, ``C - B in [10, 15]``, B after Z.

    No safe time for B exists (the flaw in the original MMV definition accepted it).
    """
    names = ["Z", "C0", "C", "B"]
    constraints = [req(3, 2, 10, 15, "C - B"), req(0, 3, 0, INF, "B after Z")]
    links = [ContingentLink(0, 1, 2, 3, "Z => C0"), ContingentLink(0, 2, 10, 20, "Z => C")]
    with pytest.raises(NotControllableError) as info:
        check_dynamic_controllability(names, constraints, links)
    assert info.value.excess_ticks == 5 * S


def mmv_2001_fig_2(with_ae: bool) -> tuple[int, list[Requirement], list[Link]]:
    """Morris, Muscettola & Vidal, "Dynamic control of plans with temporal uncertainty"
    (IJCAI 2001), Fig. 2: ``A => C``, ``D => B``, ``E => F`` in ``[2, 4]``; ``D - A`` and
    ``E - D`` in ``[0, 1]``; ``C - B`` and ``B - F`` in ``[-3, 1]``; optionally ``E - A`` in
    ``[0, 1]``. Events 0..5 are A, C, D, B, E, F.
    """
    a, c, d, b, e, f = range(6)
    links: list[Link] = [(a, c, 2, 4), (d, b, 2, 4), (e, f, 2, 4)]
    requirements: list[Requirement] = [(a, d, 0, 1), (d, e, 0, 1), (b, c, -3, 1), (f, b, -3, 1)]
    if with_ae:
        requirements.append((a, e, 0, 1))
    return 6, requirements, links


def test_mmv_2001_fig_2_is_not_dc_with_e_a_and_dc_without() -> None:
    """The paper: a strategy needs ``D - A = 1`` and ``E - D = 1``, which breaks ``E - A <= 1``."""
    assert not is_dc(*mmv_2001_fig_2(True))
    assert is_dc(*mmv_2001_fig_2(False))
    assert not closure_dc(*mmv_2001_fig_2(True))
    assert closure_dc(*mmv_2001_fig_2(False))


def test_morris_2014_example_cycle_is_not_dc_and_is_reported_whole() -> None:
    """Morris, "Dynamic controllability and dispatchability relationships" (CPAIOR 2014), §4:
    the cycle ``E -4-> B -B:-3-> A -b:1-> B -1-> D -D:-4-> C -d:1-> D -3-> B -B:-3-> A
    -b:1-> B -(-2)-> E`` of weight -1, with lower bounds 1 instead of the normal form's 0.
    Events 0..4 are A, B, C, D, E.
    """
    names = ["A", "B", "C", "D", "E"]
    links = [ContingentLink(0, 1, 1, 3, "A => B"), ContingentLink(2, 3, 1, 4, "C => D")]
    constraints = [req(4, 1, 2, 4, "B - E"), req(1, 3, -3, 1, "D - B")]
    with pytest.raises(NotControllableError) as info:
        check_dynamic_controllability(names, constraints, links)
    assert [(item.label, side) for item, side in info.value.cycle] == [
        ("B - E", "lower"),
        ("B - E", "upper"),
        ("A => B", "upper"),
        ("A => B", "lower"),
        ("D - B", "upper"),
        ("C => D", "upper"),
        ("C => D", "lower"),
        ("D - B", "lower"),
        ("A => B", "upper"),
        ("A => B", "lower"),
    ]
    assert info.value.excess_ticks == 1 * S


def dmp_travel(bus: bool) -> tuple[list[str], list[TemporalConstraint]]:
    """Dechter, Meiri & Pearl, "Temporal constraint networks" (AIJ 1991), Example 1.1: John
    leaves home (x1) 10-20 min after 7:00 (x0) and drives 30-40 min to work (x2); Fred
    leaves (x3) and drives 40-50 min (x4), arriving 10-20 min before John... x2 - x3 in
    [10, 20], x4 - x0 in [60, 70]. With John by bus (x2 - x1 >= 60) it is inconsistent.
    """
    names = ["x0", "x1", "x2", "x3", "x4"]
    constraints = [
        req(0, 1, 10, 20, "John leaves"),
        req(1, 2, 60, INF, "John's bus") if bus else req(1, 2, 30, 40, "John's car"),
        req(3, 2, 10, 20, "Fred leaves before John arrives"),
        req(3, 4, 40, 50, "Fred's carpool"),
        req(0, 4, 60, 70, "Fred arrives"),
    ]
    return names, constraints


def test_dmp_1991_travel_example_without_contingent_links() -> None:
    names, constraints = dmp_travel(bus=False)
    net = check_dynamic_controllability(names, constraints, [])
    assert net.waits == ()
    with pytest.raises(NotControllableError, match="no contingent link is involved"):
        check_dynamic_controllability(*dmp_travel(bus=True), [])


def test_same_instant_reaction_is_allowed() -> None:
    """``X = C`` exactly: DC under Morris's (2006) semantics, where X may react at ``t_C``."""
    assert is_dc(3, [(1, 2, 0, 0)], [(0, 1, 1, 10)])
    assert brute_force_dc(3, [(1, 2, 0, 0)], [(0, 1, 1, 10)])


# ---------------------------------------------------------------------------------------
# Input checks


@pytest.mark.parametrize(
    ("links", "message"),
    [
        ([ContingentLink(0, 5, 1, 2, "L")], "L: event index 5 is out of range, expected 0..2"),
        ([ContingentLink(0, 0, 1, 2, "L")], "L: a contingent link needs two different events"),
        (
            [ContingentLink(0, 1, 1, INF, "L")],
            "L: a contingent link needs finite bounds, got [1, inf]",
        ),
        (
            [ContingentLink(0, 1, 2, 2, "L")],
            "L: a contingent link needs 0 <= min < max (in 1000000 ticks/s), got [2, 2] s",
        ),
        (
            [ContingentLink(0, 1, -1, 2, "L")],
            "L: a contingent link needs 0 <= min < max (in 1000000 ticks/s), got [-1, 2] s",
        ),
        (
            [ContingentLink(0, 2, 1, 2, "L"), ContingentLink(1, 2, 1, 2, "M")],
            "M: its contingent event is already the finish of L; an event can finish one link only",
        ),
        (
            [ContingentLink(1, 2, 1, 2, "L"), ContingentLink(2, 1, 1, 2, "M")],
            "L: contingent links form a cycle; each chain of links must start at an event "
            "the executive schedules",
        ),
    ],
)
def test_malformed_links_are_value_errors(links: list[ContingentLink], message: str) -> None:
    with pytest.raises(ValueError) as info:
        check_dynamic_controllability(["a", "b", "c"], [], links)
    assert str(info.value) == message


def test_malformed_requirements_are_value_errors() -> None:
    with pytest.raises(ValueError, match=r"^r: bounds must be numbers, got \[nan, 1\]$"):
        check_dynamic_controllability(["a", "b"], [req(0, 1, math.nan, 1, "r")], [])
    with pytest.raises(ValueError, match=r"^r: event index 2 is out of range, expected 0..1$"):
        check_dynamic_controllability(["a", "b"], [req(0, 2, 0, 1, "r")], [])


def test_self_contradicting_constraint_is_not_controllable() -> None:
    with pytest.raises(NotControllableError, match="r requires at least 1 s"):
        check_dynamic_controllability(["a"], [req(0, 0, 1, 2, "r")], [])


# ---------------------------------------------------------------------------------------
# Early observation


def kick(accuracy: float | None) -> tuple[list[str], list[TemporalConstraint], list]:
    """The ball arrives 2-3 s after it is launched; the foot must start 0.3 s ± 30 ms before.

    With ``accuracy``, its arrival is predicted 0.5 s ahead to within ``±accuracy``.
    """
    names = ["launch", "ball_arrives", "foot_start"]
    constraints = [req(2, 1, 0.27, 0.33, "foot_start -> ball_arrives")]
    links = [ContingentLink(0, 1, 2.0, 3.0, "ball (launch => ball_arrives)")]
    if accuracy is None:
        return names, constraints, links
    return with_prediction(names, constraints, links, 0, lead=0.5, accuracy=accuracy)


def test_kick_is_not_dc_when_the_ball_is_seen_only_on_arrival() -> None:
    with pytest.raises(NotControllableError) as info:
        check_dynamic_controllability(*kick(None))
    assert info.value.excess_seconds == pytest.approx(1.0 - 0.06)


def test_kick_is_dc_with_a_prediction_half_a_second_ahead_at_20_ms() -> None:
    names, constraints, links = kick(0.02)
    assert names == ["launch", "ball_arrives", "foot_start", "ball_arrives.predicted"]
    assert [(lk.activation, lk.contingent, lk.lo, lk.hi) for lk in links] == [
        (0, 3, 1.5, 2.5),
        (3, 1, 0.48, 0.52),
    ]
    net = check_dynamic_controllability(names, constraints, links)
    # The foot starts 0.19-0.21 s after the prediction: 0.52 - 0.33 and 0.48 - 0.27.
    assert edge(net, 3, 2) == 210_000
    assert edge(net, 2, 3) == -190_000
    for arrival in (2.0, 2.5, 3.0):
        for error in (-0.02, 0.0, 0.02):
            durations = [round((arrival + error - 0.5) * S), round((0.5 - error) * S)]
            times = dispatch_earliest(net, durations)
            assert times is not None
            assert 0.27 * S <= times[1] - times[2] <= 0.33 * S


def test_kick_is_not_dc_with_a_prediction_at_40_ms() -> None:
    with pytest.raises(NotControllableError, match="prediction ±0.04 s"):
        check_dynamic_controllability(*kick(0.04))


def test_prediction_needs_accuracy_within_lead_within_shortest_duration() -> None:
    names, constraints, links = kick(None)
    with pytest.raises(ValueError) as info:
        with_prediction(names, constraints, links, 0, lead=2.5, accuracy=0.02)
    assert str(info.value) == (
        "ball (launch => ball_arrives): a prediction needs 0 < accuracy <= lead <= the "
        "link's shortest duration, got accuracy 0.02 s, lead 2.5 s, shortest 2.0 s"
    )
    with pytest.raises(ValueError, match="already exists"):
        with_prediction(names, constraints, links, 0, 0.5, 0.02, name="launch")


# ---------------------------------------------------------------------------------------
# A reference dispatcher: earliest first, along the ordinary edges and waits only


def dispatch_earliest(net: DispatchableSTNU, durations: list[int]) -> list[int] | None:
    """Execute ``net`` with link ``k`` taking ``durations[k]`` [ticks]; None if it gets stuck.

    Each executable event goes as soon as everything it must follow (the targets of its
    negative edges) has happened, what it may not precede (weight-0 edges) has happened or
    goes with it, the lower bounds from executed
    events allow, and its waits are over (their contingent event happened, or the wait ran
    out). Contingent events happen at activation + duration. Same-instant reaction, as in
    the check. Only ``net.edges`` and ``net.waits`` are used: the requirements are not.
    """
    n = net.num_events
    times: list[int | None] = [None] * n
    contingent = net.contingent_events
    out: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for i, j, w in net.edges:
        out[i].append((j, w))
    waits_of: list[list] = [[] for _ in range(n)]
    for wt in net.waits:
        waits_of[wt.waiter].append(wt)

    def earliest(x: int) -> int | None:
        """Earliest time the executed events and the waits allow ``x``; None: not yet known."""
        lb = 0
        for j, w in out[x]:
            tj = times[j]
            if tj is not None:
                lb = max(lb, tj - w)
        for wt in waits_of[x]:
            if times[wt.contingent] is None:
                ta = times[wt.activation]
                if ta is None:
                    return None
                lb = max(lb, ta + wt.delay_ticks)
        return lb

    def may_go(x: int, t: int) -> bool:
        lb = earliest(x)
        return lb is not None and lb <= t

    t = 0
    while True:
        changed = True
        while changed:
            changed = False
            for k, link in enumerate(net.links):
                ta = times[link.activation]
                if times[link.contingent] is None and ta is not None and ta + durations[k] == t:
                    times[link.contingent] = t
                    changed = True
            ready = {
                x for x in range(n) if times[x] is None and x not in contingent and may_go(x, t)
            }
            while True:  # events tied by weight-0 edges may go together
                drop = {
                    x
                    for x in ready
                    if any(
                        times[j] is None and (w < 0 or (w == 0 and j not in ready))
                        for j, w in out[x]
                    )
                }
                if not drop:
                    break
                ready -= drop
            for x in ready:
                times[x] = t
                changed = True
        if all(v is not None for v in times):
            return [v for v in times if v is not None]
        later = []
        for k, link in enumerate(net.links):
            ta = times[link.activation]
            if times[link.contingent] is None and ta is not None:
                later.append(ta + durations[k])
        for x in range(n):
            if times[x] is None and x not in contingent:
                lb = earliest(x)
                if lb is not None:
                    later.append(lb)
                for wt in waits_of[x]:
                    ta = times[wt.activation]
                    if ta is not None:
                        later.append(ta + wt.delay_ticks)
        later = [c for c in later if c > t]
        if not later:
            return None
        t = min(later)
        for i, j, w in net.edges:
            ti = times[i]
            if ti is not None and times[j] is None and t > ti + w:
                return None  # an upper bound ran out


def satisfies(times: list[int], requirements: list[Requirement], links: list[Link]) -> bool:
    for i, j, lo, hi in requirements:
        d = times[j] - times[i]
        if (lo is not None and d < lo * S) or (hi is not None and d > hi * S):
            return False
    return all(lo * S <= times[c] - times[a] <= hi * S for a, c, lo, hi in links)


# ---------------------------------------------------------------------------------------
# Properties against the exhaustive game


@st.composite
def small_stnus(draw: st.DrawFn) -> tuple[int, list[Requirement], list[Link]]:
    """2-4 events, at most 2 contingent links, 1-4 requirements, bounds in [-4, 6]."""
    n = draw(st.integers(2, 4))
    k = draw(st.integers(0, min(2, n - 1)))
    contingent = draw(st.permutations(range(n)))[:k]
    links: list[Link] = []
    for c in contingent:
        starts = [a for a in range(n) if a != c and a not in contingent]
        a = draw(st.sampled_from(starts))
        lo = draw(st.integers(0, 3))
        links.append((a, c, lo, lo + draw(st.integers(1, 3))))
    requirements: list[Requirement] = []
    for _ in range(draw(st.integers(1, 4))):
        i, j = draw(st.permutations(range(n)))[:2]
        lo = draw(st.one_of(st.none(), st.integers(-4, 4)))
        width = draw(st.integers(0, 4))
        hi = draw(st.one_of(st.none(), st.just((lo if lo is not None else 0) + width)))
        requirements.append((i, j, lo, hi))
    return n, requirements, links


def test_the_small_networks_are_both_controllable_and_not() -> None:
    # Two property tests below return early on one verdict each (the dispatching test on
    # a non-DC network, the cycle test on a DC one): they check something only if the
    # strategy draws plenty of both, with contingent links among the DC ones.
    verdicts: list[tuple[bool, bool]] = []

    @settings(derandomize=True, max_examples=300, deadline=None, database=None)
    @given(small_stnus())
    def draw(net: tuple[int, list[Requirement], list[Link]]) -> None:
        verdicts.append((is_dc(*net), bool(net[2])))

    draw()
    assert len(verdicts) >= 250
    assert sum(dc and links for dc, links in verdicts) >= 50, verdicts.count((True, True))
    assert sum(not dc for dc, _ in verdicts) >= 50, sum(not dc for dc, _ in verdicts)


@pytest.mark.slow
@settings(derandomize=True, max_examples=1500, deadline=None)
@given(small_stnus())
def test_verdict_matches_the_exhaustive_game(
    net: tuple[int, list[Requirement], list[Link]],
) -> None:
    n, requirements, links = net
    expected = brute_force_dc(n, requirements, links)
    assert is_dc(n, requirements, links) == expected
    assert closure_dc(n, requirements, links) == expected


@st.composite
def chained_stnus(draw: st.DrawFn) -> tuple[int, list[Requirement], list[Link]]:
    """4 events with 2 links, the second starting where the first ends, some with ``lo = 0``."""
    n = 4
    order = draw(st.permutations(range(n)))
    a, c1, c2 = order[0], order[1], order[2]
    lo1, lo2 = draw(st.integers(0, 2)), draw(st.integers(0, 2))
    links: list[Link] = [
        (a, c1, lo1, lo1 + draw(st.integers(1, 3))),
        (c1, c2, lo2, lo2 + draw(st.integers(1, 3))),
    ]
    requirements: list[Requirement] = []
    for _ in range(draw(st.integers(1, 3))):
        i, j = draw(st.permutations(range(n)))[:2]
        lo = draw(st.integers(-4, 4))
        requirements.append((i, j, lo, lo + draw(st.integers(0, 4))))
    return n, requirements, links


@settings(derandomize=True, max_examples=150, deadline=None)
@given(chained_stnus())
def test_chained_links_match_the_exhaustive_game(
    net: tuple[int, list[Requirement], list[Link]],
) -> None:
    n, requirements, links = net
    assert is_dc(n, requirements, links) == brute_force_dc(n, requirements, links)


@settings(derandomize=True, max_examples=60, deadline=None)
@given(small_stnus())
def test_a_longer_game_changes_no_verdict(net: tuple[int, list[Requirement], list[Link]]) -> None:
    n, requirements, links = net
    horizon = game_horizon(requirements, links)
    assert brute_force_dc(n, requirements, links, 2 * horizon + 2) == brute_force_dc(
        n, requirements, links, horizon
    )


@pytest.mark.slow
@settings(derandomize=True, max_examples=300, deadline=None)
@given(small_stnus())
def test_dispatching_the_result_meets_every_constraint_for_every_duration(
    net: tuple[int, list[Requirement], list[Link]],
) -> None:
    n, requirements, links = net
    try:
        result = check_dynamic_controllability(*to_api(n, requirements, links))
    except NotControllableError:
        return
    grids = [range(lo, hi + 1) for _, _, lo, hi in links]
    for combo in np.array(np.meshgrid(*grids)).T.reshape(-1, len(links)) if links else [[]]:
        durations = [int(v) * S for v in combo]
        times = dispatch_earliest(result, durations)
        assert times is not None, (durations, result.describe())
        assert satisfies(times, requirements, links), (durations, times, result.describe())


@pytest.mark.slow
@settings(derandomize=True, max_examples=300, deadline=None)
@given(small_stnus())
def test_a_non_dc_report_is_a_negative_cycle_of_the_plans_own_bounds(
    net: tuple[int, list[Requirement], list[Link]],
) -> None:
    n, requirements, links = net
    names, constraints, contingent = to_api(n, requirements, links)
    try:
        check_dynamic_controllability(names, constraints, contingent)
    except NotControllableError as exc:
        total = 0.0
        position = None
        for item, side in exc.cycle:
            if isinstance(item, ContingentLink):
                a, b, w = (
                    (item.activation, item.contingent, item.lo)
                    if side == "lower"
                    else (item.contingent, item.activation, -item.hi)
                )
            else:
                a, b, w = (
                    (item.from_event, item.to_event, item.hi)
                    if side == "upper"
                    else (item.to_event, item.from_event, -item.lo)
                )
            assert position is None or position == a, "the cycle's edges must chain"
            position = b
            total += w
        first = exc.cycle[0][0]
        assert position is not None
        start = (
            (first.activation if exc.cycle[0][1] == "lower" else first.contingent)
            if isinstance(first, ContingentLink)
            else (first.from_event if exc.cycle[0][1] == "upper" else first.to_event)
        )
        assert position == start, "the cycle must close"
        assert total == -exc.excess_seconds


@settings(derandomize=True, max_examples=300, deadline=None)
@given(
    st.integers(2, 6),
    st.lists(
        st.tuples(
            st.integers(0, 5),
            st.integers(0, 5),
            st.integers(-5, 5),
            st.integers(0, 5),
        ),
        min_size=1,
        max_size=10,
    ),
)
@pytest.mark.slow
def test_without_contingent_links_dc_means_consistent(
    n: int, raw: list[tuple[int, int, int, int]]
) -> None:
    requirements: list[Requirement] = [
        (i % n, j % n, lo, lo + w) for i, j, lo, w in raw if i % n != j % n
    ]
    names, constraints, _ = to_api(n, requirements, [])
    try:
        compile_network(names, constraints)
        consistent = True
    except InconsistentPlanError:
        consistent = False
    assert is_dc(n, requirements, []) == consistent


@pytest.mark.parametrize("seed", range(4))
def test_larger_random_networks_match_the_rule_closure(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, requirements, links = random_dc_network(rng, 40, contingent_fraction=0.15)
    assert is_dc(n, requirements, links) and closure_dc(n, requirements, links)
    net = check_dynamic_controllability(*to_api(n, requirements, links))
    for _ in range(10):  # the dispatchable form meets everything for random durations
        durations = [int(rng.integers(lo, hi + 1)) * S for _, _, lo, hi in links]
        times = dispatch_earliest(net, durations)
        assert times is not None and satisfies(times, requirements, links)
    # Tighten one requirement at random until the verdict may flip; both must agree.
    for _ in range(5):
        k = int(rng.integers(0, len(requirements)))
        i, j, lo, hi = requirements[k]
        if lo is not None and hi is not None and hi > lo:
            mid = (lo + hi) // 2
            requirements[k] = (i, j, mid, mid)
        assert is_dc(n, requirements, links) == closure_dc(n, requirements, links)
