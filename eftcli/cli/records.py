"""``eft make-command``, ``eft make-sweep`` and ``eft show``: effective-force command files."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

import typer

from .common import FORCE, PLOT, check_outputs, note, print_table, warn


class Units(StrEnum):
    """Acceleration units of a record that does not state them."""

    g = "g"
    m_s2 = "m/s2"
    cm_s2 = "cm/s2"
    in_s2 = "in/s2"
    ft_s2 = "ft/s2"


class RecordFormat(StrEnum):
    """Record formats (see eftcli.records.FORMATS)."""

    at2 = "at2"
    text = "text"


def register(app: typer.Typer) -> None:
    """Add make-command, make-sweep and show to the root app."""
    app.command("make-command")(make_command)
    app.command("make-sweep")(make_sweep)
    app.command("show")(show)


def make_command(
    record: Path = typer.Argument(
        ...,
        help="Ground-motion record: PEER AT2, or text/CSV (1 column + --record-dt, or time,acceleration).",
    ),
    out: Path = typer.Option(
        ..., "--out", "-o", help="Command file to write (Appendix 5 format, kip)."
    ),
    weight: float | None = typer.Option(
        None, "--weight", help="Structural weight W, kip (m = W/g, g = 386.1 in/s^2)."
    ),
    mass: float | None = typer.Option(None, "--mass", help="Structural mass m, kip*s^2/in."),
    config: Path | None = typer.Option(
        None,
        "--config",
        "-c",
        help="Take the mass from this system file ([structure] mass or weight).",
    ),
    scale: float | None = typer.Option(
        None, "--scale", help="Factor on the record's accelerations (dimensionless)."
    ),
    pga: float | None = typer.Option(
        None, "--pga", help="Scale the segment to this peak ground acceleration, g."
    ),
    start: float | None = typer.Option(
        None, "--start", help="Start of the segment to use, s of record time."
    ),
    end: float | None = typer.Option(
        None, "--end", help="End of the segment to use, s of record time."
    ),
    dt: float = typer.Option(0.002, "--dt", help="Output time step, s (linear interpolation)."),
    taper: float = typer.Option(
        0.5, "--taper", help="Cosine taper length, s, at an end that is not zero."
    ),
    max_force: float | None = typer.Option(
        None, "--max-force", help="Refuse a command whose peak |force| exceeds this, kip."
    ),
    units: Units | None = typer.Option(
        None, "--units", help="Acceleration units where the file does not state them."
    ),
    record_dt: float | None = typer.Option(
        None, "--record-dt", help="Time step of a one-column text record, s."
    ),
    fmt: RecordFormat | None = typer.Option(
        None, "--format", help="Record format (default: detected)."
    ),
    plot: Path | None = PLOT,
    force: bool = FORCE,
) -> None:
    """Write the effective-force command P_eff = -m*a_g (kip, Eq. 1.2) of a ground-motion record."""
    from ..constants import G
    from ..errors import OptionError
    from ..fileio import check_output
    from ..force_commands import make_command as build
    from ..force_commands import write_command
    from ..records import read_record

    check_output(out, force)
    if plot is not None:
        check_output(plot, force)
    given = [
        n
        for n, v in (("--weight", weight), ("--mass", mass), ("--config", config))
        if v is not None
    ]
    if len(given) != 1:
        raise OptionError("give exactly one of --weight (kip), --mass (kip*s^2/in) or --config")
    if weight is not None:
        if not weight > 0:
            raise OptionError(f"--weight must be positive (kip), got {weight:g}")
        m = weight / G
    elif mass is not None:
        m = mass
    else:
        from ..config import load_system

        m = load_system(config).require("structure.mass", "make-command")  # type: ignore[arg-type]
    rec = read_record(
        record,
        format=fmt.value if fmt else None,
        units=units.value if units else None,
        dt=record_dt,
    )
    res = build(
        rec,
        mass=m,
        scale=scale,
        pga=pga,
        start=start,
        end=end,
        dt=dt,
        taper=taper,
        max_force=max_force,
    )
    write_command(out, res.trace, res.note(), overwrite=force)
    peak, t_peak = res.trace.peak()
    print_table(
        f"Effective-force command {out}",
        [
            ("points N", res.trace.npts, ""),
            ("time step", res.trace.dt, "s"),
            ("duration", res.trace.duration, "s"),
            ("peak force", peak, "kip"),
            ("time of peak", t_peak, "s"),
            ("PGA used", res.pga, "g"),
            ("scale", res.scale, ""),
            ("mass", res.mass, "kip*s^2/in"),
            ("record step", res.source_dt, "s"),
            ("segment", f"{res.start:g} to {res.end:g}", "s"),
        ],
    )
    if res.taper_peak_loss > 1e-3:
        what = (
            "the command was scaled to reach the target anyway"
            if pga is not None
            else ("the command's peak is that much below the scaled record's")
        )
        warn(
            f"the taper lowers the segment's strongest sample by {100 * res.taper_peak_loss:.1f}%: "
            f"{what}; start the segment earlier or shorten --taper to keep the record's peak intact"
        )
    for end_name, tapered in (("start", res.tapered_start), ("end", res.tapered_end)):
        if tapered:
            note(
                f"the segment does not {end_name} at zero: cosine taper of {res.taper:g} s applied at the {end_name}"
            )
    if plot is not None:
        from ..plots.records import plot_command

        plot_command(res.trace, plot, title=f"P_eff = -m a_g from {record.name}", overwrite=force)
        note(f"figure {plot}")


def make_sweep(
    out: Path = typer.Option(
        ..., "--out", "-o", help="Command file to write (Appendix 5 format, kip)."
    ),
    amplitude: float = typer.Option(..., "--amplitude", "-a", help="Sweep amplitude A, kip."),
    f_max: float = typer.Option(10.0, "--f-max", help="Frequency reached at the end, Hz."),
    duration: float = typer.Option(32.0, "--duration", help="Sweep duration T, s."),
    dt: float = typer.Option(0.002, "--dt", help="Time step, s."),
    taper: float = typer.Option(
        0.5, "--taper", help="Cosine taper at the end, s, when f_max*T is not an integer."
    ),
    plot: Path | None = PLOT,
    force: bool = FORCE,
) -> None:
    """Write the sinesweep command A sin(2 pi (f_max/T) t^2/2) (kip, Section 4.6)."""
    from ..force_commands import make_sweep as build
    from ..force_commands import write_command

    check_outputs(force, out, plot)
    res = build(amplitude, f_max, duration, dt, taper)
    write_command(out, res.trace, res.note(), overwrite=force)
    print_table(
        f"Sinesweep command {out}",
        [
            ("points N", res.trace.npts, ""),
            ("time step", res.trace.dt, "s"),
            ("duration", res.trace.duration, "s"),
            ("amplitude", amplitude, "kip"),
            ("frequency range", f"0 to {f_max:g}", "Hz"),
        ],
    )
    if res.tapered_end:
        note(f"f_max*T is not an integer: cosine taper of {taper:g} s applied at the end")
    if plot is not None:
        from ..plots.records import plot_command

        plot_command(
            res.trace, plot, title=f"sinesweep {amplitude:g} kip, 0-{f_max:g} Hz", overwrite=force
        )


def show(
    file: Path = typer.Argument(..., help="Command file (Appendix 5 format, kip)."),
    plot: Path | None = PLOT,
    force: bool = FORCE,
) -> None:
    """Read a command file back: N, time step, duration, peak and RMS (kip)."""
    from ..fileio import check_output
    from ..force_commands import read_command

    if plot is not None:
        check_output(plot, force)
    trace = read_command(file)
    peak, t_peak = trace.peak()
    print_table(
        f"Command file {file}",
        [
            ("note", trace.provenance.description[:80], ""),
            ("points N", trace.npts, ""),
            ("time step", trace.dt, "s"),
            ("duration", trace.duration, "s"),
            ("peak force", peak, "kip"),
            ("time of peak", t_peak, "s"),
            ("RMS force", trace.rms(), "kip"),
        ],
    )
    s = trace.samples
    from ..limits import MAX_END_FORCE

    for name, v in (("starts", s[0]), ("ends", s[-1])):
        if abs(v) > MAX_END_FORCE.value:
            warn(f"the command {name} at {v:.6g} kip, not zero: the actuator would see a step")
    if plot is not None:
        from ..plots.records import plot_command

        plot_command(trace, plot, overwrite=force)
