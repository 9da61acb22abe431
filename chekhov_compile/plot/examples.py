"""The example figures of ``docs/img/``, drawn from ``plans/sway.yaml``."""

from __future__ import annotations

from pathlib import Path

from chekhov_compile.plot.initial import plot_initial_sections
from chekhov_compile.plot.tube import plot_tube


def render_examples(out_dir: Path) -> list[Path]:
    """Compile ``plans/sway.yaml`` and draw the example figures of ``docs/img/``.

    Args:
        out_dir: the directory to write into (created if missing).

    Returns:
        The files written.
    """
    import tempfile

    from chekhov_compile.artifact_writer import write_artifact
    from chekhov_compile.compiler import compile_file
    from chekhov_run import load

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plan = Path(__file__).resolve().parents[2] / "plans" / "sway.yaml"
    with tempfile.TemporaryDirectory() as tmp:
        artifact = Path(tmp) / "sway.qcp.h5"
        write_artifact(artifact, compile_file(plan))
        qcp = load(artifact)
    return [
        plot_tube(qcp, "shift_left", out_dir / "sway-shift_left-phase.png"),
        plot_initial_sections(qcp, "shift_left", out_dir / "sway-shift_left-initial.png"),
        plot_tube(qcp, "shift_back", out_dir / "sway-shift_back-3d.png", view="3d"),
    ]
