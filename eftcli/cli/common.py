"""Options and helpers shared by every ``eft`` command (defined once here).

* :data:`FORCE` - the ``--force`` option allowing an existing output to be replaced.
* :data:`CONFIG` - the ``--config`` option naming the system file.
* :data:`COMPENSATION`, :data:`LEVEL`, :data:`LEAKAGE_RANGE` - the options of ``eft check``
  that ``eft screen`` and ``make-command --pga max`` evaluate too (:func:`leakage_bounds`
  parses the last).
* :func:`console` / :func:`print_table` - rich summaries on standard output.
* :func:`command_line` - the command line, for provenance records.
"""

from __future__ import annotations

import contextvars
import shlex
import sys
from collections.abc import Iterable, Sequence
from enum import StrEnum
from pathlib import Path
from typing import Any

import typer

FORCE = typer.Option(False, "--force", help="Overwrite existing output files.")
CONFIG = typer.Option(..., "--config", "-c", help="System file (TOML; kip, in, s, ksi, in^3/s).")
CONFIG_OPTIONAL = typer.Option(
    None, "--config", "-c", help="System file (TOML; kip, in, s, ksi, in^3/s)."
)
PLOT = typer.Option(None, "--plot", help="Also write a figure to this PNG file.")
STORE = typer.Option(None, "--store", help="Also record the result in this campaign file (HDF5).")


class CheckCompensation(StrEnum):
    """Compensation the DSP will run (Sections 6.3-6.4)."""

    nonlinear = "nonlinear"
    linear = "linear"
    none = "none"


COMPENSATION = typer.Option(
    CheckCompensation.nonlinear, "--compensation", help="Compensation the DSP will run."
)
LEVEL = typer.Option(1.0, "--level", help="Compensation level, fraction.")
LEAKAGE_RANGE = typer.Option(
    None,
    "--leakage-range",
    help="Leakage of the robust corners START:STOP (in^3/s/ksi); default [uncertainty] "
    "leakage_min/max (4/5.5 and 8/5.5 of C_l, Eq. 4.8).",
)


def leakage_bounds(text: str | None) -> tuple[float, float] | None:
    """``--leakage-range START:STOP`` as the (smallest, largest) leakage, in^3/s/ksi."""
    if text is None:
        return None
    from ..design.stability import parse_range

    r = parse_range(text)
    return float(r[0]), float(r[-1])


def console():  # -> rich.console.Console
    """The rich console used for summaries (standard output, no colour when not a terminal)."""
    import shutil

    from rich.console import Console

    # Wide enough for the tables when output goes to a file or a pipe (make logs, tests).
    width = max(shutil.get_terminal_size((130, 40)).columns, 100)
    return Console(highlight=False, width=width)


def fmt(value: Any, digits: int = 5) -> str:
    """Format a number for a summary table (``digits`` significant digits)."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    from rich.markup import escape

    return escape(str(value))  # "[s]" is a unit here, not console markup


def print_table(
    title: str,
    rows: Iterable[Sequence[Any]],
    columns: Sequence[str] = ("quantity", "value", "unit"),
) -> None:
    """Print a rich table of ``rows`` (each a sequence matching ``columns``)."""
    from rich.markup import escape
    from rich.table import Table

    table = Table(title=escape(title), title_justify="left")
    for i, col in enumerate(columns):
        table.add_column(
            escape(col), justify="right" if i and col in ("value", "margin") else "left"
        )
    for row in rows:
        table.add_row(*(fmt(v) for v in row))
    console().print(table)


def note(message: str) -> None:
    """Print one informational line of a summary (brackets printed as they are)."""
    from rich.markup import escape

    console().print(escape(message))


def warn(message: str) -> None:
    """Print a warning line that must not be missed (bold red on a terminal)."""
    from rich.markup import escape

    console().print(f"[bold red]warning: {escape(message)}[/]")


#: The arguments of a command run in-process (by ``eft run``), which ``sys.argv`` does not hold.
INVOKED_ARGS: contextvars.ContextVar[tuple[str, ...] | None] = contextvars.ContextVar(
    "eft_invoked_args", default=None
)


def command_line() -> str:
    """The command line that invoked ``eft`` (for provenance)."""
    args = INVOKED_ARGS.get()
    if args is not None:
        return shlex.join(["eft", *args])
    return shlex.join(["eft", *sys.argv[1:]]) if sys.argv else "eft"


def check_outputs(force: bool, *outputs: Path | None, store: Path | None = None) -> None:
    """Validate, before any work, everything a command will write (``None`` entries skipped).

    Each command calls this first, so that a command that fails writes nothing: outputs
    that exist without ``--force``, one file named for two outputs, and a ``--store``
    campaign file that cannot take a version (:func:`check_store`) are refused here.
    """
    from ..errors import OptionError
    from ..fileio import check_output

    given = [p for p in outputs if p is not None]
    for p in given:
        check_output(p, force)
    seen: set[Path] = set()
    for p in given:
        key = p.resolve()
        if key in seen:
            raise OptionError(f"{p}: named for two outputs of this command")
        seen.add(key)
    check_store(store)


def check_store(store: Path | None) -> None:
    """Refuse, before any work, a ``--store`` campaign file that cannot take a version: its
    directory missing or not writable, the file damaged or not a campaign file
    (:func:`eftcli.store.check_writable`)."""
    if store is None:
        return
    from ..errors import EftError
    from ..store import check_writable

    try:
        check_writable(store)
    except EftError as exc:
        text = str(exc)
        raise type(exc)(
            f"--store {text}" if text.startswith(str(store)) else f"--store {store}: {text}"
        ) from None


def write_result(out: Path | None, result: dict[str, Any], force: bool) -> None:
    """Write a command's result as JSON (when ``--out`` is given) and say so."""
    if out is None:
        return
    from ..fileio import write_json

    write_json(out, result, force)
    note(f"wrote {out}")


def record_step(
    store: Path | None,
    step: str,
    result: Any,
    units: dict[str, str] | None = None,
    inputs: Iterable[Path | str | None] = (),
    tables: dict[str, Any] | None = None,
    *,
    outputs: Iterable[Path | str | None] = (),
    status: str = "ok",
) -> None:
    """Record a result in the campaign file given by ``--store`` (nothing when it is ``None``).

    ``result`` is a :class:`eftcli.results.Result` (its values, units and tables are
    recorded: :meth:`~eftcli.results.Result.to_record`) or a plain dict with its ``units``
    and ``tables``.
    """
    if store is None:
        return
    from ..results import Result
    from ..store import record_result

    if isinstance(result, Result):
        rec = result.to_record()
        values, units, tables = rec.result, {**rec.units, **(units or {})}, rec.tables
    else:
        values, units = result, units or {}
    where = record_result(
        store,
        step,
        values,
        units=units,
        inputs=[str(p) for p in inputs if p is not None],
        command_line=command_line(),
        tables=tables,
        outputs=[str(p) for p in outputs if p is not None],
        status=status,
    )
    note(f"recorded in {store}:{where}")
