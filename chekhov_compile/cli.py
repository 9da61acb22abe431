"""The ``qsp-compile`` command line: compile, inspect (and more) qualitative state plans."""

from __future__ import annotations

import contextlib
import json
import re
import sys
import time
import traceback
from collections.abc import Iterator
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from chekhov_compile.exceptions import CompileError
from chekhov_run.exceptions import ChekhovRunError
from chekhov_run.io.atomic import atomic_output

if TYPE_CHECKING:
    from chekhov_compile.flowtubes.tubes import ProgressCallback

app = typer.Typer(
    name="qsp-compile",
    help=(
        "Compile a qualitative state plan (YAML) into a qualitative control plan (HDF5).\n\n"
        "qsp-compile PLAN.yaml -o OUT.qcp.h5 compiles; the subcommands below inspect, "
        "check and draw compiled plans."
    ),
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts carry units in brackets, e.g. [m]: print them as-is
)

# Exit codes, one per outcome (README, "Exit codes"); typer itself exits 2 on usage errors.
EXIT_OK = 0  # done
EXIT_BAD_INPUT = 1  # a plan, an artifact or a file to write is bad, missing or unwritable
EXIT_USAGE = 2  # the command line is wrong: an unknown option, a value not allowed
EXIT_INTERNAL = 4  # a bug: the traceback is printed
EXIT_CODES_HELP = (
    "Exit codes: 0 done, 1 bad input (a plan, artifact or file), 2 usage error, 4 internal error."
)


FORMAT_HELP = (
    "Output: 'text' (file:line:col: message lines), 'json' (schemas/check-result.schema.json) "
    "or 'github' (GitHub Actions ::error annotations); docs/ci.md."
)


def _fail(message: str, code: int = EXIT_BAD_INPUT) -> typer.Exit:
    """Print ``message`` on stderr (no traceback) and return the exit to raise."""
    typer.echo(message, err=True)
    return typer.Exit(code)


def default_output(plan: Path) -> Path:
    """Return the default artifact path for ``plan``: ``PLAN.qcp.h5`` beside it."""
    from chekhov_compile.freshness import artifact_name

    return plan.with_name(artifact_name(plan.name))


def _check_format(fmt: str) -> None:
    from chekhov_compile.reporting import FORMATS

    if fmt not in FORMATS:
        raise _fail(f"--format must be one of {', '.join(FORMATS)}, not {fmt!r}", EXIT_USAGE)


def _emit(
    results: list[Any], fmt: str, command: str, last: str | None = None, passed: bool = True
) -> None:
    """Print ``results`` (CheckResult) in ``fmt``; exit 1 when any is not ok."""
    from chekhov_compile.reporting import render

    out, err = render(results, fmt, command, last, passed)
    for line in err:  # the problems first, so that the summary is the last line
        typer.echo(line, err=True)
    for line in out:
        typer.echo(line)
    if not all(r.ok for r in results):
        raise typer.Exit(EXIT_BAD_INPUT)


@contextlib.contextmanager
def _progress_bar(enabled: bool) -> Iterator[ProgressCallback | None]:
    """Yield a progress callback drawing a rich bar on a terminal's stderr (else None)."""
    if not enabled or not sys.stderr.isatty():
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task("flow tubes", total=None)

        def update(round_number: int, done: int, total: int) -> None:
            bar.update(
                task,
                completed=done,
                total=total,
                description=f"flow tubes, round {round_number + 1}",
            )

        yield update


