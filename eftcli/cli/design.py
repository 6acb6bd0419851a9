"""`eft design gain|flow-test|compensation` and `eft check`: the planning half of Appendix 3."""

from __future__ import annotations

import re
from pathlib import Path

import typer

from .common import (
    COMPENSATION,
    CONFIG,
    FORCE,
    LEAKAGE_RANGE,
    LEVEL,
    PLOT,
    STORE,
    CheckCompensation,
    check_outputs,
    check_store,
    command_line,
    leakage_bounds,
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

    As in Appendix 3 the Routh analysis takes the controller's P gain alone (the JSON says
    so with ``d_gain_in_model: false``).  The limit of the loop as run - the PD controller,
    the leakage, the DSP's 10 s start-up without compensation and the compensated loop - is
    reported beside it (``p_gain_limit``; ``stable``): it is the limit eft check applies.
    """
    from ..config import load_system
    from ..design.stability import design_gain, parse_range, sign_changes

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
            ("stable at that gain, P controller alone", r.stable_p_only, ""),
            ("D gain G_d (system file; not in the model above)", r.d_gain, "s"),
            ("max P gain with G_p + G_d s (roots, for information)", r.max_p_gain_with_d_gain, "-"),
        ],
    )
    note(
        "The model is the P controller alone, as in Appendix 3: the D gain is ignored by the "
        "Routh array, the roots and the poles shown."
    )
    if r.loop is not None:
        lp = r.loop
        rows = [
            ("start-up loop limit (no compensation, Appendix 6)", lp.startup.limit, "-"),
        ]
        if lp.compensated is not None:
            rows += [
                ("compensated loop limit", lp.compensated.limit, "-"),
                (
                    "compensated structural damping ratio",
                    lp.compensated.structure_damping_ratio,
                    "-",
                ),
            ]
        rows += [
            ("P gain limit of the loop as run", lp.limit, "-"),
            ("margin at G_p", lp.value_in("margin", "%"), "%"),
            ("stable as run", lp.stable, ""),
        ]
        print_table(
            f"The loop as run at G_p = {lp.p_gain:.5g} (PD controller G_d = {lp.value_in('d_gain', 'ms'):g} ms, "
            f"C_l = {lp.leakage:g} in^3/s/ksi; the limit eft check applies)",
            rows,
        )
        (note if lp.stable else warn)(lp.advice())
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
    pole_rows = [(p.real, p.imag, p.frequency_hz, p.damping_ratio) for p in r.distinct_poles()]
    print_table(
        f"Poles at G_p = {r.p_gain:.5g} (conjugate pairs once)",
        pole_rows,
        ("real (rad/s)", "+-imag (rad/s)", "frequency (Hz)", "damping ratio"),
    )
    if design.curve is not None:
        c = design.curve
        cols = [c.leakage.tolist(), c.max_p_gain.tolist()]
        names = ("C_l (in^3/s/ksi)", "max P gain, P only (Fig. 7.2)")
        if c.max_p_gain_as_run is not None:
            cols.append(c.max_p_gain_as_run.tolist())
            names += ("limit of the loop as run",)
        print_table(
            "Maximum P gain against leakage (Fig. 7.2)", list(zip(*cols, strict=True)), names
        )
    write_result(out, design.to_dict(), force)
    if plot is not None:
        from ..plots import save_figure
        from ..plots.design import gain_figure

        save_figure(gain_figure(design), plot, force)
        note(f"wrote {plot}")
    record_step(store, "design/gain", design, inputs=[config], outputs=[out, plot])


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
    write_result(out, plan.to_dict(), force)
    record_step(store, "design/flow-test", plan, inputs=[config])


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
    from ..design.compensation import design_compensation

    check_outputs(force, out)
    check_store(store)
    cfg = load_system(config)
    d = design_compensation(cfg, delay=delay)
    c_cur, c_in, c_out = d.lead_coefficients
    rows = [
        ("compensation gain K_c (Eq. 6.2)", d.compensation_gain, "-"),
        ("servovalve delay T_d", d.value_in("delay", "ms"), "ms"),
        ("controller lead G_d/G_p", d.value_in("controller_lead", "ms"), "ms"),
        ("lead time T_ld (Eq. 5.6)", d.value_in("lead_time", "ms"), "ms"),
        ("alpha", d.alpha, "-"),
        ("sample period T", d.value_in("sample_period", "ms"), "ms"),
        ("c_cur (Eq. 6.4)", c_cur, "-"),
        ("c_in", c_in, "-"),
        ("c_out", c_out, "-"),
        ("tracking error RF (Eq. 5.4)", d.value_in("tracking_error", "%"), "%"),
        ("initial flow gain K_v (Eq. 4.7)", d.flow_gain, "in^3/s"),
    ]
    if d.valve_model is not None:
        rows += [
            ("Eq. 4.6 delay A_v/(K_3 K_vp)", d.valve_model.value_in("delay", "ms"), "ms"),
            ("Eq. 4.6 natural frequency", d.valve_model.natural_frequency_hz, "Hz"),
            ("Eq. 4.6 damping ratio", d.valve_model.value_in("damping_ratio", "%"), "%"),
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
    write_result(out, d.to_dict(), force)
    record_step(store, "design/compensation", d, inputs=[config])


def check(
    command_file: Path = typer.Argument(
        ..., help="Effective-force command file (Appendix 5 format; kip, s)."
    ),
    config: Path = CONFIG,
    flow: Path | None = typer.Option(
        None,
        "--flow",
        help="Identified flow table CSV (spool fraction, flow in^3/s); default linear K_v. "
        "Refused when its initial slope is not 0.7-1.3 x the system file's K_v.",
    ),
    robust: bool = typer.Option(
        False,
        "--robust",
        help="Also rehearse the corners of [uncertainty] (flow curve, delay, supply pressure, "
        "leakage, damping) in parallel and report each row's worst value and corner.",
    ),
    accept_marginal: bool = typer.Option(
        False,
        "--accept-marginal",
        help="Exit 0 on a marginal verdict (nominal passes, a corner does not); default exit 1.",
    ),
    leakage_range: str | None = LEAKAGE_RANGE,
    header: Path | None = typer.Option(
        None,
        "--header",
        help="An eft_nonlinear.h to compare with the system file (and --flow); any value "
        "that differs fails the check.",
    ),
    compensation: CheckCompensation = COMPENSATION,
    level: float = LEVEL,
    out: Path | None = OUT,
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Go/no-go of a command: capacity (Appendix 3), stability, signals and a rehearsal.

    Exit 0 pass, 1 fail or marginal (a robust corner fails; 0 with --accept-marginal), 2 bad
    input.  The rehearsal runs the 10 s DSP start-up (no compensation, Appendix 6) before
    the command.
    """
    from ..config import load_system
    from ..design.compensation import check_flow_table
    from ..design.gonogo import go_no_go
    from ..fileio import check_input
    from ..flowtable import read_flow_table
    from ..force_commands import read_command
    from .exit_codes import EXIT_LIMIT

    check_outputs(force, out)
    check_store(store)
    step = None if store is None else check_step(command_file)
    cfg = load_system(config)
    command = read_command(command_file)
    curve = None if flow is None else read_flow_table(flow)
    if curve is not None:
        check_flow_table(curve, cfg, "--flow")
    if header is not None:
        check_input(header)
    lr = leakage_bounds(leakage_range)
    result = go_no_go(
        cfg,
        command,
        flow=curve,
        compensation=compensation.value,
        level=level,
        header=header,
        robust=robust,
        leakage_range=lr,
    )
    rows = []
    for i in result.items:
        op = "<=" if i.kind == "max" else ">="
        rows.append(
            (
                i.name,
                i.value,
                f"{op} {i.limit:.4g}",
                i.unit,
                # against a limit of 0 the margin is the difference itself (in the row's unit)
                f"{i.margin:.3g}" if i.limit == 0 and i.unit != "-" else f"{100 * i.margin:.1f}%",
                "-" if i.time is None else f"{i.time:.3f}",
                "ok" if i.passed else ("EXCEEDED" if i.kind == "max" else "TOO LOW"),
            )
        )
    print_table(
        f"Go/no-go of {command_file.name} (Appendix 3 and the loop as run)",
        rows,
        ("check", "value", "limit", "unit", "margin", "time (s)", "verdict"),
    )
    if robust:
        print_table(
            f"Robust rehearsal: the worst of {len(result.corners)} corners of [uncertainty]",
            [
                (
                    r.name,
                    r.worst_value,
                    r.worst_limit,
                    f"{100 * r.worst_margin:.1f}%",
                    r.corners_failed,
                    r.worst_corner if r.corners_failed else "-",
                )
                for r in result.robust
            ],
            ("check", "worst value", "limit", "margin", "corners failed", "worst corner"),
        )
    from ..force_commands import mass_warnings

    for i in result.items:  # the stability rows say what is true and what would change it
        if i.group == "stability" or (i.group == "DSP header" and not i.passed):
            (note if i.passed else warn)(f"{i.name}: {i.rule}")
    for message in mass_warnings(command, cfg.require("structure.mass", "eft check")):
        warn(message)
    if curve is None:
        warn(
            "no --flow: the spool check and the rehearsal used the linear Q = K_v x_v (Eq. 3.45), "
            "which overstates the valve's flow at large openings; give the identified flow "
            "table (eft identify flow)"
        )
    if result.rehearsal.diverged:
        warn(f"the rehearsal stopped: {result.rehearsal.diverged}")
    if robust:
        note(
            f"robust: {len(result.corners)} corners, {result.corners_failed} with a row beyond "
            "its limit"
        )
    note(f"verdict: {result.verdict}")
    for reason in result.reasons:
        note(f"  {reason}")
    data = result.to_dict()
    write_result(out, data, force)
    ok = result.verdict == "pass" or (result.verdict == "marginal" and accept_marginal)
    if store is not None:
        # One step per command, as the pipeline records it: check/<command file stem>.
        from ..store import record_result

        where = record_result(
            store,
            step,
            data,
            units=CHECK_UNITS,
            inputs=[str(p) for p in (command_file, config, flow, header) if p is not None],
            outputs=[out] if out is not None else [],
            command_line=command_line(),
            status="ok" if ok else "failed",
        )
        note(f"recorded in {store}:{where}")
    if not ok:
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
