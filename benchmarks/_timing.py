"""Timing helpers shared by the benchmarks: interleaved rounds, min/median, ratios.

Every figure is measured against its reference in the same run, the cases interleaved
(case A, case B, case A, ...), so a change of the machine's load slows both alike; each is
reported as min and median over the rounds, and a ratio as min/min and median/median.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import time
from collections.abc import Callable, Mapping, Sequence


def interleaved(
    cases: Mapping[str, Callable[[], object]], rounds: int, cpu: dict | None = None
) -> dict[str, list[float]]:
    """Wall times (s) of each case over ``rounds`` interleaved rounds; the CPU times of this
    process (s) go into ``cpu`` when given (for cases run in this process: on a loaded
    machine they vary less than the wall times)."""
    times: dict[str, list[float]] = {name: [] for name in cases}
    if cpu is not None:
        cpu.update({name: [] for name in cases})
    for _ in range(rounds):
        for name, fn in cases.items():
            c = time.process_time()
            t = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t)
            if cpu is not None:
                cpu[name].append(time.process_time() - c)
    return times


def process(cmd: Sequence[str], **kwargs) -> Callable[[], object]:
    """A case that runs ``cmd`` as a fresh process (output discarded, failure raised)."""

    def run() -> object:
        return subprocess.run(
            list(cmd), check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, **kwargs
        )

    return run


def stats(ts: Sequence[float]) -> tuple[float, float]:
    """(min, median) of ``ts``."""
    return min(ts), statistics.median(ts)


def line(name: str, ts: Sequence[float], unit: str = "ms", scale: float = 1e3) -> str:
    """``name: min X unit, median Y unit (n runs)``."""
    lo, med = stats(ts)
    return f"{name}: min {lo * scale:.1f} {unit}, median {med * scale:.1f} {unit} ({len(ts)} runs)"


def ratio(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """(min a / min b, median a / median b)."""
    return min(a) / min(b), statistics.median(a) / statistics.median(b)


def ratio_text(a: Sequence[float], b: Sequence[float]) -> str:
    r_min, r_med = ratio(a, b)
    return f"{r_min:.2f}x (min) / {r_med:.2f}x (median)"


def machine() -> str:
    """The CPUs and the load average (other processes slow every timing)."""
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    return f"machine: {len(os.sched_getaffinity(0))} CPUs, load average {load} (1, 5, 15 min)"
