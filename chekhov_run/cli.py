"""The ``qcp-run`` command line: load a qualitative control plan and dispatch it."""

from __future__ import annotations

import contextlib
import math
import traceback
from enum import StrEnum
from importlib.metadata import entry_points
from pathlib import Path
from typing import Annotated

import typer

from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump, jump_schedule
from chekhov_run.exceptions import ChekhovRunError, DispatchError
from chekhov_run.io.artifact import load
from chekhov_run.io.runlog import summarize, write_log, write_report
from chekhov_run.io.summary import describe
from chekhov_run.plants.base import Legged
from chekhov_run.plants.registry import PlantOptions, build, preset
from chekhov_run.plants.world import arrivals_of
from chekhov_run.wiring import (
    describe_ball,
    finish_run,
    schedule_pushes,
    write_ball_report,
)

app = typer.Typer(
    name="qcp-run",
    help="Load a qualitative control plan (.qcp.h5, written by qsp-compile) and dispatch it.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts carry units in brackets, e.g. [m]: print them as-is
)

# Exit codes, one per outcome (README, "Exit codes"); typer itself exits 2 on usage errors.
EXIT_OK = 0  # done: every event fired
EXIT_BAD_INPUT = 1  # the artifact (or a file to write) is bad, missing, or does not fit
EXIT_USAGE = 2  # the command line is wrong: an unknown option, a value not allowed
EXIT_ABORTED = 3  # the run aborted cleanly, with a report
EXIT_INTERNAL = 4  # a bug: the traceback is printed
EXIT_CODES_HELP = (
    "Exit codes: 0 done, 1 bad input (artifact or file), 2 usage error, 3 clean abort "
    "(run), 4 internal error."
)


class PlantKind(StrEnum):
    """The plants ``qcp-run run`` can drive."""

    ideal = "ideal"
    biped = "biped"


class FireRule(StrEnum):
    """When an event whose activities are in their goals fires."""

    auto = "auto"  # target on the biped, earliest on the ideal plant
    earliest = "earliest"
    target = "target"


class OnAbortRule(StrEnum):
    """What takes over after an abort (``chekhov_run.plants.biped.recovery``)."""

    step = "step"
    stand = "stand"
    none = "none"


class ResolveRule(StrEnum):
    """When the dispatcher solves the setpoint QP again."""

    on_exit = "on_exit"
    every_tick = "every_tick"


