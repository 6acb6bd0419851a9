"""Figures of a recorded test in the style of the thesis's test figures (Figs. 6.14-6.40,
7.14-7.16, 8.16-8.30).

Each function returns a :class:`matplotlib.figure.Figure` built without pyplot and without
choosing a backend, so the report (or a notebook) can embed it; :func:`write_png` saves
one atomically.

* :func:`tracking_figure` - force and command in time with a zoom window, their Fourier
  amplitudes and the ratio over frequency (Figs. 6.14, 6.22, 6.40);
* :func:`response_figure` - expected, measured and simulated displacement (Figs. 6.15, 6.23);
* :func:`force_velocity_figure` - the actuator's force against the structural velocity over
  the Eq. (6.1) curves of constant spool opening (Fig. 6.7);
* :func:`diagnosis_figure` - the measured ratio against the model as run, fitted and with
  the proposed change;
* :func:`actuator_figure` - the free vibration with the actuator attached and its two fits
  (Fig. 7.14), and the load-cell force against the velocity (Fig. 7.16);
* :func:`compare_figure` - EFT against shake-table test: time histories side by side and
  hysteresis loops (Figs. 8.16-8.19).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np


def _figure(nrows: int, ncols: int = 1, height: float = 2.8, width: float = 8.0):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _finish(axes, title: str, fig) -> None:
    for ax in np.ravel(axes):
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=7)
    if title:
        fig.suptitle(title)


def write_png(fig: Any, path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Save a figure as PNG, atomically (no half-written file)."""
    from ..fileio import atomic_path

    with atomic_path(path, overwrite) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    return Path(path)


def tracking_figure(evaluation, title: str = ""):
    """Force against command: time, a 2-s zoom around the largest error below 20 Hz,
    Fourier amplitudes and their ratio (with the simulation's when present)."""
    from ..simulate.results import fourier_amplitude

    s = evaluation.series
    fig, axes = _figure(4)
    ax_t, ax_z, ax_f, ax_r = axes[:, 0]
    from ..posttest.spectra import band_limited

    ax_t.plot(s.time, s.force, lw=0.7, label="measured")
    ax_t.plot(s.time, s.command, "k-", lw=0.5, label="command")
    # the zoom: around the largest tracking error below 20 Hz (not a noise spike)
    slow = band_limited(s.force - s.command, s.dt, 0.0, min(20.0, 0.4 / s.dt))
    t_mid = float(s.time[int(np.argmax(np.abs(slow)))])
    zoom = (s.time >= t_mid - 1.0) & (s.time <= t_mid + 1.0)
    ax_z.plot(s.time[zoom], s.command[zoom], "k-", lw=0.8, label="command")
    ax_z.plot(s.time[zoom], s.force[zoom], lw=0.8, label="measured")
    if s.simulated_force is not None:
        ax_z.plot(s.time[zoom], s.simulated_force[zoom], "--", lw=0.8, label="simulated")
    f, a = fourier_amplitude(s.force, s.dt)
    fc, ac = fourier_amplitude(s.command, s.dt)
    ax_f.plot(fc, ac, "k-", lw=0.7, label="command")
    ax_f.plot(f, a, lw=0.7, label="measured")
    sel = s.ratio.content > 0.1
    ax_r.plot(s.ratio.frequency[sel], s.ratio.ratio[sel], ".-", lw=0.7, ms=2, label="measured")
    if s.simulated_ratio is not None:
        ax_r.plot(
            s.simulated_ratio.frequency[sel],
            s.simulated_ratio.ratio[sel],
            "--",
            lw=0.7,
            label="simulated",
        )
    ax_r.axvline(s.natural_frequency, color="grey", lw=0.6, ls=":", label="f_n")
    ax_r.axhline(1.0, color="k", lw=0.5)
    ax_t.set(xlabel="time (s)", ylabel="force (kip)")
    ax_z.set(xlabel="time (s)", ylabel="force (kip)", title="largest tracking error below 20 Hz")
    ax_f.set(xlabel="frequency (Hz)", ylabel="Fourier amplitude (kip*s)", xlim=(0, 12))
    ax_r.set(xlabel="frequency (Hz)", ylabel="force / command", xlim=(0, 12))
    _finish(axes, title, fig)
    return fig


def response_figure(evaluation, title: str = ""):
    """Expected, measured and simulated displacement (and the tail after the command)."""
    s = evaluation.series
    fig, axes = _figure(2 if s.tail_time.size else 1)
    ax = axes[0, 0]
    ax.plot(s.time, s.expected_displacement, "k-", lw=0.7, label="expected")
    if s.displacement is not None:
        ax.plot(s.time, s.displacement, lw=0.7, label="measured")
    if s.simulated_displacement is not None:
        ax.plot(s.time, s.simulated_displacement, "--", lw=0.7, label="simulated")
    ax.set(xlabel="time (s)", ylabel="displacement (in)")
    if s.tail_time.size:
        ax2 = axes[1, 0]
        ax2.plot(s.tail_time, s.tail_displacement, lw=0.7, label="after the command")
        ax2.set(xlabel="time (s)", ylabel="displacement (in)")
    _finish(axes, title, fig)
    return fig


