"""Figures of a recorded test (eftcli.plots.posttest): each function returns a Figure made
as every figure of eftcli.plots is - without pyplot or a backend, with fixed margins (no
layout engine), long records thinned to their envelope - and the same figure is drawn
again from what the campaign file keeps of the evaluation and the diagnosis."""

from __future__ import annotations

import numpy as np
import posttest_cases as pc
import pytest

from eftcli import store


@pytest.fixture(scope="module")
def evaluation(tmp_path_factory):
    from eftcli.force_commands import read_command
    from eftcli.posttest.recorded import import_test
    from eftcli.posttest.tracking import evaluate_test

    case = pc.ours("delay_3ms", tmp_path_factory.mktemp("plots"), noise=0.0)
    rec = import_test(case.csv, read_command(case.command), pc.cfg())
    return evaluate_test(rec, pc.cfg(), flow=pc.flow())


def _lines(fig) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(ln.get_xdata(), ln.get_ydata()) for ax in fig.axes for ln in ax.lines]


def test_figures_follow_the_figure_convention(evaluation, tmp_path):
    from matplotlib.figure import Figure

    from eftcli.plots import DPI, ENVELOPE_POINTS, save_figure
    from eftcli.plots.posttest import force_velocity_figure, response_figure, tracking_figure

    figs = [
        tracking_figure(evaluation, "t"),
        response_figure(evaluation),
        force_velocity_figure(evaluation),
    ]
    assert all(isinstance(f, Figure) for f in figs)
    assert all(f.get_layout_engine() is None for f in figs)  # fixed margins, no layout pass
    assert len(figs[0].axes) == 4 and len(figs[1].axes) == 2  # a tail after the command
    ax = figs[0].axes[3]
    assert ax.get_ylabel() == "force / command (-)"
    labels = [ln.get_label() for ln in ax.lines]
    assert {"measured", "simulated"} <= set(labels) and any(lb.startswith("f_n") for lb in labels)
    # the whole-test panel is the envelope of the record: fewer points, the same peaks
    s = evaluation.series
    assert s.time.size > ENVELOPE_POINTS
    y = figs[0].axes[0].lines[1].get_ydata()
    assert len(y) <= ENVELOPE_POINTS + 2 and np.max(np.abs(y)) == np.max(np.abs(s.force))
    path = save_figure(figs[0], tmp_path / "t.png")
    from PIL import Image

    with Image.open(path) as im:  # the shared DPI: 8 in wide
        assert im.size[0] == 8 * DPI


def test_no_backend_is_chosen(evaluation, tmp_path):
    """The figures are made without pyplot: no figure manager is registered, the canvas is
    the backend-neutral base one, and saving does not attach a GUI canvas."""
    from matplotlib._pylab_helpers import Gcf
    from matplotlib.backend_bases import FigureCanvasBase

    from eftcli.plots import save_figure
    from eftcli.plots.posttest import tracking_figure

    before = len(Gcf.figs)
    fig = tracking_figure(evaluation)
    assert type(fig.canvas) is FigureCanvasBase
    save_figure(fig, tmp_path / "f.png")
    assert len(Gcf.figs) == before


def test_evaluation_figures_are_redrawn_from_the_campaign_file(evaluation, tmp_path):
    """What the campaign file keeps (the series as tables) draws the same curves."""
    from eftcli.plots.posttest import force_velocity_figure, response_figure, tracking_figure
    from eftcli.posttest.tracking import Evaluation

    camp = tmp_path / "c.h5"
    store.record_result(camp, "evaluate/t", **evaluation.to_record().kwargs())
    back = Evaluation.from_version(store.read_version(camp, "evaluate/t"))
    assert back.series is not None and back.verdict == evaluation.verdict
    for draw in (tracking_figure, response_figure, force_velocity_figure):
        a, b = _lines(draw(evaluation)), _lines(draw(back))
        assert len(a) == len(b) > 0
        for (xa, ya), (xb, yb) in zip(a, b, strict=True):
            np.testing.assert_allclose(xb, xa, rtol=0, atol=1e-12)
            np.testing.assert_allclose(yb, ya, rtol=1e-12, atol=1e-12)


def test_diagnosis_figure_from_the_campaign_file(tmp_path):
    from eftcli.plots.posttest import diagnosis_figure
    from eftcli.posttest.diagnose import Diagnosis, DiagnosisSeries
    from eftcli.posttest.spectra import RatioCurve

    f = np.arange(100) * 0.1 + 0.05
    content = np.where(f < 10, 1.0, 0.0)
    curves = [RatioCurve(f, 1.0 + 0.01 * k * np.sin(f), content) for k in range(4)]
    dg = Diagnosis(test_id="t", natural_frequency=1.58, series=DiagnosisSeries(*curves))
    camp = tmp_path / "c.h5"
    store.record_result(camp, "diagnose/t", **dg.to_record().kwargs())
    back = Diagnosis.from_version(store.read_version(camp, "diagnose/t"))
    assert back.natural_frequency == 1.58
    a, b = _lines(diagnosis_figure(dg)), _lines(diagnosis_figure(back))
    assert len(a) == len(b) == 2 * 6  # two panels: four curves, f_n and the unit line
    for (xa, ya), (xb, yb) in zip(a, b, strict=True):
        np.testing.assert_array_equal(xb, xa)
        np.testing.assert_array_equal(yb, ya)
