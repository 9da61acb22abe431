"""The plants by name: each one's construction and its dispatcher preset.

========  =====================================================  ==========
name      plant                                                  preset
========  =====================================================  ==========
ideal     exact SISO channels (:class:`~.ideal.IdealPlant`)      ``greedy``
biped     the MuJoCo biped (:class:`~.biped.plant.BipedPlant`)    ``biped``
ball      the biped with a rolling ball (a kick plan's world)    ``biped``
========  =====================================================  ==========

``build(name, qcp, seed, options)`` returns the plant and the plant position of each plan
system's origin; :func:`preset` the dispatcher options a run on it starts from. The
CLI (``qcp-run run --plant``, ``--ball-arrival`` for ``ball``), ``make demo`` (through
the CLI), the campaigns and the tests all build their plants here, so a run on the biped
means one thing. MuJoCo is imported only when a biped is built.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Literal

import numpy as np

from chekhov_run.core.geometry import halfplanes
from chekhov_run.dispatch.config import PRESETS, DispatchConfig
from chekhov_run.exceptions import DispatchError
from chekhov_run.io.artifact import ActivityPlan, QualitativeControlPlan
from chekhov_run.plants.base import Plant
from chekhov_run.plants.biped.support import biped_origin

if TYPE_CHECKING:
    from chekhov_run.plants.biped.ball import BallBipedPlant, BallWorld
    from chekhov_run.plants.biped.config import BipedConfig
    from chekhov_run.plants.biped.model_errors import ModelError
    from chekhov_run.plants.biped.plant import BipedPlant
    from chekhov_run.plants.biped.robot import Robot

__all__ = [
    "KICK_EVENT",
    "PLANTS",
    "BallRun",
    "BuiltPlant",
    "PlantEntry",
    "PlantOptions",
    "build",
    "build_ball_biped",
    "build_biped",
    "build_ideal",
    "load_described",
    "planned_cm_height",
    "entry",
    "initial_states",
    "kick_height_of",
    "kick_of",
    "preset",
]

#: The event a kick plan's fast swing finishes at (``chekhov_compile.kick``).
KICK_EVENT = "kick"
#: τ [s] of a described robot's CM offset estimate (``BipedConfig.cm_offset_estimate``):
#: the T1 aborts under an unseen trunk CM offset the home biped walks through
#: (docs/robots.md, "The CM offset"); the home biped keeps 0, its behaviour unchanged.
DESCRIBED_CM_OFFSET_ESTIMATE = 1.0


@dataclass(frozen=True)
class PlantOptions:
    """What a run may ask of its plant beyond the plan and the seed; each plant takes some.

    Attributes:
        arrivals: ``ideal``: when each contingent event comes after its link's
            activation [s], by event name (default: the middle of the link's window).
        ball_arrival: ``ball`` (required): when the ball's centre crosses the kick point's
            plane [s] after the start.
        observation_noise: ``ball``: standard deviation of the measured ball position [m].
        lateral_offset: ``ball``: the ball's path offset from the kick point [m].
        approach: ``ball``: the ball rolls in from the robot's right (``side``) or at it
            (``ahead``).
        model_error: ``biped``, ``ball``: the simulated robot's model error, None for the
            nominal robot.
        robot: ``biped``, ``ball``: the robot, a shipped description's name (``biped``,
            ``booster_t1``) or a description file (``docs/robots.md``); None for the home
            biped as it always was (``biped.xml``, its own index).
    """

    arrivals: Mapping[str, float] = field(default_factory=dict)
    ball_arrival: float | None = None  # [s]
    observation_noise: float = 0.0  # [m]
    lateral_offset: float = 0.0  # [m]
    approach: Literal["side", "ahead"] = "side"
    model_error: ModelError | None = None
    robot: str | None = None

    def given(self) -> tuple[str, ...]:
        """The names of the options that differ from their defaults."""
        default = PlantOptions()
        return tuple(
            f.name for f in fields(self) if getattr(self, f.name) != getattr(default, f.name)
        )


@dataclass(frozen=True)
class BuiltPlant:
    """A plant built for a run.

    Attributes:
        plant: the plant.
        origin: the plant position of each system's plan origin [m] (empty: 0).
        world: the ball's observer of a ``ball`` plant (its report after the run), else None.
    """

    plant: Plant
    origin: dict[str, float]
    world: BallWorld | None = None


@dataclass(frozen=True)
class PlantEntry:
    """One plant of the registry.

    Attributes:
        name: its name (``--plant``).
        description: one line on it.
        preset: the name of its dispatcher preset in
            :data:`~chekhov_run.dispatch.config.PRESETS`.
        options: the :class:`PlantOptions` fields it takes.
        construct: builds it from the plan, the seed and the options.
    """

    name: str
    description: str
    preset: str
    options: tuple[str, ...]
    construct: Callable[[QualitativeControlPlan, int | None, PlantOptions], BuiltPlant]

    @property
    def config(self) -> DispatchConfig:
        """The dispatcher preset a run on this plant starts from."""
        return PRESETS[self.preset]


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


def build_ideal(
    qcp: QualitativeControlPlan, seed: int | None, arrivals: Mapping[str, float] | None = None
) -> BuiltPlant:
    """Return the ideal plant: one channel per plan system, started inside the init regions.

    The start states are :func:`initial_states` (the centres, or a seeded draw). It
    plays the world of a plan with contingent events: each comes ``arrivals[event]``
    [s] after its link's activation, or in the middle of the link's window when not
    given, predicted as the plan expects (:func:`chekhov_run.plants.world.scripts_for`).
    The plan origin is 0.
    """
    from chekhov_run.plants.ideal import IdealPlant
    from chekhov_run.plants.world import scripts_for

    world = scripts_for(qcp, arrivals or {})
    return BuiltPlant(IdealPlant(initial_states(qcp, seed), contingent=world), {})


def _biped_config(
    seed: int | None,
    model_error: ModelError | None = None,
    cm_height: float | None = None,
    trunk_lean: float = 0.0,
    cm_offset_estimate: float = 0.0,
) -> BipedConfig:
    """The biped's settings of a run: with a seed, joint offsets of 2 mrad std (seeded).

    A described robot adds its walking height (:func:`planned_cm_height`), its trunk
    lean (``Robot.trunk_lean``) and the CM offset estimate
    (:data:`DESCRIBED_CM_OFFSET_ESTIMATE`); the home biped's are the defaults.
    """
    from chekhov_run.plants.biped.config import BipedConfig

    return BipedConfig(
        seed=seed or 0,
        init_noise=0.0 if seed is None else 0.002,
        model_error=model_error,
        cm_height=cm_height,
        trunk_lean=trunk_lean,
        cm_offset_estimate=cm_offset_estimate,
    )


def planned_cm_height(qcp: QualitativeControlPlan, robot: Robot) -> float | None:
    """Return the CM height a described robot walks a plan at [m], None for its stance's.

    A walking plan's CM channels are the LIPM, ``kp = −g / z`` (``chekhov_compile.gait``):
    ``z = −g / kp`` of its first ``cm_`` activity with ``kp < 0``, when that is below the
    robot's stance CM height (``qsp-compile gait --robot`` plans a robot whose straight
    legs at stance cannot step lower). None when the plan has no such activity or plans
    at or above the stance (a plan made for another robot: the robot stands as it is).
    """
    gains = [a.kp for a in qcp.activities.values() if a.system.startswith("cm_") and a.kp < 0]
    if not gains:
        return None
    gravity = float(np.linalg.norm(robot.model.opt.gravity))
    height = -gravity / gains[0]
    return height if height < robot.cm_height else None


@functools.lru_cache(maxsize=4)
def load_described(robot: str) -> Robot:
    """Return the described robot ``robot`` (a shipped name or a description file), loaded once.

    A process loads each robot once (a campaign builds a plant per run); the plant copies
    the model before a model error perturbs it.

    Raises:
        RobotDescriptionError: a name no shipped description has, or a bad description (at
            its key and line).
    """
    from chekhov_run.plants.biped.loading import load_robot  # pydantic, MjSpec: only here

    return load_robot(robot)


def build_biped(
    qcp: QualitativeControlPlan,
    seed: int | None,
    model_error: ModelError | None = None,
    robot: str | None = None,
) -> tuple[BipedPlant, dict[str, float]]:
    """Return the biped, standing, and the plant position of each system's plan origin [m].

    ``robot``: a described robot (:func:`load_described`), None for the home biped.
    With a seed: joint offsets of 2 mrad standard deviation, seeded. CM channels are
    measured from the midpoint of the standing soles, foot channels from that foot's
    standing position (the walking plans' convention, ``docs/walking.md``:
    :func:`~chekhov_run.plants.biped.support.biped_origin`).

    Raises:
        DispatchError: the plan waits for the world's events (only a kick plan's ball is
            simulated on the biped: the ``ball`` plant).
    """
    if qcp.contingent:
        events = ", ".join(link.to_event for link in qcp.contingent)
        raise DispatchError(
            f"plan {qcp.plan_name!r} waits for the world's event(s) {events}; on the "
            "biped only a kick plan's ball is simulated: pass --ball-arrival T"
        )
    # MuJoCo is imported only when the biped is asked for.
    from chekhov_run.plants.biped.plant import BipedPlant

    described = None if robot is None else load_described(robot)
    plant = BipedPlant(_run_config(qcp, seed, model_error, described), robot=described)
    return plant, biped_origin(plant)


def _run_config(
    qcp: QualitativeControlPlan,
    seed: int | None,
    model_error: ModelError | None,
    described: Robot | None,
) -> BipedConfig:
    """The biped's settings of a run of ``qcp``: the home biped's, or a described robot's."""
    if described is None:
        return _biped_config(seed, model_error)
    height = planned_cm_height(qcp, described)
    return _biped_config(
        seed, model_error, height, described.trunk_lean, DESCRIBED_CM_OFFSET_ESTIMATE
    )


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


