"""A campaign's report in the browser: ``DIR/report.html``, a static page that opens from disk.

``qcp-run campaign ... -o DIR`` writes it after ``summary.json``, from the same summary and
rows (it never changes them): the campaign's figure (the biped's ``success.png``, the
kick's ``kick_campaign.png``; for the ideal plant a ``success.png`` drawn here), the
summary table with its Wilson 95 % intervals (every number of ``summary.json``'s
``cells``; each cell's raw value in its ``data-value`` attribute), the biped's impulse of
50 % success per heading, the kick's sets, the ideal plant's viability share, and one row
per failed run (its outcome, reason and abort lead) linking to its kept trace
``runs/<run-id>/run.h5`` (:mod:`.traces`) and to its plot ``runs/<run-id>/index.html``.
The plots of the first :data:`PLOTS` failed runs are drawn here when the run plot
(:data:`PLOT_MODULE`) is installed; the others are one ``qcp-run plot`` away. Every link
is relative: the folder can be moved or zipped whole.
"""

from __future__ import annotations

import importlib
import json
import math
from collections.abc import Callable, Mapping, Sequence
from html import escape
from pathlib import Path
from typing import Any

from chekhov_campaign.campaign import Campaign
from chekhov_campaign.traces import PLOT_FILE, RUNS_DIR, TRACE_FILE, run_id
from chekhov_run.io.atomic import atomic_output

__all__ = ["IDEAL_PLOT_FILE", "PLOTS", "PLOT_MODULE", "REPORT_FILE", "write_campaign_report"]

REPORT_FILE = "report.html"
IDEAL_PLOT_FILE = "success.png"  # the ideal plant's figure, drawn by the report
#: The run plot: ``plot_run(log_path, out_dir) -> index.html`` (``qcp-run plot``).
PLOT_MODULE = "chekhov_run.runplot"
#: The failed runs whose plots the report draws (the first ones, in the table's order).
PLOTS = 10
#: The fields that are shares in [0, 1]: shown as percentages.
_SHARES = frozenset(
    {
        "success",
        "clean_abort",
        "silent_failure",
        "retimed",
        "rate",
        "share",
        "aborted_in_time_share",
        "stood_share",
    }
)
#: The fields that say which cell it is, first in a row.
_NAMES = ("executor", "tubes", "set", "bin", "impulse", "heading")

_STYLE = """
body { font-family: sans-serif; margin: 1.5em; color: #222; background: #fff; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.85em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: right; }
th { background: #eee; }
td.text { text-align: left; }
img.figure { max-width: min(100%, 720px); border: 1px solid #ccc; }
pre { font-size: 0.8em; background: #f6f6f6; padding: 0.5em; }
"""


