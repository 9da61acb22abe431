r"""A plan's run on the MuJoCo biped as a small GIF for the README, reproducibly.

The plan is compiled (``qsp-compile``) and run with ``qcp-run run --plant biped --video``
(the project's own offscreen renderer: ``chekhov_run.plants.biped.render``), both in child
processes, into a temporary folder; every ``--every``-th frame is then scaled by
``--scale`` and written as a looping GIF played at the simulated speed (Pillow, which
imageio already brings). A kick plan (a contingent link ``start ⇒ ball_arrives``,
``qsp-compile gait --kick``) is run with the ball (``--ball-arrival``, by default the middle
of the link's window). A run that does not succeed writes no GIF (exit 1)::

    python tools/make_gif.py plans/t1-walk-10-steps.yaml --robot booster_t1 \
        -o docs/media/t1-walk-10-steps.gif
    python tools/make_gif.py plans/t1-walk-and-kick.yaml --robot booster_t1 \
        -o docs/media/t1-walk-and-kick.gif          # the ball's arrival: mid-window

``make gifs`` makes the README's GIFs of the T1 this way.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

#: Frames per simulated second of ``qcp-run run --video`` (``chekhov_run.cli.VIDEO_FPS``).
VIDEO_FPS = 25.0


def ball_arrival(artifact: Path) -> float | None:
    """The middle of a kick plan's ``ball_arrives`` window [s], ``None`` for another plan."""
    from chekhov_campaign.kick import BALL_EVENT
    from chekhov_run import load

    qcp = load(artifact)
    for link in qcp.contingent:
        if link.to_event == BALL_EVENT and link.from_event == qcp.events[0]:
            return round((float(link.lo) + float(link.hi)) / 2.0, 3)
    return None


def write_gif(frames: Sequence[Path], out: Path, every: int, scale: float) -> int:
    """Write every ``every``-th PNG frame, scaled, as a GIF played at the simulated speed.

    Args:
        frames: the run's PNGs in time order, :data:`VIDEO_FPS` per simulated second.
        out: the GIF.
        every: keep one frame in ``every``.
        scale: the size's factor (0.5: half the width and height).

    Returns:
        The number of frames written.
    """
    from PIL import Image

    kept = list(frames)[::every]
    images = []
    for path in kept:
        with Image.open(path) as image:
            size = (round(image.width * scale), round(image.height * scale))
            small = image.convert("RGB").resize(size, Image.Resampling.LANCZOS)
        images.append(small.quantize(colors=128, method=Image.Quantize.MEDIANCUT))
    out.parent.mkdir(parents=True, exist_ok=True)
    duration = round(1000.0 * every / VIDEO_FPS)  # [ms] per frame
    images[0].save(
        out, save_all=True, append_images=images[1:], duration=duration, loop=0, optimize=True
    )
    return len(images)


def main(argv: Sequence[str] | None = None) -> int:
    """Compile, run with ``--video``, write the GIF; the exit code (0, or 1 with a message)."""
    parser = argparse.ArgumentParser(prog="python tools/make_gif.py", description=__doc__)
    parser.add_argument("plan", type=Path, help="a plan (YAML), e.g. plans/t1-walk-10-steps.yaml")
    parser.add_argument("-o", "--out", type=Path, required=True, help="the GIF to write")
    parser.add_argument("--robot", help="qcp-run run --robot (a name or a description file)")
    parser.add_argument("--camera", default="side", choices=("side", "front"))
    parser.add_argument("--ball-arrival", type=float, help="[s] (a kick plan; default: mid-window)")
    parser.add_argument("--every", type=int, default=2, help="keep one frame in EVERY")
    parser.add_argument("--scale", type=float, default=0.5, help="size factor of the frames")
    args = parser.parse_args(argv)
    if args.every < 1 or not 0.0 < args.scale <= 1.0:
        parser.error("--every must be >= 1 and --scale in (0, 1]")
    with tempfile.TemporaryDirectory(prefix="chekhov-gif-") as tmp:
        artifact = Path(tmp) / "plan.qcp.h5"
        compile_ = [sys.executable, "-m", "chekhov_compile", str(args.plan), "-o", str(artifact)]
        if subprocess.run(compile_, check=False).returncode != 0:
            print(f"error: {args.plan} did not compile", file=sys.stderr)
            return 1
        video = Path(tmp) / "video"
        run = [sys.executable, "-m", "chekhov_run", "run", str(artifact), "--plant", "biped"]
        run += ["--video", str(video), "--camera", args.camera]
        if args.robot is not None:
            run += ["--robot", args.robot]
        arrival = args.ball_arrival if args.ball_arrival is not None else ball_arrival(artifact)
        if arrival is not None:
            run += ["--ball-arrival", str(arrival)]
        print("$ " + " ".join(run[1:]).replace(tmp, "TMP"), flush=True)
        if subprocess.run(run, check=False).returncode != 0:
            print(f"error: the run of {args.plan} did not succeed: no GIF", file=sys.stderr)
            return 1
        count = write_gif(sorted(video.glob("frame_*.png")), args.out, args.every, args.scale)
    size = args.out.stat().st_size / 1e6
    print(f"{args.out}: {count} frames, {size:.2f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
