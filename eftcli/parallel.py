"""How many processes are worth starting: the CPUs other processes leave idle.

Worker processes (the levels of ``eft simulate --level``, the figures ``eft run`` writes while
it goes on) only help on idle CPUs; on a machine whose CPUs are all busy they add their
start-up and the transfer of their results, and the work is faster in one process.
"""

from __future__ import annotations

import os


def idle_cpus() -> int:
    """The CPUs of this process's affinity that other processes leave idle, at least 1: their
    number minus the 1-minute load average of the others (this process counted as one)."""
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    try:
        others = max(0.0, os.getloadavg()[0] - 1.0)
    except (AttributeError, OSError):  # pragma: no cover - no load average on this platform
        others = 0.0
    return max(1, min(n, round(n - others)))


__all__ = ["idle_cpus"]
