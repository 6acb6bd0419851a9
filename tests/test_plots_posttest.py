"""Figures of a recorded test (eftcli.plots.posttest): each function returns a Figure made
without pyplot and without choosing a backend (the report embeds them), with the thesis's
panels; write_png saves one atomically."""

from __future__ import annotations

import subprocess
import sys
import textwrap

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


def test_no_backend_is_chosen():
    """Building and saving a figure imports neither pyplot nor a backend module."""
    code = textwrap.dedent(
        """
        import sys, numpy as np
        from types import SimpleNamespace as NS
        from eftcli.plots.posttest import diagnosis_figure, write_png
        f = np.arange(0.05, 12, 0.1)
        c = NS(frequency=f, ratio=1 + 0.1 * np.sin(f), content=np.ones_like(f))
        fig = diagnosis_figure(NS(series=NS(measured=c, as_run=c, fitted=c, proposed=None, natural_frequency=1.58)))
        write_png(fig, sys.argv[1])
        print("matplotlib.pyplot" in sys.modules, any(m.startswith("matplotlib.backends.backend_") and
              not m.endswith(("agg", "bases")) for m in sys.modules))
        """
    )
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run(
            [sys.executable, "-c", code, f"{d}/f.png"], capture_output=True, text=True, check=True
        )
    assert out.stdout.split() == ["False", "False"]
