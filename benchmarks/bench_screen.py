"""Benchmark of `eft screen`: 300 records (AT2, COSMOS and ESM files of 20-40 s, five bad files
among them) screened for the Table 4.1 cart with the Table 4.2 flow curve, on 2 processes.

Prints:

* the wall time of the whole screening (``screen_records``, 2 workers), min and median of 5
  runs, and per record; the target is < 60 s for 300 records on 2 cores;
* interleaved with it, the reference: a bisection with the capacity check (what a user does by
  hand with `eft check`, to 0.01 %) on the first 20 records in one process, and the screening
  of the same 20 in one process: the ratio of their times, and the largest difference of the
  largest passing scale (the acceptance limit is 0.5 %);
* the capacity checks per record of the screening's search.

Run: ``.venv/bin/python benchmarks/bench_screen.py [--quick]`` (``--quick``: 60 records, 3 runs).
"""

from __future__ import annotations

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
from eftcli.design.capacity import check_capacity  # noqa: E402
from eftcli.flowtable import FlowCurve  # noqa: E402
from eftcli.force_commands import make_command  # noqa: E402
from eftcli.records import read_record  # noqa: E402
from eftcli.records.at2 import write_at2  # noqa: E402
from eftcli.records.synthetic import synthetic_record  # noqa: E402
from eftcli.screen import ScreenOptions, screen_records  # noqa: E402

SYSTEM = ROOT / "pipelines" / "sdof-cart" / "system.toml"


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


def bisection(cfg, cmd, flow, rel=1e-4) -> float:
    def ok(s):
        return check_capacity(cfg, replace(cmd, samples=cmd.samples * s), flow).passed

    lo, hi = 0.0, 1.0
    while ok(hi):
        lo, hi = hi, hi * 2
    while hi - lo > rel * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def main() -> None:
    quick = "--quick" in sys.argv
    n, runs = (60, 3) if quick else (300, 5)
    cfg = load_system(SYSTEM)
    flow = FlowCurve.thesis_table_4_2()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        paths = make_records(folder, n)
        subset = [p for p in paths if not p.name.startswith("bad")][:20]
        # warm-up (numba kernels, imports)
        screen_records(subset[:2], cfg, flow, workers=1)
        wall, ref_t, sub_t, worst = [], [], [], 0.0
        result = None
        for _ in range(runs):
            t = time.perf_counter()
            result = screen_records([folder], cfg, flow, ScreenOptions(), workers=2)
            wall.append(time.perf_counter() - t)
            t = time.perf_counter()
            sub = screen_records(subset, cfg, flow, workers=1)
            sub_t.append(time.perf_counter() - t)
            t = time.perf_counter()
            refs = {}
            for p in subset:
                rec = read_record(p)
                cmd = make_command(rec, mass=cfg.require("structure.mass"), scale=1.0).trace
                refs[str(p)] = bisection(cfg, cmd, flow)
            ref_t.append(time.perf_counter() - t)
            for r in sub.rows:
                worst = max(worst, abs(r.max_scale / refs[r.file] - 1))
        assert result is not None
        good = [r for r in result.rows if not r.error]
        checks = [r.checks for r in good]
        print(
            f"records: {result.files} files, {len(good)} screened, {result.failed} bad (listed, batch not stopped)"
        )
        print(
            f"eft screen, 2 workers, {n} records: min {min(wall):.2f} s, median {statistics.median(wall):.2f} s "
            f"({1000 * min(wall) / n:.1f} ms per record; target < 60 s for 300)"
        )
        print(
            f"20 records in one process: screening {statistics.median(sub_t):.2f} s, bisection with the check "
            f"{statistics.median(ref_t):.2f} s: ratio {statistics.median(ref_t) / statistics.median(sub_t):.1f}x (median of {runs})"
        )
        print(
            f"largest passing scale vs the bisection: worst difference {100 * worst:.3f} % (limit 0.5 %)"
        )
        print(
            f"capacity checks per record: min {min(checks)}, median {statistics.median(checks):g}, max {max(checks)}"
        )
        pgas = [r.max_pga_g for r in good]
        print(
            f"largest passing PGA: {min(pgas):.3f} to {max(pgas):.3f} g; binding: {sorted({r.binding_limit for r in good})}"
        )


if __name__ == "__main__":
    main()
