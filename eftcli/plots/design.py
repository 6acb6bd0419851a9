"""Figure of the design step: maximum P gain against leakage (Fig. 7.2) and the pole map."""

from __future__ import annotations

import numpy as np

from . import axes_title, finish, new_figure


def gain_figure(design):
    """The Fig. 7.2 curve (when computed) and the pole map of the P-only model at the gain.

    Parameters
    ----------
    design : eftcli.design.stability.GainDesign
        The result of ``eft design gain`` (or read back from the campaign file).

    Returns
    -------
    matplotlib.figure.Figure
        Left (with a leakage curve): the largest stable G_p against C_l, of the P-only
        model of Appendix 3 (the thesis's Fig. 7.2) and of the loop as run (PD controller,
        the DSP's start-up and the compensated loop: the limit ``eft check`` applies), the
        system file's G_p and C_l.  Right: the poles of the P-only model at G_p, those in
        the right half-plane in red; the title gives both verdicts.
    """
    result, curve = design.result, design.curve
    ncols = 2 if curve is not None else 1
    fig, axes = new_figure(1, ncols, width=5.0 * ncols, row_height=4.1, top=0.6)
    axes = axes[0]
    if curve is not None:
        ax = axes[0]
        ax.plot(curve.leakage, curve.max_p_gain, "k-o", ms=3, lw=1.0, label="P only (Fig. 7.2)")
        if curve.max_p_gain_as_run is not None:
            ax.plot(
                curve.leakage, curve.max_p_gain_as_run, "-s", color="C0", ms=3, lw=1.0,
                label="loop as run (eft check)",
            )  # fmt: skip
        ax.axvline(result.leakage, color="0.5", ls="--", lw=0.8, label=f"C_l = {result.leakage:g}")
        ax.axhline(result.p_gain, color="C3", ls=":", lw=1.0, label=f"G_p = {result.p_gain:.4g}")
        ax.set_xlabel("proportional leakage C_l (in^3/s/ksi)")
        ax.set_ylabel("maximum controller P gain G_p (-)")
        axes_title(ax, "Maximum P gain against leakage (Fig. 7.2)", fontsize=9)
        ax.legend(fontsize=7, loc="upper left")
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
                fontsize=7,
            )
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_xlabel("real part (rad/s)")
    ax.set_ylabel("imaginary part (rad/s)")
    as_run = "stable" if result.stable else "UNSTABLE"
    limit = "" if result.p_gain_limit is None else f", limit {result.p_gain_limit:.4g}"
    axes_title(
        ax,
        f"Poles at G_p = {result.p_gain:.4g}, P-only model: "
        f"{'stable' if result.stable_p_only else 'unstable'}\nloop as run: {as_run}{limit}",
        fontsize=9,
    )
    finish(axes, legend=None)
    return fig


__all__ = ["gain_figure"]
