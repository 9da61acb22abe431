"""``tools/make_gif.py``: the README's GIFs, frames thinned and scaled, a kick plan's ball."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
from conftest import CompiledPlans
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def make_gif() -> object:
    spec = importlib.util.spec_from_file_location("make_gif", ROOT / "tools" / "make_gif.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_other_frame_at_half_size_plays_at_the_simulated_speed(
    make_gif: object, tmp_path: Path
) -> None:
    frames = []
    for k in range(6):  # 6 frames of 40 x 30, each a different grey
        path = tmp_path / f"frame_{k:04d}.png"
        imageio.imwrite(path, np.full((30, 40, 3), 40 * k, dtype=np.uint8))
        frames.append(path)
    out = tmp_path / "media" / "run.gif"
    assert make_gif.write_gif(frames, out, every=2, scale=0.5) == 3  # type: ignore[attr-defined]
    with Image.open(out) as gif:
        assert gif.n_frames == 3
        assert gif.size == (20, 15)
        assert gif.info["duration"] == 80  # [ms]: 2 frames of 25 per simulated second
        greys = []
        for k in range(3):
            gif.seek(k)
            greys.append(int(np.asarray(gif.convert("RGB"))[0, 0, 0]))
    assert greys == pytest.approx([0, 80, 160], abs=2)  # frames 0, 2 and 4


def test_a_kick_plan_gets_the_ball_mid_window_and_a_walk_none(
    make_gif: object, compiled_plans: CompiledPlans
) -> None:
    kick = compiled_plans.artifact("walk-and-kick")
    assert make_gif.ball_arrival(kick) == pytest.approx(2.8)  # type: ignore[attr-defined]
    assert make_gif.ball_arrival(compiled_plans.artifact("sway")) is None  # type: ignore[attr-defined]