@app.command("compile", epilog=EXIT_CODES_HELP)
def compile_command(
    plan: Annotated[Path, typer.Argument(help="The plan, a YAML file.")],
    output: Annotated[
        Path | None,
        typer.Option("--output", "-o", help="The artifact to write [default: PLAN.qcp.h5]."),
    ] = None,
    method: Annotated[
        str,
        typer.Option(
            help="Cross sections: 'exact' polygons, or 'lp', the paper's LP slicing "
            "(an inner approximation, kept as a baseline)."
        ),
    ] = "exact",
    tubes: Annotated[
        str,
        typer.Option(
            help="'stepwise': viable sections, a setpoint re-chosen every control period; "
            "'constant': the paper's sections, one constant setpoint."
        ),
    ] = "stepwise",
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing on success.")] = False,
    fmt: Annotated[str, typer.Option("--format", help=FORMAT_HELP)] = "text",
) -> None:
    """Compile PLAN into a qualitative control plan (one HDF5 file, written atomically)."""
    from chekhov_compile.artifact_writer import write_artifact
    from chekhov_compile.compiler import compile_file
    from chekhov_compile.flowtubes.tubes import METHODS, TUBE_KINDS

    if method not in METHODS:
        raise _fail(f"--method must be one of {', '.join(METHODS)}, not {method!r}", EXIT_USAGE)
    if tubes not in TUBE_KINDS:
        raise _fail(f"--tubes must be one of {', '.join(TUBE_KINDS)}, not {tubes!r}", EXIT_USAGE)
    if tubes == "stepwise" and method == "lp":
        raise _fail(
            "--method lp computes the paper's constant sections only: "
            "use --tubes constant --method lp",
            EXIT_USAGE,
        )
    _check_format(fmt)
    out = output if output is not None else default_output(plan)
    started = time.perf_counter()
    try:
        with _progress_bar(enabled=not quiet and fmt == "text") as progress:
            compiled = compile_file(plan, method=method, tubes=tubes, progress=progress)
        write_artifact(out, compiled)
    except CompileError as exc:
        if fmt == "text":
            raise _fail(str(exc)) from None
        from chekhov_compile.reporting import CheckResult, compile_error_problems

        failed = CheckResult(str(plan), None, compile_error_problems(exc, str(plan)))
        _emit([failed], fmt, "compile", last="")
    elapsed = time.perf_counter() - started
    line = f"{plan} -> {out}: {compiled.summary()} in {elapsed:.3f} s"
    if fmt == "json":
        from chekhov_compile.reporting import CheckResult

        _emit([CheckResult(str(plan), str(out), detail=line)], fmt, "compile", last="")
    elif not quiet:
        typer.echo(line)


class InspectFormat(StrEnum):
    """What ``qsp-compile inspect`` prints: text, JSON, or text with annotated errors."""

    text = "text"
    json = "json"
    github = "github"


class FinalStep(StrEnum):
    """How ``qsp-compile gait`` lands the walk's last step (``gait.FINAL_STEPS``)."""

    ahead = "ahead"
    together = "together"


class FootholdSides(StrEnum):
    """Which offsets of ``qsp-compile gait --foothold-region`` a landing may take."""

    both = "both"
    away = "away"


@app.command("inspect", epilog=EXIT_CODES_HELP)
def inspect_command(
    artifact: Annotated[Path, typer.Argument(help="A compiled plan (.qcp.h5).")],
    all_edges: Annotated[
        bool,
        typer.Option("--all", help="List every dispatchable edge and every activity's margins."),
    ] = False,
    output_format: Annotated[
        InspectFormat,
        typer.Option(
            "--format",
            help=(
                "text: the summary and margins; json: one JSON document "
                "(schemas/inspect.schema.json: events with both windows, links, activities, "
                "foothold regions), "
                "no margins; github: the text, and an artifact that does not load as a "
                "workflow annotation (::error file=ARTIFACT,...::message) on stdout."
            ),
        ),
    ] = InspectFormat.text,
) -> None:
    """Print a human summary of a compiled plan: events, windows, edges kept, margins.

    Each event's window relative to the start; for a plan with contingent links, beside it
    the window dynamic controllability leaves (where the dispatcher runs the event) and its
    waits. The margins: per activity its sections' areas and thinnest width, and the
    nominal run's (the dispatcher on the ideal plant from the init regions' centres)
    smallest distance to its section's edge, in the artifact's tube kind and in the other
    one, computed here.
    """
    from chekhov_compile.foothold_check import describe_footholds
    from chekhov_compile.margins import format_margins, measure_margins
    from chekhov_run import load
    from chekhov_run.io.summary import describe, summary

    try:
        qcp = load(artifact)
        if output_format is InspectFormat.json:
            typer.echo(json.dumps(summary(qcp), indent=2, allow_nan=False))
            return
        text = describe(qcp, all_edges=all_edges)
        regions = describe_footholds(qcp)
        if regions:
            text += "\n" + regions
    except ChekhovRunError as exc:
        if output_format is InspectFormat.github:
            from chekhov_compile.reporting import Problem

            typer.echo(Problem("bad-artifact", str(exc), file=str(artifact)).github())
            raise typer.Exit(EXIT_BAD_INPUT) from None
        raise _fail(str(exc)) from None
    typer.echo(text)
    if qcp.activities:
        try:
            margins = format_margins(measure_margins(qcp), all_rows=all_edges)
        except ChekhovRunError as exc:  # the plan loads but the runtime cannot run it
            margins = f"margins: no nominal run ({exc})"
        typer.echo(margins)


