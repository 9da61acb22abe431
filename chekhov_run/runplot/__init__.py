"""``qcp-run plot``: a run log drawn over the plan it ran (PNG figures and an index.html).

:func:`plot_run` is the entry point (the CLI's and the campaign report's). Matplotlib is
imported only when it runs: the runtime's other modules never import this package.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["plot_run"]


def plot_run(log_path: str | Path, out_dir: str | Path, artifact: str | Path | None = None) -> Path:
    """Draw the run of ``log_path`` into ``out_dir``; return ``out_dir/index.html``.

    Writes ``phase_<system>.png`` per channel, ``timeline.png``, ``margins.png`` and
    ``index.html`` (a static page with relative links).

    Args:
        log_path: a run log (``qcp-run run ART --log LOG.h5``).
        out_dir: the folder to write (created).
        artifact: the artifact the run dispatched (default: the path the log records).

    Raises:
        chekhov_run.runplot.data.RunPlotError: the log or its artifact cannot be drawn.
    """
    from chekhov_run.runplot.render import render

    return render(log_path, out_dir, artifact)
