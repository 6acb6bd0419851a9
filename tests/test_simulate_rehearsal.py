"""Rehearsal of command files (eftcli.simulate.rehearsal): defaults, messages, outputs."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from eftcli.config import load_system
from eftcli.errors import OptionError, OutputExistsError
from eftcli.force_commands import make_sweep, write_command
from eftcli.limits import OFFSET_AVERAGING_TIME
from eftcli.simulate import SensorNoise, simulate, startup_disturbance
from eftcli.simulate.rehearsal import (
    RehearsalFiles,
    RehearsalOptions,
    RehearsalOutput,
    rehearse_files,
)

ROOT = Path(__file__).resolve().parents[1]
SYSTEM = ROOT / "pipelines" / "sdof-cart" / "system.toml"
FLOW = ROOT / "sample_data" / "sdof-cart" / "table_4_2_flow.csv"


@pytest.fixture(scope="module")
def command_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("reh") / "sweep.txt"
    write_command(p, make_sweep(0.5, 5.0, 2.0, 0.002).trace, "short sweep")
    return p


def test_defaults_come_from_the_system_file_and_the_procedure():
    cfg = load_system(SYSTEM)
    comp = RehearsalOptions(compensation="nonlinear")
    assert comp.startup_time() == OFFSET_AVERAGING_TIME.value == 10.0  # Appendix 6
    assert RehearsalOptions().startup_time() == 0.0  # no DSP to start without compensation
    assert RehearsalOptions(startup=2.0).startup_time() == 2.0
    assert comp.command_factor(cfg) == cfg.require("compensation.command_factor")
    assert RehearsalOptions(command_gain=1.02).command_factor(cfg) == 1.02


def test_rehearse_files_is_simulate_with_those_defaults(command_file):
    """The file rehearsal runs exactly what simulate() runs with the resolved defaults."""
    files = RehearsalFiles(command_file, SYSTEM, FLOW)
    opts = RehearsalOptions(compensation="nonlinear", startup=1.0, noise=SensorNoise(force=0.001))
    done = rehearse_files(files, opts)
    cfg = done.cfg
    from eftcli.flowtable import read_flow_table

    direct = simulate(
        cfg,
        done.command,
        flow=read_flow_table(FLOW),
        compensation="nonlinear",
        startup=1.0,
        initial_force=startup_disturbance(cfg),
        command_gain=cfg.require("compensation.command_factor"),
        noise=SensorNoise(force=0.001),
    )
    got = done.rehearsal.results[0].run.channels
    for name, want in direct.run.channels.items():
        np.testing.assert_array_equal(got[name], want)
    assert done.startup == 1.0 and files.paths() == [command_file, SYSTEM, FLOW]
    result, units, tables = done.record()
    assert list(tables["channels"])[0] == "time" and units["force"] == "kip"
    assert result["settings"]["startup"] == 1.0 and "peak_force" in result
    common, per_run = done.messages()
    assert common == [] and len(per_run) == 1
    assert not any("no --flow" in text for _, text in per_run[0])


def test_messages_and_outputs(command_file, tmp_path):
    files = RehearsalFiles(command_file, SYSTEM)
    opts = RehearsalOptions(compensation="linear", levels=(0.9, 1.0))
    with pytest.raises(OptionError, match="--csv holds one run"):
        RehearsalOutput(tmp_path / "a.csv", csv=True).check(opts)
    existing = tmp_path / "b.h5"
    existing.write_text("x")
    with pytest.raises(OutputExistsError):
        RehearsalOutput(existing).check(opts)
    done = rehearse_files(files, opts)
    _, per_run = done.messages()
    assert len(per_run) == 2 and all(
        any(kind == "warning" and "no --flow" in text for kind, text in lines) for lines in per_run
    )
    out = RehearsalOutput(tmp_path / "c.h5").write(done)
    with h5py.File(out) as fh:
        assert set(fh) == {"level_0.9", "level_1"}
        assert fh.attrs["flow_table"] == "linear K_v" and fh.attrs["startup"] == 10.0
        assert fh.attrs["command_sha256"] == done.command.provenance.sha256
