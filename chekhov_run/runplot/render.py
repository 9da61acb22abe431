"""The figures of one run written out, and the page that shows them."""

from __future__ import annotations

import html
from pathlib import Path

import matplotlib.pyplot as plt

from chekhov_run.io.atomic import atomic_output
from chekhov_run.runplot.data import RunData, phase_data, read_run
from chekhov_run.runplot.figures import DPI, draw_margins, draw_phase, draw_timeline

__all__ = ["figure_names", "render"]


def figure_names(run: RunData) -> list[tuple[str, str]]:
    """Return (file name, caption) of each figure, in page order."""
    names = [
        (f"phase_{s}.png", f"{s}: the executed phase-plane trajectory") for s in run.trace.systems
    ]
    return [
        *names,
        ("timeline.png", "every event's windows and times"),
        ("margins.png", "each channel's section margin over time"),
    ]


def render(log: str | Path, out_dir: str | Path, artifact: str | Path | None = None) -> Path:
    """Write the figures and ``index.html`` of the run in ``log``; return the page's path."""
    run = read_run(log, artifact)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = {f"phase_{s}.png": draw_phase(phase_data(run, s)) for s in run.trace.systems}
    figures["timeline.png"] = draw_timeline(run)
    figures["margins.png"] = draw_margins(run)
    for name, fig in figures.items():
        with atomic_output(out / name) as tmp:
            fig.savefig(tmp, dpi=DPI, format="png")
        plt.close(fig)
    page = out / "index.html"
    text = _page(run, figure_names(run))
    with atomic_output(page) as tmp:
        tmp.write_text(text)
    return page


def _page(run: RunData, figures: list[tuple[str, str]]) -> str:
    r = run.report
    lines = [
        f"plan {r['plan_name']!r} on the {r['plant']}: {r['status'].upper()} at {r['time']:.3f} s",
    ]
    if r.get("abort"):
        ab = r["abort"]
        lines.append(f"abort at {ab['time']:.3f} s: {ab['message']}")
    if r.get("fall_time") is not None:
        lines.append(f"fell at {r['fall_time']:.3f} s")
    for t in r["retimings"]:
        lines.append(
            f"re-timed {t['event']} at {t['time']:.2f} s: {t['old']:.2f} -> {t['new']:.2f} s "
            f"({t['cause']}: {t['reason']})"
        )
    esc = html.escape
    body = "\n".join(
        f'<figure><img src="{esc(name)}" alt="{esc(caption)}"><figcaption>{esc(caption)}'
        "</figcaption></figure>"
        for name, caption in figures
    )
    return (
        '<!doctype html>\n<html><head><meta charset="utf-8">'
        f"<title>run of {esc(r['plan_name'])}</title>"
        "<style>body{font-family:sans-serif;margin:1em}img{max-width:100%}"
        "figure{margin:1em 0}pre{background:#f4f4f4;padding:.5em;white-space:pre-wrap}"
        "</style></head><body>\n"
        f"<h1>run of {esc(r['plan_name'])} ({esc(r['status'])})</h1>\n"
        f"<p>log: {esc(run.log.name)}, artifact: {esc(str(run.qcp.path))}</p>\n"
        f"<pre>{esc(chr(10).join(lines))}</pre>\n{body}\n</body></html>\n"
    )
