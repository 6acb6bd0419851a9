"""Figures in the style of the thesis, one module per lab step.

Every function takes results and returns nothing but the written file; matplotlib
is imported lazily with the non-interactive Agg backend.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any


def new_figure(nrows: int = 1, ncols: int = 1, **kwargs: Any):
    """Create a matplotlib figure and axes with the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kwargs.setdefault("figsize", (8.0, 3.2 * nrows))
    kwargs.setdefault("constrained_layout", True)
    return plt.subplots(nrows, ncols, **kwargs)


def save_figure(fig: Any, path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Save ``fig`` atomically as PNG to ``path`` and close it."""
    import matplotlib.pyplot as plt

    from ..fileio import atomic_path

    try:
        with atomic_path(path, overwrite) as tmp:
            fig.savefig(tmp, format="png", dpi=110)
    finally:
        plt.close(fig)
    return Path(path)
