"""Figures of a recorded test in the style of the thesis's test figures (Figs. 6.14-6.40,
7.14-7.16, 8.16-8.30).

Each function returns a :class:`matplotlib.figure.Figure` built as every figure of
:mod:`eftcli.plots` is: without pyplot and without choosing a backend, with fixed margins
(:func:`~eftcli.plots.new_figure`, no layout engine), long records thinned to their min/max
envelope (:func:`~eftcli.plots.envelope`), legends at fixed places; the commands save them
with :func:`~eftcli.plots.save_figure` and the campaign report embeds them, at the same DPI.

* :func:`tracking_figure` - force and command in time with a zoom window, their Fourier
  amplitudes and the ratio over frequency against the verdict's limits (Figs. 6.14, 6.22,
  6.40);
* :func:`response_figure` - expected, measured and simulated displacement, and what is
  left after the command (Figs. 6.15, 6.23, Section 8.5.2);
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

import math

import numpy as np

from . import axes_title, envelope, finish, new_figure

#: Highest frequency of the spectra and ratios drawn, Hz (a 0-10 Hz sinesweep, Section 4.6).
F_MAX = 12.0
#: Length of the zoom window on the largest tracking error, s.
ZOOM = 2.0


def _title(fig, title: str) -> None:
    if title:
        fig.suptitle(title, fontsize=10)


def _series(result, what: str):
    from ..errors import EftError

    if result.series is None:
        raise EftError(f"the {what} holds no time histories to draw (not recorded)")
    return result.series


def _ratio_limits(evaluation) -> tuple[float | None, float | None]:
    """The verdict's band of the ratio near f_n (the ``[evaluation]`` limits of the check)."""
    for c in evaluation.checks:
        if c.name == "force/command ratio near f_n":
            return c.low, c.high
    return None, None


def tracking_figure(evaluation, title: str = ""):
    """Force against command: the whole test, a 2-s zoom around the largest error below
    20 Hz, Fourier amplitudes and their ratio (with the simulation's when present) against
    the verdict's limits near f_n.

    ``evaluation`` is a :class:`eftcli.posttest.tracking.Evaluation` with its ``series``.
    """
    from ..force_commands import fourier_amplitude
    from ..posttest.spectra import band_limited

    s = _series(evaluation, "evaluation")
    fn = evaluation.natural_frequency
    fig, axes = new_figure(4, 1, row_height=2.2, title=bool(title))
    ax_t, ax_z, ax_f, ax_r = axes[:, 0]
    ax_t.plot(*envelope(s.time, s.command), "k-", lw=0.5, label="command")
    ax_t.plot(*envelope(s.time, s.force), "-", color="C0", lw=0.6, label="measured")
    # the zoom: around the largest tracking error below 20 Hz (not a noise spike)
    slow = band_limited(s.force - s.command, s.dt, 0.0, min(20.0, 0.4 / s.dt))
    t_mid = float(s.time[int(np.argmax(np.abs(slow)))])
    zoom = (s.time >= t_mid - 0.5 * ZOOM) & (s.time <= t_mid + 0.5 * ZOOM)
    ax_t.axvspan(float(s.time[zoom][0]), float(s.time[zoom][-1]), color="C0", alpha=0.1, lw=0)
    ax_z.plot(s.time[zoom], s.command[zoom], "k-", lw=0.9, label="command")
    ax_z.plot(s.time[zoom], s.force[zoom], "-", color="C0", lw=0.8, label="measured")
    if s.simulated_force is not None:
        ax_z.plot(
            s.time[zoom], s.simulated_force[zoom], "--", color="C1", lw=0.8, label="simulated"
        )
    fc, ac = fourier_amplitude(s.command, s.dt, smooth_length=True)
    f, a = fourier_amplitude(s.force, s.dt, smooth_length=True)
    k = fc <= F_MAX
    ax_f.plot(fc[k], ac[k], "k-", lw=0.7, label="command")
    ax_f.plot(f[k], a[k], "-", color="C0", lw=0.7, label="measured")
    sel = s.ratio.selected(0.0, F_MAX)
    ax_r.plot(
        s.ratio.frequency[sel],
        s.ratio.ratio[sel],
        ".-",
        color="C0",
        lw=0.7,
        ms=2,
        label="measured",
    )
    if s.simulated_ratio is not None:
        ax_r.plot(
            s.simulated_ratio.frequency[sel],
            s.simulated_ratio.ratio[sel],
            "--",
            color="C1",
            lw=0.8,
            label="simulated",
        )
    from ..posttest.tracking import NEAR_FN

    lo, hi = _ratio_limits(evaluation)
    for y in (lo, hi):  # the verdict bounds the ratio near f_n (the 0.1-Hz bins too)
        if y is not None:
            ax_r.hlines(y, (1 - NEAR_FN) * fn, (1 + NEAR_FN) * fn, color="r", ls=":", lw=0.9)
    ax_r.axhline(1.0, color="0.4", lw=0.6)
    for ax in (ax_f, ax_r):
        ax.axvline(fn, color="C3", ls=":", lw=0.9, label=f"f_n {fn:.3g} Hz")
    ax_t.set(xlabel="time (s)", ylabel="force (kip)")
    axes_title(ax_t, "the whole test (command time)", fontsize=8)
    ax_z.set(xlabel="time (s)", ylabel="force (kip)")
    axes_title(ax_z, f"{ZOOM:g} s around the largest tracking error below 20 Hz", fontsize=8)
    ax_r.sharex(ax_f)
    ax_f.tick_params(labelbottom=False)
    ax_f.set(ylabel="Fourier amplitude (kip*s)", xlim=(0, F_MAX))
    ax_r.set(xlabel="frequency (Hz)", ylabel="force / command (-)", xlim=(0, F_MAX))
    limits = f" (limits {lo:g}-{hi:g} near f_n)" if lo is not None and hi is not None else ""
    axes_title(ax_r, f"Fourier amplitude ratio over 0.1 Hz bins{limits}", fontsize=8)
    finish(axes)
    _title(fig, title)
    return fig


