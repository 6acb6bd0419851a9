"""``eft simulate`` (rehearse a test on the Chapter 3 model) and ``eft synth ...`` (synthetic
identification experiments with a known truth)."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

import typer

from .common import (
    CONFIG,
    FORCE,
    PLOT,
    STORE,
    check_outputs,
    note,
    print_table,
    record_step,
    warn,
)


class Compensation(StrEnum):
    """Velocity feedback compensation schemes (Sections 5.4-5.5, 6.3-6.4)."""

    none = "none"
    linear = "linear"
    nonlinear = "nonlinear"


class ValveModel(StrEnum):
    """Servovalve models (Eq. 3.7; Eq. 3.7 with tau = 0; Eq. 3.47)."""

    second_order = "second-order"
    first_order = "first-order"
    gain = "gain"


NOISE = typer.Option(
    0.0, "--noise", help="Measurement noise RMS, fraction of each channel's peak (e.g. 0.01 = 1%)."
)
SEED = typer.Option(0, "--seed", help="Seed of the noise generator (integer).")
OUT_CSV = typer.Option(
    ..., "--out", "-o", help="CSV file to write (the truth goes to <stem>.truth.json beside it)."
)
RATE = "Sample rate, Hz."


def register(app: typer.Typer) -> None:
    """Add ``simulate`` and the ``synth`` group to the root app."""
    app.command("simulate")(simulate)
    grp = typer.Typer(
        help="Synthetic identification experiments (CSV + truth JSON), simulated with the test-system model.",
        no_args_is_help=True,
    )
    grp.command("valve-sweep")(valve_sweep)
    grp.command("flow-run")(flow_run)
    grp.command("free-vibration")(free_vibration)
    grp.command("static-load")(static_load)
    app.add_typer(grp, name="synth")


def _levels(text: str) -> tuple[float, ...]:
    from ..errors import OptionError

    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise OptionError(
            f"--level must be comma-separated fractions (e.g. 0.9,0.95,1.0), got {text!r}"
        ) from None
    if not values or any(not v > 0 for v in values):
        raise OptionError(f"--level values must be positive fractions, got {text!r}")
    return values


def simulate(
    command_file: Path = typer.Argument(..., help="Force command file (Appendix 5 format, kip)."),
    config: Path = CONFIG,
    out: Path = typer.Option(
        ...,
        "--out",
        "-o",
        help="Result file: HDF5 (one dataset per channel, units as attributes), or CSV with --csv.",
    ),
    flow: Path | None = typer.Option(
        None,
        "--flow",
        help="Flow table CSV (spool fraction, flow in^3/s) of the servovalve; default linear K_v.",
    ),
    compensation: Compensation = typer.Option(
        Compensation.none, "--compensation", help="Velocity feedback compensation of the DSP."
    ),
    level: str = typer.Option(
        "1.0",
        "--level",
        help="Compensation level(s), fraction; several (comma-separated) run in parallel.",
    ),
    delay: float | None = typer.Option(
        None,
        "--delay",
        help="Servovalve delay the compensator assumes, s (default [servovalve] delay).",
    ),
    compensator_flow: Path | None = typer.Option(
        None,
        "--compensator-flow",
        help="Flow table CSV the compensator uses (default --flow), for over/under compensation.",
    ),
    valve_model: ValveModel = typer.Option(
        ValveModel.second_order, "--valve-model", help="Servovalve model of the plant."
    ),
    p_gain: float | None = typer.Option(
        None,
        "--p-gain",
        help="Controller P gain G_p, dimensionless (default from the system file).",
    ),
    d_gain: float | None = typer.Option(
        None, "--d-gain", help="Controller D gain G_d, s (default from the system file)."
    ),
    step: float | None = typer.Option(
        None,
        "--step",
        help="Integration step, s (must divide the DSP sample period; default from the fastest mode).",
    ),
    check_step: bool = typer.Option(
        False,
        "--check-step",
        help="Also run at half the step; fail unless the force changes < 0.1% of its peak.",
    ),
    noise_force: float = typer.Option(0.0, "--noise-force", help="Load-cell noise RMS, kip."),
    noise_displacement: float = typer.Option(
        0.0, "--noise-displacement", help="Displacement LVDT noise RMS, in."
    ),
    noise_velocity: float = typer.Option(
        0.0, "--noise-velocity", help="Velocity transducer noise RMS, in/s."
    ),
    noise_spool: float = typer.Option(
        0.0, "--noise-spool", help="Spool LVDT noise RMS, fraction of full opening."
    ),
    seed: int = SEED,
    command_gain: float | None = typer.Option(
        None,
        "--command-gain",
        help="Factor on the command the DSP passes to the controller, dimensionless "
        "(default [compensation] command_factor, 1; Appendix 6 uses 1.02 against small "
        "constant leakages).",
    ),
    startup: float | None = typer.Option(
        None,
        "--startup",
        help="DSP start-up before the command, s: offset averaging with 0 V output, so no "
        "compensation (Appendix 6); default 10 with compensation, 0 without.",
    ),
    allow_step: bool = typer.Option(
        False,
        "--allow-step",
        help="Rehearse a command that does not start or end at 0 kip (a step); refused otherwise.",
    ),
    csv: bool = typer.Option(
        False, "--csv", help="Write CSV (time s, command kip, force kip, ...) instead of HDF5."
    ),
    plot: Path | None = PLOT,
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Simulate a test on the Chapter 3 model: force tracking, spool demand and response vs expected."""
    from ..simulate import SensorNoise
    from ..simulate.rehearsal import (
        RehearsalFiles,
        RehearsalOptions,
        RehearsalOutput,
        rehearse_files,
    )

    check_outputs(force, out, plot, store=store)
    options = RehearsalOptions(
        levels=_levels(level),
        compensation=compensation.value,
        delay=delay,
        valve_model=valve_model.value,
        p_gain=p_gain,
        d_gain=d_gain,
        step=step,
        check_step=check_step,
        noise=SensorNoise(noise_force, noise_displacement, noise_velocity, noise_spool),
        seed=seed,
        command_gain=command_gain,
        startup=startup,
        allow_step=allow_step,
    )
    output = RehearsalOutput(out, csv=csv, overwrite=force)
    output.check(options)
    files = RehearsalFiles(command_file, config, flow, compensator_flow)
    done = rehearse_files(files, options)
    output.write(done)
    _print_rehearsal(done)
    if plot is not None:
        from ..plots import save_figure
        from ..plots.simulate import rehearsal_figure, simulation_inputs

        title = f"{command_file.name}: {compensation.value} compensation"
        fig = rehearsal_figure(
            **simulation_inputs(done.rehearsal, done.cfg, done.command), title=title
        )
        save_figure(fig, plot, force)
        note(f"figure {plot}")
    note(f"wrote {out}")
    step_name = "rehearse/" + _step_part(command_file.stem)
    result, units, tables = done.record()
    record_step(store, step_name, result, units, files.paths(), tables)


