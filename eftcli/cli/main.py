"""Entry point of the ``eft`` command: the root typer app, its command modules and error
handling.

The command modules are listed once, in :data:`COMMAND_MODULES`, and imported only when one
of their commands is run (``eft simulate ...`` imports :mod:`eftcli.cli.simulate` alone) or
when the commands are listed (``eft --help``).  Heavy libraries (numpy, scipy, pandas,
matplotlib, h5py, numba) are imported only inside the commands that need them, so
``eft --help`` and ``eft <command> --help`` start fast.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Iterator, MutableMapping
from importlib import import_module
from typing import Any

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


#: The command modules of ``eft`` (``eftcli.cli.<module>``, each with a ``register(app)``)
#: and the top-level commands and groups each adds, in the order ``eft --help`` lists them.
#: One line per module.
COMMAND_MODULES: dict[str, tuple[str, ...]] = {
    "config": ("config",),
    "records": ("make-command", "make-sweep", "show"),
    "screen": ("screen",),
    "identify": ("identify",),
    "design": ("design", "check"),
    "export": ("export",),
    "simulate": ("simulate", "synth"),
    "posttest": ("test", "evaluate", "diagnose", "actuator-effect", "compare"),
    "store": ("store",),
    "report": ("report",),
    "run": ("run",),
}


def _with_default(option: Any) -> Any:
    """A group's ``--help`` flag, given a default: typer's has none, and its missing value
    (None) goes through typer's pydantic coercion, which imports pydantic (0.1-0.2 s) on every
    ``eft <group> [<command>] --help``."""
    if option is not None and option.default is None:
        option.default = False
    return option


def _with_help_flag(commands: dict[str, Any]) -> dict[str, Any]:
    """Each group among ``commands`` (at any depth) with its ``--help`` flag defaulted."""
    from types import MethodType

    for cmd in commands.values():
        if isinstance(cmd, TyperGroup):
            plain = type(cmd).get_help_option
            cmd.get_help_option = MethodType(
                lambda self, ctx, f=plain: _with_default(f(self, ctx)), cmd
            )
            _with_help_flag(cmd.commands)
    return commands


def module_commands(module: str) -> dict[str, Any]:
    """The click commands that ``eftcli.cli.<module>`` registers, by name (imports it)."""
    from typer.main import get_group

    sub = typer.Typer(rich_markup_mode=None, add_completion=False)
    import_module(f"{__package__}.{module}").register(sub)
    return _with_help_flag(dict(get_group(sub).commands))


class _Commands(MutableMapping):
    """The root group's commands, each module imported when one of its commands is looked up.

    Looking up a name imports the module :data:`COMMAND_MODULES` gives for it; iterating (the
    command list of ``eft --help``) imports them all, in the table's order.
    """

    def __init__(self, initial: MutableMapping[str, Any]) -> None:
        self._loaded: dict[str, Any] = dict(initial)
        self._pending = [m for m in COMMAND_MODULES]

    def _load(self, module: str) -> None:
        if module in self._pending:
            self._pending.remove(module)
            self._loaded.update(module_commands(module))

    def _load_all(self) -> None:
        for module in list(self._pending):
            self._load(module)

    def __getitem__(self, name: str) -> Any:
        if name not in self._loaded:
            owner = next((m for m in self._pending if name in COMMAND_MODULES[m]), None)
            if owner is not None:
                self._load(owner)
            if name not in self._loaded:
                self._load_all()  # a command the table does not name: look everywhere
        return self._loaded[name]

    def __setitem__(self, name: str, command: Any) -> None:
        self._loaded[name] = command

    def __delitem__(self, name: str) -> None:
        del self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        # as typer lists a root app's: the commands, then the groups, each in table order
        self._load_all()
        order = [n for names in COMMAND_MODULES.values() for n in names]

        def key(name: str) -> tuple[bool, int]:
            group = hasattr(self._loaded[name], "commands")
            return group, order.index(name) if name in order else len(order)

        return iter(sorted(self._loaded, key=key))

    def __len__(self) -> int:
        self._load_all()
        return len(self._loaded)


class EftGroup(TyperGroup):
    """Root command group: turns every :class:`EftError` into one line and exit code 2.

    Usage errors of the option parser (a bad number, an unknown choice, a missing option)
    are also printed as one ``error:`` line naming the option, with exit code 2; file-system
    failures (``OSError``: disk full, permission) and running out of memory likewise.  Any
    other exception is a bug: one ``internal error:`` line and exit code 3.  Its
    commands come from :data:`COMMAND_MODULES`, each module imported when first needed.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.commands = _Commands(self.commands)

    def get_help_option(self, ctx):  # type: ignore[no-untyped-def]
        return _with_default(super().get_help_option(ctx))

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


def run() -> None:
    """Console-script entry point (``eft``)."""
    app(prog_name="eft")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run())
