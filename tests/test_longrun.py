"""Long missions at run time: a tick's work does not grow with the plan, start-up comes
before the first tick, and the run reports its costs (issue 24)."""

from __future__ import annotations

import gc
import json
import math

import h5py
import numpy as np
import pytest
from conftest import CompiledPlans
from hypothesis import given, settings
from hypothesis import strategies as st
from stn_reference import random_consistent_network

from chekhov_compile.temporal import compile_network
from chekhov_run.core.schedule import EventWindows
from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.io.runlog import summarize, write_log
from chekhov_run.plants.ideal import IdealPlant
from chekhov_run.plants.registry import initial_states

INF = math.inf


def scanned(windows: EventWindows, now: float) -> tuple[list[int], list[int], float, int | None]:
    """What a scan over every event says: enabled, pending, deadline, first overdue."""
    n = windows.n_events
    enabled = [i for i in range(n) if windows.enabled(i, now)]
    pending = [i for i in range(n) if not windows.is_executed(i)]
    deadline = min((windows.window(i)[1] for i in pending), default=INF)
    late = next((i for i in pending if now > windows.window(i)[1] + 1e-9), None)
    return enabled, pending, deadline, late


def incremental(
    windows: EventWindows, now: float
) -> tuple[list[int], list[int], float, int | None]:
    """The same, from the windows' incremental structures."""
    enabled = windows.enabled_events(now)
    pending = windows.pending_events()
    assert windows.n_pending == len(pending)
    return enabled, pending, windows.deadline(), windows.first_overdue(now, 1e-9)


@settings(derandomize=True, max_examples=120, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 25),
    edges_per_event=st.floats(0.5, 8.0),
    rigid_fraction=st.sampled_from([0.0, 0.1, 0.4]),
    grid=st.sampled_from([0.1, 0.001]),
)
def test_incremental_windows_answer_as_a_scan_over_every_event(
    seed: int, n: int, edges_per_event: float, rigid_fraction: float, grid: float
) -> None:
    rng = np.random.default_rng(seed)
    names, constraints, _ = random_consistent_network(
        rng, n, edges_per_event, grid=grid, rigid_fraction=rigid_fraction
    )
    windows = EventWindows(n, compile_network(names, constraints).dispatchable_edges_seconds)
    now = 0.0
    while windows.n_pending:
        # Queries at the lower bounds exactly, just before them, late, and back in time.
        probes = [now, now - 1.0, now + 0.5, now + 50.0]
        probes += [windows.window(i)[0] for i in windows.pending_events()]
        probes += [windows.window(i)[0] - 2e-9 for i in windows.pending_events()]
        probes += [windows.window(i)[1] + 2e-9 for i in windows.pending_events()]
        for t in probes:
            if math.isfinite(t):
                assert incremental(windows, t) == scanned(windows, t), t
        # A greedy dispatch (tests/test_schedule.py): never past the earliest deadline.
        deadline = windows.deadline()
        ready = [
            i
            for i in windows.pending_events()
            if windows.enabled(i, max(now, windows.window(i)[0]))
            and windows.window(i)[0] <= deadline + 1e-9
        ]
        assert ready
        i = ready[int(rng.integers(len(ready)))]
        lb, ub = windows.window(i)
        lo = max(now, lb)
        hi = min(ub, deadline, lo + 3.0)
        t = lo if rng.random() < 0.5 or hi <= lo else hi
        windows.execute(i, t)
        now = t
    assert incremental(windows, now) == scanned(windows, now) == ([], [], INF, None)


def chain(n: int) -> EventWindows:
    """Events 0 … n−1 in a row: each 1 to 2 s after the one before."""
    edges = [(i + 1, i, -1.0) for i in range(n - 1)] + [(i, i + 1, 2.0) for i in range(n - 1)]
    return EventWindows(n, edges, start_event=0)


@pytest.mark.parametrize("n", [20, 2000])
def test_a_query_visits_only_the_events_at_hand_however_long_the_plan(n: int) -> None:
    windows = chain(n)
    worst = 0
    for k in range(1, n):
        for now in (k - 0.5, k, k + 0.5):  # three ticks per event
            before = windows.visits
            windows.enabled_events(now)
            windows.first_overdue(now, 1e-9)
            windows.n_pending  # noqa: B018  (a count, no scan)
            worst = max(worst, windows.visits - before)
        windows.execute(k, k + 0.5)
    assert windows.n_pending == 0
    assert worst <= 4, worst  # the event at hand, its stale entries, the deadline


@pytest.fixture(scope="module")
def walks(compiled_plans: CompiledPlans) -> dict[str, QualitativeControlPlan]:
    return {name: compiled_plans.load(name) for name in ("walk-2-steps", "walk-10-steps")}


