"""eft screen and the record options of eft make-command / eft show on the command line."""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

import pytest
import record_samples as rs
from conftest import SAMPLE_DATA, SDOF_SYSTEM
from typer.testing import CliRunner

from eftcli.cli.main import app
from eftcli.force_commands import read_command, write_command
from eftcli.records.at2 import write_at2
from eftcli.records.synthetic import synthetic_record

RUN = CliRunner()
#: Only the flow curve is uncertain (+-2 %): two corners, so a robust check is 3 rehearsals.
FLOW_ONLY = (
    "\n[uncertainty]\nflow_curve = 0.02\ndelay = 0.0\nsupply_pressure = 0.0\n"
    "leakage_min = 5.5\nleakage_max = 5.5\ndamping = 0.0\n"
)


def _records(tmp_path):
    d = tmp_path / "recs"
    d.mkdir()
    write_at2(str(d / "a.at2"), synthetic_record(duration=6, pga=0.2), ("T", "E, S, 0"))
    (d / "b.at2").write_text("junk\n")
    return d


def test_screen_writes_csv_and_warns_about_bad_files(tmp_path):
    d = _records(tmp_path)
    out, html = tmp_path / "screen.csv", tmp_path / "screen.html"
    res = RUN.invoke(
        app,
        [
            "screen",
            str(d),
            "--config",
            str(SDOF_SYSTEM),
            "--out",
            str(out),
            "--html",
            str(html),
            "--workers",
            "1",
        ],
    )
    assert res.exit_code == 0, res.output
    assert "1 of 2 files could not be screened" in res.output
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 2
    for col in ("file", "format", "pga_g", "max_scale", "max_pga_g", "binding_limit", "error"):
        assert col in rows[0]
    good, bad = rows
    assert good["error"] == "" and float(good["max_scale"]) > 0 and good["binding_limit"]
    assert bad["error"] and bad["max_scale"] == ""
    assert html.read_text().startswith("<!doctype html>")
    # refuses to overwrite without --force
    again = RUN.invoke(
        app, ["screen", str(d), "--config", str(SDOF_SYSTEM), "--out", str(out), "--workers", "1"]
    )
    assert again.exit_code == 2 and "--force" in again.output


