"""Pictures of the biped: offscreen PNG frames and a GIF, or MuJoCo's interactive viewer.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when it is *imported*, so the backend
must be chosen before: :func:`configure_gl` probes ``egl`` then ``osmesa`` in a child
process and sets ``MUJOCO_GL`` (it is a no-op when the variable is already set). Without
a working backend, run ``tools/install-gl.sh`` (Debian: libegl1, libgl1-mesa-dri,
libosmesa6).

:func:`live_viewer` shows a running plant in MuJoCo's own passive viewer (a GLFW window
on the display, not offscreen), paced to real time; ``qcp-run run --plant biped --viewer``
and :mod:`chekhov_run.testing.show` use it.

The scripted scenarios are drawn from the command line by :mod:`chekhov_run.testing.show`::

    python -m chekhov_run.testing.show --scenario step --out build/biped   # PNGs + GIF
    python -m chekhov_run.testing.show --scenario step --viewer            # needs a display
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from chekhov_run.exceptions import PlantError

if TYPE_CHECKING:
    import mujoco

    from chekhov_run.plants.biped.plant import BipedPlant

#: Offscreen backends tried, in order.
BACKENDS: tuple[str, ...] = ("egl", "osmesa")

_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string("
    '\'<mujoco><worldbody><geom type="sphere" size="1"/></worldbody></mujoco>\')\n'
    "with mujoco.Renderer(m, 16, 16) as r:\n"
    "    r.update_scene(mujoco.MjData(m))\n"
    "    assert r.render().shape == (16, 16, 3)\n"
)


@functools.cache
def probe_backend(backend: str) -> bool:
    """Whether MuJoCo can render offscreen with ``MUJOCO_GL=backend`` (in a child process).

    Args:
        backend: ``egl``, ``osmesa`` or ``glfw``.

    Returns:
        ``True`` when a 16×16 frame was rendered.
    """
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend == "osmesa":
        env.setdefault("PYOPENGL_PLATFORM", "osmesa")
    try:
        done = subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, timeout=60, check=False
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


def find_backend() -> str | None:
    """The first working offscreen backend: ``MUJOCO_GL`` if set and working, else egl, osmesa.

    Returns:
        The backend name, or ``None`` when none works.
    """
    preset = os.environ.get("MUJOCO_GL", "").strip().lower()
    candidates = ((preset,) if preset else ()) + BACKENDS
    for backend in candidates:
        if probe_backend(backend):
            return backend
    return None


def configure_gl() -> str:
    """Set ``MUJOCO_GL`` to a working offscreen backend; call before importing mujoco.

    Returns:
        The backend in force.

    Raises:
        PlantError: when no backend works, or mujoco was already imported with another.
    """
    backend = find_backend()
    if backend is None:
        raise PlantError(
            "no OpenGL backend renders offscreen (tried MUJOCO_GL=egl and osmesa); "
            "run tools/install-gl.sh to install libegl1/libosmesa6"
        )
    current = os.environ.get("MUJOCO_GL", "").strip().lower()
    if "mujoco" in sys.modules and current != backend:
        raise PlantError(
            f"mujoco was imported with MUJOCO_GL={current or 'unset'!r}; set MUJOCO_GL={backend} "
            "in the environment before starting Python"
        )
    os.environ["MUJOCO_GL"] = backend
    if backend == "osmesa":
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    return backend


#: The views ``--camera`` names, as the azimuth [deg] a derived camera looks along (MuJoCo's
#: convention: 90 looks along +y, from the robot's right; 180 along −x, from its front).
VIEW_AZIMUTH: dict[str, float] = {"side": 90.0, "front": 180.0}
#: A derived camera's elevation [deg]: a little from above, so that the floor shows.
VIEW_ELEVATION = -8.0
#: The share of the half-frame between its centre (the robot's CM) and the soles: 0.75 puts
#: the home biped's derived camera at its own ``side`` camera's 2.4 m (z_c 0.735 m, fovy 45°).
VIEW_FILL = 0.75


def tracking_camera(model: mujoco.MjModel, data: mujoco.MjData, body: int, view: str) -> object:
    """A camera that follows ``body``'s subtree CM, for a model without a camera named ``view``.

    It looks at the subtree's CM (MuJoCo's tracking camera: ``subtree_com[body]``) along the
    view's azimuth (:data:`VIEW_AZIMUTH`), from the distance at which the soles sit
    :data:`VIEW_FILL` of the half-frame below the centre::

        D = z / (VIEW_FILL · tan(fovy / 2)),

    z [m] the CM's height above the lowest point of the model's floor contacts — the CM
    height at the state in ``data`` (kinematics current), found from the model alone: no
    body is named.

    Args:
        model: the compiled model (its ``vis.global_.fovy`` [deg] is the camera's).
        data: its state, kinematics current (the run's first frame).
        body: the tracked body (the plant's base: its subtree is the robot).
        view: ``side`` or ``front``.

    Returns:
        A ``mujoco.MjvCamera`` of type tracking.
    """
    import mujoco

    if view not in VIEW_AZIMUTH:
        raise PlantError(f"camera {view!r}: the views are {', '.join(VIEW_AZIMUTH)}")
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = body
    height = float(data.subtree_com[body][2]) - _ground_height(model, data, body)
    half_fov = math.radians(float(model.vis.global_.fovy)) / 2.0
    camera.distance = max(height, 0.1) / (VIEW_FILL * math.tan(half_fov))
    camera.azimuth = VIEW_AZIMUTH[view]
    camera.elevation = VIEW_ELEVATION
    return camera


def _ground_height(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> float:
    """The height [m] of the highest plane geom below ``body``'s subtree CM (the floor), else 0."""
    import mujoco

    planes = np.flatnonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE)
    heights = [float(data.geom_xpos[g][2]) for g in planes]
    below = [h for h in heights if h < float(data.subtree_com[body][2])]
    return max(below, default=0.0)


class FrameRecorder:
    """Captures frames of a running plant at a fixed rate, offscreen.

    Use as a context manager around the simulation; frames are (height, width, 3) uint8.
    The camera is the model's own when it has one of that name (the home biped's
    ``biped.xml`` has ``side`` and ``front``), else one derived from the model that follows
    the robot (:func:`tracking_camera`: a described robot such as the Booster T1).

    Args:
        plant: the biped.
        fps: frames per simulated second.
        width: [px].
        height: [px].
        camera: ``side`` or ``front``.
    """

    def __init__(
        self,
        plant: BipedPlant,
        fps: float = 30.0,
        width: int = 480,
        height: int = 360,
        camera: str = "side",
    ) -> None:
        self.plant = plant
        self.period = 1.0 / fps
        self.width, self.height, self.camera = width, height, camera
        self.frames: list[np.ndarray] = []
        self._next = plant.time
        self._renderer: object | None = None
        self._view: object = camera  # the model's camera by name, or a derived MjvCamera

    def __enter__(self) -> FrameRecorder:
        import mujoco  # deferred: MUJOCO_GL must be set first (see configure_gl)

        model = self.plant.model
        renderer = mujoco.Renderer(model, self.height, self.width)
        # Shadows cost a second pass per frame and add nothing here.
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self._renderer = renderer
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, self.camera) < 0:
            self.plant.refresh()
            self._view = tracking_camera(
                model, self.plant.data, self.plant.index.root_body, self.camera
            )
        self.plant.observers.append(self._observe)
        self.capture()
        return self

    def __exit__(self, *exc: object) -> None:
        self.plant.observers.remove(self._observe)
        if self._renderer is not None:
            self._renderer.close()  # type: ignore[attr-defined]
            self._renderer = None

    def _observe(self, plant: BipedPlant) -> None:
        if plant.time + 1e-9 >= self._next:
            self.capture()

    def capture(self) -> np.ndarray:
        """Render the current state and keep the frame.

        Returns:
            The frame, shape (height, width, 3).
        """
        if self._renderer is None:
            raise PlantError("FrameRecorder.capture needs the recorder entered (use `with`)")
        self.plant.refresh()
        r = self._renderer
        r.update_scene(self.plant.data, camera=self._view)  # type: ignore[attr-defined]
        frame = np.array(r.render())  # type: ignore[attr-defined]
        self.frames.append(frame)
        self._next = self.plant.time + self.period
        return frame


#: Physics steps between two viewer frames (~60 Hz at the biped's 1 kHz physics).
SYNC_EVERY = 16
#: The viewer's camera on the pelvis: distance [m], azimuth [deg], elevation [deg].
VIEWER_CAMERA = (3.0, 150.0, -15.0)
#: How long the viewer's window may take to close [s].
VIEWER_CLOSE_TIMEOUT = 10.0


def check_display() -> None:
    """Refuse early when there is no display for an interactive window.

    Initialises GLFW (the viewer's windowing library) to find out whether the display
    answers; MuJoCo's viewer would otherwise exit the process with its own message.

    Raises:
        PlantError: when neither ``DISPLAY`` nor ``WAYLAND_DISPLAY`` is set, or GLFW cannot
            open the display.
    """
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise PlantError(
            "the interactive viewer needs a display (DISPLAY is unset); "
            "drop --viewer to render frames offscreen"
        )
    import glfw  # mujoco's dependency; it does not import mujoco

    reporting, glfw.ERROR_REPORTING = glfw.ERROR_REPORTING, "ignore"
    try:
        opened = glfw.init()
    finally:
        glfw.ERROR_REPORTING = reporting
    if not opened:
        shown = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        raise PlantError(
            f"the interactive viewer cannot open the display {shown!r} (GLFW failed to "
            "initialise: is the X server running?); drop --viewer to render frames offscreen"
        )


@contextlib.contextmanager
def live_viewer(plant: BipedPlant, sync_every: int = SYNC_EVERY) -> Iterator[None]:
    """Show ``plant`` in MuJoCo's passive viewer while the block runs, paced to real time.

    The window opens on entry and closes on exit; its camera follows the pelvis
    (:data:`VIEWER_CAMERA`; drag to turn it) and MuJoCo's panels are hidden (Tab and
    Shift+Tab show them). Every ``sync_every`` physics steps the
    viewer is redrawn and the simulation sleeps until the wall clock has caught up with
    the simulated time (it runs faster than real time otherwise); a slower simulation is
    not held back. Closing the window early ends the pacing; the run goes on.

    Args:
        plant: the biped; its observers get the viewer for the block's duration.
        sync_every: physics steps per redraw (default :data:`SYNC_EVERY`).

    Raises:
        PlantError: without a display (:func:`check_display`).
    """
    check_display()
    import mujoco.viewer  # the viewer draws through GLFW on the display, not MUJOCO_GL

    before = set(threading.enumerate())
    view = mujoco.viewer.launch_passive(
        plant.model, plant.data, show_left_ui=False, show_right_ui=False
    )
    # launch_passive draws in a thread of its own and does not hand it out; close() only
    # asks it to stop. Left running, it races glfw.terminate at exit (a segfault).
    drawing = [t for t in threading.enumerate() if t not in before]
    try:
        with view.lock():  # a camera that follows the robot, from the front-left
            view.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            view.cam.trackbodyid = plant.index.root_body
            view.cam.distance, view.cam.azimuth, view.cam.elevation = VIEWER_CAMERA
        wall0, sim0 = time.perf_counter(), plant.time

        def sync(p: BipedPlant) -> None:
            if p.steps % sync_every != 0 or not view.is_running():
                return
            view.sync()
            lag = (p.time - sim0) - (time.perf_counter() - wall0)
            if lag > 0:
                time.sleep(lag)

        plant.observers.append(sync)
        try:
            view.sync()
            yield
        finally:
            plant.observers.remove(sync)
    finally:
        view.close()
        for thread in drawing:
            thread.join(timeout=VIEWER_CLOSE_TIMEOUT)


def save_frames(frames: Sequence[np.ndarray], folder: Path, fps: float) -> tuple[list[Path], Path]:
    """Write ``frame_0000.png``… and ``biped.gif`` into a folder.

    Args:
        frames: images, each (height, width, 3) uint8.
        folder: created if missing.
        fps: GIF frame rate [1/s].

    Returns:
        The PNG paths and the GIF path.
    """
    import imageio.v2 as imageio

    folder.mkdir(parents=True, exist_ok=True)
    pngs = []
    for k, frame in enumerate(frames):
        path = folder / f"frame_{k:04d}.png"
        imageio.imwrite(path, frame)
        pngs.append(path)
    gif = folder / "biped.gif"
    imageio.mimsave(gif, list(frames), duration=1.0 / fps, loop=0)
    return pngs, gif
