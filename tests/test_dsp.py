"""The DSP compensation algorithm (Section 6.4, Appendix 6) against hand computations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eftcli.config import load_system
from eftcli.design.compensation import lead_coefficients, lead_time
from eftcli.errors import OptionError
from eftcli.flowtable import FlowCurve
from eftcli.simulate.dsp import DspParams, compensation_series

SYSTEM = Path(__file__).resolve().parents[1] / "pipelines" / "sdof-cart" / "system.toml"


@pytest.fixture(scope="module")
def cfg():
    return load_system(SYSTEM)


def _lead(u: np.ndarray, c: tuple[float, float, float]) -> np.ndarray:
    """Eq. (6.4) written out independently of the compiled routine."""
    y = np.zeros_like(u)
    u_prev = y_prev = 0.0
    for k, uk in enumerate(u):
        y[k] = c[0] * uk + c[1] * u_prev + c[2] * y_prev
        u_prev, y_prev = uk, y[k]
    return y


def test_linear_compensation_is_lead_of_flow_over_kv(cfg):
    p = DspParams.from_config(cfg, None, "linear")
    rng = np.random.default_rng(1)
    vel = rng.normal(0.0, 5.0, 400)
    zeros = np.zeros_like(vel)
    out = compensation_series(p, zeros, vel, zeros, zeros)
    kv, ks, gp, a = (
        cfg.require(k)
        for k in ("servovalve.flow_gain", "servovalve.gain", "controller.p_gain", "actuator.area")
    )
    c = lead_coefficients(
        lead_time(cfg), cfg.require("compensation.alpha"), cfg.require("compensation.sample_period")
    )
    expected = _lead(a * vel / kv, c) / (ks * gp)  # Eq. 5.5, Eq. 6.4, Kfix = 1/(K_s G_p)
    np.testing.assert_allclose(out.compensation, expected, rtol=1e-12, atol=1e-12)
    assert out.saturated == 0


def test_steady_velocity_gives_the_eq_6_2_gain(cfg):
    """At steady state the lead has unit gain: V_c = K_c S_v x' with K_c of Eq. (6.2)."""
    p = DspParams.from_config(cfg, None, "linear", level=0.93)
    vel = np.full(2000, 3.0)
    z = np.zeros_like(vel)
    out = compensation_series(p, z, vel, z, z)
    k_c = cfg.require("actuator.area") / (
        cfg.require("compensation.velocity_sensitivity")
        * cfg.require("servovalve.flow_gain")
        * cfg.require("servovalve.gain")
        * cfg.require("controller.p_gain")
    )
    assert out.compensation[-1] == pytest.approx(
        0.93 * k_c * cfg.require("compensation.velocity_sensitivity") * 3.0, rel=1e-9
    )


def test_nonlinear_load_pressure_and_inverse_flow(cfg):
    curve = FlowCurve.thesis_table_4_2()
    p = DspParams.from_config(cfg, curve, "nonlinear")
    a, ps = cfg.require("actuator.area"), cfg.require("hydraulics.supply_pressure")
    vel = np.array([10.0, -10.0, 10.0, 30.0])
    spool = np.array([0.2, -0.2, -0.1, 0.5])
    force = np.array([5.0, 5.0, 5.0, -8.0])
    out = compensation_series(p, np.zeros(4), vel, spool, force)
    pl = force / a
    corr = np.where(spool > 0, np.sqrt(1 - pl / ps), np.sqrt(1 + pl / ps))
    req = curve.spool_for(a * vel / corr)
    c = (p.c_cur, p.c_in, p.c_out)
    np.testing.assert_allclose(
        out.compensation, _lead(req, c) / (p.valve_gain * p.p_gain), rtol=1e-12
    )


def test_flow_beyond_the_table_is_counted_and_held(cfg):
    curve = FlowCurve.thesis_table_4_2()
    p = DspParams.from_config(cfg, curve, "nonlinear")
    vel = np.full(3000, 60.0)  # 764 in^3/s > 523 in^3/s at full opening
    z = np.zeros_like(vel)
    out = compensation_series(p, z, vel, z + 0.5, z)
    assert out.saturated == vel.size
    assert out.compensation[-1] == pytest.approx(1.0 / (p.valve_gain * p.p_gain), rel=1e-6)


def test_delay_option_changes_the_lead(cfg):
    p3 = DspParams.from_config(cfg, None, "linear", delay=0.003)
    p7 = DspParams.from_config(cfg, None, "linear", delay=0.007)
    assert p3.lead_time < p7.lead_time
    assert p3.lead_time == pytest.approx((0.003 - 0.0002 / cfg.require("controller.p_gain")) / 0.9)


def test_none_mode_gives_zero_and_bad_inputs_raise(cfg):
    p = DspParams.from_config(cfg, None, "none")
    out = compensation_series(p, np.zeros(5), np.ones(5), np.zeros(5), np.zeros(5))
    assert not np.any(out.compensation)
    with pytest.raises(OptionError):
        DspParams.from_config(cfg, None, "fancy")
    with pytest.raises(OptionError):
        DspParams.from_config(cfg, None, "linear", level=0.0)
    with pytest.raises(OptionError):
        compensation_series(p, np.zeros(5), np.ones(4), np.zeros(5), np.zeros(5))


def test_read_only_inputs_do_not_add_a_specialisation(cfg):
    """Read-only arrays (every Trace's samples) and writable ones share one compiled routine."""
    from eftcli.simulate import kernel

    p = DspParams.from_config(cfg, FlowCurve.thesis_table_4_2(), "nonlinear")
    vel = np.linspace(-5.0, 5.0, 50)
    frozen = vel.copy()
    frozen.setflags(write=False)
    a = compensation_series(p, np.zeros(50), vel, np.full(50, 0.1), np.zeros(50))
    b = compensation_series(p, np.zeros(50), frozen, np.full(50, 0.1), np.zeros(50))
    np.testing.assert_array_equal(a.compensation, b.compensation)
    assert len(kernel.dsp_series.signatures) == 1


def test_docstring_names_what_the_dsp_model_leaves_out():
    """The 10-s offset averaging and the x1.02 command factor of Appendix 6 are documented."""
    import eftcli.simulate.dsp as dsp

    doc = dsp.__doc__
    assert "10 s" in doc and "1.02" in doc and "command_gain" in doc
