"""A biped campaign's summary: rates per bin, the 50 % impulse per heading, the capture bound.

Per (executor, tube kind, impulse bin): the outcomes' counts; the success rate with its
Wilson 95 % interval; of the failures, the share aborted before any fall with at least
:data:`~.biped.LEAD` (100 ms) to spare (or with no fall at all); of the runs aborted before
any fall, the share that did not fall in the 3 s after; the silent failures (a violation
or a fall with no abort before it). Per (executor, tube kind, heading): the impulse at
which the success rate falls to 50 %, linearly interpolated between bins. The physical
reference is the capture-point bound of DESIGN.md §8 (:func:`capture_bound`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from chekhov_campaign.biped import (
    BIPED_OUTCOMES,
    HEADINGS,
    LEAD,
    SILENT,
    BipedRunResult,
    BipedSpec,
    artifact_labels,
)
from chekhov_campaign.runner import json_number, wilson_interval
from chekhov_run.io.artifact import QualitativeControlPlan

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "CaptureBound",
    "biped_summary",
    "biped_table",
    "capture_bound",
    "cell_rates",
    "fifty_percent_impulse",
    "plot_success",
    "success_figure",
    "write_png",
]


@dataclass(frozen=True)
class CaptureBound:
    """The capture-point bound of DESIGN.md §8 on the biped model, both directions.

    Attributes:
        mass: total mass m [kg].
        cm_height: z, the standing CM's height above the soles [m].
        omega: ω = √(g / z) [1/s].
        half_width: d laterally: half the y-extent of a sole's contact points [m].
        half_length: d forward: half their x-extent [m].
        offset: |ξ − p_c|, the capture point's distance from the foot centre [m].
        lateral: J = m ω (d − |ξ − p_c|) with the half-width [N·s].
        forward: the same with the half-length [N·s].
    """

    mass: float
    cm_height: float
    omega: float
    half_width: float
    half_length: float
    offset: float
    lateral: float
    forward: float


def capture_bound(offset: float = 0.0, robot: str | None = None) -> CaptureBound:
    """Compute J = m·ω·(d − |ξ − p_c|) from the biped's MJCF (DESIGN.md §8).

    The largest impulse a foothold held fixed absorbs with the ZMP kept inside the foot
    (LIPM): ``m`` is the model's total mass, ``ω = √(g/z)`` with ``g`` the model's gravity
    and ``z`` the CM height above the soles in the standing keyframe, ``d`` the distance
    from the foot centre to the sole's edge: half the extent of a sole's four contact
    points (the corner sites the floor pushes on, so the ZMP lies in their hull), across
    the foot for lateral pushes and along it for forward ones. Stepping (adding a
    foothold) can do more; the plan's fixed footholds cannot.

    Args:
        offset: |ξ − p_c| [m]: 0 with the capture point at the foot centre (the best case).
        robot: a described robot (``BipedSpec.robot``): the same quantities as its
            :class:`~chekhov_run.plants.biped.robot.Robot` derives them (mass, CM height,
            ω, the left sole's extent); None for the home biped.

    Returns:
        The bound in both directions.
    """
    if robot is not None:
        from chekhov_run.plants.registry import load_described

        described = load_described(robot)
        length, width = described.sole_size("left")
        m, w = described.mass, described.omega
        return CaptureBound(
            mass=m,
            cm_height=described.cm_height,
            omega=w,
            half_width=width / 2.0,
            half_length=length / 2.0,
            offset=offset,
            lateral=m * w * (width / 2.0 - offset),
            forward=m * w * (length / 2.0 - offset),
        )
    import mujoco

    from chekhov_run.plants.biped.model import BipedIndex, load_model

    model = load_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    index = BipedIndex.from_model(model)
    foot = next(iter(index.corner_sites))
    corners = model.site_pos[list(index.corner_sites[foot])]  # (4, 3) in the foot frame
    half_length = float(corners[:, 0].max() - corners[:, 0].min()) / 2.0
    half_width = float(corners[:, 1].max() - corners[:, 1].min()) / 2.0
    soles = [float(data.site_xpos[site][2]) for site in index.sole_site.values()]
    z = float(data.subtree_com[index.root_body][2]) - sum(soles) / len(soles)
    g = float(abs(model.opt.gravity[2]))
    omega = math.sqrt(g / z)
    m = index.mass
    return CaptureBound(
        mass=m,
        cm_height=z,
        omega=omega,
        half_width=half_width,
        half_length=half_length,
        offset=offset,
        lateral=m * omega * (half_width - offset),
        forward=m * omega * (half_length - offset),
    )


def label(executor: str, tubes: str) -> str:
    """Name an executor on a tube kind: ``retiming/stepwise``."""
    return f"{executor}/{tubes}"


def cell_rates(rows: Sequence[BipedRunResult], events: int = 0) -> dict[str, Any]:
    """Return one cell of the summary: counts, success with its interval, failure shares.

    Args:
        rows: the runs of one executor on one tube kind in one bin.
        events: the plan's number of events (0: do not count ``walked``).

    Returns:
        ``n``, ``counts`` per outcome, ``success`` and ``success_interval`` (Wilson 95 %),
        ``failures``, ``aborted_in_time`` (failures aborted before any fall with ≥ 100 ms
        lead, or with no fall) and its share of the failures, ``aborted`` (aborted before
        any fall), ``stood`` (of those, did not fall) and its share, ``silent``; a share
        is null when its denominator is 0; ``walked``: runs that fired all ``events``
        of the plan without a fall (whatever the checker says of their goals).
    """
    n = len(rows)
    counts = {o: sum(r.outcome == o for r in rows) for o in BIPED_OUTCOMES}
    ok = counts["success"]
    aborted = [r for r in rows if r.outcome in ("abort, recovered", "abort, fell")]
    in_time = [r for r in aborted if not r.fell or r.abort_lead >= LEAD]
    stood = counts["abort, recovered"]
    lo, hi = wilson_interval(ok, n)
    failures = n - ok
    return {
        "n": n,
        "counts": counts,
        "success": json_number(ok / n) if n else None,
        "success_interval": [json_number(lo), json_number(hi)],
        "failures": failures,
        "aborted_in_time": len(in_time),
        "aborted_in_time_share": len(in_time) / failures if failures else None,
        "aborted": len(aborted),
        "stood": stood,
        "stood_share": stood / len(aborted) if aborted else None,
        "silent": sum(counts[o] for o in SILENT),
        "walked": sum(r.events == events and not r.fell for r in rows) if events else None,
    }


def fifty_percent_impulse(
    impulses: Sequence[float], rates: Sequence[float | None]
) -> dict[str, Any]:
    """Return the impulse [N·s] at which a success rate falls to 50 %.

    Linear interpolation between the first pair of consecutive bins (in impulse order)
    whose rates go from ≥ 50 % to < 50 %. Bins without runs (None) are skipped.

    Args:
        impulses: the bins [N·s].
        rates: the success rate in each.

    Returns:
        ``{"impulse": J, "bound": "="}``; ``{"impulse": J_max, "bound": ">"}`` when no bin
        falls below 50 %; ``{"impulse": J_min, "bound": "<"}`` when the first is already
        below; ``{"impulse": None, "bound": ""}`` without data.
    """
    points = sorted((j, r) for j, r in zip(impulses, rates, strict=True) if r is not None)
    if not points:
        return {"impulse": None, "bound": ""}
    if points[0][1] < 0.5:
        return {"impulse": points[0][0], "bound": "<"}
    for (j0, r0), (j1, r1) in zip(points, points[1:], strict=False):
        if r0 >= 0.5 > r1:
            return {"impulse": j0 + (r0 - 0.5) / (r0 - r1) * (j1 - j0), "bound": "="}
    return {"impulse": points[-1][0], "bound": ">"}


def biped_summary(
    artifacts: Sequence[QualitativeControlPlan],
    spec: BipedSpec,
    results: Sequence[BipedRunResult],
    campaign: str,
) -> dict[str, Any]:
    """Return ``summary.json``'s content for a biped campaign.

    Args:
        artifacts: the campaign's artifacts (:func:`~.biped_campaign.check_artifacts`).
        spec: the campaign's options.
        results: every run.
        campaign: its hash.

    Returns:
        A JSON-ready dict: the options, ``cells`` (per executor, tube kind and bin:
        :func:`cell_rates`), ``fifty`` (per executor, tube kind and heading: the impulse
        where success falls to 50 %), ``fifty_walked`` (the same for the share of runs
        that fired every event without a fall, whatever the checker says of the goals:
        the fixed schedule's physical reach), ``capture_bound`` and the text ``table``.
    """
    kinds = artifact_labels(artifacts)
    cells = []
    fifty = []
    fifty_walked = []
    for tubes in kinds:
        for executor in spec.executors:
            mine = [r for r in results if r.executor == executor and r.tubes == tubes]
            for j in spec.impulses:
                cell = cell_rates([r for r in mine if r.impulse == j], len(artifacts[0].events))
                cells.append({"executor": executor, "tubes": tubes, "impulse": j, **cell})
            n_events = len(artifacts[0].events)
            for heading in HEADINGS:
                success: list[float | None] = []
                walked: list[float | None] = []
                for j in spec.impulses:
                    rows = [r for r in mine if r.impulse == j and r.heading == heading]
                    n = len(rows)
                    success.append(sum(r.outcome == "success" for r in rows) / n if n else None)
                    carried = sum(r.events == n_events and not r.fell for r in rows)
                    walked.append(carried / n if n else None)
                entry = {"executor": executor, "tubes": tubes, "heading": heading}
                fifty.append({**entry, **fifty_percent_impulse(spec.impulses, success)})
                fifty_walked.append({**entry, **fifty_percent_impulse(spec.impulses, walked)})
    summary: dict[str, Any] = {
        "campaign": campaign,
        "plant": "biped",
        "plan": artifacts[0].plan_name,
        "plan_sha256": artifacts[0].plan_sha256,
        "tube_kinds": kinds,
        "impulses": list(spec.impulses),
        "runs": spec.runs,
        "seed": spec.seed,
        "executors": list(spec.executors),
        "model_errors": spec.model_errors,
        "on_abort": spec.on_abort,
        "push_duration": 0.1,
        "cells": cells,
        "fifty": fifty,
        "fifty_walked": fifty_walked,
        "capture_bound": asdict(capture_bound(robot=spec.robot)),
    }
    if spec.robot is not None:  # the home biped's summaries stay as they were
        summary["robot"] = spec.robot
    summary["table"] = biped_table(summary)
    return summary


def _percent(value: float | None) -> str:
    return "—" if value is None else f"{100 * value:.0f} %"


def biped_table(summary: dict[str, Any]) -> str:
    """Return the summary as text: success per bin, the failures, the 50 % impulses.

    The 50 % impulses per heading (of success; for the fixed schedule also of the runs
    carried through) only with two bins or more.
    """
    columns = [(e, t) for t in summary["tube_kinds"] for e in summary["executors"]]
    cell = {(c["executor"], c["tubes"], c["impulse"]): c for c in summary["cells"]}
    bound = summary["capture_bound"]
    lines = [
        f"{summary['plan']} on the biped: one 0.1 s pelvis push per run, 8 headings, "
        f"random time; model errors {'on' if summary['model_errors'] else 'off'}; "
        f"--on-abort {summary['on_abort']}; {summary['runs']} runs per bin, seed "
        f"{summary['seed']}",
        "success [Wilson 95 %]  (failures: aborted ≥ 100 ms before any fall / aborted runs "
        "that stood / silent)",
    ]
    head = f"{'impulse [N·s]':>13}"
    for e, t in columns:
        head += f" | {label(e, t):>30}"
    lines.append(head)
    for j in summary["impulses"]:
        line = f"{j:>13g}"
        second = f"{'':>13}"
        for e, t in columns:
            c = cell[(e, t, j)]
            lo, hi = c["success_interval"]
            ci = "" if lo is None else f" [{100 * lo:.0f}, {100 * hi:.0f}]"
            line += f" | {_percent(c['success']) + ci:>30}"
            detail = (
                f"{c['aborted_in_time']}/{c['failures']} · {c['stood']}/{c['aborted']} · "
                f"{c['silent']}"
            )
            second += f" | {detail:>30}"
        lines.extend([line, second])
    lines.append(
        f"capture-point bound (m = {bound['mass']:.1f} kg, z = {bound['cm_height']:.3f} m, "
        f"ω = {bound['omega']:.2f} 1/s): lateral {bound['lateral']:.1f} N·s "
        f"(d = {1e3 * bound['half_width']:.0f} mm), forward {bound['forward']:.1f} N·s "
        f"(d = {1e3 * bound['half_length']:.0f} mm)"
    )
    if len(summary["impulses"]) < 2:
        return "\n".join(lines)  # one bin: nothing to interpolate
    fifty = {(f["executor"], f["tubes"], f["heading"]): f for f in summary["fifty"]}
    lines.append("impulse [N·s] where success falls to 50 %, per heading (0° forward, 90° left)")
    head = f"{'heading':>13}"
    for e, t in columns:
        head += f" | {label(e, t):>22}"
    lines.append(head)
    for h in HEADINGS:
        line = f"{h:>12g}°"
        for e, t in columns:
            f = fifty[(e, t, h)]
            text = "—" if f["impulse"] is None else f"{f['bound'].strip('=')}{f['impulse']:.1f}"
            fixed = fifty.get(("fixed", t, h))
            if e != "fixed" and fixed is not None:
                text += _ratio(f, fixed)
            line += f" | {text:>22}"
        lines.append(line)
    walked = {(f["executor"], f["tubes"], f["heading"]): f for f in summary.get("fifty_walked", [])}
    fixed_kinds = [t for e, t in columns if e == "fixed"]
    if walked and fixed_kinds:
        lines.append(
            "the fixed schedule: impulse [N·s] where the share of runs carried through "
            "(every event fired, no fall) falls to 50 %"
        )
        lines.append(f"{'heading':>13}" + "".join(f" | {'fixed/' + t:>22}" for t in fixed_kinds))
        for h in HEADINGS:
            line = f"{h:>12g}°"
            for t in fixed_kinds:
                f = walked[("fixed", t, h)]
                text = "—" if f["impulse"] is None else f"{f['bound'].strip('=')}{f['impulse']:.1f}"
                line += f" | {text:>22}"
            lines.append(line)
    return "\n".join(lines)


def _ratio(mine: dict[str, Any], fixed: dict[str, Any]) -> str:
    """`` (2.0× fixed)``, `` (≥ 2.0× fixed)`` when one side is a bound, "" when unknown."""
    if not (mine["impulse"] and fixed["impulse"]):
        return ""
    ratio = mine["impulse"] / fixed["impulse"]
    if mine["bound"] == "=" and fixed["bound"] == "=":
        return f" ({ratio:.1f}× fixed)"
    if mine["bound"] in ("=", ">") and fixed["bound"] in ("=", "<"):
        return f" (≥ {ratio:.1f}× fixed)"
    return ""


def success_figure(summary: dict[str, Any]) -> Any:
    """Draw success against impulse per executor and tube kind, with the capture bound.

    Wilson 95 % error bars; vertical lines at the lateral and forward capture-point
    bounds (:func:`capture_bound`). matplotlib with the Agg backend.

    Args:
        summary: :func:`biped_summary`'s content.

    Returns:
        The ``matplotlib.figure.Figure`` (close it with ``plt.close``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    columns = [(e, t) for t in summary["tube_kinds"] for e in summary["executors"]]
    styles = {"stepwise": "-", "constant": "--"}
    for e, t in columns:
        cells = [c for c in summary["cells"] if c["executor"] == e and c["tubes"] == t]
        cells = [c for c in cells if c["success"] is not None]
        x = [c["impulse"] for c in cells]
        y = [100 * c["success"] for c in cells]
        # Clamped at 0: at 0 % and 100 % the interval's end equals the rate up to rounding.
        lo = [max(0.0, 100 * (c["success"] - c["success_interval"][0])) for c in cells]
        hi = [max(0.0, 100 * (c["success_interval"][1] - c["success"])) for c in cells]
        ax.errorbar(
            x, y, yerr=[lo, hi], capsize=3, marker="o", linestyle=styles.get(t, "-"),
            label=label(e, t),
        )  # fmt: skip
    bound = summary["capture_bound"]
    for value, name, colour in (
        (bound["lateral"], "lateral", "grey"),
        (bound["forward"], "forward", "black"),
    ):
        ax.axvline(value, color=colour, linestyle=":", linewidth=1.2, label=f"_bound {name}")
        ax.text(value, 3, f" capture bound,\n {name} {value:.1f} N·s", fontsize=7, color=colour)
    ax.set_xlabel("pelvis push impulse [N·s] (0.1 s, random heading and time)")
    ax.set_ylabel("success [%]")
    ax.set_ylim(0, 105)
    ax.set_title(
        f"{summary['plan']} on the biped, {summary['runs']} runs per bin, seed {summary['seed']}",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def plot_success(summary: dict[str, Any], path: Path) -> None:
    """Write :func:`success_figure` as a PNG, atomically.

    Args:
        summary: :func:`biped_summary`'s content.
        path: the PNG.
    """
    write_png(success_figure(summary), path)


def write_png(fig: Figure, path: Path) -> None:
    """Write a figure as a 110 dpi PNG, atomically, and close it.

    Args:
        fig: made by a ``*_figure`` function (which selects the Agg backend).
        path: the PNG.
    """
    import matplotlib.pyplot as plt

    from chekhov_run.io.atomic import atomic_output

    with atomic_output(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
