"""Figures of the identification steps (Figs. A3.1, 4.8, 4.10, 4.11).

Each takes the step's result - as the command computed it or as it is read back from the
campaign file (:meth:`eftcli.results.Result.from_version`) - and returns a Figure.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import EftError
from . import axes_title, envelope, finish, new_figure


def valve_figure(result: Any):
    """Log-axis Bode plot of the measured servovalve response with the fitted Eq. (A3.4) and
    the coherence (Fig. A3.1).

    ``result`` is a :class:`eftcli.identify.valve.ValveResult` with its measured
    ``frequency_response``.  Shown: the band where the input excited the valve (coherence
    >= 0.5); grey points measured, blue the points fitted, red the model; the dotted line
    is the upper end of the fit.

    Raises
    ------
    EftError
        When the result holds no measured response.
    """
    fr = result.frequency_response
    if fr is None:
        raise EftError("the valve result holds no measured frequency response to draw")
    f = fr.frequency
    ok = (f > 0) & (fr.coherence >= 0.5)
    if not ok.any():
        ok = f > 0
    f_top = 1.15 * float(f[ok].max())
    fig, axes = new_figure(
        3, 1, row_height=1.9, height_ratios=[1.4, 1.0, 0.8], title=True, sharex=True
    )
    ax_m, ax_p, ax_c = axes[:, 0]
    fo = f[ok]
    fit = result.model(fo)
    used = fr.used[ok]
    mag = fr.magnitude()[ok]
    ax_m.loglog(fo, mag, ".", ms=3, color="0.6", label="measured (H1)")
    ax_m.loglog(fo[used], mag[used], ".", ms=3, color="C0", label="fitted points")
    ax_m.loglog(
        fo,
        np.abs(fit),
        "-",
        color="C3",
        lw=1.2,
        label=(
            f"Eq. A3.4: K_s = {result.gain:.4g} 1/V, f_v = {result.natural_frequency_hz:.3g} Hz, "
            f"zeta = {result.damping_ratio:.3g}"
        ),
    )
    ax_m.set_ylabel("|x_v / v| (1/V)")
    phase = np.degrees(np.unwrap(np.angle(fr.response[ok])))
    ax_p.semilogx(fo, phase, ".", ms=3, color="0.6")
    ax_p.semilogx(fo, np.degrees(np.unwrap(np.angle(fit))), "-", color="C3", lw=1.2)
    ax_p.axhline(-90.0, color="0.6", lw=0.8, ls="--")
    ax_p.set_ylabel("phase (deg)")
    ax_c.semilogx(fo, fr.coherence[ok], "-", color="C2", lw=1.0)
    ax_c.axhline(result.coherence_min, color="0.6", lw=0.8, ls="--")
    ax_c.set_ylim(0, 1.05)
    ax_c.set_ylabel("coherence (-)")
    ax_c.set_xlabel("frequency (Hz)")
    for ax in (ax_m, ax_p, ax_c):
        ax.axvline(result.f_max_hz, color="C0", lw=0.8, ls=":")
        ax.set_xlim(float(fo.min()), f_top)
    ax_c.text(result.f_max_hz, 0.08, f" fit up to {result.f_max_hz:g} Hz", color="C0", fontsize=7)
    finish(axes, legend="lower left")
    fig.suptitle(
        f"Servovalve frequency response (Fig. A3.1): delay {result.delay_ms:.2f} ms (Eq. 4.6)",
        fontsize=10,
    )
    return fig


def flow_figure(result: Any):
    """The flow runs' scatter, each run's value at the control points and the identified
    curve with its initial flow gain (Fig. 4.8), and each run's deviation from the curve.

    ``result`` is a :class:`eftcli.identify.flow.FlowResult`.  The measured (spool, flow)
    samples are drawn when the result holds them (the command; the campaign file keeps the
    runs' values at the control points, not their samples).
    """
    fig, axes = new_figure(2, 1, row_height=2.9, height_ratios=[2.0, 1.0], sharex=True)
    ax, ax_d = axes[:, 0]
    spool = np.asarray(result.spool, dtype=float)
    flow = np.asarray(result.flow, dtype=float)
    ext = np.asarray(result.extrapolated, dtype=bool)
    for i, r in enumerate(result.run_points or ()):
        colour = f"C{i % 10}"
        if r.spool_samples.size:
            step = max(1, r.spool_samples.size // 1500)
            ax.plot(
                r.spool_samples[::step],
                r.flow_samples[::step],
                ".",
                ms=1.5,
                color=colour,
                alpha=0.3,
                rasterized=True,
            )
        ok = np.isfinite(r.flow)
        ax.plot(spool[ok], r.flow[ok], "o", ms=3.5, mfc="none", color=colour, label=r.name)
        ax_d.plot(spool[ok], r.flow[ok] - flow[ok], "o-", ms=3, lw=0.6, color=colour)
    ax.plot(spool, flow, "k-", lw=1.6, label="flow curve (mean of the runs)")
    ax.plot(spool[ext], flow[ext], "ko", mfc="white", ms=5, label="extrapolated")
    kv = result.initial_flow_gain
    ax.plot(spool, kv * spool, "k:", lw=0.8, label=f"initial flow gain {kv:.4g} in^3/s")
    ax.set_ylim(1.15 * float(np.min(flow)), 1.15 * float(np.max(flow)))
    ax.set_xlim(-1.05, 1.05)
    ax.set_ylabel("no-load flow (in^3/s)")
    axes_title(
        ax,
        f"Servovalve flow curve (Fig. 4.8, Table A3.1): {result.covered_points} points measured, "
        f"{result.extrapolated_points} extrapolated",
        fontsize=9,
    )
    ax_d.axhline(0.0, color="k", lw=0.8)
    if result.null_flow is not None and not result.null_flow_kept:
        ax_d.text(
            0.01,
            0.9,
            f"measured Q(0) = {result.null_flow:.2g} in^3/s (table: 0, Eq. 3.14)",
            transform=ax_d.transAxes,
            fontsize=7,
        )
    ax_d.set_xlim(-1.05, 1.05)
    ax_d.set_xlabel("spool opening (fraction)")
    ax_d.set_ylabel("run - curve (in^3/s)")
    finish(axes, legend="upper left")
    return fig


def stiffness_figure(result: Any):
    """Measured force against displacement and the fitted line(s) (Fig. 4.10).

    ``result`` is a :class:`eftcli.identify.structure.StiffnessResult`; without its measured
    data (an old campaign file) the fit alone is drawn and the title says so.
    """
    fig, axes = new_figure(1, 1, row_height=3.6, width=7.0)
    ax = axes[0, 0]
    x = result.displacement
    if x is not None and result.force is not None:
        ax.plot(x, result.force, ".", ms=4, color="0.45", label="measured")
        lo, hi = float(np.min(x)), float(np.max(x))
        note = ""
    else:
        reach = 2.0 * (result.precompression or 1.0)
        lo, hi = -reach, reach
        note = " - measured data not recorded: fit only"
    xs = np.linspace(lo, hi, 200)
    label = f"k = {result.stiffness:.4g} kip/in"
    if result.stiffness_2 is not None:
        label += f", k_2 = {result.stiffness_2:.4g} kip/in, d = {result.precompression:.3g} in"
    ax.plot(xs, result.predict(xs), "-", color="C3", label=label)
    ax.set_xlabel("displacement (in)")
    ax.set_ylabel("force (kip)")
    axes_title(
        ax, f"Static loading test (Fig. 4.10), R^2 = {result.r_squared:.5f}{note}", fontsize=9
    )
    finish(axes, legend="upper left")
    return fig


def damping_figure(result: Any):
    """The measured free vibration with the fitted Eq. (3.38) response overlaid, and the
    residual against the record's noise (Fig. 4.11).

    ``result`` is a :class:`eftcli.identify.structure.DampingResult` with its ``time``,
    ``measured`` and ``fitted`` records.

    Raises
    ------
    EftError
        When the result holds no records (recorded without them).
    """
    if result.time is None or result.measured is None or result.fitted is None:
        raise EftError("the damping result holds no measured and fitted records to draw")
    fig, axes = new_figure(2, 1, row_height=2.6, height_ratios=[2.0, 1.0], hspace=0.45, sharex=True)
    ax, ax_r = axes[:, 0]
    unit = result.response_unit
    t = result.time
    ax.plot(*envelope(t, result.measured), "-", color="0.45", lw=1.0, label="measured")
    ax.plot(
        *envelope(t, result.fitted),
        "--",
        color="C3",
        lw=1.0,
        label=(
            f"Eq. 3.38 fitted: zeta = {result.damping_ratio:.4f}, "
            f"F_c = {result.friction * 1000:.3g} lb, f_n = {result.natural_frequency_hz:.4g} Hz"
        ),
    )
    ax.set_ylabel(f"{result.response} ({unit})")
    axes_title(
        ax, f"Free vibration, measured and fitted (Fig. 4.11; {result.spring} spring)", fontsize=9
    )
    ax_r.plot(*envelope(t, result.measured - result.fitted), "-", color="C0", lw=0.6)
    for sign in (-1.0, 1.0):
        ax_r.axhline(sign * 2.0 * result.noise_rms, color="0.6", lw=0.8, ls="--")
    ratio = result.residual_to_noise
    axes_title(
        ax_r,
        f"residual: RMS {result.rms_error:.3g} {unit}"
        + ("" if ratio is None else f" = {ratio:.1f} x the record noise (dashed: +-2 sigma)"),
        fontsize=8,
    )
    ax_r.set_xlabel("time (s)")
    ax_r.set_ylabel(f"measured - fitted ({unit})")
    finish(axes)
    return fig


__all__ = ["damping_figure", "flow_figure", "stiffness_figure", "valve_figure"]
