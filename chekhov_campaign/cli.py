"""``qcp-run campaign``: a seeded campaign into a folder, with its options checked per campaign.

The command is registered with ``qcp-run`` through the entry-point group
``chekhov_run.commands`` (``pyproject.toml``): the runtime names no campaign code. Three
campaigns share it, chosen by ``--plant`` and ``--ball`` (:class:`Mode`):

- ``ideal`` (``--plant ideal``): state jumps on the exact SISO channels, ``--bins`` and
  ``--kind`` (:class:`~.ideal.IdealCampaign`);
- ``biped`` (``--plant biped``): pelvis pushes and model errors, ``--impulses``, one or
  more artifacts (:class:`~.biped_campaign.BipedCampaign`);
- ``kick`` (``--plant biped --ball``): the ball's arrival inside and outside its window,
  ``--outside-runs`` (:class:`~.kick_campaign.KickCampaign`).

An option of another campaign (:data:`OPTION_MODES`) exits 2 with one line naming the
option and the campaign, before anything is loaded; so do bad values. ``--workers`` and
``--dask`` (the backend, :func:`~.backends.open_backend`) and ``--executors`` are every
campaign's. Modules are imported when the command runs, so ``qcp-run`` stays light.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

if TYPE_CHECKING:
    from chekhov_campaign.campaign import Campaign, Spec
    from chekhov_run.io.artifact import QualitativeControlPlan

__all__ = ["OPTION_MODES", "Mode", "campaign_command", "check_options", "progress_bar"]

# qcp-run's exit codes (README, "Exit codes"): the ones this command uses.
EXIT_BAD_INPUT = 1  # an artifact or the output folder is bad, missing, or does not fit
EXIT_USAGE = 2  # the command line is wrong: an option of another campaign, a bad value


class CampaignPlant(StrEnum):
    """The plants a campaign runs on."""

    ideal = "ideal"
    biped = "biped"


class JumpKind(StrEnum):
    """What an ideal-plant campaign's jumps change."""

    velocity = "velocity"
    position = "position"


class OnAbort(StrEnum):
    """What runs for 3 s after an abort on the biped."""

    step = "step"
    stand = "stand"
    none = "none"


class KeepTraces(StrEnum):
    """Whose traces a campaign keeps (:mod:`chekhov_campaign.traces`)."""

    failures = "failures"
    all = "all"
    none = "none"


class Mode(StrEnum):
    """The three campaigns of the command."""

    ideal = "ideal"
    biped = "biped"
    kick = "kick"


#: How a campaign is named in messages.
MODE_NAMES: dict[Mode, str] = {
    Mode.ideal: "the ideal plant's campaign (--plant ideal)",
    Mode.biped: "the biped's push campaign (--plant biped)",
    Mode.kick: "the kick campaign (--plant biped --ball)",
}
#: The options only some campaigns take: parameter → (option, its campaigns).
OPTION_MODES: dict[str, tuple[str, frozenset[Mode]]] = {
    "bins": ("--bins", frozenset({Mode.ideal})),
    "kind": ("--kind", frozenset({Mode.ideal})),
    "impulses": ("--impulses", frozenset({Mode.biped})),
    "model_errors": ("--model-errors", frozenset({Mode.biped, Mode.kick})),
    "on_abort": ("--on-abort", frozenset({Mode.biped, Mode.kick})),
    "outside_runs": ("--outside-runs", frozenset({Mode.kick})),
    "robot": ("--robot", frozenset({Mode.biped, Mode.kick})),
}


@dataclass(frozen=True)
class CommandLine:
    """``qcp-run campaign``'s options as given (None: not given, the campaign's default).

    Attributes:
        artifacts: the compiled plans.
        runs: trials (per bin; the kick: inside the ball's window).
        seed: the campaign seed.
        out: the folder.
        mode: which campaign.
        bins: the ideal plant's jump magnitudes, comma-separated [m/s] or [m].
        kind: the ideal plant's jump kind.
        impulses: the biped's push impulses, comma-separated [N·s].
        model_errors: draw a model error per biped trial.
        on_abort: what runs after an abort on the biped.
        executors: the executors, comma-separated.
        outside_runs: the kick's trials outside the window.
        workers: local processes.
        dask: a Dask scheduler's address, or ``local:N``.
        keep_traces: whose traces to keep: ``failures``, ``all`` or ``none``.
        robot: the biped's robot, a shipped description's name or a description file
            (None: the home biped).
    """

    artifacts: tuple[Path, ...]
    runs: int
    seed: int
    out: Path
    mode: Mode
    bins: str | None = None
    kind: JumpKind = JumpKind.velocity
    impulses: str | None = None
    model_errors: bool | None = None
    on_abort: OnAbort | None = None
    executors: str | None = None
    outside_runs: int | None = None
    workers: int = 1
    dask: str | None = None
    keep_traces: str = "failures"
    robot: str | None = None


def mode_of(plant: CampaignPlant, ball: bool) -> Mode:
    """Return the campaign ``--plant`` and ``--ball`` choose.

    Raises:
        ValueError: ``--ball`` without ``--plant biped``.
    """
    if ball and plant is not CampaignPlant.biped:
        raise ValueError("--ball needs --plant biped")
    if ball:
        return Mode.kick
    return Mode.ideal if plant is CampaignPlant.ideal else Mode.biped


