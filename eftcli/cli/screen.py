"""``eft screen``: which records the equipment can run, and at what largest scale."""

from __future__ import annotations

from pathlib import Path

import typer

from .common import CONFIG, FORCE, check_outputs, console, note, warn
from .exit_codes import EXIT_INPUT
from .records import RECORD_DT, UNITS, Units


def register(app: typer.Typer) -> None:
    """Add ``screen`` to the root app."""
    app.command("screen")(screen)


def screen(
    paths: list[Path] = typer.Argument(
        ..., help="Record files or folders (searched recursively; any mix of formats)."
    ),
    config: Path = CONFIG,
    flow: Path | None = typer.Option(
        None, "--flow", help="Identified flow table (CSV) for the spool-opening check."
    ),
    out: Path | None = typer.Option(None, "--out", "-o", help="Write the table as CSV."),
    html: Path | None = typer.Option(None, "--html", help="Write the table as an HTML page."),
    dt: float = typer.Option(0.002, "--dt", help="Command time step, s."),
    taper: float = typer.Option(0.5, "--taper", help="Cosine taper at a non-zero end, s."),
    units: Units | None = UNITS,
    record_dt: float | None = RECORD_DT,
    all_components: bool = typer.Option(
        False,
        "--all-components",
        help="One row per component of multi-component files (default: the governing one).",
    ),
    workers: int | None = typer.Option(
        None, "--workers", help="Processes (default: the CPUs available)."
    ),
    force: bool = FORCE,
) -> None:
    """Largest scale factor (and PGA, g) of each record whose effective-force command passes
    every limit of `eft check`, with the limit that binds first; PGA, Arias intensity (in/s),
    D5-95 (s), Sa and Fourier amplitude at f_n.  Units: kip, in, s; g = 386.1 in/s^2."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from ..config import load_system
    from ..fileio import write_text
    from ..screen import ScreenOptions, screen_records, to_csv, to_html

    check_outputs(force, out, html)
    cfg = load_system(config)
    curve = None
    if flow is not None:
        from ..flowtable import read_flow_table

        curve = read_flow_table(flow)
    options = ScreenOptions(
        dt=dt,
        taper=taper,
        units=units.value if units else None,
        record_dt=record_dt,
        all_components=all_components,
    )
    with Progress(
        TextColumn("screening"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("{task.description}"),
        console=console(),
        transient=True,
    ) as bar:
        task = bar.add_task("", total=None)

        def progress(done: int, total: int, path: Path) -> None:
            bar.update(task, completed=done, total=total, description=path.name)

        result = screen_records(paths, cfg, curve, options, workers=workers, on_progress=progress)
    _print(result)
    if out is not None:
        write_text(out, to_csv(result), force)
        note(f"wrote {out}")
    if html is not None:
        write_text(html, to_html(result), force)
        note(f"wrote {html}")
    if result.failed == result.files:
        warn(f"none of the {result.files} files could be screened")
        raise typer.Exit(EXIT_INPUT)
    if result.failed:
        warn(f"{result.failed} of {result.files} files could not be screened (listed above)")


def _print(result) -> None:  # result: eftcli.screen.Screening
    from rich.markup import escape
    from rich.table import Table

    from .common import fmt

    table = Table(
        title=f"Records by largest passing PGA (f_n = {result.natural_frequency:.4g} Hz, flow: {escape(result.flow_curve)})",
        title_justify="left",
    )
    cols = [
        ("file", "", "left"),
        ("format", "", "left"),
        ("component", "", "left"),
        ("PGA", "g", "right"),
        ("D5-95", "s", "right"),
        ("Sa(f_n)", "g", "right"),
        ("max scale", "", "right"),
        ("max PGA", "g", "right"),
        ("binding limit", "", "left"),
    ]
    for name, unit, just in cols:
        table.add_column(f"{name} ({unit})" if unit else name, justify=just)  # type: ignore[arg-type]
    for r in result.rows:
        if r.error:
            continue
        table.add_row(
            escape(Path(r.file).name),
            r.format,
            escape(r.component),
            fmt(r.pga_g, 4),
            fmt(r.d5_95, 4),
            fmt(r.sa_fn_g, 4),
            fmt(r.max_scale, 5),
            fmt(r.max_pga_g, 4),
            escape(r.binding_limit),
        )
    console().print(table)
    for r in result.errors:
        console().print(f"[red]error[/]: {escape(r.error)}")
    note(
        f"{result.files} files, {result.files - result.failed} screened, {result.failed} with errors"
    )
