"""Figures of the design step: maximum P gain against leakage (Fig. 7.2) and the pole map."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from . import new_figure, save_figure


def plot_gain(design, path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Write the Fig. 7.2 curve (when computed) and the pole map at the chosen gain.

    Parameters
    ----------
    design : eftcli.design.stability.GainDesign
    path : path-like
        PNG file.
    overwrite : bool
        Replace an existing file.
    """
    result, curve = design.result, design.curve
    ncols = 2 if curve is not None else 1
    fig, axes = new_figure(1, ncols, figsize=(5.0 * ncols, 3.8))
    axes = np.atleast_1d(axes)
    if curve is not None:
        ax = axes[0]
        ax.plot(curve.leakage, curve.max_p_gain, "k-o", ms=3)
        ax.axvline(result.leakage, color="0.5", ls="--", lw=0.8, label=f"C_l = {result.leakage:g}")
        ax.axhline(result.p_gain, color="0.5", ls=":", lw=0.8, label=f"G_p = {result.p_gain:.4g}")
        ax.legend(fontsize=8, loc="upper left")
        ax.set_xlabel("proportional leakage C_l (in^3/s/ksi)")
        ax.set_ylabel("maximum controller P gain G_p (-)")
        ax.set_title("Maximum P gain vs leakage (Fig. 7.2)")
        ax.grid(True, lw=0.3)
    ax = axes[-1]
    poles = result.pole_list()
    re = np.array([p.real for p in poles])
    im = np.array([p.imag for p in poles])
    rhp = re >= 0
    ax.plot(re[~rhp], im[~rhp], "kx", ms=7, label="left half-plane")
    if np.any(rhp):
        ax.plot(re[rhp], im[rhp], "rx", ms=9, mew=2, label="right half-plane (unstable)")
    for x, y, pole in zip(re, im, poles, strict=True):
        if y > 0:
            ax.annotate(
                f"{pole.frequency_hz:.1f} Hz",
                (x, y),
                textcoords="offset points",
                xytext=(-8, 6),
                ha="right",
                fontsize=8,
            )
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_xlabel("real part (rad/s)")
    ax.set_ylabel("imaginary part (rad/s)")
    ax.set_title(
        f"Poles at G_p = {result.p_gain:.4g}, P only ({'stable' if result.stable else 'unstable'})"
    )
    ax.grid(True, lw=0.3)
    return save_figure(fig, path, overwrite)
