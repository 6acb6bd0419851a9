"""Stability of the loop as run (eftcli.design.loop): the PD controller, the leakage, the DSP's
start-up without compensation and the compensated loop, against the simulator."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from eftcli.config import load_system
from eftcli.data import Trace
from eftcli.design.loop import (
    Compensator,
    assess,
    assess_config,
    loop_limit,
    loop_polynomial,
    plant_model,
)
from eftcli.design.stability import LinearModel, characteristic_polynomial, max_p_gain_roots
from eftcli.limits import LEAKAGE_RANGE
from eftcli.simulate import simulate, startup_disturbance

ROOT = Path(__file__).resolve().parents[1]

CART = ROOT / "pipelines" / "sdof-cart" / "system.toml"
ONE_STORY = ROOT / "pipelines" / "one-story" / "system.toml"


def _startup_growth(cfg, p_gain: float, seconds: float = 3.0) -> float:
    """Simulated force at the end of a zero-command start-up over the initial disturbance."""
    from eftcli.simulate.results import startup_growth

    zero = Trace(np.zeros(11), 0.002, "kip", name="force")
    r = simulate(
        cfg,
        zero,
        p_gain=p_gain,
        startup=seconds,
        initial_force=startup_disturbance(cfg),
        compensation="nonlinear",
    )
    return startup_growth(r)


def test_startup_polynomial_is_eq_5_1_with_the_pd_controller():
    cfg = load_system(CART)
    m = plant_model(cfg)
    np.testing.assert_allclose(
        loop_polynomial(m, 0.8), characteristic_polynomial(m, 0.8), rtol=1e-13
    )
    # With G_d = 0 the start-up limit is Appendix 3's P-only limit.
    p_only = replace(m, d_gain=0.0)
    assert loop_limit(p_only, 0.5).limit == pytest.approx(
        max_p_gain_roots(LinearModel.from_config(cfg)), rel=1e-8
    )


@pytest.mark.parametrize("path", [CART, ONE_STORY], ids=["cart", "one-story"])
def test_startup_limit_agrees_with_the_simulator(path):
    """3% below the limit the simulated start-up (no compensation) lets a 1 lbf disturbance
    decay; 3% above it the disturbance grows: the linear limit is the simulator's."""
    cfg = load_system(path)
    lim = assess_config(cfg).startup.limit
    assert _startup_growth(cfg, 0.97 * lim) < 0.1
    assert _startup_growth(cfg, 1.03 * lim) > 10.0


def test_one_story_at_table_4_1_leakage_is_unstable_and_the_advice_holds():
    """With Table 4.1's 5.5 in^3/s/ksi (no needle valve) G_p = 1.0 is unstable at start-up;
    the leakage the advice names makes it stable in the simulator, 5% less does not."""
    cfg = load_system(ONE_STORY)
    plant = plant_model(cfg, leakage=5.5)
    a = assess(plant, 1.0, Compensator.from_config(cfg))
    assert not a.stable and a.binding.startswith("start-up") and a.margin < -0.15
    assert a.limit == pytest.approx(0.846, abs=0.002)
    assert a.leakage_needed > LEAKAGE_RANGE.high  # beyond Eq. 4.8: the needle valve
    text = a.advice()
    for words in ("G_p at most 0.846", "needle valve", "Eq. 4.8", "D gain G_d >="):
        assert words in text
    values = {t: dict(v) for t, v in cfg.values.items()}
    from eftcli.config import from_dict

    for factor, grows in ((1.05, False), (0.95, True)):
        values["actuator"]["leakage"] = factor * a.leakage_needed
        growth = _startup_growth(from_dict(values), 1.0, seconds=4.0)
        assert (growth > 1.0) is grows, (factor, growth)


def test_shipped_pipelines_are_stable_as_run():
    for path in (CART, ONE_STORY):
        a = assess_config(load_system(path))
        assert a.stable and a.margin > 0.05, (path, a.advice())
        # The compensation damps the servovalve mode (Section 5.6.1): the start-up binds.
        assert a.binding.startswith("start-up")
        assert a.compensated.limit > a.startup.limit


def test_over_compensation_destabilises_the_structural_mode_as_the_simulator_shows():
    """A valve passing 6% more flow than the compensator's curve: the linear model puts the
    cart's structural mode (1.6 Hz, 3% damping) below zero damping (Section 5.6.2), and the
    simulated free vibration under zero command grows; with exact compensation it decays."""
    from eftcli.flowtable import FlowCurve

    cfg = load_system(CART)
    k_v = cfg.require("servovalve.flow_gain")
    comp = Compensator.from_config(cfg)
    for factor, unstable in ((1.0, False), (1.06, True)):
        plant = replace(plant_model(cfg), flow_gain=factor * k_v)
        lim = loop_limit(plant, 0.8059, comp)
        assert (lim.structure_damping_ratio < 0) is unstable
        assert 1.3 < lim.structure_frequency_hz < 1.8
        zero = Trace(np.zeros(int(6 / 0.002) + 1), 0.002, "kip", name="force")
        r = simulate(
            cfg,
            zero,
            flow=FlowCurve.linear(factor * k_v),
            compensator_flow=FlowCurve.linear(k_v),
            compensation="linear",
            initial_displacement=0.2,
        )
        x, t = r.run.channels["displacement"], r.run.times()
        late, early = np.max(np.abs(x[t > 5])), np.max(np.abs(x[(t > 0.5) & (t < 1.5)]))
        assert bool(late > early) is unstable, (factor, early, late)
