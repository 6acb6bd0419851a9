"""`eft design gain|flow-test|compensation` and `eft check`: the planning half of Appendix 3."""

from __future__ import annotations

import re
from pathlib import Path

import typer

from .common import (
    CONFIG,
    FORCE,
    PLOT,
    STORE,
    check_outputs,
    check_store,
    command_line,
    note,
    print_table,
    record_step,
    warn,
    write_result,
)

OUT = typer.Option(None, "--out", "-o", help="Write the result as JSON to this file.")


def gain(
    config: Path = CONFIG,
    out: Path | None = OUT,
    p_gain: float | None = typer.Option(
        None,
        "--p-gain",
        help="Controller P gain (-) at which the Routh array and poles are shown; default [controller] p_gain.",
    ),
    leakage_range: str | None = typer.Option(
        None,
        "--leakage-range",
        help="Also tabulate the maximum P gain against proportional leakage START:STOP[:STEP] (in^3/s/ksi; step default 1), Fig. 7.2.",
    ),
    plot: Path | None = PLOT,
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Maximum stable controller P gain (Routh's criterion on Eq. 5.1, cross-checked by the roots).

    As in Appendix 3 the controller is its P gain alone: the D gain is not in the Routh
    analysis (the JSON says so with ``d_gain_in_model: false``); the maximum P gain with the
    system file's D gain is reported beside it for information.
    """
    from ..config import load_system
    from ..design.stability import GAIN_UNITS, design_gain, parse_range, sign_changes

    check_outputs(force, out, plot)
    check_store(store)
    cfg = load_system(config)
    cl = None if leakage_range is None else parse_range(leakage_range)
    design = design_gain(cfg, p_gain=p_gain, leakage_range=cl)
    r = design.result
    print_table(
        "Maximum controller P gain (Section 4.5, Appendix 3)",
        [
            ("max P gain (Routh)", r.max_p_gain, "-"),
            ("max P gain (roots)", r.max_p_gain_roots, "-"),
            ("crossing mode frequency", r.crossing_frequency_hz, "Hz"),
            ("proportional leakage C_l", r.leakage, "in^3/s/ksi"),
            ("P gain shown", r.p_gain, "-"),
            ("stable at that gain", r.stable, ""),
            ("D gain G_d (system file; not in the model above)", r.d_gain, "s"),
            ("max P gain with G_p + G_d s (roots, for information)", r.max_p_gain_with_d_gain, "-"),
        ],
    )
    note(
        "The model is the P controller alone, as in Appendix 3: the D gain is ignored by the "
        "Routh array, the roots and the poles shown."
    )
    n = len(r.routh_array)
    rows = [
        (f"s^{n - 1 - i}", *(v if v != 0.0 or j == 0 else "" for j, v in enumerate(row)))
        for i, row in enumerate(r.routh_array)
    ]
    width = len(r.routh_array[0])
    print_table(
        f"Routh array at G_p = {r.p_gain:.5g}",
        rows,
        ("row", "first column", *(f"column {j + 1}" for j in range(1, width))),
    )
    note(
        f"Routh first column: {sign_changes(r.routh_first_column)} sign changes = "
        "number of poles in the right half-plane"
    )
    seen = set()
    pole_rows = []
    for p in r.poles:
        key = (round(p.real, 6), round(abs(p.imag), 6))
        if key in seen:
            continue
        seen.add(key)
        pole_rows.append((p.real, abs(p.imag), p.frequency_hz, p.damping_ratio))
    print_table(
        f"Poles at G_p = {r.p_gain:.5g} (conjugate pairs once)",
        pole_rows,
        ("real (rad/s)", "+-imag (rad/s)", "frequency (Hz)", "damping ratio"),
    )
    tables = None
    if design.curve is not None:
        c = design.curve
        print_table(
            "Maximum P gain against leakage (Fig. 7.2)",
            list(zip(c.leakage.tolist(), c.max_p_gain.tolist(), strict=True)),
            ("C_l (in^3/s/ksi)", "max P gain (-)"),
        )
        tables = {"leakage_curve": {"leakage": c.leakage, "max_p_gain": c.max_p_gain}}
    result = design.to_dict()
    write_result(out, result, force)
    if plot is not None:
        from ..plots.design import plot_gain

        plot_gain(design, plot, force)
        note(f"wrote {plot}")
    record_step(store, "design/gain", result, GAIN_UNITS, [config], tables)


def flow_test(
    config: Path = CONFIG,
    out: Path | None = OUT,
    secant_flow: float = typer.Option(
        600.0, "--secant-flow", help="Flow of the secant's point (in^3/s); Appendix 3 uses 600."
    ),
    secant_spool: float = typer.Option(
        1.0,
        "--secant-spool",
        help="Spool opening of the secant's point (fraction, 0-1]; default full opening.",
    ),
    openings: str = typer.Option(
        "0.2,0.4,0.6,0.8,0.9",
        "--openings",
        help="Target spool openings (fractions, comma-separated).",
    ),
    p_gain: float = typer.Option(
        1.0,
        "--p-gain",
        help="Controller P gain in displacement control during the test (-); 1.0 as in Section 4.2.1.",
    ),
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Frequencies (Eq. A3.5/A3.6) and amplitudes of the flow-curve identification tests."""
    from ..config import load_system
    from ..design.flowtest import flow_test_plan
    from ..errors import OptionError

    check_outputs(force, out)
    check_store(store)
    try:
        targets = [float(v) for v in openings.split(",") if v.strip()]
    except ValueError:
        raise OptionError(
            f"--openings: expected comma-separated fractions, got {openings!r}"
        ) from None
    cfg = load_system(config)
    plan = flow_test_plan(
        cfg, secant_flow=secant_flow, secant_spool=secant_spool, openings=targets, p_gain=p_gain
    )
    print_table(
        "Flow identification test frequency (Eq. A3.6, DC error 90% of command)",
        [
            ("with initial flow gain K_v", plan.frequency_initial, "Hz"),
            ("with secant gain", plan.frequency_secant, "Hz"),
            ("K_v", plan.flow_gain, "in^3/s"),
            ("secant gain", plan.secant_gain, "in^3/s"),
            ("P gain (displacement control)", plan.p_gain, "-"),
            ("displacement conversion C_d", plan.displacement_conversion, "V/in"),
        ],
    )
    print_table(
        "Command amplitudes for target spool openings",
        [
            (
                o.spool_opening,
                o.amplitude,
                "-" if o.stroke_fraction is None else o.stroke_fraction,
                o.piston_amplitude,
                o.command_voltage,
                "yes" if o.within_range else "NO",
            )
            for o in plan.openings
        ],
        (
            "spool opening (-)",
            "command amplitude (in)",
            "of half stroke (-)",
            "piston amplitude (in)",
            "command (V)",
            "within +-10 V and stroke",
        ),
    )
    beyond = [o.spool_opening for o in plan.openings if not o.within_range]
    if beyond:
        note(
            "warning: openings "
            + ", ".join(f"{x:g}" for x in beyond)
            + " need a command beyond +-10 V or the half stroke: not reachable with this plan"
        )
    result = plan.to_dict()
    write_result(out, result, force)
    record_step(
        store,
        "design/flow-test",
        result,
        {
            "frequency_initial": "Hz",
            "frequency_secant": "Hz",
            "flow_gain": "in^3/s",
            "secant_gain": "in^3/s",
            "displacement_conversion": "V/in",
            "area": "in^2",
        },
        [config],
    )


def compensation(
    config: Path = CONFIG,
    out: Path | None = OUT,
    delay: float | None = typer.Option(
        None, "--delay", help="Servovalve delay T_d to compensate (s); default [servovalve] delay."
    ),
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Constants the DSP needs: K_c (Eq. 6.2), T_ld (Eq. 5.6), lead coefficients (Eq. 6.4), RF (Eq. 5.4)."""
    from ..config import load_system
    from ..design.compensation import COMPENSATION_UNITS, design_compensation

    check_outputs(force, out)
    check_store(store)
    cfg = load_system(config)
    d = design_compensation(cfg, delay=delay)
    c_cur, c_in, c_out = d.lead_coefficients
    rows = [
        ("compensation gain K_c (Eq. 6.2)", d.compensation_gain, "-"),
        ("servovalve delay T_d", d.delay * 1e3, "ms"),
        ("controller lead G_d/G_p", d.controller_lead * 1e3, "ms"),
        ("lead time T_ld (Eq. 5.6)", d.lead_time * 1e3, "ms"),
        ("alpha", d.alpha, "-"),
        ("sample period T", d.sample_period * 1e3, "ms"),
        ("c_cur (Eq. 6.4)", c_cur, "-"),
        ("c_in", c_in, "-"),
        ("c_out", c_out, "-"),
        ("tracking error RF (Eq. 5.4)", d.tracking_error * 100, "%"),
        ("initial flow gain K_v (Eq. 4.7)", d.flow_gain, "in^3/s"),
    ]
    if d.valve_model is not None:
        rows += [
            ("Eq. 4.6 delay A_v/(K_3 K_vp)", d.valve_model.delay * 1e3, "ms"),
            ("Eq. 4.6 natural frequency", d.valve_model.natural_frequency_hz, "Hz"),
            ("Eq. 4.6 damping ratio", d.valve_model.damping_ratio * 100, "%"),
        ]
    if d.capacities is not None:
        c = d.capacities
        rows += [
            ("actuator capacity", c.actuator_capacity, "kip"),
            ("servovalve flow capacity", c.flow_capacity, "in^3/s"),
            ("servovalve flow capacity", c.flow_capacity_gpm, "gpm"),
            ("limit: peak effective force (50%)", c.max_force, "kip"),
            ("limit: peak velocity (80% flow / A)", c.max_velocity, "in/s"),
        ]
    print_table("Compensation constants (Sections 5.4.1, 6.3)", rows)
    result = d.to_dict()
    write_result(out, result, force)
    record_step(store, "design/compensation", result, COMPENSATION_UNITS, [config])


def check(
    command_file: Path = typer.Argument(
        ..., help="Effective-force command file (Appendix 5 format; kip, s)."
    ),
    config: Path = CONFIG,
    flow: Path | None = typer.Option(
        None,
        "--flow",
        help="Identified flow table CSV (spool fraction, flow in^3/s); default linear K_v.",
    ),
    out: Path | None = OUT,
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Match test and equipment capacity (Appendix 3); exit code 1 when a limit is exceeded."""
    from ..config import load_system
    from ..design.capacity import check_capacity
    from ..flowtable import read_flow_table
    from ..force_commands import read_command
    from .exit_codes import EXIT_LIMIT

    check_outputs(force, out)
    check_store(store)
    step = None if store is None else check_step(command_file)
    cfg = load_system(config)
    command = read_command(command_file)
    curve = None if flow is None else read_flow_table(flow)
    result = check_capacity(cfg, command, curve)
    rows = []
    for i in result.items:
        op = "<=" if i.kind == "max" else ">="
        rows.append(
            (
                i.name,
                i.value,
                f"{op} {i.limit:.4g}",
                i.unit,
                f"{100 * i.margin:.1f}%",
                "-" if i.time is None else f"{i.time:.3f}",
                "ok" if i.passed else ("EXCEEDED" if i.kind == "max" else "TOO LOW"),
            )
        )
    print_table(
        f"Capacity check of {command_file.name} (Appendix 3)",
        rows,
        ("check", "value", "limit", "unit", "margin", "time (s)", "verdict"),
    )
    from ..force_commands import mass_warnings

    for message in mass_warnings(command, cfg.require("structure.mass", "eft check")):
        warn(message)
    if curve is None:
        warn(
            "no --flow: the spool check used the linear Q = K_v x_v (Eq. 3.45), which overstates "
            "the valve's flow at large openings; give the identified flow table (eft identify flow)"
        )
    note(f"verdict: {result.verdict}")
    data = result.to_dict()
    write_result(out, data, force)
    if store is not None:
        # One step per command, as the pipeline records it: check/<command file stem>.
        from ..store import record_result

        where = record_result(
            store,
            step,
            data,
            units=CHECK_UNITS,
            inputs=[str(p) for p in (command_file, config, flow) if p is not None],
            outputs=[out] if out is not None else [],
            command_line=command_line(),
            status="ok" if result.passed else "failed",
        )
        note(f"recorded in {store}:{where}")
    if not result.passed:
        raise typer.Exit(EXIT_LIMIT)


#: Units of the scalar keys of the ``eft check`` result.
CHECK_UNITS = {"actuator_capacity": "kip", "flow_capacity": "in^3/s", "peak_displacement": "in"}


def check_step(command_file: Path) -> str:
    """Campaign step of a capacity check: ``check/<command file stem>`` (as in the pipelines)."""
    from ..errors import OptionError

    stem = command_file.stem
    if not re.match(r"^[A-Za-z0-9_.-]+$", stem) or re.match(r"^v\d{3,}$", stem):
        raise OptionError(
            f"--store: command file name {command_file.name!r} cannot name a campaign step "
            "check/<stem> (use letters, digits, '_', '-', '.'; not a version name like v001)"
        )
    return f"check/{stem}"


def register(app: typer.Typer) -> None:
    """Add ``eft design ...`` and ``eft check`` to the root app."""
    grp = typer.Typer(
        help="Design calculations of Appendix 3: P gain, flow tests, compensation constants.",
        no_args_is_help=True,
    )
    grp.command("gain")(gain)
    grp.command("flow-test")(flow_test)
    grp.command("compensation")(compensation)
    app.add_typer(grp, name="design")
    app.command("check")(check)
