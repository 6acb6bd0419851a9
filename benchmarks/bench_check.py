"""Benchmark of ``eft check --robust``: the go/no-go of a 30-s record over the 32 corners of
the stated uncertainties, in parallel processes, against the nominal check and against the
same 32 corners in one process.

The record is El Centro 1940 (``../shared/records/I-ELC180.AT2``; the synthetic record of
``sample_data`` when it is absent), 0-30 s at 0.35 g, on the Table 4.1 cart with the
Table 4.2 flow curve.  Each round runs, interleaved: the nominal check (one rehearsal with
the 10-s DSP start-up, the stability analysis and the capacity rows), the robust check with
the CPUs available (2 on the project's machine) and the robust check with one worker.
Reported: min and median over the rounds of each, the ratios robust / nominal and
serial / parallel, and the target (a 30-s record's robust check within 15 s on 2 cores).

Then the start-up ``eft check`` pays in a fresh process, interleaved over the rounds: the whole
``eft check`` of the same command against the check in this process (the nominal above), and
what the start-up is made of, each a fresh process: the interpreter with numpy, and numba's
import and first kernel load (``eftcli.simulate.warmup.warm_up_simulator``).  (The stability
analysis's root finder is eftcli's own, :mod:`eftcli.design.roots`: scipy.optimize, whose
import cost about 0.35 s, is no longer part of it.)

Run: ``.venv/bin/python benchmarks/bench_check.py [--rounds N]`` (default 5).
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SYSTEM = ROOT / "pipelines" / "sdof-cart" / "system.toml"
FLOW = ROOT / "sample_data" / "sdof-cart" / "table_4_2_flow.csv"
ELCENTRO = ROOT.parent / "shared" / "records" / "I-ELC180.AT2"
SYNTHETIC = ROOT / "sample_data" / "synthetic_record.at2"
TARGET = 15.0  # s, a 30-s record's robust check on 2 cores


def main(rounds: int = 5) -> int:
    from eftcli.config import load_system
    from eftcli.design.gonogo import go_no_go
    from eftcli.flowtable import read_flow_table
    from eftcli.force_commands import make_command
    from eftcli.records import read_record

    cfg = load_system(SYSTEM)
    flow = read_flow_table(FLOW)
    record = ELCENTRO if ELCENTRO.is_file() else SYNTHETIC
    rec = read_record(record)
    cmd = make_command(rec, mass=cfg.require("structure.mass"), pga=0.35, start=0, end=30).trace
    cpus = len(os.sched_getaffinity(0))
    print(f"load average {os.getloadavg()[0]:.2f}, {cpus} CPUs")
    print(f"record {record.name}, {cmd.duration:g} s command ({cmd.npts} samples), 0.35 g")
    go_no_go(cfg, cmd, flow=flow)  # warm-up: kernels loaded, imports done
    times: dict[str, list[float]] = {"nominal": [], "robust": [], "robust, 1 worker": []}
    verdicts = set()
    for _ in range(rounds):
        for name, kw in (
            ("nominal", {}),
            ("robust", {"robust": True}),
            ("robust, 1 worker", {"robust": True, "workers": 1}),
        ):
            t = time.perf_counter()
            res = go_no_go(cfg, cmd, flow=flow, **kw)
            times[name].append(time.perf_counter() - t)
            verdicts.add((name, res.verdict, len(res.corners)))
    for name, ts in times.items():
        print(f"{name:18s} min {min(ts):6.2f} s   median {statistics.median(ts):6.2f} s")
    nom, rob, ser = (statistics.median(times[k]) for k in times)
    print(f"robust / nominal (median)          {rob / nom:6.1f}x  (32 corners + nominal)")
    print(f"1 worker / {cpus} workers (median)      {ser / rob:6.2f}x")
    print(f"robust check of a 30-s record: {rob:.2f} s median against the {TARGET:g} s target")
    print("verdicts:", ", ".join(f"{n}: {v} ({c} corners)" for n, v, c in sorted(verdicts)))
    startup(cmd, record, rounds, times["nominal"])
    return 0 if rob < TARGET else 1


def startup(cmd, record: Path, rounds: int, in_process: list[float]) -> None:
    """eft check in a fresh process against the check in this process; what its start-up is."""
    import tempfile

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import _timing as T

    from eftcli.force_commands import write_command

    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "cmd.txt"
        write_command(path, cmd, f"bench: {record.name}")
        eft = [py, "-m", "eftcli.cli.main", "check", str(path), "-c", str(SYSTEM)]
        cases = {
            "eft check (fresh process)": T.process([*eft, "--flow", str(FLOW)], cwd=ROOT),
            "python + numpy": T.process([py, "-c", "import numpy"]),
            "numba import + first kernel load": T.process(
                [py, "-c", "from eftcli.simulate.warmup import warm_up_simulator as w; w()"]
            ),
        }
        times = T.interleaved(cases, rounds)
    for name, ts in times.items():
        lo, med = T.stats(ts)
        print(f"{name}: min {lo:.2f} s, median {med:.2f} s ({len(ts)} runs)")
    whole = times["eft check (fresh process)"]
    print(
        f"eft check in a fresh process / in this process: {T.ratio_text(whole, in_process)} "
        f"(start-up {T.stats(whole)[0] - min(in_process):.2f} s of {T.stats(whole)[0]:.2f} s, min)"
    )


if __name__ == "__main__":
    n = int(sys.argv[sys.argv.index("--rounds") + 1]) if "--rounds" in sys.argv else 5
    sys.exit(main(n))
