"""Benchmark of `eft screen`: 300 records (AT2, COSMOS and ESM files of 20-40 s, five bad files
among them) screened for the Table 4.1 cart with the Table 4.2 flow curve, on 2 processes.

The largest passing scale is the largest that passes every row of the nominal `eft check`
(capacity rows, stability, command content, signals, interlocks and the rehearsal after the
DSP's 10 s start-up).  Prints:

* the wall time of the whole screening (``screen_records``, 2 workers), min and median of 5
  runs, and per record; the target is < 60 s for 300 records on 2 cores;
* interleaved with it, the reference: a bisection with `eft check` itself
  (:func:`eftcli.design.gonogo.go_no_go`, to 0.01 %; what a user does by hand) on the first
  records in one process, and the screening of the same records in one process: the ratio
  of their times, and the largest difference of the largest passing scale (the acceptance
  limit is 0.5 %), with agreement on the records that no scale passes;
* the CPU time of the screening over all its processes: on a shared machine the wall time
  grows with the other work, the CPU time hardly; CPU time / 2 is the wall time on 2 idle
  cores;
* the checks per record of the screening's search: capacity-row checks (no rehearsal) and
  `eft check` runs (one rehearsal each), min / median / mean / max, and how the records end
  (a passing scale, or no scale passes and why);
* with ``--robust``: the first 4 records screened with the robust check too (2 workers) for
  the cart (whose robust check passes no scale: a stability row at a corner) and for the
  one-story frame of Chapter 8 (linear K_v): time and `eft check --robust` runs per record
  (each rehearses the nominal point and the 32 corners).

Run: ``.venv/bin/python benchmarks/bench_screen.py [--quick] [--robust]`` (``--quick``: 60
records, 3 runs).
"""

from __future__ import annotations

import os
import resource
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from eftcli.config import load_system  # noqa: E402
from eftcli.constants import IN_PER_CM  # noqa: E402
from eftcli.design.gonogo import go_no_go  # noqa: E402
from eftcli.flowtable import FlowCurve  # noqa: E402
from eftcli.force_commands import make_command  # noqa: E402
from eftcli.records import read_record  # noqa: E402
from eftcli.records.at2 import write_at2  # noqa: E402
from eftcli.records.synthetic import synthetic_record  # noqa: E402
from eftcli.screen import CheckOptions, ScreenOptions, screen_records  # noqa: E402

SYSTEM = ROOT / "pipelines" / "sdof-cart" / "system.toml"
ONE_STORY = ROOT / "pipelines" / "one-story" / "system.toml"


def _esm(path: Path, acc_cm: np.ndarray, dt: float) -> None:
    head = [
        "EVENT_NAME: BENCH",
        "NETWORK: XX",
        "STATION_CODE: B",
        "STREAM: HNE",
        "DATA_TYPE: ACCELERATION",
        "UNITS: cm/s^2",
        f"NDATA: {acc_cm.size}",
        f"SAMPLING_INTERVAL_S: {dt}",
    ]
    path.write_text("\n".join(head + [f"{v:.6e}" for v in acc_cm]) + "\n")


def _cosmos(path: Path, acc_cm: np.ndarray, dt: float) -> None:
    text = ["Corrected accelerogram   (Format v01.20 with 13 text lines) Src: bench"]
    text += [
        "Bench event",
        "",
        "",
        "Statn No: 01- 00001  Code:XX-00001  Bench",
        "",
        "",
        "Chan  1:  360 Deg",
    ]
    text += [
        "",
        "",
        "",
        "",
        "Values used when parameter or data value is unknown/unspecified:   -999, -999.0",
    ]
    reals = np.full(100, -999.0)
    reals[61] = dt * 1000
    out = text + [" 100 Integer-header values follow on  10 lines, Format= (10I8)"]
    out += ["".join(f"{-999:8d}" for _ in range(10))] * 10
    out += [" 100 Real-header values follow on  17 lines, Format= (6F13.6)"]
    out += ["".join(f"{v:13.6f}" for v in reals[i : i + 6]) for i in range(0, 100, 6)]
    out += ['   0 Comment line(s) follow, each starting with a "|":']
    out += [
        f"  {acc_cm.size} acceleration pts, approx 30 secs, units=cm/sec2 (04), Format=(8F10.5)"
    ]
    out += ["".join(f"{v:10.5f}" for v in acc_cm[i : i + 8]) for i in range(0, acc_cm.size, 8)]
    out += ["End-of-data for Chan  1 acceleration"]
    path.write_text("\n".join(out) + "\n")


def make_records(folder: Path, n: int) -> list[Path]:
    rng = np.random.default_rng(14)
    paths = []
    for i in range(n):
        if i % 60 == 59:  # one bad file in 60
            p = folder / f"bad{i}.at2"
            p.write_text("this is not a record\n")
            paths.append(p)
            continue
        dt = (0.005, 0.01)[i % 2]
        rec = synthetic_record(
            duration=float(rng.uniform(20, 40)),
            dt=dt,
            pga=float(rng.uniform(0.1, 0.5)),
            f_g=float(rng.uniform(1.5, 4)),
            seed=i,
        )
        kind = i % 3
        if kind == 0:
            p = folder / f"r{i}.at2"
            write_at2(str(p), rec, ("BENCH", f"EVENT {i}, STATION, 0"))
        elif kind == 1:
            p = folder / f"r{i}.ASC"
            _esm(p, rec.samples / IN_PER_CM, dt)
        else:
            p = folder / f"r{i}.V2"
            _cosmos(p, rec.samples / IN_PER_CM, dt)
        paths.append(p)
    return paths


