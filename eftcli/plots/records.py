"""Figures of ground-motion commands: force history and Fourier amplitude (Figs. 6.3-6.6)."""

from __future__ import annotations

import os
from pathlib import Path

from ..data import Trace
from . import new_figure, save_figure


def plot_command(
    trace: Trace, path: str | os.PathLike[str], title: str = "", overwrite: bool = False
) -> Path:
    """Write a two-panel PNG: the command (kip) against time and its Fourier amplitude up to 20 Hz."""
    from ..force_commands import fourier_amplitude

    fig, (ax1, ax2) = new_figure(2, 1, figsize=(8.0, 6.0))
    ax1.plot(trace.times(), trace.samples, lw=0.8)
    ax1.set_xlabel("time (s)")
    ax1.set_ylabel(f"{trace.name or 'value'} ({trace.units})")
    ax1.set_title(title or Path(trace.provenance.source).name)
    ax1.grid(True, alpha=0.3)
    f, amp = fourier_amplitude(trace)
    keep = f <= 20.0
    ax2.plot(f[keep], amp[keep], lw=0.8)
    ax2.set_xlabel("frequency (Hz)")
    ax2.set_ylabel(f"Fourier amplitude ({trace.units}*s)")
    ax2.grid(True, alpha=0.3)
    return save_figure(fig, path, overwrite)
