"""The simulator (eftcli.simulate): model pieces, step control, parallel sweeps, files and CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from eftcli.cli.main import app
from eftcli.config import from_dict, load_system
from eftcli.data import Trace
from eftcli.errors import ConvergenceError, MissingKeyError, OptionError
from eftcli.flowtable import FlowCurve
from eftcli.force_commands import make_sweep, write_command
from eftcli.simulate import SensorNoise, simulate, simulate_many
from eftcli.simulate.model import PlantParams

ROOT = Path(__file__).resolve().parents[1]
SYSTEM = ROOT / "pipelines" / "sdof-cart" / "system.toml"


@pytest.fixture(scope="module")
def cfg():
    return load_system(SYSTEM)


@pytest.fixture(scope="module")
def sweep():
    return make_sweep(0.5, 10.0, 4.0, 0.002).trace


def _values(cfg) -> dict:
    return {t: dict(v) for t, v in cfg.values.items()}


def test_channels_and_units(cfg, sweep):
    r = simulate(cfg, sweep)
    assert set(r.run.channels) >= {
        "command",
        "force",
        "displacement",
        "velocity",
        "acceleration",
        "spool",
        "load_pressure",
        "compensation",
    }
    assert r.run.units["force"] == "kip" and r.run.units["load_pressure"] == "ksi"
    assert r.run.dt == pytest.approx(sweep.dt)
    np.testing.assert_allclose(r.run.channels["command"], sweep.samples, atol=1e-12)


def test_held_force_has_the_dc_tracking_error_of_eq_5_4(cfg):
    """A force command held at 1 kip: the flow through the valve only replaces the leakage,
    K_v x_v sqrt(1 - P_L/P_s) = C_l P_L (Eqs. 3.24, 3.37), so the force settles at
    G s / (C_l + G s) of the command, with G = A K_v C_F K_s G_p (Eq. 5.4) and the
    pressure-drop factor s = sqrt(1 - F/(A P_s)) solved here by a fixed point."""
    dt = 0.002
    t = np.arange(0.0, 8.0 + dt / 2, dt)
    ramp = 0.5 * (1 - np.cos(np.pi * t / 2))
    u = np.where(t < 2, ramp, np.where(t < 6, 1.0, 0.5 * (1 + np.cos(np.pi * (t - 6) / 2))))
    r = simulate(cfg, Trace(u, dt, "kip", name="force"))
    held = (r.run.times() > 4.5) & (r.run.times() < 5.5)
    force = r.run.channels["force"][held]
    area, p_s, c_l = 12.73, 2.65, 5.5  # Table 4.1
    g = area * (616.0 * math.sqrt(2.65)) * 0.25 * 0.1 * 0.8059  # A K_v C_F K_s G_p
    f = 1.0
    for _ in range(50):
        s = math.sqrt(1.0 - f / (area * p_s))
        f = g * s / (c_l + g * s)
    assert f == pytest.approx(0.97875, abs=5e-5)  # 2.1% below the command, as RF says
    assert float(np.mean(force)) == pytest.approx(f, rel=2e-5)
    assert float(np.ptp(force)) < 1e-4  # settled


@pytest.mark.parametrize("kind", ["precompressed", "hysteretic"])
def test_spring_matches_the_expected_response_model(cfg, kind):
    from eftcli.response import spring_force
    from eftcli.simulate import kernel

    v = _values(cfg)
    if kind == "hysteretic":
        v["structure"].pop("precompression")
        v["structure"]["yield_displacement"] = 0.8
    c = from_dict(v)
    rng = np.random.default_rng(3)
    path = np.cumsum(rng.normal(0, 0.15, 400))
    mine = kernel.spring_series(PlantParams.from_config(c).packed(), path)
    theirs = spring_force(c).series(path)
    np.testing.assert_allclose(mine, theirs, atol=1e-12)
    assert np.ptp(mine) > 0


def test_free_vibration_matches_newmark_with_friction(cfg):
    """Structure alone from an offset: RK4 kernel against eftcli.response (Eq. 3.38, Fig. 3.8)."""
    from eftcli.response import expected_response

    zero = Trace(np.zeros(4001), 0.005, "kip", name="force")
    r = simulate(cfg, zero, control="free", initial_displacement=-0.69)
    exp = expected_response(cfg, zero, initial_displacement=-0.69, substeps=10)
    x = r.run.channels["displacement"]
    assert np.max(np.abs(x - exp.displacement)) < 2e-3 * 0.69
    # friction stops the motion: the structure ends at rest within F_c/k of zero
    assert abs(r.run.channels["velocity"][-1]) < 1e-9
    assert (
        abs(x[-1]) <= cfg.require("structure.friction") / cfg.require("structure.stiffness") + 1e-9
    )


def test_hysteretic_free_vibration_matches_newmark(cfg):
    """Yielding spring (Chapter 8) released beyond yield: kernel against eftcli.response."""
    from eftcli.response import expected_response

    v = _values(cfg)
    v["structure"].pop("precompression")
    v["structure"]["yield_displacement"] = 0.4
    c = from_dict(v)
    zero = Trace(np.zeros(1001), 0.005, "kip", name="force")
    r = simulate(c, zero, control="free", initial_displacement=1.5)
    exp = expected_response(c, zero, initial_displacement=1.5, substeps=10)
    x = r.run.channels["displacement"]
    assert np.max(np.abs(x - exp.displacement)) < 2e-3 * 1.5
    elastic = simulate(cfg, zero, control="free", initial_displacement=1.5).run.channels[
        "displacement"
    ]
    assert np.max(np.abs(x - elastic)) > 0.3  # the yielding changed the response


def test_step_halving_check_passes_and_reports(cfg, sweep):
    r = simulate(
        cfg, sweep, compensation="nonlinear", flow=FlowCurve.thesis_table_4_2(), check_step=True
    )
    assert r.convergence is not None
    assert r.convergence.relative_change < 1e-3
    assert r.convergence.peak_force > 0.3


def test_too_large_step_is_refused(cfg, sweep):
    v = _values(cfg)
    v["compensation"]["sample_period"] = 0.01
    coarse = from_dict(v)
    with pytest.raises(ConvergenceError, match="too large"):
        simulate(coarse, sweep, step=0.01)
    with pytest.raises(OptionError, match="divide"):
        simulate(cfg, sweep, step=0.0003)


def test_unconverged_step_fails_the_halving_check(cfg):
    v = _values(cfg)
    v["compensation"]["sample_period"] = 0.003
    coarse = from_dict(v)
    cmd = make_sweep(0.5, 10.0, 3.0, 0.003).trace
    with pytest.raises(ConvergenceError, match="not converged"):
        simulate(coarse, cmd, step=0.003, check_step=True)
    # the default step (from the fastest mode) passes the same check
    assert simulate(coarse, cmd, check_step=True).convergence.relative_change < 1e-3


def test_missing_key_names_it(cfg, sweep):
    v = _values(cfg)
    v["servovalve"].pop("pilot_time_constant")
    c = from_dict(v)
    with pytest.raises(MissingKeyError, match="pilot_time_constant"):
        simulate(c, sweep)
    # the first-order valve model does not need it
    r = simulate(c, sweep, valve_model="first-order")
    assert r.settings.valve_model == "first-order"


def test_valve_models_agree_at_low_frequency(cfg):
    slow = make_sweep(0.5, 1.0, 4.0, 0.002).trace
    f2 = simulate(cfg, slow).run.channels["force"]
    for model in ("first-order", "gain"):
        f = simulate(cfg, slow, valve_model=model).run.channels["force"]
        assert np.max(np.abs(f - f2)) < 0.02 * 0.5


def test_noise_is_seeded(cfg, sweep):
    n = SensorNoise(force=0.005, displacement=0.001)
    a = simulate(cfg, sweep, compensation="linear", noise=n, seed=4)
    b = simulate(cfg, sweep, compensation="linear", noise=n, seed=4)
    c = simulate(cfg, sweep, compensation="linear", noise=n, seed=5)
    clean = simulate(cfg, sweep, compensation="linear")
    np.testing.assert_array_equal(a.run.channels["force"], b.run.channels["force"])
    assert not np.array_equal(a.run.channels["force"], c.run.channels["force"])
    # the linear DSP does not read the load cell: the force noise is measurement noise only
    resid = a.run.channels["force"] - clean.run.channels["force"]
    assert 0.0045 < np.std(resid) < 0.0055
    # velocity-transducer noise enters the DSP and so the applied force itself
    v = simulate(cfg, sweep, compensation="linear", noise=SensorNoise(velocity=0.05), seed=4)
    assert np.std(v.run.channels["force"] - clean.run.channels["force"]) > 0.005
    with pytest.raises(OptionError):
        SensorNoise(force=-1.0)


def test_constant_leakage_lowers_the_force(cfg):
    """Section 7.1.1: a constant leakage puts the force below the command at all frequencies."""
    cmd = make_sweep(0.5, 10.0, 4.0, 0.002).trace
    v = _values(cfg)
    v["actuator"]["constant_leakage"] = 2.0
    leaky = simulate(from_dict(v), cmd, compensation="nonlinear").run.channels["force"]
    tight = simulate(cfg, cmd, compensation="nonlinear").run.channels["force"]
    assert np.sqrt(np.mean(leaky**2)) < 0.97 * np.sqrt(np.mean(tight**2))


def test_simulate_many_matches_serial(cfg, sweep):
    levels = [0.9, 1.0]
    par = simulate_many(
        cfg, sweep, [{"level": lv} for lv in levels], workers=2, compensation="linear"
    )
    for lv, r in zip(levels, par, strict=True):
        ser = simulate(cfg, sweep, compensation="linear", level=lv)
        np.testing.assert_array_equal(r.run.channels["force"], ser.run.channels["force"])
        assert r.settings.level == lv
    assert not np.array_equal(par[0].run.channels["force"], par[1].run.channels["force"])
    # the runs came back from the workers as immutable as a run made here
    assert not par[0].run.channels["force"].flags.writeable


def test_integration_steps_counts_the_steps_a_run_takes(cfg, sweep):
    """The cost estimate that decides between worker processes and one process is the run's
    own step count (the DSP start-up included)."""
    from eftcli.simulate.core import PARALLEL_MIN_STEPS, integration_steps

    res = simulate(cfg, sweep, compensation="nonlinear", startup=1.0)
    nper = round((sweep.duration + 1.0) / res.settings.sample_period)
    steps = integration_steps(cfg, sweep, compensation="nonlinear", startup=1.0)
    assert steps == nper * res.settings.substeps
    assert integration_steps(cfg, sweep, check_step=True) == 3 * integration_steps(cfg, sweep)
    # two short runs are cheaper in this process than in workers: the default runs them here
    few = simulate_many(cfg, sweep, [{"level": 0.9}, {"level": 1.0}], compensation="linear")
    assert 2 * steps < PARALLEL_MIN_STEPS and len(few) == 2


def test_outputs_are_read_only_rows_without_copies(cfg, sweep):
    """The channels are the kernel's output rows, read-only (the run owns them)."""
    res = simulate(cfg, sweep, compensation="nonlinear", command_gain=1.02)
    ch = res.run.channels
    force = ch["force"]
    assert not force.flags.writeable and force.flags.c_contiguous
    with pytest.raises(ValueError):
        force[0] = 1.0
    assert force.base is not None and force.base is ch["displacement"].base  # one buffer
    assert not force.base.flags.writeable
    want = np.interp(res.run.times(), sweep.times(), sweep.samples)
    np.testing.assert_allclose(ch["command"], want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))