@app.command("check", epilog=EXIT_CODES_HELP)
def check_command(
    artifact: Annotated[
        Path | None, typer.Argument(help="A compiled plan (.qcp.h5); omit with --plans.")
    ] = None,
    plan: Annotated[
        Path | None,
        typer.Option(
            "--plan",
            help="Also check that ARTIFACT is this plan compiled now: same normalised plan, "
            "compiler and options (--method, --tubes, limits).",
        ),
    ] = None,
    plans: Annotated[
        Path | None,
        typer.Option(
            "--plans",
            help="A folder of plans (*.yaml, *.yml): check each against --artifacts/NAME.qcp.h5 "
            "(freshness only), and list plans without an artifact and artifacts without a plan.",
        ),
    ] = None,
    artifacts: Annotated[
        Path | None, typer.Option("--artifacts", help="The artifacts' folder, with --plans.")
    ] = None,
    method: Annotated[
        str, typer.Option(help="The --method the artifacts must have been compiled with.")
    ] = "exact",
    tubes: Annotated[
        str, typer.Option(help="The --tubes the artifacts must have been compiled with.")
    ] = "stepwise",
    fmt: Annotated[str, typer.Option("--format", help=FORMAT_HELP)] = "text",
    samples: Annotated[
        int, typer.Option(help="Soundness simulations (random states in random sections).")
    ] = 200,
    seed: Annotated[int, typer.Option(help="Seed of the soundness sample.")] = 0,
    solver: Annotated[str, typer.Option(help="qpsolvers backend of the setpoint QP.")] = "daqp",
) -> None:
    """Check a compiled plan: format, source hash, polygons, chains and a soundness sample.

    With --plan, first that the artifact is fresh: compiled from the plan's current text (its
    validated model: comments and layout do not count) by this compiler with the expected
    --method and --tubes (by default what qsp-compile PLAN does). With --plans DIR
    --artifacts DIR, freshness of every plan's artifact in one call. docs/ci.md.
    """
    from chekhov_compile.check import check_artifact
    from chekhov_compile.exceptions import ArtifactCheckError
    from chekhov_compile.freshness import check_folders, check_freshness
    from chekhov_compile.reporting import CheckResult, Problem

    _check_format(fmt)
    if (plans is None) != (artifacts is None):
        raise _fail("--plans and --artifacts go together", EXIT_USAGE)
    if (artifact is None) == (plans is None):
        raise _fail(
            "give either ARTIFACT (with or without --plan) or --plans and --artifacts", EXIT_USAGE
        )
    if plans is not None:
        if plan is not None:
            raise _fail("--plan checks one ARTIFACT: drop it with --plans", EXIT_USAGE)
        assert artifacts is not None
        try:
            results = check_folders(plans, artifacts, method=method, tubes=tubes)
        except NotADirectoryError as exc:
            raise _fail(str(exc)) from None
        _emit(results, fmt, "check", passed=False)
        return
    assert artifact is not None
    if plan is not None:
        result = check_freshness(artifact, plan, method=method, tubes=tubes)
        if not result.ok:
            _emit([result], fmt, "check", last="")
    else:
        result = CheckResult(plan=None, artifact=str(artifact))
    try:
        report = check_artifact(artifact, samples=samples, seed=seed, solver=solver)
    except ArtifactCheckError as exc:
        lines = str(exc).splitlines()
        result.problems = [
            Problem("failed-check", line.strip(), file=str(artifact)) for line in lines[1:]
        ] or [Problem("failed-check", str(exc), file=str(artifact))]
    except (CompileError, ChekhovRunError) as exc:
        message = str(exc).removeprefix(f"{artifact}: ")
        result.problems = [Problem("bad-artifact", message, file=str(artifact))]
    else:
        result.detail = "\n".join(line for line in (result.detail, report.summary()) if line)
    _emit([result], fmt, "check", last="")


