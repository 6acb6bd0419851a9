"""`eft identify valve|flow|stiffness|damping`: exit codes, files written, no partial output."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from eftcli.cli.main import app
from eftcli.flowtable import FlowCurve, read_flow_table

SYSTEM = Path(__file__).resolve().parents[1] / "pipelines" / "sdof-cart" / "system.toml"
runner = CliRunner()


def _csv(path: Path, columns: dict[str, np.ndarray]) -> Path:
    names = list(columns)
    rows = np.column_stack([columns[n] for n in names])
    lines = [",".join(names)] + [",".join(f"{v:.9g}" for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """One set of identification runs (independent generators; spool of the sweep in volts)."""
    from scipy import signal

    d = tmp_path_factory.mktemp("runs")
    rate, dur = 1000.0, 10.0
    t = np.arange(int(dur * rate) + 1) / rate
    v = 2.0 * np.sin(np.pi * (100.0 / dur) * t**2)
    _, x, _ = signal.lsim(
        signal.lti([0.644 / 0.11], [0.0014 * 0.3044, 0.3044, 90.91 * 0.644]), v, t
    )
    _csv(d / "sweep.csv", {"time": t, "valve_command": v, "spool_volts": 10.0 * x})

    curve = FlowCurve.thesis_table_4_2()
    for peak in (0.8, 0.4):
        w = 2 * np.pi * 3.0
        amp = float(curve.flow_at(peak)) / 12.73 / w
        tt = np.arange(1001) / 500.0
        _csv(
            d / f"flow_{int(peak * 100)}.csv",
            {
                "time": tt,
                "displacement": amp * np.sin(w * tt),
                "spool": curve.spool_for(12.73 * amp * w * np.cos(w * tt)),
            },
        )

    m, k, c = 15.5 / 386.1, 3.96, 0.024
    wn = math.sqrt(k / m)
    z = c / (2 * math.sqrt(k * m))
    tf = np.arange(2001) / 200.0
    xf = 0.5 * np.exp(-z * wn * tf) * np.cos(wn * math.sqrt(1 - z * z) * tf)
    _csv(d / "free.csv", {"time": tf, "displacement": xf})

    xs = np.linspace(-3, 3, 31)
    fs = np.where(np.abs(xs) <= 1, 3.96 * xs, np.sign(xs) * (3.96 + 2.0 * (np.abs(xs) - 1)))
    _csv(d / "static.csv", {"displacement": xs, "force": fs})
    return d


def test_help_lists_the_four_commands():
    res = runner.invoke(app, ["identify", "--help"])
    assert res.exit_code == 0
    for cmd in ("valve", "flow", "stiffness", "damping"):
        assert cmd in res.output


def test_valve_writes_json_and_plot_with_scaled_spool(data, tmp_path):
    out, png = tmp_path / "valve.json", tmp_path / "valve.png"
    res = runner.invoke(
        app,
        [
            "identify",
            "valve",
            str(data / "sweep.csv"),
            "--output",
            "spool_volts",
            "--scale",
            "spool_volts=0.1",
            "--out",
            str(out),
            "--plot",
            str(png),
            "--config",
            str(SYSTEM),
        ],
    )
    assert res.exit_code == 0, res.output
    r = json.loads(out.read_text())
    assert r["gain"] == pytest.approx(0.1, rel=0.02)
    assert r["delay_ms"] == pytest.approx(5.2, abs=0.3)
    assert png.stat().st_size > 1000
    # Refuses to overwrite without --force; the file is left as it was.
    before = out.read_text()
    res = runner.invoke(app, ["identify", "valve", str(data / "sweep.csv"), "--out", str(out)])
    assert res.exit_code == 2
    assert "--force" in res.output
    assert out.read_text() == before


def test_valve_bad_input_exit_2_and_no_output(data, tmp_path):
    out = tmp_path / "v.json"
    res = runner.invoke(
        app, ["identify", "valve", str(tmp_path / "missing.csv"), "--out", str(out)]
    )
    assert res.exit_code == 2 and "no such file" in res.output
    res = runner.invoke(app, ["identify", "valve", str(data / "sweep.csv"), "--out", str(out)])
    assert (
        res.exit_code == 2 and "no channel 'spool'" in res.output
    )  # the volts column has another name
    res = runner.invoke(
        app,
        [
            "identify",
            "valve",
            str(data / "sweep.csv"),
            "--output",
            "spool_volts",
            "--scale",
            "spool_volts",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 2 and "COL=FACTOR" in res.output
    assert not out.exists()
    assert not list(tmp_path.glob(".*tmp"))


def test_flow_writes_table_a3_1_layout(data, tmp_path):
    out, js, png = tmp_path / "flow.csv", tmp_path / "flow.json", tmp_path / "flow.png"
    res = runner.invoke(
        app,
        [
            "identify",
            "flow",
            str(data / "flow_80.csv"),
            str(data / "flow_40.csv"),
            "--config",
            str(SYSTEM),
            "--out",
            str(out),
            "--json",
            str(js),
            "--plot",
            str(png),
        ],
    )
    assert res.exit_code == 0, res.output
    header = out.read_text().splitlines()[0]
    assert header == "spool,flow,extrapolated,samples,flow_80,flow_40"
    curve = read_flow_table(out)
    truth = FlowCurve.thesis_table_4_2()
    ok = ~curve.extrapolated & (np.abs(curve.spool) > 0)
    np.testing.assert_allclose(curve.flow[ok], truth.flow[ok], rtol=0.015)
    summary = json.loads(js.read_text())
    assert summary["spec_flow_gain"] == pytest.approx(616 * math.sqrt(2.65))
    assert "initial flow gain" in res.output


def test_flow_needs_area_and_leaves_no_file_on_error(data, tmp_path):
    out = tmp_path / "flow.csv"
    res = runner.invoke(app, ["identify", "flow", str(data / "flow_40.csv"), "--out", str(out)])
    assert res.exit_code == 2 and "--area" in res.output
    # A run that covers too few points: error, and no flow table written.
    res = runner.invoke(
        app,
        [
            "identify",
            "flow",
            str(data / "flow_40.csv"),
            "--area",
            "12.73",
            "--min-samples",
            "500",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 2 and "too few control points" in res.output
    assert not out.exists()


def test_stiffness_bilinear_and_linear(data, tmp_path):
    out = tmp_path / "k.json"
    res = runner.invoke(
        app,
        [
            "identify",
            "stiffness",
            str(data / "static.csv"),
            "--bilinear",
            "--out",
            str(out),
            "--plot",
            str(tmp_path / "k.png"),
        ],
    )
    assert res.exit_code == 0, res.output
    r = json.loads(out.read_text())
    assert r["stiffness"] == pytest.approx(3.96, rel=1e-3)
    assert r["stiffness_2"] == pytest.approx(2.0, rel=1e-3)
    assert r["precompression"] == pytest.approx(1.0, rel=1e-3)
    assert set(r) >= {"stiffness", "stiffness_2", "precompression", "r_squared"}
    res = runner.invoke(
        app, ["identify", "stiffness", str(data / "static.csv"), "--out", str(out), "--force"]
    )
    assert res.exit_code == 0
    assert json.loads(out.read_text())["stiffness_2"] is None
    res = runner.invoke(
        app, ["identify", "stiffness", str(data / "static.csv"), "--force-column", "load"]
    )
    assert res.exit_code == 2 and "no column 'load'" in res.output


def test_damping_with_weight_and_stiffness(data, tmp_path):
    out, png = tmp_path / "d.json", tmp_path / "d.png"
    res = runner.invoke(
        app,
        [
            "identify",
            "damping",
            str(data / "free.csv"),
            "--weight",
            "15.5",
            "--stiffness",
            "3.96",
            "--out",
            str(out),
            "--plot",
            str(png),
        ],
    )
    assert res.exit_code == 0, res.output
    r = json.loads(out.read_text())
    zeta = 0.024 / (2 * math.sqrt(3.96 * 15.5 / 386.1))
    assert r["damping_ratio"] == pytest.approx(zeta, rel=0.02)
    assert r["friction"] < 1e-3
    assert set(r) >= {
        "damping_ratio",
        "damping_coefficient",
        "friction",
        "mass",
        "natural_frequency_hz",
        "rms_error",
        "confidence_95",
    }
    assert png.exists()
    res = runner.invoke(app, ["identify", "damping", str(data / "free.csv"), "--weight", "15.5"])
    assert res.exit_code == 2 and "--stiffness" in res.output
    res = runner.invoke(
        app,
        [
            "identify",
            "damping",
            str(data / "free.csv"),
            "--config",
            str(SYSTEM),
            "--response",
            "velocity",
        ],
    )
    assert res.exit_code == 2 and "no channel 'velocity'" in res.output


def test_store_records_each_step(data, tmp_path):
    pytest.importorskip("eftcli.store")
    h5py = pytest.importorskip("h5py")
    store = tmp_path / "campaign.h5"
    cmds = [
        ["identify", "stiffness", str(data / "static.csv")],
        ["identify", "stiffness", str(data / "static.csv"), "--bilinear"],
        ["identify", "damping", str(data / "free.csv"), "--config", str(SYSTEM)],
        [
            "identify",
            "flow",
            str(data / "flow_80.csv"),
            "--area",
            "12.73",
            "--out",
            str(tmp_path / "f.csv"),
        ],
    ]
    for cmd in cmds:
        res = runner.invoke(app, [*cmd, "--store", str(store)])
        assert res.exit_code == 0, res.output
    with h5py.File(store, "r") as fh:
        steps = fh["steps/identify"]
        assert set(steps) == {"stiffness", "damping", "flow"}
        assert (
            len([k for k in steps["stiffness"] if k.startswith("v")]) == 2
        )  # a re-run adds a version


def test_flow_table_has_q0_zero_unless_kept_and_store_holds_booleans(data, tmp_path):
    pytest.importorskip("eftcli.store")
    from eftcli.store import list_versions

    rng = np.random.default_rng(3)
    runs = []
    for name in ("flow_80", "flow_40"):  # the fixture's runs with a little noise
        text = (data / f"{name}.csv").read_text().splitlines()
        rows = np.array([[float(v) for v in line.split(",")] for line in text[1:]])
        rows[:, 1:] += 2e-4 * rng.standard_normal((rows.shape[0], 2)) * np.abs(rows[:, 1:]).max(0)
        runs.append(
            _csv(tmp_path / f"{name}.csv", dict(zip(text[0].split(","), rows.T, strict=True)))
        )
    out, kept, store = tmp_path / "flow.csv", tmp_path / "kept.csv", tmp_path / "c.h5"
    args = ["identify", "flow", *map(str, runs), "--area", "12.73", "--store", str(store)]
    res = runner.invoke(app, [*args, "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "measured flow at spool 0" in res.output
    row0 = out.read_text().splitlines()[1 + 10].split(",")
    assert row0[0] == "0.0" and float(row0[1]) == 0.0
    run_values = [float(v) for v in row0[4:]]
    assert any(v != 0.0 for v in run_values)  # the runs' own values are kept in their columns
    curve = read_flow_table(out)
    assert float(curve.spool_for(0.0)) == 0.0
    res = runner.invoke(app, [*args, "--out", str(kept), "--keep-null-flow"])
    assert res.exit_code == 0, res.output
    assert read_flow_table(kept).flow[10] == pytest.approx(np.mean(run_values), abs=1e-4)
    v = list_versions(store, full=True)[0]
    table = v.tables["flow_curve"]
    assert table["extrapolated"].dtype == bool
    np.testing.assert_array_equal(table["extrapolated"], curve.extrapolated)
    assert v.result["null_flow_kept"] is False
    assert v.result["null_flow"] == pytest.approx(np.mean(run_values), abs=1e-4)


@pytest.fixture(scope="module")
def beyond_precompression(tmp_path_factory):
    synth = pytest.importorskip("eftcli.simulate.synth")
    from eftcli.config import load_system

    s = synth.free_vibration(load_system(SYSTEM), offset=2.0, duration=8.0, noise=0.002, seed=7)
    path = tmp_path_factory.mktemp("fv") / "free_2in.csv"
    synth.write_synth_csv(s, path)
    return path, s.truth


def test_damping_spring_options_beyond_the_precompression(beyond_precompression, tmp_path):
    path, truth = beyond_precompression
    base = ["identify", "damping", str(path), "--weight", "15.5", "--stiffness", "3.96"]
    out = tmp_path / "d.json"
    res = runner.invoke(
        app, [*base, "--stiffness-2", "2.0", "--precompression", "1.0", "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    assert "spring: precompressed" in res.output and "warning" not in res.output
    r = json.loads(out.read_text())
    assert r["spring"] == "precompressed" and r["breakpoint"] == 1.0 and r["stiffness_2"] == 2.0
    assert r["damping_ratio"] == pytest.approx(truth["damping_ratio"], rel=0.10)
    assert r["friction"] == pytest.approx(truth["friction"], rel=0.25)
    # The file's spring with the stiffness given on the command line.
    res = runner.invoke(
        app, ["identify", "damping", str(path), "--config", str(SYSTEM), "--stiffness", "3.96"]
    )
    assert res.exit_code == 0, res.output
    assert "precompression 1 in" in res.output and "warning" not in res.output
    # Without a spring model: a linear fit, and a warning that it does not follow the record.
    res = runner.invoke(app, base)
    assert res.exit_code == 0, res.output
    assert "spring: linear" in res.output and "warning: the RMS residual" in res.output
    for extra, message in (
        (["--stiffness-2", "2.0"], "--stiffness-2 needs the breakpoint"),
        (["--precompression", "1.0"], "needs the second stiffness"),
        (["--precompression", "0", "--stiffness-2", "2"], "--precompression 0.0: must be positive"),
    ):
        res = runner.invoke(app, [*base, *extra, "--out", str(tmp_path / "x.json")])
        assert res.exit_code == 2 and message in res.output, res.output
        assert not (tmp_path / "x.json").exists()


def test_drop_nan_summary_says_how_many_rows(data, tmp_path):
    lines = (data / "free.csv").read_text().splitlines()
    lines[1] = lines[1].split(",")[0] + ","  # first sample missing
    lines[-1] = lines[-1].split(",")[0] + ","
    lines[-2] = lines[-2].split(",")[0] + ","
    p = tmp_path / "free_nan.csv"
    p.write_text("\n".join(lines) + "\n")
    base = ["identify", "damping", str(p), "--weight", "15.5", "--stiffness", "3.96"]
    res = runner.invoke(app, base)
    assert res.exit_code == 2 and "line 2, column 'displacement': missing value" in res.output
    res = runner.invoke(app, [*base, "--drop-nan"])
    assert res.exit_code == 0, res.output
    assert "dropped 3 incomplete row(s) of 2001: 1 at the start (line 2), 2 at the end" in (
        " ".join(res.output.split())
    )


def test_unit_in_the_header_must_match_or_be_scaled(data, tmp_path):
    text = (data / "flow_80.csv").read_text().splitlines()
    mm = tmp_path / "flow_mm.csv"
    rows = [line.split(",") for line in text[1:]]
    mm.write_text(
        "time [s],displacement [mm],spool\n"
        + "".join(f"{t},{float(d) * 25.4:.9g},{x}\n" for t, d, x in rows)
    )
    out = tmp_path / "flow.csv"
    base = ["identify", "flow", str(mm), "--area", "12.73", "--out", str(out)]
    res = runner.invoke(app, base)
    assert res.exit_code == 2
    assert "column 'displacement' is recorded in 'mm'" in " ".join(res.output.split())
    assert not out.exists()
    res = runner.invoke(app, [*base, "--scale", f"displacement={1 / 25.4!r}"])
    assert res.exit_code == 0, res.output
    truth = FlowCurve.thesis_table_4_2()
    curve = read_flow_table(out)
    ok = ~curve.extrapolated & (np.abs(curve.spool) > 0)
    np.testing.assert_allclose(curve.flow[ok], truth.flow[ok], rtol=0.015)
    res = runner.invoke(
        app,
        ["identify", "damping", str(data / "free.csv"), "--weight", "15.5", "--stiffness", "3.96"]
        + ["--response", "acceleration"],
    )
    assert res.exit_code == 2 and "--response 'acceleration'" in res.output


def test_damping_takes_the_spring_identified_by_the_static_test(
    data, beyond_precompression, tmp_path
):
    path, truth = beyond_precompression
    st = tmp_path / "stiffness.json"
    res = runner.invoke(
        app, ["identify", "stiffness", str(data / "static.csv"), "--bilinear", "--out", str(st)]
    )
    assert res.exit_code == 0, res.output
    out = tmp_path / "d.json"
    base = ["identify", "damping", str(path), "--weight", "15.5", "--out", str(out)]
    res = runner.invoke(app, [*base, "--stiffness-from", str(st)])
    assert res.exit_code == 0, res.output
    r = json.loads(out.read_text())
    static = json.loads(st.read_text())
    assert r["spring"] == "precompressed"
    assert (r["stiffness"], r["stiffness_2"], r["breakpoint"]) == pytest.approx(
        (static["stiffness"], static["stiffness_2"], static["precompression"])
    )
    assert r["damping_ratio"] == pytest.approx(truth["damping_ratio"], rel=0.10)
    bad = tmp_path / "bad.json"
    bad.write_text('{"stiffness": -1}')
    res = runner.invoke(app, [*base, "--stiffness-from", str(bad), "--force"])
    assert res.exit_code == 2 and "'stiffness' must be a positive number" in res.output
    res = runner.invoke(app, [*base, "--stiffness-from", str(tmp_path / "none.json"), "--force"])
    assert res.exit_code == 2 and "none.json" in res.output
