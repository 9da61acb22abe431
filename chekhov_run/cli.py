"""The ``qcp-run`` command line: load a qualitative control plan and dispatch it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from chekhov_run.artifact import load
from chekhov_run.exceptions import ChekhovRunError
from chekhov_run.summary import describe

app = typer.Typer(
    name="qcp-run",
    help="Load a qualitative control plan (.qcp.h5, written by qsp-compile) and dispatch it.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)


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


def main() -> None:
    """Entry point of the ``qcp-run`` console script."""
    app(prog_name="qcp-run")