#: The summary values of a rehearsal, in the order of its table.
_SUMMARY_ROWS = (
    "rms_tracking_error",
    "peak_tracking_error",
    "peak_command",
    "peak_force",
    "natural_frequency",
    "fourier_ratio_fn",
    "fourier_ratio_low",
    "min_ratio",
    "min_ratio_frequency",
    "peak_spool",
    "saturated",
    "command_start",
    "command_end",
    "peak_displacement_expected",
    "peak_displacement_simulated",
    "peak_velocity_expected",
    "peak_velocity_simulated",
    "rms_displacement_error",
)


def _print_rehearsal(done) -> None:  # done: eftcli.simulate.rehearsal.FileRehearsal
    """The command's warnings, then each run's table and what the lab must read about it."""
    from ..simulate.results import SUMMARY_UNITS

    common, per_run = done.messages()
    for message in common:
        warn(message)
    reh = done.rehearsal
    for label, res, summ, lines in zip(
        reh.labels, reh.results, reh.summaries, per_run, strict=True
    ):
        d = summ.to_dict()
        st = res.settings
        level = f"{st.compensation} (level {st.level:g})" if st.compensation != "none" else "none"
        rows = [("compensation", level, ""), ("integration step", st.step, "s")]
        if st.startup:
            rows.append(("DSP start-up (no compensation)", st.startup, "s"))
        if st.command_gain != 1.0:
            rows.append(("command gain", st.command_gain, "-"))
        if res.convergence is not None:
            rows.append(
                ("step-halving change", 100 * res.convergence.relative_change, "% of peak force")
            )
        rows += [
            (key.replace("_", " "), d[key], SUMMARY_UNITS.get(key, ""))
            for key in _SUMMARY_ROWS
            if key in d
        ]
        print_table(f"Simulation {label} of {done.files.command.name}", rows)
        for kind, text in lines:
            (warn if kind == "warning" else note)(text)


def _step_part(stem: str) -> str:
    """A campaign step name part from a file stem (letters, digits, '_', '-', '.')."""
    import re

    part = re.sub(r"[^A-Za-z0-9_.-]", "_", stem) or "command"
    return f"{part}_" if re.fullmatch(r"v\d{3,}", part) else part


