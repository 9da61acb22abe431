"""Plant wiring: the plant a run asks for, its plan origin, start states, pushes, options.

The CLI (``qcp-run run``), ``make demo`` (through the CLI), the campaign and the tests
all set runs up through these functions, so a run on the biped means one thing.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from chekhov_run.core.geometry import halfplanes
from chekhov_run.dispatch.config import PRESETS, DispatchConfig
from chekhov_run.dispatch.disturbances import StateJump
from chekhov_run.dispatch.records import RunReport
from chekhov_run.exceptions import DispatchError
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan
from chekhov_run.io.atomic import atomic_output
from chekhov_run.plants.base import Plant
from chekhov_run.plants.biped.support import LANDING_DEPTH, biped_origin

if TYPE_CHECKING:
    from chekhov_run.plants.biped.ball import BallBipedPlant, BallWorld
    from chekhov_run.plants.biped.model_errors import ModelError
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
    "write_ball_report",
]

#: The plants a run can drive: exact SISO channels, or the MuJoCo biped.
PlantKind = Literal["ideal", "biped"]
PLANTS: tuple[PlantKind, ...] = ("ideal", "biped")


def default_config(kind: str) -> DispatchConfig:
    """Return the dispatcher preset of a plant: ``biped`` (target firing) on the biped, else greedy.

    On the biped a state that has just crossed into its goal hands its successor a state
    on a section's edge, which the real plant's handover does not survive.
    """
    return PRESETS["biped"] if kind == "biped" else PRESETS["greedy"]


def initial_states(
    qcp: QualitativeControlPlan, seed: int | None = None
) -> dict[str, tuple[float, float]]:
    """Return a start state per system inside its first activity's init region.

    The centre (vertex mean) of the region, or with ``seed`` a point drawn uniformly in
    it (seeded rejection sampling in its bounding box). A system whose first activity has
    no init region starts at rest at 0. A system whose first activity starts after the
    plan's start is idle until then (the ideal plant integrates it freely), so it starts
    at rest, at the region's centre position, when that is inside the region.

    Args:
        qcp: the plan.
        seed: seed of the draw; None for the centres.

    Returns:
        ``(y [m], y' [m/s])`` per system.
    """
    rng = np.random.default_rng(seed) if seed is not None else None
    first: dict[str, ActivityPlan] = {}
    for a in qcp.activities.values():
        if a.predecessor is None and a.system not in first:
            first[a.system] = a
    out: dict[str, tuple[float, float]] = {}
    for system, a in first.items():
        if a.init is None or len(a.init) < 3:
            out[system] = (0.0, 0.0)
            continue
        point = a.init.mean(axis=0)
        normals, offsets = halfplanes(a.init)
        if a.start != qcp.events[0]:
            still = np.array([point[0], 0.0])
            if np.all(normals @ still <= offsets + 1e-12):
                point = still
        elif rng is not None:
            lo, hi = a.init.min(axis=0), a.init.max(axis=0)
            for _ in range(1000):
                candidate = rng.uniform(lo, hi)
                if np.all(normals @ candidate <= offsets):
                    point = candidate
                    break
        out[system] = (float(point[0]), float(point[1]))
    return out


def build_plant(
    kind: str,
    qcp: QualitativeControlPlan,
    seed: int | None,
    arrivals: Mapping[str, float] | None = None,
) -> tuple[Plant, dict[str, float]]:
    """Return the plant and the plant position of each system's plan origin [m].

    The ideal plant has one channel per plan system, started inside the init regions
    (their centres, or a seeded draw), and plays the world of a plan with contingent
    events: each comes ``arrivals[event]`` [s] after its link's activation, or in the
    middle of the link's window when not given, predicted as the plan expects
    (:func:`chekhov_run.plants.world.scripts_for`). The biped starts standing (with a seed: joint
    offsets of 2 mrad standard deviation, seeded); CM channels are
    measured from the midpoint of the standing soles, foot channels from that foot's
    standing position (the walking plans' convention, ``docs/walking.md``).

    Raises:
        DispatchError: an unknown plant kind.
    """
    if kind == "ideal":
        from chekhov_run.plants.ideal import IdealPlant
        from chekhov_run.plants.world import scripts_for

        world = scripts_for(qcp, arrivals or {})
        return IdealPlant(initial_states(qcp, seed), contingent=world), {}
    if arrivals:
        raise DispatchError(
            "contingent arrivals are played by the ideal plant only; on the biped the "
            "ball's arrival is --ball-arrival"
        )
    if kind == "biped":
        # MuJoCo is imported only when the biped is asked for.
        from chekhov_run.plants.biped.plant import BipedConfig, BipedPlant

        config = BipedConfig(seed=seed or 0, init_noise=0.0 if seed is None else 0.002)
        plant = BipedPlant(config)
        return plant, biped_origin(plant)
    raise DispatchError(f"unknown plant {kind!r}; available: ideal, biped")


#: The event a kick plan's fast swing finishes at (``chekhov_compile.kick``).
KICK_EVENT = "kick"


def kick_of(qcp: QualitativeControlPlan) -> tuple[str, float]:
    """Return the kicking foot and where its sole meets the ball [m, plan coordinates].

    The kick is the activity on a ``<foot>_foot_x`` system finishing at :data:`KICK_EVENT`
    (``kick_K_x`` in ``plans/walk-and-kick.yaml``); the contact is its goal's centre.

    Raises:
        DispatchError: the plan has no such activity.
    """
    for a in qcp.activities.values():
        if a.finish == KICK_EVENT and a.system.endswith("_foot_x"):
            foot = a.system.split("_")[0]
            return foot, float(a.goal[:, 0].min() + a.goal[:, 0].max()) / 2
    raise DispatchError(
        f"plan {qcp.plan_name!r} has no kick: --ball-arrival needs an activity on a "
        f"<foot>_foot_x system finishing at event {KICK_EVENT!r} (qsp-compile gait --kick)"
    )


@dataclass(frozen=True)
class BallRun:
    """A biped run with the ball: the plant, its plan origin, the ball's world.

    Attributes:
        plant: the biped in the ball's scene.
        origin: the plant position of each system's plan origin [m].
        world: the ball's observer (its report after the run).
    """

    plant: BallBipedPlant
    origin: dict[str, float]
    world: BallWorld


def build_ball_plant(
    qcp: QualitativeControlPlan,
    seed: int | None,
    arrival: float,
    observation_noise: float = 0.0,
    lateral_offset: float = 0.0,
    approach: Literal["side", "ahead"] = "side",
    model_error: ModelError | None = None,
) -> BallRun:
    """Return the biped with a ball that reaches the plan's kick point at ``arrival`` [s].

    The biped is :func:`build_plant`'s (with a seed: the same joint offsets); the ball
    rolls in from the side (``chekhov_run.plants.biped.ball``) to the kick point of the plan's
    kick (:func:`kick_of`) and is reported as the plan's contingent event
    ``ball_arrives``, with its predictions.

    Args:
        qcp: the plan (a kick plan).
        seed: the biped's seed (joint offsets), None for none.
        arrival: when the ball's centre crosses the kick point's plane [s] after the start.
        observation_noise: standard deviation of the measured ball position [m].
        lateral_offset: the ball's path offset from the kick point [m].
        approach: the ball rolls in from the robot's right (``side``) or at it (``ahead``).
        model_error: the simulated robot's model error (``BipedConfig.model_error``), None
            for the nominal robot.

    Raises:
        DispatchError: the plan has no kick.
        PlantError: a bad arrival or noise.
    """
    from chekhov_run.plants.biped.ball import BallBipedPlant, BallConfig, build_scene, kick_point_of
    from chekhov_run.plants.biped.plant import BipedConfig

    foot, contact = kick_of(qcp)
    ball = BallConfig(
        arrival=arrival,
        kick_point=kick_point_of(foot, contact),
        lateral_offset=lateral_offset,
        observation_noise=observation_noise,
        seed=seed or 0,
        approach=approach,
    )
    scene = build_scene(ball, kick_foot=foot)
    config = BipedConfig(
        seed=seed or 0, init_noise=0.0 if seed is None else 0.002, model_error=model_error
    )
    plant = BallBipedPlant(scene, config)
    return BallRun(plant, biped_origin(plant), plant.world)


def write_ball_report(path: str | Path, report: RunReport, world: BallWorld) -> None:
    """Write the run's report (JSON) with the ball's fields added at the top level.

    ``kicked``, ``ball_speed_after`` [m/s], ``ball_arrival`` (actual) [s],
    ``ball_predicted`` (the last prediction before it) [s] and the rest of
    :meth:`chekhov_run.plants.biped.ball.BallReport.to_dict`.
    """
    data = report.to_dict() | world.report().to_dict()
    text = json.dumps(data, indent=2) + "\n"
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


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


def schedule_biped_pushes(plant: Plant, jumps: Sequence[StateJump]) -> None:
    """Deliver CM velocity jumps on the biped as pelvis pushes.

    A jump of ``dyd`` [m/s] on ``cm_x``/``cm_y`` at ``time`` becomes a horizontal force
    ``m·dyd / 0.1 s`` [N] on the pelvis origin for 0.1 s from ``time``: the same impulse,
    spread over 0.1 s (the whole-body controller reacts meanwhile, so the CM velocity
    changes by less than ``dyd``).
    """
    from chekhov_run.plants.base import Push
    from chekhov_run.plants.biped.plant import BipedPlant

    assert isinstance(plant, BipedPlant)
    pelvis = plant.data.xpos[plant.model.body("pelvis").id].copy()
    for j in jumps:
        force = [0.0, 0.0, 0.0]
        force["xy".index(j.system[-1])] = plant.index.mass * j.dyd / PUSH_DURATION
        plant.push(Push.of(force, pelvis, PUSH_DURATION, start=j.time))


def finish_run(
    report: RunReport, plant: Plant, on_abort: OnAbort = "stand", duration: float | None = None
) -> RunReport:
    """Run the recovery after an abort and fill the report's fall fields.

    After ``Dispatcher.run`` returns: on an abort, :func:`chekhov_run.plants.biped.recovery.recover`
    runs ``plant`` for ``duration`` [s] more (default 3 s) under ``on_abort``. Then
    ``fell``, ``fall_time`` (a fall during the dispatch or the recovery), ``abort_lead``
    (fall time − abort time), ``recovered`` and ``recovery`` are filled in.

    Args:
        report: the dispatcher's report.
        plant: the plant it drove, as it left it.
        on_abort: ``stand`` or ``none``.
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
