"""Figures in the style of the thesis: one function per lab step, returning a Figure.

Each step has one figure function (``valve_figure``, ``flow_figure``, ``stiffness_figure``,
``damping_figure``, ``gain_figure``, ``command_figure``, ``rehearsal_figure``) that takes the
step's result and returns a :class:`matplotlib.figure.Figure`; the command's ``--plot`` saves
it with :func:`save_figure` and the campaign report embeds it with :func:`png_bytes`, so both
show the same figure.  Figures are made with matplotlib's object-oriented API (imported
lazily), never through ``pyplot``: the library never chooses or changes the matplotlib
backend (a notebook keeps its own), and figures can be drawn from several threads at once.
The ``eft`` command chooses the non-interactive Agg backend for itself.

Speed (the report draws nine figures): the axes are placed with fixed margins in inches
(:func:`new_figure`), not by a layout engine, which would lay the figure out twice per save;
long time histories are drawn through :func:`envelope` (the smallest and largest sample of
each pixel-wide bucket: the drawn line is the same, peaks included, with a few thousand
points instead of tens of thousands); legends have fixed places (``loc="best"`` searches
every data point).
"""

from __future__ import annotations

import io
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

#: Margins of :func:`new_figure`, inches: left, right, bottom, top, between rows, between columns.
MARGINS = {"left": 0.85, "right": 0.25, "bottom": 0.5, "top": 0.35, "hspace": 0.62, "wspace": 0.8}
#: Points kept by :func:`envelope` by default: about two per pixel of a figure 8 in wide at 110 dpi.
ENVELOPE_POINTS = 2000
#: Resolution of the PNG files the commands write (``--plot``) and of the report's images.
DPI = 110


def new_figure(
    nrows: int = 1,
    ncols: int = 1,
    *,
    width: float = 8.0,
    row_height: float = 2.6,
    height_ratios: list[float] | None = None,
    title: bool = False,
    sharex: bool = False,
    **margins: float,
):
    """A figure and its grid of axes (as ``pyplot.subplots`` does, without pyplot).

    The axes are placed with fixed margins in inches (:data:`MARGINS`, overridden by
    keyword), so no layout engine runs when the figure is drawn.

    Parameters
    ----------
    nrows, ncols : int
        The grid.
    width : float
        Figure width, inches.
    row_height : float
        Height of one row (axes and its share of the margins), inches.
    height_ratios : list of float, optional
        Relative heights of the rows.
    title : bool
        Leave room at the top for a figure title (``fig.suptitle``).
    sharex : bool
        The rows share their x axis; only the bottom row is labelled (and the rows are
        closer together).
    **margins : float
        ``left``, ``right``, ``bottom``, ``top``, ``hspace``, ``wspace`` in inches.

    Returns
    -------
    (Figure, numpy.ndarray of Axes)
        The axes as a 2-D array ``[row, column]``.
    """
    from matplotlib.figure import Figure

    m = {**MARGINS, **({"hspace": 0.3} if sharex else {}), **margins}
    if title:
        m["top"] += 0.3
    height = row_height * nrows
    fig = Figure(figsize=(width, height))
    ax_h = max((height - m["top"] - m["bottom"] - (nrows - 1) * m["hspace"]) / nrows, 0.3)
    ax_w = max((width - m["left"] - m["right"] - (ncols - 1) * m["wspace"]) / ncols, 0.3)
    fig.subplots_adjust(
        left=m["left"] / width,
        right=1.0 - m["right"] / width,
        bottom=m["bottom"] / height,
        top=1.0 - m["top"] / height,
        hspace=m["hspace"] / ax_h,
        wspace=m["wspace"] / ax_w,
    )
    gridspec = {"height_ratios": height_ratios} if height_ratios else None
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=sharex, gridspec_kw=gridspec)
    return fig, axes


def envelope(x: np.ndarray, y: np.ndarray, points: int = ENVELOPE_POINTS):
    """The samples of ``(x, y)`` that a line plot of ``points`` pixels can show.

    ``y`` is cut into ``points / 2`` buckets of consecutive samples and each bucket's
    smallest and largest sample are kept, in their order: the line drawn through them
    covers the same pixels as the full record (every peak is kept exactly).  Records of at
    most ``points`` samples are returned as they are.
    """
    x = np.asarray(x)
    y = np.asarray(y)
    n = y.size
    if n <= points or points < 4:
        return x, y
    k = math.ceil(n / (points // 2))
    m = n // k
    block = y[: m * k].reshape(m, k)
    lo, hi = block.argmin(axis=1), block.argmax(axis=1)
    start = np.arange(m) * k
    idx = np.column_stack([start + np.minimum(lo, hi), start + np.maximum(lo, hi)]).ravel()
    if m * k < n:  # the samples left over after the last full bucket
        rest = np.arange(m * k, n)
        tail = rest[[int(np.argmin(y[rest])), int(np.argmax(y[rest]))]]
        idx = np.concatenate([idx, np.sort(tail)])
    return x[idx], y[idx]


def axes_title(ax: Any, text: str, **kwargs: Any) -> None:
    """An axes title at a fixed place above the axes (9 pt): matplotlib would otherwise
    measure every axes' tick labels at each draw to keep titles clear of them."""
    kwargs.setdefault("fontsize", 9)
    ax.set_title(text, y=1.0, pad=4.0, **kwargs)


def finish(axes: Any, legend: str | None = "upper right") -> None:
    """Grid lines on every axes, a legend (at ``legend``) where lines are labelled, and
    logarithmic axes ticked at 1, 2 and 5 per decade with plain numbers (no minor ticks:
    each tick is an object to lay out, and the default labels are typeset as mathematics)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    plain = FuncFormatter(lambda x, _pos: f"{x:g}")
    for ax in np.ravel(axes):
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log":
                axis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
                axis.set_minor_locator(NullLocator())
                axis.set_major_formatter(plain)
        ax.grid(True, alpha=0.3, lw=0.5)
        if legend and ax.get_legend_handles_labels()[0]:
            ax.legend(loc=legend, fontsize=7)


def png_bytes(fig: Any, dpi: int = DPI) -> bytes:
    """The figure as PNG bytes (for the report, which embeds them)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def save_figure(
    fig: Any, path: str | os.PathLike[str], overwrite: bool = False, dpi: int = DPI
) -> Path:
    """Save ``fig`` atomically as PNG to ``path`` (never half-written)."""
    from ..fileio import atomic_path

    with atomic_path(path, overwrite) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return Path(path)


__all__ = [
    "DPI",
    "ENVELOPE_POINTS",
    "MARGINS",
    "axes_title",
    "envelope",
    "finish",
    "new_figure",
    "png_bytes",
    "save_figure",
]
