"""`eft identify valve|flow|stiffness|damping`: the identification half of Appendix 3.

Each command reads recorded lab runs (:func:`eftcli.runs.read_run`), calls one function
of :mod:`eftcli.identify`, prints what was fitted from which data and how well, and writes
the result (JSON, or the Table A3.1 CSV for the flow curve).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import typer

from ..limits import FLOW_GAIN_RATIO
from .common import (
    CONFIG_OPTIONAL,
    FORCE,
    PLOT,
    STORE,
    check_outputs,
    note,
    print_table,
    record_step,
    warn,
    write_result,
)

TIME = typer.Option("time", "--time", help="Name of the time column (s) of CSV runs.")
SCALE = typer.Option(
    None,
    "--scale",
    help="COL=FACTOR: multiply a column after reading, e.g. spool=0.1 for a spool LVDT in V "
    "(10 V = 100 % opening) or time=0.001 for a time column in ms; repeatable. Factor in "
    "project units (in, s, kip, fraction) per recorded unit.",
)
DROP_NAN = typer.Option(
    False, "--drop-nan", help="Trim rows with missing values at the start and end of a run."
)


@dataclass(frozen=True)
class RunOptions:
    """How a command reads its lab runs: ``--time``, ``--scale``, ``--drop-nan``."""

    time: str = "time"
    scale: tuple[str, ...] = ()
    drop_nan: bool = False

    def read(self, path: Path, need: dict[str, str], optional: dict[str, str] | None = None):
        """Read a run with the channels ``need`` ({channel: unit the analysis expects}); the
        units of the ``optional`` channels are checked when the file has them."""
        from ..runs import parse_scale, read_run

        run = read_run(
            path,
            time=self.time,
            scale=parse_scale(list(self.scale)),
            drop_nan=self.drop_nan,
            require=list(need),
            units={**(optional or {}), **need},
        )
        for step in run.provenance.history:  # rows trimmed by --drop-nan, columns scaled
            note(f"{path}: {step}")
        return run


def _reading(time: str, scale: list[str] | None, drop_nan: bool) -> RunOptions:
    return RunOptions(time, tuple(scale or ()), drop_nan)


def _opt(value: float | None) -> float | str:
    return "not reached" if value is None else value


def valve(
    file: Path = typer.Argument(
        ..., help="Blocked-actuator sinesweep run (CSV with a time column, s, or HDF5)."
    ),
    input: str = typer.Option("valve_command", "--input", help="Channel of the valve command (V)."),
    output: str = typer.Option(
        "spool", "--output", help="Channel of the spool opening (fraction of full opening)."
    ),
    out: Path | None = typer.Option(
        None, "--out", "-o", help="Write the result as JSON to this file."
    ),
    f_max: float = typer.Option(50.0, "--f-max", help="Highest frequency of the model fit (Hz)."),
    coherence_min: float = typer.Option(
        0.9, "--coherence-min", help="Smallest coherence of a fitted point (-, 0-1)."
    ),
    regression_f_max: float = typer.Option(
        20.0,
        "--regression-f-max",
        help="Highest frequency of the phase regression for the delay (Hz).",
    ),
    segment: int | None = typer.Option(
        None, "--segment", help="Welch segment length (samples); default about 4 s."
    ),
    time: str = TIME,
    scale: list[str] | None = SCALE,
    drop_nan: bool = DROP_NAN,
    config: Path | None = CONFIG_OPTIONAL,
    plot: Path | None = PLOT,
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Servovalve dynamics from a sinesweep: H1 response, Eq. (A3.4) fit, delay (Eq. 4.6)."""
    from ..identify.valve import FIT_ERROR_WARNING, identify_valve

    check_outputs(force, out, plot, store=store)
    cfg = None
    if config is not None:
        from ..config import load_system

        cfg = load_system(config)
    run = _reading(time, scale, drop_nan).read(file, {input: "V", output: "fraction"})
    r = identify_valve(
        run,
        input=input,
        output=output,
        f_max=f_max,
        coherence_min=coherence_min,
        regression_f_max=regression_f_max,
        segment_length=segment,
    )
    rows = [
        ("valve gain K_s", r.gain, "1/V"),
        ("natural frequency", r.natural_frequency_hz, "Hz"),
        ("damping ratio", r.damping_ratio, "-"),
        ("delay 2 zeta/omega (Eq. 4.6)", r.delay_ms, "ms"),
        ("delay, phase regression", r.delay_regression_ms, "ms"),
        ("fit RMS relative error", r.fit_rms_error, "-"),
        (
            "points fitted",
            r.points_fitted,
            f"<= {r.f_max_hz:g} Hz, coherence >= {r.coherence_min:g}",
        ),
    ]
    print_table(f"Servovalve dynamics from {file} ({run.npts} samples at {run.rate:g} Hz)", rows)
    print_table(
        "Thesis-style estimates (Appendix 3, Eq. 2.34)",
        [
            ("gain (low-frequency asymptote)", r.thesis_gain, "1/V"),
            ("90-degree phase frequency", _opt(r.thesis_natural_frequency_hz), "Hz"),
            ("damping 1/(2|H|/K_s)", _opt(r.thesis_damping_ratio), "-"),
            ("delay", _opt(r.thesis_delay_ms), "ms"),
        ],
    )
    if r.fit_rms_error > FIT_ERROR_WARNING:
        note(
            f"warning: the Eq. (A3.4) fit misses the data by {r.fit_rms_error:.0%} RMS "
            f"(limit {FIT_ERROR_WARNING:.0%}); look at the Bode plot (--plot) and lower --f-max"
        )
    result = r.to_dict()
    if cfg is not None:
        spec = [
            ("valve gain", cfg.optional("servovalve.gain"), r.gain, "1/V"),
            ("delay", cfg.optional("servovalve.delay"), r.value_in("delay_ms", "s"), "s"),
        ]
        print_table(
            f"Against {config}",
            [(n, s, v, u) for n, s, v, u in spec if s is not None],
            ("quantity", "system file", "identified", "unit"),
        )
    write_result(out, result, force)
    if plot is not None:
        from ..plots import save_figure
        from ..plots.identify import valve_figure

        save_figure(valve_figure(r), plot, force)
        note(f"wrote {plot}")
    record_step(store, "identify/valve", r, inputs=[file, config], outputs=[out, plot])


