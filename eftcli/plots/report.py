"""Thesis-style figures of the campaign report, drawn from what the campaign file holds.

Each function returns the PNG bytes of one figure (the report embeds them base64-encoded);
matplotlib is imported lazily through :func:`eftcli.plots.new_figure`.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np

from . import new_figure


def _png(fig) -> bytes:  # type: ignore[no-untyped-def]
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=90)
    finally:
        plt.close(fig)
    return buf.getvalue()


def fourier_amplitude(samples: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Fourier amplitude ``|X(f)| dt`` (units of the samples x s) against f (Hz)."""
    x = np.asarray(samples, dtype=float)
    spec = np.abs(np.fft.rfft(x)) * dt
    freq = np.fft.rfftfreq(x.size, dt)
    return freq, spec


def valve_bode(
    gain: float,
    natural_frequency_hz: float,
    damping_ratio: float,
    data: Mapping[str, np.ndarray] | None = None,
    f_max: float = 100.0,
    f_fit: float | None = None,
) -> bytes:
    """Bode plot of the equivalent second-order servovalve model Eq. (A3.4) (Fig. A3.1).

    ``data`` (optional) holds measured ``frequency`` (Hz) with ``magnitude`` and
    ``phase`` (deg) columns, plotted as points.  ``f_fit`` (Hz, optional): the upper
    frequency of the fit, marked on both plots (the model is drawn dashed beyond it).
    """
    f = np.linspace(0.1, f_max, 600)
    w, wn = 2 * np.pi * f, 2 * np.pi * natural_frequency_hz
    h = gain / (1 - (w / wn) ** 2 + 2j * damping_ratio * w / wn)
    fig, (a1, a2) = new_figure(2, 1, figsize=(7.5, 5.0))
    if data is not None and "frequency" in data:
        fd = np.asarray(data["frequency"], dtype=float)
        keep = (fd > 0) & (fd <= f_max)
        if "magnitude" in data:
            mag = np.asarray(data["magnitude"], float)
            a1.plot(fd[keep], mag[keep], ".", ms=2, color="0.55", label="measured (H1)")
        phase = data.get("phase_deg", data.get("phase"))
        if phase is not None:
            ph = np.asarray(phase, float)
            a2.plot(fd[keep], ph[keep], ".", ms=2, color="0.55", label="measured (H1)")
    mag, ph = np.abs(h), np.degrees(np.unwrap(np.angle(h)))
    inside = f <= (f_fit if f_fit is not None else f_max)
    a1.plot(f[inside], mag[inside], "k-", label="fitted Eq. (A3.4)")
    a2.plot(f[inside], ph[inside], "k-", label="fitted Eq. (A3.4)")
    if f_fit is not None and f_fit < f_max:
        for a, y in ((a1, mag), (a2, ph)):
            a.plot(f[~inside], y[~inside], "k--", lw=0.8, label="model beyond the fit")
            a.axvline(f_fit, color="tab:blue", ls=":", lw=1, label=f"fit up to {f_fit:g} Hz")
    a2.set_xlim(0, f_max)
    a1.set_xlim(0, f_max)
    a1.set_ylabel("|spool / command|, 1/V")
    a2.set_ylabel("phase, deg")
    a2.set_xlabel("frequency, Hz")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
        a.legend(loc="best", fontsize=8)
    a1.set_title(
        f"Servovalve: K_s = {gain:.4g} 1/V, f_v = {natural_frequency_hz:.3g} Hz, "
        f"zeta_v = {damping_ratio:.3g}"
    )
    return _png(fig)


def flow_curve(
    spool: np.ndarray,
    flow: np.ndarray,
    runs: Mapping[str, np.ndarray],
    initial_gain: float | None = None,
) -> bytes:
    """Identified no-load flow curve with the per-run points (Fig. 4.8).

    ``initial_gain`` (in^3/s per unit opening): the identified slope at the origin, drawn as
    a dotted line (default: the secant of the curve at 10% opening).
    """
    fig, ax = new_figure(1, 1, figsize=(7.0, 4.2))
    for name, q in runs.items():
        q = np.asarray(q, dtype=float)
        ok = np.isfinite(q)
        ax.plot(np.asarray(spool)[ok], q[ok], "o", ms=3, alpha=0.7, label=name)
    ax.plot(spool, flow, "k-", lw=1.5, label="flow curve (mean)")
    kv = initial_gain if initial_gain is not None else float(np.interp(0.1, spool, flow)) / 0.1
    ax.plot(spool, np.asarray(spool) * kv, "k:", lw=0.8, label=f"initial flow gain {kv:.4g} in^3/s")
    ax.set_xlabel("spool opening, fraction")
    ax.set_ylabel("no-load flow, in^3/s")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return _png(fig)


