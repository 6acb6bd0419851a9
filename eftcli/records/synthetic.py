"""A synthetic ground-motion record of our own making, so the demo runs without real data.

Stationary white noise is shaped by a Kanai-Tajimi ground filter (the acceleration of
a damped oscillator of frequency ``f_g`` and damping ``zeta_g`` driven by the noise),
then multiplied by a trapezoidal-exponential envelope (build-up, strong motion,
exponential decay), and finally scaled to a target peak ground acceleration.  The
strong-motion frequency content lies around 1-5 Hz, like a firm-soil record, so a
structure with a natural frequency near 1.6 Hz (the Table 4.1 cart) is excited.
"""

from __future__ import annotations

import numpy as np

from ..constants import G
from ..data import Provenance, Trace
from ..errors import OptionError


def synthetic_record(
    duration: float = 30.0,
    dt: float = 0.01,
    pga: float = 0.3,
    f_g: float = 2.5,
    zeta_g: float = 0.6,
    rise: float = 2.0,
    strong: float = 8.0,
    decay: float = 0.25,
    seed: int = 2026,
) -> Trace:
    """Generate a filtered-noise accelerogram with an envelope.

    Parameters
    ----------
    duration : float
        Record length, s.
    dt : float
        Time step, s.
    pga : float
        Peak ground acceleration of the result, g.
    f_g, zeta_g : float
        Kanai-Tajimi filter frequency (Hz) and damping ratio.
    rise, strong : float
        Envelope build-up time (quadratic) and strong-motion plateau, s.
    decay : float
        Exponential decay rate after the plateau, 1/s.
    seed : int
        Seed of the noise generator (the same seed gives the same record).

    Returns
    -------
    Trace
        Ground acceleration, in/s^2, starting and ending at zero.
    """
    from scipy import signal

    if not (duration > 0 and dt > 0 and pga > 0 and rise > 0 and strong >= 0 and decay > 0):
        raise OptionError("synthetic record parameters must be positive")
    n = int(round(duration / dt)) + 1
    rng = np.random.default_rng(seed)
    w = rng.standard_normal(n)
    wg = 2 * np.pi * f_g
    # Kanai-Tajimi: ground acceleration = (2 zeta wg s + wg^2) / (s^2 + 2 zeta wg s + wg^2) * noise
    b, a = signal.bilinear([2 * zeta_g * wg, wg**2], [1.0, 2 * zeta_g * wg, wg**2], fs=1 / dt)
    acc = signal.lfilter(b, a, w)
    # Remove the lowest frequencies (< 0.1 Hz) so displacements stay bounded.
    sos = signal.butter(2, 0.1, "highpass", fs=1 / dt, output="sos")
    acc = signal.sosfiltfilt(sos, acc)
    t = np.arange(n) * dt
    env = np.where(
        t < rise,
        (t / rise) ** 2,
        np.where(t < rise + strong, 1.0, np.exp(-decay * (t - rise - strong))),
    )
    acc = acc * env
    acc[0] = 0.0
    acc[-1] = 0.0
    acc *= pga * G / np.max(np.abs(acc))
    prov = Provenance(
        "synthetic",
        None,
        f"SYNTHETIC RECORD | KANAI-TAJIMI FILTERED NOISE f_g={f_g:g} Hz zeta_g={zeta_g:g}, "
        f"ENVELOPE {rise:g}/{strong:g} s decay {decay:g}/s, seed {seed}",
    )
    return Trace(acc, dt, "in/s^2", name="ground_acceleration", provenance=prov)
