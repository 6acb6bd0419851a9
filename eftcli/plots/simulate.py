"""Figure of a rehearsal (``eft simulate``) in the thesis's style: a zoom window of force
against command (Figs. 5.13, 5.16: "only a portion of the response in the time domain ... to
facilitate the comparison"), their Fourier amplitudes and the force/command Fourier ratio
(Fig. 5.17), the spool opening over the whole run and the structural response against the
expected one (Figs. 6.15, 6.17)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..limits import MAX_SPOOL_OPENING
from . import axes_title, envelope, finish, new_figure

#: Length of the time window shown in full detail, s (Fig. 5.16 shows 4 s).
ZOOM_WINDOW = 4.0
#: Bins of the force/command Fourier ratio, Hz (as the simulator's summary computes it).
RATIO_BIN = 0.1


def _zoom(t: np.ndarray, spool: np.ndarray) -> tuple[float, float]:
    """A :data:`ZOOM_WINDOW` around the largest spool demand of the command (t >= 0)."""
    during = t >= 0.0
    k = int(np.argmax(np.where(during, np.abs(spool), -1.0)))
    half = 0.5 * ZOOM_WINDOW
    lo = max(float(t[k]) - half, 0.0 if during.any() else float(t[0]))
    hi = min(lo + ZOOM_WINDOW, float(t[-1]))
    return max(hi - ZOOM_WINDOW, float(t[0])), hi


def rehearsal_figure(
    runs: Sequence[tuple[str, Any, float]],
    *,
    natural_frequency: float | None = None,
    expected: Any = None,
    expected_peak: float | None = None,
    title: str = "",
):
    """Force tracking, spool demand and response of one or more rehearsals of a command.

    Parameters
    ----------
    runs : sequence of (label, Run, startup)
        Each simulated run (:class:`eftcli.data.Run` with the channels ``command``,
        ``force`` and ``spool``, and ``displacement`` when present) with its label and the
        DSP start-up before the command, s.  Times are drawn in the command's time (the
        start-up is negative).
    natural_frequency : float, optional
        f_n of the structure, Hz, marked on the spectra.
    expected : object with ``time`` and ``displacement``, optional
        The expected response (:func:`eftcli.response.expected_response`), drawn dashed.
    expected_peak : float, optional
        Without ``expected``: its peak |x|, in, drawn as +- lines.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Rows: the zoom window (:data:`ZOOM_WINDOW` around the largest spool demand), the
        Fourier amplitudes, their ratio over :data:`RATIO_BIN`-wide bins where the command
        has content (10% of its largest bin, as the summary's ``min_ratio``), the spool
        opening of the whole run against the 60% limit, and the displacement.
    """
    from ..force_commands import fourier_amplitude
    from ..simulate.results import smoothed_ratio

    has_x = "displacement" in runs[0][1].channels
    nrows = 5 if has_x else 4
    fig, axes = new_figure(nrows, 1, row_height=2.2, title=bool(title))
    ax_z, ax_f, ax_r, ax_s = axes[:4, 0]
    _, first, startup0 = runs[0]
    t0 = first.times() - startup0
    lo, hi = _zoom(t0, first.channels["spool"])
    win = (t0 >= lo) & (t0 <= hi)
    ax_z.plot(t0[win], first.channels["command"][win], "k-", lw=1.2, label="command")
    ratios = [
        smoothed_ratio(run.channels["force"], run.channels["command"], run.dt, RATIO_BIN)
        for _, run, _ in runs
    ]
    centres, _, content = ratios[0]
    has = content >= 0.1 * float(content.max())
    # up to a little beyond the command's content (a 0-10 Hz sweep: 12 Hz), at most 20 Hz
    f_hi = min(20.0, max(2.0, 1.2 * float(centres[has].max()))) if has.any() else 12.0
    fc, ac = fourier_amplitude(first.channels["command"], first.dt, smooth_length=True)
    keep = fc <= f_hi
    ax_f.plot(fc[keep], ac[keep], "k-", lw=1.0, label="command")
    for i, ((label, run, startup), (c, ratio, cont)) in enumerate(zip(runs, ratios, strict=True)):
        colour = f"C{i % 10}"
        t = run.times() - startup
        ch = run.channels
        w = (t >= lo) & (t <= hi)
        ax_z.plot(t[w], ch["force"][w], "--", color=colour, lw=0.9, label=f"force ({label})")
        f, a = fourier_amplitude(ch["force"], run.dt, smooth_length=True)
        k = f <= f_hi
        ax_f.plot(f[k], a[k], "--", color=colour, lw=0.8, label=f"force ({label})")
        sel = (c <= f_hi) & (cont >= 0.1 * float(cont.max())) & np.isfinite(ratio)
        ax_r.plot(c[sel], ratio[sel], ".-", color=colour, ms=2, lw=0.7, label=label)
        ax_s.plot(*envelope(t, 100.0 * ch["spool"]), "-", color=colour, lw=0.6, label=label)
        if has_x:
            axes[4, 0].plot(
                *envelope(t, ch["displacement"]),
                "-",
                color=colour,
                lw=0.7,
                label=f"simulated ({label})",
            )
    ax_z.set(xlabel="time (s)", ylabel="force (kip)", xlim=(lo, hi))
    axes_title(
        ax_z, f"force against command, {hi - lo:.3g} s around the largest spool demand", fontsize=8
    )
    # the spectra share their frequency axis, labelled below the ratio
    ax_r.sharex(ax_f)
    ax_f.tick_params(labelbottom=False)
    ax_f.set(ylabel="Fourier amplitude (kip*s)", xlim=(0, f_hi))
    ax_r.axhline(1.0, color="0.4", lw=0.8)
    ax_r.set(xlabel="frequency (Hz)", ylabel="force / command (-)", xlim=(0, f_hi))
    axes_title(
        ax_r,
        f"Fourier amplitude ratio over {RATIO_BIN:g} Hz bins where the command has content "
        "(Fig. 5.17)",
        fontsize=8,
    )
    if natural_frequency:
        for ax in (ax_f, ax_r):
            ax.axvline(
                natural_frequency,
                color="C3",
                ls=":",
                lw=1.0,
                label=f"f_n {natural_frequency:.3g} Hz",
            )
    limit = 100.0 * MAX_SPOOL_OPENING.value
    for sign in (-1.0, 1.0):
        ax_s.axhline(sign * limit, color="r", ls=":", lw=0.8)
    peaks = [100.0 * float(np.max(np.abs(run.channels["spool"]))) for _, run, _ in runs]
    top = max(1.15 * limit, 1.1 * max(peaks))
    ax_s.set(xlabel="time (s)", ylabel="spool opening (%)", ylim=(-top, top))
    ax_s.axvspan(lo, hi, color="C0", alpha=0.08, lw=0)
    if startup0 > 0:
        ax_s.axvspan(-startup0, 0.0, color="0.5", alpha=0.12, lw=0)
        ax_s.text(-startup0, top, " DSP start-up (no compensation)", fontsize=7, va="top")
    if has_x:
        ax_x = axes[4, 0]
        if expected is not None:
            ax_x.plot(
                *envelope(expected.time, expected.displacement), "k--", lw=0.7, label="expected"
            )
        elif expected_peak is not None:
            for sign in (-1.0, 1.0):
                ax_x.axhline(sign * expected_peak, color="k", ls="--", lw=0.7,
                             label="expected peak" if sign > 0 else None)  # fmt: skip
        ax_x.sharex(ax_s)  # the whole run's time axis, labelled below the displacement
        ax_s.tick_params(labelbottom=False)
        ax_s.set_xlabel("")
        ax_x.set(xlabel="time (s)", ylabel="displacement (in)")
    finish(axes)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def simulation_inputs(rehearsal: Any, cfg: Any, command: Any) -> dict[str, Any]:
    """The arguments of :func:`rehearsal_figure` for the runs of ``eft simulate``.

    Parameters
    ----------
    rehearsal : eftcli.simulate.results.Rehearsal
        The simulated runs (one per compensation level).
    cfg : SystemConfig
        The system file (f_n and the expected response of the structure alone).
    command : Trace
        The force command, kip.
    """
    from ..response import expected_response

    return {
        "runs": [
            (label, r.run, r.settings.startup)
            for label, r in zip(rehearsal.labels, rehearsal.results, strict=True)
        ],
        "natural_frequency": cfg.natural_frequency_hz(),
        "expected": expected_response(cfg, command),
    }


__all__ = ["RATIO_BIN", "ZOOM_WINDOW", "rehearsal_figure", "simulation_inputs"]
