"""The actuator's effect on the structure (eftcli.posttest.actuator, Section 7.3): the
regression of Fig. 7.16 recovers a known slope and intercept, structure + actuator = system
holds on the thesis's own numbers and on synthetic tests, and the sign of the actuator's
damping tells over- from under-compensation."""

from __future__ import annotations

import numpy as np
import posttest_cases as pc
import pytest

from eftcli.data import Provenance, Run, Trace
from eftcli.posttest.actuator import actuator_effect, damping_identity, regress_force

UNITS = {"displacement": "in", "velocity": "in/s", "force": "kip"}


def _known(c_act: float, f_act: float, noise: float = 0.01, seed: int = 2) -> Run:
    """A free vibration of the cart with an actuator force -(c_a x' + f_a sign x') of known
    slope and intercept: Eq. (3.38) integrated with the system's c + c_a and F_c + f_a."""
    from eftcli.identify.springs import spring_model
    from eftcli.identify.structure import simulate_sdof

    cfg = pc.cfg()
    c, fc = cfg.require("structure.damping"), cfg.require("structure.friction")
    dt, n = 0.005, 2400
    x, v = simulate_sdof(
        mass=cfg.require("structure.mass"),
        damping=c + c_act,
        friction=fc + f_act,
        spring=spring_model(cfg),
        force=np.zeros(n),
        dt=dt,
        initial_displacement=-0.69,  # Fig. 7.14
    )
    f = -(c_act * v + f_act * np.sign(v))
    rng = np.random.default_rng(seed)
    f = f + noise * float(np.max(np.abs(f))) * rng.standard_normal(n)
    return Run({"displacement": x, "velocity": v, "force": f}, dt, UNITS, Provenance("known"))


@pytest.mark.parametrize("c_act, f_act", [(-0.008, 0.02), (0.01, 0.005)])
def test_regression_recovers_slope_and_intercept(c_act, f_act):
    run = _known(c_act, f_act)
    coef, half, r2, _ = regress_force(run.channels["velocity"], run.channels["force"])
    assert coef[0] == pytest.approx(c_act, rel=0.05)
    assert coef[1] == pytest.approx(f_act, rel=0.05)
    assert r2 > 0.9 and np.all(half > 0)


def test_structure_plus_actuator_is_the_system_on_known_data():
    cfg = pc.cfg()
    res = actuator_effect(_known(-0.008, 0.02), cfg)
    idn = res.identity
    assert res.actuator_damping == pytest.approx(-0.008, rel=0.05)
    assert res.actuator_friction == pytest.approx(0.02, rel=0.05)
    assert idn.system_damping == pytest.approx(cfg.require("structure.damping") - 0.008, rel=0.05)
    assert idn.structure_damping == pytest.approx(cfg.require("structure.damping"), rel=0.05)
    assert idn.holds
    assert res.compensation == "over-compensated"  # negative damping: energy in (Section 7.3.2)


def test_the_thesis_numbers():
    """Section 7.3.1: system 0.008 / 35 lb, structure 0.028 / 2 lb, actuator -0.022 / 38 lb."""
    idn = damping_identity((0.008, 0.035), (0.028, 0.002), (-0.022, 0.038))
    assert idn.damping_closure == pytest.approx(0.002)
    assert idn.friction_closure == pytest.approx(-0.005)
    assert idn.holds
    # Section 7.3.2, under-compensated: system 0.026 / 38 lb, structure 0.027 / 3, actuator -0.003 / 29
    assert damping_identity((0.026, 0.038), (0.027, 0.003), (-0.003, 0.029)).holds
    # a closure as large as a term does not hold
    assert not damping_identity((0.030, 0.035), (0.028, 0.002), (-0.022, 0.038)).holds


@pytest.mark.parametrize(
    "level, state", [(0.95, "under-compensated"), (1.0, "compensated"), (1.02, "over-compensated")]
)
def test_compensation_from_the_sign_of_the_actuators_damping(level, state):
    """Free vibrations with the actuator attached under zero force command, simulated at
    compensation levels below, at and above 1 (Section 7.3.2, Figs. 7.17-7.20)."""
    from eftcli.simulate import simulate

    cfg = pc.cfg()
    zero = Trace(np.zeros(5001), 0.002, "kip")
    res = simulate(
        cfg,
        zero,
        flow=pc.flow(),
        compensation="nonlinear",
        level=level,
        initial_displacement=-0.69,
        output_dt=0.005,
    )
    ch = res.run.channels
    run = Run({k: ch[k] for k in UNITS}, res.run.dt, UNITS, Provenance("sim"))
    eff = actuator_effect(run, cfg)
    assert eff.compensation == state
    assert eff.identity.holds
    # the structure alone keeps its damping whatever the compensation (Section 7.3.2)
    assert eff.identity.structure_damping == pytest.approx(
        cfg.require("structure.damping"), rel=0.15
    )