def _flat(cell: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """A summary cell as ``(field, value)`` pairs: nested dicts as ``a.b``, lists whole."""
    out: list[tuple[str, Any]] = []
    for key, value in cell.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.extend(_flat(value, f"{name}."))
        else:
            out.append((name, value))
    return out


def _shown(field: str, value: Any) -> str:
    """A value as the page shows it: shares and intervals in %, floats to 3 digits."""
    last = field.rsplit(".", 1)[-1]
    share = last in _SHARES or last.endswith("interval")
    if value is None:
        return "—"
    if isinstance(value, list):
        return "[" + ", ".join(_shown(field, v) for v in value) + "]"
    if isinstance(value, bool) or isinstance(value, int | str):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "—"
        return f"{100 * value:.1f} %" if share else f"{value:.4g}"
    return escape(str(value))


def _table(rows: Sequence[Mapping[str, Any]], caption: str, css: str) -> str:
    """Rows of a summary as an HTML table, each cell with its field and raw JSON value."""
    if not rows:
        return ""
    flat = [_flat(r) for r in rows]
    fields = [f for f, _ in flat[0]]
    fields = [f for f in _NAMES if f in fields] + [f for f in fields if f not in _NAMES]
    head = "".join(f"<th>{escape(f)}</th>" for f in fields)
    body = []
    for pairs in flat:
        values = dict(pairs)
        tds = []
        for f in fields:
            value = values.get(f)
            kind = ' class="text"' if isinstance(value, str) else ""
            raw = escape(json.dumps(value), quote=True)
            tds.append(
                f'<td{kind} data-field="{escape(f)}" data-value="{raw}">'
                f"{escape(_shown(f, value))}</td>"
            )
        body.append("<tr>" + "".join(tds) + "</tr>")
    return (
        f'<table class="{css}"><caption>{escape(caption)}</caption><thead><tr>{head}</tr>'
        f"</thead><tbody>{''.join(body)}</tbody></table>"
    )


def _ideal_figure(summary: Mapping[str, Any], path: Path) -> Path:
    """Draw the ideal plant's success per bin and executor, Wilson 95 % bars, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from chekhov_campaign.biped_summary import write_png

    fig, ax = plt.subplots(figsize=(7.0, 4.0))
    for executor in summary["executors"]:
        cells = [c for c in summary["cells"] if c["executor"] == executor]
        cells = [c for c in cells if c["success"] is not None]
        x = [c["bin"] for c in cells]
        y = [100 * c["success"] for c in cells]
        lo = [max(0.0, 100 * (c["success"] - c["success_interval"][0])) for c in cells]
        hi = [max(0.0, 100 * (c["success_interval"][1] - c["success"])) for c in cells]
        ax.errorbar(x, y, yerr=[lo, hi], capsize=3, marker="o", label=executor)
    unit = "m/s" if summary["kind"] == "velocity" else "m"
    ax.set_xlabel(f"{summary['kind']} jump [{unit}]")
    ax.set_ylabel("success [%]")
    ax.set_ylim(0, 105)
    ax.set_title(
        f"{summary['plan']} on the ideal plant, {summary['runs']} runs per bin, "
        f"seed {summary['seed']}",
        fontsize=9,
    )
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    write_png(fig, path)
    return path


def _plotter(say: Callable[[str], None]) -> Callable[[Path, Path], Path] | None:
    """The run plot's ``plot_run``, or None (said once) when it is not installed."""
    try:
        module = importlib.import_module(PLOT_MODULE)
    except ImportError:
        say(
            f"report: run plots not drawn ({PLOT_MODULE} is not installed); draw one with "
            "qcp-run plot runs/<run-id>/run.h5 -o runs/<run-id>"
        )
        return None
    function: Callable[[Path, Path], Path] = module.plot_run
    return function


def _failed_rows(
    campaign: Campaign[Any, Any],
    out: Path,
    results: Sequence[Any],
    say: Callable[[str], None],
) -> tuple[str, int]:
    """The failed runs' table (one row each, linked to trace and plot) and their count."""
    key = campaign.schema.key
    records = [campaign.record(r) for r in results]
    failed = [r for r in records if r["outcome"] != "success"]
    plot: Callable[[Path, Path], Path] | None = None
    tried = False
    plotted = 0
    head = "".join(f"<th>{escape(k)}</th>" for k in key)
    body = []
    for record in failed:
        name = run_id(tuple(record[k] for k in key))
        folder = out / RUNS_DIR / name
        trace = folder / TRACE_FILE
        page = folder / PLOT_FILE
        if trace.exists() and not page.exists() and plotted < PLOTS:
            if not tried:
                plot, tried = _plotter(say), True
            if plot is not None:
                plotted += 1
                try:
                    plot(trace, folder)
                except Exception as exc:  # a plot that fails leaves the report whole
                    say(f"report: no plot of {trace}: {type(exc).__name__}: {exc}")
        here = f"{RUNS_DIR}/{name}"
        link_trace = f'<a class="trace" href="{here}/{TRACE_FILE}">{TRACE_FILE}</a>'
        if not trace.exists():
            link_trace = "not kept"
        if page.exists():
            link_plot = f'<a class="plot" href="{here}/{PLOT_FILE}">plot</a>'
        elif trace.exists():
            link_plot = f"<code>qcp-run plot {here}/{TRACE_FILE} -o {here}</code>"
        else:
            link_plot = "—"
        lead = record.get("abort_lead")
        lead_text = "—" if lead is None or not math.isfinite(lead) else f"{lead:.3f} s"
        cells = "".join(f'<td class="text">{escape(_shown(k, record[k]))}</td>' for k in key)
        body.append(
            f'<tr class="failed" data-run="{escape(name)}"><td class="text">{escape(name)}</td>'
            f'{cells}<td class="text">{escape(str(record["outcome"]))}</td>'
            f'<td class="text">{escape(str(record["reason"]))}</td><td>{lead_text}</td>'
            f'<td class="text">{link_trace}</td><td class="text">{link_plot}</td></tr>'
        )
    if not failed:
        return "<p>No run failed.</p>", 0
    table = (
        f'<table class="failures"><thead><tr><th>run id</th>{head}<th>outcome</th><th>reason</th>'
        f"<th>abort lead (fall − abort)</th><th>trace</th><th>plot</th></tr></thead>"
        f"<tbody>{''.join(body)}</tbody></table>"
    )
    return table, len(failed)


def write_campaign_report(
    campaign: Campaign[Any, Any],
    out: Path,
    summary: Mapping[str, Any],
    results: Sequence[Any],
    plot_path: Path | None,
    say: Callable[[str], None] = lambda line: None,
) -> Path:
    """Write ``out/report.html`` (the module docstring says what it shows), atomically.

    Args:
        campaign: the campaign (its plant, schema and rows).
        out: the campaign folder.
        summary: ``summary.json``'s content (read only).
        results: every run, as the summary counted them.
        plot_path: the campaign's figure (None: the ideal plant's is drawn here).
        say: receives one-line notes (a run plot not drawn).

    Returns:
        The page.
    """
    figure = plot_path
    if figure is None and campaign.plant == "ideal":
        figure = _ideal_figure(summary, out / IDEAL_PLOT_FILE)
    parts = [
        f"<h1>Campaign {escape(str(summary['campaign'])[:12])}: {escape(str(summary['plan']))}"
        f" on the {escape(campaign.plant)} plant</h1>",
        f"<p>{len(results)} runs (--runs {summary['runs']}, seed {summary['seed']}); "
        "the full numbers: "
        '<a href="summary.json">summary.json</a>, the rows: <a href="runs.h5">runs.h5</a>.</p>',
    ]
    if figure is not None:
        rel = figure.relative_to(out) if figure.is_relative_to(out) else figure.name
        parts.append(f'<p><img class="figure" src="{escape(str(rel))}" alt="success"></p>')
    parts.append("<h2>Summary (success with its Wilson 95 % interval)</h2>")
    parts.append(_table(summary["cells"], "per executor and bin", "summary"))
    failed, count = _failed_rows(campaign, out, results, say)
    parts.append(f"<h2>Failed runs ({count})</h2>")
    parts.append(failed)
    if "fifty" in summary and len(summary.get("impulses", ())) > 1:
        parts.append("<h2>Impulse [N·s] where success falls to 50 %, per heading</h2>")
        parts.append(_table(summary["fifty"], "0° forward, 90° left; bound: = > <", "fifty"))
    if "sets" in summary:
        parts.append("<h2>Inside and outside the ball's window</h2>")
        parts.append(_table(summary["sets"], "per executor and set", "sets"))
    if "viable_share" in summary:
        parts.append("<h2>Viability right after the jump</h2>")
        parts.append(_table(summary["viable_share"], "share of trials still viable", "viable"))
    parts.append(f"<h2>The printed table</h2><pre>{escape(str(summary['table']))}</pre>")
    page = (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>campaign {escape(str(summary['campaign'])[:12])}</title>"
        f"<style>{_STYLE}</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n"
    )
    path = out / REPORT_FILE
    with atomic_output(path) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return path
