"""`eft design ...`, `eft check` and `eft export ...` through the command line (exit codes, files)."""

from __future__ import annotations

import json
import shutil

import pytest
from typer.testing import CliRunner

from eftcli.cli.main import app
from eftcli.commands import make_sweep, write_command
from eftcli.flowtable import FlowCurve

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture
def flow_csv(tmp_path):
    c = FlowCurve.thesis_table_4_2()
    p = tmp_path / "flow.csv"
    p.write_text(
        "spool,flow\n"
        + "".join(f"{float(s)!r},{float(q)!r}\n" for s, q in zip(c.spool, c.flow, strict=True))
    )
    return p


def sweep_file(tmp_path, amplitude):
    p = tmp_path / f"sweep_{amplitude:g}.txt"
    write_command(p, make_sweep(amplitude, 10.0, 32.0, 0.002).trace, "test sweep")
    return p


def test_design_gain_json_table_and_plot(tmp_path, sdof_system):
    out, png = tmp_path / "gain.json", tmp_path / "gain.png"
    r = invoke(
        "design",
        "gain",
        "--config",
        sdof_system,
        "--out",
        out,
        "--leakage-range",
        "0:12:3",
        "--plot",
        png,
    )
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    assert {"max_p_gain", "routh_first_column", "poles", "stable"} <= set(d)
    assert d["max_p_gain"] == pytest.approx(d["max_p_gain_roots"], rel=1e-9)
    assert len(d["leakage_curve"]["leakage"]) == 5 and png.stat().st_size > 1000
    assert "Routh first column" in r.output and "Hz" in r.output
    # Existing output without --force: exit 2 and the file is left alone.
    before = out.read_text()
    r2 = invoke("design", "gain", "--config", sdof_system, "--out", out)
    assert r2.exit_code == 2 and "exists" in r2.output and out.read_text() == before
    assert (
        invoke("design", "gain", "--config", sdof_system, "--leakage-range", "12:0").exit_code == 2
    )


def test_design_flow_test(tmp_path, sdof_system):
    out = tmp_path / "ft.json"
    r = invoke(
        "design",
        "flow-test",
        "--config",
        sdof_system,
        "--secant-flow",
        600,
        "--out",
        out,
        "--openings",
        "0.2,0.4,0.6,0.8,0.9",
    )
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    assert round(d["frequency_initial"], 1) == 5.2 and round(d["frequency_secant"], 1) == 3.1
    assert [o["spool_opening"] for o in d["openings"]] == [0.2, 0.4, 0.6, 0.8, 0.9]
    assert (
        invoke("design", "flow-test", "--config", sdof_system, "--openings", "a,b").exit_code == 2
    )


def test_design_compensation_and_missing_key(tmp_path, sdof_system):
    out = tmp_path / "comp.json"
    r = invoke("design", "compensation", "--config", sdof_system, "--out", out)
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    assert d["tracking_error"] == pytest.approx(0.02, abs=0.002)
    assert d["valve_model"]["delay"] == pytest.approx(0.0052, abs=5e-5)
    text = sdof_system.read_text().replace("velocity_sensitivity", "# velocity_sensitivity")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    out2 = tmp_path / "comp2.json"
    r2 = invoke("design", "compensation", "--config", bad, "--out", out2)
    assert r2.exit_code == 2 and "velocity_sensitivity" in r2.output and not out2.exists()


def test_check_exit_codes(tmp_path, sdof_system, flow_csv):
    out = tmp_path / "check.json"
    ok = invoke(
        "check",
        sweep_file(tmp_path, 0.5),
        "--config",
        sdof_system,
        "--flow",
        flow_csv,
        "--out",
        out,
    )
    assert ok.exit_code == 0, ok.output
    assert json.loads(out.read_text())["verdict"] == "pass"
    big = invoke("check", sweep_file(tmp_path, 3.0), "--config", sdof_system)
    assert big.exit_code == 1 and "EXCEEDED" in big.output
    broken = tmp_path / "broken.txt"
    broken.write_text("no hash\n3\n0.002\n")
    r = invoke("check", broken, "--config", sdof_system, "--out", tmp_path / "x.json")
    assert r.exit_code == 2 and "line 1" in r.output and not (tmp_path / "x.json").exists()


def test_export_header_cli(tmp_path, sdof_system, flow_csv):
    out = tmp_path / "eft_nonlinear.h"
    r = invoke("export", "header", flow_csv, "--config", sdof_system, "--out", out)
    assert r.exit_code == 0, r.output
    text = out.read_text()
    assert "#define MAXPTS 21" in text and str(flow_csv) in text
    from eftcli.fileio import sha256_file

    assert sha256_file(flow_csv) in text and sha256_file(sdof_system) in text
    # A flow table with the wrong points: exit 2, nothing written.
    bad = tmp_path / "bad.csv"
    rows = flow_csv.read_text().splitlines()
    rows[5], rows[6] = rows[6], rows[5]
    bad.write_text("\n".join(rows) + "\n")
    out2 = tmp_path / "h2.h"
    r2 = invoke("export", "header", bad, "--config", sdof_system, "--out", out2)
    assert r2.exit_code == 2 and "increasing" in r2.output and not out2.exists()


def test_export_compensator_cli(tmp_path, sdof_system, flow_csv):
    d = tmp_path / "dsp"
    r = invoke("export", "compensator", "--config", sdof_system, "--flow", flow_csv, "--out-dir", d)
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in d.iterdir()) == [
        "eft_compensator.c",
        "eft_compensator.h",
        "eft_compensator_params.c",
    ]
    assert invoke("export", "compensator", "--config", sdof_system, "--out-dir", d).exit_code == 2
    assert (
        invoke(
            "export", "compensator", "--config", sdof_system, "--out-dir", d, "--force"
        ).exit_code
        == 0
    )
    r3 = invoke(
        "export", "compensator", "--config", sdof_system, "--out-dir", tmp_path / "e", "--mode", "x"
    )
    assert r3.exit_code == 2 and not (tmp_path / "e").exists()
    if shutil.which("gcc"):
        import subprocess

        subprocess.run(
            [
                "gcc",
                "-std=c99",
                "-Wall",
                "-Werror",
                "-c",
                str(d / "eft_compensator.c"),
                "-o",
                str(tmp_path / "a.o"),
            ],
            check=True,
        )
