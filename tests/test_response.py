"""Expected structural response (Section 2.1, Eq. 3.38): Newmark-beta + Newton-Raphson, springs, friction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eftcli.config import from_dict, load_system
from eftcli.data import Trace
from eftcli.errors import OptionError
from eftcli.response import SpringModel, expected_response, spring_force

M, C, K = 0.04015, 0.024, 3.96  # Table 4.1: kip*s^2/in, kip*s/in, kip/in


def structure(**extra):
    return from_dict({"structure": {"mass": M, "damping": C, "stiffness": K, **extra}})


def closed_form(t, p0, w, m, c, k):
    """Eq. (2.3)-(2.5): response to p0 sin(w t) from rest."""
    wn = math.sqrt(k / m)
    z = c / (2 * math.sqrt(m * k))
    wd = wn * math.sqrt(1 - z * z)
    b = w / wn
    den = (1 - b * b) ** 2 + (2 * z * b) ** 2
    cc = p0 / k * (1 - b * b) / den
    dd = p0 / k * (-2 * z * b) / den
    aa = -dd
    bb = -z / math.sqrt(1 - z * z) * dd - b / math.sqrt(1 - z * z) * cc
    return (
        np.exp(-z * wn * t) * (aa * np.cos(wd * t) + bb * np.sin(wd * t))
        + cc * np.sin(w * t)
        + dd * np.cos(w * t)
    )


@pytest.mark.parametrize("f", [0.5, 1.56, 4.0])
def test_linear_matches_closed_form_eq_2_3(f):
    dt = 0.002
    t = np.arange(0, 8, dt)
    w = 2 * math.pi * f
    force = Trace(0.5 * np.sin(w * t), dt, "kip", "force")
    r = expected_response(structure(), force)
    x = closed_form(t, 0.5, w, M, C, K)
    assert np.max(np.abs(r.displacement - x)) / np.max(np.abs(x)) < 2e-3
    # Substeps reduce the (period-elongation) error of the average-acceleration method.
    r4 = expected_response(structure(), force, substeps=4)
    assert np.max(np.abs(r4.displacement - x)) < np.max(np.abs(r.displacement - x))


def _ivp_reference(cfg, t, p):
    from scipy.integrate import solve_ivp

    spring = spring_force(cfg)

    def rhs(tt, y):
        pt = np.interp(tt, t, p)
        fs, _ = spring.trial(y[0])
        return [y[1], (pt - C * y[1] - fs) / M]

    sol = solve_ivp(
        rhs, (t[0], t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12, max_step=0.001
    )
    return sol.y[0]


def test_precompressed_spring_matches_ode_solver():
    cfg = structure(stiffness_2=2.0, precompression=1.0)
    dt = 0.002
    t = np.arange(0, 6, dt)
    p = 3.0 * np.sin(2 * math.pi * 1.2 * t) * np.minimum(t / 2, 1)
    r = expected_response(cfg, Trace(p, dt, "kip"), substeps=2)
    x = _ivp_reference(cfg, t, p)
    assert np.max(np.abs(r.displacement)) > 1.5  # well beyond the precompression
    assert np.max(np.abs(r.displacement - x)) / np.max(np.abs(x)) < 5e-3


def test_equilibrium_holds_each_step_for_every_spring():
    dt = 0.002
    t = np.arange(0, 5, dt)
    p = 4.0 * np.sin(2 * math.pi * 1.5 * t)
    for extra in (
        {},
        {"stiffness_2": 2.0, "precompression": 1.0},
        {"stiffness_2": 0.5, "yield_displacement": 0.3},
    ):
        r = expected_response(structure(**extra), Trace(p, dt, "kip"))
        resid = p - (M * r.acceleration + C * r.velocity + r.spring_force + r.friction_force)
        assert np.max(np.abs(resid)) < 1e-7


def test_hysteretic_spring_loop_area():
    s = SpringModel("hysteretic", 4.0, 0.5, 0.3)
    xmax = 1.2
    x = xmax * np.sin(np.linspace(0, 2 * np.pi * 3, 30001))
    f = s.series(x)
    # Last cycle: area of the bilinear kinematic-hardening loop 4 (k - k2) x_y (X - x_y).
    last = slice(20000, 30001)
    area = abs(np.sum(0.5 * (f[last][1:] + f[last][:-1]) * np.diff(x[last])))
    assert area == pytest.approx(4 * (4.0 - 0.5) * 0.3 * (xmax - 0.3), rel=1e-3)
    # Bounded by the two hardening lines and elastic on unloading.
    assert np.all(f <= 0.5 * x + 3.5 * 0.3 + 1e-12) and np.all(f >= 0.5 * x - 3.5 * 0.3 - 1e-12)
    fr, kt = s.trial(1.1, 1.2, float(f[2500]))
    assert kt == 4.0 and fr == pytest.approx(f[2500] - 4.0 * 0.1)


def test_coulomb_friction_decay_and_sticking():
    fc = 0.05
    cfg = from_dict({"structure": {"mass": M, "damping": 0.0, "stiffness": K, "friction": fc}})
    dt = 0.002
    r = expected_response(cfg, Trace(np.zeros(9000), dt, "kip"), initial_displacement=1.0)
    x = r.displacement
    turning = np.flatnonzero(np.diff(np.sign(np.diff(x))) != 0)[:8] + 1
    peaks = np.abs(x[turning])
    # Linear decay by 2 F_c / k per half cycle (Section 2.1, "linearly decaying").
    np.testing.assert_allclose(-np.diff(peaks), 2 * fc / K, rtol=0.02)
    # It sticks for good within the band |x| <= F_c / k, with zero velocity.
    assert abs(x[-1]) <= fc / K + 1e-9
    assert np.all(r.velocity[-500:] == 0.0) and np.all(np.diff(x[-500:]) == 0.0)
    # A force below the friction never starts the motion (Fig. 3.8).
    r2 = expected_response(cfg, Trace(np.full(500, 0.9 * fc), dt, "kip"))
    assert np.all(r2.displacement == 0.0)
    np.testing.assert_allclose(r2.friction_force, 0.9 * fc)
    r3 = expected_response(cfg, Trace(np.full(500, 2 * fc), dt, "kip"))
    assert np.max(r3.displacement) > 0


def test_spring_models_from_system_files(sdof_system):
    cart = spring_force(load_system(sdof_system))
    assert (cart.kind, cart.stiffness, cart.stiffness_2, cart.breakpoint) == (
        "precompressed",
        3.96,
        2.0,
        1.0,
    )
    f, kt = cart.trial(2.0)
    assert f == pytest.approx(3.96 + 2.0) and kt == 2.0
    assert spring_force(structure()).trial(-0.5) == (-0.5 * K, K)


def test_bad_force_units_and_peaks():
    with pytest.raises(OptionError, match="kip"):
        expected_response(structure(), Trace(np.zeros(10), 0.01, "in/s^2"))
    with pytest.raises(OptionError):
        expected_response(structure(), Trace(np.zeros(10), 0.01, "kip"), substeps=0)
    r = expected_response(structure(), Trace(np.sin(np.arange(200) * 0.05), 0.01, "kip"))
    assert r.to_dict()["peak_displacement"] == pytest.approx(np.max(np.abs(r.displacement)))
