"""Figures in the style of the thesis, one module per lab step.

Every function takes results and returns nothing but the written file.  Figures are made
with matplotlib's object-oriented :class:`~matplotlib.figure.Figure` (imported lazily), not
through ``pyplot``: the library never chooses or changes the matplotlib backend (a notebook
keeps its own), and figures can be drawn from several threads at once.  The ``eft``
command chooses the non-interactive Agg backend for itself.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

#: Keyword arguments of :func:`new_figure` that belong to the figure, not to its axes grid.
_FIGURE_KEYS = ("figsize", "dpi", "constrained_layout", "layout", "facecolor")


def new_figure(nrows: int = 1, ncols: int = 1, **kwargs: Any):
    """Create a figure and its axes (as ``pyplot.subplots`` does, without pyplot).

    Figure keywords (``figsize``, ``dpi``, ``constrained_layout``...) go to the figure, the
    others (``sharex``, ``squeeze``, ``gridspec_kw``...) to :meth:`Figure.subplots`.
    """
    from matplotlib.figure import Figure

    kwargs.setdefault("figsize", (8.0, 3.2 * nrows))
    kwargs.setdefault("constrained_layout", True)
    fig_kw = {k: kwargs.pop(k) for k in _FIGURE_KEYS if k in kwargs}
    fig = Figure(**fig_kw)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def save_figure(fig: Any, path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Save ``fig`` atomically as PNG to ``path``."""
    from ..fileio import atomic_path

    with atomic_path(path, overwrite) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    return Path(path)
