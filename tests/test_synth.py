"""Synthetic identification experiments (eftcli.simulate.synth): the recorded data carry the
truth they were made with, within the noise."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from eftcli.cli.main import app
from eftcli.config import from_dict, load_system
from eftcli.errors import OptionError, OutputExistsError
from eftcli.flowtable import FlowCurve
from eftcli.simulate import synth

SYSTEM = Path(__file__).resolve().parents[1] / "pipelines" / "sdof-cart" / "system.toml"


@pytest.fixture(scope="module")
def cfg():
    return load_system(SYSTEM)


def _transfer(x: np.ndarray, y: np.ndarray, dt: float, f: np.ndarray) -> np.ndarray:
    """Frequency response y/x at frequencies f from the FFTs (Appendix 3)."""
    fx, fy = np.fft.rfft(x), np.fft.rfft(y)
    freq = np.fft.rfftfreq(x.size, dt)
    idx = np.searchsorted(freq, f)
    return fy[idx] / fx[idx]


def test_valve_sweep_gain_and_delay(cfg):
    sr = synth.valve_sweep(cfg, f_max=20.0, duration=20.0, noise=0.01, seed=2)
    assert list(sr.run.channels) == ["valve_command", "spool"]
    truth = sr.truth
    assert truth["valve_gain"] == pytest.approx(0.1, rel=0.01)  # Eq. 4.5
    assert truth["delay"] == pytest.approx(0.0052, abs=1e-4)  # Eq. 4.6: 5.2 ms
    assert truth["natural_frequency"] == pytest.approx(59.0, abs=0.5)  # Section 4.2.3
    v, x = sr.run.channels["valve_command"], sr.run.channels["spool"]
    f = np.linspace(1.0, 8.0, 15)
    h = _transfer(v, x, sr.run.dt, f)
    assert np.median(np.abs(h)) == pytest.approx(truth["valve_gain"], rel=0.03)
    delay = -np.polyfit(2 * np.pi * f, np.unwrap(np.angle(h)), 1)[0]
    assert delay == pytest.approx(truth["delay"], rel=0.1)
    assert np.std(
        x - synth.valve_sweep(cfg, f_max=20.0, duration=20.0).run.channels["spool"]
    ) == pytest.approx(truth["noise_rms"]["spool"], rel=0.1)


def test_flow_run_recovers_the_flow_curve(cfg):
    curve = FlowCurve.thesis_table_4_2()
    sr = synth.flow_run(cfg, curve, amplitude=3.0, seed=1)
    a = cfg.require("actuator.area")
    f = sr.truth["frequency"]
    # Eq. A3.6: |G_eu| = 0.9 at the chosen frequency
    g = (
        cfg.require("controller.displacement_conversion")
        * cfg.require("controller.p_gain")
        * cfg.require("servovalve.gain")
        * curve.initial_gain()
    )
    w = 2 * np.pi * f
    assert a * w / math.hypot(a * w, g) == pytest.approx(0.9, rel=1e-9)
    x, xv = sr.run.channels["displacement"], sr.run.channels["spool"]
    q = a * np.gradient(x, sr.run.dt)  # central differences (Section 4.2.5)
    ok = slice(10, -10)
    err = q[ok] - curve.flow_at(xv[ok])
    assert np.max(np.abs(err)) < 0.01 * np.max(np.abs(q))
    assert 0.3 < np.max(np.abs(xv)) < 0.8
    assert sr.truth["flow_curve"]["flow"] == curve.flow.tolist()


def test_free_vibration_period_and_decay(cfg):
    sr = synth.free_vibration(cfg, offset=-0.69, duration=10.0)
    x = sr.run.channels["displacement"]
    assert x[0] == pytest.approx(-0.69)
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0)) * sr.run.dt
    period = np.median(np.diff(up[:6]))
    zeta = sr.truth["damping_ratio"]
    fd = sr.truth["natural_frequency"] * math.sqrt(1 - zeta**2)
    assert period == pytest.approx(1 / fd, rel=0.01)
    from scipy.signal import find_peaks

    pk = find_peaks(-x)[0][:4]
    ratio = x[pk[1:]] / x[pk[:-1]]
    assert np.all(ratio < math.exp(-2 * math.pi * zeta) + 0.01)  # viscous + friction decay


def test_static_load_slopes(cfg):
    sr = synth.static_load(cfg, noise=0.0)
    assert not sr.with_time
    x, f = sr.run.channels["displacement"], sr.run.channels["force"]
    inner = np.abs(x) < 0.9
    outer = x > 1.1
    assert np.polyfit(x[inner], f[inner], 1)[0] == pytest.approx(3.96, rel=1e-9)
    assert np.polyfit(x[outer], f[outer], 1)[0] == pytest.approx(2.0, rel=1e-9)
    assert np.polyfit(x[inner], f[inner], 1)[1] == pytest.approx(sr.truth["friction"], abs=1e-9)
    noisy = synth.static_load(cfg, noise=0.01, seed=3)
    assert np.std(noisy.run.channels["force"] - f) == pytest.approx(
        noisy.truth["noise_rms"]["force"], rel=0.3
    )


def test_static_load_hysteretic_loop(cfg):
    v = {t: dict(x) for t, x in cfg.values.items()}
    v["structure"].pop("precompression")
    v["structure"]["yield_displacement"] = 0.5
    sr = synth.static_load(from_dict(v), max_displacement=2.0)
    f = sr.run.channels["force"]
    k, k2, xy = 3.96, 2.0, 0.5
    # coming from -2 in on the lower yield line, the spring unloads elastically over 2 x_y
    assert f[0] == pytest.approx(-k2 * 2.0 - (k - k2) * xy + sr.truth["friction"])
    assert f[-1] == pytest.approx(k2 * 2.0 + (k - k2) * xy + sr.truth["friction"])


def test_write_synth_csv_and_truth(cfg, tmp_path):
    sr = synth.free_vibration(cfg, offset=0.5, duration=1.0, noise=0.01, seed=7)
    out = tmp_path / "fv.csv"
    csv_path, truth = synth.write_synth_csv(sr, out)
    assert truth == tmp_path / "fv.truth.json"
    lines = csv_path.read_text().splitlines()
    assert lines[0] == "time,displacement,velocity"
    assert len(lines) == sr.run.npts + 1
    data = json.loads(truth.read_text())
    assert data["seed"] == 7 and data["units"]["stiffness"] == "kip/in"
    with pytest.raises(OutputExistsError):
        synth.write_synth_csv(sr, out)
    st = synth.static_load(cfg)
    p2 = tmp_path / "st.csv"
    synth.write_synth_csv(st, p2)
    assert p2.read_text().splitlines()[0] == "displacement,force"
    with pytest.raises(OptionError):
        synth.free_vibration(cfg, offset=0.0)


runner = CliRunner()


@pytest.mark.parametrize(
    "args, header",
    [
        (["valve-sweep", "--duration", "2", "--f-max", "5"], "time,valve_command,spool"),
        (["flow-run", "--amplitude", "3", "--cycles", "2"], "time,displacement,spool"),
        (["free-vibration", "--offset", "-0.69", "--duration", "2"], "time,displacement,velocity"),
        (["static-load"], "displacement,force"),
    ],
)
def test_cli_synth(tmp_path, args, header):
    out = tmp_path / "s.csv"
    res = runner.invoke(
        app,
        ["synth", *args, "-c", str(SYSTEM), "--out", str(out), "--noise", "0.01", "--seed", "3"],
    )
    assert res.exit_code == 0, res.output
    assert out.read_text().splitlines()[0] == header
    assert (tmp_path / "s.truth.json").exists()
    res = runner.invoke(app, ["synth", *args, "-c", str(SYSTEM), "--out", str(out)])
    assert res.exit_code == 2 and "--force" in res.output


def test_cli_synth_bad_flow_table(tmp_path):
    flow = tmp_path / "f.csv"
    flow.write_text("spool,flow\n-1,-5\n0,0\n0.5,7\n0.7,6\n1,9\n")
    out = tmp_path / "s.csv"
    res = runner.invoke(
        app,
        [
            "synth",
            "flow-run",
            "-c",
            str(SYSTEM),
            "--flow",
            str(flow),
            "--amplitude",
            "2",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 2 and "not strictly increasing" in res.output
    assert not out.exists() and not (tmp_path / "s.truth.json").exists()


def test_valve_sweep_beyond_nyquist_is_refused(cfg, tmp_path):
    """Found in acceptance: --f-max 400 --rate 500 wrote an aliased sweep without a word."""
    with pytest.raises(OptionError, match="--f-max"):
        synth.valve_sweep(cfg, f_max=400.0, rate=500.0, duration=2.0)
    out = tmp_path / "v.csv"
    args = ["synth", "valve-sweep", "-c", str(SYSTEM), "--out", str(out), "--f-max", "300"]
    res = runner.invoke(app, [*args, "--rate", "500", "--duration", "2"])
    assert res.exit_code == 2 and res.output.startswith("error:") and not out.exists()


def test_flow_run_beyond_the_stroke_is_refused(cfg):
    """Found in acceptance: --amplitude 30 ran on the 10-in-stroke actuator (+-5 in)."""
    with pytest.raises(OptionError, match="half stroke"):
        synth.flow_run(cfg, None, amplitude=5.5)
    assert synth.flow_run(cfg, None, amplitude=4.5, cycles=1).run.npts > 10


def test_flow_run_sampled_too_slowly_is_refused(cfg):
    """Found in acceptance: --rate 5 for the ~3-Hz run of Eq. A3.6 wrote an aliased record."""
    with pytest.raises(OptionError, match="--rate"):
        synth.flow_run(cfg, None, amplitude=3.0, rate=5.0)