@app.command("info", epilog=EXIT_CODES_HELP)
def info_command(
    artifact: Annotated[Path, typer.Argument(help="A compiled plan (.qcp.h5).")],
) -> None:
    """Print what the runtime loads from ARTIFACT: events, windows, dispatchable edges.

    Each event's window relative to the start; for a plan with contingent links, beside it
    the window dynamic controllability leaves (where the dispatcher runs the event) and its
    waits.
    """
    try:
        text = describe(load(artifact))
    except ChekhovRunError as exc:
        typer.echo(str(exc), err=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    typer.echo(text)


VIDEO_FPS = 25.0  # [1/s] frames per simulated second of --video


def dispatch_config(
    plant: str, fire: FireRule, resolve: ResolveRule, retime: bool
) -> DispatchConfig:
    """Return the dispatcher options of ``qcp-run run`` (``--fire auto``: the plant's preset).

    ``plant``: the registry's name (:mod:`chekhov_run.plants.registry`).
    """
    config = preset(plant)
    if fire is not FireRule.auto:
        config = config.but(fire="greedy" if fire is FireRule.earliest else "target")
    return config.but(resolve=resolve.value, retime=retime)


@app.command("run", epilog=EXIT_CODES_HELP)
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
    viewer: Annotated[
        bool,
        typer.Option(
            help="Biped only: show the run in MuJoCo's interactive viewer (a window: needs "
            "a display), paced to real time; the window closes at the end of the run."
        ),
    ] = False,
    camera: Annotated[
        str, typer.Option(help="Camera of --video: 'front' (sideways sway) or 'side' (walking).")
    ] = "front",
    on_abort: Annotated[
        OnAbortRule,
        typer.Option(
            help="After an abort the run goes on for 3 s: step (stand, after one to six "
            "capture steps when the capture point cannot be held over the support), stand "
            "(set the swing foot down, bring the CM to rest over the support: a "
            "capture-point law) or none (the last setpoints held). The report says "
            "whether it fell, when, the lead and the steps."
        ),
    ] = OnAbortRule.step,
    ball_arrival: Annotated[
        float | None,
        typer.Option(
            help="Biped only: roll a ball to the plan's kick point (a kick plan, qsp-compile "
            "gait --kick) arriving this many seconds [s] after the start; the plant reports "
            "it as ball_arrives, with its predictions (docs/kick.md)."
        ),
    ] = None,
    robot: Annotated[
        str | None,
        typer.Option(
            help="Biped only (with or without --ball-arrival): the robot, a shipped "
            "description's name (biped, booster_t1) or a robot description file "
            "(docs/robots.md). Not given: the home biped."
        ),
    ] = None,
    arrive: Annotated[
        list[str] | None,
        typer.Option(
            help="Ideal plant only: the world's event EVENT happens SECONDS [s] after the "
            "event that starts its contingent link, EVENT:SECONDS (repeatable; e.g. "
            "ball_arrives:1.7). Not given: in the middle of the link's window. Predicted "
            "as the plan expects when the plan observes it early."
        ),
    ] = None,
) -> None:
    """Dispatch ARTIFACT on a plant; exit 0 on success, 3 on a clean abort."""
    try:  # the command line alone
        if video is not None and plant is not PlantKind.biped:
            raise DispatchError("--video needs --plant biped")
        if viewer and plant is not PlantKind.biped:
            raise DispatchError("--viewer needs --plant biped")
        if viewer:
            from chekhov_run.plants.biped.render import check_display

            check_display()
        if ball_arrival is not None and plant is not PlantKind.biped:
            raise DispatchError("--ball-arrival needs --plant biped")
        if ball_arrival is not None and not (math.isfinite(ball_arrival) and ball_arrival > 0):
            raise DispatchError(f"--ball-arrival must be a time > 0 [s], not {ball_arrival}")
        if arrive and plant is not PlantKind.ideal:
            raise DispatchError(
                "--arrive needs --plant ideal (on the biped the ball's arrival is --ball-arrival)"
            )
        arrivals = arrivals_of(arrive or [])
        if camera not in ("front", "side"):
            raise DispatchError(f"--camera must be front or side, not {camera!r}")
        jumps = [StateJump.parse(text) for text in push or []]
        if plant is PlantKind.biped and any(
            j.system not in ("cm_x", "cm_y") or j.dy != 0.0 for j in jumps
        ):
            raise DispatchError(
                "--push on the biped takes only cm_x or cm_y velocity jumps "
                "(SYSTEM:TIME:0:DYD, delivered as a pelvis push)"
            )
    except (ChekhovRunError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_USAGE) from None
    if video is not None:  # before anything imports mujoco (a robot's description does)
        from chekhov_run.plants.biped.render import configure_gl

        try:
            configure_gl()
        except ChekhovRunError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(EXIT_BAD_INPUT) from None
    try:
        check_robot_option(robot, plant)
    except (ChekhovRunError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_USAGE) from None
    try:
        qcp = load(artifact)
        unknown = sorted({j.system for j in jumps} - {a.system for a in qcp.activities.values()})
        if unknown:
            systems = sorted({a.system for a in qcp.activities.values()})
            raise DispatchError(
                f"--push names {', '.join(unknown)}, not a system of the plan; its systems: "
                + ", ".join(systems)
            )
        name = "ball" if ball_arrival is not None else plant.value
        options = PlantOptions(arrivals=arrivals, ball_arrival=ball_arrival, robot=robot)
        built = build(name, qcp, seed, options)
        the_plant, ball = built.plant, built.world
        dispatcher = Dispatcher(
            qcp, the_plant, dispatch_config(name, fire, resolve, retime), origin=built.origin
        )
    except (ChekhovRunError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    if isinstance(the_plant, Legged):
        schedule_pushes(the_plant, jumps)
        dispatcher.disturbances.extend(jumps)
        jumps = []
    shown: contextlib.AbstractContextManager[None] = contextlib.nullcontext()
    if viewer:
        from chekhov_run.plants.biped.plant import BipedPlant
        from chekhov_run.plants.biped.render import live_viewer

        assert isinstance(the_plant, BipedPlant)
        shown = live_viewer(the_plant)
    if video is not None:
        from chekhov_run.plants.biped.plant import BipedPlant
        from chekhov_run.plants.biped.render import FrameRecorder, save_frames

        assert isinstance(the_plant, BipedPlant)
        with shown, FrameRecorder(the_plant, fps=VIDEO_FPS, camera=camera) as recorder:
            result = dispatcher.run(before_tick=jump_schedule(jumps))
            result = finish_run(result, the_plant, on_abort.value)
        _, gif = save_frames(recorder.frames, video, VIDEO_FPS)
        typer.echo(f"video: {len(recorder.frames)} frames and {gif}")
    else:
        with shown:
            result = dispatcher.run(before_tick=jump_schedule(jumps))
            result = finish_run(result, the_plant, on_abort.value)
    try:
        if log is not None:
            write_log(log, result, dispatcher.trace())
        if report is not None:
            if ball is not None:
                write_ball_report(report, result, ball)
            else:
                write_report(report, result)
    except OSError as exc:
        typer.echo(f"error: cannot write the run log: {exc}", err=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    typer.echo(summarize(result))
    if ball is not None:
        typer.echo(describe_ball(ball))
    if not result.succeeded:
        raise typer.Exit(EXIT_ABORTED)


def check_robot_option(robot: str | None, plant: PlantKind) -> None:
    """Check ``--robot`` on the command line alone (its description is read with the plant).

    Raises:
        DispatchError: ``--robot`` off the biped, or a name no shipped description has that
            is not a file either.
    """
    if robot is None:
        return
    if plant is not PlantKind.biped:
        raise DispatchError("--robot needs --plant biped")
    from chekhov_run.plants.biped.loading import description_path

    description_path(robot)


@app.command("plot", epilog=EXIT_CODES_HELP)
def plot_command(
    log: Annotated[Path, typer.Argument(help="A run log (qcp-run run ART --log LOG.h5).")],
    out: Annotated[
        Path, typer.Option("-o", "--out", help="The folder to write the PNGs and index.html.")
    ],
    artifact: Annotated[
        Path | None,
        typer.Option(help="The artifact the run dispatched (default: the path the log records)."),
    ] = None,
) -> None:
    """Draw the run in LOG over its plan: phase planes, a timeline, margins, index.html.

    One PNG per channel (the executed (y, y') over the sections it was steered through),
    timeline.png (every event's windows, fire times, re-timings, the abort) and
    margins.png (each channel's section margin over time), shown by OUT/index.html.
    """
    from chekhov_run.runplot import plot_run  # matplotlib: only when this command runs

    try:
        page = plot_run(log, out, artifact)
    except ChekhovRunError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except OSError as exc:
        typer.echo(f"error: cannot write the plot: {exc}", err=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    typer.echo(f"wrote {page}")


#: The entry-point group of commands other packages add to ``qcp-run`` (``pyproject.toml``:
#: ``[project.entry-points."chekhov_run.commands"] NAME = "module:function"``).
COMMANDS_GROUP = "chekhov_run.commands"


def add_registered_commands(typer_app: typer.Typer, group: str = COMMANDS_GROUP) -> list[str]:
    """Add the commands installed under the entry-point group ``group``; return their names.

    Each entry point names a typer command function (the campaign package registers
    ``campaign``); it is imported here, so a command's package should import what it
    needs when the command runs, not when ``qcp-run`` starts.
    """
    names = []
    for entry in sorted(entry_points(group=group), key=lambda e: e.name):
        typer_app.command(entry.name, epilog=EXIT_CODES_HELP)(entry.load())
        names.append(entry.name)
    return names


add_registered_commands(app)


def main() -> None:
    """Entry point of the ``qcp-run`` console script."""
    try:
        app(prog_name="qcp-run")
    except Exception:  # a bug, not bad input: show it, and exit with a code of its own
        traceback.print_exc()
        typer.echo("qcp-run: internal error (a bug): please report the traceback above", err=True)
        raise SystemExit(EXIT_INTERNAL) from None
