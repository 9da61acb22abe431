"""The dispatcher's options: presets, validation, the early-firing margin they imply."""

from __future__ import annotations

import math

import pytest

from chekhov_run.dispatch.config import PRESETS, DispatchConfig
from chekhov_run.exceptions import DispatchError
from chekhov_run.wiring import default_config


def test_greedy_fires_within_the_tolerance_and_target_never_early() -> None:
    assert DispatchConfig().early_margin == -1e-7
    assert DispatchConfig(fire="target").early_margin == math.inf


def test_presets_differ_in_what_their_names_say() -> None:
    assert PRESETS["greedy"] == DispatchConfig()
    assert PRESETS["target"] == DispatchConfig(fire="target")
    assert PRESETS["biped"] == DispatchConfig(fire="target", terminal_margin=0.002, edge_ticks=2)
    assert PRESETS["paper"].retime is False
    assert PRESETS["target"].but(retime=False) == DispatchConfig(fire="target", retime=False)


def test_the_biped_fires_at_the_target_and_the_ideal_plant_greedily() -> None:
    assert default_config("biped").fire == "target"
    assert default_config("ideal").fire == "greedy"


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"fire": "soon"}, "fire must be 'greedy' or 'target'; got 'soon'"),
        ({"resolve": "never"}, "resolve must be 'on_exit' or 'every_tick'; got 'never'"),
        ({"tolerance": -1.0}, "tolerance must be finite and >= 0; got -1.0"),
        ({"aim_margin": math.nan}, "aim_margin must be finite and >= 0; got nan"),
    ],
)
def test_invalid_options_are_refused_by_name(changes: dict[str, object], message: str) -> None:
    with pytest.raises(DispatchError) as info:
        DispatchConfig(**changes)  # type: ignore[arg-type]
    assert str(info.value) == message
