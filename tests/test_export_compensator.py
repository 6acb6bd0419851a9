"""Portable C99 compensator: built with gcc, driven with ctypes, matched to the Python reference."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from eftcli.config import from_dict
from eftcli.design.compensation import lead_coefficients, lead_time
from eftcli.errors import OptionError, OutputExistsError
from eftcli.export.compensator import FILES, export_compensator
from eftcli.flowtable import FlowCurve

GCC = shutil.which("gcc")
pytestmark = pytest.mark.skipif(GCC is None, reason="gcc not available")

SYSTEM = {
    "structure": {"mass": 0.04015, "stiffness": 3.96, "damping": 0.024},
    "actuator": {"area": 12.73},
    "servovalve": {"gain": 0.1, "delay": 0.005, "flow_gain": 1003.0},
    "hydraulics": {"supply_pressure": 2.65},
    "controller": {"p_gain": 0.8059, "d_gain": 0.0002, "force_conversion": 0.25},
    "compensation": {"velocity_sensitivity": 0.196, "alpha": 0.1, "sample_period": 0.0005},
}
C_F, S_V, FULL = 0.25, 0.196, 10.0
OFFSET_TIME, N0 = 0.25, 500  # s, samples at 0.5 ms


def cfg():
    return from_dict(SYSTEM)


def build(tmp_path: Path, curve, **kwargs):
    out = tmp_path / "c"
    export_compensator(
        cfg(), curve, out, offset_time=OFFSET_TIME, date="2026-01-01T00:00:00Z", **kwargs
    )
    lib = tmp_path / "libeftcomp.so"
    subprocess.run(
        [
            GCC,
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-O2",
            "-fPIC",
            "-shared",
            "-o",
            str(lib),
            *(str(out / f) for f in FILES if f.endswith(".c")),
            "-lm",
        ],
        check=True,
        capture_output=True,
        text=True,
    )
    so = ctypes.CDLL(str(lib))
    so.eft_comp_state_size.restype = ctypes.c_size_t
    so.eft_comp_saturated.restype = ctypes.c_long
    so.eft_comp_step.restype = ctypes.c_double
    so.eft_comp_step.argtypes = [ctypes.c_void_p] + [ctypes.c_double] * 4
    return so, out


def run_c(so, volts: np.ndarray):
    state = ctypes.create_string_buffer(so.eft_comp_state_size())
    params = ctypes.create_string_buffer(so.eft_comp_state_size())  # params fit in the state
    assert so.eft_comp_generated_params(params) == 0
    assert so.eft_comp_init(state, params) == 0
    n = volts.shape[0]
    cols = [np.ascontiguousarray(volts[:, i]) for i in range(4)]
    out, comp = np.zeros(n), np.zeros(n)
    ptr = [c.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for c in (*cols, out, comp)]
    so.eft_comp_run(state, ctypes.c_long(n), *ptr)
    return out, comp, so.eft_comp_saturated(state)


def signals(seed=3, n=6000, vel_amp=30.0):
    """Engineering-unit inputs at 0.5 ms: command and force (kip), velocity (in/s), spool (-)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.0005
    env = np.minimum(t / 0.5, 1.0)
    vel = env * (
        vel_amp * np.sin(2 * np.pi * 1.6 * t) + 5 * np.sin(2 * np.pi * 7.3 * t + 1)
    ) + rng.normal(0, 0.2, n)
    force = env * (6.0 * np.sin(2 * np.pi * 1.6 * t + 2.0)) + rng.normal(0, 0.02, n)
    spool = vel / 60.0 + rng.normal(0, 0.01, n)
    spool = np.where(np.abs(spool) < 1e-4, 1e-4, spool)
    cmd = env * 4.0 * np.sin(2 * np.pi * 1.6 * t + 1.5)
    return cmd, vel, spool, force


def to_volts(cmd, vel, spool, force, seed=5):
    """Prepend the offset-measuring phase and add constant offsets (with noise) to every channel."""
    rng = np.random.default_rng(seed)
    off = np.array([0.02, -0.015, 0.03, 0.01])
    head = off + rng.normal(0, 2e-3, (N0, 4))
    body = np.column_stack([C_F * cmd, S_V * vel, FULL * spool, C_F * force]) + off
    return np.vstack([head, body]), head.mean(axis=0)


def reference(curve, mode, volts, mean):
    from eftcli.simulate.dsp import DspParams, compensation_series

    x = volts[N0:] - mean
    p = DspParams.from_config(cfg(), curve, mode)
    r = compensation_series(p, x[:, 0] / C_F, x[:, 1] / S_V, x[:, 2] / FULL, x[:, 3] / C_F)
    return r.compensation, r.saturated, x[:, 0]


