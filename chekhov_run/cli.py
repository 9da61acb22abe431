"""The ``qcp-run`` command line: load a qualitative control plan and dispatch it."""

from __future__ import annotations

import math
import traceback
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer

from chekhov_run.dispatch.config import DispatchConfig
from chekhov_run.dispatch.dispatcher import Dispatcher
from chekhov_run.dispatch.disturbances import StateJump, jump_schedule
from chekhov_run.dispatch.summary import describe
from chekhov_run.exceptions import ChekhovRunError, DispatchError
from chekhov_run.io.artifact import load
from chekhov_run.io.runlog import summarize, write_log, write_report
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
    """Print what the runtime loads from ARTIFACT: events, windows, dispatchable edges."""
    try:
        qcp = load(artifact)
    except ChekhovRunError as exc:
        typer.echo(str(exc), err=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    typer.echo(describe(qcp))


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
    camera: Annotated[
        str, typer.Option(help="Camera of --video: 'front' (sideways sway) or 'side' (walking).")
    ] = "front",
    on_abort: Annotated[
        OnAbortRule,
        typer.Option(
            help="After an abort the run goes on for 3 s: stand (set the swing foot down, "
            "bring the CM to rest over the support: a capture-point law) or none (the "
            "last setpoints held). The report says whether it fell, when, and the lead."
        ),
    ] = OnAbortRule.stand,
    ball_arrival: Annotated[
        float | None,
        typer.Option(
            help="Biped only: roll a ball to the plan's kick point (a kick plan, qsp-compile "
            "gait --kick) arriving this many seconds [s] after the start; the plant reports "
            "it as ball_arrives, with its predictions (docs/kick.md)."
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
    try:
        if video is not None:
            from chekhov_run.plants.biped.render import configure_gl

            configure_gl()
        qcp = load(artifact)
        unknown = sorted({j.system for j in jumps} - {a.system for a in qcp.activities.values()})
        if unknown:
            systems = sorted({a.system for a in qcp.activities.values()})
            raise DispatchError(
                f"--push names {', '.join(unknown)}, not a system of the plan; its systems: "
                + ", ".join(systems)
            )
        name = "ball" if ball_arrival is not None else plant.value
        built = build(name, qcp, seed, PlantOptions(arrivals=arrivals, ball_arrival=ball_arrival))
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
    if video is not None:
        from chekhov_run.plants.biped.plant import BipedPlant
        from chekhov_run.plants.biped.render import FrameRecorder, save_frames

        assert isinstance(the_plant, BipedPlant)
        with FrameRecorder(the_plant, fps=VIDEO_FPS, camera=camera) as recorder:
            result = dispatcher.run(before_tick=jump_schedule(jumps))
            result = finish_run(result, the_plant, on_abort.value)
        _, gif = save_frames(recorder.frames, video, VIDEO_FPS)
        typer.echo(f"video: {len(recorder.frames)} frames and {gif}")
    else:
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


class JumpKind(StrEnum):
    """What a campaign's jumps change."""

    velocity = "velocity"
    position = "position"


@app.command("campaign", epilog=EXIT_CODES_HELP)
def campaign_command(
    artifacts: Annotated[
        list[Path],
        typer.Argument(
            help="A compiled plan (.qcp.h5). With --plant biped, one artifact per tube kind "
            "of one plan to compare them (qsp-compile --tubes stepwise / constant): each "
            "artifact's tube_kind names its columns.",
            metavar="ARTIFACT...",
            show_default=False,
        ),
    ],
    runs: Annotated[int, typer.Option(help="Trials per bin, each in every bin.")],
    seed: Annotated[int, typer.Option(help="The campaign seed: run i draws from [SEED, i].")],
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="Folder of runs.h5 (the runs, resumed) and summary.json (and, on the "
            "biped, success.png: success against impulse with the capture-point bound).",
        ),
    ],
    plant: Annotated[
        PlantKind,
        typer.Option(
            help="ideal: random state jumps on the exact SISO channels; biped: random pelvis "
            "pushes (and model errors) on the MuJoCo biped."
        ),
    ] = PlantKind.ideal,
    bins: Annotated[
        str | None,
        typer.Option(
            help="Ideal plant: jump magnitudes, comma-separated: [m/s] or [m] (--kind). "
            "Default 0.05,0.1."
        ),
    ] = None,
    kind: Annotated[
        JumpKind, typer.Option(help="Ideal plant: jump the velocity or the position.")
    ] = JumpKind.velocity,
    impulses: Annotated[
        str | None,
        typer.Option(
            help="Biped: pelvis push impulses [N·s], comma-separated, each a bin: a 0.1 s "
            "push at one of 8 headings (0° forward, 45°, ..., 315°) and a time uniform over "
            "the walk, drawn per run; 0 = no push. Default 0,2,4,6,8."
        ),
    ] = None,
    model_errors: Annotated[
        bool | None,
        typer.Option(
            "--model-errors/--no-model-errors",
            help="Biped: draw a model error per run (mass, inertia, CM offset, friction, "
            "state noise, sensing delay; ModelError.draw). Default on.",
            show_default=False,
        ),
    ] = None,
    on_abort: Annotated[
        OnAbortRule | None,
        typer.Option(
            help="Biped: what runs for 3 s after an abort: stand (the capture-point "
            "recovery) or none (the setpoints held). Default stand.",
            show_default=False,
        ),
    ] = None,
    executors: Annotated[
        str | None,
        typer.Option(
            help="Executors, comma-separated. Ideal plant: retiming, retiming_target, "
            "no_retiming, fixed (default: all). Biped: retiming (the dispatcher of qcp-run "
            "run --plant biped), no_retiming (the paper's, --no-retime), fixed (each event "
            "at its tick in the undisturbed run, no re-timing, no abort); default: all, on "
            "every artifact."
        ),
    ] = None,
    ball: Annotated[
        bool,
        typer.Option(
            "--ball",
            help="Biped: the kick campaign on a kick plan (qsp-compile gait --kick) with the "
            "real ball: its arrival uniform in ball_arrives's contingent window (--runs "
            "trials) and within 0.4 s outside it (--outside-runs), its path within ±3 cm of "
            "the kick point, a model error per trial; kick_campaign.png: kicks against "
            "arrival (docs/kick.md).",
        ),
    ] = False,
    outside_runs: Annotated[
        int | None,
        typer.Option(
            help="Biped --ball: trials with the ball outside its window (clean aborts). "
            "Default 20.",
            show_default=False,
        ),
    ] = None,
    workers: Annotated[int, typer.Option(help="Local processes (without --dask).")] = 1,
    dask: Annotated[
        str | None,
        typer.Option(
            help="Ideal plant: run on a dask.distributed scheduler (tcp://host:8786), or "
            "local:N for a LocalCluster of N workers on loopback."
        ),
    ] = None,
) -> None:
    """Run a seeded campaign into a folder: state jumps on the ideal plant, pushes on the biped."""
    if ball or outside_runs is not None:
        _kick_campaign(
            artifacts, runs, outside_runs, seed, out, plant, ball, bins, kind, impulses,
            model_errors, on_abort, executors, workers, dask,
        )  # fmt: skip
        return
    if plant is PlantKind.biped:
        _biped_campaign(
            artifacts, runs, seed, out, bins, kind, impulses, model_errors, on_abort,
            executors, workers, dask,
        )  # fmt: skip
        return
    import sys

    from chekhov_campaign.driver import (
        CampaignSpec,
        open_backend,
        parse_address,
        progress_bar,
        run_stored_campaign,
    )

    try:  # the command line alone
        if len(artifacts) != 1:
            raise ValueError(
                f"the ideal plant's campaign takes one artifact; got {len(artifacts)} "
                "(several compare tube kinds on --plant biped)"
            )
        for name, value in (
            ("--impulses", impulses),
            ("--model-errors", model_errors),
            ("--on-abort", on_abort),
        ):
            if value is not None:
                raise ValueError(f"{name} is for --plant biped")
        bins = "0.05,0.1" if bins is None else bins
        try:
            magnitudes = tuple(float(b) for b in bins.split(","))
        except ValueError:
            raise ValueError(f"--bins: expected numbers, comma-separated; got {bins!r}") from None
        chosen = "retiming,retiming_target,no_retiming,fixed" if executors is None else executors
        spec = CampaignSpec(
            magnitudes=magnitudes,
            runs=runs,
            seed=seed,
            kind=kind.value,
            executors=tuple(e.strip() for e in chosen.split(",")),
        )
        spec.check()
        if workers < 1:
            raise ValueError(f"--workers must be at least 1; got {workers}")
        if dask is not None:
            parse_address(dask)
            if workers != 1:
                raise ValueError("--workers is for local processes: with --dask, say local:N")
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_USAGE) from None
    try:
        qcp = load(artifacts[0])
        with open_backend(workers, dask) as backend:
            dashboard = getattr(backend, "dashboard", "")
            if dashboard:
                typer.echo(f"dask dashboard: {dashboard}")
            with progress_bar(sys.stderr.isatty()) as progress:
                stored = run_stored_campaign(
                    qcp, spec, out, backend, say=typer.echo, progress=progress
                )
    except (ChekhovRunError, OSError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    typer.echo(stored.result.table())
    typer.echo(
        f"{stored.ran} runs run, {stored.skipped} skipped (already on disk); "
        f"runs: {stored.runs_path}, summary: {stored.summary_path}"
    )


def _robot_options(
    executors: str | None, model_errors: bool | None, on_abort: OnAbortRule | None
) -> dict[str, Any]:
    """The biped and kick campaigns' shared options: executors, model errors, ``--on-abort``."""
    from chekhov_campaign.biped import BIPED_EXECUTORS

    chosen = ",".join(BIPED_EXECUTORS) if executors is None else executors
    return {
        "executors": tuple(e.strip() for e in chosen.split(",")),
        "model_errors": True if model_errors is None else model_errors,
        "on_abort": (on_abort or OnAbortRule.stand).value,
    }


def _run_robot_campaign(run: Callable[[Callable[[int, int], None]], Any], unit: str) -> None:
    """Run a biped or kick campaign (``run(progress)``), print its table and where it went.

    Bad input on disk (artifacts, ``runs.h5``) exits with :data:`EXIT_BAD_INPUT`.
    """
    import sys

    from chekhov_campaign.driver import progress_bar

    try:
        with progress_bar(sys.stderr.isatty()) as progress:
            stored = run(progress)
    except (ChekhovRunError, OSError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    typer.echo(stored.summary["table"])
    typer.echo(
        f"{stored.ran} {unit} run, {stored.skipped} skipped (already on disk); "
        f"runs: {stored.runs_path}, summary: {stored.summary_path}, plot: {stored.plot_path}"
    )


def _biped_campaign(
    artifacts: list[Path],
    runs: int,
    seed: int,
    out: Path,
    bins: str | None,
    kind: JumpKind,
    impulses: str | None,
    model_errors: bool | None,
    on_abort: OnAbortRule | None,
    executors: str | None,
    workers: int,
    dask: str | None,
) -> None:
    """``qcp-run campaign --plant biped``: pushes and model errors on the MuJoCo biped."""
    from chekhov_campaign.biped_driver import (
        BipedSpec,
        check_artifacts,
        run_stored_biped_campaign,
    )

    try:  # the command line alone
        if bins is not None or kind is not JumpKind.velocity:
            raise ValueError("--bins and --kind are the ideal plant's; on the biped: --impulses")
        if dask is not None:
            raise ValueError("--dask runs ideal-plant campaigns only; on the biped: --workers K")
        text = "0,2,4,6,8" if impulses is None else impulses
        try:
            values = tuple(float(j) for j in text.split(","))
        except ValueError:
            raise ValueError(
                f"--impulses: expected numbers [N·s], comma-separated; got {text!r}"
            ) from None
        spec = BipedSpec(
            impulses=values,
            runs=runs,
            seed=seed,
            **_robot_options(executors, model_errors, on_abort),
        )
        spec.check()
        if workers < 1:
            raise ValueError(f"--workers must be at least 1; got {workers}")
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_USAGE) from None

    def run(progress: Callable[[int, int], None]) -> Any:
        plans = [load(path) for path in artifacts]
        check_artifacts(plans)
        return run_stored_biped_campaign(
            plans, spec, out, workers, say=typer.echo, progress=progress
        )

    _run_robot_campaign(run, "runs")


def _kick_campaign(
    artifacts: list[Path],
    runs: int,
    outside_runs: int | None,
    seed: int,
    out: Path,
    plant: PlantKind,
    ball: bool,
    bins: str | None,
    kind: JumpKind,
    impulses: str | None,
    model_errors: bool | None,
    on_abort: OnAbortRule | None,
    executors: str | None,
    workers: int,
    dask: str | None,
) -> None:
    """``qcp-run campaign ART --plant biped --ball``: the walk and kick with the real ball."""
    from chekhov_campaign.kick import KickSpec, run_kick_campaign

    try:  # the command line alone
        if not ball:
            raise ValueError("--outside-runs is the kick campaign's: add --ball")
        if plant is not PlantKind.biped:
            raise ValueError("--ball needs --plant biped")
        if len(artifacts) != 1:
            raise ValueError(f"the kick campaign takes one artifact; got {len(artifacts)}")
        if bins is not None or kind is not JumpKind.velocity or impulses is not None:
            raise ValueError(
                "--bins, --kind and --impulses are not the kick campaign's: it draws the "
                "ball's arrival (--runs inside its window, --outside-runs outside)"
            )
        if dask is not None:
            raise ValueError("--dask runs ideal-plant campaigns only; on the biped: --workers K")
        spec = KickSpec(
            runs=runs,
            outside_runs=20 if outside_runs is None else outside_runs,
            seed=seed,
            **_robot_options(executors, model_errors, on_abort),
        )
        spec.check()
        if workers < 1:
            raise ValueError(f"--workers must be at least 1; got {workers}")
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_USAGE) from None

    def run(progress: Callable[[int, int], None]) -> Any:
        qcp = load(artifacts[0])
        return run_kick_campaign(qcp, spec, out, workers, say=typer.echo, progress=progress)

    _run_robot_campaign(run, "trials")


def main() -> None:
    """Entry point of the ``qcp-run`` console script."""
    try:
        app(prog_name="qcp-run")
    except Exception:  # a bug, not bad input: show it, and exit with a code of its own
        traceback.print_exc()
        typer.echo("qcp-run: internal error (a bug): please report the traceback above", err=True)
        raise SystemExit(EXIT_INTERNAL) from None
