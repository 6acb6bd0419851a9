"""Benchmark of the simulator and of ``eft simulate``: a 2-kip sinesweep (0-10 Hz, Section 4.6)
on the full nonlinear model with nonlinear compensation (Table 4.2 flow curve).

Prints, each figure with its reference measured in the same run (interleaved rounds, min and
median; ``_timing.py``):

* the start-up cost, in fresh processes with a temporary ``NUMBA_CACHE_DIR``: a cold
  compilation (empty cache) and a cached start, imports and the first (0.1-s) run apart;
* **kernel against the floor**: ``simulate()`` of the 32-s sweep in this process against the
  same equations written as one plain numba loop (``floor_kernel.py``), after checking that
  both give the same force (to 1e-9 of its peak); target within 1.5x;
* **the whole path**: ``eft simulate`` (command file read, rehearsal with the 10-s DSP start-up,
  summary, expected response, HDF5 output) run in this process, against the library call
  ``simulate()`` of the same command, at 32, 320 and 3200 s: time per simulated second, and
  the marginal speed (longer minus shorter run) of each; target: the command keeps >= 80 % of
  the library's marginal speed, its time per simulated second flat;
* **memory**: the largest resident size of ``eft simulate`` in a fresh process at 32 s and
  3200 s; target: the 3200-s run's growth over the 32-s run (the interpreter and libraries
  are the same) at most twice the size of its output channels;
* **several levels**: ``--level 0.9,0.95,1.0`` (:func:`eftcli.simulate.results.rehearse`)
  against looping the three levels in this process, at 32 and 320 s, and how often the
  expected response was computed (once is the target);
* the step-halving convergence check and a ``scipy.integrate.solve_ivp`` implementation of
  the same equations (its time and the largest force difference).

Run: ``.venv/bin/python benchmarks/bench_simulate.py [--quick]`` (``--quick``: fewer rounds,
no 3200-s runs, and the solve_ivp reference over the first 8 s only, its time scaled).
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
FLOW = ROOT / "sample_data" / "sdof-cart" / "table_4_2_flow.csv"
sys.path.insert(0, str(Path(__file__).resolve().parent))  # _timing, floor_kernel

import _timing as T  # noqa: E402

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


def kernel_against_floor(cfg, flow, rounds: int) -> None:
    """The 32-s sweep: simulate() against the plain numba loop of the same equations."""
    from floor_kernel import floor_inputs, floor_simulate

    from eftcli.force_commands import make_sweep
    from eftcli.simulate import simulate

    cmd = make_sweep(2.0, 10.0, 32.0, 0.002).trace
    res = simulate(cfg, cmd, flow=flow, compensation="nonlinear")  # warm
    args = floor_inputs(res, cmd.samples, cmd.dt)
    out = np.zeros((9, res.run.npts))
    floor_simulate(*args, out)  # compiled (or loaded) before timing
    force = res.run.channels["force"]
    diff = float(np.max(np.abs(out[1] - force)) / np.max(np.abs(force)))
    assert diff <= 1e-9, f"the floor loop and the kernel disagree: {diff:.3g} of the peak force"
    cpu: dict = {}
    times = T.interleaved(
        {
            "simulate()": lambda: simulate(cfg, cmd, flow=flow, compensation="nonlinear"),
            "floor loop": lambda: floor_simulate(*args, out),
        },
        rounds,
        cpu,
    )
    print(
        f"32-s 2-kip sweep, nonlinear compensation, step {res.settings.step * 1e3:g} ms "
        f"({res.settings.substeps * round(cmd.duration / res.settings.sample_period)} RK4 steps):"
    )
    for name, ts in times.items():
        print(f"  {T.line(name, ts)}; {cmd.duration / min(ts):.0f}x real time (min)")
    print(
        f"  kernel / floor: wall {T.ratio_text(times['simulate()'], times['floor loop'])}, "
        f"CPU {T.ratio_text(cpu['simulate()'], cpu['floor loop'])} (target <= 1.5x); "
        f"same force to {diff:.1g} of its peak"
    )


def _write_sweeps(folder: Path, durations) -> dict[float, Path]:
    from eftcli.force_commands import make_sweep, write_command

    paths = {}
    for d in durations:
        p = folder / f"sweep{d:g}.txt"
        write_command(p, make_sweep(2.0, 10.0, d, 0.002).trace, f"bench sweep {d:g} s")
        paths[d] = p
    return paths


def _eft(args: list[str]) -> None:
    import contextlib
    import io

    from eftcli.cli.main import app

    with contextlib.redirect_stdout(io.StringIO()):
        code = app(args, prog_name="eft", standalone_mode=False)
    assert not code, (args, code)


def whole_path(cfg, flow_file: Path, paths: dict[float, Path], rounds: int) -> None:
    """eft simulate in this process against the library call, at each duration."""
    from eftcli.flowtable import read_flow_table
    from eftcli.force_commands import read_command
    from eftcli.limits import OFFSET_AVERAGING_TIME
    from eftcli.simulate import simulate, startup_disturbance

    flow = read_flow_table(flow_file)
    startup = OFFSET_AVERAGING_TIME.value
    kw = {
        "flow": flow,
        "compensation": "nonlinear",
        "startup": startup,
        "initial_force": startup_disturbance(cfg),
        "command_gain": cfg.require("compensation.command_factor"),
    }
    cases = {}
    out = paths[min(paths)].parent
    for d, p in paths.items():
        cmd = read_command(p)
        args = ["simulate", str(p), "-c", str(SYSTEM), "--flow", str(flow_file)]
        args += ["--compensation", "nonlinear", "-o", str(out / f"o{d:g}.h5"), "--force"]
        cases[("eft simulate", d)] = lambda a=args: _eft(a)
        cases[("simulate()", d)] = lambda c=cmd: simulate(cfg, c, **kw)
    for fn in cases.values():
        fn()  # warm: kernels loaded, imports done
    cpu: dict = {}
    times = T.interleaved(cases, rounds, cpu)
    print(f"whole path in this process (the {startup:g}-s DSP start-up included), per simulated s:")
    for key, ts in times.items():
        name, d = key
        sim = d + startup
        lo, med = T.stats(ts)
        clo, cmed = T.stats(cpu[key])
        print(
            f"  {name:13s} {d:6g} s: wall min {1e3 * lo / sim:.3f} / median {1e3 * med / sim:.3f}, "
            f"CPU min {1e3 * clo / sim:.3f} / median {1e3 * cmed / sim:.3f} ms per simulated s"
        )
    ds = sorted(paths)
    for label, tt in (("wall", times), ("CPU", cpu)):
        for name in ("eft simulate", "simulate()"):
            per_s = [T.stats(tt[(name, d)])[0] / (d + startup) for d in ds]
            steps = ", ".join(
                f"{p / per_s[0]:.2f}x at {d:g} s" for p, d in zip(per_s, ds, strict=True)
            )
            print(f"  {name} {label} per simulated s (min) against {ds[0]:g} s: {steps} (flat: 1)")
        for d in ds[1:]:
            speed = {}
            for name in ("eft simulate", "simulate()"):
                a, b = (T.stats(tt[(name, x)]) for x in (ds[0], d))
                speed[name] = [(d - ds[0]) / max(b[i] - a[i], 1e-9) for i in (0, 1)]
            keep = [100 * speed["eft simulate"][i] / speed["simulate()"][i] for i in (0, 1)]
            print(
                f"  {label} marginal {d:g} s minus {ds[0]:g} s: eft simulate "
                f"{speed['eft simulate'][0]:.0f}x / {speed['eft simulate'][1]:.0f}x real time, "
                f"simulate() {speed['simulate()'][0]:.0f}x / {speed['simulate()'][1]:.0f}x "
                f"(min / median): the command keeps {keep[0]:.0f}% / {keep[1]:.0f}% of the "
                "library's speed (target >= 80%)"
            )


_MEM = """
import resource, sys
if {traced!r}:
    import tracemalloc
    tracemalloc.start()