@app.command("plot", epilog=EXIT_CODES_HELP)
def plot_command(
    artifact: Annotated[Path, typer.Argument(help="A compiled plan (.qcp.h5).")],
    activity: Annotated[str, typer.Option("--activity", "-a", help="The activity to draw.")],
    output: Annotated[
        Path, typer.Option("--output", "-o", help="The image to write (.png, .svg, .pdf).")
    ],
    view: Annotated[
        str, typer.Option(help="'phase': sections in the (y, y') plane; '3d': over time.")
    ] = "phase",
    initial: Annotated[
        bool,
        typer.Option(
            "--initial", help="Draw the initial cross sections per successor duration instead."
        ),
    ] = False,
    compare: Annotated[
        bool,
        typer.Option(
            "--compare",
            help="Also draw the other tube kind's sections (computed around the same tube "
            "goals), dashed; with the tube views, not --initial.",
        ),
    ] = False,
) -> None:
    """Draw an activity's flow tube (the paper's Figs. 10 and 11)."""
    from chekhov_compile.plot import SUFFIXES, VIEWS, plot_initial_sections, plot_tube
    from chekhov_run import load

    if view not in VIEWS:
        raise _fail(f"--view must be one of {', '.join(VIEWS)}, not {view!r}", EXIT_USAGE)
    if output.suffix.lower() not in SUFFIXES:
        raise _fail(f"--output must end in {', '.join(SUFFIXES)}, not {output.name!r}", EXIT_USAGE)
    if compare and initial:
        raise _fail("--compare draws over the tube views only: drop --initial", EXIT_USAGE)
    try:
        qcp = load(artifact)
        if initial:
            written = plot_initial_sections(qcp, activity, output)
        else:
            written = plot_tube(qcp, activity, output, view=view, compare=compare)
    except (ChekhovRunError, ValueError, OSError) as exc:
        raise _fail(f"{artifact}: {exc}" if isinstance(exc, ValueError) else str(exc)) from None
    typer.echo(f"{written}")


def _attribute_docs(doc: str) -> dict[str, str]:
    """Return each entry of a docstring's ``Attributes:`` section, joined on one line."""
    described: dict[str, str] = {}
    name = None
    for line in doc.split("Attributes:", 1)[-1].splitlines():
        entry = re.match(r"^ {8}([a-z_][a-z0-9_]*): (.*)$", line)
        if entry:
            name = entry.group(1)
            described[name] = entry.group(2)
        elif name is not None and line.startswith(" " * 12):
            described[name] += " " + line.strip()
    return described


def _gait_help() -> str:
    """Return the help of ``qsp-compile gait``: one paragraph per parameter, from its docstring."""
    import dataclasses

    from chekhov_compile.gait import GaitParameters
    from chekhov_compile.kick import KickParameters

    lines = [
        "Write a walking plan (the paper's Fig. 5 structure) as YAML.\n\n"
        "Every gait parameter is an option, e.g. qsp-compile gait --steps 10 "
        "--step-length 0.2 -o plans/walk-10-steps.yaml. The parameters:\n"
    ]
    described = _attribute_docs(GaitParameters.__doc__ or "")
    for f in dataclasses.fields(GaitParameters):
        lines.append(f"--{f.name.replace('_', '-')}: {described.get(f.name, '')}")
    lines.append(
        "--kick: walk --steps steps (default 2 with --kick), then kick a rolling ball whose "
        "arrival the world picks (docs/kick.md), e.g. qsp-compile gait --kick --steps 2 -o "
        "plans/walk-and-kick.yaml. With --kick, also:"
    )
    described = _attribute_docs(KickParameters.__doc__ or "")
    for f in dataclasses.fields(KickParameters):
        lines.append(f"--{f.name.replace('_', '-')}: {described.get(f.name, '')}")
    return "\n\n".join(lines)


