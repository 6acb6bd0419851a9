"""Figures of the identification steps (Figs. A3.1, 4.8, 4.10, 4.11)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from . import new_figure, save_figure


def plot_valve(result: Any, path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Bode plot of the measured servovalve response, the fitted Eq. (A3.4) and the coherence
    (Fig. A3.1).  ``result`` is a :class:`eftcli.identify.valve.ValveResult`."""
    fr = result.frequency_response
    f = fr.frequency
    # Show the band where the input excited the system (coherence >= 0.5), phase unwrapped there.
    ok = (f > 0) & (fr.coherence >= 0.5)
    f_top = 1.15 * float(f[ok].max()) if ok.any() else float(f.max())
    fig, (ax_m, ax_p, ax_c) = new_figure(3, 1, sharex=True)
    fit = result.model(f[ok])
    used = fr.used[ok]
    mag = fr.magnitude()[ok]
    ax_m.semilogy(f[ok], mag, ".", ms=3, color="0.5", label="measured (H1)")
    ax_m.semilogy(f[ok][used], mag[used], ".", ms=3, color="C0", label="fitted points")
    ax_m.semilogy(
        f[ok],
        np.abs(fit),
        "-",
        color="C3",
        label=(
            f"Eq. A3.4: K_s={result.gain:.4g}/V, f_v={result.natural_frequency_hz:.3g} Hz, "
            f"zeta={result.damping_ratio:.3g}"
        ),
    )
    ax_m.set_ylabel("|x_v / v| (1/V)")
    ax_m.legend(fontsize=7)
    phase = np.degrees(np.unwrap(np.angle(fr.response[ok])))
    ax_p.plot(f[ok], phase, ".", ms=3, color="0.5")
    ax_p.plot(f[ok], np.degrees(np.unwrap(np.angle(fit))), "-", color="C3")
    ax_p.axhline(-90.0, color="0.7", lw=0.8, ls="--")
    ax_p.set_ylabel("phase (deg)")
    sel = (f > 0) & (f <= f_top)
    ax_c.plot(f[sel], fr.coherence[sel], "-", color="C2")
    ax_c.axhline(result.coherence_min, color="0.7", lw=0.8, ls="--")
    for ax in (ax_m, ax_p, ax_c):  # upper end of the model fit
        ax.axvline(result.f_max_hz, color="C0", lw=0.8, ls=":")
    ax_c.text(result.f_max_hz, 0.05, f" fit up to {result.f_max_hz:g} Hz", color="C0", fontsize=7)
    ax_c.set_xlim(0, f_top)
    ax_c.set_ylim(0, 1.05)
    ax_c.set_ylabel("coherence (-)")
    ax_c.set_xlabel("frequency (Hz)")
    fig.suptitle(f"Servovalve frequency response (delay {result.delay_ms:.2f} ms, Eq. 4.6)")
    return save_figure(fig, path, overwrite)


def plot_flow(result: Any, path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Data points, per-run curves and the final flow curve (Fig. 4.8).  ``result`` is a
    :class:`eftcli.identify.flow.FlowResult`."""
    fig, (ax, ax_d) = new_figure(
        2, 1, sharex=True, figsize=(8.0, 6.0), gridspec_kw={"height_ratios": [2, 1]}
    )
    for i, r in enumerate(result.run_points):
        step = max(1, r.spool_samples.size // 2000)
        ax.plot(
            r.spool_samples[::step],
            r.flow_samples[::step],
            ".",
            ms=1.5,
            color=f"C{i % 10}",
            alpha=0.35,
        )
        ok = np.isfinite(r.flow)
        ax.plot(result.spool[ok], r.flow[ok], "-", lw=0.8, color=f"C{i % 10}", label=r.name)
    ax.plot(result.spool, result.flow, "k-", lw=1.8, label="mean curve")
    ext = result.extrapolated
    ax.plot(result.spool[ext], result.flow[ext], "ko", mfc="white", ms=5, label="extrapolated")
    ax.plot(result.spool[~ext], result.flow[~ext], "ko", ms=4)
    ax.set_ylabel("no-load flow (in^3/s)")
    ax.set_xlim(-1.05, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(f"Servovalve flow curve (initial gain {result.initial_flow_gain:.4g} in^3/s)")
    # Run-to-run scatter at each control point (Fig. 4.8): each run minus the curve.
    for i, r in enumerate(result.run_points):
        ok = np.isfinite(r.flow)
        ax_d.plot(
            result.spool[ok], r.flow[ok] - result.flow[ok], "o-", ms=3, lw=0.6, color=f"C{i % 10}"
        )
    ax_d.axhline(0.0, color="k", lw=0.8)
    if result.null_flow is not None and not result.null_flow_kept:
        ax_d.annotate(
            f"measured Q(0) = {result.null_flow:.2g} in^3/s (table: 0, Eq. 3.14)",
            (0.0, 0.0),
            xytext=(0.02, 0.92),
            textcoords="axes fraction",
            fontsize=7,
        )
    ax_d.set_xlabel("spool opening (fraction)")
    ax_d.set_ylabel("run - curve (in^3/s)")
    ax_d.grid(alpha=0.3)
    return save_figure(fig, path, overwrite)


def plot_stiffness(result: Any, path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Measured force against displacement and the fitted line(s) (Fig. 4.10)."""
    fig, axes = new_figure(1, 1, squeeze=False)
    ax = axes[0][0]
    x = result.displacement
    ax.plot(x, result.force, ".", color="0.4", label="measured")
    xs = np.linspace(float(np.min(x)), float(np.max(x)), 200)
    label = f"k = {result.stiffness:.4g} kip/in"
    if result.stiffness_2 is not None:
        label += f", k2 = {result.stiffness_2:.4g} kip/in, d = {result.precompression:.3g} in"
    ax.plot(xs, result.predict(xs), "-", color="C3", label=label)
    ax.set_xlabel("displacement (in)")
    ax.set_ylabel("force (kip)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Static loading test (R^2 = {result.r_squared:.5f})")
    return save_figure(fig, path, overwrite)


def plot_damping(result: Any, path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Measured and fitted free-vibration response (Fig. 4.11)."""
    fig, (ax, ax_r) = new_figure(
        2, 1, sharex=True, figsize=(8.0, 5.0), gridspec_kw={"height_ratios": [2, 1]}
    )
    unit = result.response_unit
    ax.plot(result.time, result.measured, "-", color="0.4", lw=1.0, label="measured")
    ax.plot(
        result.time,
        result.fitted,
        "--",
        color="C3",
        lw=1.0,
        label=(
            f"Eq. 3.38: zeta = {result.damping_ratio:.4f}, F_c = {result.friction * 1000:.3g} lb"
        ),
    )
    ax.set_ylabel(f"{result.response} ({unit})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Free vibration: measured and fitted ({result.spring} spring)")
    ax_r.plot(result.time, result.measured - result.fitted, "-", color="C0", lw=0.6)
    for sign in (-1.0, 1.0):
        ax_r.axhline(sign * 2.0 * result.noise_rms, color="0.6", lw=0.8, ls="--")
    ratio = result.residual_to_noise
    ax_r.set_title(
        f"residual: RMS {result.rms_error:.3g} {unit}"
        + ("" if ratio is None else f" = {ratio:.1f} x the record noise (dashed: +-2 sigma)"),
        fontsize=8,
    )
    ax_r.set_xlabel("time (s)")
    ax_r.set_ylabel(f"measured - fitted ({unit})")
    ax_r.grid(alpha=0.3)
    return save_figure(fig, path, overwrite)


__all__ = ["plot_damping", "plot_flow", "plot_stiffness", "plot_valve"]
