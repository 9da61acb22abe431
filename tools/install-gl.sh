#!/bin/sh
# Make MuJoCo's offscreen rendering work: EGL (Mesa) or, failing that, OSMesa.
#
# Idempotent: when `MUJOCO_GL=egl` or `MUJOCO_GL=osmesa` already renders a frame, it
# installs nothing. Otherwise it installs the Debian packages with apt-get (as root, or
# through sudo when available) and checks again.
#   EGL:    libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri  (software rendering via llvmpipe)
#   OSMesa: libosmesa6
# Usage: tools/install-gl.sh [python]   (default: .venv/bin/python, else python3)
set -eu

PY=${1:-}
if [ -z "$PY" ]; then
    if [ -x .venv/bin/python ]; then PY=.venv/bin/python; else PY=python3; fi
fi

probe() {
    MUJOCO_GL=$1 PYOPENGL_PLATFORM=$2 "$PY" - <<'PYEOF' >/dev/null 2>&1
import mujoco
m = mujoco.MjModel.from_xml_string(
    '<mujoco><worldbody><geom type="sphere" size="1"/></worldbody></mujoco>')
with mujoco.Renderer(m, 16, 16) as r:
    r.update_scene(mujoco.MjData(m))
    assert r.render().shape == (16, 16, 3)
PYEOF
}

working() {
    if probe egl egl; then echo egl; return 0; fi
    if probe osmesa osmesa; then echo osmesa; return 0; fi
    return 1
}

if backend=$(working); then
    echo "install-gl: offscreen rendering works with MUJOCO_GL=$backend"
    exit 0
fi

if ! command -v apt-get >/dev/null 2>&1; then
    echo "install-gl: no working OpenGL backend and no apt-get; install EGL (libegl1," \
         "Mesa) or OSMesa (libosmesa6) with your package manager" >&2
    exit 1
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then SUDO=sudo; else
        echo "install-gl: need root (or sudo) to apt-get install the GL packages" >&2
        exit 1
    fi
fi
echo "install-gl: installing libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libosmesa6"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
    libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri libosmesa6

if backend=$(working); then
    echo "install-gl: offscreen rendering works with MUJOCO_GL=$backend"
    exit 0
fi
echo "install-gl: still no working backend after installing; see MuJoCo's rendering docs" >&2
exit 1