def parse_gait_options(args: list[str], kick: bool = False) -> dict[str, Any]:
    """Turn ``--field-name VALUE`` pairs into GaitParameters keyword arguments.

    Args:
        args: the options.
        kick: also accept the KickParameters fields (``qsp-compile gait --kick``).

    Raises:
        ValueError: an unknown option, a missing value, or a value of the wrong type.
    """
    import dataclasses

    from chekhov_compile.gait import GaitParameters

    types = {f.name: f.type for f in dataclasses.fields(GaitParameters)}
    if kick:
        from chekhov_compile.kick import KickParameters

        types |= {f.name: f.type for f in dataclasses.fields(KickParameters)}
    options: dict[str, Any] = {}
    rest = list(args)
    while rest:
        word = rest.pop(0)
        key, has_value, value = word.partition("=")
        field_name = key.removeprefix("--").replace("-", "_")
        if not key.startswith("--") or field_name not in types:
            known = ", ".join("--" + n.replace("_", "-") for n in types)
            raise ValueError(f"unknown gait option {key!r}; the options are: {known}")
        if not has_value:
            if not rest:
                raise ValueError(f"gait option {key} needs a value")
            value = rest.pop(0)
        kind = types[field_name]
        is_int = kind in (int, "int")
        try:
            options[field_name] = int(value) if is_int else float(value)
        except ValueError:
            expected = "an integer" if is_int else "a number"
            raise ValueError(f"gait option {key} must be {expected}, not {value!r}") from None
    return options


@app.command(
    "gait",
    help=_gait_help(),
    epilog=EXIT_CODES_HELP,
    context_settings={"allow_extra_args": True, "ignore_unknown_options": True},
)
def gait_command(
    ctx: typer.Context,
    output: Annotated[Path, typer.Option("--output", "-o", help="The plan file to write.")],
    name: Annotated[
        str | None, typer.Option(help="The plan's name [default: the output's stem].")
    ] = None,
    kick: Annotated[
        bool, typer.Option("--kick", help="Walk, then kick a rolling ball (docs/kick.md).")
    ] = False,
    robot: Annotated[
        str | None,
        typer.Option(
            help="Size the walk (and with --kick, the walk to the ball) to a robot: a "
            "shipped description's name (biped, booster_t1) or a robot description file "
            "(docs/robots.md): its sole, hip width, leg length (step length, swing reach) "
            "and a CM height its legs can step at; every option given still overrides."
        ),
    ] = None,
    foothold_region: Annotated[
        str | None,
        typer.Option(
            "--foothold-region",
            metavar="DX,DY",
            help="Foothold regions: every landing may be offset by x in [-DX, DX], y in "
            "[-DY, DY] [m] from its nominal point, relative to the landing before it, "
            'clipped by leg reach and self-collision (docs/walking.md, "Foothold '
            'regions"), e.g. 0.08,0.05.',
        ),
    ] = None,
    foothold_sides: Annotated[
        FootholdSides,
        typer.Option(
            "--foothold-sides",
            help="With --foothold-region: both (the whole box) or away (only the offsets "
            "away from the back foot, forward and outwards: the double supports' ZMP "
            "spans then need no shrinking).",
        ),
    ] = FootholdSides.both,
    final_step: Annotated[
        FinalStep,
        typer.Option(
            "--final-step",
            help="How the last step lands: ahead (a step ahead, the feet a step apart at "
            "the stop) or together (alongside the stance foot: the walk stops with the "
            "feet side by side, the final double support's ZMP spans a box inside the "
            "soles' hull; docs/walking.md, 'The final step').",
        ),
    ] = FinalStep.ahead,
) -> None:
    """Write a walking plan generated from gait parameters."""
    from chekhov_compile.gait import HOME_MAX_STEP, FootholdRegions, GaitParameters, generate_gait

    plan_name = name if name is not None else output.name.split(".")[0]
    sized: dict[str, Any] = {}
    kick_sized: dict[str, Any] = {}
    reach = HOME_MAX_STEP
    if robot is not None:
        sized, kick_sized, reach = _robot_sizes(robot, kick)
    try:
        if foothold_region is None and foothold_sides is not FootholdSides.both:
            raise ValueError("--foothold-sides needs --foothold-region DX,DY")
        regions = (
            None
            if foothold_region is None
            else FootholdRegions.parse(
                foothold_region, reach, away=foothold_sides is FootholdSides.away
            )
        )
        if regions is not None and kick:
            raise ValueError("--foothold-region with --kick: the kick plan has fixed footholds")
        if final_step is not FinalStep.ahead and kick:
            raise ValueError("--final-step together with --kick: the kick plan's last step kicks")
        options = parse_gait_options(list(ctx.args), kick=kick)
        if kick:
            import dataclasses

            from chekhov_compile.kick import KickParameters, generate_kick

            kick_fields = {f.name for f in dataclasses.fields(KickParameters)}
            kick_options = kick_sized | {k: v for k, v in options.items() if k in kick_fields}
            gait_options = sized | {k: v for k, v in options.items() if k not in kick_fields}
            gait_options.setdefault("steps", 2)
            defaults = (GaitParameters(**sized), KickParameters(**kick_sized))
            text = generate_kick(
                GaitParameters(**gait_options),
                KickParameters(**kick_options),
                plan_name,
                robot,
                defaults if robot is not None else None,
            )
        elif robot is not None:
            text = generate_gait(
                GaitParameters(**(sized | options)),
                plan_name,
                robot,
                GaitParameters(**sized),
                regions,
                final_step.value,
            )
        else:
            text = generate_gait(
                GaitParameters(**options), plan_name, regions=regions, final_step=final_step.value
            )
    except ValueError as exc:  # the gait options are the command line
        raise _fail(f"qsp-compile gait: {exc}", EXIT_USAGE) from None
    try:
        with atomic_output(output) as tmp:
            tmp.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise _fail(f"qsp-compile gait: {exc}") from None
    typer.echo(f"wrote {output}")


