"""CliRunner tests of make-command, make-sweep, show and config check: exit codes and files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from eftcli.cli.main import app
from eftcli.constants import G
from eftcli.force_commands import read_command

runner = CliRunner()
SAMPLE = Path(__file__).resolve().parents[1] / "sample_data" / "synthetic_record.at2"


def _at2(tmp_path, values=(0.0, 0.1, -0.2, 0.0), header_npts=None):
    n = header_npts if header_npts is not None else len(values)
    p = tmp_path / "r.at2"
    p.write_text(
        "HEAD\nEVENT, STATION, 000\nACCELERATION IN UNITS OF G\n"
        f"NPTS=  {n}, DT= .02000 SEC\n" + " ".join(f"{v:.7E}" for v in values) + "\n"
    )
    return p


def test_make_command_from_sample_record(tmp_path, sdof_system):
    out = tmp_path / "cmd.txt"
    png = tmp_path / "cmd.png"
    res = runner.invoke(
        app,
        [
            "make-command",
            str(SAMPLE),
            "--config",
            str(sdof_system),
            "--pga",
            "0.2",
            "--start",
            "1",
            "--end",
            "12",
            "--out",
            str(out),
            "--plot",
            str(png),
        ],
    )
    assert res.exit_code == 0, res.output
    tr = read_command(out)
    assert tr.dt == 0.002 and tr.npts == 5501
    assert tr.samples[0] == 0.0 and tr.samples[-1] == 0.0
    assert "taper" in res.output and "PGA used" in res.output
    assert np.max(np.abs(tr.samples)) <= 0.2 * G * 15.5 / G + 1e-9
    assert png.stat().st_size > 10_000


def test_make_command_weight_and_mass_agree(tmp_path):
    rec = _at2(tmp_path)
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    assert (
        runner.invoke(
            app, ["make-command", str(rec), "--weight", "15.5", "--out", str(a)]
        ).exit_code
        == 0
    )
    assert (
        runner.invoke(
            app, ["make-command", str(rec), "--mass", str(15.5 / G), "--out", str(b)]
        ).exit_code
        == 0
    )
    np.testing.assert_allclose(read_command(a).samples, read_command(b).samples, rtol=1e-12)
    # a_g = -0.2 g at 0.04 s: P_eff = +15.5*0.2 kip there
    assert read_command(a).samples[20] == pytest.approx(15.5 * 0.2)


def test_refuses_overwrite_without_force(tmp_path):
    rec = _at2(tmp_path)
    out = tmp_path / "c.txt"
    out.write_text("keep me")
    res = runner.invoke(app, ["make-command", str(rec), "--weight", "10", "--out", str(out)])
    assert res.exit_code == 2 and "--force" in res.output
    assert out.read_text() == "keep me"
    res = runner.invoke(
        app, ["make-command", str(rec), "--weight", "10", "--out", str(out), "--force"]
    )
    assert res.exit_code == 0 and read_command(out).npts == 31


@pytest.mark.parametrize(
    "args,match",
    [
        (["--weight", "0"], "--weight must be positive"),
        (["--mass", "-1"], "mass must be positive"),
        ([], "exactly one of --weight"),
        (["--weight", "10", "--mass", "1"], "exactly one of --weight"),
        (["--weight", "10", "--start", "5"], "outside the record"),
        (["--weight", "10", "--dt", "0"], "--dt must be positive"),
        (["--weight", "10", "--scale", "100", "--max-force", "5"], "exceeds --max-force"),
        (["--weight", "10", "--scale", "1", "--pga", "0.3"], "not both"),
    ],
)
def test_bad_options_exit_2_without_output(tmp_path, args, match):
    rec = _at2(tmp_path)
    out = tmp_path / "c.txt"
    res = runner.invoke(app, ["make-command", str(rec), *args, "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert match in res.output
    assert "Traceback" not in res.output
    assert not out.exists()
    assert not list(tmp_path.glob(".c.txt.*"))  # no temporary left behind


@pytest.mark.parametrize(
    "make,match",
    [
        (lambda p: _at2(p, header_npts=9), "NPTS=9 (line 4) but the file holds 4"),
        (
            lambda p: (p / "r.at2").write_text("A\nB\nC\nno header\n1 2\n") and p / "r.at2",
            "no NPTS and DT",
        ),
        (lambda p: p / "missing.at2", "no such file"),
    ],
)
def test_bad_records_exit_2(tmp_path, make, match):
    rec = make(tmp_path)
    out = tmp_path / "c.txt"
    res = runner.invoke(app, ["make-command", str(rec), "--weight", "10", "--out", str(out)])
    assert res.exit_code == 2 and match in res.output
    assert not out.exists()


def test_text_record_with_units(tmp_path):
    p = tmp_path / "acc.txt"
    p.write_text("0\n10\n-20\n0\n")
    out = tmp_path / "c.txt"
    res = runner.invoke(
        app,
        [
            "make-command",
            str(p),
            "--mass",
            "0.04",
            "--units",
            "cm/s2",
            "--record-dt",
            "0.02",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    res = runner.invoke(
        app,
        [
            "make-command",
            str(p),
            "--mass",
            "0.04",
            "--record-dt",
            "0.02",
            "--out",
            str(tmp_path / "d.txt"),
        ],
    )
    assert res.exit_code == 2 and "--units" in res.output


def test_elcentro_round_trip(tmp_path, elcentro):
    out = tmp_path / "elc.txt"
    res = runner.invoke(app, ["make-command", str(elcentro), "--weight", "15.5", "--out", str(out)])
    assert res.exit_code == 0, res.output
    show = runner.invoke(app, ["show", str(out)])
    assert show.exit_code == 0 and "19996" in show.output


def test_make_sweep_and_show(tmp_path):
    out = tmp_path / "sweep.txt"
    res = runner.invoke(app, ["make-sweep", "--amplitude", "0.5", "--out", str(out)])
    assert res.exit_code == 0, res.output
    tr = read_command(out)
    assert tr.npts == 16001 and tr.samples[-1] == 0.0
    show = runner.invoke(app, ["show", str(out)])
    assert show.exit_code == 0 and "16001" in show.output and "warning" not in show.output


def test_show_rejects_broken_file(tmp_path):
    p = tmp_path / "bad.txt"
    p.write_text("# note\n3\n0.002\n\n\nx\n")
    res = runner.invoke(app, ["show", str(p)])
    assert res.exit_code == 2 and "line 6" in res.output


def test_show_warns_about_step(tmp_path):
    p = tmp_path / "step.txt"
    p.write_text("# note\n3\n0.002\n" + "\n" * 7 + "1\n2\n0\n")
    res = runner.invoke(app, ["show", str(p)])
    assert res.exit_code == 0 and "warning" in res.output


def test_config_check(sdof_system, tmp_path):
    res = runner.invoke(app, ["config", "check", str(sdof_system)])
    assert res.exit_code == 0, res.output
    for text in (
        "structure.mass",
        "kip*s^2/in",
        "servovalve.flow_gain",
        "1002.8",
        "natural frequency",
    ):
        assert text in res.output
    bad = tmp_path / "bad.toml"
    bad.write_text("[structure]\nmass = -1\n")
    res = runner.invoke(app, ["config", "check", str(bad)])
    assert res.exit_code == 2 and "[structure] mass must be positive" in res.output


def test_make_command_refuses_unusual_inputs_and_the_actuators_reach(tmp_path, sdof_system):
    rec = _at2(tmp_path)
    out = tmp_path / "c.txt"
    cases = [
        (["--weight", "15500"], "weight"),  # a weight in lb
        (["--weight", "10", "--scale", "1e5"], "--scale"),
        (["--weight", "10", "--pga", "20"], "--pga"),
        # 0.2 g x 250 = 50 g on the 15.5 kip cart: far beyond the 35 kip actuator
        (["--config", str(sdof_system), "--scale", "99"], "actuator capacity 35 kip"),
    ]
    for args, word in cases:
        res = runner.invoke(app, ["make-command", str(rec), *args, "--out", str(out)])
        assert res.exit_code == 2 and word in res.output and "--allow-unusual" in res.output
        assert not out.exists()
        ok = runner.invoke(
            app, ["make-command", str(rec), *args, "--allow-unusual", "--out", str(out)]
        )
        assert ok.exit_code == 0, ok.output
        out.unlink()
    # Within the capacity but beyond half of it (Appendix 3): written, with a warning.
    half = runner.invoke(
        app, ["make-command", str(rec), "--config", str(sdof_system), "--pga", "1.5", "--out",
              str(tmp_path / "h.txt")]
    )  # fmt: skip
    assert half.exit_code == 0 and "eft check will fail" in half.output


def test_make_command_warns_when_scale_misses_the_records_peak(tmp_path):
    # a 0.005 s record: its peak at 0.015 s falls between the 0.002 s points
    p = tmp_path / "acc.txt"
    p.write_text("0\n0\n0\n0.3\n0\n0\n0\n0\n")
    out = tmp_path / "c.txt"
    args = ["make-command", str(p), "--weight", "10", "--units", "g", "--record-dt", "0.005"]
    res = runner.invoke(app, [*args, "--scale", "1", "--taper", "0", "--out", str(out)])
    assert res.exit_code == 0, res.output
    text = " ".join(res.output.split())  # the console wraps long lines
    assert "20.00% lower on the grid; the test plays a weaker record than scaled" in text
    res = runner.invoke(app, [*args, "--pga", "0.3", "--taper", "0", "--out", str(out), "--force"])
    text = " ".join(res.output.split())
    assert res.exit_code == 0 and "the scale makes up for it" in text


def test_show_warns_of_a_jump_and_of_content_above_20_hz(tmp_path):
    from eftcli.data import Trace
    from eftcli.force_commands import write_command

    t = np.arange(0, 1.0 + 1e-9, 0.002)
    sq = np.sign(np.sin(2 * np.pi * 20 * t + 1e-9))
    sq[0] = sq[-1] = 0.0
    p = tmp_path / "sq.txt"
    write_command(p, Trace(sq, 0.002, "kip"), "square wave")
    res = runner.invoke(app, ["show", str(p)])
    assert res.exit_code == 0
    assert "jumps at" in res.output and "above 20 Hz" in res.output
    smooth = tmp_path / "sine.txt"
    write_command(smooth, Trace(np.sin(2 * np.pi * 2 * t), 0.002, "kip"), "sine")
    res = runner.invoke(app, ["show", str(smooth)])
    assert res.exit_code == 0 and "warning" not in res.output
