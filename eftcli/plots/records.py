"""Figure of an effective-force command: force history and Fourier amplitude (Figs. 6.3-6.6)."""

from __future__ import annotations

from pathlib import Path

from ..data import Trace
from . import axes_title, envelope, finish, new_figure


def command_figure(trace: Trace, title: str = "", natural_frequency: float | None = None):
    """The command (kip) against time and its Fourier amplitude up to 20 Hz.

    Parameters
    ----------
    trace : Trace
        The effective-force command, kip.
    title : str
        Figure title (default: the command's source file name).
    natural_frequency : float, optional
        The structure's f_n (Hz), marked on the spectrum: the band the command excites most.
    """
    from ..force_commands import fourier_amplitude

    fig, axes = new_figure(2, 1, row_height=2.7)
    ax1, ax2 = axes[:, 0]
    ax1.plot(*envelope(trace.times(), trace.samples), "k-", lw=0.7)
    ax1.set_xlabel("time (s)")
    ax1.set_ylabel(f"{trace.name or 'force'} ({trace.units})")
    peak, t_peak = trace.peak()
    axes_title(
        ax1,
        f"{title or Path(trace.provenance.source).name}: peak {peak:.4g} {trace.units} at "
        f"{t_peak:.3g} s",
        fontsize=9,
    )
    f, amp = fourier_amplitude(trace.samples, trace.dt)
    keep = f <= 20.0
    ax2.plot(f[keep], amp[keep], "k-", lw=0.8)
    if natural_frequency:
        ax2.axvline(
            natural_frequency, color="C3", ls=":", lw=1.0, label=f"f_n = {natural_frequency:.3g} Hz"
        )
    ax2.set_xlim(0.0, 20.0)
    ax2.set_xlabel("frequency (Hz)")
    ax2.set_ylabel(f"Fourier amplitude ({trace.units}*s)")
    finish(axes)
    return fig


__all__ = ["command_figure"]
