"""The typer application that every command module registers with."""

from __future__ import annotations

import logging
import sys
from typing import Annotated, NoReturn

import typer

__all__ = ["app", "fail"]

app = typer.Typer(
    name="teleweld",
    help="Manual remote robot welding with trajectory extrapolation.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root(
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Log at DEBUG level.")] = False,
) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    logging.getLogger("matplotlib").setLevel(logging.WARNING)


def fail(message: str) -> NoReturn:
    """Print one clear line on stderr and exit with code 2 (bad input, never a traceback)."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)
