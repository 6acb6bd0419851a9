"""After the test: ``eft test import|synth``, ``eft evaluate``, ``eft diagnose``,
``eft actuator-effect`` and ``eft compare`` (Appendix 3's shakedown, Sections 6.1.2,
6.5-6.6, 7.1-7.3, Chapter 8).

Each command reads a recorded test through one channel mapping (options defined once
below, or a test file), calls one function of :mod:`eftcli.posttest`, prints what it
found and writes its result (JSON, figures, proposed files, the campaign file).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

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
    write_result,
)

# -- the channel mapping and the settings as run, defined once ----------------------------
TEST_FILE = typer.Option(
    None,
    "--test-file",
    help="Test file (TOML): [test] id, date, operator, ..., the compensation as run "
    "(compensation, level, delay in s, command_gain) and a [channels] mapping.",
)
CHANNEL = typer.Option(
    None,
    "--channel",
    help="ROLE=COLUMN or ROLE=EXPRESSION of columns, e.g. force=load or "
    "'displacement=(2*Da+DU+DD)/4' (Eq. 8.5); roles: command, force (kip), displacement (in), "
    "velocity (in/s), acceleration (in/s^2), spool (fraction), ...; repeatable.",
)
VOLTS = typer.Option(
    None,
    "--volts",
    help="ROLE recorded in V, converted with the system file (force, command: "
    "controller.force_conversion V/kip; displacement: controller.displacement_conversion V/in; "
    "velocity: compensation.velocity_sensitivity V/(in/s); spool: lvdt_gain x max_stroke V); repeatable.",
)
POLARITY = typer.Option(
    None, "--polarity", help="ROLE=-1 for a channel recorded with reversed sign; repeatable."
)
SCALE = typer.Option(
    None,
    "--scale",
    help="ROLE=FACTOR: role units per recorded unit (overrides --volts); repeatable.",
)
NOT_RECORDED = typer.Option(
    None, "--not-recorded", help="ROLE the lab did not record (so it is not required); repeatable."
)
TIME = typer.Option(
    None, "--time", help="Name of the time column, s (default: the test file's, else time)."
)
TEST_ID = typer.Option(
    None,
    "--test-id",
    help="Test id: the campaign step test/<id> (default: the test file's, else the file name).",
)
COMMAND = typer.Option(..., "--command", help="The command file that was played (Appendix 5, kip).")
FLOW = typer.Option(
    None, "--flow", help="The flow table the test was run with (CSV: spool fraction, flow in^3/s)."
)
COMPENSATION = typer.Option(
    None,
    "--compensation",
    help="Compensation as run: none, linear or nonlinear (default: the test file's, else nonlinear).",
)
LEVEL = typer.Option(None, "--level", help="Compensation level as run, fraction (default 1).")
DELAY = typer.Option(
    None, "--delay", help="Servovalve delay the DSP compensated, s (default: [servovalve] delay)."
)
COMMAND_GAIN = typer.Option(
    None,
    "--command-gain",
    help="The DSP's factor on the command as run, dimensionless (Appendix 6: 1.02).",
)
TEST_ARG = typer.Argument(
    ...,
    help="Recorded test (CSV with a time column, s, or HDF5), or a campaign file with --test-id.",
)


def register(app: typer.Typer) -> None:
    """Add ``test import|synth``, ``evaluate``, ``diagnose``, ``actuator-effect`` and ``compare``."""
    grp = typer.Typer(
        help="Recorded EFT tests: import one into the campaign file, or make a synthetic one.",
        no_args_is_help=True,
    )
    grp.command("import")(import_test)
    grp.command("synth")(synth)
    app.add_typer(grp, name="test")
    app.command("evaluate")(evaluate)
    app.command("diagnose")(diagnose)
    app.command("actuator-effect")(actuator_effect)
    app.command("compare")(compare)


def _pairs(items: list[str] | None, option: str) -> dict[str, str]:
    from ..errors import OptionError

    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise OptionError(f"{option} {item!r}: expected ROLE=VALUE")
        if key.strip() in out:
            raise OptionError(f"{option}: role {key.strip()!r} given twice")
        out[key.strip()] = value.strip()
    return out


def _mapping(test_file, channel, volts, polarity, scale, not_recorded):
    """The channel map of the test file with the options applied over it."""
    from ..errors import OptionError
    from ..posttest.recorded import ChannelMap
    from ..runs import parse_scale

    base = test_file.channels if test_file is not None else ChannelMap()
    pol = parse_scale([f"{k}={v}" for k, v in _pairs(polarity, "--polarity").items()], "--polarity")
    for role, v in pol.items():
        if v not in (1.0, -1.0):
            raise OptionError(f"--polarity {role}={v:g}: polarity must be 1 or -1")
    return base.updated(
        channels=_pairs(channel, "--channel"),
        volts=volts or [],
        polarity=pol,
        scale=parse_scale(scale or [], "--scale"),
        absent=not_recorded or [],
    )


def _settings(base, compensation, level, delay, command_gain):
    """The settings as run: ``base`` (a test file's or a stored test's) with the options over it."""
    from dataclasses import replace

    from ..posttest.recorded import TestSettings

    s = base if base is not None else TestSettings()
    changes = {
        k: v
        for k, v in (
            ("compensation", compensation),
            ("level", level),
            ("delay", delay),
            ("command_gain", command_gain),
        )
        if v is not None
    }
    return replace(s, **changes) if changes else s


def _load(params: dict[str, Any]):
    """(cfg, RecordedTest) from a command's parameters (its ``locals()``: ``test``,
    ``command``, ``config`` and the mapping and as-run options defined above): a recorded
    file imported, or a test stored in a campaign file."""
    from dataclasses import replace

    from ..config import load_system
    from ..force_commands import read_command
    from ..posttest.recorded import TEST_ROLES, TestInfo, import_test, load_test, read_test_file

    p = dict(params)
    test, test_id = p["test"], p.get("test_id")
    as_run = [p.get(k) for k in ("compensation", "level", "delay", "command_gain")]
    cfg = load_system(p["config"])
    cmd = read_command(p["command"])
    if _is_campaign(test):
        if not test_id:
            from ..errors import OptionError

            raise OptionError(f"{test} is a campaign file: name the test with --test-id")
        rec = load_test(test, test_id, cmd)
        return cfg, replace(rec, settings=_settings(rec.settings, *as_run))
    tf = read_test_file(p["test_file"]) if p.get("test_file") is not None else None
    chmap = _mapping(
        tf,
        p.get("channel"),
        p.get("volts"),
        p.get("polarity"),
        p.get("scale"),
        p.get("not_recorded"),
    )
    info = tf.info if tf is not None else None
    if test_id:
        info = replace(info or TestInfo(), test_id=test_id)
    rec = import_test(
        test,
        cmd,
        cfg,
        channels=chmap,
        info=info,
        settings=_settings(tf.settings if tf is not None else None, *as_run),
        require=TEST_ROLES,
        time=p.get("time") or (tf.time if tf is not None else "time"),
    )
    return cfg, rec


def _is_campaign(path: Path) -> bool:
    from ..store import is_campaign

    return path.suffix.lower() in (".h5", ".hdf5") and is_campaign(path)


def _show_import(rec) -> None:
    rows = [
        ("test id", rec.test_id, ""),
        ("samples", rec.run.npts, ""),
        ("sample rate", rec.run.rate, "Hz"),
        ("command starts at (lag)", rec.alignment.lag, "s of record time"),
        (f"correlation ({rec.alignment.channel})", rec.alignment.correlation, "-"),
        ("quiet start (offsets)", f"{rec.quiet[0]:.4g} to {rec.quiet[1]:.4g}", "s"),
    ]
    rows += [(f"offset {k}", v, rec.run.units.get(k, "")) for k, v in rec.offsets.items()]
    print_table(f"Recorded test {rec.source}", rows)
    print_table("Channels", [(r, d) for r, d in rec.mapping.items()], ("role", "from"))
    for w in rec.warnings:
        warn(w)


# -- eft test import ---------------------------------------------------------------------
def import_test(
    test: Path = typer.Argument(..., help="Recorded test (CSV with a time column, s, or HDF5)."),
    command: Path = COMMAND,
    config: Path = CONFIG,
    store: Path = typer.Option(
        ..., "--store", help="Campaign file (HDF5): the test goes to step test/<id>."
    ),
    test_file: Path | None = TEST_FILE,
    channel: list[str] | None = CHANNEL,
    volts: list[str] | None = VOLTS,
    polarity: list[str] | None = POLARITY,
    scale: list[str] | None = SCALE,
    not_recorded: list[str] | None = NOT_RECORDED,
    time: str | None = TIME,
    test_id: str | None = TEST_ID,
    out: Path | None = typer.Option(
        None, "--out", "-o", help="Also write what was imported as JSON."
    ),
    force: bool = FORCE,
) -> None:
    """Import a recorded test: map channels (V -> kip, in, in/s), align to the command, remove offsets, store as test/<id>."""
    from ..posttest.recorded import store_test
    from .common import command_line

    check_outputs(force, out, store=store)
    _, rec = _load(locals())
    _show_import(rec)
    write_result(out, rec.metadata(), force)
    where = store_test(
        store,
        rec,
        inputs=[p for p in (command, config, test_file) if p is not None],
        command_line=command_line(),
    )
    note(f"recorded in {store}:{where}")


# -- eft test synth ----------------------------------------------------------------------
def synth(
    config: Path = CONFIG,
    command: Path = COMMAND,
    out: Path = typer.Option(
        ...,
        "--out",
        "-o",
        help="CSV to write; <stem>.truth.json and the test file <stem>.toml go beside it.",
    ),
    flow: Path | None = typer.Option(
        None, "--flow", help="The real valve's flow table (CSV); default linear K_v."
    ),
    compensator_flow: Path | None = typer.Option(
        None,
        "--compensator-flow",
        help="The flow table the DSP used (default --flow): over/under compensation.",
    ),
    compensation: str | None = COMPENSATION,
    level: float | None = LEVEL,
    delay: float | None = DELAY,
    p_gain: float | None = typer.Option(
        None, "--p-gain", help="Controller P gain of the test, dimensionless."
    ),
    constant_leakage: float | None = typer.Option(
        None,
        "--constant-leakage",
        help="The real actuator's constant leakage, in^3/s (Section 7.1.1).",
    ),
    command_gain: float | None = COMMAND_GAIN,
    rate: float = typer.Option(
        200.0, "--rate", help="Sample rate of the record, Hz (dividing the DSP's 2 kHz)."
    ),
    noise: float = typer.Option(
        0.0, "--noise", help="Sensor noise RMS, fraction of each channel's peak."
    ),
    seed: int = typer.Option(0, "--seed", help="Seed of the noise generator (integer)."),
    quiet: float = typer.Option(
        1.0, "--quiet", help="Seconds of record before the command (offsets), s."
    ),
    tail: float = typer.Option(2.0, "--tail", help="Seconds of record after the command, s."),
    test_id: str | None = TEST_ID,
    force: bool = FORCE,
) -> None:
    """Synthetic recorded test with deliberately wrong settings and a known truth (the Appendix 3 shakedown)."""
    from ..config import load_system
    from ..flowtable import read_flow_table
    from ..force_commands import read_command
    from ..posttest.synth import shakedown_test, test_file_text
    from ..simulate.synth import truth_path, write_synth_csv

    toml_path = out.with_suffix(".toml")
    check_outputs(force, out, truth_path(out), toml_path)
    cfg = load_system(config)
    cmd = read_command(command)
    sr = shakedown_test(
        cfg,
        cmd,
        flow=read_flow_table(flow) if flow is not None else None,
        compensator_flow=read_flow_table(compensator_flow)
        if compensator_flow is not None
        else None,
        compensation=compensation or "nonlinear",
        level=1.0 if level is None else level,
        delay=delay,
        p_gain=p_gain,
        constant_leakage=constant_leakage,
        command_gain=1.0 if command_gain is None else command_gain,
        rate=rate,
        noise=noise,
        seed=seed,
        quiet=quiet,
        tail=tail,
    )
    from ..fileio import write_text

    csv_path, tpath = write_synth_csv(sr, out, overwrite=force)
    write_text(toml_path, test_file_text(sr.truth, test_id or out.stem), overwrite=force)
    t = sr.truth
    print_table(
        "Synthetic test",
        [
            ("samples", sr.run.npts, ""),
            ("rate", rate, "Hz"),
            ("command starts at", t["command_start"], "s"),
            ("real flow / table (flow_scale)", t["flow_scale"], "-"),
            ("valve delay (Eq. 4.6)", 1e3 * t["servovalve_delay"], "ms"),
            ("delay compensated", 1e3 * t["as_run"]["delay"], "ms"),
            ("constant leakage", t["constant_leakage"], "in^3/s"),
            ("P gain", t["p_gain"], "-"),
            ("expected findings", ", ".join(t["expected_causes"]) or "none", ""),
        ],
    )
    note(f"wrote {csv_path}, {tpath} and {toml_path}")


# -- eft evaluate ------------------------------------------------------------------------
def evaluate(
    test: Path = TEST_ARG,
    command: Path = COMMAND,
    config: Path = CONFIG,
    flow: Path | None = FLOW,
    out: Path | None = typer.Option(None, "--out", "-o", help="Write the evaluation as JSON."),
    plot: Path | None = typer.Option(
        None,
        "--plot",
        help="Write the figures to PNG files <stem>_tracking, _response, _force_velocity.",
    ),
    test_file: Path | None = TEST_FILE,
    channel: list[str] | None = CHANNEL,
    volts: list[str] | None = VOLTS,
    polarity: list[str] | None = POLARITY,
    scale: list[str] | None = SCALE,
    not_recorded: list[str] | None = NOT_RECORDED,
    time: str | None = TIME,
    test_id: str | None = TEST_ID,
    compensation: str | None = COMPENSATION,
    level: float | None = LEVEL,
    delay: float | None = DELAY,
    command_gain: float | None = COMMAND_GAIN,
    no_simulation: bool = typer.Option(False, "--no-simulation", help="Do not simulate the test."),
    strict: bool = typer.Option(False, "--strict", help="Exit with code 1 when the verdict fails."),
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Evaluate a recorded test: force tracking (kip, Fourier ratio), response vs expected and simulated, spool, tail."""
    from ..flowtable import read_flow_table
    from ..posttest.tracking import evaluate_test

    plots = _plot_paths(plot, ("tracking", "response", "force_velocity"))
    check_outputs(force, out, *plots, store=store)
    cfg, rec = _load(locals())
    curve = read_flow_table(flow) if flow is not None else None
    ev = evaluate_test(rec, cfg, flow=curve, simulate_test=not no_simulation)
    d = ev.to_dict()
    units = ev.units()
    rows = [
        (k.replace("_", " "), d[k], units.get(k, ""))
        for k in (
            "lag_s",
            "peak_command",
            "peak_force",
            "rms_tracking_error",
            "rms_tracking_error_percent",
            "peak_tracking_error",
            "peak_tracking_error_percent",
            "natural_frequency",
            "ratio_fn",
            "ratio_fn_simulated",
            "ratio_low",
            "ratio_low_expected",
            "min_ratio",
            "min_ratio_frequency",
            "max_ratio",
            "max_ratio_frequency",
            "phase_fn",
            "phase_low",
            "peak_displacement_measured",
            "peak_displacement_expected",
            "peak_displacement_simulated",
            "peak_spool_measured",
            "peak_spool_simulated",
            "saturated_samples",
        )
        if d.get(k) is not None
    ]
    print_table(f"Evaluation of {rec.test_id} ({rec.source})", rows)
    resp = [
        (
            r.quantity_name,
            r.unit,
            r.peak_measured,
            r.peak_expected,
            r.peak_simulated,
            r.rms_difference_expected,
            r.rms_difference_simulated,
        )
        for r in ev.responses
    ]
    print_table(
        "Response (peaks; RMS of measured - expected / - simulated)",
        resp,
        ("response", "unit", "measured", "expected", "simulated", "rms vs exp.", "rms vs sim."),
    )
    if ev.tail is not None:
        t = ev.tail
        if t.note:
            note(f"after the command: not assessed ({t.note})")
        else:
            note(
                f"after the command ({t.duration:.3g} s): oscillation at {t.frequency:.3g} Hz, "
                f"{t.amplitude_start:.3g} -> {t.amplitude_end:.3g} in, "
                f"{'decays' if t.decays else 'does NOT decay (Section 8.5.2)'}; force {t.force_amplitude:.3g} kip"
            )
    print_table(
        f"Verdict: {ev.verdict}",
        [(c.name, c.value, c.low, c.high, c.unit, "ok" if c.ok else "FAIL") for c in ev.checks],
        ("check", "value", "low", "high", "unit", "verdict"),
    )
    for n in ev.notes:
        note(n)
    write_result(out, d, force)
    if plots:
        from ..plots import save_figure
        from ..plots.posttest import force_velocity_figure, response_figure, tracking_figure

        title = f"{rec.test_id}: {rec.settings.compensation} compensation"
        for draw, path in zip(
            (tracking_figure, response_figure, force_velocity_figure), plots, strict=True
        ):
            save_figure(draw(ev, title), path, force)
            note(f"figure {path}")
    record_step(
        store,
        f"evaluate/{rec.test_id}",
        ev,
        inputs=[test, command, config, flow, test_file],
        outputs=[out, *plots],
    )
    if strict and ev.verdict != "pass":
        from .exit_codes import EXIT_LIMIT

        raise typer.Exit(EXIT_LIMIT)


