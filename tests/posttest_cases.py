"""Synthetic recorded tests with a known truth for the post-test tests (a helper module).

The shakedown of Appendix 3 on the cart of Table 4.1: a 0.5-kip sinesweep with each of the
deliberately wrong settings of the acceptance list - compensation flow curve 2 % high and
2 % low, 3 and 7 ms compensated against the valve's 5.2 ms, a P gain above the limit, a
constant leakage of 2 in^3/s - and a correct set-up, each made by our simulator
(:func:`eftcli.posttest.synth.shakedown_test`) and by the independent reference simulator
(``reference_eft.py``: volts, polarity, offsets, misalignment).

The sweep of the tests runs 0-4 Hz over 12.8 s: the same rate (0.3125 Hz/s) as the 32-s
0-10 Hz sweep of the thesis, so the ratio around f_n = 1.58 Hz is the same, at 40 % of
the cost.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SYSTEM = ROOT / "pipelines" / "sdof-cart" / "system.toml"
FLOW = ROOT / "sample_data" / "sdof-cart" / "table_4_2_flow.csv"

#: case -> (changes of the test as run, expected causes)
CASES = {
    "correct": ({}, []),
    "flow_2pct_high": ({"table_scale": 1.02}, ["undercompensation"]),
    "flow_2pct_low": ({"table_scale": 0.98}, ["overcompensation"]),
    "delay_3ms": ({"delay": 0.003}, ["delay_undercompensated"]),
    "delay_7ms": ({"delay": 0.007}, ["delay_overcompensated"]),
    "p_gain_high": ({"p_gain": 1.0}, ["p_gain_too_high"]),
    "leak_2": ({"constant_leakage": 2.0}, ["constant_leakage"]),
}


@functools.lru_cache(maxsize=1)
def cfg():
    from eftcli.config import load_system

    return load_system(SYSTEM)


@functools.lru_cache(maxsize=1)
def flow():
    from eftcli.flowtable import read_flow_table

    return read_flow_table(FLOW)


@functools.lru_cache(maxsize=2)
def sweep(amplitude: float = 0.5, f_max: float = 4.0, duration: float = 12.8):
    from eftcli.force_commands import make_sweep

    return make_sweep(amplitude, f_max, duration, 0.002).trace


def write_sweep(path: Path, amplitude: float = 0.5, f_max: float = 4.0, duration: float = 12.8):
    """The test sweep as a command file (Appendix 5); returns it read back."""
    from eftcli.force_commands import make_sweep, read_command, write_command

    if not path.exists():
        res = make_sweep(amplitude, f_max, duration, 0.002)
        write_command(path, res.trace, res.note())
    return read_command(path)


@dataclass(frozen=True)
class Case:
    """A synthetic test: the files of the lab and the truth."""

    csv: Path
    test_file: Path | None
    command: Path
    config: Path
    flow: Path
    truth: dict
    expected: list[str]


def run_cfg(changes: dict):
    """The system file as run (the P gain is in it)."""
    from eftcli.posttest.model import with_values

    if "p_gain" in changes:
        return with_values(cfg(), {"controller.p_gain": changes["p_gain"]})
    return cfg()


def write_config(path: Path, changes: dict) -> Path:
    """The system file as run, as a file (the shipped one, or with the P gain changed)."""
    text = SYSTEM.read_text(encoding="utf-8")
    if "p_gain" in changes:
        text = text.replace("p_gain = 0.8059", f"p_gain = {changes['p_gain']}")
    path.write_text(text, encoding="utf-8")
    return path


def write_table(path: Path, changes: dict) -> Path:
    """The flow table the DSP used (Table 4.2, scaled for the flow cases)."""
    from eftcli.posttest.proposal import proposed_flow_text

    scale = changes.get("table_scale", 1.0)
    path.write_text(
        proposed_flow_text(FLOW, scale) if scale != 1.0 else FLOW.read_text(), encoding="utf-8"
    )
    return path


def _lab(name: str, folder: Path, sweep: tuple[float, float, float]):
    """The files the lab ran a case with: the sweep, the flow table, the system file."""
    changes, expected = CASES[name]
    folder.mkdir(parents=True, exist_ok=True)
    cmd_path = folder / "sweep_{:g}_{:g}_{:g}.txt".format(*sweep)
    cmd = write_sweep(cmd_path, *sweep)
    table = write_table(folder / f"{name}_table.csv", changes)
    config = write_config(folder / f"{name}_system.toml", changes)
    return changes, expected, cmd_path, cmd, table, config


def ours(
    name: str,
    folder: Path,
    noise: float = 0.01,
    rate: float = 200.0,
    seed: int = 5,
    sweep: tuple[float, float, float] = (0.5, 4.0, 12.8),
) -> Case:
    """The case made by our simulator (eft test synth), in ``folder``; ``sweep`` is
    (amplitude kip, f_max Hz, duration s)."""
    from eftcli.flowtable import read_flow_table
    from eftcli.posttest.synth import shakedown_test, test_file_text
    from eftcli.simulate.synth import write_synth_csv

    changes, expected, cmd_path, cmd, table, config = _lab(name, folder, sweep)
    sr = shakedown_test(
        run_cfg(changes),
        cmd,
        flow=flow(),
        compensator_flow=read_flow_table(table),
        delay=changes.get("delay"),
        constant_leakage=changes.get("constant_leakage"),
        rate=rate,
        noise=noise,
        seed=seed,
    )
    csv = folder / f"{name}.csv"
    write_synth_csv(sr, csv, overwrite=True)
    tf = folder / f"{name}.toml"
    tf.write_text(test_file_text(sr.truth, name), encoding="utf-8")
    return Case(csv, tf, cmd_path, config, table, sr.truth, expected)


def reference(
    name: str,
    folder: Path,
    noise: float = 0.01,
    shift: int = 2,
    sweep: tuple[float, float, float] = (0.5, 4.0, 12.8),
) -> Case:
    """The case made by the independent reference simulator: volts, polarity as recorded
    (force and velocity reversed), offsets, noise, the record ``shift`` samples late."""
    from reference_eft import Dsp, Plant, Recorder, mapping_toml, run_reference

    changes, expected, cmd_path, cmd, table, config = _lab(name, folder, sweep)
    f = flow()
    plant = Plant.table_4_1(
        f.spool,
        f.flow,
        **{k: v for k, v in changes.items() if k in ("p_gain", "constant_leakage")},
    )
    scale = changes.get("table_scale", 1.0)
    dsp = Dsp(
        flow_spool=tuple(f.spool),
        flow_flow=tuple(np.asarray(f.flow) * scale),
        delay=changes.get("delay", 0.0052),
        p_gain=changes.get("p_gain", 0.8059),
        averaging_time=1.0,
    )
    rec = Recorder(noise=noise, shift=shift)
    ref = run_reference(plant, dsp, np.asarray(cmd.samples), cmd.dt, recorder=rec)
    csv = folder / f"{name}_ref.csv"
    ref.write_csv(csv)
    tf = folder / f"{name}_ref.toml"
    settings = f"delay = {dsp.delay!r}\n"
    tf.write_text(
        mapping_toml(rec, test_id=f"{name}_ref").replace("[channels]", settings + "\n[channels]")
    )
    truth = {
        "flow_scale": 1.0 / scale,
        "servovalve_delay": plant.valve_delay,
        "constant_leakage": plant.constant_leakage,
        "command_start": ref.truth["command_start"],
    }
    return Case(csv, tf, cmd_path, config, table, truth, expected)


def diagnose(case: Case, workers: int = 1):
    """Import the case's record with its test file and diagnose it (library calls)."""
    from eftcli.config import load_system
    from eftcli.flowtable import read_flow_table
    from eftcli.force_commands import read_command
    from eftcli.posttest.diagnose import diagnose_test
    from eftcli.posttest.recorded import import_test, read_test_file

    cfg_ = load_system(case.config)
    tf = read_test_file(case.test_file)
    rec = import_test(
        case.csv,
        read_command(case.command),
        cfg_,
        channels=tf.channels,
        settings=tf.settings,
        info=tf.info,
    )
    return rec, diagnose_test(rec, cfg_, flow=read_flow_table(case.flow), workers=workers)
