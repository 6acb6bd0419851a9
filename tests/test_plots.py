"""Figures (eftcli.plots): one function per step, returning a Figure with the content the
thesis figures have; the command's --plot and the report draw the same figure (the report
from the result read back from the campaign file); no pyplot state, no backend chosen."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from eftcli.config import load_system
from eftcli.runs import read_run

REPO = Path(__file__).resolve().parents[1]
S = REPO / "sample_data" / "sdof-cart"
CFG = load_system(REPO / "pipelines" / "sdof-cart" / "system.toml")


def _labels(fig) -> list[tuple[str, str]]:
    return [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes]


def _round_trip(result):
    """The result as the report reads it: recorded, then rebuilt from the record."""
    rec = result.to_record()
    return type(result).from_dict(rec.result, rec.tables)


@pytest.fixture(scope="module")
def valve():
    from eftcli.identify.valve import identify_valve

    run = read_run(S / "valve_sweep.csv")
    return identify_valve(run, input="valve_command", output="spool", f_max=50.0)


def test_valve_bode_is_logarithmic_with_coherence_and_the_same_from_the_campaign(valve) -> None:
    from eftcli.plots.identify import valve_figure

    for r in (valve, _round_trip(valve)):
        fig = valve_figure(r)
        mag, phase, coh = fig.axes
        assert [ax.get_xscale() for ax in fig.axes] == ["log"] * 3 and mag.get_yscale() == "log"
        assert _labels(fig) == [
            ("", "|x_v / v| (1/V)"),
            ("", "phase (deg)"),
            ("frequency (Hz)", "coherence (-)"),
        ]
        # measured, fitted points, model; phase measured and model; the coherence
        assert [len(mag.lines), len(phase.lines), len(coh.lines)] == [4, 4, 3]
        model = mag.lines[2]
        f = model.get_xdata()
        assert np.allclose(model.get_ydata(), np.abs(r.model(f)))
        assert coh.get_ylim() == (0.0, 1.05) and coh.lines[0].get_ydata().max() <= 1.0
        assert "K_s = 0.0998" in mag.get_legend().get_texts()[2].get_text()


def test_flow_scatter_with_the_fitted_curve() -> None:
    from eftcli.identify.flow import identify_flow
    from eftcli.plots.identify import flow_figure

    runs = [read_run(S / f"flow_{a}in.csv") for a in ("1", "2", "3", "4", "4.5")]
    names = ["flow_1in", "flow_2in", "flow_3in", "flow_4in", "flow_4.5in"]
    r = identify_flow(runs, names, area=12.73, cutoff_hz=80.0)
    back = _round_trip(r)
    assert [p.name for p in back.run_points] == list(r.runs)
    for result, scatter in ((r, True), (back, False)):
        fig = flow_figure(result)
        ax, dev = fig.axes
        assert _labels(fig) == [
            ("", "no-load flow (in^3/s)"),
            ("spool opening (fraction)", "run - curve (in^3/s)"),
        ]
        # per run: its samples (the command only) and its control points; the curve, the
        # extrapolated points and the initial flow gain
        assert len(ax.lines) == 5 * (2 if scatter else 1) + 3
        curve = next(li for li in ax.lines if li.get_label().startswith("flow curve"))
        assert np.allclose(curve.get_ydata(), r.flow)
        assert len(dev.lines) == 5 + 1


def test_stiffness_and_the_free_vibration_fit_overlaid() -> None:
    from eftcli.identify.springs import spring_model
    from eftcli.identify.structure import identify_damping, identify_stiffness
    from eftcli.plots.identify import damping_figure, stiffness_figure

    x, f = np.loadtxt(S / "static_load.csv", delimiter=",", skiprows=1, unpack=True)
    k = identify_stiffness(x, f, bilinear=True)
    fig = stiffness_figure(_round_trip(k))
    (ax,) = fig.axes
    assert _labels(fig) == [("displacement (in)", "force (kip)")] and len(ax.lines) == 2
    assert ax.lines[0].get_xdata().size == k.samples  # the measured points, from the record
    spring = spring_model(None, static=k.to_dict())
    fv = read_run(S / "free_vibration.csv")
    d = identify_damping(fv, mass=15.5 / 386.1, spring=spring, fit_mass=True)
    for r in (d, _round_trip(d)):
        fig = damping_figure(r)
        top, resid = fig.axes
        assert _labels(fig) == [
            ("", "displacement (in)"),
            ("time (s)", "measured - fitted (in)"),
        ]
        measured, fitted = top.lines
        assert fitted.get_linestyle() == "--" and "zeta = 0.030" in fitted.get_label()
        # the envelope keeps every peak of the record
        assert np.max(np.abs(measured.get_ydata())) == np.max(np.abs(d.measured))
        assert len(resid.lines) == 3  # the residual and +-2 sigma of the noise


def test_gain_figure_shows_both_limits_and_the_poles() -> None:
    from eftcli.design.stability import GainDesign, design_gain
    from eftcli.plots.design import gain_figure

    design = design_gain(CFG, leakage_range=np.linspace(0.0, 12.0, 7))
    rec = design.to_record()
    back = GainDesign.from_dict(rec.result, rec.tables)
    fig = gain_figure(back)
    curve, poles = fig.axes
    assert curve.get_xlabel().startswith("proportional leakage")
    labels = [li.get_label() for li in curve.lines]
    assert labels[:2] == ["P only (Fig. 7.2)", "loop as run (eft check)"]
    assert np.allclose(curve.lines[1].get_ydata(), design.curve.max_p_gain_as_run)
    # the P-only model is unstable at the cart's G_p, the loop as run is not
    assert (
        "P-only model: unstable" in poles.get_title() and "loop as run: stable" in poles.get_title()
    )
    assert len(poles.lines) == 3  # stable poles, unstable poles, the imaginary axis


def test_command_and_rehearsal_figures() -> None:
    from eftcli.force_commands import make_sweep
    from eftcli.plots.records import command_figure
    from eftcli.plots.simulate import ZOOM_WINDOW, rehearsal_figure, simulation_inputs
    from eftcli.simulate.results import rehearse

    cmd = make_sweep(2.0, 10.0, 8.0, 0.002).trace
    fig = command_figure(cmd, "sweep", natural_frequency=1.58)
    t_ax, f_ax = fig.axes
    assert _labels(fig) == [
        ("time (s)", "force (kip)"),
        ("frequency (Hz)", "Fourier amplitude (kip*s)"),
    ]
    assert t_ax.lines[0].get_xdata().size <= 2000 < cmd.npts  # the envelope, not every sample
    assert np.max(np.abs(t_ax.lines[0].get_ydata())) == np.max(np.abs(cmd.samples))
    assert f_ax.get_xlim() == (0.0, 20.0) and len(f_ax.lines) == 2  # spectrum and f_n

    reh = rehearse(CFG, cmd, compensation="nonlinear", startup=2.0)
    fig = rehearsal_figure(**simulation_inputs(reh, CFG, cmd))
    zoom, amp, ratio, spool, disp = fig.axes
    lo, hi = zoom.get_xlim()
    assert hi - lo == pytest.approx(ZOOM_WINDOW) and lo >= 0.0  # a window, not 8 s
    assert [li.get_label() for li in zoom.lines] == ["command", "force (run)"]
    # the ratio, 1 and f_n
    assert ratio.get_ylabel() == "force / command (-)" and len(ratio.lines) == 3
    r = ratio.lines[0].get_ydata()
    assert 0.8 < np.median(r) < 1.05  # the compensated force follows the command
    assert spool.get_ylabel() == "spool opening (%)"
    assert spool.lines[0].get_xdata().min() == pytest.approx(-2.0)  # the start-up is shown
    assert [li.get_label() for li in disp.lines] == ["simulated (run)", "expected"]


def test_envelope_keeps_the_extremes_of_each_pixel() -> None:
    from eftcli.plots import envelope

    rng = np.random.default_rng(3)
    x = np.arange(100_001) * 0.001
    y = rng.standard_normal(x.size)
    xe, ye = envelope(x, y, 2000)
    assert xe.size <= 2002 and np.all(np.diff(xe) > 0)
    k = int(np.argmax(y))
    assert ye.max() == y[k] and ye.min() == y.min() and x[k] in xe
    short = np.arange(10.0)
    assert envelope(short, short)[1] is short


def test_plotting_keeps_the_users_backend(tmp_path: Path) -> None:
    """In a notebook the user has chosen a backend; drawing an eftcli figure must not switch it
    (the figures are matplotlib Figure objects, written with the Agg renderer)."""
    out = tmp_path / "sweep.png"
    code = f"""
