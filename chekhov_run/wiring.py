"""Run set-up shared by the CLI, ``make demo`` (through the CLI), the campaigns and the tests.

What a run does around the dispatcher, whatever its plant: deliver its pushes on a
legged plant (:func:`schedule_pushes`), run the recovery after an abort and fill the
report's fall fields (:func:`finish_run`), report the ball of a kick run
(:func:`write_ball_report`, :func:`describe_ball`). The plants themselves, by name, with
their presets, are :mod:`chekhov_run.plants.registry`; its names used to live here and
are re-exported (``build_plant``, ``default_config``, ``build_ball_plant``, ...).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.dispatch.records import RunReport
from chekhov_run.io.artifact import QualitativeControlPlan
from chekhov_run.io.atomic import atomic_output
from chekhov_run.io.runlog import write_json
from chekhov_run.plants.base import Legged, Plant, Push
from chekhov_run.plants.biped.support import LANDING_DEPTH, biped_origin
from chekhov_run.plants.registry import (
    KICK_EVENT,
    BallRun,
    PlantOptions,
    build,
    initial_states,
    kick_of,
    preset,
)
from chekhov_run.plants.registry import build_ball_biped as build_ball_plant

if TYPE_CHECKING:
    from chekhov_run.plants.biped.ball import BallWorld
    from chekhov_run.plants.biped.recovery import OnAbort

__all__ = [
    "KICK_EVENT",
    "LANDING_DEPTH",
    "PLANTS",
    "PUSH_DURATION",
    "BallRun",
    "PlantKind",
    "biped_origin",
    "build_ball_plant",
    "build_plant",
    "kick_of",
    "default_config",
    "describe_ball",
    "finish_run",
    "initial_states",
    "schedule_biped_pushes",
    "schedule_pushes",
    "write_ball_report",
]

#: The plants ``qcp-run run --plant`` names: exact SISO channels, or the MuJoCo biped
#: (the ball's biped is ``--plant biped --ball-arrival T``).
PlantKind = Literal["ideal", "biped"]
PLANTS: tuple[PlantKind, ...] = ("ideal", "biped")


def default_config(kind: str) -> DispatchConfig:
    """Return the dispatcher preset of plant ``kind`` (:func:`chekhov_run.plants.registry.preset`).

    Raises:
        DispatchError: an unknown plant.
    """
    return preset(kind)


def build_plant(
    kind: str,
    qcp: QualitativeControlPlan,
    seed: int | None,
    arrivals: Mapping[str, float] | None = None,
) -> tuple[Plant, dict[str, float]]:
    """Return plant ``kind`` and the plant position of each system's plan origin [m].

    :func:`chekhov_run.plants.registry.build` with the ideal plant's ``arrivals``.

    Raises:
        DispatchError: an unknown plant, arrivals for a plant without contingent scripts.
    """
    built = build(kind, qcp, seed, PlantOptions(arrivals=arrivals or {}))
    return built.plant, built.origin


def write_ball_report(path: str | Path, report: RunReport, world: BallWorld) -> None:
    """Write the run's report (JSON) with the ball's fields added at the top level.

    ``kicked``, ``ball_speed_after`` [m/s], ``ball_arrival`` (actual) [s],
    ``ball_predicted`` (the last prediction before it) [s] and the rest of
    :meth:`chekhov_run.plants.biped.ball.BallReport.to_dict`.
    """
    data = report.to_dict() | world.report().to_dict()
    with atomic_output(path) as tmp:
        write_json(tmp, data)


def describe_ball(world: BallWorld) -> str:
    """Return one line on the ball: arrival, prediction, kick."""
    r = world.report()

    def t(x: float | None, unit: str = "s") -> str:
        return "-" if x is None else f"{x:.3f} {unit}"

    accuracy = "" if r.prediction_accuracy is None else f" ± {r.prediction_accuracy * 1e3:.1f} ms"
    kick = "kicked" if r.kicked else "not kicked"
    after = ""
    if r.ball_speed_after is not None:
        after = f", {r.ball_speed_after:.2f} m/s at {r.direction_after:+.0f}° after the foot"
    return f"ball: arrived {t(r.arrival)} (predicted {t(r.predicted)}{accuracy}); {kick}{after}"


PUSH_DURATION = 0.1  # [s] of a biped push


def schedule_pushes(plant: Legged, jumps: Sequence[StateJump]) -> None:
    """Deliver CM velocity jumps on a legged plant as pushes on its base (the pelvis).

    A jump of ``dyd`` [m/s] on ``cm_x``/``cm_y`` at ``time`` becomes a horizontal force
    ``m·dyd / 0.1 s`` [N] on the base body's origin (where it is now) for 0.1 s from ``time``:
    the same impulse, spread over 0.1 s (the whole-body controller reacts meanwhile, so
    the CM velocity changes by less than ``dyd``).
    """
    base = plant.base_body
    point = plant.body_position(base)
    for j in jumps:
        force = [0.0, 0.0, 0.0]
        force["xy".index(j.system[-1])] = plant.mass * j.dyd / PUSH_DURATION
        plant.push(Push.of(force, point, PUSH_DURATION, body=base, start=j.time))


def schedule_biped_pushes(plant: Plant, jumps: Sequence[StateJump]) -> None:
    """:func:`schedule_pushes` on a plant that must be legged (the biped).

    Raises:
        TypeError: the plant has no feet to push.
    """
    if not isinstance(plant, Legged):
        raise TypeError(f"pushes need a legged plant; got {type(plant).__name__}")
    schedule_pushes(plant, jumps)


def finish_run(
    report: RunReport, plant: Plant, on_abort: OnAbort = "step", duration: float | None = None
) -> RunReport:
    """Run the recovery after an abort and fill the report's fall fields.

    After ``Dispatcher.run`` returns: on an abort, :func:`chekhov_run.plants.biped.recovery.recover`
    runs ``plant`` for ``duration`` [s] more (default 3 s) under ``on_abort``. Then
    ``fell``, ``fall_time`` (a fall during the dispatch or the recovery), ``abort_lead``
    (fall time − abort time), ``recovered`` and ``recovery`` are filled in.

    Args:
        report: the dispatcher's report.
        plant: the plant it drove, as it left it.
        on_abort: ``step``, ``stand`` or ``none``.
        duration: how long the run goes on after an abort [s]; None for 3 s.

    Returns:
        The report with those fields (a copy).
    """
    from chekhov_run.plants.biped.recovery import RECOVERY_DURATION, fall_time, recover

    recovery = None
    if report.abort is not None:
        recovery = recover(plant, RECOVERY_DURATION if duration is None else duration, on_abort)
    when = fall_time(plant)
    lead = None if when is None or report.abort is None else when - report.abort.time
    return replace(
        report,
        fell=when is not None,
        fall_time=when,
        abort_lead=lead,
        recovered=None if recovery is None else recovery.recovered,
        recovery=recovery,
    )
