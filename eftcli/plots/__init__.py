"""Figures in the style of the thesis, one module per lab step.

Every function takes results and returns nothing but the written file.  Figures are made
with matplotlib's object-oriented :class:`~matplotlib.figure.Figure` (imported lazily), not
through ``pyplot``: the library never chooses or changes the matplotlib backend (a notebook
keeps its own), and figures can be drawn from several threads at once.  The ``eft``
command chooses the non-interactive Agg backend for itself.

Inside :func:`figures_in_background` (``eft run`` uses it) :func:`save_figure` writes each
figure from a forked child process while the caller goes on to its next step, on a CPU that
would otherwise be idle; leaving the block waits for every figure.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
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


def _write(fig: Any, path: str | os.PathLike[str], overwrite: bool) -> None:
    from ..fileio import atomic_path

    with atomic_path(path, overwrite) as tmp:
        fig.savefig(tmp, format="png", dpi=110)


class _Background:
    """The figures being written by child processes: (pid, path), oldest first."""

    def __init__(self, children: int) -> None:
        self.children = children
        self.pending: list[tuple[int, Path]] = []
        self.failed: list[Path] = []

    def wait(self, at_most: int) -> None:
        """Wait until at most ``at_most`` figures are still being written."""
        while len(self.pending) > at_most:
            pid, path = self.pending.pop(0)
            _, status = os.waitpid(pid, 0)
            if os.waitstatus_to_exitcode(status) != 0:
                self.failed.append(path)

    def write(self, fig: Any, path: Path, overwrite: bool) -> None:
        import gc

        self.wait(self.children - 1)
        gc.freeze()  # the child's collections then leave the parent's objects (and pages) alone
        pid = os.fork()
        if pid:
            gc.unfreeze()
        if pid == 0:  # the child: render, write, leave without the parent's clean-up
            code = 1
            try:
                _write(fig, path, overwrite)
                code = 0
            except BaseException as exc:  # noqa: BLE001 - reported by the parent, by path
                os.write(2, f"error: figure {path}: {exc}\n".encode(errors="replace"))
            finally:
                os._exit(code)
        self.pending.append((pid, path))


_background: _Background | None = None


@contextmanager
def figures_in_background(children: int | None = None) -> Iterator[None]:
    """Write the figures of :func:`save_figure` from forked child processes in this block.

    Parameters
    ----------
    children : int or None
        Figures written at once; default the idle CPUs but one (:func:`eftcli.parallel.idle_cpus`:
        the caller keeps one).  With none to spare, no fork, or other threads running (a fork
        would copy their locks), figures are written in this process as usual.

    Raises
    ------
    OSError
        On leaving the block, naming the figures a child failed to write (each written
        atomically: no half-written file).
    """
    global _background
    from ..parallel import idle_cpus

    n = idle_cpus() - 1 if children is None else children
    if _background is not None or n < 1 or not hasattr(os, "fork"):
        yield
        return
    _background = _Background(n)
    try:
        yield
    except BaseException:
        _background.wait(0)
        raise
    finally:
        done, _background = _background, None
    done.wait(0)
    if done.failed:
        raise OSError(f"figures not written: {', '.join(str(p) for p in done.failed)}")


def save_figure(fig: Any, path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Save ``fig`` atomically as PNG to ``path`` (from a child process inside
    :func:`figures_in_background`)."""
    if _background is not None and threading.active_count() == 1:
        _background.write(fig, Path(path), overwrite)
    else:
        _write(fig, path, overwrite)
    return Path(path)
