"""``eft make-command``, ``eft make-sweep`` and ``eft show``: effective-force command files."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

import typer

from ..errors import LimitExceededError
from ..limits import MAX_COMMAND_DURATION, MAX_PEAK_SHORTFALL
from .common import (
    COMPENSATION,
    FORCE,
    LEAKAGE_RANGE,
    LEVEL,
    PLOT,
    CheckCompensation,
    check_outputs,
    leakage_bounds,
    note,
    print_table,
    warn,
)


class Units(StrEnum):
    """Acceleration units of a record that does not state them."""

    g = "g"
    m_s2 = "m/s2"
    cm_s2 = "cm/s2"
    in_s2 = "in/s2"
    ft_s2 = "ft/s2"


class RecordFormat(StrEnum):
    """Record formats (see eftcli.records.FORMATS)."""

    knet = "knet"
    cosmos = "cosmos"
    esm = "esm"
    geonet = "geonet"
    smc = "smc"
    dmg = "dmg"
    at2 = "at2"
    text = "text"


class Baseline(StrEnum):
    """Baseline corrections (least-squares polynomial removed)."""

    mean = "mean"
    linear = "linear"
    quadratic = "quadratic"
    cubic = "cubic"


# Record options shared by make-command, show --spectrum and screen (defined once).
UNITS = typer.Option(None, "--units", help="Acceleration units where the file does not state them.")
RECORD_DT = typer.Option(None, "--record-dt", help="Time step of a one-column text record, s.")
COMPONENT = typer.Option(
    None, "--component", help="Component of a multi-component file (label or 1-based position)."
)

#: Safety factor of ``--pga max`` on the largest scale passing the capacity check.
PGA_MAX_SAFETY = 0.9


def register(app: typer.Typer) -> None:
    """Add make-command, make-sweep and show to the root app."""
    app.command("make-command")(make_command)
    app.command("make-sweep")(make_sweep)
    app.command("show")(show)


def make_command(
    record: Path = typer.Argument(
        ...,
        help="Ground-motion record: PEER AT2, K-NET/KiK-net, COSMOS V1/V2/V2c, CSMIP/DMG V2, SMC, ESM, "
        "GeoNet V1A/V2A, or text/CSV (1 column + --record-dt, or time,acceleration).",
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
    pga: str | None = typer.Option(
        None,
        "--pga",
        callback=lambda v: _pga_value(v),
        help="Scale the segment to this peak ground acceleration, g; 'max': the largest scale "
        "passing eft check (needs --config, optionally --flow) times --safety.",
    ),
    safety: float = typer.Option(
        PGA_MAX_SAFETY, "--safety", help="Safety factor on the largest passing scale of --pga max."
    ),
    flow: Path | None = typer.Option(
        None, "--flow", help="Identified flow table for --pga max (as eft check --flow)."
    ),
    robust: bool = typer.Option(
        False,
        "--robust",
        help="--pga max: the largest scale passing eft check --robust (every corner of "
        "[uncertainty]) instead of the nominal check.",
    ),
    compensation: CheckCompensation = COMPENSATION,
    level: float = LEVEL,
    leakage_range: str | None = LEAKAGE_RANGE,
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
    units: Units | None = UNITS,
    record_dt: float | None = RECORD_DT,
    fmt: RecordFormat | None = typer.Option(
        None, "--format", help="Record format (default: detected)."
    ),
    component: str | None = COMPONENT,
    all_components: bool = typer.Option(
        False,
        "--all-components",
        help="One command per component: OUT's name gets _<component> before its suffix.",
    ),
    differentiate: bool = typer.Option(
        False, "--differentiate", help="Differentiate a velocity record (central differences)."
    ),
    baseline: Baseline | None = typer.Option(
        None, "--baseline", help="Remove a least-squares baseline (off by default)."
    ),
    bandpass: str | None = typer.Option(
        None,
        "--bandpass",
        help="Zero-phase Butterworth band-pass LOW:HIGH, Hz (LOW: or :HIGH for high/low-pass).",
    ),
    filter_order: int = typer.Option(4, "--filter-order", help="Butterworth order of each pass."),
    window: str | None = typer.Option(
        None,
        "--window",
        help="'arias': the 5-95% Arias-intensity segment instead of --start/--end.",
    ),
    allow_unusual: bool = typer.Option(
        False,
        "--allow-unusual",
        help="Accept a scale above 100, a PGA above 2 g, a weight above 1000 kip and (with "
        "--config) a peak force beyond the actuator capacity; refused otherwise.",
    ),
    plot: Path | None = PLOT,
    force: bool = FORCE,
) -> None:
    """Write the effective-force command P_eff = -m*a_g (kip, Eq. 1.2) of a ground-motion record."""
    from ..config import load_system, structural_mass
    from ..errors import OptionError
    from ..fileio import check_output

    if not all_components:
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
    cfg = None if config is None else load_system(config)
    m = structural_mass(cfg, weight=weight, mass=mass, purpose="make-command")
    from ..records import component_names, read_records, select_component
    from ..records.processing import prepare

    traces = read_records(
        record,
        format=fmt.value if fmt else None,
        units=units.value if units else None,
        dt=record_dt,
    )
    if all_components:
        acc = [t for t in traces if t.units == "in/s^2"] or traces
        chosen = list(zip(component_names(acc), acc, strict=True))
    else:
        chosen = [(None, select_component(traces, component, str(record)))]
    band = _band(bandpass) if bandpass is not None else None
    if window is not None and (start is not None or end is not None):
        raise OptionError("give --window arias or --start/--end, not both")
    pga_max = None
    if pga is not None and pga.strip().lower() == "max":
        pga_max = _pga_max_check(
            cfg, flow, safety, scale, robust, compensation, level, leakage_range
        )
    elif robust or leakage_range is not None:
        raise OptionError("--robust and --leakage-range apply to --pga max only")
    for name, rec in chosen:
        target = out if name is None else out.with_name(f"{out.stem}_{_safe(name)}{out.suffix}")
        if name is not None:
            check_output(target, force)
        rec, w_start, w_end = prepare(
            rec,
            differentiate_velocity=differentiate,
            baseline=baseline.value if baseline else None,
            band=band,
            order=filter_order,
            window=window,
        )
        _make_one(
            rec,
            target,
            m,
            pga,
            scale,
            w_start if window else start,
            w_end if window else end,
            dt,
            taper,
            max_force,
            plot if name is None else None,
            force,
            record,
            allow_unusual=allow_unusual,
            cfg=cfg,
            pga_max=pga_max,
        )


@dataclass(frozen=True)
class _PgaMax:
    """What ``--pga max`` evaluates: the check (as ``eft check`` with the same options) and
    the safety factor on its largest passing scale."""

    cfg: Any  # SystemConfig
    flow: Any  # FlowCurve | None
    check: Any  # eftcli.screen.CheckOptions
    safety: float


def _pga_max_check(cfg, flow, safety, scale, robust, compensation, level, leakage_range) -> _PgaMax:
    from ..errors import OptionError
    from ..screen import CheckOptions
    from .screen import read_checked_flow

    if cfg is None:
        raise OptionError("--pga max needs --config (the system file eft check reads)")
    if scale is not None:
        raise OptionError("give --scale or --pga, not both")
    if not (0 < safety <= 1):
        raise OptionError(f"--safety must be in (0, 1], got {safety:g}")
    check = CheckOptions(compensation.value, level, robust, leakage_bounds(leakage_range))
    return _PgaMax(cfg, read_checked_flow(flow, cfg), check, safety)


def _pga_value(value: str | None) -> str | None:
    """``--pga``: a number (g) or ``max``, checked by the option parser (one usage line)."""
    if value is None or value.strip().lower() == "max":
        return value
    try:
        float(value)
    except ValueError:
        raise typer.BadParameter(f"{value!r} is neither a PGA in g nor 'max'") from None
    return value


def _band(text: str) -> tuple[float | None, float | None]:
    from ..errors import OptionError

    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        low, high = (float(p) if p.strip() else None for p in parts)
    except ValueError:
        raise OptionError(
            f"--bandpass must be LOW:HIGH in Hz (e.g. 0.1:25, 0.1: or :25), got {text!r}"
        ) from None
    return low, high


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-." else "_" for c in name).strip("_") or "component"


def _make_one(
    rec,
    out,
    m,
    pga,
    scale,
    start,
    end,
    dt,
    taper,
    max_force,
    plot,
    force,
    record,
    *,
    allow_unusual=False,
    cfg=None,
    pga_max: _PgaMax | None = None,
):  # noqa: PLR0913
    """Make, write and summarise one command (the shared body of make-command); with ``cfg``
    (``--config``) the peak force is checked against the actuator's reach; with ``pga_max``
    (``--pga max``) the scale is the largest passing the check times the safety factor, and
    the command made is checked before it is written."""
    from ..errors import OptionError
    from ..force_commands import make_command as build
    from ..force_commands import write_command

    pga_value: float | None = None
    search = largest = None
    if pga_max is not None:
        from ..screen import max_passing_scale

        search, _pga1 = max_passing_scale(
            pga_max.cfg,
            rec,
            pga_max.flow,
            check=pga_max.check,
            start=start,
            end=end,
            dt=dt,
            taper=taper,
        )
        largest = search.scale_robust if pga_max.check.robust else search.scale
        why = (
            (search.no_scale_robust or search.no_scale) if pga_max.check.robust else search.no_scale
        )
        if why:
            raise LimitExceededError(f"{record}: --pga max: {why}")
        if not math.isfinite(largest):
            raise LimitExceededError(f"{record}: --pga max: no passing scale found")
        scale = pga_max.safety * largest
    elif pga is not None:
        try:
            pga_value = float(pga)
        except ValueError:
            raise OptionError(f"--pga must be a PGA in g or 'max', got {pga!r}") from None
    res = build(
        rec,
        mass=m,
        scale=scale,
        pga=pga_value,
        start=start,
        end=end,
        dt=dt,
        taper=taper,
        max_force=max_force,
        allow_unusual=allow_unusual,
    )
    note_line = res.note()
    if pga_max is not None:
        assert search is not None and largest is not None
        what, bind = _pga_max_words(pga_max, search)
        verdict = _verify_pga_max(pga_max, res.trace, record, what, largest)
        note_line += (
            f"; --pga max: {pga_max.safety:g} x the largest scale passing {what} {largest:.6g}"
            f" (binding: {bind}); {what} on this command: {verdict}"
        )
    peak, t_peak = res.trace.peak()
    reach = "" if cfg is None else _actuator_reach(cfg, abs(peak), allow_unusual)
    write_command(out, res.trace, note_line, overwrite=force)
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
    if pga_max is not None:
        assert search is not None and largest is not None
        what, bind = _pga_max_words(pga_max, search)
        runs = search.robust_checks if pga_max.check.robust else search.checks
        note(
            f"--pga max: largest scale passing {what} {largest:.6g} (binding: {bind}; "
            f"{search.capacity_checks} capacity-row checks, {runs} {what} runs) x safety "
            f"{pga_max.safety:g} = {res.scale:.6g}; {what} on the command written: {verdict}"
        )
    ratio = rec.dt / dt
    lossy = MAX_PEAK_SHORTFALL.value
    if (
        abs(ratio - round(ratio)) > 1e-9 * max(ratio, 1.0)
        and res.peak_shortfall > lossy
        and res.taper_peak_loss <= lossy
    ):
        what = (
            "the scale makes up for it"
            if pga_value is not None
            else "the test plays a weaker record than scaled"
        )
        warn(
            f"the record step {rec.dt:g} s is not a multiple of --dt {dt:g} s: the record's peak "
            f"falls between output samples ({100 * res.peak_shortfall:.2f}% lower on the grid; "
            f"{what}); choose a --dt that divides the record step"
        )
    if res.taper_peak_loss > lossy:
        what = (
            "the command was scaled to reach the target anyway"
            if pga_value is not None
            else ("the command's peak is that much below the scaled record's")
        )
        warn(
            f"the taper lowers the segment's strongest sample by {100 * res.taper_peak_loss:.1f}%: "
            f"{what}; start the segment earlier or shorten --taper to keep the record's peak intact"
        )
    if reach:
        warn(reach)
    if res.trace.duration > MAX_COMMAND_DURATION.value:
        warn(
            f"the command lasts {res.trace.duration:.4g} s: longer than any earthquake's strong "
            "motion; check the record's time step (--record-dt) and the segment (--start/--end)"
        )
    for end_name, tapered in (("start", res.tapered_start), ("end", res.tapered_end)):
        if tapered:
            note(
                f"the segment does not {end_name} at zero: cosine taper of {res.taper:g} s applied at the {end_name}"
            )
    if plot is not None:
        from ..plots import save_figure
        from ..plots.records import command_figure

        save_figure(command_figure(res.trace, f"P_eff = -m a_g from {record.name}"), plot, force)
        note(f"figure {plot}")


def _pga_max_words(pga_max: _PgaMax, search) -> tuple[str, str]:
    """The check ``--pga max`` used ("eft check" or "eft check --robust") and its binding row."""
    if pga_max.check.robust:
        corner = search.binding_corner_robust
        return "eft check --robust", search.binding_limit_robust + (
            f" at {corner}" if corner else ""
        )
    return "eft check", search.binding_limit


def _verify_pga_max(pga_max: _PgaMax, command, record, what: str, largest: float) -> str:
    """Run the check on the command ``--pga max`` made (through the screening's adapter);
    refuse it (:class:`~eftcli.errors.LimitExceededError`) unless the verdict is "pass"."""
    from ..screen import utilisation

    u = utilisation(
        pga_max.cfg,
        command,
        pga_max.flow,
        1.0,
        level="robust" if pga_max.check.robust else "nominal",
        check=pga_max.check,
    )
    if not u.passed:
        raise LimitExceededError(
            f"{record}: --pga max: the command at {pga_max.safety:g} x {largest:.6g} does not "
            f"pass {what} ({u.verdict}: {'; '.join(u.reasons)}): lower --safety"
        )
    return u.verdict


def _actuator_reach(cfg, peak: float, allow_unusual: bool) -> str:
    """Refuse (unless ``allow_unusual``) a peak force beyond the actuator capacity; return a
    warning when it exceeds the half capacity of Appendix 3 (``eft check`` will fail)."""
    from ..design.compensation import capacities
    from ..errors import OptionError
    from ..limits import FORCE_FRACTION

    if not (cfg.has("actuator.area") and cfg.has("hydraulics.supply_pressure")):
        return ""
    caps = capacities(cfg, "the actuator's reach (make-command)")
    if peak > caps.actuator_capacity and not allow_unusual:
        raise OptionError(
            f"peak effective force {peak:.4g} kip is beyond the actuator capacity "
            f"{caps.actuator_capacity:.4g} kip of {cfg.source}: the weight or the scale is "
            "wrong, or the test cannot be run (give --allow-unusual to write it anyway)"
        )
    if peak > caps.max_force:
        return (
            f"peak effective force {peak:.4g} kip exceeds {100 * FORCE_FRACTION.value:.0f}% of "
            f"the actuator capacity ({caps.max_force:.4g} kip, Appendix 3): eft check will fail"
        )
    return ""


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
        from ..plots import save_figure
        from ..plots.records import command_figure

        title = f"sinesweep {amplitude:g} kip, 0-{f_max:g} Hz"
        save_figure(command_figure(res.trace, title), plot, force)


def show(
    file: Path = typer.Argument(
        ..., help="Command file (Appendix 5 format, kip), or a record with --spectrum."
    ),
    spectrum: bool = typer.Option(
        False,
        "--spectrum",
        help="FILE is a ground-motion record: its header values, PGA, Arias intensity, D5-95, "
        "the 5%-damped pseudo-acceleration spectrum (g) and, with --config, Sa and the Fourier "
        "amplitude at the structure's f_n.",
    ),
    config: Path | None = typer.Option(
        None, "--config", "-c", help="System file, for f_n (with --spectrum)."
    ),
    damping: float = typer.Option(0.05, "--damping", help="Oscillator damping ratio (--spectrum)."),
    component: str | None = COMPONENT,
    units: Units | None = UNITS,
    record_dt: float | None = RECORD_DT,
    plot: Path | None = PLOT,
    force: bool = FORCE,
) -> None:
    """Read a command file back: N, time step, duration, peak and RMS (kip); or, with
    --spectrum, a ground-motion record's summary and response spectrum (g, s)."""
    from ..fileio import check_output
    from ..force_commands import read_command

    if plot is not None:
        check_output(plot, force)
    if spectrum:
        _show_record(file, config, damping, component, units.value if units else None, record_dt)
        return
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
    from ..force_commands import command_content

    content = command_content(trace)
    print_table(
        "Rate and content (eft check limits)",
        [
            ("largest rate of change", content.max_rate, "kip/s"),
            ("rate a 0-20 Hz command can reach", content.rate_limit, "kip/s"),
            (f"energy above {content.band:g} Hz", 100 * content.energy_above_band, "%"),
        ],
    )
    for message in (content.jump_warning(str(file)), content.band_warning(str(file))):
        if message:
            warn(message)
    if plot is not None:
        from ..plots import save_figure
        from ..plots.records import command_figure

        save_figure(command_figure(trace), plot, force)


def _show_record(
    file: Path,
    config: Path | None,
    damping: float,
    component: str | None,
    units: str | None,
    record_dt: float | None,
) -> None:
    """The record summary and spectrum of ``eft show --spectrum``."""
    from ..constants import G
    from ..records import read_record
    from ..records.processing import arias_intensity, significant_duration
    from ..records.spectrum import DEFAULT_PERIODS, fourier_amplitude_at, response_spectrum

    rec = read_record(file, units=units, dt=record_dt, component=component)
    if rec.units != "in/s^2":
        from ..errors import OptionError

        raise OptionError(
            f"{file}: a response spectrum needs an acceleration record, got {rec.units}"
        )
    peak, t_peak = rec.peak()
    t5, t95 = significant_duration(rec)
    rows = [(k, v, "") for k, v in rec.provenance.header]
    rows += [
        ("PGA", abs(peak) / G, "g"),
        ("time of PGA", t_peak, "s"),
        ("duration", rec.duration, "s"),
        ("Arias intensity", float(arias_intensity(rec)[-1]), "in/s"),
        ("significant duration D5-95", t95 - t5, "s"),
        ("D5-95 window", f"{t5:.4g} to {t95:.4g}", "s"),
    ]
    if config is not None:
        from ..config import load_system

        f_n = load_system(config).natural_frequency_hz()
        rows += [
            ("structure f_n", f_n, "Hz"),
            (
                f"Sa(f_n), {100 * damping:g}% damping",
                float(response_spectrum(rec, (1 / f_n,), damping).psa[0]),
                "g",
            ),
            ("Fourier amplitude at f_n", fourier_amplitude_at(rec, f_n), "in/s"),
        ]
    print_table(f"Ground-motion record {file}", rows)
    spec = response_spectrum(rec, DEFAULT_PERIODS[::4], damping)
    print_table(
        f"Pseudo-acceleration spectrum, {100 * damping:g}% damping",
        [
            (float(p), float(a), float(d))
            for p, a, d in zip(spec.periods, spec.psa, spec.sd, strict=True)
        ],
        columns=("period (s)", "PSA (g)", "SD (in)"),
    )
