"""`eft export header|compensator`: the hand-off to the real-time DSP (Appendix 6)."""

from __future__ import annotations

from pathlib import Path

import typer

from ..limits import OFFSET_AVERAGING_TIME, SIGNAL_RANGE
from ..units import convert
from .common import CONFIG, FORCE, STORE, check_outputs, command_line, note, print_table


def header(
    flow_table: Path = typer.Argument(
        ..., help="Identified flow table CSV (spool fraction -1..1, flow in^3/s)."
    ),
    config: Path = CONFIG,
    out: Path = typer.Option(
        Path("eft_nonlinear.h"), "--out", "-o", help="Header file to write (C source)."
    ),
    sed: Path | None = typer.Option(
        None,
        "--sed",
        help="Also write a sed script that replaces the constants the listing's main() "
        "hard-codes (Ks, Gp, A, CF, Ps, cmd*1.02) with the header's defines.",
    ),
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Write a drop-in eft_nonlinear.h (Appendix 6) from a flow table and the system file.

    Besides the listing's names (DT, V_SENS, Tl_DEF, Xflow, ...) it defines EFT_KS, EFT_GP,
    EFT_A, EFT_CF, EFT_PS and EFT_CMD_FACTOR for the six values the listing hard-codes, and
    names the lines of main() to replace; the flow table is refused when its initial slope
    is not 0.7-1.3 times the system file's K_v.
    """
    from ..config import load_system
    from ..design.compensation import check_flow_table
    from ..export.header import export_header, sed_script
    from ..fileio import write_text
    from ..flowtable import read_flow_table

    check_outputs(force, out, sed, store=store)
    cfg = load_system(config)
    curve = read_flow_table(flow_table)
    check_flow_table(curve, cfg, "FLOW_TABLE")
    res = export_header(curve, cfg, out, force)
    if sed is not None:
        write_text(sed, sed_script(), force)
    print_table(
        f"DSP header {out}",
        [
            ("MAXPTS (flow-table points)", res.npts, "-"),
            ("DT (sample period)", convert(res.sample_period, "s", "ms"), "ms"),
            ("V_SENS (velocity sensitivity)", res.velocity_sensitivity, "V/(in/s)"),
            ("Tl_DEF", convert(res.tl_def, "s", "ms"), "ms"),
            ("Tl = Tl_DEF/(1-ALPHA) = T_ld", convert(res.lead_time, "s", "ms"), "ms"),
            ("EFT_GP (Gp of main(); the listing: 1.0012)", cfg.require("controller.p_gain"), "-"),
            ("EFT_KS (Ks of main())", cfg.require("servovalve.gain"), "1/V"),
            (
                "EFT_CMD_FACTOR (cmd*1.02 in the listing)",
                cfg.require("compensation.command_factor"),
                "-",
            ),
        ],
    )
    note(f"wrote {out}")
    if sed is not None:
        note(f"wrote {sed} (sed -f {sed.name} eft_nonlinear.c > eft_nonlinear_eft.c)")
    if store is not None:
        from ..store import record_result

        record_result(
            store,
            "export/header",
            res.to_dict(),
            units={
                "sample_period": "s",
                "lead_time": "s",
                "tl_def": "s",
                "velocity_sensitivity": "V/(in/s)",
            },
            inputs=[flow_table, config],
            outputs=[out] + ([sed] if sed is not None else []),
            command_line=command_line(),
        )


def compensator(
    config: Path = CONFIG,
    flow: Path | None = typer.Option(
        None,
        "--flow",
        help="Identified flow table CSV (spool fraction, flow in^3/s); default linear K_v.",
    ),
    out_dir: Path = typer.Option(
        ..., "--out-dir", help="Directory for eft_compensator.h/.c and eft_compensator_params.c."
    ),
    mode: str = typer.Option(
        "nonlinear",
        "--mode",
        help="Compensation: nonlinear (Section 6.4), linear (Section 6.3) or none.",
    ),
    beyond: str = typer.Option(
        "clamp",
        "--beyond",
        help="Beyond the flow table: clamp (hold +-1) or extrapolate; both counted.",
    ),
    level: float = typer.Option(
        1.0,
        "--level",
        help="Compensation level (fraction; 1 = full; above 1 over-compensates; at most 1.5).",
    ),
    offset_time: float = typer.Option(
        OFFSET_AVERAGING_TIME.value,
        "--offset-time",
        help="Initial offset averaging time (s); 10 s in Section 6.4.",
    ),
    command_gain: float | None = typer.Option(
        None,
        "--command-gain",
        help="Factor on the command voltage (-); default [compensation] command_factor "
        "(Appendix 6 used 1.02).",
    ),
    spool_full_scale: float = typer.Option(
        SIGNAL_RANGE.value, "--spool-full-scale", help="Spool signal at full opening (V)."
    ),
    delay: float | None = typer.Option(
        None, "--delay", help="Servovalve delay T_d to compensate (s); default [servovalve] delay."
    ),
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Write a portable C99 compensator (step function over a state struct) for the DSP."""
    from ..config import load_system
    from ..design.compensation import check_flow_table
    from ..export.compensator import export_compensator
    from ..flowtable import read_flow_table

    check_outputs(force, store=store)
    cfg = load_system(config)
    curve = None if flow is None else read_flow_table(flow)
    if curve is not None:
        check_flow_table(curve, cfg, "--flow")
    res = export_compensator(
        cfg,
        curve,
        out_dir,
        mode=mode,
        beyond=beyond,
        level=level,
        offset_time=offset_time,
        command_gain=command_gain,
        spool_full_scale=spool_full_scale,
        delay=delay,
        overwrite=force,
    )
    c_cur, c_in, c_out = res.lead_coefficients
    print_table(
        f"C compensator in {out_dir}",
        [
            ("mode", res.mode, ""),
            ("beyond the table", res.beyond, ""),
            ("lead time T_ld", convert(res.lead_time, "s", "ms"), "ms"),
            ("sample period", convert(res.sample_period, "s", "ms"), "ms"),
            ("c_cur", c_cur, "-"),
            ("c_in", c_in, "-"),
            ("c_out", c_out, "-"),
            ("offset samples", res.offset_samples, "-"),
            ("flow-table points", res.npts, "-"),
        ],
    )
    for f in res.files:
        note(f"wrote {f}")
    if store is not None:
        from ..store import record_result

        record_result(
            store,
            "export/compensator",
            res.to_dict(),
            units={"lead_time": "s", "sample_period": "s"},
            inputs=[config] + ([flow] if flow is not None else []),
            outputs=list(res.files),
            command_line=command_line(),
        )


def register(app: typer.Typer) -> None:
    """Add ``eft export ...`` to the root app."""
    grp = typer.Typer(
        help="Hand-off to the real-time DSP: eft_nonlinear.h and a portable C compensator.",
        no_args_is_help=True,
    )
    grp.command("header")(header)
    grp.command("compensator")(compensator)
    app.add_typer(grp, name="export")
