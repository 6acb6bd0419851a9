"""Benchmark: `eft diagnose` on a recorded 32-s sinesweep, whole process (target: under 10 s).

The test is the shipped shakedown sample (0.5 kip, 0-10 Hz over 32 s, 200 Hz, the DSP
compiled for 3 ms against the valve's 5.2 ms).  Reference in the same run, interleaved: one
`eft simulate` process of the same sweep (the cost of a single rehearsal, start-up included),
so the ratio says how many rehearsals a diagnosis costs whatever the machine's load.
Reports min and median of 5 interleaved repeats of each, and the simulations the fit ran.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EFT = [sys.executable, "-m", "eftcli.cli.main"]
S = ROOT / "sample_data" / "sdof-cart"
SYSTEM = ROOT / "pipelines" / "sdof-cart" / "system.toml"
FLOW = S / "table_4_2_flow.csv"


def run(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    return time.perf_counter() - t0


def main() -> None:
    repeat = 5
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "diag.json"
        diag = [
            *EFT,
            "diagnose",
            str(S / "shakedown.csv"),
            "--command",
            str(S / "shakedown_sweep.txt"),
            "--config",
            str(SYSTEM),
            "--flow",
            str(FLOW),
            "--test-file",
            str(S / "shakedown.toml"),
            "--out",
            str(out),
            "--proposed-dir",
            tmp,
            "--no-progress",
            "--force",
        ]
        sim = [
            *EFT,
            "simulate",
            str(S / "shakedown_sweep.txt"),
            "--config",
            str(SYSTEM),
            "--flow",
            str(FLOW),
            "--compensation",
            "nonlinear",
            "--out",
            str(Path(tmp) / "sim.h5"),
            "--force",
        ]
        run(diag)  # warm the file cache and numba's
        d_times, s_times = [], []
        for _ in range(repeat):
            d_times.append(run(diag))
            s_times.append(run(sim))
        sims = json.loads(out.read_text())["fitted"]["simulations"]
    d_min, d_med = min(d_times), statistics.median(d_times)
    s_min, s_med = min(s_times), statistics.median(s_times)
    print(
        f"eft diagnose, 32 s sweep (whole process): min {d_min:6.2f} s  median {d_med:6.2f} s  ({sims} simulations)"
    )
    print(f"eft simulate, same sweep (whole process): min {s_min:6.2f} s  median {s_med:6.2f} s")
    print(f"ratio diagnose / simulate: min {d_min / s_min:5.2f}  median {d_med / s_med:5.2f}")
    print(f"target: diagnose under 10 s: {'met' if d_med < 10.0 else 'NOT met'} (median)")


if __name__ == "__main__":
    main()