import matplotlib
matplotlib.use("svg")  # the user's choice: any backend but Agg
import eftcli
import matplotlib.pyplot as plt
from eftcli.force_commands import make_sweep
from eftcli.plots import save_figure
from eftcli.plots.records import command_figure
save_figure(command_figure(make_sweep(1.0, 5.0, 2.0, 0.002).trace), {str(out)!r})
print(matplotlib.get_backend(), len(plt.get_fignums()))
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.split() == ["svg", "0"]  # the backend kept, no pyplot figure left open
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_figures_are_laid_out_without_a_layout_engine() -> None:
    from eftcli.plots import new_figure

    fig, axes = new_figure(2, 1, width=4.0, row_height=1.5)
    assert fig.get_layout_engine() is None and axes.shape == (2, 1)
    assert fig.get_size_inches().tolist() == [4.0, 3.0]
    # the margins are in inches: 0.85 in on the left of a 4-in figure
    assert axes[0, 0].get_position().x0 == pytest.approx(0.85 / 4.0)


def test_the_command_line_chooses_agg(tmp_path: Path) -> None:
    import os

    env = {**os.environ, "MPLBACKEND": "TkAgg"}  # an interactive backend a shell may set
    out = tmp_path / "s.png"
    code = (
        "import sys, matplotlib\n"
        "from eftcli.cli.main import app\n"
        f"sys.argv = ['eft', 'make-sweep', '--amplitude', '1', '--duration', '2', '--out', {str(tmp_path / 's.txt')!r}, '--plot', {str(out)!r}]\n"
        "try:\n    app(prog_name='eft')\nexcept SystemExit as e:\n    assert e.code == 0, e.code\n"
        "import matplotlib.pyplot\n"
        "print(matplotlib.get_backend())\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1].lower() == "agg" and out.is_file()
