"""Stiffness (Fig. 4.10) and damping/friction (Fig. 4.11, Eq. 3.38) against known truths."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from eftcli.constants import G
from eftcli.data import Run
from eftcli.errors import OptionError
from eftcli.identify.springs import spring_model
from eftcli.identify.structure import (
    identify_damping,
    identify_stiffness,
    motion_end,
    simulate_sdof,
)

SYSTEM = Path(__file__).resolve().parents[1] / "pipelines" / "sdof-cart" / "system.toml"
# The cart of Section 4.4 / Table 4.1
M = 15.5 / G
K = 3.96
C = 0.024
FC = 0.006
ZETA = C / (2 * math.sqrt(K * M))

try:
    from eftcli.simulate import synth
except ImportError:
    synth = None


def analytic_free_vibration(m, c, fc, k, x0, dt, n):
    """Exact free vibration from rest with viscous damping and Coulomb friction (linear spring):
    each half cycle is a damped oscillation about the shifted equilibrium -s F_c / k, ending at
    rest after pi/omega_d; it sticks when |k x| <= F_c there."""
    wn = math.sqrt(k / m)
    z = c / (2 * math.sqrt(k * m))
    wd = wn * math.sqrt(1 - z * z)
    half = math.pi / wd
    t = np.arange(n) * dt
    x = np.empty(n)
    v = np.empty(n)
    start, xs = 0.0, x0
    segments = []
    while start <= t[-1]:
        if abs(k * xs) <= fc:
            segments.append((start, math.inf, xs, None))
            break
        xe = math.copysign(fc / k, xs)  # motion towards the origin: friction pushes back
        segments.append((start, start + half, xs, xe))
        xs = xe - (xs - xe) * math.exp(-z * wn * half)
        start += half
    for i, ti in enumerate(t):
        for a, b, xa, xe in segments:
            if a <= ti < b:
                if xe is None:
                    x[i], v[i] = xa, 0.0
                else:
                    tau, amp, e = ti - a, xa - xe, math.exp(-z * wn * (ti - a))
                    x[i] = xe + amp * e * (math.cos(wd * tau) + z * wn / wd * math.sin(wd * tau))
                    v[i] = -amp * e * (wn**2 / wd) * math.sin(wd * tau)
                break
    return x, v


@pytest.fixture(scope="module")
def free_run():
    dt, n = 1 / 200, 4001
    x, v = analytic_free_vibration(M, C, FC, K, 0.5, dt, n)
    return x, v, dt


def test_integrator_matches_the_exact_solution(free_run):
    x, v, dt = free_run
    xs, vs = simulate_sdof(
        mass=M,
        damping=C,
        friction=FC,
        spring=K,
        force=np.zeros(x.size),
        dt=dt,
        initial_displacement=0.5,
    )
    assert np.max(np.abs(xs - x)) < 5e-5
    assert np.max(np.abs(vs - v)) < 5e-4
    assert xs[-1] == pytest.approx(x[-1], abs=5e-5)  # same final rest position (sticking)


@pytest.mark.parametrize("response", ["displacement", "velocity"])
def test_damping_and_friction_from_exact_free_vibration_with_noise(free_run, response):
    x, v, dt = free_run
    rng = np.random.default_rng(11)
    run = Run(
        {
            "displacement": x + 0.002 * rng.standard_normal(x.size),
            "velocity": v + 0.02 * rng.standard_normal(x.size),
        },
        dt,
        {},
    )
    r = identify_damping(run, mass=M, spring=K, response=response)
    assert r.damping_ratio == pytest.approx(ZETA, rel=0.10)
    assert r.friction == pytest.approx(FC, rel=0.25)
    assert r.damping_coefficient == pytest.approx(C, rel=0.10)
    lo, hi = r.confidence_95["damping_ratio"]
    assert lo < r.damping_ratio < hi
    assert r.fit_duration < 12.0  # the stuck tail (after ~9.5 s) is not fitted
    d = r.to_dict()
    for key in (
        "damping_ratio",
        "damping_coefficient",
        "friction",
        "mass",
        "natural_frequency_hz",
        "rms_error",
        "confidence_95",
    ):
        assert key in d
    # the campaign file keeps the fitted record: read back, the figure has it
    rec = r.to_record()
    assert set(rec.tables["free_vibration"]) == {"time", "measured", "fitted"}
    back = type(r).from_dict(rec.result, rec.tables)
    assert np.array_equal(back.fitted, r.fitted) and np.array_equal(back.time, r.time)
    assert back.residual_to_noise == pytest.approx(r.residual_to_noise)
    assert rec.units["free_vibration.measured"] == r.response_unit


def test_fit_mass_from_a_wrong_start(free_run):
    x, v, dt = free_run
    rng = np.random.default_rng(2)
    run = Run({"displacement": x + 0.001 * rng.standard_normal(x.size)}, dt, {})
    r = identify_damping(run, mass=1.08 * M, spring=K, fit_mass=True)
    assert r.mass == pytest.approx(M, rel=0.01)
    assert r.damping_ratio == pytest.approx(ZETA, rel=0.10)
    assert r.friction == pytest.approx(FC, rel=0.25)
    assert "mass" in r.confidence_95


@pytest.mark.skipif(synth is None, reason="eftcli.simulate.synth not available")
@pytest.mark.parametrize("offset", [0.5, 1.5])  # 1.5 in: beyond the 1-in precompression
def test_damping_from_simulator_free_vibration_with_noise(offset):
    from eftcli.config import load_system
    from eftcli.response import spring_force

    cfg = load_system(SYSTEM)
    s = synth.free_vibration(cfg, offset=offset, noise=0.005, seed=4)
    r = identify_damping(s.run, mass=cfg.require("structure.mass"), spring=spring_force(cfg))
    assert r.damping_ratio == pytest.approx(s.truth["damping_ratio"], rel=0.10)
    assert r.friction == pytest.approx(s.truth["friction"], rel=0.25)


def test_measured_force_input_against_the_response_module():
    response = pytest.importorskip("eftcli.response")
    from eftcli.config import from_dict
    from eftcli.data import Trace

    cfg = from_dict({"structure": {"weight": 15.5, "stiffness": K, "damping": C, "friction": FC}})
    dt = 1 / 200
    t = np.arange(1601) * dt
    f = np.where(t < 3.0, 0.8 * np.sin(2 * np.pi * 1.2 * t), 0.0)  # kip
    exp = response.expected_response(cfg, Trace(f, dt, "kip", name="force"), substeps=10)
    rng = np.random.default_rng(8)
    run = Run(
        {"displacement": exp.displacement + 0.001 * rng.standard_normal(t.size), "force": f}, dt, {}
    )
    r = identify_damping(run, mass=M, spring=K, force="force")
    assert r.force_input == "force"
    assert r.damping_ratio == pytest.approx(ZETA, rel=0.10)
    assert r.friction == pytest.approx(FC, rel=0.25)


def test_motion_end_finds_the_stop(free_run):
    x, _, dt = free_run
    stop = np.flatnonzero(np.abs(np.diff(x)) > 0)[-1] * dt
    period = 2 * math.pi / math.sqrt(K / M)
    noisy = x + 0.001 * np.random.default_rng(0).standard_normal(x.size)
    end = motion_end(noisy, dt, period) * dt
    assert stop - period < end < stop + 2.5 * period


def test_linear_stiffness_with_noise():
    rng = np.random.default_rng(1)
    x = np.linspace(0, 0.25, 26)  # Fig. 8.7: one direction, 1/4 in
    f = 8.65 * x + 0.01 * rng.standard_normal(x.size)
    r = identify_stiffness(x, f)
    assert r.stiffness == pytest.approx(8.65, rel=0.01)
    assert r.stiffness_2 is None and r.precompression is None
    assert 0.99 < r.r_squared <= 1.0
    assert r.to_dict()["model"] == "linear"


def test_stiffness_result_keeps_its_points_in_the_campaign_file():
    from eftcli.identify.structure import StiffnessResult

    x = np.linspace(-2.0, 2.0, 21)
    r = identify_stiffness(x, 3.9 * x, bilinear=False)
    rec = r.to_record()
    back = StiffnessResult.from_dict(rec.result, rec.tables)
    assert np.array_equal(back.displacement, x) and np.array_equal(back.force, 3.9 * x)
    assert back.stiffness == pytest.approx(3.9) and back.model == "linear"
    assert rec.units["static_load.force"] == "kip"


def test_bilinear_stiffness_of_the_cart():
    rng = np.random.default_rng(3)
    x = np.linspace(-3, 3, 61)
    f = np.where(np.abs(x) <= 1.0, 3.96 * x, np.sign(x) * (3.96 + 2.0 * (np.abs(x) - 1.0)))
    r = identify_stiffness(x, f + 0.02 * rng.standard_normal(x.size), bilinear=True)
    assert r.stiffness == pytest.approx(3.96, rel=0.02)
    assert r.stiffness_2 == pytest.approx(2.0, rel=0.03)
    assert r.precompression == pytest.approx(1.0, rel=0.05)
    assert r.r_squared > 0.999


@pytest.mark.skipif(synth is None, reason="eftcli.simulate.synth not available")
def test_bilinear_stiffness_from_simulator_static_test():
    from eftcli.config import load_system

    s = synth.static_load(load_system(SYSTEM), noise=0.005, seed=2)
    r = identify_stiffness(s.run.channels["displacement"], s.run.channels["force"], bilinear=True)
    assert r.stiffness == pytest.approx(s.truth["stiffness"], rel=0.02)
    assert r.stiffness_2 == pytest.approx(s.truth["stiffness_2"], rel=0.03)
    assert r.precompression == pytest.approx(s.truth["precompression"], rel=0.05)


def test_bad_structure_inputs(free_run):
    x, _, dt = free_run
    run = Run({"displacement": x}, dt, {})
    with pytest.raises(OptionError, match="--response"):
        identify_damping(run, mass=M, spring=K, response="acceleration")
    with pytest.raises(OptionError, match="no channel 'velocity'"):
        identify_damping(run, mass=M, spring=K, response="velocity")
    with pytest.raises(OptionError, match="mass"):
        identify_damping(run, mass=0.0, spring=K)
    with pytest.raises(OptionError, match="at least 3"):
        identify_stiffness(np.array([1.0, 2.0]), np.array([1.0, 2.0]))
    with pytest.raises(OptionError, match="finite"):
        identify_stiffness(np.array([1.0, np.nan, 2.0]), np.array([1.0, 2.0, 3.0]))
    with pytest.raises(OptionError, match="all displacements are zero"):
        identify_stiffness(np.zeros(5), np.ones(5))


ONE_STORY = SYSTEM.parents[1] / "one-story" / "system.toml"


@pytest.mark.skipif(synth is None, reason="eftcli.simulate.synth not available")
@pytest.mark.parametrize(
    ("system", "offset", "fit_mass"),
    [
        (SYSTEM, -2.0, False),  # cart: twice the 1-in precompression, the other side
        (ONE_STORY, 2.0, True),  # frame: released from beyond the 1.16-in yield (Chapter 8)
    ],
)
def test_damping_beyond_the_breakpoint_needs_the_spring_model(system, offset, fit_mass):
    from eftcli.config import load_system

    cfg = load_system(system)
    s = synth.free_vibration(cfg, offset=offset, duration=10.0, noise=0.002, seed=5)
    mass = cfg.require("structure.mass") * (1.05 if fit_mass else 1.0)
    spring = spring_model(cfg)
    assert spring.kind == s.truth["spring"]
    r = identify_damping(s.run, mass=mass, spring=spring, fit_mass=fit_mass)
    assert r.damping_ratio == pytest.approx(s.truth["damping_ratio"], rel=0.10)
    assert r.friction == pytest.approx(s.truth["friction"], abs=0.25 * FC)
    assert r.follows_record and r.residual_to_noise < 1.5
    assert r.spring == s.truth["spring"] and r.breakpoint == spring.breakpoint
    assert r.noise_rms == pytest.approx(s.truth["noise_rms"]["displacement"], rel=0.15)
    # The same record fitted with a linear spring: wrong, and reported as not following it.
    wrong = identify_damping(s.run, mass=mass, spring=spring.stiffness, fit_mass=fit_mass)
    assert not wrong.follows_record and wrong.residual_to_noise > 10
    assert wrong.to_dict()["breakpoint"] is None


def test_spring_model_from_options_and_system_file():
    from eftcli.config import from_dict, load_system

    s = spring_model(stiffness=3.9)
    assert (s.kind, s.stiffness) == ("linear", 3.9)
    s = spring_model(stiffness=3.9, stiffness_2=1.9, precompression=1.05)
    assert (s.kind, s.stiffness_2, s.breakpoint) == ("precompressed", 1.9, 1.05)
    s = spring_model(stiffness=8.7, stiffness_2=0.26, yield_displacement=1.16)
    assert s.kind == "hysteretic"
    cart = load_system(SYSTEM)
    s = spring_model(cart, stiffness=3.925)  # identified k, the file's k_2 and precompression
    assert (s.kind, s.stiffness, s.stiffness_2, s.breakpoint) == ("precompressed", 3.925, 2.0, 1.0)
    s = spring_model(cart, stiffness_2=1.94, precompression=1.05)
    assert (s.stiffness, s.stiffness_2, s.breakpoint) == (3.96, 1.94, 1.05)
    s = spring_model(cart, yield_displacement=1.5)  # an option changes the model
    assert (s.kind, s.stiffness_2, s.breakpoint) == ("hysteretic", 2.0, 1.5)
    with pytest.raises(OptionError, match="--stiffness: give"):
        spring_model()
    with pytest.raises(OptionError, match="--stiffness: give"):
        spring_model(from_dict({"structure": {"weight": 15.5}}))
    with pytest.raises(OptionError, match="--stiffness-2 needs the breakpoint"):
        spring_model(stiffness=3.9, stiffness_2=2.0)
    with pytest.raises(OptionError, match="--stiffness-2: the precompressed spring"):
        spring_model(stiffness=3.9, precompression=1.0)
    with pytest.raises(OptionError, match="give one"):
        spring_model(stiffness=3.9, stiffness_2=2, precompression=1.0, yield_displacement=1.0)
    with pytest.raises(OptionError, match="--precompression -1.0: must be positive"):
        spring_model(stiffness=3.9, stiffness_2=2, precompression=-1.0)


def test_a_free_vibration_of_fewer_than_three_cycles_is_refused(free_run):
    """The 0.6 s run that 'succeeded' with a friction of 3e-21 kip: too short to tell
    viscous damping from friction (MIN_FREE_VIBRATION_CYCLES)."""
    from eftcli.errors import FormatError

    x, v, dt = free_run
    period = 2 * math.pi * math.sqrt(M / K)
    for seconds, ok in ((0.6, False), (2.5 * period, False), (3.5 * period, True)):
        n = int(seconds / dt) + 1
        run = Run({"displacement": x[:n], "velocity": v[:n]}, dt, {"displacement": "in"})
        if ok:
            assert identify_damping(run, mass=M, spring=K).fit_duration >= 3 * period
        else:
            with pytest.raises(FormatError, match=r"cycles .*needs at least 3 cycles"):
                identify_damping(run, mass=M, spring=K)


def test_damping_result_units_follow_the_compared_response():
    from eftcli.identify.structure import DampingResult

    kw = dict(
        damping_ratio=0.03,
        damping_coefficient=0.024,
        friction=0.006,
        mass=0.04,
        stiffness=3.96,
        stiffness_2=None,
        breakpoint=None,
        natural_frequency_hz=1.58,
        initial_displacement=-0.69,
        initial_velocity=0.0,
        rms_error=0.01,
        noise_rms=0.01,
        confidence_95={"friction": [0.005, 0.007]},
        fit_mass=False,
        force_input=None,
        spring="linear",
        evaluations=10,
        fit_duration=10.0,
    )
    assert DampingResult(response="velocity", **kw).to_record().units["rms_error"] == "in/s"
    d = DampingResult(response="displacement", **kw)
    rec = d.to_record()
    assert rec.units["noise_rms"] == "in" and rec.units["weight"] == "kip"
    assert d.weight == pytest.approx(15.444, abs=1e-3)  # W = m g = 0.04 x 386.1
    back = DampingResult.from_dict(rec.result)  # derived values come back as recorded
    assert back.weight == d.weight and back.confidence_95 == {"friction": [0.005, 0.007]}
    assert back.measured is None and back.residual_to_noise is None
