"""``eft screen``: which records the equipment can run, and at what largest scale."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import typer

from .common import (
    COMPENSATION,
    CONFIG,
    FORCE,
    LEAKAGE_RANGE,
    LEVEL,
    CheckCompensation,
    check_outputs,
    console,
    leakage_bounds,
    note,
    warn,
)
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
        None,
        "--flow",
        help="Identified flow table (CSV) of eft check --flow (spool check, rehearsal); "
        "refused when its initial slope is not 0.7-1.3 x the system file's K_v.",
    ),
    compensation: CheckCompensation = COMPENSATION,
    level: float = LEVEL,
    robust: bool = typer.Option(
        False,
        "--robust",
        help="Also the largest scale passing eft check --robust (every corner of "
        "[uncertainty]; 33 rehearsals per check): max_scale_robust, its binding row and corner.",
    ),
    leakage_range: str | None = LEAKAGE_RANGE,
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
    every row of `eft check` (capacity, stability, command content, signals, interlocks and
    the rehearsal after the DSP's 10 s start-up; same options), with the row that binds
    first, or "no scale passes" and why; PGA, Arias intensity (in/s), D5-95 (s), Sa and
    Fourier amplitude at f_n.  Units: kip, in, s; g = 386.1 in/s^2."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from ..config import load_system
    from ..fileio import write_text
    from ..screen import CheckOptions, ScreenOptions, screen_records, to_csv, to_html

    check_outputs(force, out, html)
    cfg = load_system(config)
    curve = read_checked_flow(flow, cfg)
    options = ScreenOptions(
        dt=dt,
        taper=taper,
        units=units.value if units else None,
        record_dt=record_dt,
        all_components=all_components,
        check=CheckOptions(compensation.value, level, robust, leakage_bounds(leakage_range)),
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


def read_checked_flow(flow: Path | None, cfg):  # -> FlowCurve | None
    """The ``--flow`` table, refused as ``eft check --flow`` refuses it (initial slope not
    0.7-1.3 x K_v: other units or scaled); ``None`` without ``--flow``."""
    if flow is None:
        return None
    from ..design.compensation import check_flow_table
    from ..flowtable import read_flow_table

    curve = read_flow_table(flow)
    check_flow_table(curve, cfg, "--flow")
    return curve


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
    if result.robust:
        cols += [
            ("robust max scale", "", "right"),
            ("robust max PGA", "g", "right"),
            ("robust binding", "", "left"),
        ]
    for name, unit, just in cols:
        table.add_column(f"{name} ({unit})" if unit else name, justify=just)  # type: ignore[arg-type]
    for r in result.rows:
        if r.error:
            continue
        cells = [
            escape(Path(r.file).name),
            r.format,
            escape(r.component),
            fmt(r.pga_g, 4),
            fmt(r.d5_95, 4),
            fmt(r.sa_fn_g, 4),
            *_scale_cells(r.max_scale, r.max_pga_g, r.binding_limit, r.no_scale),
        ]
        if result.robust:
            cells += _scale_cells(
                r.max_scale_robust, r.max_pga_g_robust, r.binding_limit_robust, r.no_scale_robust
            )
        table.add_row(*cells)
    console().print(table)
    for r in result.errors:
        console().print(f"[red]error[/]: {escape(r.error)}")
    # why no scale passes, once per reason (each row's own in the CSV/HTML)
    for label, attr in (("", "binding_limit"), ("robust: ", "binding_limit_robust")):
        flag = "no_scale" if not label else "no_scale_robust"
        counts = Counter(getattr(r, attr) for r in result.rows if getattr(r, flag))
        for row, k in counts.most_common():
            note(f"{label}no scale passes for {k} row(s): {row} fails at any scale")
    if result.robust:
        corners = Counter(r.binding_corner_robust for r in result.rows if r.binding_corner_robust)
        for corner, k in corners.most_common(3):
            note(f"robust: binding corner of {k} row(s): {corner}")
    note(
        f"{result.files} files, {result.files - result.failed} screened, {result.failed} with "
        "errors"
    )


def _scale_cells(scale: float, pga: float, binding: str, no_scale: str) -> list[str]:
    from rich.markup import escape

    from .common import fmt

    if no_scale:
        return ["none", "none", escape(f"{binding} (any scale)")]
    return [fmt(scale, 5), fmt(pga, 4), escape(binding)]
