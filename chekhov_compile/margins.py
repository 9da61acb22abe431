"""Margins you can see: section shapes and the nominal run's distance to its sections' edges.

``qsp-compile inspect`` prints, per activity, the shape of its sections (mean and smallest
area, thinnest width, the area the inward simplification lost) and the **nominal margin**:
the smallest distance, over the ticks the activity drives its system, from the state to
the boundary of the section in force, for both tube kinds. The nominal run is the
runtime's dispatcher (default configuration) on the ideal plant, started from the centre
of every system's init region (:func:`chekhov_run.wiring.initial_states`). At each tick
the section in force is the one the dispatcher used: the tube and the remaining ticks it
held after that tick's decisions (recorded per tick, re-timings included). The artifact's
kind is measured in its own sections (the trace's margin); the other kind in sections
computed on the fly around the same tube goals (:mod:`chekhov_compile.tube_kinds`),
evaluated at the same tube and step along the same trajectory.

Margins and widths are distances in the (y, y') plane with unit normals, so "1 mm" is
1e-3 in mixed units (metres along position edges, m/s along velocity edges), as the
dispatcher's abort messages report them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chekhov_compile.tube_kinds import kind_sections, other_kind
from chekhov_run.core.geometry import Sections
from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan

__all__ = [
    "MAX_ROWS",
    "ActivityMargins",
    "MarginReport",
    "NominalRun",
    "SectionShape",
    "format_margins",
    "measure_margins",
    "nominal_run",
    "section_shape",
]

#: Activities listed by :func:`format_margins` unless asked for all (those with the
#: smallest margins of the artifact's kind, in plan order).
MAX_ROWS = 24

_CHUNK = 4_000_000  # padded (polygon, edge, vertex) entries per block of the width test


@dataclass(frozen=True)
class SectionShape:
    """Mean and smallest area and thinnest width of an activity's sections.

    Over every non-empty section of every tube with at least one control period left
    (step 0 is the tube's goal). NaN when there is none.

    Attributes:
        mean_area: [m·m/s].
        min_area: [m·m/s].
        thinnest: smallest caliper width [m, m/s] (as :func:`.flowtubes.polygon.width`).
        sections: how many sections were measured.
    """

    mean_area: float
    min_area: float
    thinnest: float
    sections: int


def _padded(vertices: np.ndarray, offsets: np.ndarray, width: int) -> np.ndarray:
    """Return ragged polygons as (n, width, 2), each padded by repeating its last vertex."""
    counts = np.diff(offsets)
    slot = np.minimum(np.arange(width)[None, :], np.maximum(counts, 1)[:, None] - 1)
    index = np.minimum(offsets[:-1, None] + slot, max(len(vertices) - 1, 0))
    if len(vertices) == 0:
        return np.zeros((len(counts), width, 2))
    return vertices[index]


def section_shape(plan: ActivityPlan, sections: Sections | None = None) -> SectionShape:
    """Return the shape statistics of an activity's stored sections, vectorised.

    Args:
        plan: the activity.
        sections: its H-forms when already built (the dispatcher's
            ``running(name).sections``); built here otherwise.

    Returns:
        The statistics.
    """
    vertices, offsets = plan.packed_sections()
    n_k = plan.n_steps + 1
    if sections is None:
        sections = Sections(np.asarray(vertices), np.asarray(offsets), (plan.n_tubes, n_k))
    counts = np.diff(offsets)
    step = np.tile(np.arange(n_k), plan.n_tubes)
    keep = np.flatnonzero((counts >= 3) & (step >= 1))
    if len(keep) == 0:
        return SectionShape(math.nan, math.nan, math.nan, 0)
    rows = sections.offsets.shape[-1]
    normals = sections.normals.reshape(-1, rows, 2)[keep]  # (p, r, 2)
    h = sections.offsets.reshape(-1, rows)[keep]  # (p, r), inf on padding rows
    width = max(rows, int(counts[keep].max()))
    v = _padded(np.asarray(vertices), np.asarray(offsets), width)[keep]  # (p, w, 2)
    d = v - v[:, :1]  # shoelace about the first vertex
    nxt = np.roll(d, -1, axis=1)
    areas = 0.5 * np.abs(np.sum(d[..., 0] * nxt[..., 1] - nxt[..., 0] * d[..., 1], axis=1))
    vt = v.transpose(0, 2, 1)  # (p, 2, w)
    thinnest = math.inf
    block = max(1, _CHUNK // (rows * width))
    for i in range(0, len(keep), block):
        # (b, r, w): from edge line i to vertex j
        depth = h[i : i + block, :, None] - normals[i : i + block] @ vt[i : i + block]
        thinnest = min(thinnest, float(np.min(np.max(depth, axis=2))))
    return SectionShape(float(np.mean(areas)), float(np.min(areas)), thinnest, len(keep))


@dataclass(frozen=True)
class NominalRun:
    """The dispatcher's nominal run and, per tick and system, the section in force.

    Attributes:
        status: ``succeeded`` or ``aborted``.
        message: the abort's message ("" when it succeeded).
        time: (n,) tick times [s].
        y: (n, m) positions [m].
        yd: (n, m) velocities [m/s].
        margin: (n, m) the state's margin in its section in force [m, m/s] (NaN: none).
        active: (n, m) activity index into the plan's activities (−1: none).
        tube: (n, m) the tube in force (−1: none).
        step: (n, m) the remaining control periods of the section in force (−1: none).
        systems: the m systems, in column order.
        activities: the plan's activity names.
        retimings: how many times the dispatcher re-timed a finish.
    """

    status: str
    message: str
    time: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    margin: np.ndarray
    active: np.ndarray
    tube: np.ndarray
    step: np.ndarray
    systems: tuple[str, ...]
    activities: tuple[str, ...]
    retimings: int


def nominal_run(
    qcp: QualitativeControlPlan, config: DispatchConfig | None = None
) -> tuple[NominalRun, dict[str, Sections]]:
    """Run the dispatcher on the ideal plant from the init regions' centres.

    Args:
        qcp: the compiled plan.
        config: the dispatcher's options (default: its defaults, as ``qcp-run run --plant
            ideal``).

    Returns:
        The run and each activity's stored sections as the dispatcher built them.

    Raises:
        ChekhovRunError: the dispatcher or the plant refused the plan.
    """
    from chekhov_run.dispatch.dispatcher import Dispatcher
    from chekhov_run.plants.ideal import IdealPlant
    from chekhov_run.wiring import initial_states

    d = Dispatcher(qcp, IdealPlant(initial_states(qcp)), config)
    held: list[list[tuple[int, int]]] = []  # per trace row, per system: (tube, step)

    def capture(tick: int) -> None:
        # As the dispatcher's own record: the target and tube after the tick's decisions.
        row = []
        for s in d.systems:
            name = d.driver[s]
            if name is None:
                row.append((-1, -1))
                continue
            r = d.running(name)
            left = d.target.get(r.plan.finish, -1) - tick
            row.append((r.tube, left) if 0 <= left <= r.plan.n_steps else (-1, -1))
        held.append(row)

    def before_tick(dispatcher: Dispatcher) -> None:
        if dispatcher.tick > 0:  # the previous row's decisions, before this tick's
            capture(dispatcher.tick - 1)

    report = d.run(before_tick=before_tick)
    capture(d.tick)  # the last row (run() stops without advancing after it)
    trace = d.trace()
    pairs = np.array(held[: len(trace.time)], dtype=np.int64).reshape(len(trace.time), -1, 2)
    run = NominalRun(
        status=report.status,
        message=report.abort.message if report.abort is not None else "",
        time=trace.time,
        y=trace.y,
        yd=trace.yd,
        margin=trace.margin,
        active=trace.active,
        tube=pairs[..., 0],
        step=pairs[..., 1],
        systems=trace.systems,
        activities=trace.activities,
        retimings=len(report.retimings),
    )
    return run, {name: d.running(name).sections for name in qcp.activities}


@dataclass(frozen=True)
class ActivityMargins:
    """What ``inspect`` prints of one activity.

    Attributes:
        name: the activity.
        shape: its stored sections' shape (the artifact's kind).
        area_loss: the largest share of a section's area the inward simplification
            removed, over its tubes (0 for constant sections).
        margin: per kind, the nominal run's smallest margin [m, m/s] (NaN: never ran).
        at: per kind, ``(time [s], remaining [s])`` of that smallest margin.
        tubes: the tubes the nominal run used.
    """

    name: str
    shape: SectionShape
    area_loss: float
    margin: dict[str, float]
    at: dict[str, tuple[float, float]]
    tubes: tuple[int, ...]


@dataclass(frozen=True)
class MarginReport:
    """The margins of a compiled plan (:func:`measure_margins`).

    Attributes:
        kind: the artifact's tube kind.
        other: the kind computed on the fly.
        run: the nominal run.
        activities: per activity, in plan order.
    """

    kind: str
    other: str
    run: NominalRun
    activities: tuple[ActivityMargins, ...]

    def smallest(self, kind: str) -> tuple[float, str]:
        """Return the smallest nominal margin of ``kind`` [m, m/s] and its activity."""
        known = [
            (a.margin[kind], a.name) for a in self.activities if not math.isnan(a.margin[kind])
        ]
        return min(known, default=(math.nan, ""))


def _smallest(
    values: np.ndarray, rows: np.ndarray, run: NominalRun, column: int, dt: float
) -> tuple[float, tuple[float, float]]:
    """Return the smallest finite value and its (time, remaining) (NaN when none)."""
    ok = np.isfinite(values)
    if not np.any(ok):
        return math.nan, (math.nan, math.nan)
    j = int(np.argmin(np.where(ok, values, np.inf)))
    row = int(rows[j])
    return float(values[j]), (float(run.time[row]), float(run.step[row, column]) * dt)


def measure_margins(
    qcp: QualitativeControlPlan, config: DispatchConfig | None = None
) -> MarginReport:
    """Run the nominal run and measure every activity's sections and margins, both kinds.

    Args:
        qcp: the compiled plan.
        config: the dispatcher's options of the nominal run (default: its defaults).

    Raises:
        ChekhovRunError: the dispatcher or the plant refused the plan.
    """
    kind = qcp.tube_kind
    other = other_kind(kind)
    run, stored = nominal_run(qcp, config)
    column = {s: i for i, s in enumerate(run.systems)}
    index = {name: i for i, name in enumerate(run.activities)}
    out = []
    for name, a in qcp.activities.items():
        i = column[a.system]
        rows = np.flatnonzero((run.active[:, i] == index[name]) & np.isfinite(run.margin[:, i]))
        rows = rows[run.tube[rows, i] >= 0]
        own, own_at = _smallest(run.margin[rows, i], rows, run, i, a.control_period)
        tubes = tuple(sorted(set(run.tube[rows, i].tolist())))
        theirs = np.full(len(rows), np.nan)
        if len(rows):
            sections = kind_sections(qcp, name, other, tubes)
            x = np.stack([run.y[rows, i], run.yd[rows, i]], axis=1)  # (n, 2)
            for t, cs in sections.items():
                sel = run.tube[rows, i] == t
                k = run.step[rows[sel], i]
                theirs[sel] = np.min(
                    cs.h[k] - np.einsum("nrc,nc->nr", cs.normals[k], x[sel]), axis=1
                )
        other_margin, other_at = _smallest(theirs, rows, run, i, a.control_period)
        loss = float(np.max(a.area_loss)) if np.size(a.area_loss) else 0.0
        out.append(
            ActivityMargins(
                name=name,
                shape=section_shape(a, stored[name]),
                area_loss=loss,
                margin={kind: own, other: other_margin},
                at={kind: own_at, other: other_at},
                tubes=tubes,
            )
        )
    return MarginReport(kind, other, run, tuple(out))


def _mm(value: float) -> str:
    """Format a distance [m] in mm with 3 significant digits ("-" for NaN)."""
    return "-" if math.isnan(value) else f"{value * 1e3:.3g}"


def format_margins(report: MarginReport, *, all_rows: bool = False) -> str:
    """Return the margins block printed by ``qsp-compile inspect``.

    Args:
        report: the measured margins.
        all_rows: list every activity; otherwise the :data:`MAX_ROWS` with the smallest
            nominal margin of the artifact's kind, in plan order.
    """
    run, kind, other = report.run, report.kind, report.other
    end = f"{run.time[-1]:.6g} s" if len(run.time) else "0 s"
    status = run.status + (f" ({run.message})" if run.message else "")
    lines = [
        f"tube kind: {kind} (the artifact's sections); {other}: computed here around the "
        "same tube goals",
        f"nominal run: the dispatcher on the ideal plant from the init regions' centres, "
        f"{status} at {end}, {run.retimings} re-timing(s)",
        "per activity, its sections with >= 1 control period left: mean and smallest area "
        "[m*m/s], thinnest",
        "width [mm], largest area loss of the simplification; the run's smallest distance "
        "to the section in",
        f"force [mm] ({kind}; {other} at the same tube and step), (at t [s], r [s] left)",
    ]
    acts = list(report.activities)
    shown = acts
    if not all_rows and len(acts) > MAX_ROWS:

        def own(j: int) -> float:
            value = acts[j].margin[kind]
            return math.inf if math.isnan(value) else value

        chosen = set(sorted(range(len(acts)), key=own)[:MAX_ROWS])
        shown = [a for j, a in enumerate(acts) if j in chosen]
    width = max([len(a.name) for a in acts] + [len("activity")])
    lines.append(
        f"  {'activity':<{width}}  {'mean':>8} {'smallest':>8} {'thinnest':>8} {'loss':>7}  "
        f"{kind:<20} {other}"
    )
    for a in shown:
        s = a.shape
        cells = []
        for k in (kind, other):
            t, r = a.at[k]
            where = "" if math.isnan(t) else f" ({t:.3g}, {r:.3g})"
            cells.append(f"{_mm(a.margin[k])}{where}")
        lines.append(
            f"  {a.name:<{width}}  {s.mean_area:>8.3g} {s.min_area:>8.3g} "
            f"{_mm(s.thinnest):>8} {a.area_loss:>7.2g}  {cells[0]:<20} {cells[1]}"
        )
    if len(shown) < len(acts):
        lines.append(f"  ... {len(acts) - len(shown)} more, with larger margins (--all lists them)")
    parts = []
    for k in (kind, other):
        value, name = report.smallest(k)
        parts.append(f"{k} {_mm(value)} mm ({name})" if name else f"{k} -")
    lines.append(f"smallest nominal margin: {', '.join(parts)}")
    return "\n".join(lines)