from eftcli.cli.main import app
try:
    app({args!r}, prog_name="eft", standalone_mode=False)
finally:
    if {traced!r}:
        print("MEM", tracemalloc.get_traced_memory()[1], file=sys.stderr)
    else:  # the high-water mark of this process (ru_maxrss would count the parent's fork)
        hwm = [ln for ln in open("/proc/self/status") if ln.startswith("VmHWM:")]
        kib = int(hwm[0].split()[1]) if hwm else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        print("MEM", kib * 1024, file=sys.stderr)
"""


def _memory_of(args: list[str], traced: bool) -> float:
    res = subprocess.run(
        [sys.executable, "-c", _MEM.format(args=args, traced=traced)],
        capture_output=True,
        text=True,
        check=True,
    )
    return int(res.stderr.split("MEM")[-1].split()[0]) / 2**20


def memory(flow_file: Path, paths: dict[float, Path]) -> None:
    """Largest resident size of eft simulate in a fresh process, at the shortest and longest
    command; and (another process each) the peak of what Python and numpy allocated."""
    import h5py

    ds = sorted(paths)
    mem = {}
    for d in (ds[0], ds[-1]):
        out = paths[d].parent / f"m{d:g}.h5"
        args = ["simulate", str(paths[d]), "-c", str(SYSTEM), "--flow", str(flow_file)]
        args += ["--compensation", "nonlinear", "-o", str(out), "--force"]
        rss, peak = _memory_of(args, False), _memory_of(args, True)
        with h5py.File(out) as fh:
            size = sum(fh[k].size * fh[k].dtype.itemsize for k in fh) / 2**20
        mem[d] = (rss, peak, size)
        print(
            f"eft simulate {d:g} s in a fresh process: max RSS {rss:.0f} MiB; peak allocated "
            f"(tracemalloc, another process) {peak:.0f} MiB; output channels (time included) "
            f"{size:.1f} MiB"
        )
    (r0, p0, s0), (r1, p1, s1) = mem[ds[0]], mem[ds[-1]]
    print(
        f"  growth {ds[-1]:g} s over {ds[0]:g} s (the interpreter and its libraries are the "
        f"same): max RSS {r1 - r0:.0f} MiB = {(r1 - r0) / (s1 - s0):.2f}x, peak allocated "
        f"{p1 - p0:.0f} MiB = {(p1 - p0) / (s1 - s0):.2f}x the growth of the output channels "
        "(target <= 2x)"
    )


LEVELS = (0.9, 0.95, 1.0)


def levels(cfg, flow, rounds: int, durations) -> None:
    """--level 0.9,0.95,1.0 against three runs in this process; expected responses counted."""
    from eftcli import response
    from eftcli.force_commands import make_sweep
    from eftcli.simulate import startup_disturbance
    from eftcli.simulate.results import rehearse

    kw = {
        "flow": flow,
        "compensation": "nonlinear",
        "startup": 10.0,
        "initial_force": startup_disturbance(cfg),
    }
    calls = [0]
    real = response.expected_response

    def counted(*a, **k):
        calls[0] += 1
        return real(*a, **k)

    for d in durations:
        cmd = make_sweep(2.0, 10.0, d, 0.002).trace
        cases = {
            "--level 0.9,0.95,1.0": lambda c=cmd: rehearse(cfg, c, levels=LEVELS, **kw),
            "loop of 3 in one process": lambda c=cmd: [
                rehearse(cfg, c, levels=(x,), **kw) for x in LEVELS
            ],
        }
        response.expected_response = counted
        try:
            calls[0] = 0
            cases["--level 0.9,0.95,1.0"]()
            once = calls[0]
        finally:
            response.expected_response = real
        times = T.interleaved(cases, rounds)
        print(f"three levels, {d:g}-s sweep (+ 10-s start-up):")
        for name, ts in times.items():
            print(f"  {T.line(name, ts, 's', 1.0)}")
        print(
            f"  --level / loop: {T.ratio_text(times['--level 0.9,0.95,1.0'], times['loop of 3 in one process'])}"
            f" (target < 1); expected response computed {once}x for the three levels"
        )


def main() -> None:
    quick = "--quick" in sys.argv
    rounds = 3 if quick else 7
    print(T.machine())
    cold, cached = startup_seconds()
    print(_startup_line("cold compile (empty numba cache)", cold))
    print(_startup_line("cached (kernels loaded from the numba cache)", cached))

    from eftcli.config import load_system
    from eftcli.flowtable import FlowCurve
    from eftcli.force_commands import make_sweep
    from eftcli.simulate import simulate

    cfg = load_system(SYSTEM)
    flow = FlowCurve.thesis_table_4_2()
    kernel_against_floor(cfg, flow, 3 * rounds)
    durations = (32.0, 320.0) if quick else (32.0, 320.0, 3200.0)
    with tempfile.TemporaryDirectory() as tmp:
        paths = _write_sweeps(Path(tmp), durations)
        whole_path(cfg, FLOW, paths, 3 if quick else 5)
        memory(FLOW, paths)
    levels(cfg, flow, 3 if quick else 5, (32.0, 320.0))

    duration = 32.0
    cmd = make_sweep(2.0, 10.0, duration, 0.002).trace
    res = simulate(cfg, cmd, flow=flow, compensation="nonlinear")
    wall = min(
        T.interleaved({"k": lambda: simulate(cfg, cmd, flow=flow, compensation="nonlinear")}, 3)[
            "k"
        ]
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