def _robot_sizes(robot: str, kick: bool = False) -> tuple[dict[str, Any], dict[str, Any], float]:
    """Load ``--robot``; return its gait sizes, with ``kick`` its kick's, and its reach [m].

    :func:`~chekhov_compile.gait.robot_gait_defaults`,
    :func:`~chekhov_compile.kick.robot_kick_defaults`; the reach
    (``Robot.max_step_length``) bounds the foothold regions.

    Raises:
        typer.Exit: an unknown name (usage, 2) or a bad description (1), one line each.
    """
    from chekhov_compile.gait import robot_gait_defaults
    from chekhov_compile.kick import robot_kick_defaults
    from chekhov_run.exceptions import ChekhovRunError, RobotDescriptionError
    from chekhov_run.plants.biped.loading import description_path, load_robot

    try:
        description_path(robot)
    except RobotDescriptionError as exc:
        raise _fail(f"qsp-compile gait: --robot: {exc}", EXIT_USAGE) from None
    try:
        loaded = load_robot(robot)
        reach = round(float(loaded.max_step_length), 3)
        return robot_gait_defaults(loaded), robot_kick_defaults(loaded) if kick else {}, reach
    except (ChekhovRunError, ValueError) as exc:
        raise _fail(f"qsp-compile gait: --robot: {exc}") from None


def main(argv: list[str] | None = None) -> None:
    """Entry point: ``qsp-compile PLAN ...`` is short for ``qsp-compile compile PLAN ...``."""
    args = list(sys.argv[1:] if argv is None else argv)
    commands = {command.name for command in app.registered_commands}
    if args and args[0] not in commands and not args[0].startswith("-"):
        args.insert(0, "compile")
    try:
        app(args=args, prog_name="qsp-compile")
    except Exception:  # a bug, not bad input: show it, and exit with a code of its own
        traceback.print_exc()
        typer.echo(
            "qsp-compile: internal error (a bug): please report the traceback above", err=True
        )
        raise SystemExit(EXIT_INTERNAL) from None