@pytest.mark.parametrize(
    "mode, curve, vel_amp",
    [("nonlinear", FlowCurve.thesis_table_4_2(), 45.0), ("linear", None, 85.0)],
)
def test_matches_python_reference_sample_by_sample(tmp_path, mode, curve, vel_amp):
    so, _ = build(
        tmp_path, curve, mode=mode, beyond="clamp" if mode == "nonlinear" else "extrapolate"
    )
    cmd, vel, spool, force = signals(vel_amp=vel_amp)  # reaches beyond the table
    volts, mean = to_volts(cmd, vel, spool, force)
    out, comp, nsat = run_c(so, volts)
    want, want_sat, cmd_v = reference(curve, mode, volts, mean)
    assert np.all(out[:N0] == 0.0) and np.all(comp[:N0] == 0.0)
    scale = np.max(np.abs(want))
    rel = np.max(np.abs(comp[N0:] - want)) / scale
    assert rel < 1e-9
    assert nsat == want_sat and nsat > 0
    np.testing.assert_allclose(out[N0:], cmd_v + comp[N0:], rtol=1e-12, atol=1e-12 * scale)


def test_extrapolation_beyond_the_table(tmp_path):
    curve = FlowCurve.thesis_table_4_2()
    so, _ = build(tmp_path, curve, mode="nonlinear", beyond="extrapolate", command_gain=1.02)
    cmd, vel, spool, force = signals(seed=11, vel_amp=50.0)
    volts, mean = to_volts(cmd, vel, spool, force)
    out, comp, nsat = run_c(so, volts)
    # Numpy reference of the same algorithm with FlowCurve.spool_for(beyond="extrapolate").
    x = volts[N0:] - mean
    v, s, pl = x[:, 1] / S_V, x[:, 2] / FULL, x[:, 3] / C_F / 12.73
    r = np.where(s > 0, 1 - pl / 2.65, 1 + pl / 2.65)
    q = 12.73 * v / np.sqrt(np.maximum(r, 0.01))
    u = curve.spool_for(q, beyond="extrapolate")
    c_cur, c_in, c_out = lead_coefficients(lead_time(cfg()), 0.1, 0.0005)
    y = np.empty_like(u)
    up = yp = 0.0
    for k, uk in enumerate(u):
        y[k] = c_cur * uk + c_in * up + c_out * yp
        up, yp = uk, y[k]
    want = y / (0.1 * 0.8059)
    assert np.max(np.abs(comp[N0:] - want)) / np.max(np.abs(want)) < 1e-9
    beyond = (q < curve.flow[0]) | (q > curve.flow[-1]) | (r < 0.01)
    assert nsat == int(np.sum(beyond)) > 0 and np.max(np.abs(u)) > 1.0
    np.testing.assert_allclose(out[N0:], 1.02 * x[:, 0] + comp[N0:], rtol=1e-12, atol=1e-12)


def test_init_rejects_bad_constants(tmp_path):
    _, out = build(tmp_path, FlowCurve.thesis_table_4_2())
    (tmp_path / "bad.c").write_text(
        '#include "eft_compensator.h"\n'
        "int main(void) {\n"
        "    eft_comp_params p; eft_comp_state s; int a, b, c;\n"
        "    eft_comp_generated_params(&p); p.flow[3] = p.flow[2]; a = eft_comp_init(&s, &p);\n"
        "    eft_comp_generated_params(&p); p.mode = 7; b = eft_comp_init(&s, &p);\n"
        "    eft_comp_generated_params(&p); p.area = 0.0; c = eft_comp_init(&s, &p);\n"
        "    return (a == -2 && b == -1 && c == -3 && EFT_COMP_SAMPLE_PERIOD == 0.0005) ? 0 : 1;\n"
        "}\n"
    )
    subprocess.run(
        [
            GCC,
            "-std=c99",
            "-Wall",
            "-Werror",
            "-I",
            str(out),
            "-o",
            str(tmp_path / "bad"),
            str(tmp_path / "bad.c"),
            str(out / "eft_compensator.c"),
            str(out / "eft_compensator_params.c"),
            "-lm",
        ],
        check=True,
    )
    assert subprocess.run([str(tmp_path / "bad")]).returncode == 0


def test_export_refuses_overwrite_and_bad_options(tmp_path):
    export_compensator(cfg(), None, tmp_path / "d")
    with pytest.raises(OutputExistsError):
        export_compensator(cfg(), None, tmp_path / "d")
    export_compensator(cfg(), None, tmp_path / "d", overwrite=True)
    with pytest.raises(OptionError):
        export_compensator(cfg(), None, tmp_path / "e", mode="cubic")
    with pytest.raises(OptionError):
        export_compensator(cfg(), None, tmp_path / "e", beyond="wrap")
    assert not (tmp_path / "e").exists()
    text = (tmp_path / "d" / "eft_compensator_params.c").read_text()
    assert "linear K_v = 1003 in^3/s" in text and "SHA-256" in text


def test_level_is_a_fraction_and_over_compensation_is_bounded(tmp_path):
    from eftcli.config import load_system
    from eftcli.export.compensator import MAX_LEVEL

    cfg = load_system(Path(__file__).resolve().parents[1] / "pipelines/sdof-cart/system.toml")
    for level in (100.0, 5.0, MAX_LEVEL * 1.01):  # e.g. a level given in percent
        with pytest.raises(OptionError, match="--level"):
            export_compensator(cfg, None, tmp_path / "d", level=level)
        assert not (tmp_path / "d").exists()
    export_compensator(cfg, None, tmp_path / "d", level=1.1)  # deliberate over-compensation
