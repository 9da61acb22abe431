"""``qcp-run run --viewer``: MuJoCo's passive viewer on a virtual X display (Xvfb).

The slow test needs Debian's ``xvfb`` (Xvfb), ``x11-apps`` (xwd: the screenshot) and
``x11-utils`` (xwininfo: the window list) and skips without them; the viewer draws with
GLFW (bundled with the ``glfw`` wheel) on Mesa's GLX (``libgl1-mesa-dri``).
"""

from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

TOOLS = {"Xvfb": "xvfb", "xwd": "x11-apps", "xwininfo": "x11-utils"}


def _qcp_run(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "chekhov_run", "run", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_viewer_needs_the_biped(sway_artifact_path: Path) -> None:
    env = dict(os.environ, DISPLAY=":0")
    done = _qcp_run(str(sway_artifact_path), "--viewer", env=env)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip() == "error: --viewer needs --plant biped"


def test_viewer_needs_a_display(sway_artifact_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = _qcp_run(str(sway_artifact_path), "--plant", "biped", "--viewer", env=env)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "needs a display (DISPLAY is unset)" in lines[0], done.stderr


def test_viewer_needs_a_display_that_answers(sway_artifact_path: Path, tmp_path: Path) -> None:
    env = dict(os.environ, DISPLAY=":9876", XAUTHORITY=str(tmp_path / "none"))  # no server
    done = _qcp_run(str(sway_artifact_path), "--plant", "biped", "--viewer", env=env)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot open the display ':9876'" in lines[0], done.stderr


def _read_xwd(data: bytes) -> np.ndarray:
    """The pixels of an ``xwd`` dump (ZPixmap, 24 or 32 bits per pixel) as (h, w, 3) RGB."""
    header = struct.unpack(">25I", data[:100])
    header_size, width, height = header[0], header[4], header[5]
    byte_order, bits_per_pixel, bytes_per_line, ncolors = (
        header[7],
        header[11],
        header[12],
        header[19],
    )
    assert bits_per_pixel in (24, 32), header
    start = header_size + 12 * ncolors  # the colour map follows the header
    rows = np.frombuffer(data, np.uint8, bytes_per_line * height, start)
    k = bits_per_pixel // 8
    pixels = rows.reshape(height, bytes_per_line)[:, : width * k].reshape(height, width, k)
    return pixels[:, :, [2, 1, 0]] if byte_order == 0 else pixels[:, :, k - 3 :]


def _mujoco_windows(display: str) -> list[tuple[int, int, int, int]]:
    """The MuJoCo windows on the display: (width, height, x, y) [px]."""
    tree = subprocess.run(
        ["xwininfo", "-root", "-tree", "-display", display],
        capture_output=True,
        text=True,
        timeout=10,
        check=True,
    ).stdout
    found = re.findall(r'"MuJoCo[^"]*".*?\s(\d+)x(\d+)\+(-?\d+)\+(-?\d+)', tree)
    return [tuple(int(v) for v in match) for match in found]  # type: ignore[misc]


@pytest.fixture
def xvfb() -> Iterator[str]:
    """A virtual X display (1024×768, 24 bit) of its own; its name, e.g. ``:3``."""
    missing = [f"{tool} (Debian: {pkg})" for tool, pkg in TOOLS.items() if not shutil.which(tool)]
    if missing:
        pytest.skip("the viewer test needs " + ", ".join(missing))
    read, write = os.pipe()
    server = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        pass_fds=(write,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    with os.fdopen(read) as chosen:
        number = chosen.readline().strip()  # Xvfb writes it once it accepts clients
    if not number:
        server.kill()
        pytest.skip("Xvfb did not start")
    try:
        yield f":{number}"
    finally:
        server.terminate()
        server.wait(timeout=10)


@pytest.mark.slow
@pytest.mark.render
def test_viewer_shows_the_biped_and_closes(
    xvfb: str, sway_artifact_path: Path, tmp_path: Path
) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "WAYLAND_DISPLAY")}
    env["DISPLAY"] = xvfb
    run = subprocess.Popen(
        [sys.executable, "-m", "chekhov_run", "run", str(sway_artifact_path)]
        + ["--plant", "biped", "--viewer"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    shots: list[np.ndarray] = []  # the window's pixels while it is open
    try:
        deadline = time.monotonic() + 30.0
        windows: list[tuple[int, int, int, int]] = []
        while not windows and run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
            windows = _mujoco_windows(xvfb)
        assert len(windows) == 1, f"no MuJoCo window on {xvfb} (exit code {run.poll()})"
        width, height, x, y = windows[0]
        # The window shows LOADING… first, then the robot, live: shoot until the run ends.
        while run.poll() is None:
            shot = subprocess.run(
                ["xwd", "-root", "-silent", "-display", xvfb], capture_output=True, timeout=10
            )
            if shot.returncode == 0:
                screen = _read_xwd(shot.stdout)
                assert screen.shape == (768, 1024, 3)
                shots.append(screen[y : y + height, x : x + width].astype(int))
            time.sleep(0.2)
        out, err = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    assert run.returncode == 0, err  # a success; 139 would be a crash on closing the window
    assert "SUCCEEDED" in out
    assert _mujoco_windows(xvfb) == [], "the viewer's window outlived the run"
    robot = [shot for shot in shots if _robot_seen(shot)]
    for k, shot in enumerate(shots):  # to look at on failure
        imageio.imwrite(tmp_path / f"viewer_{k:02d}.png", shot.astype(np.uint8))
    assert robot, f"no robot in any of {len(shots)} screenshots (in {tmp_path})"
    window = robot[0]
    assert window.std() > 10.0, "the window is blank"
    middle, edges = _dark_fractions(window)
    assert middle > 0.03, f"no robot in the middle of the window: {middle:.3f} dark"
    assert edges < 0.005, f"dark edges (a black window?): {edges:.3f} dark"
    # Live, not a still: the sway moves the robot (and the camera following it).
    moved = max(float((np.abs(shot - window).max(axis=2) > 30).mean()) for shot in robot)
    assert moved > 0.01, f"the picture did not change while the robot swayed ({moved:.4f})"


def _dark_fractions(window: np.ndarray) -> tuple[float, float]:
    """How much of the window's middle and of its edges is dark (max channel < 80).

    The torso (rgba 0.45 0.5 0.65, lit from above) is darker than the floor's checker and
    the sky: with the viewer's camera on the pelvis it is in the middle of the window, not
    in its left and right fifths or its top tenth (where it is in the first frame or two,
    drawn with MuJoCo's default camera before ours is set).
    """
    height, width = window.shape[:2]
    dark = window.max(axis=2) < 80
    middle = dark[height // 5 : 4 * height // 5, 2 * width // 5 : 3 * width // 5]
    edges = np.concatenate(
        [
            dark[:, : width // 5].ravel(),
            dark[:, -(width // 5) :].ravel(),
            dark[: height // 10].ravel(),
        ]
    )
    return float(middle.mean()), float(edges.mean())


def _robot_seen(window: np.ndarray) -> bool:
    middle, edges = _dark_fractions(window)
    return middle > 0.03 and edges < 0.005
