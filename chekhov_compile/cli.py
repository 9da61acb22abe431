"""The ``qsp-compile`` command line: compile, inspect (and more) qualitative state plans."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from chekhov_compile.exceptions import CompileError
from chekhov_run.exceptions import ChekhovRunError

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
)


def _fail(message: str) -> typer.Exit:
    """Print ``message`` on stderr (no traceback) and return the exit to raise."""
    typer.echo(message, err=True)
    return typer.Exit(1)


def default_output(plan: Path) -> Path:
    """Return the default artifact path for ``plan``: ``PLAN.qcp.h5`` beside it."""
    name = plan.name
    for suffix in (".yaml", ".yml"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
    return plan.with_name(name + ".qcp.h5")


@app.command("compile")
def compile_command(
    plan: Annotated[Path, typer.Argument(help="The plan, a YAML file.")],
    output: Annotated[
        Path | None,
        typer.Option("--output", "-o", help="The artifact to write [default: PLAN.qcp.h5]."),
    ] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing on success.")] = False,
) -> None:
    """Compile PLAN into a qualitative control plan (one HDF5 file, written atomically)."""
    from chekhov_compile.artifact_writer import write_artifact
    from chekhov_compile.compiler import compile_file

    out = output if output is not None else default_output(plan)
    started = time.perf_counter()
    try:
        compiled = compile_file(plan)
        write_artifact(out, compiled)
    except CompileError as exc:
        raise _fail(str(exc)) from None
    elapsed = time.perf_counter() - started
    if not quiet:
        typer.echo(f"{plan} -> {out}: {compiled.summary()} in {elapsed:.3f} s")


@app.command("inspect")
def inspect_command(
    artifact: Annotated[Path, typer.Argument(help="A compiled plan (.qcp.h5).")],
    all_edges: Annotated[
        bool, typer.Option("--all", help="List every dispatchable edge, however many.")
    ] = False,
) -> None:
    """Print a human summary of a compiled plan: events, windows, edges kept."""
    from chekhov_run import load
    from chekhov_run.summary import describe

    try:
        qcp = load(artifact)
    except ChekhovRunError as exc:
        raise _fail(str(exc)) from None
    typer.echo(describe(qcp, all_edges=all_edges))


@app.command("check")
def check_command(
    artifact: Annotated[Path, typer.Argument(help="A compiled plan (.qcp.h5).")],
    samples: Annotated[
        int, typer.Option(help="Soundness simulations (random states in random sections).")
    ] = 200,
    seed: Annotated[int, typer.Option(help="Seed of the soundness sample.")] = 0,
    solver: Annotated[str, typer.Option(help="qpsolvers backend of the setpoint QP.")] = "daqp",
) -> None:
    """Check a compiled plan: format, source hash, polygons, chains and a soundness sample."""
    from chekhov_compile.check import check_artifact

    try:
        report = check_artifact(artifact, samples=samples, seed=seed, solver=solver)
    except (CompileError, ChekhovRunError) as exc:
        raise _fail(str(exc)) from None
    typer.echo(report.summary())


def main(argv: list[str] | None = None) -> None:
    """Entry point: ``qsp-compile PLAN ...`` is short for ``qsp-compile compile PLAN ...``."""
    args = list(sys.argv[1:] if argv is None else argv)
    commands = {command.name for command in app.registered_commands}
    if args and args[0] not in commands and not args[0].startswith("-"):
        args.insert(0, "compile")
    app(args=args, prog_name="qsp-compile")
