"""Response spectra and Fourier amplitudes of a ground-motion record.

The pseudo-acceleration spectrum is the peak response of damped linear oscillators,
``u'' + 2 zeta w u' + w^2 u = -a_g(t)``, as ``PSA = w^2 max|u|`` (in g), for each period
T = 2 pi / w.  Each oscillator is integrated exactly for an excitation that is linear
between samples (the matrix exponential of the oscillator with a first-order hold,
applied as a second-order recursive filter with ``scipy.signal.lfilter``).  The record is
interpolated to a step of at most T/50, so that the peak between two computed points is
missed by at most 1 - cos(pi/50) = 0.2 %, by band-limited (FFT) interpolation, as
sampling theory reconstructs an anti-aliased record (``scipy.signal.resample``); straight
lines between the samples would lower the short-period ordinates of a 0.01-s record by up
to 6 % at 0.05 s, because they cut the peaks that fall between samples.  The oscillators start at rest (the
ground acceleration before the first sample is taken as rising linearly from zero over one
step) and are followed for one period of the longest oscillator after the record ends
(free vibration: its largest peak comes within half a period).  Checked against ``pyrotd`` (a frequency-domain implementation) in the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..constants import G
from ..data import Trace
from ..errors import OptionError
from ..results import Result, quantity
from ._units import ACCELERATION, PROJECT_UNITS

#: Computed points per oscillator period at least (peak missed by at most 0.2 %).
POINTS_PER_PERIOD = 50
#: Periods of the default spectrum, s (log-spaced, 0.05-5 s).
DEFAULT_PERIODS = tuple(float(p) for p in np.round(np.geomspace(0.05, 5.0, 41), 5))


@dataclass(frozen=True)
class ResponseSpectrum(Result):
    """Linear response spectrum of a ground acceleration."""

    periods: np.ndarray = quantity("s", "", "oscillator periods")
    damping: float = quantity("-", "", "damping ratio of the oscillators")
    psa: np.ndarray = quantity("g", "", "pseudo-spectral acceleration w^2 max|u|")
    sd: np.ndarray = quantity("in", "", "spectral displacement max|u|")


def _oscillator_filter(period: float, zeta: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(b, a) of the recursion u_k <- a_g for an oscillator of ``period`` at step ``h`` (exact, FOH)."""
    from scipy.linalg import expm

    w = 2.0 * math.pi / period
    m = np.zeros((4, 4))
    m[0, 1] = 1.0
    m[1, 0], m[1, 1], m[1, 2] = -(w**2), -2.0 * zeta * w, -1.0
    m[2, 3] = 1.0
    e = expm(m * h)
    phi = e[:2, :2]
    g_a, g_s = e[:2, 2], e[:2, 3] / h
    g0, g1 = g_a - g_s, g_s  # x_{k+1} = phi x_k + g0 a_k + g1 a_{k+1}
    p11, p12, p21, p22 = phi[0, 0], phi[0, 1], phi[1, 0], phi[1, 1]
    b = np.array([g1[0], g0[0] - p22 * g1[0] + p12 * g1[1], -p22 * g0[0] + p12 * g0[1]])
    a = np.array([1.0, -(p11 + p22), p11 * p22 - p12 * p21])
    return b, a


def response_spectrum(
    trace: Trace, periods: tuple[float, ...] | np.ndarray = DEFAULT_PERIODS, damping: float = 0.05
) -> ResponseSpectrum:
    """Pseudo-acceleration and displacement response spectrum of a ground acceleration.

    Parameters
    ----------
    trace : Trace
        Ground acceleration, in/s^2.
    periods : sequence of float
        Oscillator periods, s (positive).
    damping : float
        Damping ratio of the oscillators (default 5 %), 0 <= zeta < 1.

    Returns
    -------
    ResponseSpectrum
    """
    from scipy.signal import lfilter, resample

    if trace.units != PROJECT_UNITS[ACCELERATION]:
        raise OptionError(
            f"{trace.provenance.source}: a response spectrum needs an acceleration, got {trace.units}"
        )
    per = np.asarray(periods, dtype=float)
    if per.ndim != 1 or per.size == 0 or not np.all(np.isfinite(per) & (per > 0)):
        raise OptionError("periods must be positive, finite seconds")
    if not (math.isfinite(damping) and 0.0 <= damping < 1.0):
        raise OptionError(f"damping ratio must be in [0, 1), got {damping!r}")
    # A free-vibration tail of one period of the longest oscillator: after the record ends
    # the largest free-vibration peak comes within half a period.
    tail = math.ceil(float(per.max()) / trace.dt)
    a = np.concatenate([np.asarray(trace.samples, dtype=float), np.zeros(tail)])
    cache: dict[int, np.ndarray] = {1: a}
    sd = np.empty(per.size)
    for i, period in enumerate(per):
        r = max(1, math.ceil(trace.dt * POINTS_PER_PERIOD / period))
        if r not in cache:
            cache[r] = resample(a, a.size * r)
        b, den = _oscillator_filter(float(period), damping, trace.dt / r)
        u = lfilter(b, den, cache[r])
        sd[i] = float(np.max(np.abs(u)))
    w2 = (2.0 * np.pi / per) ** 2
    return ResponseSpectrum(per, float(damping), w2 * sd / G, sd)


def fourier_amplitude_at(trace: Trace, frequency: float) -> float:
    """Fourier amplitude |FFT| dt of the trace at ``frequency`` (Hz), units*s (in/s for in/s^2).

    Linear interpolation between the FFT bins of the unpadded record.
    """
    from ..force_commands import fourier_amplitude

    f, spec = fourier_amplitude(trace.samples, trace.dt)
    if not (0 <= frequency <= f[-1]):
        raise OptionError(f"frequency {frequency:g} Hz is beyond the record's 0-{f[-1]:g} Hz")
    return float(np.interp(frequency, f, spec))


__all__ = ["DEFAULT_PERIODS", "ResponseSpectrum", "fourier_amplitude_at", "response_spectrum"]