def check_options(mode: Mode, given: Sequence[str]) -> None:
    """Refuse an option of another campaign.

    Args:
        mode: the campaign.
        given: the parameters given on the command line (names of :data:`OPTION_MODES`
            and others, which every campaign takes).

    Raises:
        ValueError: ``"{option} is for {its campaigns}, not {this one}"``, for the first.
    """
    for name in given:
        if name not in OPTION_MODES:
            continue
        option, modes = OPTION_MODES[name]
        if mode not in modes:
            theirs = " and ".join(MODE_NAMES[m] for m in Mode if m in modes)
            raise ValueError(f"{option} is for {theirs}, not {MODE_NAMES[mode]}")


def _numbers(text: str, option: str, unit: str) -> tuple[float, ...]:
    """Parse a comma-separated list of numbers.

    Raises:
        ValueError: naming ``option`` and what it got.
    """
    try:
        return tuple(float(value) for value in text.split(","))
    except ValueError:
        raise ValueError(
            f"{option}: expected numbers{unit}, comma-separated; got {text!r}"
        ) from None


def _names(text: str | None, default: Sequence[str]) -> tuple[str, ...]:
    """Parse ``--executors`` (None: the campaign's default)."""
    return tuple(default) if text is None else tuple(e.strip() for e in text.split(","))


def _robot(robot: str | None) -> str | None:
    """Check ``--robot`` names a shipped description or a file (read when the plant is built).

    Raises:
        ValueError: a name no shipped description has.
    """
    if robot is None:
        return None
    from chekhov_run.exceptions import RobotDescriptionError
    from chekhov_run.plants.biped.loading import description_path

    try:
        description_path(robot)
    except RobotDescriptionError as exc:
        raise ValueError(f"--robot: {exc}") from None
    return robot


def spec_of(line: CommandLine) -> Spec:
    """Return the campaign's spec from the command line, checked.

    Raises:
        ValueError: a bad value, or artifacts the campaign does not take.
    """
    if line.mode is not Mode.biped and len(line.artifacts) != 1:
        raise ValueError(
            f"{MODE_NAMES[line.mode]} takes one artifact; got {len(line.artifacts)} "
            "(several compare tube kinds or variants of one walk on --plant biped)"
        )
    spec: Spec
    if line.mode is Mode.ideal:
        from chekhov_campaign.executors import EXECUTORS
        from chekhov_campaign.ideal import IdealSpec

        spec = IdealSpec(
            magnitudes=_numbers("0.05,0.1" if line.bins is None else line.bins, "--bins", ""),
            runs=line.runs,
            seed=line.seed,
            kind=line.kind.value,
            executors=_names(line.executors, EXECUTORS),
        )
    else:
        from chekhov_campaign.biped import BIPED_EXECUTORS, BipedSpec
        from chekhov_campaign.kick import KickSpec

        robot: dict[str, Any] = {
            "executors": _names(line.executors, BIPED_EXECUTORS),
            "model_errors": True if line.model_errors is None else line.model_errors,
            "on_abort": (line.on_abort or OnAbort.step).value,
        }
        if line.mode is Mode.biped:
            text = "0,2,4,6,8" if line.impulses is None else line.impulses
            spec = BipedSpec(
                impulses=_numbers(text, "--impulses", " [N·s]"),
                runs=line.runs,
                seed=line.seed,
                robot=_robot(line.robot),
                **robot,
            )
        else:
            outside = 20 if line.outside_runs is None else line.outside_runs
            spec = KickSpec(
                runs=line.runs,
                outside_runs=outside,
                seed=line.seed,
                robot=_robot(line.robot),
                **robot,
            )
    spec.check()
    if line.workers < 1:
        raise ValueError(f"--workers must be at least 1; got {line.workers}")
    if line.dask is not None:
        from chekhov_campaign.backends import parse_address

        parse_address(line.dask)
        if line.workers != 1:
            raise ValueError("--workers is for local processes: with --dask, say local:N")
    return spec


def campaign_of(
    mode: Mode, plans: Sequence[QualitativeControlPlan], spec: Any
) -> Campaign[Any, Any]:
    """Return the campaign of ``mode`` on the loaded artifacts.

    Raises:
        CampaignError: artifacts that do not compare (the biped's).
    """
    if mode is Mode.ideal:
        from chekhov_campaign.ideal import IdealCampaign

        return IdealCampaign(plans[0], spec)
    if mode is Mode.biped:
        from chekhov_campaign.biped_campaign import BipedCampaign

        return BipedCampaign(tuple(plans), spec)
    from chekhov_campaign.kick_campaign import KickCampaign

    return KickCampaign(plans[0], spec)


