"""Servovalve dynamics from a blocked-actuator sinesweep (Section 4.2.1, Appendix 3).

The actuator is held at its neutral position with the main-stage supply shut off and the
controller P gain at unity, so the recorded valve command ``v`` (V) drives the inner loop
directly and the inner-loop feedback gives the spool opening ``x_v`` (fraction).

Method
------
1. **H1 estimate with Welch averaging**: ``H(f) = P_vx(f) / P_vv(f)`` from Hann-windowed,
   50 %-overlapping segments, with the magnitude-squared coherence
   ``gamma^2 = |P_vx|^2 / (P_vv P_xx)``.  Averaging makes the estimate unbiased for
   noise on the output and shows where it can be trusted (the thesis used a single FFT
   ratio of the whole record, Appendix 3).
2. **Least-squares fit** of the complex response to the equivalent second-order model,
   Eq. (A3.4),

       H_s(s) = K_s / (s^2/omega_v^2 + 2 zeta_v s/omega_v + 1),

   over ``0 < f <= f_max`` where ``gamma^2 >= coherence_min``; residuals are relative,
   ``(H_model - H) / |H|``, real and imaginary parts stacked.
3. **Response delay** two ways: ``T_d = 2 zeta_v / omega_v`` (Eq. 4.6, the low-frequency
   phase lag of Eq. 2.31), and the slope of a regression of the phase (rad) on frequency
   through the origin below ``regression_f_max`` (Fig. 4.6): ``T_d = -slope / (2 pi)``.
   For a second-order system the regression gives a little less than ``2 zeta/omega``
   because the phase curve bends (4.7 against 5.2 ms in Section 4.2.3).
4. **Thesis-style values** for comparison (Appendix 3, Eq. 2.34): the gain from the
   low-frequency asymptote of ``|H|``, the natural frequency at the 90-degree phase point,
   and ``zeta = 1 / (2 |H(f_90)| / K_s)``.

Checks: the spool must stay within full opening (a channel in % or V needs ``--scale``),
and the response must not be inverted (a phase beyond 90 degrees in the low-frequency
band means the feedback has the opposite sign to the command); both are errors rather
than a fit.  A relative fit error above :data:`FIT_ERROR_WARNING` is flagged by the CLI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..data import Run
from ..errors import ConvergenceError, OptionError
from ..results import Column, Result, detail, quantity
from .flow import SPOOL_LIMIT


@dataclass(frozen=True)
class FrequencyResponse:
    """A measured frequency response (H1 estimate).

    Attributes
    ----------
    frequency : numpy.ndarray
        Frequencies, Hz.
    response : numpy.ndarray
        Complex response H(f), output units per input unit (fraction per V).
    coherence : numpy.ndarray
        Magnitude-squared coherence, 0..1.
    used : numpy.ndarray of bool
        Points used in the model fit.
    """

    frequency: np.ndarray
    response: np.ndarray
    coherence: np.ndarray
    used: np.ndarray

    def magnitude(self) -> np.ndarray:
        """|H(f)|, fraction per V."""
        return np.abs(self.response)

    def phase_deg(self) -> np.ndarray:
        """Unwrapped phase of H(f), degrees (negative = lag)."""
        return np.degrees(np.unwrap(np.angle(self.response)))


@dataclass(frozen=True, kw_only=True)
class ValveResult(Result):
    """Identified servovalve dynamics (Eq. A3.4, Eq. 4.6).

    The thesis-style estimates (Appendix 3, Eq. 2.34) ``thesis_natural_frequency_hz``,
    ``thesis_damping_ratio`` and ``thesis_delay_ms`` are ``None`` when the phase does not
    reach -90 degrees within the coherent band.  ``frequency_response`` holds the measured
    response (for plots; recorded as the ``frequency_response`` table).
    """

    gain: float = quantity("1/V", "Eq. 3.47, Eq. A3.4", "valve gain K_s, fraction per V")
    natural_frequency_hz: float = quantity(
        "Hz", "Eq. A3.4", "equivalent natural frequency omega_v / (2 pi)"
    )
    damping_ratio: float = quantity("-", "Eq. A3.4", "equivalent damping ratio zeta_v")
    delay_ms: float = quantity("ms", "Eq. 4.6", "response delay 2 zeta_v / omega_v")
    delay_regression_ms: float = quantity(
        "ms", "Fig. 4.6", "delay from the phase regression below regression_f_max_hz"
    )
    fit_rms_error: float = quantity(
        "-", "Eq. A3.4", "RMS of the relative complex fit residual |H_model - H| / |H|"
    )
    thesis_gain: float = quantity("1/V", "Appendix 3", "gain from the low-frequency asymptote")
    thesis_natural_frequency_hz: float | None = quantity(
        "Hz", "Appendix 3", "frequency of the 90-degree phase point"
    )
    thesis_damping_ratio: float | None = quantity("-", "Eq. 2.34", "1 / (2 |H(f_90)| / K_s)")
    thesis_delay_ms: float | None = quantity(
        "ms", "Eq. 4.6", "2 zeta / omega at the 90-degree point"
    )
    points_fitted: int = quantity("", "", "frequency points in the fit")
    f_max_hz: float = quantity("Hz", "", "upper frequency of the fit")
    coherence_min: float = quantity("-", "", "coherence threshold of the fitted points")
    regression_f_max_hz: float = quantity(
        "Hz", "Fig. 4.6", "upper frequency of the phase regression"
    )
    segment_length: int = quantity(
        "samples", "", "Welch segment length (resolution rate/length Hz)"
    )
    frequency_response: FrequencyResponse | None = detail("the measured H1 response")

    def model(self, frequency: np.ndarray) -> np.ndarray:
        """The fitted Eq. (A3.4) evaluated at ``frequency`` (Hz)."""
        return second_order(frequency, self.gain, self.natural_frequency_hz, self.damping_ratio)

    def tables(self) -> dict[str, dict[str, Column]]:
        """The measured response as the ``frequency_response`` table (when present)."""
        fr = self.frequency_response
        if fr is None:
            return {}
        return {
            "frequency_response": {
                "frequency": Column(fr.frequency, "Hz"),
                "magnitude": Column(fr.magnitude(), "1/V"),
                "phase_deg": Column(fr.phase_deg(), "deg"),
                "coherence": Column(fr.coherence, "-"),
                "fitted": Column(fr.used.astype(bool)),
            }
        }

    @classmethod
    def _details(cls, tables: Any) -> dict[str, Any]:
        t = tables.get("frequency_response")
        if not t or not all(k in t for k in ("frequency", "magnitude", "phase_deg")):
            return {}
        response = np.asarray(t["magnitude"]) * np.exp(1j * np.radians(np.asarray(t["phase_deg"])))
        n = response.size
        coherence = np.asarray(t.get("coherence", np.ones(n)), dtype=float)
        used = np.asarray(t.get("fitted", np.zeros(n, dtype=bool)), dtype=bool)
        freq = np.asarray(t["frequency"], dtype=float)
        return {"frequency_response": FrequencyResponse(freq, response, coherence, used)}


#: Relative RMS fit error above which the model is reported as not describing the data.
FIT_ERROR_WARNING = 0.1


def second_order(frequency: np.ndarray, gain: float, fn: float, zeta: float) -> np.ndarray:
    """Eq. (A3.4) at ``frequency`` (Hz): ``K / (1 - r^2 + 2 j zeta r)``, r = f / f_n."""
    r = np.asarray(frequency, dtype=float) / fn
    return gain / (1.0 - r**2 + 2j * zeta * r)


def fit_second_order(
    frequency: np.ndarray,
    response: np.ndarray,
    start: tuple[float, float, float],
    source: str = "data",
) -> tuple[float, float, float, float]:
    """Complex least-squares fit of Eq. (A3.4) to a measured frequency response.

    Residuals are relative, ``(H_model - H) / |H|``, real and imaginary parts stacked
    (trust-region reflective, ``K_s >= 0``, ``f_n > 0``, ``0 < zeta <= 50``).

    Parameters
    ----------
    frequency : numpy.ndarray
        Frequencies of the fitted points, Hz.
    response : numpy.ndarray
        Complex response H at those points (fraction per V).
    start : (float, float, float)
        Start values (K_s in 1/V, f_n in Hz, zeta).
    source : str
        Name for error messages.

    Returns
    -------
    (gain, natural_frequency_hz, damping_ratio, rms_relative_error)

    Raises
    ------
    ConvergenceError
        When the least-squares problem fails or does not converge.
    """
    from scipy.optimize import least_squares

    fu, hu = np.asarray(frequency, dtype=float), np.asarray(response)
    weight = 1.0 / np.abs(hu)

    def residual(p: np.ndarray) -> np.ndarray:
        d = (second_order(fu, p[0], p[1], p[2]) - hu) * weight
        return np.concatenate([d.real, d.imag])

    try:
        sol = least_squares(
            residual,
            np.asarray(start, dtype=float),
            bounds=([0, 1e-3, 1e-4], [np.inf, np.inf, 50.0]),
            x_scale="jac",
        )
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise ConvergenceError(f"{source}: second-order fit failed ({exc})") from None
    if not sol.success:
        raise ConvergenceError(f"{source}: second-order fit did not converge ({sol.message})")
    gain, fn, zeta = (float(v) for v in sol.x)
    rms = float(np.sqrt(np.mean(np.abs(second_order(fu, gain, fn, zeta) - hu) ** 2 * weight**2)))
    return gain, fn, zeta, rms


def frequency_response(
    command: np.ndarray, output: np.ndarray, rate: float, segment_length: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """H1 estimate ``P_xy / P_xx`` and coherence by Welch averaging.

    Parameters
    ----------
    command, output : numpy.ndarray
        Input (V) and output (fraction) samples.
    rate : float
        Sample rate, Hz.
    segment_length : int, optional
        Welch segment length, samples; default: the largest power of two not above
        ``min(npts / 8, 4 s x rate)`` (at least 64).

    Returns
    -------
    frequency (Hz), H (complex), coherence, segment length used.
    """
    from scipy import signal

    n = command.size
    if segment_length is None:
        target = max(64.0, min(n / 8.0, 4.0 * rate))
        segment_length = 2 ** int(math.floor(math.log2(target)))
    if not 16 <= segment_length <= n:
        raise OptionError(f"--segment {segment_length}: must be between 16 and the run length {n}")
    kw = {"fs": rate, "window": "hann", "nperseg": segment_length, "detrend": "constant"}
    f, pxx = signal.welch(command, **kw)
    _, pxy = signal.csd(command, output, **kw)
    _, coh = signal.coherence(command, output, **kw)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.where(pxx > 0, pxy / pxx, 0.0)
    return f, h, np.nan_to_num(coh), segment_length


def _phase_crossing(f: np.ndarray, phase: np.ndarray, level: float) -> float | None:
    below = np.flatnonzero(phase <= level)
    if below.size == 0 or below[0] == 0:
        return None
    k = int(below[0])
    f0, f1, p0, p1 = f[k - 1], f[k], phase[k - 1], phase[k]
    return float(f0 + (level - p0) * (f1 - f0) / (p1 - p0))


def identify_valve(
    run: Run,
    *,
    input: str = "valve_command",
    output: str = "spool",
    f_max: float = 50.0,
    coherence_min: float = 0.9,
    regression_f_max: float = 20.0,
    segment_length: int | None = None,
) -> ValveResult:
    """Fit the equivalent second-order servovalve model, Eq. (A3.4), to a sinesweep run.

    Parameters
    ----------
    run : Run
        Blocked-actuator sinesweep (Section 4.2.1): channels ``input`` (V) and ``output``
        (spool opening, fraction of full stroke).
    input, output : str
        Channel names.
    f_max : float
        Highest frequency of the fit, Hz (default 50).
    coherence_min : float
        Points with a lower coherence are left out of the fit and the regression.
    regression_f_max : float
        Highest frequency of the phase regression for the delay, Hz (default 20, Fig. 4.6).
    segment_length : int, optional
        Welch segment length, samples.

    Returns
    -------
    ValveResult

    Raises
    ------
    OptionError
        For a bad frequency or coherence setting, or a missing channel.
    ConvergenceError
        When too few coherent points remain or the fit does not converge.
    """
    if not (f_max > 0 and math.isfinite(f_max)):
        raise OptionError(f"--f-max {f_max!r}: must be a positive frequency (Hz)")
    if not 0.0 <= coherence_min < 1.0:
        raise OptionError(f"--coherence-min {coherence_min!r}: must be in [0, 1)")
    if not (regression_f_max > 0 and math.isfinite(regression_f_max)):
        raise OptionError(
            f"--regression-f-max {regression_f_max!r}: must be a positive frequency (Hz)"
        )
    nyquist = 0.5 * run.rate
    if f_max > nyquist:
        raise OptionError(
            f"--f-max {f_max:g} Hz is above the Nyquist frequency {nyquist:g} Hz of the run"
        )
    cmd = np.asarray(run.trace(input).samples)
    out = np.asarray(run.trace(output).samples)
    src = run.provenance.source
    if np.ptp(cmd) == 0:
        raise OptionError(f"{src}: input channel {input!r} is constant; no sweep to analyse")
    f, h, coh, nseg = frequency_response(cmd, out, run.rate, segment_length)
    good = (f > 0) & (coh >= coherence_min) & (np.abs(h) > 0)
    used = good & (f <= f_max)
    if used.sum() < 6:
        raise ConvergenceError(
            f"{src}: only {int(used.sum())} frequency points up to {f_max:g} Hz have coherence "
            f">= {coherence_min:g}; need at least 6 (longer sweep or lower --coherence-min)"
        )
    peak = float(np.max(np.abs(out)))
    if peak > SPOOL_LIMIT:
        raise OptionError(
            f"{src}: {output!r} reaches {peak:.4g}, beyond full opening (1.0; limit "
            f"{SPOOL_LIMIT:g}): is it in % or V?  Convert it to a fraction with --scale "
            f"{output}=FACTOR (e.g. 0.1 for 10 V = full opening)"
        )
    fg, hg = f[good], h[good]
    # Phase unwrapped along the coherent band, starting near zero at low frequency.
    phase = np.unwrap(np.angle(hg))
    low = fg <= max(min(5.0, f_max / 10.0), fg[0])
    phase_low = float(np.degrees(np.median(np.angle(hg[low]))))
    if abs(phase_low) > 90.0:
        # A second-order valve lags by less than 90 degrees well below its natural
        # frequency: a phase near 180 degrees there means the output is inverted.
        raise OptionError(
            f"{src}: {output!r} against {input!r} is inverted (phase {phase_low:.0f} deg below "
            f"{fg[low][-1]:.3g} Hz); check the spool feedback polarity, or use --scale "
            f"{output}=-1 if the sign convention of the recording differs"
        )
    thesis_gain = float(np.median(np.abs(hg[low])))
    f90 = _phase_crossing(fg, phase, -0.5 * math.pi)
    if f90 is not None:
        mag90 = float(np.interp(f90, fg, np.abs(hg)))
        thesis_zeta = 1.0 / (2.0 * mag90 / thesis_gain)  # Eq. (2.34), magnitude normalised by K_s
        thesis_delay = 2.0 * thesis_zeta / (2.0 * math.pi * f90) * 1e3
    else:
        thesis_zeta = thesis_delay = None

    p0 = (thesis_gain, f90 if f90 is not None else f_max, min(max(thesis_zeta or 0.7, 0.05), 5.0))
    gain, fn, zeta, rms = fit_second_order(f[used], h[used], p0, source=src)

    reg = good & (f <= regression_f_max)
    if reg.sum() < 3:
        raise ConvergenceError(
            f"{src}: fewer than 3 coherent points below {regression_f_max:g} Hz for the delay regression"
        )
    fr = fg[fg <= regression_f_max]
    pr = phase[fg <= regression_f_max]
    slope = float(np.dot(fr, pr) / np.dot(fr, fr))  # rad per Hz, line through the origin
    delay_reg = -slope / (2.0 * math.pi) * 1e3

    return ValveResult(
        gain=gain,
        natural_frequency_hz=fn,
        damping_ratio=zeta,
        delay_ms=2.0 * zeta / (2.0 * math.pi * fn) * 1e3,  # Eq. (4.6)
        delay_regression_ms=delay_reg,
        fit_rms_error=rms,
        thesis_gain=thesis_gain,
        thesis_natural_frequency_hz=f90,
        thesis_damping_ratio=thesis_zeta,
        thesis_delay_ms=thesis_delay,
        points_fitted=int(used.sum()),
        f_max_hz=float(f_max),
        coherence_min=float(coherence_min),
        regression_f_max_hz=float(regression_f_max),
        segment_length=nseg,
        frequency_response=FrequencyResponse(f, h, coh, used),
    )


__all__ = [
    "FIT_ERROR_WARNING",
    "FrequencyResponse",
    "ValveResult",
    "fit_second_order",
    "frequency_response",
    "identify_valve",
    "second_order",
]