def watched_run(qcp: QualitativeControlPlan) -> tuple[Dispatcher, dict[str, int]]:
    """Run on the ideal plant; per tick, the events visited and the activities steered."""
    dispatcher = Dispatcher(qcp, IdealPlant(initial_states(qcp, None)), DispatchConfig())
    seen = {"last": 0, "visits": 0, "live": 0}
    prepared_at: dict[str, int] = {}

    def watch(d: Dispatcher) -> None:
        windows = d.windows
        assert isinstance(windows, EventWindows)
        seen["visits"] = max(seen["visits"], windows.visits - seen["last"])
        seen["last"] = windows.visits
        seen["live"] = max(seen["live"], len(d.dispatch_state.live))
        for name, r in d.dispatch_state.activities.items():
            if r.prepared and name not in prepared_at:
                prepared_at[name] = d.tick

    report = dispatcher.run(before_tick=watch)
    assert report.succeeded, report.abort
    for a in report.activities:  # every activity's geometry ready before its first tick
        start = round(a.start_time / report.control_period)
        assert prepared_at[a.name] <= start, (a.name, prepared_at[a.name], start)
    return dispatcher, seen


def test_a_tick_visits_as_many_events_and_activities_on_a_long_walk_as_on_a_short_one(
    walks: dict[str, QualitativeControlPlan],
) -> None:
    _, short = watched_run(walks["walk-2-steps"])
    d, long = watched_run(walks["walk-10-steps"])
    assert long["visits"] <= short["visits"] < len(walks["walk-2-steps"].events)
    assert long["live"] <= len(d.systems)
    # Finished activities let their geometry go: what is held is what runs (or comes next).
    held = [n for n, r in d.dispatch_state.activities.items() if r.prepared]
    assert len(held) < len(walks["walk-10-steps"].activities) // 4, held


def test_the_report_gives_start_up_memory_ticks_and_overruns(
    sway_qcp: QualitativeControlPlan, tmp_path: object
) -> None:
    frozen = gc.get_freeze_count()
    qcp = sway_qcp
    dispatcher = Dispatcher(qcp, IdealPlant(initial_states(qcp, None)), DispatchConfig())
    report = dispatcher.run()
    assert gc.get_freeze_count() == frozen  # the run gave its objects back to the collector
    assert report.succeeded
    assert 0.0 < report.startup_time < 60.0
    assert report.peak_rss > 10.0  # [MB]: a Python process with numpy holds more
    ticks = np.array(dispatcher.tick_times)
    assert report.tick_time_median == pytest.approx(float(np.median(ticks)))
    assert report.tick_time_max == pytest.approx(float(ticks.max()))
    assert report.overruns == int(np.count_nonzero(ticks > report.tick_budget))
    data = report.to_dict()
    for key in ("startup_time", "peak_rss", "tick_time_mean", "tick_time_max", "overruns"):
        assert isinstance(data[key], int | float), key
    text = summarize(report)
    assert f"start-up {report.startup_time:.3f} s" in text
    assert f"peak RSS {report.peak_rss:.0f} MB" in text
    assert f"{report.overruns} overrun(s) of the 10 ms budget" in text
    log = tmp_path / "run.h5"  # type: ignore[operator]
    write_log(log, report, dispatcher.trace())
    with h5py.File(log) as f:
        assert f.attrs["startup_time"] == report.startup_time
        assert f.attrs["peak_rss"] == report.peak_rss
        assert json.loads(str(f.attrs["report"]))["startup_time"] == report.startup_time


def test_the_trace_buffer_gives_the_trace_the_rows_give() -> None:
    from chekhov_run.dispatch.records import RunTrace, TraceBuffer

    rng = np.random.default_rng(4)
    systems = ("cm_x", "cm_y", "swing_z")
    rows = []
    buffer = TraceBuffer(systems)
    for k in range(50):
        values = [float(v) for v in rng.normal(size=15)]
        values[4] = math.nan if k % 7 == 0 else values[4]  # no activity: NaN margin
        active = [int(v) for v in rng.integers(-1, 9, size=3)]
        section = [(int(t), int(s)) for t, s in rng.integers(-1, 40, size=(3, 2))]
        row = (0.01 * k, values, float(rng.random()) * 1e-4, active, section)
        rows.append(row)
        buffer.append(*row)
    assert len(buffer) == 50
    want = RunTrace.from_rows(rows, systems, ("a", "b"), artifact="x.qcp.h5")
    got = buffer.trace(("a", "b"), artifact="x.qcp.h5")
    for name in ("time", "y", "yd", "y_set", "yd_set", "margin", "active", "tick_time"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
    np.testing.assert_array_equal(got.tube, want.tube)
    np.testing.assert_array_equal(got.step, want.step)
    assert (got.systems, got.activities, got.artifact) == (
        want.systems,
        want.activities,
        want.artifact,
    )
    assert TraceBuffer(systems).trace(()).y.shape == (0, 3)
    with pytest.raises(ValueError, match="3 systems"):
        buffer.append(0.0, [0.0] * 14, 0.0, [0, 0, 0], [(0, 0)] * 3)