@contextlib.contextmanager
def progress_bar(enabled: bool) -> Iterator[Callable[[int, int], None]]:
    """Yield a ``progress(done, total)`` callback drawing a rich bar (a no-op if disabled).

    Args:
        enabled: draw it (the CLI: when standard error is a terminal).

    Yields:
        The callback for :func:`~.store.run_stored_campaign`.
    """
    if not enabled:
        yield lambda done, total: None
        return
    from rich.console import Console
    from rich.progress import Progress

    with Progress(console=Console(stderr=True)) as bar:
        task = bar.add_task("runs", total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update


def run_campaign(line: CommandLine, spec: Spec) -> None:
    """Load the artifacts, run the campaign into ``line.out``, print its table and files.

    Bad input on disk (artifacts, ``runs.h5``) and plans the campaign cannot run exit
    with :data:`EXIT_BAD_INPUT`.
    """
    from chekhov_campaign.backends import open_backend
    from chekhov_campaign.store import run_stored_campaign
    from chekhov_run.exceptions import ChekhovRunError
    from chekhov_run.io.artifact import load

    try:
        campaign = campaign_of(line.mode, [load(path) for path in line.artifacts], spec)
        with open_backend(line.workers, line.dask) as backend:
            dashboard = getattr(backend, "dashboard", "")
            if dashboard:
                typer.echo(f"dask dashboard: {dashboard}")
            with progress_bar(sys.stderr.isatty()) as progress:
                stored = run_stored_campaign(
                    campaign,
                    line.out,
                    backend,
                    say=typer.echo,
                    progress=progress,
                    keep_traces=line.keep_traces,
                )
    except (ChekhovRunError, OSError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    typer.echo(stored.summary["table"])
    plot = "" if stored.plot_path is None else f", plot: {stored.plot_path}"
    typer.echo(
        f"{stored.ran} {campaign.unit} run, {stored.skipped} skipped (already on disk); "
        f"runs: {stored.runs_path}, summary: {stored.summary_path}{plot}"
    )
    if stored.report_path is not None:
        typer.echo(f"report: {stored.report_path}")


def _given(ctx: typer.Context, name: str) -> bool:
    """Whether the parameter ``name`` was given (not its default).

    By the source's name: typer may bundle its own click, whose enum is not click's.
    """
    source = ctx.get_parameter_source(name)
    return source is not None and source.name != "DEFAULT"


def campaign_command(
    ctx: typer.Context,
    artifacts: Annotated[
        list[Path],
        typer.Argument(
            help="A compiled plan (.qcp.h5). With --plant biped, several to compare them "
            "under the same draws: one plan per tube kind (qsp-compile --tubes stepwise / "
            "constant), or variants of one walk (the same events: --foothold-region, "
            "--final-step). Each artifact's tube_kind names its columns (+regions with "
            "footholds; :PLAN-NAME when two would share one).",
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
            help="Folder of runs.h5 (the runs, resumed), summary.json, report.html (the "
            "page of the campaign, opens from disk) and runs/<run-id>/run.h5 (kept traces); "
            "on the biped, success.png: success against impulse with the capture-point bound.",
        ),
    ],
    plant: Annotated[
        CampaignPlant,
        typer.Option(
            help="ideal: random state jumps on the exact SISO channels; biped: random pelvis "
            "pushes (and model errors) on the MuJoCo biped."
        ),
    ] = CampaignPlant.ideal,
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
        OnAbort | None,
        typer.Option(
            help="Biped: what runs for 3 s after an abort: step (the capture-point "
            "recovery with up to six capture steps), stand (the same without steps) or "
            "none (the setpoints held). Default step.",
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
    keep_traces: Annotated[
        KeepTraces,
        typer.Option(
            help="Keep the per-tick trace (the format of qcp-run run --log) of the failed "
            "runs, of all, or of none, as DIR/runs/<run-id>/run.h5; DIR/report.html links "
            "each failed run to it and to its plot (qcp-run plot)."
        ),
    ] = KeepTraces.failures,
    dask: Annotated[
        str | None,
        typer.Option(
            help="Run on a dask.distributed scheduler (tcp://host:8786), or local:N for a "
            "LocalCluster of N workers on loopback (every campaign; the workers need "
            "chekhov installed, with MuJoCo for the biped's)."
        ),
    ] = None,
    robot: Annotated[
        str | None,
        typer.Option(
            help="Biped and kick (--ball): the robot, a shipped description's name (biped, "
            "booster_t1) or a robot description file (docs/robots.md), as qcp-run run "
            "--robot; part of the campaign's hash. Default: the home biped.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Run a seeded campaign into a folder: state jumps on the ideal plant, pushes on the biped."""
    given = [name for name in OPTION_MODES if _given(ctx, name)]
    try:  # the command line alone
        mode = mode_of(plant, ball)
        check_options(mode, given)
        line = CommandLine(
            artifacts=tuple(artifacts),
            runs=runs,
            seed=seed,
            out=out,
            mode=mode,
            bins=bins,
            kind=kind,
            impulses=impulses,
            model_errors=model_errors,
            on_abort=on_abort,
            executors=executors,
            outside_runs=outside_runs,
            workers=workers,
            dask=dask,
            keep_traces=keep_traces.value,
            robot=robot,
        )
        spec = spec_of(line)
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(EXIT_USAGE) from None
    run_campaign(line, spec)
