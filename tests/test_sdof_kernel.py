"""The compiled structure (eftcli.sdof_kernel): springs, sticking friction, and its integrators
against the plain-Python Newmark reference (tests/newmark_reference.py), sample by sample."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from newmark_reference import newmark_reference, spring_series

from eftcli.config import from_dict
from eftcli.data import Trace
from eftcli.errors import ConvergenceError, OptionError
from eftcli.identify.structure import simulate_sdof
from eftcli.response import SpringModel, expected_response, spring_force

M, C, K = 0.04015, 0.024, 3.96  # Table 4.1: kip*s^2/in, kip*s/in, kip/in
SPRINGS = {
    "linear": {},
    "precompressed": {"stiffness_2": 2.0, "precompression": 1.0},  # Section 4.4
    "hysteretic": {"stiffness_2": 0.5, "yield_displacement": 0.3},  # Chapter 8
}
FIELDS = ("displacement", "velocity", "acceleration", "spring_force", "friction_force")


def _cfg(kind, friction):
    return from_dict(
        {
            "structure": {
                "mass": M,
                "damping": C,
                "stiffness": K,
                "friction": friction,
                **SPRINGS[kind],
            }
        }
    )


def _pulse_then_rest(dt=0.002, duration=8.0, seed=5):
    """A noisy 0.8-Hz, 3-kip pulse for 4 s, then nothing: the motion dies out (and sticks)."""
    t = np.arange(0.0, duration, dt)
    rng = np.random.default_rng(seed)
    p = 3.0 * np.sin(2 * math.pi * 0.8 * t) + 0.2 * rng.standard_normal(t.size)
    return np.where(t < 4.0, p, 0.0), dt


def _assert_matches_reference(cfg, p, dt, **kw):
    """Compiled expected response against the Python reference, every sample, every field."""
    got = expected_response(cfg, Trace(p, dt, "kip"), **kw)
    s = spring_force(cfg)
    ref = newmark_reference(
        M,
        C,
        cfg.require("structure.friction"),
        (s.kind, s.stiffness, s.stiffness_2, s.breakpoint),
        p,
        dt,
        x0=kw.get("initial_displacement", 0.0),
        v0=kw.get("initial_velocity", 0.0),
        substeps=kw.get("substeps", 1),
    )
    for name, want in zip(FIELDS, ref, strict=True):
        have = getattr(got, name)
        assert have.shape == want.shape
        # round-off only: the hysteretic state is kept differently in the two (force vs z)
        tol = 1e-10 * max(float(np.max(np.abs(want))), 1e-12)
        np.testing.assert_allclose(have, want, rtol=0, atol=tol, err_msg=name)
    return got


@pytest.mark.parametrize("kind", list(SPRINGS))
@pytest.mark.parametrize("friction", [0.0, 0.2, 0.6])
def test_compiled_newmark_matches_python_reference(kind, friction):
    p, dt = _pulse_then_rest()
    r = _assert_matches_reference(_cfg(kind, friction), p, dt, substeps=2)
    x = r.displacement
    if kind != "linear":  # the nonlinear branch is exercised
        assert np.max(np.abs(x)) > SPRINGS[kind].get("precompression", 0.3)
    if friction > 0:  # stick-slip is exercised: it comes to rest for good in the quiet half
        assert np.all(r.velocity[-200:] == 0.0) and np.ptp(x[-200:]) == 0.0
        assert np.any(np.abs(r.friction_force) < friction)  # static friction below F_c


@pytest.mark.parametrize("kind", list(SPRINGS))
def test_compiled_newmark_matches_reference_from_an_initial_state(kind):
    """Free vibration released from an offset with a velocity (the identification's start)."""
    p = np.zeros(3000)
    _assert_matches_reference(
        _cfg(kind, 0.02), p, 0.005, initial_displacement=1.4, initial_velocity=-3.0, substeps=10
    )


def test_spring_path_matches_reference_for_every_spring():
    path = np.concatenate(
        [np.linspace(0, 2.0, 50), np.linspace(2.0, -1.5, 80), np.linspace(-1.5, 1, 40)]
    )
    rng = np.random.default_rng(3)
    path = np.concatenate([path, 1 + np.cumsum(rng.normal(0, 0.15, 400))])
    for kind in SPRINGS:
        model = SpringModel(kind, 3.96, 2.0 if kind != "linear" else 3.96, 1.0)
        ref = spring_series(kind, model.stiffness, model.stiffness_2, model.breakpoint, path)
        np.testing.assert_allclose(model.series(path), ref, rtol=0, atol=1e-12)
    # the tangent of the hysteretic spring: elastic on unloading from the hardening line
    s = SpringModel("hysteretic", 4.0, 0.5, 0.3)
    f_top = 0.5 * 1.2 + 3.5 * 0.3
    assert s.trial(1.25, 1.2, f_top) == (pytest.approx(f_top + 0.5 * 0.05), 0.5)
    assert s.trial(1.1, 1.2, f_top) == (pytest.approx(f_top - 0.4), 4.0)


def test_unknown_spring_kind_is_an_option_error():
    with pytest.raises(OptionError, match="bilinear"):
        SpringModel("bilinear", 1.0, 1.0, 1.0).series(np.zeros(3))


def test_friction_of_fig_3_8():
    from numba import njit

    from eftcli.sdof_kernel import friction_force, sticks

    @njit
    def call(v, drive, fc):
        return friction_force(v, drive, fc), sticks(drive, fc)

    fc = 0.05
    assert call(1.0, -9.0, fc)[0] == fc  # sliding: against the velocity, whatever drives it
    assert call(-1e-9, 9.0, fc)[0] == -fc
    assert call(0.0, 0.03, fc) == (0.03, True)  # at rest, below F_c: the drive itself
    assert call(0.0, -0.05, fc) == (-0.05, True)  # at the limit it still holds
    assert call(0.0, -0.07, fc) == (-fc, False)  # beyond F_c: it slips, F_c against the drive
    assert call(0.0, 0.0, 0.0) == (0.0, False)  # no friction never sticks


def test_identification_integrator_agrees_with_the_expected_response():
    """Two integrators (velocity Verlet, Newmark) of the one structure model: a hysteretic
    frame with friction driven beyond yield, then free and coming to rest."""
    p, dt = _pulse_then_rest(dt=0.005)
    cfg = _cfg("hysteretic", 0.2)
    exp = expected_response(cfg, Trace(p, dt, "kip"), substeps=10)
    xs, vs = simulate_sdof(
        mass=M, damping=C, friction=0.2, spring=spring_force(cfg), force=p, dt=dt, substeps=10
    )
    peak = float(np.max(np.abs(exp.displacement)))
    assert peak > 3 * 0.3  # well beyond yield
    assert np.max(np.abs(xs - exp.displacement)) < 5e-3 * peak
    assert abs(xs[-1] - exp.displacement[-1]) < 5e-3 * peak  # the same permanent set
    assert vs[-1] == 0.0 and exp.velocity[-1] == 0.0


def test_non_convergence_names_the_time():
    cfg = _cfg("hysteretic", 0.0)
    t = np.arange(0, 2, 0.01)
    force = Trace(3.0 * np.sin(2 * math.pi * t), 0.01, "kip", t0=1.0)
    with pytest.raises(ConvergenceError, match=r"1 iterations at t = 1\.\d+ s"):
        expected_response(cfg, force, max_iterations=1)


def test_read_only_inputs_reuse_the_compiled_kernels():
    """A read-only force is copied, so every call runs the one compiled specialisation."""
    from eftcli import sdof_kernel

    p = np.sin(np.arange(200) * 0.05)
    p.setflags(write=False)
    expected_response(_cfg("precompressed", 0.01), Trace(p, 0.01, "kip"))
    simulate_sdof(mass=M, damping=C, friction=0.01, spring=K, force=p, dt=0.01)
    expected_response(_cfg("linear", 0.0), Trace(np.array(p), 0.01, "kip"))
    simulate_sdof(mass=M, damping=C, friction=0.0, spring=4, force=np.array(p), dt=0.01)
    SpringModel("hysteretic", K, 0.5, 0.3).series(p)
    SpringModel("linear", K, K, math.inf).trial(0.1)
    assert len(sdof_kernel.spring_path.signatures) == 1
    assert len(sdof_kernel.newmark_response.signatures) == 1
    assert len(sdof_kernel.verlet_response.signatures) == 1


def test_response_and_identification_modules_do_not_import_numba():
    code = (
        "import sys\n"
        "import eftcli.response, eftcli.identify.structure\n"
        "print(sorted(m for m in ('numba', 'scipy') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
