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


def test_a_model_without_the_camera_gets_one_that_follows_its_base() -> None:
    import mujoco

    from chekhov_run.exceptions import PlantError
    from chekhov_run.plants.biped.model import BipedIndex, load_model
    from chekhov_run.plants.biped.render import tracking_camera

    model = load_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    root = BipedIndex.from_model(model).root_body
    side = tracking_camera(model, data, root, "side")
    assert side.type == mujoco.mjtCamera.mjCAMERA_TRACKING  # type: ignore[attr-defined]
    assert side.trackbodyid == root  # type: ignore[attr-defined]
    assert side.azimuth == 90.0  # type: ignore[attr-defined]
    # Derived from the CM height alone, it stands where biped.xml's own side camera does.
    assert side.distance == pytest.approx(2.4, abs=0.05)  # type: ignore[attr-defined]
    assert tracking_camera(model, data, root, "front").azimuth == 180.0  # type: ignore[attr-defined]
    with pytest.raises(PlantError, match="camera 'top': the views are side, front"):
        tracking_camera(model, data, root, "top")


@pytest.mark.slow
def test_a_described_robot_is_rendered_with_its_own_meshes(
    backend: str, tmp_path: Path, sway_artifact_path: Path, menagerie_t1: Path
) -> None:
    # The T1's model has no camera: qcp-run run --robot --video derives one (its meshes lit).
    out = tmp_path / "video"
    done = subprocess.run(
        [sys.executable, "-m", "chekhov_run", "run", str(sway_artifact_path), "--plant", "biped"]
        + ["--robot", "booster_t1", "--video", str(out), "--camera", "front"],
        env=dict(os.environ, MUJOCO_GL=backend),
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    frames = sorted(out.glob("frame_*.png"))
    assert len(frames) >= 40  # 1.8 s at 25 frames per second
    frame = imageio.imread(frames[-1]).astype(float)
    height, width, _ = frame.shape
    # The robot stands in the middle third: it differs from the left edge (floor and sky
    # only) over half the height or more, and those pixels are lit (grey meshes, not black).
    middle = frame[:, width // 3 : 2 * width // 3]
    robot = np.abs(middle - frame[:, 5:6]).max(axis=2) > 50.0
    assert robot.any(axis=1).sum() > height / 2
    assert middle[robot].mean(axis=1).max() > 150.0
