"""The biped's scripted scenarios (sway, step, stand) as PNG frames and a GIF, or in a viewer.

Command line::

    python -m chekhov_run.testing.show --scenario step --out build/biped   # PNGs + GIF
    python -m chekhov_run.testing.show --scenario step --viewer            # needs a display
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from chekhov_run.exceptions import PlantError
from chekhov_run.plants.biped.render import (
    FrameRecorder,
    configure_gl,
    live_viewer,
    save_frames,
)

if TYPE_CHECKING:  # MuJoCo is imported after configure_gl has chosen its backend
    from chekhov_run.plants.biped.plant import BipedPlant


def _run_scenario(plant: BipedPlant, name: str, duration: float) -> None:
    from chekhov_run.testing import scenarios

    if name == "step":
        scenarios.step(plant)
    elif name == "sway":
        scenarios.sway(plant, "left", duration)
    else:
        plant.advance(duration)


def _viewer(scenario: str, duration: float) -> None:
    from chekhov_run.plants.biped.plant import BipedPlant

    plant = BipedPlant()
    with live_viewer(plant):
        _run_scenario(plant, scenario, duration)


def main(argv: Sequence[str] | None = None) -> int:
    """Render a scenario to PNG frames and a GIF, or show it in the interactive viewer.

    Args:
        argv: command-line arguments (``sys.argv[1:]`` by default).

    Returns:
        The exit code.
    """
    parser = argparse.ArgumentParser(prog="python -m chekhov_run.testing.show")
    parser.add_argument("--scenario", choices=("step", "sway", "stand"), default="step")
    parser.add_argument("--duration", type=float, default=2.0, help="[s] (sway, stand)")
    parser.add_argument("--out", type=Path, default=Path("build/biped"))
    parser.add_argument("--fps", type=float, default=25.0)
    parser.add_argument("--width", type=int, default=480)
    parser.add_argument("--height", type=int, default=360)
    parser.add_argument("--camera", default="side", choices=("side", "front"))
    parser.add_argument("--viewer", action="store_true", help="interactive (needs a display)")
    args = parser.parse_args(argv)
    if args.viewer:
        try:
            _viewer(args.scenario, args.duration)  # refuses without a display
        except PlantError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        return 0
    try:
        configure_gl()
    except PlantError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    from chekhov_run.plants.biped.plant import BipedPlant

    plant = BipedPlant()
    with FrameRecorder(plant, args.fps, args.width, args.height, args.camera) as rec:
        _run_scenario(plant, args.scenario, args.duration)
    pngs, gif = save_frames(rec.frames, args.out, args.fps)
    print(f"{len(pngs)} frames in {args.out}/frame_*.png, animation {gif}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
