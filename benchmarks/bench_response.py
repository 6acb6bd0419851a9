"""Benchmark of the expected response (Eq. 3.38, Newmark + Newton-Raphson, Section 6.1.2):
the compiled kernel (:func:`eftcli.response.expected_response`, :mod:`eftcli.sdof_kernel`)
against the plain-Python reference of the same algorithm (``tests/newmark_reference.py``, the
implementation the package used before), in the same process.

Prints, for the 40-s El Centro command (``../shared/records/I-ELC180.AT2``; skipped when
absent) on the cart (precompressed spring, Section 4.4) and the one-story frame (hysteretic,
Chapter 8), and for a 32-s 2-kip sinesweep (0-10 Hz, Section 4.6) on the cart:

* the wall time of each, min and median of 7 runs interleaved (compiled, Python, compiled...),
  and the ratio Python / compiled of the minima and of the medians;
* the largest difference between the two, relative to the peak of each quantity;

and the start-up in fresh processes (best of three), each with a temporary
``NUMBA_CACHE_DIR``: imports + the first El Centro response, cold (numba compiles the kernel,
as on a first run without ``make venv``'s warm-up) and cached (every later run), against the
Python reference's imports + first response.

Run: ``.venv/bin/python benchmarks/bench_response.py``.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT.parent / "shared" / "records" / "I-ELC180.AT2"
CART = ROOT / "pipelines" / "sdof-cart" / "system.toml"
FRAME = ROOT / "pipelines" / "one-story" / "system.toml"
REPEATS = 7
STARTUP_REPEATS = 3
FIELDS = ("displacement", "velocity", "acceleration", "spring_force", "friction_force")

sys.path.insert(0, str(ROOT / "tests"))  # the Python reference lives with the tests

_STARTUP = """
import json, sys, time
t0 = time.perf_counter()
from eftcli.config import load_system
from eftcli.force_commands import make_command
from eftcli.records import read_record
cfg = load_system({system!r})
cmd = make_command(read_record({record!r}), mass=cfg.require("structure.mass")).trace
t1 = time.perf_counter()
if {python!r}:
    sys.path.insert(0, {tests!r})
    from newmark_reference import newmark_reference
    from eftcli.response import spring_force
    r = cfg.require
    s = spring_force(cfg)
    newmark_reference(r("structure.mass"), r("structure.damping"), r("structure.friction"),
                      (s.kind, s.stiffness, s.stiffness_2, s.breakpoint), cmd.samples, cmd.dt)
else:
    from eftcli.response import expected_response
    expected_response(cfg, cmd)
t2 = time.perf_counter()
print(json.dumps({{"inputs": t1 - t0, "first_response": t2 - t1}}))
"""


def reference(cfg, force):
    """The Python reference on the same inputs as :func:`expected_response`."""
    from newmark_reference import newmark_reference

    from eftcli.response import spring_force

    s = spring_force(cfg)
    r = cfg.require
    return newmark_reference(
        r("structure.mass"),
        r("structure.damping"),
        r("structure.friction"),
        (s.kind, s.stiffness, s.stiffness_2, s.breakpoint),
        force.samples,
        force.dt,
    )


def compare(name: str, cfg, force) -> None:
    from eftcli.response import expected_response

    expected_response(cfg, force)  # warm (loads the compiled kernel)
    fast, slow = [], []
    for _ in range(REPEATS):
        t = time.perf_counter()
        got = expected_response(cfg, force)
        fast.append(time.perf_counter() - t)
        t = time.perf_counter()
        ref = reference(cfg, force)
        slow.append(time.perf_counter() - t)
    diff = max(
        float(np.max(np.abs(getattr(got, f) - want)) / max(np.max(np.abs(want)), 1e-30))
        for f, want in zip(FIELDS, ref, strict=True)
    )
    fmin, fmed, smin, smed = min(fast), statistics.median(fast), min(slow), statistics.median(slow)
    print(
        f"{name}: {force.npts} samples, peak |x| {np.max(np.abs(got.displacement)):.3g} in; "
        f"compiled {fmin * 1e3:.2f} ms min / {fmed * 1e3:.2f} ms median, "
        f"Python {smin * 1e3:.0f} ms / {smed * 1e3:.0f} ms: {smin / fmin:.0f}x faster (min), "
        f"{smed / fmed:.0f}x (median); largest difference {diff:.2g} of the peak"
    )


def _startup_once(cache_dir: str, python: bool) -> dict[str, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    code = _STARTUP.format(
        system=str(CART), record=str(RECORD), python=python, tests=str(ROOT / "tests")
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def startup() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        runs = {"Python reference": [_startup_once(tmp, True) for _ in range(STARTUP_REPEATS)]}
    cold = []
    for _ in range(STARTUP_REPEATS):
        with tempfile.TemporaryDirectory() as tmp:
            cold.append(_startup_once(tmp, False))
    runs["compiled, cold compile (empty numba cache)"] = cold
    with tempfile.TemporaryDirectory() as tmp:
        _startup_once(tmp, False)  # populate
        runs["compiled, cached"] = [_startup_once(tmp, False) for _ in range(STARTUP_REPEATS)]
    for name, rs in runs.items():
        each = ", ".join(f"{d['first_response']:.2f}" for d in rs)
        print(
            f"fresh process, first El Centro response, {name}: "
            f"{min(d['first_response'] for d in rs):.2f} s best of {len(rs)} (each: {each} s; "
            "the integrator's imports included - numba's for the compiled one -; record and command excluded)"
        )


def main() -> None:
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"machine: {os.cpu_count()} CPUs, load average {load} (1, 5, 15 min) at the start")
    from eftcli.config import load_system
    from eftcli.force_commands import make_command, make_sweep
    from eftcli.records import read_record

    cart = load_system(CART)
    if RECORD.is_file():
        record = read_record(RECORD)
        for label, path in (("cart, precompressed", CART), ("one-story, hysteretic", FRAME)):
            cfg = load_system(path)
            cmd = make_command(record, mass=cfg.require("structure.mass")).trace
            compare(f"El Centro 40 s ({label})", cfg, cmd)
    else:
        print(f"El Centro skipped: {RECORD} not found")
    compare("sweep 32 s 2 kip (cart)", cart, make_sweep(2.0, 10.0, 32.0, 0.002).trace)
    if RECORD.is_file():
        startup()


if __name__ == "__main__":
    main()