def flow(
    runs: list[Path] = typer.Argument(
        ..., help="Displacement-controlled runs in air (CSV with a time column, s, or HDF5)."
    ),
    out: Path = typer.Option(
        ..., "--out", "-o", help="Flow table CSV to write (Table A3.1 layout; flow in in^3/s)."
    ),
    area: float | None = typer.Option(
        None, "--area", help="Piston area A (in^2); default [actuator] area of --config."
    ),
    displacement: str = typer.Option(
        "displacement", "--displacement", help="Channel of the piston displacement (in)."
    ),
    spool: str = typer.Option(
        "spool", "--spool", help="Channel of the spool opening (fraction of full opening)."
    ),
    pressure: str | None = typer.Option(
        None,
        "--pressure",
        help="Channel of the load pressure (ksi): adds K_a dP/dt + C_l P (Eq. 3.37); needs --config.",
    ),
    cutoff: float | None = typer.Option(
        None,
        "--cutoff",
        help="Zero-phase low-pass cutoff applied to the displacement before differencing (Hz), e.g. 20x the run frequency for noisy fast-sampled runs; default none.",
    ),
    stencil: int = typer.Option(
        5, "--stencil", help="Points of the central difference for the velocity (3 or 5)."
    ),
    half_width: float = typer.Option(
        0.05,
        "--half-width",
        help="Half width of the window around each control point (fraction of full opening).",
    ),
    min_samples: int = typer.Option(
        12,
        "--min-samples",
        help="Fewest samples in a window for a run to cover a control point (samples).",
    ),
    allow_flat: bool = typer.Option(
        False,
        "--allow-flat",
        help="Accept equal neighbouring flows (a flat, non-invertible segment).",
    ),
    keep_null_flow: bool = typer.Option(
        False,
        "--keep-null-flow",
        help="Keep the measured flow at spool 0 (in^3/s) in the table; by default Q(0) = 0 "
        "(critically centred valve, Eq. 3.14) and the measured value is only reported.",
    ),
    json_out: Path | None = typer.Option(
        None, "--json", help="Also write the summary (gain, spread, method) as JSON to this file."
    ),
    time: str = TIME,
    scale: list[str] | None = SCALE,
    drop_nan: bool = DROP_NAN,
    config: Path | None = CONFIG_OPTIONAL,
    plot: Path | None = PLOT,
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """No-load flow curve from runs at several amplitudes (Section 4.2.5, Table A3.1)."""
    from ..errors import OptionError
    from ..identify.flow import identify_flow, write_flow_table

    check_outputs(force, out, json_out, plot, store=store)
    cfg = None
    if config is not None:
        from ..config import load_system

        cfg = load_system(config)
    if area is None:
        if cfg is None:
            raise OptionError(
                "--area: give the piston area (in^2) or a --config with [actuator] area"
            )
        area = cfg.require("actuator.area", "the flow identification")
    ka = cl = None
    if pressure is not None:
        if cfg is None:
            raise OptionError(
                "--pressure needs --config for [actuator] compressibility and leakage"
            )
        ka = cfg.require("actuator.compressibility", "the flow with --pressure (Eq. 3.37)")
        cl = cfg.require("actuator.leakage", "the flow with --pressure (Eq. 3.37)")
    spec = cfg.optional("servovalve.flow_gain") if cfg is not None else None
    need = {displacement: "in", spool: "fraction", **({pressure: "ksi"} if pressure else {})}
    reading = _reading(time, scale, drop_nan)
    data = [reading.read(p, need) for p in runs]
    r = identify_flow(
        data,
        [p.stem for p in runs],
        area=area,
        displacement=displacement,
        spool=spool,
        pressure=pressure,
        compressibility=ka,
        leakage=cl,
        cutoff_hz=cutoff,
        stencil=stencil,
        half_width=half_width,
        min_samples=min_samples,
        allow_flat=allow_flat,
        keep_null_flow=keep_null_flow,
        spec_flow_gain=spec,
    )
    rows = []
    for i, s in enumerate(r.spool):
        nruns = sum(math.isfinite(run.flow[i]) for run in r.run_points)
        spread = float(r.spread[i])
        rows.append(
            (
                f"{s:+.1f}",
                f"{r.flow[i]:.2f}",
                "yes" if r.extrapolated[i] else "",
                nruns,
                int(r.samples[i]),
                f"{spread:.2f}" if math.isfinite(spread) else "",
            )
        )
    print_table(
        f"Flow curve from {len(runs)} run(s), {r.method}",
        rows,
        ("spool (-)", "flow (in^3/s)", "extrapolated", "runs", "samples", "spread (in^3/s)"),
    )
    summary = [
        ("initial flow gain (slope at 0)", r.initial_flow_gain, "in^3/s"),
        ("largest run-to-run spread", r.max_spread_percent, "% of flow"),
    ]
    if r.null_flow is not None:
        err = "" if r.null_flow_error is None else f" +- {r.null_flow_error:.2g} (std. error)"
        summary += [
            (
                "measured flow at spool 0 " + ("(kept)" if r.null_flow_kept else "(table: 0)"),
                f"{r.null_flow:.3g}{err}",
                "in^3/s",
            ),
            ("equivalent spool offset", r.null_spool_offset, "fraction"),
        ]
    if spec is not None:
        summary += [
            ("specified K_v", spec, "in^3/s"),
            ("identified / specified", r.initial_flow_gain_ratio, "-"),
        ]
    print_table("Summary", summary)
    if r.gain_plausible is False:
        warn(
            f"the identified initial flow gain is {r.initial_flow_gain_ratio:.3g} x the specified K_v: "
            "check the units of the runs (time in s, displacement in in, spool as a fraction; "
            f"see --scale) before using this flow table ({FLOW_GAIN_RATIO.text()}: eft check, "
            "eft simulate and eft export refuse it)"
        )
    for run in r.run_points:
        note(
            f"{run.name}: spool {float(run.spool_samples.min()):+.3f} to "
            f"{float(run.spool_samples.max()):+.3f}, covers "
            f"{sum(math.isfinite(v) for v in run.flow)} control points"
        )
    write_flow_table(r, out, force)
    note(f"wrote {out}")
    result = r.to_dict()
    write_result(json_out, result, force)
    if plot is not None:
        from ..plots import save_figure
        from ..plots.identify import flow_figure

        save_figure(flow_figure(r), plot, force)
        note(f"wrote {plot}")
    record_step(store, "identify/flow", r, inputs=[*runs, config], outputs=[out, json_out, plot])


def stiffness(
    file: Path = typer.Argument(
        ...,
        help="Static loading test (CSV or HDF5 with displacement (in) and force (kip) columns).",
    ),
    out: Path | None = typer.Option(
        None, "--out", "-o", help="Write the result as JSON to this file."
    ),
    bilinear: bool = typer.Option(
        False,
        "--bilinear",
        help="Fit initial stiffness, reduced stiffness and the precompression (Section 4.4).",
    ),
    displacement: str = typer.Option(
        "displacement", "--displacement", help="Column of the displacement (in)."
    ),
    force_column: str = typer.Option("force", "--force-column", help="Column of the force (kip)."),
    scale: list[str] | None = SCALE,
    plot: Path | None = PLOT,
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Least-squares stiffness from a static loading test (Fig. 4.10)."""
    from ..identify.structure import identify_stiffness
    from ..runs import parse_scale, read_table

    check_outputs(force, out, plot, store=store)
    need = {displacement: "in", force_column: "kip"}
    table = read_table(file, scale=parse_scale(scale or []), require=list(need), units=need)
    r = identify_stiffness(
        table.column(displacement), table.column(force_column), bilinear=bilinear, source=str(file)
    )
    rows = [("stiffness k", r.stiffness, "kip/in")]
    if r.stiffness_2 is not None:
        rows += [
            ("stiffness beyond precompression k_2", r.stiffness_2, "kip/in"),
            ("precompression", r.precompression, "in"),
        ]
    rows += [
        ("R^2", r.r_squared, "-"),
        ("RMS force residual", r.rms_error, "kip"),
        ("points", r.samples, ""),
    ]
    print_table(f"Stiffness ({r.model} fit through the origin) from {file}", rows)
    result = r.to_dict()
    write_result(out, result, force)
    if plot is not None:
        from ..plots import save_figure
        from ..plots.identify import stiffness_figure

        save_figure(stiffness_figure(r), plot, force)
        note(f"wrote {plot}")
    record_step(store, "identify/stiffness", r, inputs=[file], outputs=[out, plot])


def damping(
    file: Path = typer.Argument(
        ..., help="Free-vibration run from release (CSV with a time column, s, or HDF5)."
    ),
    out: Path | None = typer.Option(
        None, "--out", "-o", help="Write the result as JSON to this file."
    ),
    weight: float | None = typer.Option(
        None, "--weight", help="Structural weight W (kip), m = W/g; default from --config."
    ),
    stiffness: float | None = typer.Option(
        None, "--stiffness", help="Initial stiffness k (kip/in); default from --config."
    ),
    stiffness_from: Path | None = typer.Option(
        None,
        "--stiffness-from",
        help="JSON written by `eft identify stiffness` (kip/in, in): its stiffness and, for a "
        "--bilinear fit, stiffness_2 and precompression (--stiffness, --stiffness-2, "
        "--precompression or --yield-displacement given here take precedence).",
    ),
    stiffness_2: float | None = typer.Option(
        None,
        "--stiffness-2",
        help="Stiffness beyond the breakpoint (kip/in), with --precompression or "
        "--yield-displacement; default from --config.",
    ),
    precompression: float | None = typer.Option(
        None,
        "--precompression",
        help="Spring precompression (in): the precompressed cart spring of Section 4.4 "
        "(k up to it, --stiffness-2 beyond); default from --config.",
    ),
    yield_displacement: float | None = typer.Option(
        None,
        "--yield-displacement",
        help="Yield displacement (in): the bilinear hysteretic spring of Chapter 8; "
        "default from --config.",
    ),
    response: str = typer.Option(
        "displacement",
        "--response",
        help="Response compared with the simulation: displacement (in) or velocity (in/s).",
    ),
    displacement: str = typer.Option(
        "displacement", "--displacement", help="Channel of the displacement (in)."
    ),
    velocity: str = typer.Option("velocity", "--velocity", help="Channel of the velocity (in/s)."),
    force_column: str | None = typer.Option(
        None,
        "--force-column",
        help="Channel of a measured actuator force used as input (kip, Section 7.3.1); default free vibration.",
    ),
    fit_mass: bool = typer.Option(
        False, "--fit-mass", help="Also fit the mass (kip*s^2/in), as in Section 8.2."
    ),
    substeps: int = typer.Option(10, "--substeps", help="Integration steps per sample (-)."),
    time: str = TIME,
    scale: list[str] | None = SCALE,
    drop_nan: bool = DROP_NAN,
    config: Path | None = CONFIG_OPTIONAL,
    plot: Path | None = PLOT,
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Viscous damping and Coulomb friction (and mass) from a free vibration (Eq. 3.38).

    The spring is linear unless --config or --precompression / --yield-displacement say
    otherwise; a record that goes beyond a precompression or yield needs that model.
    """
    from ..config import structural_mass
    from ..errors import OptionError
    from ..identify.springs import read_stiffness_result, spring_model
    from ..identify.structure import RESIDUAL_NOISE_WARNING, identify_damping

    check_outputs(force, out, plot, store=store)
    cfg = None
    if config is not None:
        from ..config import load_system

        cfg = load_system(config)
    mass = structural_mass(cfg, weight=weight, purpose="the damping identification")
    spring = spring_model(
        cfg,
        static=None if stiffness_from is None else read_stiffness_result(stiffness_from),
        stiffness=stiffness,
        stiffness_2=stiffness_2,
        precompression=precompression,
        yield_displacement=yield_displacement,
    )
    if response not in ("displacement", "velocity"):
        raise OptionError(f"--response {response!r}: must be 'displacement' or 'velocity'")
    motion = {displacement: "in", velocity: "in/s"}  # both used for the initial state
    compared = displacement if response == "displacement" else velocity
    need = {compared: motion.get(compared, ""), **({force_column: "kip"} if force_column else {})}
    run = _reading(time, scale, drop_nan).read(file, need, motion)
    r = identify_damping(
        run,
        mass=mass,
        spring=spring,
        response=response,
        velocity=velocity,
        displacement=displacement,
        force=force_column,
        fit_mass=fit_mass,
        substeps=substeps,
    )
    ci = r.confidence_95

    def band(key: str) -> str:
        lo, hi = ci.get(key, [None, None])
        return "" if lo is None or hi is None else f"{lo:.4g} .. {hi:.4g}"

    unit = r.response_unit
    print_table(
        f"Free-vibration fit ({r.spring} spring, {response}) from {file}, first {r.fit_duration:.3g} s",
        [
            ("damping ratio", r.damping_ratio, "-", band("damping_ratio")),
            (
                "damping coefficient c",
                r.damping_coefficient,
                "kip*s/in",
                band("damping_coefficient"),
            ),
            ("friction F_c", r.friction, "kip", band("friction")),
            (
                "mass" + (" (fitted)" if fit_mass else " (given)"),
                r.mass,
                "kip*s^2/in",
                band("mass"),
            ),
            ("natural frequency", r.natural_frequency_hz, "Hz", band("natural_frequency_hz")),
            ("RMS residual", r.rms_error, unit, ""),
            ("record noise (estimated)", r.noise_rms, unit, ""),
            ("model evaluations", r.evaluations, "", ""),
        ],
        ("quantity", "value", "unit", "95 % interval"),
    )
    if spring.kind == "linear":
        spring_text = f"linear, k = {spring.stiffness:.4g} kip/in"
    else:
        what = "precompression" if spring.kind == "precompressed" else "yield displacement"
        spring_text = (
            f"{spring.kind}, k = {spring.stiffness:.4g} kip/in, k_2 = {spring.stiffness_2:.4g} "
            f"kip/in, {what} {spring.breakpoint:.4g} in"
        )
    note(f"spring: {spring_text}; record peak {float(abs(r.measured).max()):.4g} {unit}")
    if not r.follows_record:
        note(
            f"warning: the RMS residual is {r.residual_to_noise:.1f} x the record's noise "
            f"(limit {RESIDUAL_NOISE_WARNING:g}): the model does not follow the record; check "
            "the spring model (--config, --precompression, --yield-displacement), the "
            "stiffness and the mass (--fit-mass)"
        )
    result = r.to_dict()
    write_result(out, result, force)
    if plot is not None:
        from ..plots import save_figure
        from ..plots.identify import damping_figure

        save_figure(damping_figure(r), plot, force)
        note(f"wrote {plot}")
    record_step(
        store, "identify/damping", r, inputs=[file, config, stiffness_from], outputs=[out, plot]
    )


def register(app: typer.Typer) -> None:
    """Add ``eft identify valve|flow|stiffness|damping`` to the root app."""
    grp = typer.Typer(
        help="Identification of Appendix 3 from recorded lab runs: servovalve dynamics, flow "
        "curve, stiffness, damping and friction.",
        no_args_is_help=True,
    )
    grp.command("valve")(valve)
    grp.command("flow")(flow)
    grp.command("stiffness")(stiffness)
    grp.command("damping")(damping)
    app.add_typer(grp, name="identify")
