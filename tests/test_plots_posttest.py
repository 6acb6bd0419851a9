"""Figures of a recorded test (eftcli.plots.posttest): each function returns a Figure made
without pyplot and without choosing a backend (the report embeds them), with the thesis's
panels; write_png saves one atomically."""

from __future__ import annotations

import posttest_cases as pc
import pytest


@pytest.fixture(scope="module")
def evaluation(tmp_path_factory):
    from eftcli.force_commands import read_command
    from eftcli.posttest.recorded import import_test
    from eftcli.posttest.tracking import evaluate_test

    case = pc.ours("delay_3ms", tmp_path_factory.mktemp("plots"), noise=0.0)
    rec = import_test(case.csv, read_command(case.command), pc.cfg())
    return evaluate_test(rec, pc.cfg(), flow=pc.flow())


def test_figures_are_figures(evaluation, tmp_path):
    from matplotlib.figure import Figure

    from eftcli.plots.posttest import (
        force_velocity_figure,
        response_figure,
        tracking_figure,
        write_png,
    )

    figs = [
        tracking_figure(evaluation, "t"),
        response_figure(evaluation),
        force_velocity_figure(evaluation, pc.cfg(), pc.flow()),
    ]
    assert all(isinstance(f, Figure) for f in figs)
    assert len(figs[0].axes) == 4 and len(figs[1].axes) == 2  # a tail after the command
    ax = figs[0].axes[3]
    assert ax.get_ylabel() == "force / command" and len(ax.lines) >= 3  # measured, simulated, f_n
    path = write_png(figs[0], tmp_path / "t.png")
    assert path.stat().st_size > 10000


def test_no_backend_is_chosen(evaluation, tmp_path):
    """The figures are made without pyplot: no figure manager is registered, the canvas is
    the backend-neutral base one, and saving does not attach a GUI canvas."""
    from matplotlib._pylab_helpers import Gcf
    from matplotlib.backend_bases import FigureCanvasBase

    from eftcli.plots.posttest import tracking_figure, write_png

    before = len(Gcf.figs)
    fig = tracking_figure(evaluation)
    assert type(fig.canvas) is FigureCanvasBase
    write_png(fig, tmp_path / "f.png")
    assert len(Gcf.figs) == before
