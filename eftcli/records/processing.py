"""Record processing as the field does it: baseline correction, a zero-phase Butterworth
band-pass, windowing by Arias intensity, and differentiation of a velocity record.

All of it is off by default: the dissertation drives the structure with the raw record
(Section 6.1.2).  Each function returns a new :class:`~eftcli.data.Trace` whose provenance
history names the step and its parameters, so that the command file's note states what was
done to the record.

* :func:`remove_baseline` - subtract the least-squares polynomial of a given order (0: the
  mean, 1: a linear trend, 2-5: a polynomial) from the acceleration.
* :func:`bandpass` - Butterworth filter of a stated order and corners, applied forwards and
  backwards (``scipy.signal.sosfiltfilt``): zero phase, so the record's peaks are not
  shifted in time, at twice the stated order in attenuation.
* :func:`arias_intensity`, :func:`significant_duration` - I_A(t) = pi/(2 g) int_0^t a^2 dt
  (trapezoidal), and the times at which it reaches 5 % and 95 % of its final value
  (Trifunac and Brady's significant duration D5-95); :func:`arias_window` gives that
  segment for ``make_command(start=, end=)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..constants import G
from ..data import Trace
from ..errors import OptionError
from ._units import ACCELERATION, PROJECT_UNITS, TRACE_NAMES, VELOCITY

BASELINE_ORDERS = {"mean": 0, "linear": 1, "quadratic": 2, "cubic": 3}


def _check_acceleration(trace: Trace, what: str) -> None:
    if trace.units != PROJECT_UNITS[ACCELERATION]:
        raise OptionError(
            f"{trace.provenance.source}: {what} needs an acceleration (in/s^2), got {trace.units}"
        )


def _with(trace: Trace, samples: np.ndarray, step: str, **kw: object) -> Trace:
    from dataclasses import replace

    return replace(trace, samples=samples, provenance=trace.provenance.with_step(step), **kw)


def remove_baseline(trace: Trace, order: int = 1) -> Trace:
    """Subtract the least-squares polynomial of ``order`` (0 mean, 1 linear, ... 5) in time.

    Parameters
    ----------
    trace : Trace
        Ground acceleration, in/s^2.
    order : int
        Polynomial order, 0 to 5.
    """
    _check_acceleration(trace, "baseline correction")
    if not (isinstance(order, int) and 0 <= order <= 5):
        raise OptionError(f"baseline order must be 0 to 5, got {order!r}")
    t = trace.times() - trace.t0
    scale = max(t[-1], trace.dt)
    coef = np.polynomial.polynomial.polyfit(t / scale, trace.samples, order)
    fit = np.polynomial.polynomial.polyval(t / scale, coef)
    name = {0: "mean", 1: "linear trend"}.get(order, f"polynomial of order {order}")
    return _with(trace, trace.samples - fit, f"baseline correction: least-squares {name} removed")


def bandpass(trace: Trace, low: float | None, high: float | None, order: int = 4) -> Trace:
    """Zero-phase Butterworth band-pass (high-pass with ``low`` only, low-pass with ``high`` only).

    Parameters
    ----------
    trace : Trace
        Ground acceleration, in/s^2.
    low, high : float or None
        Corner frequencies, Hz (-3 dB of each pass; -6 dB after the forward-backward pass).
    order : int
        Butterworth order of each pass, 1 to 8.
    """
    from scipy import signal

    _check_acceleration(trace, "band-pass filtering")
    nyq = 0.5 / trace.dt
    if low is None and high is None:
        raise OptionError("band-pass needs a low corner, a high corner or both (Hz)")
    for name, f in (("low", low), ("high", high)):
        if f is not None and not (math.isfinite(f) and 0 < f < nyq):
            raise OptionError(
                f"{name} corner {f!r} Hz must be between 0 and the Nyquist frequency {nyq:g} Hz"
            )
    if low is not None and high is not None and not low < high:
        raise OptionError(f"low corner {low:g} Hz must be below the high corner {high:g} Hz")
    if not (isinstance(order, int) and 1 <= order <= 8):
        raise OptionError(f"filter order must be 1 to 8, got {order!r}")
    if low is not None and high is not None:
        sos = signal.butter(order, [low, high], "bandpass", fs=1 / trace.dt, output="sos")
        what = f"{low:g}-{high:g} Hz band-pass"
    elif low is not None:
        sos = signal.butter(order, low, "highpass", fs=1 / trace.dt, output="sos")
        what = f"{low:g} Hz high-pass"
    else:
        sos = signal.butter(order, high, "lowpass", fs=1 / trace.dt, output="sos")
        what = f"{high:g} Hz low-pass"
    if trace.npts <= 3 * (2 * sos.shape[0] + 1):
        raise OptionError(f"{trace.provenance.source}: too few samples ({trace.npts}) to filter")
    out = signal.sosfiltfilt(sos, trace.samples)
    return _with(
        trace, out, f"filter: Butterworth order {order} {what}, zero-phase (forward and backward)"
    )


def arias_intensity(trace: Trace) -> np.ndarray:
    """Cumulative Arias intensity I_A(t) = pi/(2 g) int a^2 dt, in/s, at each sample (trapezoidal)."""
    _check_acceleration(trace, "Arias intensity")
    a2 = trace.samples**2
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (a2[1:] + a2[:-1]) * trace.dt)])
    return math.pi / (2.0 * G) * cum


def significant_duration(trace: Trace, lo: float = 0.05, hi: float = 0.95) -> tuple[float, float]:
    """Times (s, record time) at which the Arias intensity reaches ``lo`` and ``hi`` of its total.

    Linear interpolation between samples.  Raises OptionError for an all-zero record.
    """
    if not (0.0 <= lo < hi <= 1.0):
        raise OptionError(f"Arias fractions must satisfy 0 <= lo < hi <= 1, got {lo:g}, {hi:g}")
    ia = arias_intensity(trace)
    if ia[-1] <= 0:
        raise OptionError(
            f"{trace.provenance.source}: the record is all zeros (no Arias intensity)"
        )
    frac = ia / ia[-1]
    t = trace.times()
    return float(np.interp(lo, frac, t)), float(np.interp(hi, frac, t))


def arias_window(trace: Trace, lo: float = 0.05, hi: float = 0.95) -> tuple[Trace, float, float]:
    """The significant-duration segment: ``(trace with the step recorded, start, end)``, s.

    The samples are unchanged; pass ``start`` and ``end`` to
    :func:`eftcli.force_commands.make_command`, which cuts and tapers the segment.
    """
    t0, t1 = significant_duration(trace, lo, hi)
    step = f"window: Arias intensity {100 * lo:g}-{100 * hi:g}% (significant duration {t1 - t0:.3g} s), {t0:.4g}-{t1:.4g} s"
    return _with(trace, trace.samples, step), t0, t1


def differentiate(trace: Trace) -> Trace:
    """Acceleration from a velocity record by central differences (one-sided at the ends).

    ``numpy.gradient`` with second-order accurate edges; the step is recorded.  A
    displacement record is not differentiated twice: the double difference amplifies its
    noise by up to (2/dt)^2.
    """
    if trace.units != PROJECT_UNITS[VELOCITY]:
        raise OptionError(
            f"{trace.provenance.source}: only a velocity record can be differentiated, got {trace.units}"
        )
    acc = np.gradient(trace.samples, trace.dt, edge_order=2)
    return _with(
        trace,
        acc,
        "differentiated: velocity -> acceleration by central differences (numpy.gradient)",
        units=PROJECT_UNITS[ACCELERATION],
        name=TRACE_NAMES[ACCELERATION],
    )


def prepare(
    record: Trace,
    *,
    differentiate_velocity: bool = False,
    baseline: str | None = None,
    band: tuple[float | None, float | None] | None = None,
    order: int = 4,
    window: str | None = None,
) -> tuple[Trace, float | None, float | None]:
    """Apply the chosen processing steps in the field's order; none by default.

    Order: differentiate (a velocity record), baseline correction, band-pass, then the
    window (which only chooses the segment).  Returns ``(trace, start, end)``: ``start``
    and ``end`` (s) are the Arias window with ``window="arias"``, else ``None``.

    Raises
    ------
    OptionError
        For an unknown baseline or window name, bad corners, or a velocity or displacement
        record without ``differentiate_velocity`` (naming ``--differentiate``).
    """
    out = record
    if out.units == PROJECT_UNITS[VELOCITY] and differentiate_velocity:
        out = differentiate(out)
    if out.units != PROJECT_UNITS[ACCELERATION]:
        what = "velocity" if out.units == PROJECT_UNITS[VELOCITY] else "displacement"
        hint = (
            "; pass --differentiate to differentiate it (central differences, stated in the note)"
            if what == "velocity"
            else "; use the file's acceleration record"
        )
        raise OptionError(
            f"{record.provenance.source} is a {what} record: an effective-force command needs a "
            f"ground acceleration (--units cannot make it one){hint}"
        )
    if baseline is not None:
        if baseline not in BASELINE_ORDERS:
            raise OptionError(
                f"--baseline must be one of {', '.join(BASELINE_ORDERS)}, got {baseline!r}"
            )
        out = remove_baseline(out, BASELINE_ORDERS[baseline])
    if band is not None:
        out = bandpass(out, band[0], band[1], order)
    start = end = None
    if window is not None:
        if window != "arias":
            raise OptionError(
                f"--window must be 'arias' (5-95% significant duration), got {window!r}"
            )
        out, start, end = arias_window(out)
    return out, start, end


__all__ = [
    "BASELINE_ORDERS",
    "prepare",
    "arias_intensity",
    "arias_window",
    "bandpass",
    "differentiate",
    "remove_baseline",
    "significant_duration",
]