def response_figure(evaluation, title: str = ""):
    """Expected, measured and simulated displacement, and the oscillation left after the
    command (Section 8.5.2) when the record goes on after it."""
    s = _series(evaluation, "evaluation")
    tail = s.tail_time.size > 0
    fig, axes = new_figure(2 if tail else 1, 1, row_height=2.6, title=bool(title))
    ax = axes[0, 0]
    if s.expected_displacement is not None:
        ax.plot(*envelope(s.time, s.expected_displacement), "k-", lw=0.7, label="expected")
    if s.displacement is not None:
        ax.plot(*envelope(s.time, s.displacement), "-", color="C0", lw=0.7, label="measured")
    if s.simulated_displacement is not None:
        ax.plot(
            *envelope(s.time, s.simulated_displacement),
            "--",
            color="C1",
            lw=0.7,
            label="simulated",
        )
    ax.set(xlabel="time (s)", ylabel="displacement (in)")
    axes_title(ax, "structural displacement during the command", fontsize=8)
    if tail:
        ax2 = axes[1, 0]
        ax2.plot(
            *envelope(s.tail_time, s.tail_displacement), "-", color="C0", lw=0.7, label="measured"
        )
        ax2.set(xlabel="time (s)", ylabel="displacement (in)")
        t = evaluation.tail
        what = ""
        if t is not None and t.frequency is not None:
            what = f": {t.frequency:.3g} Hz, {'decays' if t.decays else 'does NOT decay'}"
        axes_title(ax2, f"after the command{what}", fontsize=8)
    finish(axes)
    _title(fig, title)
    return fig


def force_velocity_figure(evaluation, title: str = ""):
    """Measured force against structural velocity over the Eq. (6.1) curves
    A x' = Q(x_v) sqrt(1 - sign(x_v) F/(P_s A)) for spool openings 0.2-1.0 (Fig. 6.7), from
    the flow table, piston area and supply pressure the evaluation was made with."""
    from ..errors import EftError

    s = _series(evaluation, "evaluation")
    a, ps = evaluation.actuator_area, evaluation.supply_pressure
    if s.flow is None or a is None or ps is None:
        raise EftError("the evaluation holds no flow table, piston area or supply pressure")
    fig, axes = new_figure(1, 1, row_height=4.2, title=bool(title))
    ax = axes[0, 0]
    f_lim = 0.999 * ps * a
    forces = np.linspace(-f_lim, f_lim, 201)
    for xv in (0.2, 0.4, 0.6, 0.8, 1.0):
        for sign in (1.0, -1.0):
            q = float(s.flow.flow_at(sign * xv))
            v = q * np.sqrt(np.clip(1.0 - sign * forces / (ps * a), 0.0, None)) / a
            ax.plot(forces, v, color="0.6", lw=0.5)
        ax.annotate(f"{xv:.0%}", (0.0, float(s.flow.flow_at(xv)) / a), fontsize=6, color="0.4")
    if s.velocity is not None:
        ax.plot(*_thinned(s.force, s.velocity), "-", color="C0", lw=0.6, label="measured")
    ax.set(xlabel="actuator force (kip)", ylabel="structural velocity (in/s)")
    axes_title(
        ax, "force against velocity over curves of constant spool opening (Eq. 6.1)", fontsize=8
    )
    finish(axes)
    _title(fig, title)
    return fig


def _thinned(x: np.ndarray, y: np.ndarray, points: int = 4000):
    """Every k-th point of a curve drawn in the x-y plane (no time axis to envelope)."""
    k = max(1, math.ceil(x.size / points))
    return x[::k], y[::k]


