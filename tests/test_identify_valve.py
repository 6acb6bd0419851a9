"""Servovalve dynamics from sinesweeps with a known truth (Section 4.2.1, Eq. A3.4, Eq. 4.6)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from eftcli.data import Run
from eftcli.errors import ConvergenceError, OptionError
from eftcli.identify.valve import fit_second_order, identify_valve, second_order

SYSTEM = Path(__file__).resolve().parents[1] / "pipelines" / "sdof-cart" / "system.toml"

try:
    from eftcli.simulate import synth
except ImportError:  # the simulator is optional for these tests
    synth = None

# Table 4.1 valve: K_s = 1/(K_3 x_vmax), omega_n^2 = K_3 K_vp/(tau A_v), T_d = A_v/(K_3 K_vp) (Eq. 3.43, 4.6)
K3, KVP, AV, TAU, XV = 90.91, 0.644, 0.3044, 0.0014, 0.11
GAIN = 1.0 / (K3 * XV)
WN = math.sqrt(K3 * KVP / (TAU * AV))
ZETA = 0.5 * AV / (K3 * KVP) * WN
DELAY_MS = 2 * ZETA / WN * 1e3


def sweep_run(duration=20.0, rate=1000.0, amplitude=2.0, f_max=100.0, noise=0.0, seed=0) -> Run:
    """Independent generator: scipy.signal.lsim of Eq. (3.43) under the Section 4.6 sweep."""
    from scipy import signal

    t = np.arange(int(duration * rate) + 1) / rate
    v = amplitude * np.sin(np.pi * (f_max / duration) * t**2)
    sys = signal.lti([KVP / XV], [TAU * AV, AV, K3 * KVP])
    _, x, _ = signal.lsim(sys, v, t)
    rng = np.random.default_rng(seed)
    x = x + noise * float(np.max(np.abs(x))) * rng.standard_normal(x.size)
    return Run(
        {"valve_command": v, "spool": x}, 1.0 / rate, {"valve_command": "V", "spool": "fraction"}
    )


def test_thesis_valve_parameters_follow_from_table_4_1():
    # Section 4.2.3: apparent natural frequency 59 Hz, 96.4 % damping, 5.2 ms delay.
    assert WN / (2 * math.pi) == pytest.approx(59.0, abs=0.5)
    assert ZETA == pytest.approx(0.964, abs=0.002)
    assert DELAY_MS == pytest.approx(5.2, abs=0.05)


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_recovers_lsim_sweep_within_targets(noise):
    r = identify_valve(sweep_run(noise=noise, seed=3))
    assert r.gain == pytest.approx(GAIN, rel=0.02)
    assert r.natural_frequency_hz == pytest.approx(WN / (2 * math.pi), rel=0.03)
    assert r.damping_ratio == pytest.approx(ZETA, rel=0.08)
    assert abs(r.delay_ms - DELAY_MS) < 0.3
    # The phase regression below 20 Hz sees the bend of the second-order phase: a little less.
    assert DELAY_MS - 0.4 < r.delay_regression_ms < DELAY_MS
    assert r.fit_rms_error < 0.05
    # Thesis-style values (90-degree point, Eq. 2.34) are close but cruder.
    assert r.thesis_natural_frequency_hz == pytest.approx(WN / (2 * math.pi), rel=0.03)
    assert r.thesis_damping_ratio == pytest.approx(ZETA, rel=0.1)
    d = r.to_dict()
    for key in (
        "gain",
        "natural_frequency_hz",
        "damping_ratio",
        "delay_ms",
        "delay_regression_ms",
        "fit_rms_error",
        "thesis_gain",
        "thesis_natural_frequency_hz",
        "thesis_damping_ratio",
        "thesis_delay_ms",
    ):
        assert key in d


@pytest.mark.skipif(synth is None, reason="eftcli.simulate.synth not available")
def test_recovers_simulator_sweep_with_noise():
    from eftcli.config import load_system

    s = synth.valve_sweep(load_system(SYSTEM), duration=20.0, noise=0.02, seed=5)
    r = identify_valve(s.run)
    t = s.truth
    assert r.gain == pytest.approx(t["valve_gain"], rel=0.02)
    assert r.natural_frequency_hz == pytest.approx(t["natural_frequency"], rel=0.03)
    assert r.damping_ratio == pytest.approx(t["damping_ratio"], rel=0.08)
    assert abs(r.delay_ms - t["delay"] * 1e3) < 0.3


def test_second_order_model_matches_its_closed_form():
    # Eq. (2.30): |H(f_n)| = K / (2 zeta) and the phase is -90 degrees at f_n.
    at_fn = second_order(np.array([58.0]), 1.0, 58.0, 0.8)[0]
    assert abs(at_fn) == pytest.approx(1 / 1.6)
    assert np.angle(at_fn) == pytest.approx(-math.pi / 2)


def test_fit_is_exact_on_the_model_itself():
    f = np.linspace(0.5, 40, 50)
    h = second_order(f, 0.1, 58.0, 0.8)
    gain, fn, zeta, rms = fit_second_order(f, h, (0.08, 40.0, 0.5))
    assert gain == pytest.approx(0.1, rel=1e-6)
    assert fn == pytest.approx(58.0, rel=1e-6)
    assert zeta == pytest.approx(0.8, rel=1e-6)
    assert rms < 1e-8
    # a biased response (one point 10% off) is fitted, but no longer exactly
    h[10] *= 1.1
    assert fit_second_order(f, h, (0.08, 40.0, 0.5))[3] > 1e-3


def test_result_round_trips_through_the_campaign_store(tmp_path):
    from eftcli.store import read_version, record_result

    r = identify_valve(sweep_run(duration=10.0, noise=0.01, seed=2))
    store = tmp_path / "campaign.h5"
    record_result(store, "identify/valve", **r.to_record().kwargs())
    v = read_version(store, "identify/valve")
    assert v.units["delay_ms"] == "ms" and v.units["frequency_response.frequency"] == "Hz"
    back = type(r).from_version(v)
    assert back.to_dict() == r.to_dict()
    fr, fb = r.frequency_response, back.frequency_response
    assert np.allclose(fb.response, fr.response, rtol=1e-9, atol=1e-15)
    assert np.array_equal(fb.used, fr.used)


def test_bad_options_and_data():
    run = sweep_run(duration=5.0)
    with pytest.raises(OptionError, match="Nyquist"):
        identify_valve(run, f_max=600.0)
    with pytest.raises(OptionError, match="--coherence-min"):
        identify_valve(run, coherence_min=1.5)
    with pytest.raises(OptionError, match="no channel 'cmd'"):
        identify_valve(run, input="cmd")
    flat = Run({"valve_command": np.ones(2000), "spool": np.zeros(2000)}, 0.001, {})
    with pytest.raises(OptionError, match="constant"):
        identify_valve(flat)
    noise = np.random.default_rng(0).standard_normal((2, 4000))
    junk = Run({"valve_command": noise[0], "spool": noise[1]}, 0.001, {})
    with pytest.raises(ConvergenceError, match="coherence"):
        identify_valve(junk)


def test_inverted_spool_feedback_is_an_error_not_a_fit():
    """A reversed LVDT gives a phase of 180 degrees at low frequency; fitting Eq. (A3.4)
    to it used to return a 'delay' of tens of seconds without complaint."""
    run = sweep_run(duration=10.0, noise=0.01, seed=4)
    inverted = Run(
        {"valve_command": run.channels["valve_command"], "spool": -run.channels["spool"]},
        run.dt,
        run.units,
    )
    with pytest.raises(OptionError, match=r"'spool' against 'valve_command' is inverted.*=-1"):
        identify_valve(inverted)


def test_spool_in_volts_is_refused_with_the_scale_hint():
    run = sweep_run(duration=5.0)
    volts = Run(
        {"valve_command": run.channels["valve_command"], "spool": 10.0 * run.channels["spool"]},
        run.dt,
        {},
    )
    with pytest.raises(OptionError, match=r"beyond full opening.*--scale spool="):
        identify_valve(volts)
