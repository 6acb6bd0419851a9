"""Benchmark: `eft --help` start-up against `python -c pass`, and `eft make-command` on a 40 s record.

Reports the median wall time of repeated runs (fresh processes), so the numbers
include interpreter start-up and imports, as a user sees them.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EFT = [sys.executable, "-m", "eftcli.cli.main"]


def wall(cmd: list[str], repeat: int = 7) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    base = wall([sys.executable, "-c", "pass"])
    helptime = wall([*EFT, "--help"])
    print(f"python -c pass          : {base * 1000:7.1f} ms")
    print(
        f"eft --help              : {helptime * 1000:7.1f} ms  (+{(helptime - base) * 1000:.1f} ms over python)"
    )

    sys.path.insert(0, str(ROOT))
    from eftcli.records.at2 import write_at2
    from eftcli.records.synthetic import synthetic_record

    with tempfile.TemporaryDirectory() as tmp:
        rec = Path(tmp) / "rec40.at2"
        write_at2(
            str(rec),
            synthetic_record(duration=40.0, dt=0.005, pga=0.3),
            ("BENCH", "40 s record, dt 0.005 s"),
        )
        out = Path(tmp) / "cmd.txt"
        cmd = [*EFT, "make-command", str(rec), "--weight", "15.5", "--out", str(out), "--force"]
        t = wall(cmd, repeat=5)
        n = sum(1 for _ in out.open()) - 10
        print(
            f"eft make-command (40 s record, 8001 samples -> {n} points at 0.002 s): {t * 1000:7.1f} ms wall"
        )
        t0 = time.perf_counter()
        from eftcli.force_commands import make_command
        from eftcli.records import read_record

        r = read_record(rec)
        for _ in range(20):
            make_command(r, mass=0.0401)
        lib = (time.perf_counter() - t0) / 20
        print(f"make_command library call (read once, 20 runs)     : {lib * 1000:7.2f} ms each")


if __name__ == "__main__":
    main()
