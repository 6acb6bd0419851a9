"""Record processing (baseline, band-pass, Arias window, differentiation) and the response
spectrum: closed forms, and pyrotd (an independent, frequency-domain implementation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eftcli.constants import G
from eftcli.data import Trace
from eftcli.errors import OptionError
from eftcli.records import read_record
from eftcli.records.processing import (
    arias_intensity,
    arias_window,
    bandpass,
    differentiate,
    remove_baseline,
    significant_duration,
)
from eftcli.records.spectrum import DEFAULT_PERIODS, fourier_amplitude_at, response_spectrum


def _acc(x, dt=0.01):
    return Trace(x, dt, "in/s^2", name="ground_acceleration")


def test_baseline_removes_a_linear_trend_exactly():
    t = np.arange(2001) * 0.01
    wave = 30 * np.cos(2 * np.pi * 1.0 * t)  # whole cycles: orthogonal to 1 and t
    out = remove_baseline(_acc(wave + 5.0 + 2.0 * t), order=1)
    np.testing.assert_allclose(out.samples, wave, atol=0.05)
    assert "linear trend removed" in out.provenance.history[-1]


def test_bandpass_passes_the_band_stops_outside_and_keeps_the_phase():
    dt = 0.005
    t = np.arange(12001) * dt
    inside, below, above = (np.sin(2 * np.pi * f * t) for f in (2.0, 0.05, 40.0))
    mid = slice(2000, 10000)
    out = bandpass(_acc(inside + above, dt), 0.2, 10.0, order=4).samples
    # forward-backward: the passband keeps its amplitude and phase (zero phase)
    assert np.max(np.abs(out[mid] - inside[mid])) < 0.01
    low = bandpass(_acc(below, dt), 0.2, 10.0, order=4).samples
    assert np.max(np.abs(low[mid])) < 0.01  # (0.05/0.2)^8 in steady state
    with pytest.raises(OptionError, match="Nyquist"):
        bandpass(_acc(inside, dt), 0.1, 150.0)


def test_arias_intensity_and_significant_duration_of_a_sine():
    dt, dur, amp = 0.005, 20.0, 0.3 * G
    t = np.arange(int(dur / dt) + 1) * dt
    rec = _acc(amp * np.sin(2 * np.pi * 2.0 * t), dt)
    # closed form: I_A = pi/(2g) * A^2 T / 2 for whole cycles
    assert arias_intensity(rec)[-1] == pytest.approx(math.pi / (2 * G) * amp**2 * dur / 2, rel=1e-4)
    t5, t95 = significant_duration(rec)
    assert t5 == pytest.approx(1.0, abs=0.02) and t95 == pytest.approx(19.0, abs=0.02)
    windowed, s, e = arias_window(rec)
    assert (s, e) == (t5, t95) and "Arias intensity 5-95%" in windowed.provenance.history[-1]


def test_differentiate_velocity():
    t = np.arange(1001) * 0.01
    v = Trace(np.sin(2 * np.pi * t), 0.01, "in/s", name="ground_velocity")
    a = differentiate(v)
    # central differences of sin(w t): error at most w^3 dt^2 / 6 = 0.0041 in the interior
    w = 2 * np.pi
    np.testing.assert_allclose(
        a.samples[1:-1], w * np.cos(w * t[1:-1]), atol=1.05 * w**3 * 0.01**2 / 6
    )
    assert a.units == "in/s^2" and "central differences" in a.provenance.history[-1]


def test_spectrum_of_a_long_sine_is_the_steady_state_amplitude():
    # u'' + 2 zeta w u' + w^2 u = -A sin(W t): steady amplitude (A/w^2) / sqrt((1-r^2)^2 + (2 zeta r)^2)
    dt, amp, f_ground, zeta = 0.002, 100.0, 2.0, 0.2
    t = np.arange(int(60 / dt) + 1) * dt
    # slow cosine ramps at both ends (10 s), so that no start or stop transient exceeds the
    # steady state
    env = np.clip(np.minimum(t, 60 - t) / 10, 0, 1)
    env = 0.5 * (1 - np.cos(np.pi * env))
    rec = _acc(env * amp * np.sin(2 * np.pi * f_ground * t), dt)
    periods = np.array([0.25, 1.0])  # oscillators at 4 Hz and 1 Hz
    spec = response_spectrum(rec, periods, damping=zeta)
    w = 2 * np.pi / periods
    r = 2 * np.pi * f_ground / w
    steady = amp / w**2 / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2)
    np.testing.assert_allclose(spec.sd, steady, rtol=0.01)


def test_spectrum_matches_pyrotd_within_half_a_percent(elcentro):
    pyrotd = pytest.importorskip("pyrotd")
    rec = read_record(elcentro)
    spec = response_spectrum(rec)
    periods = np.array(DEFAULT_PERIODS)
    assert periods[0] == 0.05 and periods[-1] == 5.0
    # pyrotd works in the frequency domain on a periodic record: pad it so that the free
    # vibration of the longest oscillator dies out before it wraps round, and sample its
    # response finely enough (max_freq_ratio) to find the peaks.
    padded = np.concatenate([rec.samples / G, np.zeros(int(100 / rec.dt))])
    ref = pyrotd.calc_spec_accels(rec.dt, padded, 1 / periods, 0.05, max_freq_ratio=50)
    np.testing.assert_allclose(spec.psa, ref.spec_accel, rtol=0.005)


def test_fourier_amplitude_of_a_sine():
    dt, n = 0.01, 4000
    t = np.arange(n) * dt
    rec = _acc(np.sin(2 * np.pi * 2.5 * t), dt)
    # |FFT| dt of A sin over T = A T / 2 at the sine's frequency (on a bin)
    assert fourier_amplitude_at(rec, 2.5) == pytest.approx(n * dt / 2, rel=1e-6)
