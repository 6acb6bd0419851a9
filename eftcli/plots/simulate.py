"""Figures of ``eft simulate`` in the thesis's style: force against command in time and in
Fourier amplitude (Figs. 5.13, 5.16, 5.17), spool opening, and the structural response
against the expected one (Figs. 6.15, 6.17)."""

from __future__ import annotations

import os
from pathlib import Path


def plot_simulation(
    rehearsal,
    command,
    path: str | os.PathLike[str],
    *,
    cfg=None,
    title: str = "",
    overwrite: bool = False,
) -> Path:
    """Write the simulation figure.

    Parameters
    ----------
    rehearsal : eftcli.simulate.results.Rehearsal
        The simulated runs (each drawn; the first is used for the response panel).
    command : eftcli.data.Trace
        The force command, kip.
    path : path-like
        PNG file.
    cfg : SystemConfig or None
        When given, the expected displacement (structure alone under the command) is drawn.
    title : str
        Figure title.
    overwrite : bool
        Replace an existing file.
    """
    from ..simulate.results import fourier_amplitude
    from . import new_figure, save_figure

    fig, axes = new_figure(4, 1, figsize=(8.0, 11.0))
    ax_t, ax_f, ax_s, ax_x = axes
    first = rehearsal.results[0]
    t = first.run.times()
    ax_t.plot(t, first.run.channels["command"], "k-", lw=0.8, label="command")
    for label, res in zip(rehearsal.labels, rehearsal.results, strict=True):
        ax_t.plot(res.run.times(), res.run.channels["force"], lw=0.8, label=f"force ({label})")
        f, a = fourier_amplitude(res.run.channels["force"], res.run.dt)
        ax_f.plot(f, a, lw=0.8, label=f"force ({label})")
        ax_s.plot(res.run.times(), res.run.channels["spool"], lw=0.8, label=label)
    f, a = fourier_amplitude(first.run.channels["command"], first.run.dt)
    ax_f.plot(f, a, "k-", lw=0.8, label="command")
    # a 4-s window around the largest spool demand, as the thesis shows 4-8 s (Fig. 5.13)
    k = int(abs(first.run.channels["spool"]).argmax())
    t_mid = float(t[k])
    ax_t.set(xlabel="time (s)", ylabel="force (kip)", xlim=(max(t_mid - 2.0, t[0]), t_mid + 2.0))
    ax_f.set(xlabel="frequency (Hz)", ylabel="Fourier amplitude (kip*s)", xlim=(0, 12))
    ax_s.set(xlabel="time (s)", ylabel="spool opening (fraction)")
    ax_x.plot(t, first.run.channels["displacement"], lw=0.8, label="simulated")
    if cfg is not None:
        from ..response import expected_response

        exp = expected_response(cfg, command)
        ax_x.plot(exp.time, exp.displacement, "k--", lw=0.8, label="expected")
    ax_x.set(xlabel="time (s)", ylabel="displacement (in)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    if title:
        fig.suptitle(title)

    return save_figure(fig, path, overwrite)