def _plot_paths(plot: Path | None, names: tuple[str, ...]) -> list[Path]:
    if plot is None:
        return []
    if len(names) == 1:
        return [plot]
    return [plot.with_name(f"{plot.stem}_{n}{plot.suffix or '.png'}") for n in names]


# -- eft diagnose ------------------------------------------------------------------------
def diagnose(
    test: Path = TEST_ARG,
    command: Path = COMMAND,
    config: Path = CONFIG,
    flow: Path | None = FLOW,
    out: Path = typer.Option(
        ..., "--out", "-o", help="Write the diagnosis as JSON (findings, fitted)."
    ),
    proposed_dir: Path | None = typer.Option(
        None,
        "--proposed-dir",
        help="Folder for the proposed system file and flow table (default: beside the old ones).",
    ),
    plot: Path | None = PLOT,
    test_file: Path | None = TEST_FILE,
    channel: list[str] | None = CHANNEL,
    volts: list[str] | None = VOLTS,
    polarity: list[str] | None = POLARITY,
    scale: list[str] | None = SCALE,
    not_recorded: list[str] | None = NOT_RECORDED,
    time: str | None = TIME,
    test_id: str | None = TEST_ID,
    compensation: str | None = COMPENSATION,
    level: float | None = LEVEL,
    delay: float | None = DELAY,
    command_gain: float | None = COMMAND_GAIN,
    workers: int | None = typer.Option(
        None, "--workers", help="Processes for the simulations (default: the CPUs)."
    ),
    progress: bool = typer.Option(
        True, "--progress/--no-progress", help="Show a progress bar on stderr."
    ),
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """Diagnose a shakedown test (Appendix 3): P gain, flow curve, delay, leakage; size each with the simulator.

    Changes nothing by itself: the proposed system file and flow table are written beside
    the old ones as <stem>.proposed.toml / .csv, with the diff printed.
    """
    from ..errors import OptionError
    from ..flowtable import read_flow_table
    from ..posttest.diagnose import diagnose_test
    from ..posttest.proposal import proposed_path

    if workers is not None and workers < 1:
        raise OptionError(f"--workers must be at least 1, got {workers}")
    if proposed_dir is not None and not proposed_dir.is_dir():
        raise OptionError(f"--proposed-dir {proposed_dir}: not a directory")
    new_config = proposed_path(config, proposed_dir)
    new_flow = proposed_path(flow, proposed_dir) if flow is not None else None
    check_outputs(force, out, plot, new_config, new_flow, store=store)
    cfg, rec = _load(locals())
    curve = read_flow_table(flow) if flow is not None else None
    with _progress_bar(progress) as tick:
        dg = diagnose_test(rec, cfg, flow=curve, workers=workers, progress=tick)
    _show_diagnosis(dg)
    files, diffs = _write_proposals(dg, config, flow, new_config, new_flow, force)
    d = dg.to_dict()
    d["proposed_files"] = {k: str(v) for k, v in files.items()}
    d["proposed_diffs"] = diffs
    write_result(out, d, force)
    if plot is not None:
        from ..plots import save_figure
        from ..plots.posttest import diagnosis_figure

        save_figure(diagnosis_figure(dg, f"{rec.test_id}: diagnosis"), plot, force)
        note(f"figure {plot}")
    rec_ = dg.to_record()
    record_step(
        store,
        f"diagnose/{rec.test_id}",
        {**rec_.result, "proposed_files": d["proposed_files"], "proposed_diffs": diffs},
        rec_.units,
        [test, command, config, flow, test_file],
        rec_.tables,
        outputs=[out, plot, *files.values()],
    )


class _progress_bar:
    """A rich progress bar on stderr fed by the library's ``progress(done, total)`` calls."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.bar = None
        self.task = None

    def __enter__(self):
        if not self.enabled:
            return None
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

        # no refresh thread: the simulations' worker processes are forked while it runs
        self.bar = Progress(
            "simulations",
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            console=Console(stderr=True),
            transient=True,
            auto_refresh=False,
        )
        self.bar.start()
        self.task = self.bar.add_task("fit", total=None)

        def tick(done: int, total: int) -> None:
            self.bar.update(self.task, completed=done, total=total)
            self.bar.refresh()

        return tick

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.stop()


def _show_diagnosis(dg) -> None:
    from ..posttest.diagnose import RatioSummary

    f = dg.fitted
    print_table(
        f"Fit of the simulator to {dg.test_id}",
        [
            (
                "flow_scale (real = scale x table)",
                f"{f.flow_scale:.4f} +- {f.flow_scale_uncertainty:.2g}",
                "-",
            ),
            (
                "servovalve delay",
                f"{f.servovalve_delay_ms:.3f} +- {f.servovalve_delay_uncertainty_ms:.2g}",
                "ms",
            ),
            ("delay compensated (as run)", f.delay_as_run_ms, "ms"),
            (
                "constant leakage",
                f"{f.constant_leakage:.3g} +- {f.constant_leakage_uncertainty:.2g}",
                "in^3/s",
            ),
            ("command factor", f.command_factor, "-"),
            (
                "log-ratio misfit: as run -> fitted",
                f"{f.residual_as_run:.3g} -> {f.residual:.3g}",
                "-",
            ),
            ("simulations", f.simulations, ""),
        ],
    )
    hf = dg.high_frequency
    if hf is not None and hf.assessed:
        note(
            f"high-frequency line: {hf.frequency:.1f} Hz, {hf.prominence:.3g}x the spectrum, RMS "
            f"{hf.rms:.3g} kip; model's servovalve mode {dg.model_hf_frequency:.1f} Hz; P gain "
            f"{dg.p_gain:.4g} (maximum stable with the D gain {dg.max_p_gain:.4g})"
        )
    print_table(
        "Force/command ratio",
        [r.row() for r in dg.ratios],
        ("history", *RatioSummary.ROW_HEADINGS),
    )
    if not dg.findings:
        note("findings: none")
    for k, fd in enumerate(dg.findings, 1):
        warn(
            f"finding {k}: {fd.cause}: {fd.parameter} {fd.current:.5g} -> {fd.proposed:.5g} {fd.unit}"
        )
        note(f"  {fd.evidence} ({fd.source})")
    for n in dg.notes:
        note(n)


def _write_proposals(
    dg, config: Path, flow: Path | None, new_config: Path, new_flow: Path | None, force: bool
):
    """Write the proposed system file / flow table and print their diffs; returns the files
    written and their diffs against the old ones (by ``"system"`` / ``"flow"``)."""
    from ..fileio import write_text
    from ..posttest.proposal import proposed_flow_text, proposed_system_text, unified_diff

    files: dict[str, Path] = {}
    diffs: dict[str, str] = {}
    if dg.proposed_changes:
        text = proposed_system_text(config, dg.proposed_changes)
        write_text(new_config, text, force)
        files["system"] = new_config
        diffs["system"] = unified_diff(config, text, new_config)
        typer.echo(diffs["system"])
    if dg.flow_scale_proposed != 1.0:
        if flow is None:
            note(
                f"the flow proposal (x{dg.flow_scale_proposed:.4f}) applies to [servovalve] "
                "flow_gain: no --flow table was given"
            )
        else:
            text = proposed_flow_text(flow, dg.flow_scale_proposed)
            assert new_flow is not None
            write_text(new_flow, text, force)
            files["flow"] = new_flow
            diffs["flow"] = unified_diff(flow, text, new_flow)
            typer.echo(diffs["flow"])
    if dg.command_factor_proposed != 1.0:
        note(
            f"proposed command factor x{dg.command_factor_proposed:.4g}: the DSP's cmd factor "
            "(Appendix 6) or eft simulate --command-gain"
        )
    if not files:
        note("no change proposed: no file written")
    for r in dg.ratios:
        if r.label == "proposed":
            note(
                f"simulated ratio near f_n: {dg.ratios[0].ratio_fn:.4g} (test) -> {r.ratio_fn:.4g} (with the change)"
            )
    return files, diffs


# -- eft actuator-effect -------------------------------------------------------------------
def actuator_effect(
    test: Path = typer.Argument(
        ...,
        help="Free vibration with the actuator attached, zero force command (CSV/HDF5 from release).",
    ),
    config: Path = CONFIG,
    out: Path | None = typer.Option(None, "--out", "-o", help="Write the result as JSON."),
    plot: Path | None = PLOT,
    response: str = typer.Option(
        "displacement", "--response", help="Response fitted: displacement or velocity."
    ),
    fit_mass: bool = typer.Option(False, "--fit-mass", help="Also fit the mass (Section 8.2)."),
    test_file: Path | None = TEST_FILE,
    channel: list[str] | None = CHANNEL,
    volts: list[str] | None = VOLTS,
    polarity: list[str] | None = POLARITY,
    scale: list[str] | None = SCALE,
    time: str | None = TIME,
    store: Path | None = STORE,
    force: bool = FORCE,
) -> None:
    """The actuator's effect on the structure (Section 7.3): force vs velocity, structure + actuator = system."""
    from ..config import load_system
    from ..data import Provenance, Run
    from ..posttest.actuator import actuator_effect as run_effect
    from ..posttest.recorded import ROLE_UNITS, read_mapped, read_test_file

    check_outputs(force, out, plot, store=store)
    cfg = load_system(config)
    tf = read_test_file(test_file) if test_file is not None else None
    chmap = _mapping(tf, channel, volts, polarity, scale, None)
    raw, ch, _ = read_mapped(
        test,
        chmap,
        cfg,
        require=("displacement", "velocity", "force"),
        time=time or (tf.time if tf is not None else "time"),
    )
    units = {k: ROLE_UNITS.get(k, "") for k in ch}
    run = Run(ch, raw.dt, units, Provenance(str(test), raw.provenance.sha256), raw.t0)
    res = run_effect(run, cfg, response=response, fit_mass=fit_mass)
    idn = res.identity
    print_table(
        f"Actuator force against structural velocity (Fig. 7.16), {test}",
        [
            ("actuator damping c_a (slope of -F)", res.actuator_damping, "kip*s/in"),
            (
                "95% interval",
                f"{res.actuator_damping_ci[0]:.4g} .. {res.actuator_damping_ci[1]:.4g}",
                "kip*s/in",
            ),
            ("actuator friction f_a (intercept)", res.actuator_friction, "kip"),
            ("R^2", res.r_squared, "-"),
            ("compensation (Section 7.3.2)", res.compensation, ""),
        ],
    )
    print_table(
        "Structure + actuator = system (Section 7.3.1)",
        [
            (
                "viscous damping",
                idn.structure_damping,
                idn.actuator_damping,
                idn.system_damping,
                idn.damping_closure,
                "kip*s/in",
            ),
            (
                "friction",
                idn.structure_friction,
                idn.actuator_friction,
                idn.system_friction,
                idn.friction_closure,
                "kip",
            ),
        ],
        ("quantity", "structure", "actuator", "system", "closure", "unit"),
    )
    note(
        f"identity {'holds' if idn.holds else 'does NOT hold'} (closure within 20% of the largest term)"
    )
    d = res.to_dict()
    write_result(out, d, force)
    if plot is not None:
        from ..plots import save_figure
        from ..plots.posttest import actuator_figure

        save_figure(
            actuator_figure(res, f"{test.name}: actuator attached, zero command"), plot, force
        )
        note(f"figure {plot}")
    record_step(store, f"actuator-effect/{test.stem}", d, res.units(), [test, config, test_file])


# -- eft compare -----------------------------------------------------------------------------
def compare(
    eft_test: Path = typer.Argument(..., help="EFT test record (CSV/HDF5)."),
    table_test: Path = typer.Argument(
        ..., help="Shake-table test record of the same structure (CSV/HDF5)."
    ),
    config: Path | None = typer.Option(
        None, "--config", "-c", help="System file (the mass, volts conversions)."
    ),
    mass: float | None = typer.Option(
        None, "--mass", help="Structural mass, kip*s^2/in (overrides --config)."
    ),
    eft_test_file: Path | None = typer.Option(
        None, "--eft-test-file", help="Test file with the EFT [channels] (Eqs. 8.5-8.7)."
    ),
    table_test_file: Path | None = typer.Option(
        None, "--table-test-file", help="Test file with the shake-table [channels] (Eqs. 8.2-8.4)."
    ),
    quiet: float = typer.Option(
        0.0, "--quiet", help="Seconds at each record's start whose means are removed, s."
    ),
    section_modulus: float | None = typer.Option(
        None,
        "--section-modulus",
        help="Column section modulus S, in^3 (Eq. 8.1; 1.45 in the thesis).",
    ),
    gauge_distance: float | None = typer.Option(
        None,
        "--gauge-distance",
        help="Distance between a column's gauged sections, in (56 in the thesis).",
    ),
    yield_strain: float = typer.Option(
        0.0021, "--yield-strain", help="Yield strain of the steel, - (Eq. 8.1)."
    ),
    modulus: float = typer.Option(
        29000.0, "--modulus", help="Modulus of elasticity, ksi (Eq. 8.1)."
    ),
    time: str = typer.Option("time", "--time", help="Name of the time column of both records, s."),
    out: Path | None = typer.Option(None, "--out", "-o", help="Write the comparison as JSON."),
    plot: Path | None = PLOT,
    force: bool = FORCE,
) -> None:
    """EFT test vs shake-table test (Chapter 8): relative responses, base shear, peak differences, loops."""
    from ..config import load_system
    from ..errors import OptionError
    from ..posttest.compare import compare_tests
    from ..posttest.recorded import read_test_file

    check_outputs(force, out, plot)
    if config is None and mass is None:
        raise OptionError("give --config (the structure's mass) or --mass")
    cfg = load_system(config) if config is not None else None
    strain = None
    if (section_modulus is None) != (gauge_distance is None):
        raise OptionError(
            "the strain-based base shear needs both --section-modulus and --gauge-distance"
        )
    if section_modulus is not None:
        strain = {
            "modulus": modulus,
            "section_modulus": section_modulus,
            "yield_strain": yield_strain,
            "gauge_distance": gauge_distance,
        }
    e_map = read_test_file(eft_test_file).channels if eft_test_file is not None else None
    t_map = read_test_file(table_test_file).channels if table_test_file is not None else None
    res = compare_tests(
        eft_test,
        table_test,
        cfg,
        eft_channels=e_map,
        table_channels=t_map,
        mass=mass,
        time=time,
        quiet=quiet,
        strain=strain,
    )
    print_table(
        f"EFT {eft_test.name} against shake table {table_test.name} (lag {res.lag:.4g} s, "
        f"correlation {res.correlation:.4f})",
        [
            (
                r.name,
                r.unit,
                r.peak_table,
                r.time_table,
                r.peak_eft,
                r.time_eft,
                r.difference_percent,
                r.rms_difference,
            )
            for r in res.peaks
        ],
        ("quantity", "unit", "table", "at (s)", "EFT", "at (s)", "diff. %", "rms diff."),
    )
    for k, v in res.base_shear_methods.items():
        note(f"base shear ({k}): {v}")
    write_result(out, res.to_dict(), force)
    if plot is not None:
        from ..plots import save_figure
        from ..plots.posttest import compare_figure

        save_figure(compare_figure(res, f"{eft_test.name} vs {table_test.name}"), plot, force)
        note(f"figure {plot}")
