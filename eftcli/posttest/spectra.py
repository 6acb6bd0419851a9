"""Frequency-domain measures of force tracking (Appendix 3, Figs. 5.21, 5.24, 6.14-6.40).

* :func:`ratio_curve` - the force/command Fourier amplitude ratio in bins of frequency,
  the thesis's way of reading a sinesweep test (the ratio of the summed |FFT| in each
  bin, so that a one-sample shift of the record changes nothing).
* :func:`phase_in_band` - the phase of the force relative to the command over a band.
* :func:`high_frequency_line` - the lightly damped servovalve-mode line a P gain that is
  too high leaves in the force (Sections 5.6.1, 6.6.1, 6.6.3; 55-75 Hz for the cart).

The ratios over fixed bands use :func:`eftcli.simulate.results.band_ratio` so that a test
and its rehearsal are measured alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..results import Result, quantity

#: Width of the frequency bins of the ratio curve, Hz.
BIN_WIDTH = 0.1
#: Bins whose command content is below this fraction of the largest bin are left out
#: (as ``eft simulate``'s minimum ratio does): the ratio there is noise over nothing.
MIN_CONTENT = 0.1


@dataclass(frozen=True)
class RatioCurve:
    """Force/command Fourier amplitude ratio in frequency bins.

    Attributes
    ----------
    frequency : numpy.ndarray
        Bin centres, Hz.
    ratio : numpy.ndarray
        Sum |F(f)| / sum |U(f)| in each bin, -.
    content : numpy.ndarray
        The command's summed amplitude in each bin, relative to the largest bin, -.
    """

    frequency: np.ndarray
    ratio: np.ndarray
    content: np.ndarray

    def selected(self, f_lo: float = 0.0, f_hi: float = math.inf) -> np.ndarray:
        """Bins within [f_lo, f_hi] Hz where the command has content (:data:`MIN_CONTENT`)."""
        return (
            (self.frequency >= f_lo)
            & (self.frequency <= f_hi)
            & (self.content >= MIN_CONTENT)
            & np.isfinite(self.ratio)
            & (self.ratio > 0)
        )


def ratio_curve(
    force: np.ndarray, command: np.ndarray, dt: float, f_max: float = 12.0, width: float = BIN_WIDTH
) -> RatioCurve:
    """The ratio of the summed Fourier amplitudes of force and command in ``width``-Hz bins
    from 0 to ``f_max`` Hz (force and command sampled alike, kip)."""
    f = np.fft.rfftfreq(force.size, dt)
    af = np.abs(np.fft.rfft(force))
    ac = np.abs(np.fft.rfft(command))
    nb = int(round(f_max / width))
    idx = np.floor(f / width + 1e-9).astype(int)
    ok = idx < nb
    num = np.bincount(idx[ok], af[ok], nb)
    den = np.bincount(idx[ok], ac[ok], nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(den > 0, num / den, np.nan)
    peak = float(den.max()) if den.size and den.max() > 0 else 1.0
    return RatioCurve((np.arange(nb) + 0.5) * width, ratio, den / peak)


def band_level(curve: RatioCurve, fn: float, f_max: float = 10.0, exclude: float = 0.2) -> float:
    """Force level across the band: the mean log ratio over the bins with command content
    from 0.3 Hz to ``f_max`` Hz outside f_n +- ``exclude`` f_n, weighted by the content (the
    level a constant leakage lowers, Fig. 7.3), -."""
    sel = curve.selected(0.3, f_max) & (np.abs(curve.frequency / fn - 1.0) > exclude)
    w = curve.content[sel]
    return float(np.sum(w * np.log(curve.ratio[sel])) / np.sum(w)) if np.any(sel) else math.nan


def phase_in_band(
    force: np.ndarray, command: np.ndarray, dt: float, f_lo: float, f_hi: float
) -> float:
    """Phase of the force relative to the command over [f_lo, f_hi] Hz, degrees (negative:
    the force lags), from the command-weighted cross spectrum."""
    f = np.fft.rfftfreq(force.size, dt)
    cross = np.fft.rfft(force) * np.conj(np.fft.rfft(command))
    sel = (f >= f_lo) & (f <= f_hi)
    if not np.any(sel):
        return math.nan
    return float(np.degrees(np.angle(np.sum(cross[sel]))))


def band_limited(x: np.ndarray, dt: float, f_lo: float, f_hi: float) -> np.ndarray:
    """Zero-phase band limit of ``x`` to [f_lo, f_hi] Hz by the FFT (``f_lo = 0``: a
    low-pass), with a half-cosine roll-off over 10 % of each edge so that a tone on an edge
    does not ring.  The record's mean and its end-to-end slope are removed before and the
    slope restored after (a low-pass), so the record's ends do not wrap around."""
    x = np.asarray(x, dtype=float)
    n = x.size
    if n < 4:
        return x.copy()
    k = np.arange(n)
    trend = x[0] + (x[-1] - x[0]) * k / (n - 1)
    spec = np.fft.rfft(x - trend)
    f = np.fft.rfftfreq(n, dt)
    gain = np.ones_like(f)

    def edge(fc: float, rising: bool) -> np.ndarray:
        w = 0.1 * fc
        z = np.clip((f - (fc - w)) / (2 * w), 0.0, 1.0)
        g = 0.5 - 0.5 * np.cos(np.pi * z)
        return g if rising else 1.0 - g

    if f_lo > 0:
        gain *= edge(f_lo, True)
    gain *= edge(f_hi, False)
    out = np.fft.irfft(spec * gain, n)
    return out + trend if f_lo <= 0 else out


