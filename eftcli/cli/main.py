"""Entry point of the ``eft`` command: the root typer app and error handling.

Heavy libraries (scipy, pandas, matplotlib, h5py, numba) are imported only inside the
commands that need them, so ``eft --help`` starts fast.
"""

from __future__ import annotations

import os
import sys

import typer
from typer.core import TyperGroup

from .._version import __version__
from ..errors import EftError
from .exit_codes import EXIT_INPUT


def _report_error(exc: BaseException) -> None:
    message = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    typer.echo(f"error: {message}", err=True)


class EftGroup(TyperGroup):
    """Root command group: turns every :class:`EftError` into one line and exit code 2.

    Usage errors of the option parser (a bad number, an unknown choice, a missing option)
    are also printed as one ``error:`` line naming the option, with exit code 2.
    """

    def main(self, *args, standalone_mode: bool = True, **kwargs):  # type: ignore[no-untyped-def,override]
        # The command line only writes figures to files: matplotlib's non-interactive Agg
        # backend, whatever the environment asks for (the library never chooses one).
        os.environ["MPLBACKEND"] = "Agg"
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            rv = super().main(*args, standalone_mode=False, **kwargs)
        except Exception as exc:
            # The parser's exceptions (vendored by typer) carry format_message and exit_code.
            if type(exc).__name__ == "NoArgsIsHelpError":  # `eft` alone: the help text
                typer.echo(exc.format_message())  # type: ignore[attr-defined]
                sys.exit(exc.exit_code)  # type: ignore[attr-defined]
            if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):
                typer.echo(f"error: {exc.format_message()} (see --help)", err=True)
                sys.exit(exc.exit_code)
            if type(exc).__name__ == "Abort":
                typer.echo("aborted", err=True)
                sys.exit(1)
            raise
        sys.exit(rv if isinstance(rv, int) else 0)

    def invoke(self, ctx):  # type: ignore[no-untyped-def]
        try:
            return super().invoke(ctx)
        except EftError as exc:
            _report_error(exc)
            raise typer.Exit(EXIT_INPUT) from None
        except OSError as exc:
            # File-system failures (disk full, permission) are input/environment problems.
            _report_error(exc)
            raise typer.Exit(EXIT_INPUT) from None


app = typer.Typer(
    cls=EftGroup,
    name="eft",
    help=(
        "Effective Force Testing (EFT) of SDOF structures: the Appendix 3 lab procedure as "
        "commands. Units: kip, in, s, ksi, in^3/s; mass in kip*s^2/in; g = 386.1 in/s^2."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"eft {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Effective Force Testing (EFT): identification, design, command files, DSP export, simulation."""


def _register() -> None:
    # Each module adds its commands to the root app; imports stay light (no scipy etc.).
    from . import (
        config,
        design,
        export,
        identify,
        posttest,
        records,
        report,
        run,
        screen,
        simulate,
        store,
    )

    for module in (
        config,
        records,
        screen,
        identify,
        design,
        export,
        simulate,
        posttest,
        store,
        report,
        run,
    ):
        module.register(app)


_register()


def run() -> None:
    """Console-script entry point (``eft``)."""
    app(prog_name="eft")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run())