# -- CLI -------------------------------------------------------------------------------------
runner = CliRunner()


@pytest.fixture()
def command_file(tmp_path):
    p = tmp_path / "sweep.txt"
    write_command(p, make_sweep(0.5, 10.0, 2.0, 0.002).trace, "test sweep")
    return p


def test_cli_simulate_hdf5_and_csv(tmp_path, command_file):
    import h5py

    out = tmp_path / "r.h5"
    res = runner.invoke(
        app,
        [
            "simulate",
            str(command_file),
            "-c",
            str(SYSTEM),
            "--compensation",
            "nonlinear",
            "--out",
            str(out),
            "--plot",
            str(tmp_path / "f.png"),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "peak spool" in res.output and "fourier ratio fn" in res.output
    with h5py.File(out) as fh:
        assert fh["force"].attrs["units"] == "kip" and fh["time"].attrs["units"] == "s"
        assert fh["spool"].attrs["units"] == "fraction"
        assert fh["time"].shape == fh["compensation"].shape
    assert (tmp_path / "f.png").stat().st_size > 1000
    # existing output without --force: exit 2, file untouched
    before = out.read_bytes()
    res = runner.invoke(app, ["simulate", str(command_file), "-c", str(SYSTEM), "--out", str(out)])
    assert res.exit_code == 2 and "--force" in res.output
    assert out.read_bytes() == before
    csv = tmp_path / "r.csv"
    res = runner.invoke(
        app, ["simulate", str(command_file), "-c", str(SYSTEM), "--csv", "--out", str(csv)]
    )
    assert res.exit_code == 0, res.output
    lines = csv.read_text().splitlines()
    assert lines[0].startswith("# units: time s, command kip")
    assert lines[1].split(",")[:3] == ["time", "command", "force"]


def test_cli_simulate_level_sweep(tmp_path, command_file):
    import h5py

    out = tmp_path / "levels.h5"
    res = runner.invoke(
        app,
        [
            "simulate",
            str(command_file),
            "-c",
            str(SYSTEM),
            "--compensation",
            "linear",
            "--level",
            "0.9,1.0",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    with h5py.File(out) as fh:
        assert set(fh) == {"level_0.9", "level_1"}


def test_cli_simulate_bad_inputs_exit_2(tmp_path, command_file):
    bad_cmd = tmp_path / "bad.txt"
    bad_cmd.write_text("# note\nthree\n0.002\n")
    out = tmp_path / "x.h5"
    res = runner.invoke(app, ["simulate", str(bad_cmd), "-c", str(SYSTEM), "--out", str(out)])
    assert res.exit_code == 2 and res.output.startswith("error:")
    flow = tmp_path / "flow.csv"
    flow.write_text("spool,flow\n-1,-500\n-0.5,-300\n0,0\n0.5,-10\n1,500\n")
    res = runner.invoke(
        app,
        ["simulate", str(command_file), "-c", str(SYSTEM), "--flow", str(flow), "--out", str(out)],
    )
    assert res.exit_code == 2 and "ambiguous" in res.output
    res = runner.invoke(
        app,
        ["simulate", str(command_file), "-c", str(SYSTEM), "--step", "0.0003", "--out", str(out)],
    )
    assert res.exit_code == 2 and "step" in res.output
    assert not out.exists()
    assert not any(p.name.startswith(".x.h5") for p in tmp_path.iterdir())


def test_repeated_runs_are_identical(cfg):
    """A run leaves nothing behind that changes the next one (the compiled kernel keeps no
    state); the speed claims are measured by benchmarks/bench_simulate.py, not here."""
    cmd = make_sweep(0.5, 10.0, 4.0, 0.002).trace
    a = simulate(cfg, cmd, compensation="nonlinear")
    simulate(cfg, make_sweep(2.0, 5.0, 2.0, 0.002).trace, compensation="linear")
    b = simulate(cfg, cmd, compensation="nonlinear")
    for name in ("force", "displacement", "spool", "compensation"):
        assert np.array_equal(a.run.channels[name], b.run.channels[name]), name


# -- acceptance round: one kernel specialisation, steps, --store, --command-gain ------------------
def test_kernel_specialisations(cfg, sweep):
    """Force control of the structure (with or without compensation, any valve model) runs
    through one compiled (and cached) kernel, the other modes through one more: a new
    argument type would mean another 2-s compilation in the middle of a session."""
    from eftcli.simulate import kernel

    short = Trace(sweep.samples[:200], sweep.dt, "kip", name="force")
    simulate(cfg, short)
    simulate(cfg, short, compensation="nonlinear", flow=FlowCurve.thesis_table_4_2())
    simulate(cfg, short, valve_model="gain", compensation="linear", command_gain=1.02)
    forced = [s for s in kernel.simulate_kernel.signatures if str(s[-1]) == "none"]
    assert len(forced) == 1
    simulate(cfg, short, control="displacement", load="air", output_dt=0.001)
    simulate(cfg, short, control="valve", load="blocked")
    assert len(kernel.simulate_kernel.signatures) == 2
    for sig in kernel.simulate_kernel.signatures:
        assert not any(getattr(t, "readonly", False) for t in sig), sig


def test_command_gain_scales_the_force_not_the_recorded_command(cfg):
    cmd = make_sweep(1.0, 1.0, 4.0, 0.002).trace  # slow: tracking near the low-frequency RF
    base = simulate(cfg, cmd, compensation="linear")
    up = simulate(cfg, cmd, compensation="linear", command_gain=1.02)
    np.testing.assert_allclose(up.run.channels["command"], cmd.samples, atol=1e-12)
    ratio = np.max(np.abs(up.run.channels["force"])) / np.max(np.abs(base.run.channels["force"]))
    assert ratio == pytest.approx(1.02, abs=0.003)
    assert up.settings.command_gain == 1.02
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(OptionError, match="command-gain"):
            simulate(cfg, cmd, command_gain=bad)


def _step_command(tmp_path: Path, first: float, last: float) -> Path:
    t = np.arange(0, 1.0 + 1e-9, 0.002)
    s = 0.5 * np.sin(2 * np.pi * t)
    s[0], s[-1] = first, last
    p = tmp_path / "step.txt"
    lines = ["# step test", str(s.size), "0.002", *[""] * 7, *(f"{v:.6g}" for v in s)]
    p.write_text("\n".join(lines) + "\n")
    return p


@pytest.mark.parametrize(("first", "last", "word"), [(0.3, 0.0, "starts"), (0.0, -0.2, "ends")])
def test_cli_step_command_is_refused_unless_allowed(tmp_path, first, last, word):
    p = _step_command(tmp_path, first, last)
    out = tmp_path / "s.h5"
    res = runner.invoke(app, ["simulate", str(p), "-c", str(SYSTEM), "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert res.output.startswith("error:") and word in res.output and "--allow-step" in res.output
    assert "step.txt" in res.output and not out.exists()
    res = runner.invoke(
        app, ["simulate", str(p), "-c", str(SYSTEM), "--out", str(out), "--allow-step"]
    )
    assert res.exit_code == 0, res.output
    assert "warning:" in res.output and word in res.output
    import h5py

    with h5py.File(out) as fh:
        summary = json.loads(fh.attrs["summary"])
    assert summary["command_start"] == pytest.approx(first)
    assert summary["command_end"] == pytest.approx(last)
    assert word in summary["step_warning"]


def test_rehearse_refuses_a_step_in_the_library(cfg):
    from eftcli.simulate.results import rehearse

    s = np.array(make_sweep(0.5, 5.0, 1.0, 0.002).trace.samples)
    s[0] = 0.01
    with pytest.raises(OptionError, match="starts at 0.01 kip"):
        rehearse(cfg, Trace(s, 0.002, "kip", name="force"))
    assert not rehearse(cfg, make_sweep(0.5, 5.0, 1.0, 0.002).trace).summaries[0].step_warning


def test_cli_simulate_store_records_the_rehearsal(tmp_path, command_file):
    from eftcli.store import read_table, read_version

    store = tmp_path / "campaign.h5"
    args = ["simulate", str(command_file), "-c", str(SYSTEM), "--compensation", "linear"]
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "a.h5"), "--store", str(store)])
    assert res.exit_code == 0, res.output
    assert "recorded in" in res.output
    v = read_version(store, "rehearse/sweep")
    assert v.result["peak_spool"] > 0 and v.units["rms_tracking_error"] == "kip"
    assert v.result["settings"]["compensation"] == "linear"
    assert v.tables["channels"]["force"].size == v.tables["channels"]["time"].size > 100
    table = read_table(store, "rehearse/sweep/channels")
    assert table.units["force"] == "kip" and table.units["time"] == "s"
    # read back by attribute, with the channels for the report's figure
    from eftcli.simulate.results import SimulationSummary

    back = SimulationSummary.from_version(v)
    assert back.peak_spool == v.result["peak_spool"]
    assert back.expected.peak_displacement_expected == v.result["peak_displacement_expected"]
    assert back.to_dict() == {k: v.result[k] for k in back.to_dict()}
    time = v.tables["channels"]["time"]
    assert back.run.dt == pytest.approx(time[1] - time[0]) and back.run.npts == time.size
    assert np.array_equal(back.run.channels["force"], v.tables["channels"]["force"])
    # a store in a missing directory: refused before anything is written
    out = tmp_path / "b.h5"
    res = runner.invoke(app, [*args, "--out", str(out), "--store", str(tmp_path / "no" / "c.h5")])
    assert res.exit_code == 2 and "--store" in res.output and not out.exists()


def test_bad_gains_and_levels_without_compensation_are_refused(cfg, sweep, tmp_path):
    """Found in acceptance: --p-gain -1 (positive feedback) ran and wrote a result, and
    --level 0.9,1 with no compensation ran two identical simulations as a 'sweep'."""
    from eftcli.simulate.results import rehearse

    with pytest.raises(OptionError, match="--p-gain"):
        simulate(cfg, sweep, p_gain=-1.0)
    with pytest.raises(OptionError, match="--d-gain"):
        simulate(cfg, sweep, d_gain=-0.0002)
    with pytest.raises(OptionError, match="--level"):
        rehearse(cfg, sweep, levels=(0.9, 1.0))
    p = tmp_path / "sweep.txt"
    write_command(p, make_sweep(0.5, 10.0, 1.0, 0.002).trace, "test sweep")
    out = tmp_path / "o.h5"
    for extra in (["--p-gain", "-1"], ["--level", "0.9,1"]):
        res = runner.invoke(app, ["simulate", str(p), "-c", str(SYSTEM), "--out", str(out), *extra])
        assert res.exit_code == 2 and res.output.startswith("error:"), res.output
        assert extra[0] in res.output and not out.exists()


def test_repeated_levels_are_refused_without_a_traceback(tmp_path, command_file):
    """Found in acceptance: --level 0.9,0.90 ran both and died in h5py (same group twice)."""
    out = tmp_path / "o.h5"
    args = ["simulate", str(command_file), "-c", str(SYSTEM), "--compensation", "linear"]
    res = runner.invoke(app, [*args, "--level", "0.9,0.90", "--out", str(out)])
    assert res.exit_code == 2 and res.output.startswith("error:"), res.output
    assert "repeat" in res.output and not out.exists()


def test_rehearsal_warnings_name_each_concern():
    from eftcli.config import from_dict
    from eftcli.simulate.results import rehearsal_warnings

    cfg = from_dict({"actuator": {"stroke": 10.0}})
    calm = {
        "peak_spool": 0.3,
        "peak_displacement_simulated": 1.0,
        "peak_tracking_error": 0.05,
        "peak_command": 2.0,
    }
    assert rehearsal_warnings(cfg, calm, linear_flow=False) == []
    wild = {
        "peak_spool": 0.82,
        "peak_displacement_expected": 6.5,
        "peak_tracking_error": 6.7,
        "peak_command": 9.3,
    }
    text = " ".join(rehearsal_warnings(cfg, wild, linear_flow=True))
    for words in ("linear Q = K_v x_v", "60%", "half the 10 in stroke", "72% of the peak command"):
        assert words in text


# -- the DSP's start-up (Appendix 6): offset averaging with zero output, then compensation ----
def test_startup_holds_the_compensation_at_zero_then_removes_the_offsets(cfg, sweep):
    flow = FlowCurve.thesis_table_4_2()
    common = dict(flow=flow, compensation="nonlinear", startup=1.0)
    clean = simulate(cfg, sweep, **common)
    offsets = (0.05, 0.4, 0.02)  # kip, in/s, fraction: DSP input offsets (Section 6.4)
    biased = simulate(cfg, sweep, noise=SensorNoise(offsets=offsets), **common)
    t = clean.run.times()
    vc = biased.run.channels["compensation"]
    assert np.all(vc[t < 1.0] == 0.0)  # 0 V output while averaging
    np.testing.assert_allclose(clean.run.channels["command"][t < 1.0], 0.0)
    # after the averaging the offsets are removed: the biased run is the clean one
    np.testing.assert_allclose(
        vc, clean.run.channels["compensation"], atol=1e-9 * np.max(np.abs(vc))
    )
    assert clean.settings.startup == 1.0 and clean.dsp.startup_samples == 2000
    # without the start-up the velocity offset alone feeds a standing compensation voltage
    no_start = simulate(cfg, sweep, flow=flow, compensation="nonlinear")
    off = simulate(
        cfg, sweep, flow=flow, compensation="nonlinear", noise=SensorNoise(offsets=offsets)
    )
    diff = off.run.channels["compensation"] - no_start.run.channels["compensation"]
    assert np.max(np.abs(diff)) > 0.1  # V
    # the command is played after the start-up: the same response, 1 s later
    np.testing.assert_allclose(
        clean.run.channels["force"][t >= 1.0][: sweep.npts],
        no_start.run.channels["force"],
        atol=1e-6 * np.max(np.abs(no_start.run.channels["force"])),
    )


def test_startup_options_are_checked(cfg, sweep):
    with pytest.raises(OptionError, match="startup"):
        simulate(cfg, sweep, startup=0.0013)
    with pytest.raises(OptionError, match="force control"):
        simulate(cfg, sweep, startup=1.0, control="displacement", load="air")


def test_cli_simulate_rehearses_the_startup_and_takes_the_command_factor(tmp_path):
    p = tmp_path / "sweep.txt"
    write_command(p, make_sweep(0.5, 10.0, 1.0, 0.002).trace, "sweep")
    system = tmp_path / "s.toml"
    system.write_text(SYSTEM.read_text() + "\n")
    text = system.read_text().replace(
        "sample_period = 0.0005", "sample_period = 0.0005\ncommand_factor = 1.02"
    )
    system.write_text(text)
    out = tmp_path / "r.h5"
    args = ["simulate", str(p), "-c", str(system), "--compensation", "linear", "--out", str(out)]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "DSP start-up (no compensation)" in res.output and "command gain" in res.output
    import h5py

    with h5py.File(out) as fh:
        summary = json.loads(fh.attrs["summary"])
        assert fh["time"][-1] == pytest.approx(11.0)
    assert summary["startup"] == 10.0 and summary["startup_growth"] < 1e-3
    res = runner.invoke(app, [*args[:-2], "--startup", "0", "--out", str(tmp_path / "b.h5")])
    assert res.exit_code == 0 and "DSP start-up" not in res.output


def test_kernel_gives_the_plain_loop_of_the_same_equations(cfg):
    """The package's kernel and the benchmark's floor loop (one plain numba function of the
    same equations, benchmarks/floor_kernel.py) give the same force, to 1e-9 of its peak."""
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from floor_kernel import floor_inputs, floor_simulate

    cmd = make_sweep(2.0, 10.0, 4.0, 0.002).trace
    res = simulate(cfg, cmd, flow=FlowCurve.thesis_table_4_2(), compensation="nonlinear")
    out = np.zeros((9, res.run.npts))
    assert floor_simulate(*floor_inputs(res, cmd.samples, cmd.dt), out) == res.run.npts
    force = res.run.channels["force"]
    assert np.max(np.abs(out[1] - force)) <= 1e-9 * np.max(np.abs(force))
    np.testing.assert_allclose(out[2], res.run.channels["displacement"], rtol=0, atol=1e-12)
