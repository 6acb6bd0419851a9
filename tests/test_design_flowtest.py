"""Flow-identification test planning (Appendix 3, Eq. A3.5/A3.6)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from eftcli.config import from_dict
from eftcli.design.flowtest import error_ratio, flow_test_plan, frequency_for_ratio
from eftcli.errors import MissingKeyError, OptionError

CART = Path(__file__).resolve().parents[1] / "pipelines" / "sdof-cart" / "system.toml"

SYSTEM = {
    "actuator": {"area": 12.73, "stroke": 10.0},
    "servovalve": {"flow_gain": 1003.0, "gain": 0.1},
    "controller": {"displacement_conversion": 2.0, "p_gain": 0.8059},
}


def test_thesis_frequencies_5_2_and_3_1_hz():
    plan = flow_test_plan(from_dict(SYSTEM), secant_flow=600.0)
    assert round(plan.frequency_initial, 1) == 5.2
    assert round(plan.frequency_secant, 1) == 3.1


def test_frequency_solves_eq_a3_6():
    for gain in (50.0, 200.0, 900.0):
        f = frequency_for_ratio(12.73, gain, 0.9)
        assert error_ratio(12.73, gain, f) == pytest.approx(0.9, rel=1e-12)
        # Eq. (A3.5) as a transfer function: |A s / (A s + g)| at s = j w.
        s = 2j * math.pi * f
        assert abs(12.73 * s / (12.73 * s + gain)) == pytest.approx(0.9, rel=1e-12)


def test_amplitudes_reach_openings_on_the_simulated_actuator():
    """The planned amplitudes, run on the whole Chapter 3 model in displacement control
    (eft synth flow-run: three-stage servovalve, actuator in air, linear K_v), open the
    spool to the target and move the piston as planned, within the 10% the linear design
    model leaves out (the servovalve's own lag)."""
    from eftcli.config import load_system
    from eftcli.simulate.synth import flow_run

    cfg = load_system(CART)
    plan = flow_test_plan(cfg, openings=(0.2, 0.6))
    for o in plan.openings:
        run = flow_run(
            cfg,
            None,
            amplitude=o.amplitude,
            frequency=plan.frequency_initial,
            cycles=6,
            rate=1000,
            p_gain=plan.p_gain,
        ).run
        steady = slice(run.npts // 2, None)  # the last three cycles
        assert np.max(np.abs(run.channels["spool"][steady])) == pytest.approx(
            o.spool_opening, rel=0.1
        )
        displacement = run.channels["displacement"][steady]
        half_swing = 0.5 * float(np.ptp(displacement))
        assert half_swing == pytest.approx(o.piston_amplitude, rel=0.1)
        assert o.stroke_fraction == pytest.approx(o.amplitude / 5.0)  # half of the 10-in stroke


def test_thesis_test_amplitudes_reach_the_tabulated_openings():
    # Table A3.1: the 4.5/4.0/3.0/2.0/1.0 in tests reached 0.8/0.7/0.5/0.3/0.1 at 3 Hz with
    # the secant gain; the linear model with the secant gain predicts at least that much.
    plan = flow_test_plan(from_dict(SYSTEM), secant_flow=600.0)
    g = 2.0 * 1.0 * 0.1 * 600.0
    ratio = error_ratio(12.73, g, 3.0)
    reached = {4.5: 0.8, 4.0: 0.7, 3.0: 0.5, 2.0: 0.3, 1.0: 0.1}
    for amp, top in reached.items():
        predicted = 0.1 * 2.0 * ratio * amp
        assert top <= predicted < top + 0.1
    assert plan.frequency_secant == pytest.approx(3.1, abs=0.05)


def test_p_gain_scales_frequency_and_bad_options():
    base = flow_test_plan(from_dict(SYSTEM))
    half = flow_test_plan(from_dict(SYSTEM), p_gain=0.5)
    assert half.frequency_initial == pytest.approx(base.frequency_initial / 2)
    for kwargs in (
        {"openings": (0.0,)},
        {"openings": (1.5,)},
        {"secant_flow": -1.0},
        {"secant_spool": 2.0},
        {"ratio": 1.0},
    ):
        with pytest.raises(OptionError):
            flow_test_plan(from_dict(SYSTEM), **kwargs)
    data = {t: dict(v) for t, v in SYSTEM.items()}
    del data["controller"]["displacement_conversion"]
    with pytest.raises(MissingKeyError, match="displacement_conversion"):
        flow_test_plan(from_dict(data))
    assert np.isfinite(base.to_dict()["openings"][0]["amplitude"])


def test_openings_beyond_the_command_range_are_flagged():
    # C_d = 2 V/in, K_s = 0.1, G_p = 1: 0.9 opening needs X = 5 in = 10 V (the limit), 0.95 more.
    plan = flow_test_plan(from_dict(SYSTEM), openings=(0.2, 0.9, 0.95))
    volts = [o.command_voltage for o in plan.openings]
    assert volts == pytest.approx([2.0 * o.amplitude for o in plan.openings])
    assert volts[1] == pytest.approx(10.0)
    assert [o.within_range for o in plan.openings] == [True, True, False]
    # Without a stroke only the +-10 V range limits it; a shorter stroke limits earlier.
    data = {t: dict(v) for t, v in SYSTEM.items()}
    data["actuator"]["stroke"] = 6.0  # half stroke 3 in: 0.6 opening needs 3.33 in
    short = flow_test_plan(from_dict(data), openings=(0.5, 0.6))
    assert [o.within_range for o in short.openings] == [True, False]
    assert plan.to_dict()["openings"][2]["within_range"] is False
