"""Evaluation of a recorded test (eftcli.posttest.tracking): on a test that is the
simulator's own output it reproduces ``eft simulate``'s numbers; sensor noise of 1 % moves
the ratio near f_n by less than 0.01; the verdict and the tail after the command."""

from __future__ import annotations

import json

import numpy as np
import posttest_cases as pc
import pytest

from eftcli.posttest.recorded import TestSettings as Settings
from eftcli.posttest.recorded import import_test
from eftcli.posttest.tracking import evaluate_test


@pytest.fixture(scope="module")
def sim_test(tmp_path_factory):
    """``eft simulate --csv`` of the 0.5-kip sweep, nonlinear compensation (a correct set-up)."""
    from eftcli.simulate import simulate
    from eftcli.simulate.io import write_csv
    from eftcli.simulate.results import summarize

    folder = tmp_path_factory.mktemp("tracking")
    cmd = pc.write_sweep(folder / "sweep.txt")
    res = simulate(pc.cfg(), cmd, flow=pc.flow(), compensation="nonlinear")
    path = folder / "sim.csv"
    write_csv(path, res)
    return path, cmd, res, summarize(pc.cfg(), res, cmd)


def test_reproduces_the_simulators_numbers(sim_test):
    path, cmd, res, summ = sim_test
    rec = import_test(path, cmd, pc.cfg(), settings=Settings())
    ev = evaluate_test(rec, pc.cfg(), flow=pc.flow())
    assert ev.lag_s == pytest.approx(0.0, abs=1e-6)
    assert ev.rms_tracking_error == pytest.approx(summ.rms_tracking_error, rel=1e-3)
    assert ev.peak_tracking_error == pytest.approx(summ.peak_tracking_error, rel=1e-3)
    assert ev.ratio_fn == pytest.approx(summ.fourier_ratio_fn, rel=1e-4)
    assert ev.ratio_low == pytest.approx(summ.fourier_ratio_low, rel=1e-4)
    assert ev.peak_displacement_expected == pytest.approx(
        summ.expected.peak_displacement_expected, rel=1e-6
    )
    assert ev.peak_displacement_simulated == pytest.approx(
        summ.expected.peak_displacement_simulated, rel=1e-6
    )
    assert ev.peak_displacement_measured == pytest.approx(
        summ.expected.peak_displacement_simulated, rel=1e-3
    )
    assert ev.ratio_fn_simulated == pytest.approx(summ.fourier_ratio_fn, rel=1e-6)
    # Eq. 5.4: the low-frequency ratio is 1 - RF of the model
    assert ev.ratio_low == pytest.approx(ev.ratio_low_expected, abs=0.005)
    assert ev.verdict == "pass"
    d = ev.to_dict()
    for key in (
        "lag_s",
        "rms_tracking_error",
        "peak_tracking_error",
        "ratio_fn",
        "ratio_low",
        "peak_displacement_measured",
        "peak_displacement_expected",
        "peak_displacement_simulated",
    ):
        assert isinstance(d[key], float)
    json.dumps(d, allow_nan=False)


def test_noise_moves_the_ratio_near_fn_by_less_than_0_01(tmp_path):
    from eftcli.posttest.synth import shakedown_test
    from eftcli.simulate.synth import write_synth_csv

    cmd = pc.write_sweep(tmp_path / "sweep.txt")
    values = {}
    for noise in (0.0, 0.01):
        sr = shakedown_test(pc.cfg(), cmd, flow=pc.flow(), noise=noise, seed=11)
        path = tmp_path / f"n{noise}.csv"
        write_synth_csv(sr, path, overwrite=True)
        rec = import_test(path, cmd, pc.cfg())
        values[noise] = evaluate_test(rec, pc.cfg(), flow=pc.flow(), simulate_test=False)
    assert values[0.01].ratio_fn == pytest.approx(values[0.0].ratio_fn, abs=0.01)
    assert values[0.01].rms_tracking_error > values[0.0].rms_tracking_error  # the noise is there


def test_verdict_and_tail(tmp_path):
    case = pc.ours("flow_2pct_high", tmp_path)
    from eftcli.flowtable import read_flow_table
    from eftcli.force_commands import read_command

    rec = import_test(case.csv, read_command(case.command), pc.cfg())
    ev = evaluate_test(rec, pc.cfg(), flow=read_flow_table(case.flow))
    by = {c.name: c for c in ev.checks}
    assert not by["force/command ratio near f_n"].ok and ev.verdict == "fail"
    assert ev.ratio_fn < 0.9 and ev.min_ratio_frequency == pytest.approx(1.55, abs=0.15)
    # the record has 2 s after the command: the structure's oscillation dies down
    assert ev.tail.duration == pytest.approx(2.0, abs=0.01)
    assert ev.tail.decays is True
    assert ev.tail.frequency == pytest.approx(1.58, abs=0.3)
    assert ev.saturated_samples == 0 and ev.spool_above_limit is False


def test_limits_from_the_system_file(sim_test):
    from eftcli.posttest.model import with_values

    path, cmd, _, _ = sim_test
    strict = with_values(pc.cfg(), {"evaluation.ratio_fn_min": 0.999})
    rec = import_test(path, cmd, strict)
    ev = evaluate_test(rec, strict, flow=pc.flow(), simulate_test=False)
    assert ev.verdict == "fail" and ev.checks[0].low == 0.999
    assert ev.peak_displacement_simulated is None and ev.notes == ("simulation not requested",)


def test_phase_of_a_pure_delay():
    """The phase of the force against the command for a force that is the command 5 ms late."""
    from eftcli.posttest.spectra import phase_in_band

    dt = 0.002
    t = np.arange(0, 32, dt)
    u = np.sin(np.pi * (10 / 32) * t**2)
    f = np.sin(np.pi * (10 / 32) * (t - 0.005) ** 2)
    ph = phase_in_band(f, u, dt, 1.4, 1.6)
    assert ph == pytest.approx(-360 * 1.5 * 0.005, abs=0.3)  # -2.7 degrees at 1.5 Hz
