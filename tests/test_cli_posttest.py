"""``eft test import|synth``, ``eft evaluate``, ``eft diagnose``, ``eft actuator-effect``
(eftcli.cli.posttest): exit codes, the files written (and not written), the acceptance
interface of evaluate and diagnose, and one-line errors for bad input."""

from __future__ import annotations

import json
import shutil

import numpy as np
import posttest_cases as pc
import pytest
from typer.testing import CliRunner

from eftcli.cli.main import app

runner = CliRunner()


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A lab folder: the system file and flow table as run, the sweep, a shakedown test made
    with ``eft test synth`` (3 ms compensated against the valve's 5.2 ms)."""
    d = tmp_path_factory.mktemp("lab")
    shutil.copy(pc.SYSTEM, d / "system.toml")
    shutil.copy(pc.FLOW, d / "flow.csv")
    pc.write_sweep(d / "sweep.txt")
    r = runner.invoke(
        app,
        [
            "test",
            "synth",
            "--config",
            str(d / "system.toml"),
            "--command",
            str(d / "sweep.txt"),
            "--flow",
            str(d / "flow.csv"),
            "--delay",
            "0.003",
            "--noise",
            "0.01",
            "--seed",
            "3",
            "--out",
            str(d / "shake.csv"),
        ],
    )
    assert r.exit_code == 0, r.output
    return d


def _base(d, *extra):
    return [
        "--command",
        str(d / "sweep.txt"),
        "--config",
        str(d / "system.toml"),
        "--flow",
        str(d / "flow.csv"),
        *extra,
    ]


def test_synth_writes_three_files_and_refuses_to_overwrite(lab):
    for name in ("shake.csv", "shake.truth.json", "shake.toml"):
        assert (lab / name).is_file()
    truth = json.loads((lab / "shake.truth.json").read_text())
    assert truth["expected_causes"] == ["delay_undercompensated"]
    assert truth["servovalve_delay"] == pytest.approx(0.0052, abs=1e-4)
    before = (lab / "shake.csv").read_text()
    r = runner.invoke(
        app,
        [
            "test",
            "synth",
            "--config",
            str(lab / "system.toml"),
            "--command",
            str(lab / "sweep.txt"),
            "--out",
            str(lab / "shake.csv"),
        ],
    )
    assert r.exit_code == 2 and "--force" in r.output
    assert (lab / "shake.csv").read_text() == before


def test_diagnose_acceptance_interface(lab, tmp_path):
    """The acceptance call: channels by their default names, the system file as run (the DSP
    was compiled from it with T_d = 3 ms)."""
    run_cfg = tmp_path / "as_run.toml"
    run_cfg.write_text(pc.SYSTEM.read_text().replace("delay = 0.0052 ", "delay = 0.003  "))
    out = tmp_path / "diag.json"
    args = [
        "--command",
        str(lab / "sweep.txt"),
        "--config",
        str(run_cfg),
        "--flow",
        str(lab / "flow.csv"),
    ]
    r = runner.invoke(
        app, ["diagnose", str(lab / "shake.csv"), *args, "--out", str(out), "--no-progress"]
    )
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    f = d["findings"]
    assert [x["cause"] for x in f] == ["delay_undercompensated"]
    assert {"cause", "parameter", "current", "proposed", "evidence"} <= set(f[0])
    assert f[0]["parameter"] == "servovalve.delay" and f[0]["current"] == 0.003
    for key in ("flow_scale", "servovalve_delay_ms", "constant_leakage", "command_factor"):
        assert isinstance(d["fitted"][key], float)
    assert d["fitted"]["servovalve_delay_ms"] == pytest.approx(5.2, abs=0.5)
    # the proposed system file beside the old one, never over it; the diff printed
    import tomllib

    new = tmp_path / "as_run.proposed.toml"
    assert d["proposed_files"] == {"system": str(new)}
    assert "delay = 0.003 " in run_cfg.read_text()
    proposed = tomllib.loads(new.read_text())["servovalve"]["delay"]
    assert proposed == pytest.approx(0.0052, abs=0.0005)
    assert f"+delay = {proposed:g}" in r.output and "simulated ratio near f_n" in r.output
    # a second run refuses to overwrite the proposal without --force, before any work
    r2 = runner.invoke(
        app, ["diagnose", str(lab / "shake.csv"), *args, "--out", str(tmp_path / "d2.json")]
    )
    assert r2.exit_code == 2 and "as_run.proposed.toml: output exists" in r2.output
    assert not (tmp_path / "d2.json").exists()


def test_diagnose_with_the_delay_of_the_test_file(lab, tmp_path):
    """The system file says 5.2 ms, the test file that the DSP compensated 3 ms: the
    system file is right, so nothing is written; the evidence says to export the header."""
    out = tmp_path / "d.json"
    r = runner.invoke(
        app,
        [
            "diagnose",
            str(lab / "shake.csv"),
            *_base(lab),
            "--test-file",
            str(lab / "shake.toml"),
            "--proposed-dir",
            str(tmp_path),
            "--out",
            str(out),
            "--no-progress",
            "--workers",
            "1",
        ],
    )
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    assert [x["cause"] for x in d["findings"]] == ["delay_undercompensated"]
    assert "eft export header" in d["findings"][0]["evidence"]
    assert d["proposed_files"] == {} and sorted(p.name for p in tmp_path.iterdir()) == ["d.json"]


def _mutated(lab, tmp_path, change):
    lines = (lab / "shake.csv").read_text().splitlines()
    header = lines[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    header, data = change(header, data)
    p = tmp_path / "bad.csv"
    p.write_text(
        ",".join(header) + "\n" + "\n".join(",".join(f"{v:.9g}" for v in r) for r in data) + "\n"
    )
    return p


def _col(name, f):
    def change(h, d):
        d[:, h.index(name)] = f(d[:, h.index(name)])
        return h, d

    return change


BAD = {
    "a channel missing": (
        lambda h, d: (h[:5], d[:, :5]),
        "no column 'spool' for the 'spool' channel",
    ),
    "a test shorter than its command": (
        lambda h, d: (h, d[: d.shape[0] // 3]),
        "is shorter than its command",
    ),
    "NaN in a channel": (
        _col("force", lambda x: np.where(np.arange(x.size) == 50, np.nan, x)),
        "column 'force': missing value",
    ),
    "a force 1000x the command": (_col("force", lambda x: 1000 * x), "channel 'force' peaks at"),
    "an anti-correlated polarity": (
        _col("force", lambda x: -x),
        "channel 'force' is anti-correlated",
    ),
}


@pytest.mark.parametrize("command", ["diagnose", "evaluate"])
@pytest.mark.parametrize("what", list(BAD))
def test_bad_input_exit_2_one_line_nothing_written(lab, tmp_path, command, what):
    change, message = BAD[what]
    bad = _mutated(lab, tmp_path, change)
    out = tmp_path / "out.json"
    extra = ["--proposed-dir", str(tmp_path), "--no-progress"] if command == "diagnose" else []
    r = runner.invoke(app, [command, str(bad), *_base(lab), "--out", str(out), *extra])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "bad.csv" in lines[0]
    assert message in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv"]  # nothing written


def test_command_file_that_does_not_match(lab, tmp_path):
    other = tmp_path / "other.txt"
    pc.write_sweep(other, amplitude=0.5, f_max=3.0, duration=12.8)
    out = tmp_path / "d.json"
    r = runner.invoke(
        app,
        [
            "diagnose",
            str(lab / "shake.csv"),
            "--command",
            str(other),
            "--config",
            str(lab / "system.toml"),
            "--out",
            str(out),
            "--proposed-dir",
            str(tmp_path),
            "--no-progress",
        ],
    )
    assert r.exit_code == 2
    assert "shake.csv: channel 'command' does not match the command file" in r.output
    assert not out.exists()


def test_actuator_effect_cli(tmp_path):
    from eftcli.data import Trace
    from eftcli.simulate import simulate

    res = simulate(
        pc.cfg(),
        Trace(np.zeros(4001), 0.002, "kip"),
        flow=pc.flow(),
        compensation="nonlinear",
        level=0.95,
        initial_displacement=-0.69,
        output_dt=0.005,
    )
    ch = res.run.channels
    p = tmp_path / "fv.csv"
    rows = np.column_stack(
        [res.run.times(), ch["displacement"], ch["velocity"], -0.25 * ch["force"]]
    )  # V, reversed
    p.write_text(
        "time,displacement,velocity,load\n"
        + "\n".join(",".join(f"{v:.9g}" for v in r) for r in rows)
        + "\n"
    )
    out = tmp_path / "a.json"
    r = runner.invoke(
        app,
        [
            "actuator-effect",
            str(p),
            "--config",
            str(pc.SYSTEM),
            "--channel",
            "force=load",
            "--volts",
            "force",
            "--polarity",
            "force=-1",
            "--out",
            str(out),
            "--plot",
            str(tmp_path / "a.png"),
        ],
    )
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    assert d["compensation"] == "under-compensated" and d["identity"]["holds"] is True
    assert "Structure + actuator = system" in r.output