def test_screen_robust_and_no_scale_rows(tmp_path):
    d = tmp_path / "recs"
    d.mkdir()
    write_at2(str(d / "a.at2"), synthetic_record(duration=5, pga=0.2, seed=3), ("T", "E, S, 0"))
    write_at2(  # 0.005-s noise: too much energy above 20 Hz at any scale
        str(d / "b.at2"), synthetic_record(duration=5, dt=0.005, pga=0.2, seed=1), ("T", "E, S, 0")
    )
    out = tmp_path / "s.csv"
    res = RUN.invoke(
        app,
        [
            "screen", str(d), "--config", str(_system(tmp_path, FLOW_ONLY)), "--flow",
            str(SAMPLE_DATA / "sdof-cart" / "table_4_2_flow.csv"), "--robust", "--out", str(out),
            "--workers", "1",
        ],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    rows = {Path(r["file"]).name: r for r in csv.DictReader(out.open())}
    a, b = rows["a.at2"], rows["b.at2"]
    assert float(a["max_scale_robust"]) <= float(a["max_scale"]) and a["binding_corner_robust"]
    assert b["max_scale"] == "" and b["max_scale_robust"] == ""
    assert b["no_scale"].startswith("no scale passes: command energy above 20 Hz")
    text = " ".join(res.output.split())
    assert "no scale passes for 1 row(s): command energy above 20 Hz fails at any scale" in text


def test_screen_refuses_a_flow_table_in_other_units(tmp_path):
    table = tmp_path / "gpm.csv"
    lines = (SAMPLE_DATA / "sdof-cart" / "table_4_2_flow.csv").read_text().splitlines()
    table.write_text("\n".join(_scale_flow(ln, 1 / 3.85) for ln in lines) + "\n")
    res = RUN.invoke(
        app,
        ["screen", str(_records(tmp_path)), "--config", str(SDOF_SYSTEM), "--flow", str(table)],
    )
    assert res.exit_code == 2 and "K_v" in res.output


def _scale_flow(line: str, factor: float) -> str:
    """A data line of a flow table with its flow times ``factor`` (other lines as they are)."""
    cells = line.split(",")
    if line.startswith("#") or len(cells) < 2 or cells[0] == "spool":
        return line
    return ",".join([cells[0], f"{float(cells[1]) * factor:.6g}", *cells[2:]])


def test_screen_exit_2_when_nothing_can_be_read(tmp_path):
    (tmp_path / "x.at2").write_text("junk\n")
    res = RUN.invoke(
        app, ["screen", str(tmp_path / "x.at2"), "--config", str(SDOF_SYSTEM), "--workers", "1"]
    )
    assert res.exit_code == 2 and "none of the 1 files" in res.output


def test_make_command_pga_max_passes_check_with_the_safety_factor(tmp_path):
    out = tmp_path / "max.txt"
    args = [
        "make-command",
        str(SAMPLE_DATA / "elcentro.at2"),
        "--config",
        str(SDOF_SYSTEM),
        "--end",
        "12",
    ]
    res = RUN.invoke(app, [*args, "--pga", "max", "--out", str(out)])
    assert res.exit_code == 0, res.output
    note = read_command(out).provenance.description
    assert "--pga max: 0.9 x the largest scale passing eft check" in note
    assert "eft check on this command: pass" in note
    assert "station EL CENTRO ARRAY #9" in note and "component 180" in note
    check = RUN.invoke(app, ["check", str(out), "--config", str(SDOF_SYSTEM)])
    assert check.exit_code == 0, check.output
    full = tmp_path / "full.txt"
    res = RUN.invoke(app, [*args, "--pga", "max", "--safety", "1", "--out", str(full)])
    s_max = read_command(full).samples
    s_09 = read_command(out).samples
    assert abs(s_09).max() / abs(s_max).max() == pytest.approx(0.9, rel=1e-6)


def _system(tmp_path, extra: str) -> Path:
    p = tmp_path / "system.toml"
    p.write_text(SDOF_SYSTEM.read_text() + extra)
    return p


def test_pga_max_at_safety_1_passes_check_when_the_rehearsal_binds(tmp_path):
    # a 6 kip force interlock: the rehearsed force binds before any capacity row
    system = _system(tmp_path, "\n[limits]\nforce_interlock = 6.0\n")
    out = tmp_path / "max.txt"
    res = RUN.invoke(
        app,
        [
            "make-command", str(SAMPLE_DATA / "elcentro.at2"), "--config", str(system),
            "--end", "10", "--pga", "max", "--safety", "1", "--out", str(out),
        ],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "(binding: rehearsed actuator force)" in read_command(out).provenance.description
    check = RUN.invoke(app, ["check", str(out), "--config", str(system)])
    assert check.exit_code == 0 and "verdict: pass" in check.output, check.output
    # 1 % more fails, on that row
    louder = tmp_path / "louder.txt"
    tr = read_command(out)
    write_command(louder, replace(tr, samples=tr.samples * 1.01), "# 1.01 x")
    check = RUN.invoke(app, ["check", str(louder), "--config", str(system)])
    assert check.exit_code == 1 and "rehearsed actuator force" in check.output


def test_pga_max_robust_passes_check_robust(tmp_path):
    system = _system(tmp_path, FLOW_ONLY)
    flow = SAMPLE_DATA / "sdof-cart" / "table_4_2_flow.csv"
    common = ["--config", str(system), "--flow", str(flow)]
    out = tmp_path / "robust.txt"
    res = RUN.invoke(
        app,
        [
            "make-command", str(SAMPLE_DATA / "elcentro.at2"), *common, "--end", "8",
            "--pga", "max", "--robust", "--safety", "1", "--out", str(out),
        ],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    note = read_command(out).provenance.description
    assert "largest scale passing eft check --robust" in note and "at flow +2%)" in note
    check = RUN.invoke(app, ["check", str(out), *common, "--robust"])
    assert check.exit_code == 0 and "verdict: pass" in check.output, check.output


def test_pga_max_refuses_when_no_scale_passes(tmp_path):
    system = tmp_path / "s.toml"
    system.write_text(SDOF_SYSTEM.read_text().replace("p_gain = 0.8059 ", "p_gain = 1.0 "))
    out = tmp_path / "x.txt"
    res = RUN.invoke(
        app,
        [
            "make-command", str(SAMPLE_DATA / "elcentro.at2"), "--config", str(system),
            "--end", "6", "--pga", "max", "--out", str(out),
        ],
    )  # fmt: skip
    assert res.exit_code == 2 and not out.exists()
    assert "no scale passes: controller P gain" in " ".join(res.output.split())


def test_make_command_components_and_processing(tmp_path):
    chans = [(1, "360 Deg"), (2, "90 Deg")]
    x = [rs.signal(500, peak=100.0, seed=c) for c, _ in chans]
    p = tmp_path / "r.V2c"
    p.write_text(
        "\n".join(
            ln
            for (c, d), v in zip(chans, x, strict=True)
            for ln in rs.cosmos_channel(v, 0.01, c, d)
        )
        + "\n"
    )
    out = tmp_path / "c.txt"
    res = RUN.invoke(
        app, ["make-command", str(p), "--weight", "15.5", "--pga", "0.1", "--out", str(out)]
    )
    assert res.exit_code == 2 and "--component" in res.output and "360 Deg, 90 Deg" in res.output
    res = RUN.invoke(
        app,
        [
            "make-command",
            str(p),
            "--weight",
            "15.5",
            "--pga",
            "0.1",
            "--out",
            str(out),
            "--all-components",
        ],
    )
    assert res.exit_code == 0, res.output
    assert {f.name for f in tmp_path.glob("c_*.txt")} == {"c_360_Deg.txt", "c_90_Deg.txt"}
    proc = tmp_path / "p.txt"
    res = RUN.invoke(
        app,
        [
            "make-command",
            str(p),
            "--component",
            "2",
            "--weight",
            "15.5",
            "--pga",
            "0.1",
            "--out",
            str(proc),
            "--baseline",
            "linear",
            "--bandpass",
            "0.1:20",
            "--window",
            "arias",
        ],
    )
    assert res.exit_code == 0, res.output
    note = read_command(proc).provenance.description
    assert "baseline correction: least-squares linear trend removed" in note
    assert "Butterworth order 4 0.1-20 Hz band-pass, zero-phase" in note
    assert "window: Arias intensity 5-95%" in note


def test_velocity_record_is_refused_with_the_right_hint(tmp_path):
    p = tmp_path / "v.VT2"
    p.write_text(
        "PEER\nE, S, 0\nVELOCITY TIME HISTORY IN UNITS OF CM/S\nNPTS=  7, DT= .0100 SEC\n"
        + rs.at2_body()
        + "\n"
    )
    out = tmp_path / "v.txt"
    res = RUN.invoke(
        app, ["make-command", str(p), "--weight", "15.5", "--out", str(out), "--taper", "0.01"]
    )
    assert (
        res.exit_code == 2 and "velocity record" in res.output and "--differentiate" in res.output
    )
    assert "--units" in res.output  # says that --units cannot help
    res = RUN.invoke(
        app,
        [
            "make-command",
            str(p),
            "--weight",
            "15.5",
            "--out",
            str(out),
            "--taper",
            "0.01",
            "--differentiate",
        ],
    )
    assert res.exit_code == 0, res.output
    assert "differentiated: velocity -> acceleration" in read_command(out).provenance.description


def test_one_column_hint_names_record_dt(tmp_path):
    p = tmp_path / "one.txt"
    p.write_text("0\n0.1\n-0.1\n0\n")
    res = RUN.invoke(
        app,
        [
            "make-command",
            str(p),
            "--weight",
            "15.5",
            "--units",
            "g",
            "--out",
            str(tmp_path / "o.txt"),
        ],
    )
    assert res.exit_code == 2 and "--record-dt" in res.output


def test_show_spectrum(tmp_path):
    res = RUN.invoke(
        app, ["show", str(SAMPLE_DATA / "elcentro.at2"), "--spectrum", "--config", str(SDOF_SYSTEM)]
    )
    assert res.exit_code == 0, res.output
    assert "Sa(f_n), 5% damping" in res.output and "PSA (g)" in res.output


def test_warning_when_the_record_step_does_not_divide_the_output_step(tmp_path):
    # a 0.005-s record on a 0.002-s grid: the peak sample (0.015 s) is not on the grid
    p = tmp_path / "r.at2"
    vals = [0.0, 0.01, 0.02, 0.08, -0.03, -0.02, 0.01, 0.0, 0.0, 0.0, 0.0]
    p.write_text(
        "PEER\nE, S, 0\nACCELERATION IN UNITS OF G\nNPTS=  11, DT= .0050 SEC\n"
        + rs.at2_body(vals)
        + "\n"
    )
    out = tmp_path / "o.txt"
    res = RUN.invoke(
        app, ["make-command", str(p), "--weight", "15.5", "--out", str(out), "--taper", "0.004"]
    )
    assert res.exit_code == 0, res.output
    text = " ".join(res.output.split())  # the console wraps long lines
    assert "not a multiple of --dt 0.002 s" in text and "falls between output samples" in text
