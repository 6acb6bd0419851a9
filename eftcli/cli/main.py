"""Entry point of the ``eft`` command: the root typer app and error handling.

Heavy libraries (scipy, pandas, matplotlib, h5py, numba) are imported only inside the
commands that need them, so ``eft --help`` starts fast.
"""

from __future__ import annotations

import os
import sys
import warnings

import typer
from typer.core import TyperGroup

from .._version import __version__
from ..errors import EftError
from .exit_codes import EXIT_INPUT, EXIT_INTERNAL

#: Longest ``error:`` line printed (a message quoting a huge input is cut here).
MAX_MESSAGE_CHARS = 1000

# NumPy's floating-point warnings ("overflow encountered in ...") are not messages for the
# user: every reader checks its numbers and every writer refuses NaN and infinity, so a
# non-finite intermediate ends as an error naming the input, not as stray stderr lines.
_NUMPY_FP_WARNINGS = r"(overflow|underflow|invalid value|divide by zero) encountered"


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    line = text.splitlines()[0].strip() if text else type(exc).__name__
    if len(line) > MAX_MESSAGE_CHARS:
        line = line[: MAX_MESSAGE_CHARS - 3] + "..."
    return line


def _report_error(exc: BaseException) -> None:
    typer.echo(f"error: {_one_line(exc)}", err=True)


def _report_internal(exc: BaseException) -> None:
    """An exception eftcli did not foresee: a bug, reported as such in one line (exit 3)."""
    typer.echo(
        f"internal error: {type(exc).__name__}: {_one_line(exc)} "
        "(a bug in eftcli: please report it with the command line)",
        err=True,
    )


def _is_control_flow(exc: BaseException) -> bool:
    """typer's own exceptions (exit, abort, usage errors) pass through the error handler."""
    from typer.exceptions import Abort, Exit, TyperException

    return isinstance(exc, Exit | Abort | TyperException)


class EftGroup(TyperGroup):
    """Root command group: turns every :class:`EftError` into one line and exit code 2.

    Usage errors of the option parser (a bad number, an unknown choice, a missing option)
    are also printed as one ``error:`` line naming the option, with exit code 2; file-system
    failures (``OSError``: disk full, permission) and running out of memory likewise.  Any
    other exception is a bug: one ``internal error:`` line and exit code 3.
    """

    def main(self, *args, standalone_mode: bool = True, **kwargs):  # type: ignore[no-untyped-def,override]
        # The command line only writes figures to files: matplotlib's non-interactive Agg
        # backend, whatever the environment asks for (the library never chooses one).
        os.environ["MPLBACKEND"] = "Agg"
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", _NUMPY_FP_WARNINGS, RuntimeWarning)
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
                sys.exit(130)  # interrupted (Ctrl-C); never 1, which means "limit exceeded"
            if isinstance(exc, EftError | OSError | MemoryError):
                _report_error(exc)
                sys.exit(EXIT_INPUT)
            _report_internal(exc)
            sys.exit(EXIT_INTERNAL)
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
        except MemoryError:
            typer.echo("error: out of memory (an input too large for this machine?)", err=True)
            raise typer.Exit(EXIT_INPUT) from None
        except Exception as exc:
            if _is_control_flow(exc):
                raise
            _report_internal(exc)
            raise typer.Exit(EXIT_INTERNAL) from None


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