def _write(sr, out: Path, force: bool, title: str) -> None:
    from ..simulate.synth import write_synth_csv

    csv_path, truth = write_synth_csv(sr, out, overwrite=force)
    rows = [
        (
            k,
            v,
            sr.truth.get("units", {}).get(k, "")
            if isinstance(sr.truth.get("units", {}).get(k, ""), str)
            else "",
        )
        for k, v in sr.truth.items()
        if isinstance(v, int | float | str) and k != "experiment"
    ]
    print_table(title, [("samples", sr.run.npts, ""), *rows])
    note(f"wrote {csv_path} and {truth}")


def _check_outputs(out: Path, force: bool) -> None:
    from ..fileio import check_output
    from ..simulate.synth import truth_path

    check_output(out, force)
    check_output(truth_path(out), force)


def valve_sweep(
    config: Path = CONFIG,
    out: Path = OUT_CSV,
    amplitude: float = typer.Option(2.0, "--amplitude", help="Valve command amplitude, V."),
    f_max: float = typer.Option(100.0, "--f-max", help="Sweep end frequency, Hz."),
    duration: float = typer.Option(100.0, "--duration", help="Sweep duration, s."),
    rate: float = typer.Option(1000.0, "--rate", help=RATE),
    model: ValveModel = typer.Option(
        ValveModel.second_order, "--model", help="Servovalve model used to simulate."
    ),
    noise: float = NOISE,
    seed: int = SEED,
    force: bool = FORCE,
) -> None:
    """Valve frequency-response test, actuator blocked (Section 4.2.1): columns time,valve_command,spool."""
    from ..config import load_system
    from ..simulate.synth import valve_sweep as run

    _check_outputs(out, force)
    sr = run(
        load_system(config),
        amplitude=amplitude,
        f_max=f_max,
        duration=duration,
        rate=rate,
        model=model.value,
        noise=noise,
        seed=seed,
    )
    _write(sr, out, force, "Synthetic valve sweep")


def flow_run(
    config: Path = CONFIG,
    out: Path = OUT_CSV,
    flow: Path | None = typer.Option(
        None,
        "--flow",
        help="True flow table CSV (spool fraction, flow in^3/s); default linear K_v.",
    ),
    amplitude: float = typer.Option(..., "--amplitude", help="Displacement command amplitude, in."),
    frequency: float | None = typer.Option(
        None, "--frequency", help="Command frequency, Hz (default from Eq. A3.6)."
    ),
    cycles: int = typer.Option(6, "--cycles", help="Number of command cycles (count)."),
    rate: float = typer.Option(200.0, "--rate", help=RATE),
    p_gain: float | None = typer.Option(
        None,
        "--p-gain",
        help="Controller P gain for the run, dimensionless (default from the system file).",
    ),
    noise: float = NOISE,
    seed: int = SEED,
    force: bool = FORCE,
) -> None:
    """Flow-curve run, actuator in air under displacement control (Section 4.2.5): columns time,displacement,spool."""
    from ..config import load_system
    from ..flowtable import read_flow_table
    from ..simulate.synth import flow_run as run

    _check_outputs(out, force)
    curve = read_flow_table(flow) if flow is not None else None
    sr = run(
        load_system(config),
        curve,
        amplitude=amplitude,
        frequency=frequency,
        cycles=cycles,
        rate=rate,
        noise=noise,
        seed=seed,
        p_gain=p_gain,
    )
    _write(sr, out, force, "Synthetic flow run")


def free_vibration(
    config: Path = CONFIG,
    out: Path = OUT_CSV,
    offset: float = typer.Option(..., "--offset", help="Initial displacement, in."),
    duration: float = typer.Option(20.0, "--duration", help="Record length, s."),
    rate: float = typer.Option(200.0, "--rate", help=RATE),
    noise: float = NOISE,
    seed: int = SEED,
    force: bool = FORCE,
) -> None:
    """Free-vibration test of the structure (Section 4.4): columns time,displacement,velocity."""
    from ..config import load_system
    from ..simulate.synth import free_vibration as run

    _check_outputs(out, force)
    sr = run(
        load_system(config), offset=offset, duration=duration, rate=rate, noise=noise, seed=seed
    )
    _write(sr, out, force, "Synthetic free vibration")


def static_load(
    config: Path = CONFIG,
    out: Path = OUT_CSV,
    max_displacement: float = typer.Option(
        3.0, "--max-displacement", help="Largest displacement of the loading, in."
    ),
    npts: int = typer.Option(61, "--npts", help="Number of load steps (count)."),
    noise: float = NOISE,
    seed: int = SEED,
    force: bool = FORCE,
) -> None:
    """Static loading test (Fig. 4.10): columns displacement,force."""
    from ..config import load_system
    from ..simulate.synth import static_load as run

    _check_outputs(out, force)
    sr = run(
        load_system(config), max_displacement=max_displacement, npts=npts, noise=noise, seed=seed
    )
    _write(sr, out, force, "Synthetic static load")