def bisection(cfg, cmd, flow, rel=1e-4) -> tuple[float | None, int]:
    """Largest scale passing `eft check` by bisection (``None``: none down to 1/1024), and the
    number of checks it took."""
    n = 0

    def ok(s):
        nonlocal n
        n += 1
        return go_no_go(cfg, replace(cmd, samples=cmd.samples * s), flow=flow).passed

    lo, hi = 0.0, 1.0
    if ok(hi):
        while ok(2 * hi):
            hi *= 2
        lo, hi = hi, 2 * hi
    else:
        while not ok(hi / 2):
            hi /= 2
            if hi < 1 / 1024:
                return None, n
        lo = hi / 2
    while hi - lo > rel * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo, n


def main() -> None:
    quick = "--quick" in sys.argv
    n, runs, n_ref = (60, 3, 6) if quick else (300, 5, 10)
    cfg = load_system(SYSTEM)
    flow = FlowCurve.thesis_table_4_2()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        paths = make_records(folder, n)
        subset = [p for p in paths if not p.name.startswith("bad")][:n_ref]
        # warm-up (numba kernels, imports)
        screen_records(subset[:2], cfg, flow, workers=1)
        wall, cpu, ref_t, sub_t, worst, ref_checks = [], [], [], [], 0.0, []
        disagree = []
        result = None
        for _ in range(runs):
            t, c = time.perf_counter(), _cpu()
            result = screen_records([folder], cfg, flow, ScreenOptions(), workers=2)
            wall.append(time.perf_counter() - t)
            cpu.append(_cpu() - c)
            t = time.perf_counter()
            sub = screen_records(subset, cfg, flow, workers=1)
            sub_t.append(time.perf_counter() - t)
            t = time.perf_counter()
            refs = {}
            for p in subset:
                rec = read_record(p)
                cmd = make_command(rec, mass=cfg.require("structure.mass"), scale=1.0).trace
                refs[str(p)], k = bisection(cfg, cmd, flow)
                ref_checks.append(k)
            ref_t.append(time.perf_counter() - t)
            for r in sub.rows:
                ref = refs[r.file]
                if ref is None or r.no_scale:
                    if (ref is None) != bool(r.no_scale):
                        disagree.append(r.file)
                    continue
                worst = max(worst, abs(r.max_scale / ref - 1))
        assert result is not None
        good = [r for r in result.rows if not r.error]
        passing = [r for r in good if not r.no_scale]
        print(
            f"records: {result.files} files, {len(good)} screened, {result.failed} bad (listed, batch not stopped); "
            f"{len(passing)} with a passing scale, {len(good) - len(passing)} that no scale passes "
            f"({', '.join(sorted({r.binding_limit for r in good if r.no_scale}))})"
        )
        print(
            f"eft screen, 2 workers, {n} records: min {min(wall):.2f} s, median {statistics.median(wall):.2f} s "
            f"({1000 * min(wall) / n:.1f} ms per record; target < 60 s for 300); load average "
            f"{os.getloadavg()[0]:.1f} on {len(os.sched_getaffinity(0))} CPUs"
        )
        print(
            f"CPU time of the screening, all processes: min {min(cpu):.2f} s, median "
            f"{statistics.median(cpu):.2f} s ({1000 * min(cpu) / n:.1f} ms per record): "
            f"{min(cpu) / 2:.1f} s on 2 idle cores"
        )
        print(
            f"{n_ref} records in one process: screening {statistics.median(sub_t):.2f} s, bisection with eft check "
            f"{statistics.median(ref_t):.2f} s ({statistics.median(ref_checks):g} checks per record): "
            f"ratio {statistics.median(ref_t) / statistics.median(sub_t):.1f}x (median of {runs})"
        )
        print(
            f"largest passing scale vs the bisection with eft check: worst difference {100 * worst:.3f} % "
            f"(limit 0.5 %); 'no scale passes' disagreements: {len(disagree)}"
        )
        for name, vals in (
            ("capacity-row checks", [r.capacity_checks for r in good]),
            ("eft check runs (rehearsals)", [r.checks for r in good]),
            ("eft check runs, records with a passing scale", [r.checks for r in passing]),
            ("eft check runs, records no scale passes", [r.checks for r in good if r.no_scale]),
        ):
            if vals:
                print(
                    f"{name} per record: min {min(vals)}, median {statistics.median(vals):g}, "
                    f"mean {statistics.mean(vals):.2f}, max {max(vals)}"
                )
        pgas = [r.max_pga_g for r in passing]
        if pgas:
            print(
                f"largest passing PGA: {min(pgas):.3f} to {max(pgas):.3f} g; binding: "
                f"{sorted({r.binding_limit for r in passing})}"
            )
        if "--robust" in sys.argv:
            four = [p for p in paths if not p.name.startswith("bad")][:4]
            for name, system, curve in (
                ("cart", cfg, flow),
                ("one-story", load_system(ONE_STORY), None),
            ):
                t, c = time.perf_counter(), _cpu()
                opts = ScreenOptions(check=CheckOptions(robust=True))
                rob = screen_records(four, system, curve, opts, workers=2)
                t, c = time.perf_counter() - t, _cpu() - c
                print(
                    f"robust, {name}: {len(four)} records in {t:.1f} s ({t / len(four):.1f} s per "
                    f"record; CPU {c / len(four):.1f} s per record); eft check --robust runs per "
                    f"record: {[r.robust_checks for r in rob.rows]}"
                )
                for r in rob.rows:
                    what = (
                        r.no_scale_robust
                        or f"{r.max_scale_robust:.4g} of {r.max_scale:.4g} nominal "
                        f"({r.binding_limit_robust} at {r.binding_corner_robust})"
                    )
                    print(f"  {Path(r.file).name}: {what}")


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the pool's workers)."""
    me, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


if __name__ == "__main__":
    main()
