"""Benchmark of the simulator: a 32-s, 2-kip sinesweep (0-10 Hz, Section 4.6) on the full
nonlinear model with nonlinear compensation (Table 4.2 flow curve), against a
straightforward ``scipy.integrate.solve_ivp`` implementation of the same equations.

Prints:

* the machine's load average (other processes slow every timing below);
* the start-up cost, each measured in fresh processes (best and each of three) with a
  temporary ``NUMBA_CACHE_DIR``: a cold compilation (empty cache: numba compiles the
  kernels from scratch, as on a first run without ``make venv``'s warm-up) and a cached
  start (the kernels loaded from the cache, as on every later run); imports and the first
  (0.1-s) simulation separately, and the whole process including the interpreter;
* the wall time of the 32-s sweep (best of five, after a warm-up run) and its speed
  relative to real time, at the step the model chooses;
* the step-halving convergence check (force change against its peak);
* the solve_ivp reference: its time and the largest force difference.

Run: ``.venv/bin/python benchmarks/bench_simulate.py [--quick]`` (``--quick`` integrates the
solve_ivp reference over the first 8 s only and scales its time).
"""

from __future__ import annotations

import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SYSTEM = ROOT / "pipelines" / "sdof-cart" / "system.toml"

_STARTUP = """
import json, time
t0 = time.perf_counter()
from eftcli.config import load_system
from eftcli.force_commands import make_sweep
from eftcli.flowtable import FlowCurve
from eftcli.simulate import simulate
from eftcli.simulate import kernel  # imports numba
t1 = time.perf_counter()
cfg = load_system({system!r})
cmd = make_sweep(2.0, 10.0, 0.1, 0.002).trace
simulate(cfg, cmd, flow=FlowCurve.thesis_table_4_2(), compensation="nonlinear")
t2 = time.perf_counter()
print(json.dumps({{"imports": t1 - t0, "first_run": t2 - t1, "in_process": t2 - t0}}))
"""

#: Fresh processes per start-up measurement (the machine's load varies from run to run).
STARTUP_REPEATS = 3


def _startup_once(cache_dir: str) -> dict[str, float]:
    """One new interpreter: imports + the first (tiny, 0.1-s) nonlinear-compensation run
    with numba's cache in ``cache_dir``; the times in s, plus the whole process's wall time."""
    import json
    import os

    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    t = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", _STARTUP.format(system=str(SYSTEM))],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    wall = time.perf_counter() - t
    d = json.loads(out.stdout.strip().splitlines()[-1])
    d["process"] = wall
    return d


def startup_seconds() -> tuple[list[dict[str, float]], list[dict[str, float]]]:
    """Start-up cost measured in fresh processes, each with a temporary NUMBA_CACHE_DIR.

    Returns
    -------
    (cold, cached) : lists of dict
        ``cold``: an empty cache each time (numba compiles the kernels from scratch, as on
        the first run after installing without ``make venv``'s warm-up); ``cached``: the
        same cache directory after one populating run (every later run, e.g. after
        ``python -m eftcli.simulate.warmup``).  Keys ``imports``, ``first_run``,
        ``in_process`` (their sum) and ``process`` (wall time of the whole interpreter), s.
    """
    cold = []
    for _ in range(STARTUP_REPEATS):
        with tempfile.TemporaryDirectory() as tmp:
            cold.append(_startup_once(tmp))
    with tempfile.TemporaryDirectory() as tmp:
        _startup_once(tmp)  # populate
        cached = [_startup_once(tmp) for _ in range(STARTUP_REPEATS)]
    return cold, cached


def _startup_line(name: str, runs: list[dict[str, float]]) -> str:
    best = min(runs, key=lambda d: d["in_process"])
    each = ", ".join(f"{d['in_process']:.2f}" for d in runs)
    return (
        f"start-up, {name}: {best['in_process']:.2f} s best of {len(runs)} fresh processes "
        f"(each: {each} s; imports {best['imports']:.2f} s + first run {best['first_run']:.2f} s; "
        f"whole process incl. interpreter {best['process']:.2f} s)"
    )