def force_velocity_figure(evaluation, cfg, flow=None, title: str = ""):
    """Measured velocity against force over the Eq. (6.1) curves A x' = Q(x_v) sqrt(1 -
    sign(x_v) F/(P_s A)) for spool openings 0.2-1.0 (Fig. 6.7)."""
    from ..flowtable import FlowCurve

    s = evaluation.series
    fig, axes = _figure(1, height=4.5)
    ax = axes[0, 0]
    a = cfg.require("actuator.area", "the force-velocity figure")
    ps = cfg.require("hydraulics.supply_pressure", "the force-velocity figure")
    curve = flow if flow is not None else FlowCurve.linear(cfg.require("servovalve.flow_gain"))
    f_lim = 0.999 * ps * a
    forces = np.linspace(-f_lim, f_lim, 201)
    for xv in (0.2, 0.4, 0.6, 0.8, 1.0):
        for sign in (1.0, -1.0):
            q = float(curve.flow_at(sign * xv))
            v = q * np.sqrt(np.clip(1.0 - sign * forces / (ps * a), 0.0, None)) / a
            ax.plot(forces, v, color="grey", lw=0.5)
        ax.annotate(f"{xv:.0%}", (0.0, float(curve.flow_at(xv)) / a), fontsize=6, color="grey")
    if s.velocity is not None:
        ax.plot(s.force, s.velocity, lw=0.6, label="measured")
    ax.set(xlabel="actuator force (kip)", ylabel="structural velocity (in/s)")
    _finish(axes, title, fig)
    return fig


def diagnosis_figure(diagnosis, title: str = ""):
    """Force/command ratio: measured, model as run, fitted (the test) and proposed."""
    s = diagnosis.series
    fig, axes = _figure(2)
    fn = s.natural_frequency
    for ax, (lo, hi) in zip(axes[:, 0], ((0.0, 10.0), (0.5 * fn, 1.6 * fn)), strict=True):
        sel = (
            (s.measured.content > 0.1) & (s.measured.frequency >= lo) & (s.measured.frequency <= hi)
        )
        ax.plot(
            s.measured.frequency[sel], s.measured.ratio[sel], "k.-", lw=0.8, ms=3, label="measured"
        )
        for curve, style, label in (
            (s.as_run, ":", "model as run"),
            (s.fitted, "--", "fitted (the test)"),
            (s.proposed, "-", "proposed change"),
        ):
            if curve is not None:
                ax.plot(curve.frequency[sel], curve.ratio[sel], style, lw=0.8, label=label)
        ax.axvline(fn, color="grey", lw=0.6, ls=":")
        ax.axhline(1.0, color="k", lw=0.4)
        ax.set(xlabel="frequency (Hz)", ylabel="force / command", xlim=(lo, hi))
    _finish(axes, title, fig)
    return fig


def actuator_figure(result, title: str = ""):
    """Free vibration with the actuator attached and its two fits (Fig. 7.14); load-cell
    force against structural velocity with the regression (Fig. 7.16)."""
    s = result.series
    fig, axes = _figure(2)
    ax, bx = axes[:, 0]
    ax.plot(s.time, s.measured, "k-", lw=0.7, label="measured")
    ax.plot(s.time_system, s.fitted_system, "--", lw=0.8, label="system fit (F = 0)")
    ax.plot(s.time_structure, s.fitted_structure, ":", lw=0.9, label="structure fit (F measured)")
    ax.set(
        xlabel="time (s)",
        ylabel=f"{result.response} ({'in' if result.response == 'displacement' else 'in/s'})",
    )
    bx.plot(s.velocity, -s.force, ".", ms=1.5, alpha=0.5, label="measured")
    v = np.linspace(float(np.min(s.velocity)), float(np.max(s.velocity)), 101)
    line = result.actuator_damping * v + np.sign(v) * result.actuator_friction
    bx.plot(v, line, "r-", lw=0.9, label="regression")
    bx.set(xlabel="structural velocity (in/s)", ylabel="resisting force -F (kip)")
    _finish(axes, title, fig)
    return fig


def compare_figure(result, title: str = ""):
    """EFT against shake table: relative displacement, base shear, and the hysteresis loops."""
    s = result.series
    fig, axes = _figure(3, 2, height=2.6, width=10.0)
    pairs = [
        ("displacement", "displacement (in)"),
        ("base_shear", "base shear (kip)"),
        ("velocity", "velocity (in/s)"),
    ]
    for row, (key, label) in enumerate(pairs):
        ax = axes[row, 0]
        for name, tr, style in (("shake table", s.table, "-"), ("EFT", s.eft, "--")):
            if key in tr:
                ax.plot(s.time, tr[key], style, lw=0.7, label=name)
        ax.set(xlabel="time (s)", ylabel=label)
    loops = [
        ("displacement", "base_shear", "displacement (in)", "base shear (kip)"),
        ("velocity", "damper_force", "velocity (in/s)", "damper force (kip)"),
    ]
    for row, (xk, yk, xl, yl) in enumerate(loops):
        ax = axes[row, 1]
        for name, tr, style in (("shake table", s.table, "-"), ("EFT", s.eft, "--")):
            if xk in tr and yk in tr:
                ax.plot(tr[xk], tr[yk], style, lw=0.6, label=name)
        ax.set(xlabel=xl, ylabel=yl)
    axes[2, 1].set_visible(False)
    _finish(axes, title, fig)
    return fig


__all__ = [
    "actuator_figure",
    "compare_figure",
    "diagnosis_figure",
    "force_velocity_figure",
    "response_figure",
    "tracking_figure",
    "write_png",
]
