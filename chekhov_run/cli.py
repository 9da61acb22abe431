"""The ``qcp-run`` command line: load a qualitative control plan and dispatch it."""

from __future__ import annotations

import math
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from chekhov_run.artifact import QualitativeControlPlan, load
from chekhov_run.dispatcher import (
    Dispatcher,
    DispatchError,
    StateJump,
    initial_states,
    jump_schedule,
)
from chekhov_run.exceptions import ChekhovRunError
from chekhov_run.plants.base import Plant
from chekhov_run.runlog import summarize, write_log, write_report
from chekhov_run.summary import describe

app = typer.Typer(
    name="qcp-run",
    help="Load a qualitative control plan (.qcp.h5, written by qsp-compile) and dispatch it.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts carry units in brackets, e.g. [m]: print them as-is
)

EXIT_ABORTED = 2


class PlantKind(StrEnum):
    """The plants ``qcp-run run`` can drive."""

    ideal = "ideal"
    biped = "biped"


class FireRule(StrEnum):
    """When an event whose activities are in their goals fires."""

    auto = "auto"  # target on the biped, earliest on the ideal plant
    earliest = "earliest"
    target = "target"


class ResolveRule(StrEnum):
    """When the dispatcher solves the setpoint QP again."""

    on_exit = "on_exit"
    every_tick = "every_tick"


@app.command("info")
def info_command(
    artifact: Annotated[Path, typer.Argument(help="A compiled plan (.qcp.h5).")],
) -> None:
    """Print what the runtime loads from ARTIFACT: events, windows, dispatchable edges."""
    try:
        qcp = load(artifact)
    except ChekhovRunError as exc:
        typer.echo(str(exc), err=True)
        raise typer.Exit(1) from None
    typer.echo(describe(qcp))


def build_plant(
    kind: str, qcp: QualitativeControlPlan, seed: int | None
) -> tuple[Plant, dict[str, float]]:
    """Return the plant and the plant position of each system's plan origin [m].

    The ideal plant has one channel per plan system, started inside the init regions
    (their centres, or a seeded draw). The biped starts standing (with a seed: joint
    offsets of 2 mrad standard deviation, seeded); CM channels are
    measured from the midpoint of the standing soles, foot channels from that foot's
    standing position (the walking plans' convention, ``docs/walking.md``).

    Raises:
        DispatchError: an unknown plant kind.
    """
    if kind == PlantKind.ideal.value:
        from chekhov_run.plants.ideal import IdealPlant

        return IdealPlant(initial_states(qcp, seed)), {}
    if kind == PlantKind.biped.value:
        # MuJoCo is imported only when the biped is asked for.
        from chekhov_run.plants.biped import BipedConfig, BipedPlant

        config = BipedConfig(seed=seed or 0, init_noise=0.0 if seed is None else 0.002)
        plant = BipedPlant(config)
        return plant, biped_origin(plant)
    raise DispatchError(f"unknown plant {kind!r}; available: ideal, biped")


LANDING_DEPTH = 0.004  # [m] foot z origin below the standing sole: see biped_origin


def biped_origin(plant: Plant, landing_depth: float = LANDING_DEPTH) -> dict[str, float]:
    """Return the plan origin of every biped channel in the world frame [m].

    ``cm_x``/``cm_y``: the midpoint of the two soles; ``<foot>_foot_<axis>``: that sole's
    own position, so that a plan sees 0 for a foot where it stands; except the height
    ``<foot>_foot_z``, measured from ``landing_depth`` below the standing sole. A plan's
    touchdown region (±5 mm about 0 in the walks) then means "within 1 mm of the floor or
    pressed into it": a PD descent aiming at the region's centre pushes the sole onto the
    floor instead of hovering 4 mm above it, where the region is met but no weight is
    carried.
    """
    origin = {}
    for channel in plant.channels:
        if channel.startswith("cm_"):
            axis = channel[-1]
            left = plant.state(f"left_foot_{axis}").y
            right = plant.state(f"right_foot_{axis}").y
            origin[channel] = 0.5 * (left + right)
        else:
            depth = landing_depth if channel.endswith("_z") else 0.0
            origin[channel] = plant.state(channel).y - depth
    return origin


PUSH_DURATION = 0.1  # [s] of a biped push
VIDEO_FPS = 25.0  # [1/s] frames per simulated second of --video


def schedule_biped_pushes(plant: Plant, jumps: list[StateJump]) -> None:
    """Deliver CM velocity jumps on the biped as pelvis pushes.

    A jump of ``dyd`` [m/s] on ``cm_x``/``cm_y`` at ``time`` becomes a horizontal force
    ``m·dyd / 0.1 s`` [N] on the pelvis origin for 0.1 s from ``time``: the same impulse,
    spread over 0.1 s (the whole-body controller reacts meanwhile, so the CM velocity
    changes by less than ``dyd``).
    """
    from chekhov_run.plants.base import Push
    from chekhov_run.plants.biped import BipedPlant

    assert isinstance(plant, BipedPlant)
    pelvis = plant.data.xpos[plant.model.body("pelvis").id].copy()
    for j in jumps:
        force = [0.0, 0.0, 0.0]
        force["xy".index(j.system[-1])] = plant.index.mass * j.dyd / PUSH_DURATION
        plant.push(Push.of(force, pelvis, PUSH_DURATION, start=j.time))