# -- the reference: the same equations written plainly for solve_ivp ------------------------
def reference_solve_ivp(cfg, command, flow, duration: float):
    """Integrate the Chapter 3 model with nonlinear compensation using solve_ivp, one call per
    DSP sample period (the compensation is held between samples), RK45, rtol 1e-8."""
    from scipy.integrate import solve_ivp

    from eftcli.design.compensation import lead_coefficients, lead_time

    r = cfg.require
    m, c, k, fc = (
        r("structure.mass"),
        r("structure.damping"),
        r("structure.stiffness"),
        r("structure.friction"),
    )
    k2, xb = r("structure.stiffness_2"), r("structure.precompression")
    a, ka, cl = r("actuator.area"), r("actuator.compressibility"), r("actuator.leakage")
    ps = r("hydraulics.supply_pressure")
    tau, kvp, av = (
        r("servovalve.pilot_time_constant"),
        r("servovalve.pilot_flow_gain"),
        r("servovalve.spool_area"),
    )
    k3, xvm, ks = r("servovalve.lvdt_gain"), r("servovalve.max_stroke"), r("servovalve.gain")
    gp, gd, cf = r("controller.p_gain"), r("controller.d_gain"), r("controller.force_conversion")
    period = r("compensation.sample_period")
    c_cur, c_in, c_out = lead_coefficients(lead_time(cfg), r("compensation.alpha"), period)
    t_cmd = command.times()
    u_cmd = command.samples
    slope = np.diff(u_cmd) / command.dt

    def spring(x):
        if abs(x) <= xb:
            return k * x
        return math.copysign(k * xb + k2 * (abs(x) - xb), x)

    def rhs(t, y, vc, stuck):
        x, xd, pl, xv, q = y
        i = min(int(t / command.dt), len(slope) - 1)
        u = u_cmd[i] + slope[i] * (t - t_cmd[i])
        du = slope[i]
        f = a * pl
        if stuck:
            acc, vel = 0.0, 0.0
        else:
            fnet = f - c * xd - spring(x)
            fr = (
                math.copysign(fc, xd)
                if xd != 0
                else (math.copysign(fc, fnet) if abs(fnet) > fc else fnet)
            )
            acc, vel = (fnet - fr) / m, xd
        qv = float(np.interp(min(max(xv, -1.0), 1.0), flow.spool, flow.flow))
        s = 1.0 - math.copysign(1.0, xv) * pl / ps if xv != 0 else 1.0
        ql = qv * math.sqrt(max(s, 0.0))  # Eq. 3.24
        pld = (ql - cl * pl - a * xd) / ka  # Eq. 3.37
        uv = min(max(cf * u + vc, -10.0), 10.0)
        v = gp * (uv - cf * f) + gd * (cf * du - cf * a * pld)  # Eq. 3.1
        v = min(max(v, -10.0), 10.0)
        dxv = q / (av * xvm)  # Eq. 3.6
        if (xv >= 1 and dxv > 0) or (xv <= -1 and dxv < 0):
            dxv = 0.0
        dq = (kvp * (v - k3 * xvm * xv) - q) / tau  # Eq. 3.4 with Eq. 3.3
        return [vel, acc, pld, dxv, dq]

    n = int(round(duration / period))
    y = np.zeros(5)
    vc = 0.0
    u_prev = y_prev = 0.0
    stuck = True
    force = np.zeros(n + 1)
    for kp in range(n):
        t0 = kp * period
        # DSP sample (Section 6.4)
        pl = y[2]
        flow_c = a * y[1]
        corr = 1 - pl / ps if y[3] > 0 else 1 + pl / ps
        flow_c /= math.sqrt(max(corr, 0.01))
        req = float(np.interp(flow_c, flow.flow, flow.spool))
        lead = c_cur * req + c_in * u_prev + c_out * y_prev
        u_prev, y_prev = req, lead
        vnew = lead / (ks * gp)
        y[4] += kvp * gd * (vnew - vc) / tau  # D gain on the held step
        vc = vnew
        force[kp] = a * y[2]
        sol = solve_ivp(rhs, (t0, t0 + period), y, args=(vc, stuck), rtol=1e-8, atol=1e-10)
        y_new = sol.y[:, -1].copy()
        y_new[3] = min(max(y_new[3], -1.0), 1.0)
        drive = a * y_new[2] - spring(y_new[0])
        if stuck:
            stuck = abs(drive) <= fc
        elif y[1] * y_new[1] <= 0 and abs(drive) <= fc:
            stuck, y_new[1] = True, 0.0
        y = y_new
    force[n] = a * y[2]
    return force


def main() -> None:
    quick = "--quick" in sys.argv
    import os

    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"machine: {os.cpu_count()} CPUs, load average {load} (1, 5, 15 min) at the start")
    cold, cached = startup_seconds()
    print(_startup_line("cold compile (empty numba cache)", cold))
    print(_startup_line("cached (kernels loaded from the numba cache)", cached))

    from eftcli.config import load_system
    from eftcli.flowtable import FlowCurve
    from eftcli.force_commands import make_sweep
    from eftcli.simulate import simulate

    cfg = load_system(SYSTEM)
    flow = FlowCurve.thesis_table_4_2()
    duration = 32.0
    cmd = make_sweep(2.0, 10.0, duration, 0.002).trace
    simulate(cfg, cmd, flow=flow, compensation="nonlinear")  # warm
    times = []
    for _ in range(5):
        t = time.perf_counter()
        res = simulate(cfg, cmd, flow=flow, compensation="nonlinear")
        times.append(time.perf_counter() - t)
    wall = min(times)
    print(
        f"32-s 2-kip sweep, nonlinear compensation: step {res.settings.step * 1e3:g} ms, "
        f"wall {wall * 1e3:.1f} ms (median {np.median(times) * 1e3:.1f} ms), "
        f"{duration / wall:.0f}x faster than real time"
    )
    chk = simulate(cfg, cmd, flow=flow, compensation="nonlinear", check_step=True).convergence
    print(
        f"convergence: halving the step to {chk.step / 2 * 1e3:g} ms changes the force by "
        f"{chk.max_change:.3g} kip = {100 * chk.relative_change:.4f}% of its peak {chk.peak_force:.3f} kip"
    )
    ref_span = 8.0 if quick else duration
    t = time.perf_counter()
    f_ref = reference_solve_ivp(cfg, cmd, flow, ref_span)
    ref_wall = time.perf_counter() - t
    ref_full = ref_wall * duration / ref_span
    fine = simulate(
        cfg, cmd, flow=flow, compensation="nonlinear", output_dt=res.settings.sample_period
    )
    f_sim = fine.run.channels["force"][: f_ref.size]
    diff = float(np.max(np.abs(f_sim - f_ref)))
    scaled = f" (scaled from the first {ref_span:g} s)" if quick else ""
    print(
        f"solve_ivp reference (RK45, rtol 1e-8, one call per DSP period): {ref_full:.1f} s{scaled}; "
        f"the compiled kernel is {ref_full / wall:.0f}x faster"
    )
    print(
        f"largest force difference kernel vs solve_ivp: {diff:.3g} kip "
        f"({100 * diff / np.max(np.abs(f_ref)):.3f}% of the peak)"
    )


if __name__ == "__main__":
    main()
