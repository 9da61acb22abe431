"""A kick campaign's summary: kicks, successes and clean aborts per executor and arrival bin.

Bins: the contingent window cut into ``spec.bins`` equal bins of arrival time, then the
outside set's two bands, ``early`` (before the window) and ``late`` (after it). Per
(executor, bin) and per (executor, set): the outcomes' counts; ``kicked``, ``success``
and ``clean abort`` (aborted before any violation and any fall) with their Wilson 95 %
intervals (:func:`~chekhov_campaign.runner.wilson_interval`); ``stood`` (clean
aborts that did not fall in the 3 s after: ``abort, recovered``); falls, silent
failures and the aborts' lead over the falls that followed them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from chekhov_campaign.biped import BIPED_OUTCOMES, SILENT
from chekhov_campaign.kick import SETS, KickRunResult, KickSpec, arrival_window
from chekhov_campaign.runner import json_number, wilson_interval
from chekhov_run.io.artifact import QualitativeControlPlan

__all__ = ["arrival_bins", "kick_cell", "kick_figure", "kick_summary", "kick_table", "plot_kick"]


def arrival_bins(window: tuple[float, float], bins: int, margin: float) -> list[dict[str, Any]]:
    """Return the summary's bins: ``bins`` equal ones over the window, then early and late.

    Args:
        window: the contingent window ``[lo, hi]`` [s].
        bins: how many inside it.
        margin: the outside bands' width [s].

    Returns:
        Per bin: ``name``, ``set``, ``lo`` and ``hi`` [s] (inside bins are ``[lo, hi)``,
        the last one ``[lo, hi]``).
    """
    lo, hi = window
    width = (hi - lo) / bins
    out = [
        {
            "name": f"{lo + k * width:.3f}–{lo + (k + 1) * width:.3f}",
            "set": "inside",
            "lo": lo + k * width,
            "hi": hi if k == bins - 1 else lo + (k + 1) * width,
        }
        for k in range(bins)
    ]
    out.append({"name": "early", "set": "outside", "lo": lo - margin, "hi": lo})
    out.append({"name": "late", "set": "outside", "lo": hi, "hi": hi + margin})
    return out


def _in_bin(r: KickRunResult, b: dict[str, Any], last: bool) -> bool:
    if r.set != b["set"]:
        return False
    if b["set"] == "outside":
        return (r.arrival < b["hi"]) if b["name"] == "early" else (r.arrival > b["lo"])
    return b["lo"] <= r.arrival < b["hi"] or (last and r.arrival == b["hi"])


def _rate(k: int, n: int) -> dict[str, Any]:
    lo, hi = wilson_interval(k, n)
    return {
        "count": k,
        "rate": k / n if n else None,
        "interval": [json_number(lo), json_number(hi)],
    }


def kick_cell(rows: Sequence[KickRunResult], events: int = 0) -> dict[str, Any]:
    """Return one cell: counts, kicked / success / clean abort with Wilson 95 % intervals.

    Args:
        rows: the runs of one executor in one bin or set.
        events: the plan's number of events (0: do not count ``walked``).

    Returns:
        ``n``; ``counts`` per outcome; ``kicked``, ``success``, ``clean_abort`` and
        ``stood`` (clean aborts with no fall after), each ``{count, rate, interval}``;
        ``fell``, ``silent``; ``abort_lead``: the smallest fall − abort [s] of the aborted
        runs that fell (null without one); ``ball_speed``: the median speed of the kicked
        balls [m/s] (null without one); ``walked``: runs that fired all ``events`` without
        a fall, whatever the checker says of their goals (the fixed schedule's reach).
    """
    n = len(rows)
    counts = {o: sum(r.outcome == o for r in rows) for o in BIPED_OUTCOMES}
    clean = counts["abort, recovered"] + counts["abort, fell"]
    leads = [r.abort_lead for r in rows if math.isfinite(r.abort_lead)]
    speeds = sorted(r.ball_speed for r in rows if r.kicked)
    return {
        "n": n,
        "counts": counts,
        "kicked": _rate(sum(r.kicked for r in rows), n),
        "success": _rate(counts["success"], n),
        "clean_abort": _rate(clean, n),
        "stood": _rate(counts["abort, recovered"], n),
        "fell": sum(r.fell for r in rows),
        "silent": sum(counts[o] for o in SILENT),
        "abort_lead": min(leads) if leads else None,
        "ball_speed": speeds[len(speeds) // 2] if speeds else None,
        "walked": sum(r.events == events and not r.fell for r in rows) if events else None,
    }


def kick_summary(
    qcp: QualitativeControlPlan,
    spec: KickSpec,
    results: Sequence[KickRunResult],
    campaign: str,
) -> dict[str, Any]:
    """Return ``summary.json``'s content for a kick campaign.

    Args:
        qcp: the kick plan.
        spec: the campaign's options.
        results: every run.
        campaign: its hash.

    Returns:
        A JSON-ready dict: the options, the window, ``bins``, ``cells`` (per executor and
        bin: :func:`kick_cell`), ``sets`` (per executor and set) and the text ``table``.
    """
    window = arrival_window(qcp)
    bins = arrival_bins(window, spec.bins, spec.outside_margin)
    inside = [b for b in bins if b["set"] == "inside"]
    cells = []
    sets = []
    for executor in spec.executors:
        mine = [r for r in results if r.executor == executor]
        for b in bins:
            rows = [r for r in mine if _in_bin(r, b, b is inside[-1])]
            cell = kick_cell(rows, len(qcp.events))
            cells.append({"executor": executor, "bin": b["name"], **cell})
        for name in SETS:
            sets.append(
                {
                    "executor": executor,
                    "set": name,
                    **kick_cell([r for r in mine if r.set == name], len(qcp.events)),
                }
            )
    summary: dict[str, Any] = {
        "campaign": campaign,
        "plant": "biped+ball",
        "plan": qcp.plan_name,
        "plan_sha256": qcp.plan_sha256,
        "tube_kind": qcp.tube_kind,
        "window": list(window),
        "runs": spec.runs,
        "outside_runs": spec.outside_runs,
        "seed": spec.seed,
        "executors": list(spec.executors),
        "model_errors": spec.model_errors,
        "on_abort": spec.on_abort,
        "lateral_offset": spec.lateral_offset,
        "outside_margin": spec.outside_margin,
        "bins": bins,
        "cells": cells,
        "sets": sets,
    }
    if spec.robot is not None:  # the home biped's summaries stay as they were
        summary["robot"] = spec.robot
    summary["table"] = kick_table(summary)
    return summary


def _pct(rate: dict[str, Any], interval: bool = True) -> str:
    if rate["rate"] is None:
        return "—"
    text = f"{rate['count']} ({100 * rate['rate']:.0f} %"
    lo, hi = rate["interval"]
    if interval and lo is not None:
        text += f" [{100 * lo:.0f}, {100 * hi:.0f}]"
    return text + ")"


def kick_table(summary: dict[str, Any]) -> str:
    """Return the summary as text: per executor, one line per bin and per set."""
    lo, hi = summary["window"]
    lines = [
        f"{summary['plan']} on the biped with the ball: arrival uniform in the window "
        f"[{lo:g}, {hi:g}] s ({summary['runs']} trials) and within {summary['outside_margin']:g}"
        f" s outside it ({summary['outside_runs']}); lateral offset ±"
        f"{100 * summary['lateral_offset']:g} cm; model errors "
        f"{'on' if summary['model_errors'] else 'off'}; --on-abort {summary['on_abort']}; "
        f"seed {summary['seed']}",
        "counts (rate [Wilson 95 %]); clean abort: aborted before any violation or fall; "
        "stood: and no fall in the 3 s after; walked: every event fired, no fall (goals "
        "unchecked)",
    ]
    head = (
        f"{'executor':<12} {'arrival [s]':<13} {'n':>3}  {'kicked':<20} {'success':<20} "
        f"{'clean abort':<20} {'stood':<20} {'fell':>4} {'silent':>6} {'walked':>6}"
    )
    lines.append(head)
    rows = [(c, c["bin"]) for c in summary["cells"]]
    rows += [(s, f"all {s['set']}") for s in summary["sets"]]
    for executor in summary["executors"]:
        for cell, name in rows:
            if cell["executor"] != executor or not cell["n"]:
                continue
            lines.append(
                f"{executor:<12} {name:<13} {cell['n']:>3}  {_pct(cell['kicked']):<20} "
                f"{_pct(cell['success']):<20} {_pct(cell['clean_abort']):<20} "
                f"{_pct(cell['stood']):<20} {cell['fell']:>4} {cell['silent']:>6} "
                f"{cell['walked'] if cell['walked'] is not None else '—':>6}"
            )
    return "\n".join(lines)


def kick_figure(summary: dict[str, Any]) -> Any:
    """Draw the kick rate against arrival time per executor, the window shaded.

    One point per bin at its middle (the outside bands at theirs; faint lines at the bins'
    edges), Wilson 95 % error bars;
    below, the clean aborts with no fall (``stood``) per bin. matplotlib, Agg backend.

    Args:
        summary: :func:`kick_summary`'s content.

    Returns:
        The ``matplotlib.figure.Figure`` (close it with ``plt.close``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(7.5, 6.0), sharex=True, gridspec_kw={"height_ratios": [3, 2]}
    )
    middle = {b["name"]: (b["lo"] + b["hi"]) / 2 for b in summary["bins"]}
    lo, hi = summary["window"]
    shift = {e: (k - 1) * 0.012 for k, e in enumerate(summary["executors"])}  # [s] apart
    for ax, key, ylabel in (
        (top, "kicked", "kicked [%]"),
        (bottom, "stood", "clean abort, stood [%]"),
    ):
        ax.axvspan(lo, hi, color="tab:green", alpha=0.08, label="_window")
        for b in summary["bins"]:  # the bins' edges
            for edge in (b["lo"], b["hi"]):
                ax.axvline(edge, color="grey", linewidth=0.5, alpha=0.4, label="_edge")
        for executor in summary["executors"]:
            cells = [c for c in summary["cells"] if c["executor"] == executor and c["n"] > 0]
            x = [middle[c["bin"]] + shift[executor] for c in cells]
            y = [100 * c[key]["rate"] for c in cells]
            err = [  # ≥ 0: at 0 % and 100 % the interval's end is the rate, up to rounding
                [max(100 * (c[key]["rate"] - c[key]["interval"][0]), 0.0) for c in cells],
                [max(100 * (c[key]["interval"][1] - c[key]["rate"]), 0.0) for c in cells],
            ]
            ax.errorbar(x, y, yerr=err, capsize=3, marker="o", linestyle="", label=executor)
        ax.set_ylabel(ylabel)
        ax.set_ylim(-3, 105)
        ax.grid(alpha=0.3)
    top.text(lo, 101, " contingent window of ball_arrives", fontsize=7, va="top")
    top.legend(fontsize=7, loc="center right")
    bottom.set_xlabel("ball arrival at the kick point [s] (bins; early / late: outside the window)")
    top.set_title(
        f"{summary['plan']} on the biped with the ball: {summary['runs']} + "
        f"{summary['outside_runs']} trials, model errors "
        f"{'on' if summary['model_errors'] else 'off'}, seed {summary['seed']}",
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def plot_kick(summary: dict[str, Any], path: Path) -> None:
    """Write :func:`kick_figure` as a PNG, atomically.

    Args:
        summary: :func:`kick_summary`'s content.
        path: the PNG.
    """
    from chekhov_campaign.biped_summary import write_png

    write_png(kick_figure(summary), path)
