"""The simulator against the thesis's own numbers (Table 4.1 system, Chapters 4-6).

Thesis values checked: structure poles as zeros of the uncompensated system and its force
dip at f_n ~ 1.56 Hz (Figs. 5.1-5.2, 4.12); RF ~ 2% (Eq. 5.4); the servovalve mode near
60 Hz (Sections 4.2.3, 5.1.2) growing above the Routh limit (Sections 4.5, 6.6.3); G_p = 0.8
needing the 0.2 ms D gain (Section 4.5); the 2-kip sweep: nonlinear compensation ~55% peak
spool tracking near 1.6 Hz, linear compensation dropping there (Fig. 5.17).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eftcli.config import load_system
from eftcli.data import Trace
from eftcli.flowtable import FlowCurve
from eftcli.force_commands import make_sweep
from eftcli.simulate import simulate
from eftcli.simulate.model import PlantParams, linear_state_space
from eftcli.simulate.results import summarize

SYSTEM = Path(__file__).resolve().parents[1] / "pipelines" / "sdof-cart" / "system.toml"


@pytest.fixture(scope="module")
def cfg():
    return load_system(SYSTEM)


@pytest.fixture(scope="module")
def sweeps():
    return {a: make_sweep(a, 10.0, 32.0, 0.002).trace for a in (0.5, 2.0)}


def _freqresp(plant, f):
    """|F/u| of the linearized model at f (Hz), evaluated as C (sI - A)^-1 B + D."""
    a, b, c, d = linear_state_space(plant)
    eye = np.eye(a.shape[0])
    h = [(c @ np.linalg.solve(2j * np.pi * fk * eye - a, b) + d)[0, 0] for fk in f]
    return np.abs(np.array(h))


def test_uncompensated_zeros_are_the_structure_poles(cfg):
    import warnings

    from scipy import signal

    plant = PlantParams.from_config(cfg, d_gain=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy flags the tiny leading numerator terms
        num, _ = signal.ss2tf(*linear_state_space(plant))
    num = np.trim_zeros(num[0] / np.max(np.abs(num[0])), "f")
    num = num[np.argmax(np.abs(num) > 1e-9) :]
    zeros = np.sort_complex(np.roots(num))
    poles = np.sort_complex(np.roots([plant.mass, plant.damping, plant.stiffness]))
    np.testing.assert_allclose(zeros, poles, rtol=1e-6)  # Eq. (5.1)
    f = np.linspace(0.5, 3.0, 2501)
    mag = _freqresp(PlantParams.from_config(cfg), f)
    f_dip = f[np.argmin(mag)]
    assert 1.5 < f_dip < 1.65  # thesis: 1.56 Hz
    assert mag.min() < 0.1


def test_linear_poles_agree_with_eq_5_1(cfg):
    """Cross-check with the characteristic polynomial of Eq. (5.1) (eftcli.design.stability)."""
    from eftcli.design.stability import LinearModel, characteristic_polynomial

    gp = cfg.require("controller.p_gain")
    mine = np.sort_complex(
        np.linalg.eigvals(linear_state_space(PlantParams.from_config(cfg, d_gain=0.0))[0])
    )
    theirs = np.sort_complex(np.roots(characteristic_polynomial(LinearModel.from_config(cfg), gp)))
    np.testing.assert_allclose(mine, theirs, rtol=1e-6)


def test_time_domain_sweep_shows_the_dip(cfg, sweeps):
    s = summarize(cfg, simulate(cfg, sweeps[0.5]), sweeps[0.5], expected=False)
    assert 1.45 <= s.min_ratio_frequency <= 1.7  # Fig. 4.12: force ~ 0 at 1.56 Hz
    assert s.min_ratio < 0.15
    assert s.fourier_ratio_fn < 0.2


def test_low_frequency_tracking_error_is_rf(cfg, sweeps):
    a, kv, cf, ks, gp, cl = (
        cfg.require(k)
        for k in (
            "actuator.area",
            "servovalve.flow_gain",
            "controller.force_conversion",
            "servovalve.gain",
            "controller.p_gain",
            "actuator.leakage",
        )
    )
    g = a * kv * cf * ks * gp
    rf = 1 - g / (cl + g)  # Eq. (5.4)
    assert rf == pytest.approx(0.02, abs=0.003)  # thesis: about 2%
    r = simulate(cfg, sweeps[0.5], compensation="nonlinear", flow=FlowCurve.thesis_table_4_2())
    s = summarize(cfg, r, sweeps[0.5], expected=False)
    assert 1 - s.fourier_ratio_low == pytest.approx(rf, abs=0.004)


def _kick(duration: float) -> Trace:
    t = np.arange(0.0, duration + 1e-9, 0.002)
    return Trace(0.05 * np.exp(-(((t - 0.05) / 0.01) ** 2)), 0.002, "kip", name="force")


def _growth_rate(force: np.ndarray, dt: float, t1: float, t2: float, width: float = 0.1) -> float:
    """Exponential growth rate of the high-frequency envelope between two windows, 1/s
    (first differences suppress the slow structural response)."""
    hf = np.diff(force)

    def amp(t: float) -> float:
        return float(np.ptp(hf[int(t / dt) : int((t + width) / dt)]))

    return float(np.log(amp(t2) / amp(t1)) / (t2 - t1))


def _mode(cfg, gp: float, gd: float) -> complex:
    ev = np.linalg.eigvals(
        linear_state_space(PlantParams.from_config(cfg, p_gain=gp, d_gain=gd))[0]
    )
    return complex(ev[np.argmax(ev.imag)])


def test_valve_mode_near_60_hz_and_routh_limit(cfg):
    """Above the Routh limit of Eq. (4.9) the ~60 Hz valve mode grows in the nonlinear simulation
    at the rate the linearized model predicts; below it, it decays."""
    from eftcli.config import from_dict
    from eftcli.design.stability import LinearModel, max_p_gain_routh

    limit = max_p_gain_routh(LinearModel.from_config(cfg))
    assert limit == pytest.approx(0.71, abs=0.02)  # Eq. (4.9)
    values = {t: dict(v) for t, v in cfg.values.items()}
    values["structure"]["friction"] = 0.0  # the linearization has no friction
    smooth = from_dict(values)
    for gp in (0.9 * limit, 1.1 * limit):
        mode = _mode(cfg, gp, 0.0)
        assert 55.0 < mode.imag / (2 * np.pi) < 70.0  # thesis: 59-61 Hz
        for c in (cfg, smooth):
            r = simulate(c, _kick(2.0), p_gain=gp, d_gain=0.0, output_dt=0.0005)
            rate = _growth_rate(r.run.channels["force"], r.run.dt, 0.3, 0.8)
            assert np.sign(rate) == np.sign(mode.real)
        assert rate == pytest.approx(mode.real, rel=0.1, abs=0.3)


def test_d_gain_stabilizes_p_gain_0_8(cfg):
    """Section 4.5: G_p = 0.8 without D gain is unstable; G_d = 0.2 ms stabilizes it."""
    unstable, stable = _mode(cfg, 0.8, 0.0), _mode(cfg, 0.8, 0.0002)
    assert unstable.real > 0 > stable.real
    f = simulate(cfg, _kick(3.0), p_gain=0.8, d_gain=0.0).run.channels["force"]
    assert np.ptp(f[-100:]) > 1.0  # a ~64 Hz oscillation of kips, bounded by the valve limits
    assert np.all(np.isfinite(f))
    g = simulate(cfg, _kick(3.0), p_gain=0.8, d_gain=0.0002).run.channels["force"]
    assert np.ptp(g[-100:]) < 1e-4


def test_two_kip_sweep_nonlinear_vs_linear(cfg, sweeps):
    curve = FlowCurve.thesis_table_4_2()
    cmd = sweeps[2.0]
    nl = summarize(
        cfg,
        simulate(cfg, cmd, flow=curve, compensation="nonlinear", check_step=True),
        cmd,
        expected=False,
    )
    lin = summarize(cfg, simulate(cfg, cmd, flow=curve, compensation="linear"), cmd, expected=False)
    assert 0.50 <= nl.peak_spool <= 0.60  # thesis: around 55%
    assert nl.fourier_ratio_fn > 0.9
    assert nl.min_ratio > 0.9
    assert lin.min_ratio < 0.7 and 1.2 <= lin.min_ratio_frequency <= 1.9  # the drop of Fig. 5.17
    assert lin.fourier_ratio_fn < 0.8


def test_flow_and_delay_errors_give_the_thesis_patterns(cfg, sweeps):
    """Fig. 5.21: a compensator flow curve 2% high under-compensates (a drop at f_n), 1% low
    over-compensates (a spike); Figs. 5.24/6.40: too little delay compensation (3 ms) gives a
    peak before a valley in the force spectrum, too much (7 ms) a valley before a peak."""
    from eftcli.simulate import simulate_many
    from eftcli.simulate.results import smoothed_ratio

    curve = FlowCurve.thesis_table_4_2()
    cmd = sweeps[2.0]
    variants = [
        {"compensator_flow": curve.scaled(1.02)},
        {"compensator_flow": curve.scaled(0.99)},
        {"delay": 0.003},
        {"delay": 0.007},
    ]
    runs = simulate_many(cfg, cmd, variants, flow=curve, compensation="nonlinear", workers=2)
    spectra = []
    for r in runs:
        c, ratio, _ = smoothed_ratio(r.run.channels["force"], r.run.channels["command"], r.run.dt)
        band = (c > 1.0) & (c < 2.2)
        spectra.append((c[band], ratio[band]))
    (f_u, under), (_, over), (_, d3), (_, d7) = spectra
    assert under.min() < 0.85 and 1.3 < f_u[np.argmin(under)] < 1.7
    assert over.max() > 1.15
    assert np.argmax(d3) < np.argmin(d3) and d3.max() > 1.08 and d3.min() < 0.85
    assert np.argmin(d7) < np.argmax(d7) and d7.max() > 1.08 and d7.min() < 0.92