def _fires_at_target(fire: FireRule, plant: PlantKind) -> bool:
    """Whether events wait for their target time (``--fire``; auto: on the biped)."""
    if fire is FireRule.auto:
        return plant is PlantKind.biped
    return fire is FireRule.target


@app.command("run")
def run_command(
    artifact: Annotated[Path, typer.Argument(help="A compiled plan (.qcp.h5).")],
    plant: Annotated[
        PlantKind, typer.Option(help="The plant: exact SISO channels, or the MuJoCo biped.")
    ] = PlantKind.ideal,
    log: Annotated[
        Path | None, typer.Option(help="Write the per-tick trace and the report (HDF5).")
    ] = None,
    report: Annotated[Path | None, typer.Option(help="Write the report (JSON).")] = None,
    seed: Annotated[
        int | None,
        typer.Option(help="Draw the ideal plant's start states in the init regions (seeded)."),
    ] = None,
    push: Annotated[
        list[str] | None,
        typer.Option(
            help="Disturb: SYSTEM:TIME:DY:DYD, a state jump of DY [m] and DYD [m/s] at "
            "TIME [s] (repeatable); on the biped only cm_x/cm_y velocity jumps, delivered as "
            "a 0.1 s pelvis push of the same impulse."
        ),
    ] = None,
    resolve: Annotated[
        ResolveRule,
        typer.Option(help="Solve the setpoint QP when the prediction leaves the goal, or always."),
    ] = ResolveRule.on_exit,
    fire: Annotated[
        FireRule,
        typer.Option(
            help="Fire an event as soon as its activities are in their goals (earliest), or "
            "not before their target time, where the QP aimed, deeper in the goal (target). "
            "auto: target on the biped (a state on its section's edge does not survive "
            "the real plant's hand-over), earliest on the ideal plant."
        ),
    ] = FireRule.auto,
    retime: Annotated[
        bool,
        typer.Option(
            help="Re-time an event when a state leaves its section (--no-retime aborts "
            "there, as the paper's dispatcher does)."
        ),
    ] = True,
    video: Annotated[
        Path | None,
        typer.Option(
            help="Biped only: write offscreen frames (PNG) and biped.gif of the run into "
            "this folder (needs EGL or OSMesa: make gl)."
        ),
    ] = None,
    camera: Annotated[
        str, typer.Option(help="Camera of --video: 'front' (sideways sway) or 'side' (walking).")
    ] = "front",
) -> None:
    """Dispatch ARTIFACT on a plant; exit 0 on success, 2 on an abort, 1 on bad input."""
    try:
        if video is not None and plant is not PlantKind.biped:
            raise DispatchError("--video needs --plant biped")
        if camera not in ("front", "side"):
            raise DispatchError(f"--camera must be front or side, not {camera!r}")
        if video is not None:
            from chekhov_run.plants.render import configure_gl

            configure_gl()
        jumps = [StateJump.parse(text) for text in push or []]
        qcp = load(artifact)
        if plant is PlantKind.biped and any(
            j.system not in ("cm_x", "cm_y") or j.dy != 0.0 for j in jumps
        ):
            raise DispatchError(
                "--push on the biped takes only cm_x or cm_y velocity jumps "
                "(SYSTEM:TIME:0:DYD, delivered as a pelvis push)"
            )
        unknown = sorted({j.system for j in jumps} - {a.system for a in qcp.activities.values()})
        if unknown:
            systems = sorted({a.system for a in qcp.activities.values()})
            raise DispatchError(
                f"--push names {', '.join(unknown)}, not a system of the plan; its systems: "
                + ", ".join(systems)
            )
        the_plant, origin = build_plant(plant.value, qcp, seed)
        dispatcher = Dispatcher(
            qcp,
            the_plant,
            origin=origin,
            resolve=resolve.value,
            touchdown_gate=plant is PlantKind.biped,
            retime=retime,
            early_margin=math.inf if _fires_at_target(fire, plant) else -1e-7,
        )
    except (ChekhovRunError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    if plant is PlantKind.biped:
        schedule_biped_pushes(the_plant, jumps)
        dispatcher.disturbances.extend(jumps)
        jumps = []
    if video is not None:
        from chekhov_run.plants.biped import BipedPlant
        from chekhov_run.plants.render import FrameRecorder, save_frames

        assert isinstance(the_plant, BipedPlant)
        with FrameRecorder(the_plant, fps=VIDEO_FPS, camera=camera) as recorder:
            result = dispatcher.run(before_tick=jump_schedule(jumps))
        _, gif = save_frames(recorder.frames, video, VIDEO_FPS)
        typer.echo(f"video: {len(recorder.frames)} frames and {gif}")
    else:
        result = dispatcher.run(before_tick=jump_schedule(jumps))
    try:
        if log is not None:
            write_log(log, result, dispatcher.trace())
        if report is not None:
            write_report(report, result)
    except OSError as exc:
        typer.echo(f"error: cannot write the run log: {exc}", err=True)
        raise typer.Exit(1) from None
    typer.echo(summarize(result))
    if not result.succeeded:
        raise typer.Exit(EXIT_ABORTED)


def main() -> None:
    """Entry point of the ``qcp-run`` console script."""
    app(prog_name="qcp-run")
