"""Compensation constants (Sections 4.2.3, 4.2.4, 5.2, 5.4.1, 6.3) against the thesis's numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eftcli.config import from_dict
from eftcli.design.compensation import (
    capacities,
    compensation_gain,
    design_compensation,
    lead_coefficients,
    lead_time,
    tracking_error,
    valve_model,
)
from eftcli.errors import ConfigError, MissingKeyError, OptionError

# Appendix 3 parameter set with the Section 6.3 transducer (S_v = 0.582 V/(in/s)).
APPENDIX3 = {
    "structure": {"mass": 0.0399, "damping": 0.027, "stiffness": 3.9518},
    "actuator": {"area": 12.73, "compressibility": 0.3182, "leakage": 5.5, "capacity": 35.0},
    "servovalve": {
        "flow_gain": 1003.0,
        "gain": 0.1,
        "delay": 0.005,
        "pilot_flow_gain": 0.644,
        "pilot_time_constant": 0.0014,
        "spool_area": 0.3044,
        "lvdt_gain": 90.91,
        "max_stroke": 0.11,
        "rated_flow": 90.0,
        "rated_pressure": 1.0,
    },
    "hydraulics": {"supply_pressure": 2.65},
    "controller": {"p_gain": 0.8059, "force_conversion": 0.25, "displacement_conversion": 2.0},
    "compensation": {"velocity_sensitivity": 0.582, "alpha": 0.1, "sample_period": 0.0005},
}


def cfg_with(**changes):
    data = {t: dict(v) for t, v in APPENDIX3.items()}
    for dotted, value in changes.items():
        table, key = dotted.split("__")
        if value is None:
            data[table].pop(key, None)
        else:
            data[table][key] = value
    return from_dict(data)


def test_compensation_gain_eq_6_2_matches_thesis():
    # Section 6.3: K_c = 0.271 with S_v = 0.582, K_v = 1003, K_s = 0.1, G_p = 0.81.
    assert compensation_gain(cfg_with()) == pytest.approx(0.271, abs=5e-4)


def test_tracking_error_eq_5_4_about_two_percent():
    rf = tracking_error(cfg_with())
    assert rf == pytest.approx(0.02, abs=0.0015)  # "RF was calculated as 2%"
    # RF grows with leakage and vanishes without it.
    assert tracking_error(cfg_with(actuator__leakage=11.0)) > rf
    assert tracking_error(cfg_with(actuator__leakage=0.0)) == 0.0


def test_lead_time_eq_5_6_appendix6_value():
    # T_d = 5 ms, alpha = 0.1, no D gain: Tl = Tl_DEF/(1-ALPHA) = 5.6 ms (Appendix 6).
    assert lead_time(cfg_with()) == pytest.approx(0.005 / 0.9, rel=1e-12)
    assert round(lead_time(cfg_with()) * 1e3, 1) == 5.6
    # The controller lead G_d/G_p shortens it (Section 5.4.1).
    with_d = cfg_with(controller__d_gain=0.0002)
    assert lead_time(with_d) == pytest.approx((0.005 - 0.0002 / 0.8059) / 0.9, rel=1e-12)
    assert lead_time(cfg_with(), delay=0.0052) == pytest.approx(0.0052 / 0.9)


def test_lead_time_refuses_controller_lead_beyond_delay():
    with pytest.raises(ConfigError, match="d_gain"):
        lead_time(cfg_with(controller__d_gain=0.01))


def test_valve_model_eq_4_6_thesis_numbers():
    v = valve_model(cfg_with())
    assert v.delay == pytest.approx(0.0052, abs=5e-5)  # 5.2 ms
    assert v.natural_frequency_hz == pytest.approx(59.0, abs=0.5)  # 59 Hz
    assert v.damping_ratio == pytest.approx(0.964, abs=0.001)  # 96.4%


def test_flow_gain_eq_4_7_and_capacity_from_specification():
    cfg = cfg_with(servovalve__flow_gain=None, servovalve__initial_flow_gain=616.0)
    d = design_compensation(cfg)
    assert d.flow_gain == pytest.approx(1003, abs=0.5)  # 616 sqrt(2.65)
    caps = capacities(cfg)
    assert caps.flow_capacity_gpm == pytest.approx(147, abs=0.6)  # Section 4.2.4: 147 gpm
    assert caps.flow_capacity == pytest.approx(564, abs=0.5)  # 564 in^3/s
    assert caps.max_force == 17.5 and caps.actuator_capacity_source == "system file"
    # Appendix 3: 80% of the 564 in^3/s over A = 12.73 in^2 = 35.45 in/s (by hand)
    assert caps.max_velocity == pytest.approx(35.45, abs=0.01)
    est = capacities(cfg_with(actuator__capacity=None))
    # "90% of the supply pressure times the piston area": P_s = 2.65 ksi is already the
    # effective 90% (Section 4.2.4), times 12.73 in^2 = 33.73 kip (by hand)
    assert est.actuator_capacity == pytest.approx(33.73, abs=0.005)
    assert est.actuator_capacity_source == "P_s A"


def test_lead_coefficients_match_appendix6_formulas_and_eq_6_4():
    tl, a, dt = 0.005 / 0.9, 0.1, 0.0005
    c_cur, c_in, c_out = lead_coefficients(tl, a, dt)
    # Appendix 6 (with T read as Tl):
    assert c_in == pytest.approx((1 - 2 * tl / dt) / (1 + 2 * a * tl / dt), rel=1e-14)
    assert c_out == pytest.approx(-(1 - 2 * a * tl / dt) / (1 + 2 * a * tl / dt), rel=1e-14)
    assert c_cur == pytest.approx((1 + 2 * tl / dt) / (1 + 2 * a * tl / dt), rel=1e-14)
    # Unit DC gain.
    assert (c_cur + c_in) / (1 - c_out) == pytest.approx(1.0, rel=1e-12)


def test_discrete_lead_follows_the_continuous_network():
    tl, a, dt = 0.0055, 0.1, 0.0005
    c_cur, c_in, c_out = lead_coefficients(tl, a, dt)
    for f in (1.0, 5.0, 10.0):
        w = 2 * math.pi * f
        z = np.exp(1j * w * dt)
        h_d = (c_cur + c_in / z) / (1 - c_out / z)
        h_c = (1 + 1j * w * tl) / (1 + 1j * a * w * tl)
        assert abs(h_d - h_c) / abs(h_c) < 2e-3
    # At low frequency the lead advances by (1 - alpha) T_ld = T_d (Eq. 5.6).
    w = 2 * math.pi * 0.5
    z = np.exp(1j * w * dt)
    phase = np.angle((c_cur + c_in / z) / (1 - c_out / z))
    assert phase / w == pytest.approx((1 - a) * tl, rel=2e-3)


def test_lead_coefficients_reject_bad_values():
    for args in ((0.0, 0.1, 5e-4), (5e-3, 1.0, 5e-4), (5e-3, 0.1, -1.0), (math.nan, 0.1, 5e-4)):
        with pytest.raises(OptionError):
            lead_coefficients(*args)


def test_design_needs_velocity_sensitivity():
    with pytest.raises(MissingKeyError, match="velocity_sensitivity"):
        design_compensation(cfg_with(compensation__velocity_sensitivity=None))


def test_design_to_dict_is_json_ready():
    import json

    d = design_compensation(cfg_with()).to_dict()
    text = json.dumps(d, allow_nan=False)
    assert "lead_coefficients" in text and d["valve_model"]["natural_frequency_hz"] > 50