def diagnosis_figure(diagnosis, title: str = ""):
    """Force/command ratio: measured, model as run, fitted (the test) and with the proposed
    change, over the sweep and around f_n."""
    s = _series(diagnosis, "diagnosis")
    fn = diagnosis.natural_frequency
    fig, axes = new_figure(2, 1, row_height=2.6, title=bool(title))
    for ax, (lo, hi) in zip(axes[:, 0], ((0.0, 10.0), (0.5 * fn, 1.6 * fn)), strict=True):
        sel = s.measured.selected(lo, hi)
        ax.plot(
            s.measured.frequency[sel],
            s.measured.ratio[sel],
            "k.-",
            lw=0.8,
            ms=3,
            label="measured",
        )
        for curve, style, label in (
            (s.as_run, ":", "model as run"),
            (s.fitted, "--", "fitted (the test)"),
            (s.proposed, "-", "proposed change"),
        ):
            if curve is not None:
                ax.plot(curve.frequency[sel], curve.ratio[sel], style, lw=0.9, label=label)
        ax.axvline(fn, color="C3", lw=0.8, ls=":", label=f"f_n {fn:.3g} Hz")
        ax.axhline(1.0, color="0.4", lw=0.5)
        ax.set(xlabel="frequency (Hz)", ylabel="force / command (-)", xlim=(lo, hi))
    axes_title(axes[0, 0], "Fourier amplitude ratio over 0.1 Hz bins", fontsize=8)
    axes_title(axes[1, 0], "around f_n (Figs. 5.21, 5.24)", fontsize=8)
    finish(axes)
    _title(fig, title)
    return fig


def actuator_figure(result, title: str = ""):
    """Free vibration with the actuator attached and its two fits (Fig. 7.14); load-cell
    force against structural velocity with the regression (Fig. 7.16)."""
    s = _series(result, "actuator-effect result")
    fig, axes = new_figure(2, 1, row_height=2.8, title=bool(title))
    ax, bx = axes[:, 0]
    ax.plot(*envelope(s.time, s.measured), "k-", lw=0.7, label="measured")
    ax.plot(*envelope(s.time_system, s.fitted_system), "--", lw=0.8, label="system fit (F = 0)")
    ax.plot(
        *envelope(s.time_structure, s.fitted_structure),
        ":",
        lw=0.9,
        label="structure fit (F measured)",
    )
    ax.set(
        xlabel="time (s)",
        ylabel=f"{result.response} ({'in' if result.response == 'displacement' else 'in/s'})",
    )
    bx.plot(*_thinned(s.velocity, -s.force), ".", ms=1.5, alpha=0.5, label="measured")
    v = np.linspace(float(np.min(s.velocity)), float(np.max(s.velocity)), 101)
    line = result.actuator_damping * v + np.sign(v) * result.actuator_friction
    bx.plot(v, line, "r-", lw=0.9, label="regression")
    bx.set(xlabel="structural velocity (in/s)", ylabel="resisting force -F (kip)")
    finish(axes)
    _title(fig, title)
    return fig


def compare_figure(result, title: str = ""):
    """EFT against shake table: relative displacement, base shear, and the hysteresis loops."""
    s = _series(result, "comparison")
    fig, axes = new_figure(3, 2, row_height=2.4, width=10.0, title=bool(title))
    pairs = [
        ("displacement", "displacement (in)"),
        ("base_shear", "base shear (kip)"),
        ("velocity", "velocity (in/s)"),
    ]
    for row, (key, label) in enumerate(pairs):
        ax = axes[row, 0]
        for name, tr, style in (("shake table", s.table, "-"), ("EFT", s.eft, "--")):
            if key in tr:
                ax.plot(*envelope(s.time, tr[key]), style, lw=0.7, label=name)
        ax.set(xlabel="time (s)", ylabel=label)
    loops = [
        ("displacement", "base_shear", "displacement (in)", "base shear (kip)"),
        ("velocity", "damper_force", "velocity (in/s)", "damper force (kip)"),
    ]
    for row, (xk, yk, xl, yl) in enumerate(loops):
        ax = axes[row, 1]
        for name, tr, style in (("shake table", s.table, "-"), ("EFT", s.eft, "--")):
            if xk in tr and yk in tr:
                ax.plot(*_thinned(tr[xk], tr[yk]), style, lw=0.6, label=name)
        ax.set(xlabel=xl, ylabel=yl)
    axes[2, 1].set_visible(False)
    finish(axes)
    _title(fig, title)
    return fig


__all__ = [
    "actuator_figure",
    "compare_figure",
    "diagnosis_figure",
    "force_velocity_figure",
    "response_figure",
    "tracking_figure",
]
