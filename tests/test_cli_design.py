"""`eft design ...`, `eft check` and `eft export ...` through the command line (exit codes, files)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from eftcli.cli.main import app
from eftcli.flowtable import FlowCurve
from eftcli.force_commands import make_sweep, write_command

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


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")
def test_exported_compensator_compiles_with_gcc(tmp_path, sdof_system, flow_csv):
    import subprocess

    d = tmp_path / "dsp"
    r = invoke("export", "compensator", "--config", sdof_system, "--flow", flow_csv, "--out-dir", d)
    assert r.exit_code == 0, r.output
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
    assert (tmp_path / "a.o").stat().st_size > 0


# -- eft check: one test per limit, steps at the ends, bad input, --store ---------------------
def system_with(tmp_path, name, **values):
    """The shipped Table 4.1 system file with some ``key = value`` lines replaced."""
    import re

    text = (Path(__file__).resolve().parents[1] / "pipelines/sdof-cart/system.toml").read_text()
    for key, value in values.items():
        text, n = re.subn(rf"(?m)^{key}\s*=.*$", f"{key} = {value!r}", text)
        assert n == 1, key
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


def short_sweep(tmp_path, amplitude=0.5, name="short"):
    p = tmp_path / f"{name}.txt"
    write_command(p, make_sweep(amplitude, 10.0, 8.0, 0.002).trace, "short test sweep")
    return p


def check_json(tmp_path, command, system, *extra):
    out = tmp_path / f"check_{system.stem}_{command.stem}.json"
    r = invoke("check", command, "--config", system, "--out", out, *extra)
    return r, (json.loads(out.read_text()) if out.exists() else None)


def failed_checks(d):
    return sorted(c["name"] for c in d["checks"] if not c["passed"])


def test_check_passes_the_short_sweep(tmp_path, sdof_system):
    r, d = check_json(tmp_path, short_sweep(tmp_path), sdof_system)
    assert r.exit_code == 0, r.output
    assert d["verdict"] == "pass" and failed_checks(d) == []


@pytest.mark.parametrize(
    "values, failing, with_it",
    [
        ({"capacity": 0.8}, "peak effective force", []),  # 0.5 kip > 50% of 0.8 kip
        # 5.6 in/s > 80% of 31 in^3/s / A, in the expected response and in the rehearsal
        ({"rated_flow": 5.0}, "peak structural velocity", ["rehearsed structural velocity"]),
        # K_v = 33 in^3/s: the rehearsed spool saturates and the DSP's compensation with it
        (
            {"initial_flow_gain": 20.0},
            "required spool opening",
            ["DSP output voltage (dac_1)", "rehearsed spool opening"],
        ),
        # 25 V/kip x 0.5 kip = 12.5 V on the command, the DSP output and the load cell; the
        # gains are scaled down with it so that the loop gain C_F G_p (and its stability)
        # stays the shipped one
        (
            {"force_conversion": 25.0, "p_gain": 0.008059, "d_gain": 0.000002},
            "command voltage",
            ["DSP output voltage (dac_1)", "load cell voltage"],
        ),
        ({"damping": 0.008}, "structural damping ratio", []),  # 1.0% < 2%
    ],
    ids=["force", "velocity", "spool", "voltage", "damping"],
)
def test_check_exits_1_for_each_limit_alone(tmp_path, values, failing, with_it):
    system = system_with(tmp_path, failing.split()[-1], **values)
    r, d = check_json(tmp_path, short_sweep(tmp_path), system)
    assert r.exit_code == 1, r.output
    # A maximum exceeded reads EXCEEDED; a minimum not reached (damping) reads TOO LOW.
    word = "TOO LOW" if failing == "structural damping ratio" else "EXCEEDED"
    assert word in r.output and "verdict: fail" in r.output
    assert d["verdict"] == "fail" and failed_checks(d) == sorted([failing, *with_it])


def test_check_refuses_a_step_at_the_start_or_end_of_a_command(tmp_path, sdof_system):
    from eftcli.data import Trace

    base = make_sweep(0.5, 10.0, 8.0, 0.002).trace
    offset = tmp_path / "offset.txt"  # starts and ends at 0.3 kip
    write_command(offset, Trace(base.samples + 0.3, base.dt, "kip"), "offset sweep")
    r, d = check_json(tmp_path, offset, sdof_system)
    assert r.exit_code == 1, r.output
    assert failed_checks(d) == ["force at command end", "force at command start"]
    start = {c["name"]: c for c in d["checks"]}["force at command start"]
    assert start["value"] == pytest.approx(0.3) and start["time"] == 0.0
    # Only the end left hanging: the signal generator drops from 0.2 kip to 0 V afterwards.
    tail = tmp_path / "tail.txt"
    write_command(tail, Trace(base.samples + 0.2 * (base.times() > 4.0), base.dt, "kip"), "x")
    r2, d2 = check_json(tmp_path, tail, sdof_system)
    # ... and the 0.2 kip jump at 4 s inside it is a step too (faster than a 0-20 Hz command)
    assert r2.exit_code == 1
    assert failed_checks(d2) == ["command rate of change", "force at command end"]


def test_check_bad_input_exit_2_and_no_output(tmp_path, sdof_system, flow_csv):
    cmd = short_sweep(tmp_path)
    out = tmp_path / "never.json"
    store = tmp_path / "never.h5"
    bad_flow = tmp_path / "bad_flow.csv"
    rows = flow_csv.read_text().splitlines()
    rows[5], rows[6] = rows[6], rows[5]  # a reordered point: flow no longer increasing
    bad_flow.write_text("\n".join(rows) + "\n")
    truncated = tmp_path / "truncated.txt"
    truncated.write_text("\n".join(cmd.read_text().splitlines()[:-3]) + "\n")
    no_key = tmp_path / "no_area.toml"
    no_key.write_text(sdof_system.read_text().replace("\narea =", "\n# area ="))
    cases = [
        ((tmp_path / "missing.txt", "--config", sdof_system), "missing.txt"),
        ((truncated, "--config", sdof_system), "holds"),
        ((cmd, "--config", tmp_path / "missing.toml"), "missing.toml"),
        ((cmd, "--config", no_key), "area"),
        ((cmd, "--config", sdof_system, "--flow", bad_flow), "bad_flow.csv"),
    ]
    for args, needle in cases:
        r = invoke("check", *args, "--out", out, "--store", store)
        assert r.exit_code == 2, (args, r.output)
        assert needle in r.output and "Traceback" not in r.output
        assert not out.exists() and not store.exists()
    # An existing output without --force: exit 2 before any work, the file left alone.
    out.write_text("keep")
    r = invoke("check", cmd, "--config", sdof_system, "--out", out)
    assert r.exit_code == 2 and "exists" in r.output and out.read_text() == "keep"


def test_check_store_records_one_step_per_command(tmp_path, sdof_system):
    from eftcli.store import current_versions

    store = tmp_path / "campaign.h5"
    sweep = short_sweep(tmp_path, name="sweep")
    ok = invoke("check", sweep, "--config", sdof_system, "--store", store)
    assert ok.exit_code == 0, ok.output
    small = system_with(tmp_path, "small", capacity=0.8)
    record = short_sweep(tmp_path, name="record")
    bad = invoke("check", record, "--config", small, "--store", store)
    assert bad.exit_code == 1, bad.output
    # The same step names as the pipeline's (check/<command file stem>), with its statuses.
    versions = current_versions(store)
    assert sorted(versions) == ["check/record", "check/sweep"]
    assert versions["check/sweep"].status == "ok"
    assert versions["check/record"].status == "failed"
    assert versions["check/record"].result["verdict"] == "fail"
    assert {Path(i.path).name for i in versions["check/record"].inputs} == {
        "record.txt",
        "small.toml",
    }
    # A file name that cannot name a step is refused before any work.
    odd = tmp_path / "my sweep.txt"
    odd.write_text(sweep.read_text())
    r = invoke("check", odd, "--config", sdof_system, "--store", store)
    assert r.exit_code == 2 and "my sweep.txt" in r.output
    assert sorted(current_versions(store)) == ["check/record", "check/sweep"]


def test_design_gain_says_the_d_gain_is_not_in_the_model(tmp_path, sdof_system):
    out = tmp_path / "gain.json"
    r = invoke("design", "gain", "--config", sdof_system, "--out", out)
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    assert d["d_gain"] == 0.0002 and d["d_gain_in_model"] is False
    assert d["max_p_gain_with_d_gain"] > d["p_gain"] > d["max_p_gain"]
    assert "D gain is ignored" in r.output and "Routh array at G_p" in r.output
    assert "2 sign changes" in r.output  # G_p = 0.8059 > 0.718: one unstable pole pair


def test_store_in_a_missing_directory_is_refused_before_any_work(tmp_path, sdof_system):
    out = tmp_path / "c.json"
    store = tmp_path / "nodir" / "campaign.h5"
    for args in (
        ("check", short_sweep(tmp_path), "--config", sdof_system),
        ("design", "gain", "--config", sdof_system),
        ("design", "compensation", "--config", sdof_system),
    ):
        r = invoke(*args, "--out", out, "--store", store)
        assert r.exit_code == 2 and "nodir" in r.output and "verdict" not in r.output
        assert not out.exists() and not store.parent.exists()