def band_rms(x: np.ndarray, dt: float, f_lo: float, f_hi: float) -> float:
    """RMS of the part of ``x`` within [f_lo, f_hi] Hz (Parseval on the FFT of ``x``)."""
    x = np.asarray(x, dtype=float)
    n = x.size
    spec = np.fft.rfft(x - np.mean(x))
    f = np.fft.rfftfreq(n, dt)
    sel = (f >= f_lo) & (f <= f_hi)
    power = 2.0 * np.sum(np.abs(spec[sel]) ** 2) / n**2
    return float(np.sqrt(power))


def welch(x: np.ndarray, dt: float, nperseg: int) -> tuple[np.ndarray, np.ndarray]:
    """One-sided power spectral density by Welch's method: Hann segments of ``nperseg``
    samples overlapping by half, each detrended by its mean; (frequency Hz, PSD units^2/Hz)."""
    x = np.asarray(x, dtype=float)
    nper = min(nperseg, x.size)
    step = max(nper // 2, 1)
    win = np.hanning(nper)
    scale = 1.0 / (np.sum(win**2) / dt)
    starts = range(0, x.size - nper + 1, step)
    acc = np.zeros(nper // 2 + 1)
    count = 0
    for i in starts:
        seg = x[i : i + nper]
        acc += np.abs(np.fft.rfft((seg - seg.mean()) * win)) ** 2
        count += 1
    psd = acc * scale / max(count, 1)
    psd[1:-1] *= 2.0
    return np.fft.rfftfreq(nper, dt), psd


@dataclass(frozen=True)
class HighFrequencyLine(Result):
    """The servovalve-mode line in the force (Sections 5.6.1, 6.6.3, Fig. 6.41)."""

    assessed: bool = quantity("", "", "False when the record's Nyquist frequency is below the band")
    band_low: float = quantity("Hz", "", "lower edge of the band searched")
    band_high: float = quantity("Hz", "", "upper edge of the band searched")
    frequency: float = quantity("Hz", "Section 5.6.1", "frequency of the strongest line")
    damping_ratio: float = quantity(
        "-",
        "",
        "damping of the line from its half-power width (its resolution floor when narrower)",
    )
    growth_rate: float = quantity("1/s", "", "slope of the log envelope of the line over the test")
    rms: float = quantity("kip", "", "RMS of force minus command in the band")
    rms_fraction: float = quantity("-", "", "rms over the peak command")
    prominence: float = quantity("-", "", "peak over median of the force's spectrum in the band")
    resolution: float = quantity("Hz", "", "frequency resolution of the spectrum")


def high_frequency_line(
    force: np.ndarray,
    command: np.ndarray,
    dt: float,
    band: tuple[float, float],
    resolution: float = 0.1,
) -> HighFrequencyLine:
    """Find the strongest line of ``force - command`` in ``band`` (Hz) and measure it.

    Parameters
    ----------
    force, command : numpy.ndarray
        kip, sampled alike.
    dt : float
        Sample interval, s.
    band : (float, float)
        Hz; cut at 0.45 / dt.
    resolution : float
        Target frequency resolution of the Welch spectrum, Hz.

    Returns
    -------
    HighFrequencyLine
        ``damping_ratio`` from the half-power width of the peak (Hann-windowed Welch
        spectrum; a line narrower than the resolution gets the resolution floor);
        ``growth_rate`` from a straight line through the log of the band-passed
        residual's RMS in 1-s windows.
    """
    fs = 1.0 / dt
    lo, hi = band[0], min(band[1], 0.45 * fs)
    peak_cmd = float(np.max(np.abs(command))) if command.size else 0.0
    e = np.asarray(force, dtype=float) - np.asarray(command, dtype=float)
    if hi <= lo * 1.05 or e.size < 64:
        return HighFrequencyLine(
            False, lo, hi, math.nan, math.nan, math.nan, 0.0, 0.0, 0.0, math.nan
        )
    nper = min(e.size, 1 << int(math.ceil(math.log2(fs / resolution))))
    f, psd = welch(e, dt, nper)
    df = float(f[1] - f[0])
    sel = np.flatnonzero((f >= lo) & (f <= hi))
    k = int(sel[np.argmax(psd[sel])])
    peak = float(psd[k])
    prominence = peak / float(np.median(psd[sel])) if np.median(psd[sel]) > 0 else math.inf

    def crossing(step: int) -> float:
        j = k
        while 0 < j + step < f.size - 1 and psd[j + step] > 0.5 * peak:
            j += step
        a, b = psd[j], psd[j + step]
        frac = (a - 0.5 * peak) / (a - b) if a != b else 0.0
        return float(f[j] + step * frac * df)

    width = crossing(1) - crossing(-1)
    f_line = float(f[k])
    # a Hann window widens a pure line to about 1.44 bins at half power
    floor = 1.44 * df
    zeta = max(width, floor) / (2.0 * f_line) if f_line > 0 else math.nan
    hf = band_limited(e, dt, lo, hi)
    rms = float(np.sqrt(np.mean(hf**2)))
    win = max(int(round(1.0 / dt)), 8)
    nw = hf.size // win
    growth = math.nan
    if nw >= 3:
        w_rms = np.sqrt(np.mean(hf[: nw * win].reshape(nw, win) ** 2, axis=1))
        good = w_rms > 0
        if np.count_nonzero(good) >= 3:
            tw = (np.arange(nw) + 0.5) * win * dt
            growth = float(np.polyfit(tw[good], np.log(w_rms[good]), 1)[0])
    return HighFrequencyLine(
        True,
        lo,
        hi,
        f_line,
        zeta,
        growth,
        rms,
        rms / peak_cmd if peak_cmd > 0 else math.nan,
        prominence,
        df,
    )


__all__ = [
    "BIN_WIDTH",
    "band_level",
    "band_limited",
    "band_rms",
    "welch",
    "HighFrequencyLine",
    "MIN_CONTENT",
    "RatioCurve",
    "high_frequency_line",
    "phase_in_band",
    "ratio_curve",
]
