"""Offscreen rendering of the biped to PNG frames and a GIF (skips without OpenGL)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

from chekhov_run.plants.biped.render import find_backend

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def backend() -> str:
    found = find_backend()
    if found is None:
        pytest.skip(
            "no OpenGL backend renders offscreen (MUJOCO_GL=egl, osmesa); run tools/install-gl.sh"
        )
    return found


@pytest.mark.slow
def test_renders_a_standing_biped_to_pngs_and_a_gif(backend: str, tmp_path: Path) -> None:
    # MuJoCo reads MUJOCO_GL at import, so render in a child process with it set.
    env = dict(os.environ, MUJOCO_GL=backend)
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "chekhov_run.testing.show",
            "--scenario",
            "stand",
            "--duration",
            "0.4",
            "--fps",
            "10",
            "--width",
            "160",
            "--height",
            "120",
            "--out",
            str(tmp_path),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    pngs = sorted(tmp_path.glob("frame_*.png"))
    assert len(pngs) == 5  # t = 0, 0.1, …, 0.4 [s]
    frame = imageio.imread(pngs[-1])
    assert frame.shape == (120, 160, 3)
    assert frame.std() > 10.0, "blank frame"
    # The robot stands in the middle of the side view: the centre column differs from
    # the image's left edge (floor and sky only).
    assert np.abs(frame[:, 80].astype(float) - frame[:, 5].astype(float)).max() > 50.0
    gif = imageio.mimread(tmp_path / "biped.gif")
    assert len(gif) == 5
    assert f"5 frames in {tmp_path}" in done.stdout


def test_render_without_gl_says_how_to_fix_it(tmp_path: Path) -> None:
    env = dict(os.environ, MUJOCO_GL="nosuchbackend")
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            "import chekhov_run.plants.biped.render as r; r.BACKENDS = (); "
            "import chekhov_run.testing.show as show; "
            f"raise SystemExit(show.main(['--out', {str(tmp_path)!r}]))",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 1
    assert done.stderr.strip() == (
        "error: no OpenGL backend renders offscreen (tried MUJOCO_GL=egl and osmesa); "
        "run tools/install-gl.sh to install libegl1/libosmesa6"
    )


def test_viewer_without_a_display_says_so() -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run(
        [sys.executable, "-m", "chekhov_run.testing.show", "--viewer"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 1
    assert done.stderr.strip() == (
        "error: the interactive viewer needs a display (DISPLAY is unset); "
        "drop --viewer to render frames offscreen"
    )