def static_stiffness(
    displacement: np.ndarray | None,
    force: np.ndarray | None,
    lines: Sequence[tuple[str, np.ndarray, np.ndarray]],
) -> bytes:
    """Static load-displacement data and fitted stiffness line(s) (Fig. 4.10)."""
    fig, ax = new_figure(1, 1, figsize=(6.5, 4.0))
    if displacement is not None and force is not None:
        ax.plot(displacement, force, "o", ms=3, color="0.5", label="measured")
    for label, x, y in lines:
        ax.plot(x, y, "k-", label=label)
    ax.set_xlabel("displacement, in")
    ax.set_ylabel("force, kip")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _png(fig)


def free_vibration(
    time: np.ndarray,
    measured: np.ndarray,
    envelope: tuple[np.ndarray, np.ndarray] | None,
    label: str,
    fit_end: float | None = None,
) -> bytes:
    """Measured free vibration with the decay envelope of the fitted damping (Fig. 4.11).

    ``fit_end`` (s, optional): the end of the fitted window, marked with a vertical line.
    """
    fig, ax = new_figure(1, 1, figsize=(7.5, 3.6))
    if fit_end is not None:
        ax.axvline(
            fit_end, color="tab:blue", ls=":", lw=1, label=f"end of the fit ({fit_end:.3g} s)"
        )
    ax.plot(time, measured, "-", color="0.4", lw=0.8, label=f"measured {label}")
    if envelope is not None:
        t, e = envelope
        ax.plot(t, e, "k--", lw=1, label="fitted viscous decay")
        ax.plot(t, -e, "k--", lw=1)
    ax.set_xlabel("time, s")
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _png(fig)


def xy_curve(
    x: np.ndarray, y: np.ndarray, xlabel: str, ylabel: str, title: str, mark: float | None = None
) -> bytes:
    """A simple curve, e.g. maximum P gain against proportional leakage (Fig. 7.2)."""
    fig, ax = new_figure(1, 1, figsize=(6.5, 3.8))
    ax.plot(x, y, "k.-")
    if mark is not None:
        ax.axhline(mark, color="0.5", ls=":", label=f"chosen {mark:.4g}")
        ax.legend(fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    return _png(fig)


def command(time: np.ndarray, force: np.ndarray, natural_frequency_hz: float | None) -> bytes:
    """An effective-force command and its Fourier amplitude (Figs. 6.3-6.6)."""
    dt = float(time[1] - time[0]) if time.size > 1 else 1.0
    freq, amp = fourier_amplitude(force, dt)
    fig, (a1, a2) = new_figure(2, 1, figsize=(7.5, 5.0))
    a1.plot(time, force, "k-", lw=0.7)
    a1.set_xlabel("time, s")
    a1.set_ylabel("force command, kip")
    keep = freq <= 20.0
    a2.plot(freq[keep], amp[keep], "k-", lw=0.8)
    if natural_frequency_hz:
        a2.axvline(
            natural_frequency_hz, color="0.5", ls=":", label=f"f_n = {natural_frequency_hz:.3g} Hz"
        )
        a2.legend(fontsize=8)
    a2.set_xlabel("frequency, Hz")
    a2.set_ylabel("Fourier amplitude, kip*s")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    return _png(fig)


def rehearsal(
    time: np.ndarray,
    command_force: np.ndarray,
    force: np.ndarray,
    spool: np.ndarray | None,
    natural_frequency_hz: float | None,
) -> bytes:
    """Force tracking in time and Fourier amplitude, and the spool demand (Figs. 5.16-5.17)."""
    nrows = 3 if spool is not None else 2
    fig, axes = new_figure(nrows, 1, figsize=(7.5, 2.4 * nrows + 0.6))
    a1, a2 = axes[0], axes[1]
    a1.plot(time, command_force, "-", color="0.6", lw=1.2, label="command")
    a1.plot(time, force, "k--", lw=0.7, label="force (simulated load cell)")
    a1.set_xlabel("time, s")
    a1.set_ylabel("force, kip")
    a1.legend(fontsize=8)
    dt = float(time[1] - time[0]) if time.size > 1 else 1.0
    f, ac = fourier_amplitude(command_force, dt)
    _, af = fourier_amplitude(force, dt)
    keep = f <= 20.0
    a2.plot(f[keep], ac[keep], "-", color="0.6", lw=1.2, label="command")
    a2.plot(f[keep], af[keep], "k--", lw=0.8, label="force")
    if natural_frequency_hz:
        a2.axvline(natural_frequency_hz, color="0.5", ls=":")
    a2.set_xlabel("frequency, Hz")
    a2.set_ylabel("Fourier amplitude, kip*s")
    a2.legend(fontsize=8)
    if spool is not None:
        a3 = axes[2]
        a3.plot(time, 100 * np.asarray(spool), "k-", lw=0.6)
        for lim in (60, -60):
            a3.axhline(lim, color="r", ls=":", lw=0.8)
        a3.set_xlabel("time, s")
        a3.set_ylabel("spool opening, %")
    for a in axes:
        a.grid(True, alpha=0.3)
    return _png(fig)