def kick_height_of(qcp: QualitativeControlPlan, foot: str) -> float:
    """Return the kicking sole's height above the floor at the kick [m, plan coordinates].

    The goal's centre of the activity on ``<foot>_foot_z`` finishing at :data:`KICK_EVENT`
    (``carry_K`` in ``plans/walk-and-kick.yaml``: the swing height).

    Raises:
        DispatchError: the plan has no such activity.
    """
    for a in qcp.activities.values():
        if a.finish == KICK_EVENT and a.system == f"{foot}_foot_z":
            return float(a.goal[:, 0].min() + a.goal[:, 0].max()) / 2
    raise DispatchError(
        f"plan {qcp.plan_name!r} has no height for its kick: --ball-arrival needs an "
        f"activity on {foot}_foot_z finishing at event {KICK_EVENT!r} (qsp-compile gait --kick)"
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


def build_ball_biped(
    qcp: QualitativeControlPlan,
    seed: int | None,
    arrival: float,
    observation_noise: float = 0.0,
    lateral_offset: float = 0.0,
    approach: Literal["side", "ahead"] = "side",
    model_error: ModelError | None = None,
    robot: str | None = None,
) -> BallRun:
    """Return the biped with a ball that reaches the plan's kick point at ``arrival`` [s].

    The biped is :func:`build_biped`'s (with a seed: the same joint offsets; a described
    robot with its settings); the ball rolls in from the side
    (``chekhov_run.plants.biped.ball``) to the kick point of the plan's kick (:func:`kick_of`,
    the sole :func:`kick_height_of` up: ``ball.kick_point_of``), collides with every
    collision geom of the robot, and is reported as the plan's contingent event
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
        robot: a described robot (:func:`load_described`), None for the home biped.

    Raises:
        DispatchError: the plan has no kick.
        PlantError: a bad arrival or noise, or a kick that misses the ball at its height.
        RobotDescriptionError: a bad robot description.
    """
    from chekhov_run.plants.biped.ball import BallBipedPlant, BallConfig, build_scene, kick_point_of

    foot, contact = kick_of(qcp)
    described = None if robot is None else load_described(robot)
    ball = BallConfig(
        arrival=arrival,
        kick_point=kick_point_of(foot, contact, kick_height_of(qcp, foot), described),
        lateral_offset=lateral_offset,
        observation_noise=observation_noise,
        seed=seed or 0,
        approach=approach,
    )
    scene = build_scene(ball, kick_foot=foot, robot=described)
    plant = BallBipedPlant(scene, _run_config(qcp, seed, model_error, described))
    return BallRun(plant, biped_origin(plant), plant.world)


def _ideal(qcp: QualitativeControlPlan, seed: int | None, options: PlantOptions) -> BuiltPlant:
    return build_ideal(qcp, seed, options.arrivals)


def _biped(qcp: QualitativeControlPlan, seed: int | None, options: PlantOptions) -> BuiltPlant:
    plant, origin = build_biped(qcp, seed, options.model_error, options.robot)
    return BuiltPlant(plant, origin)


def _ball(qcp: QualitativeControlPlan, seed: int | None, options: PlantOptions) -> BuiltPlant:
    if options.ball_arrival is None:
        raise DispatchError("the ball plant needs a ball arrival [s] (--ball-arrival T)")
    run = build_ball_biped(
        qcp,
        seed,
        options.ball_arrival,
        observation_noise=options.observation_noise,
        lateral_offset=options.lateral_offset,
        approach=options.approach,
        model_error=options.model_error,
        robot=options.robot,
    )
    return BuiltPlant(run.plant, run.origin, run.world)


_BALL_OPTIONS = ("ball_arrival", "observation_noise", "lateral_offset", "approach")

#: The plants by name.
PLANTS: dict[str, PlantEntry] = {
    e.name: e
    for e in (
        PlantEntry("ideal", "exact SISO channels", "greedy", ("arrivals",), _ideal),
        PlantEntry("biped", "the MuJoCo biped", "biped", ("model_error", "robot"), _biped),
        PlantEntry(
            "ball",
            "the MuJoCo biped with a ball rolling to a kick plan's kick point",
            "biped",
            (*_BALL_OPTIONS, "model_error", "robot"),
            _ball,
        ),
    )
}


def entry(name: str) -> PlantEntry:
    """Return the registry's plant ``name``.

    Raises:
        DispatchError: an unknown name (the message lists the plants).
    """
    try:
        return PLANTS[name]
    except KeyError:
        raise DispatchError(f"unknown plant {name!r}; available: {', '.join(PLANTS)}") from None


def preset(name: str) -> DispatchConfig:
    """Return the dispatcher preset of plant ``name`` (``biped`` on a biped, else ``greedy``).

    On the biped a state that has just crossed into its goal hands its successor a state
    on a section's edge, which the real plant's handover does not survive: it fires on
    targets.

    Raises:
        DispatchError: an unknown name.
    """
    return entry(name).config


def build(
    name: str,
    qcp: QualitativeControlPlan,
    seed: int | None = None,
    options: PlantOptions | None = None,
) -> BuiltPlant:
    """Build plant ``name`` for a run of ``qcp``.

    Args:
        name: a plant of :data:`PLANTS`.
        qcp: the plan.
        seed: the seed of the start state (ideal: drawn in the init regions; biped: its
            joint offsets), None for the nominal start.
        options: what the run asks of the plant beyond that (each plant takes some).

    Raises:
        DispatchError: an unknown name, an option the plant does not take, or a plan the
            plant cannot run.
    """
    e = entry(name)
    options = options or PlantOptions()
    foreign = [o for o in options.given() if o not in e.options]
    if foreign:
        takers = {o: [p.name for p in PLANTS.values() if o in p.options] for o in foreign}
        raise DispatchError(
            f"the {name} plant does not take "
            + "; ".join(f"{o} (only {', '.join(t)})" for o, t in takers.items())
        )
    return e.construct(qcp, seed, options)
