"""The test system as the simulator models it, for comparing a recorded test with its
rehearsal and for fitting the simulator to it (:mod:`eftcli.posttest.diagnose`).

* :func:`with_values` - a copy of a system file with some values changed (e.g. a constant
  leakage, Section 7.1.1), validated like the file itself.
* :func:`plant_delay` - the servovalve delay of the simulated valve, T_d = A_v/(K_3 K_vp)
  (Eq. 4.6), which a compensation delay is measured against.
* :class:`SimulationPool` - independent simulations in parallel processes, each returning
  only the force (and spool) resampled at the recorded test's sample times.

Only the public interface of :mod:`eftcli.simulate` is used (``simulate``).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..data import Trace

#: Callback ``progress(done, total)`` of a batch of simulations.
Progress = Callable[[int, int], None]


def with_values(cfg, changes: Mapping[str, float]):
    """A copy of ``cfg`` with ``{"table.key": value}`` changed (validated by
    :func:`eftcli.config.from_dict`; the SHA-256 is dropped: it is no longer the file)."""
    from ..config import from_dict

    values: dict[str, dict[str, float]] = {t: dict(v) for t, v in cfg.values.items()}
    for dotted, value in changes.items():
        table, key = dotted.split(".")
        values.setdefault(table, {})[key] = float(value)
    return from_dict(values, cfg.source, None)


def plant_delay(cfg) -> float:
    """Servovalve delay of the simulated valve, s: T_d = A_v / (K_3 K_vp) (Eq. 4.6)."""
    from ..design.compensation import valve_model

    return float(valve_model(cfg).delay)


@dataclass(frozen=True)
class Job:
    """One simulation of the test: keyword arguments of :func:`eftcli.simulate.simulate`
    and changes to the system file."""

    options: Mapping[str, Any] = field(default_factory=dict)
    changes: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Simulated:
    """What a job returns: force (kip) and spool (fraction) at the test's sample times,
    or the reason it failed (a diverging run)."""

    force: np.ndarray | None
    spool: np.ndarray | None
    error: str = ""


def _run(cfg, command: Trace, times: np.ndarray, common: Mapping[str, Any], job: Job) -> Simulated:
    from ..errors import ConvergenceError
    from ..simulate import simulate

    c = with_values(cfg, job.changes) if job.changes else cfg
    try:
        res = simulate(c, command, **{**dict(common), **dict(job.options)})
    except ConvergenceError as exc:
        return Simulated(None, None, str(exc))
    t = res.run.times()
    ch = res.run.channels
    return Simulated(np.interp(times, t, ch["force"]), np.interp(times, t, ch["spool"]), "")


_STATE: dict[str, Any] = {}


def _init_worker(cfg, command, times, common) -> None:
    from ..simulate import kernel  # noqa: F401  (load the compiled kernel once per process)

    _STATE.update(cfg=cfg, command=command, times=times, common=common)


def _run_in_worker(job: Job) -> Simulated:
    return _run(_STATE["cfg"], _STATE["command"], _STATE["times"], _STATE["common"], job)


class SimulationPool:
    """Run simulations of one test in parallel processes.

    Parameters
    ----------
    cfg : SystemConfig
        The system file as run.
    command : Trace
        The command file, kip.
    times : numpy.ndarray
        Sample times (command time, s) at which force and spool are returned.
    common : mapping
        Keyword arguments of :func:`eftcli.simulate.simulate` shared by every job
        (flow, compensation, ...).
    workers : int or None
        Processes (default: the CPUs available); 1 runs in this process.
    progress : callable, optional
        ``progress(done, total)`` after each finished job (for a progress bar).

    Use as a context manager; :meth:`run` keeps the order of the jobs.
    """

    def __init__(
        self,
        cfg,
        command: Trace,
        times: np.ndarray,
        common: Mapping[str, Any],
        *,
        workers: int | None = None,
        progress: Progress | None = None,
    ) -> None:
        self.cfg, self.command, self.times, self.common = cfg, command, times, dict(common)
        self.workers = workers or len(os.sched_getaffinity(0))
        self.progress = progress
        self.count = 0
        self.expected = 0
        self._pool = None

    def __enter__(self) -> SimulationPool:
        if self.workers > 1:
            from concurrent.futures import ProcessPoolExecutor

            from ..simulate import kernel  # noqa: F401  (forked workers inherit it)

            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                initializer=_init_worker,
                initargs=(self.cfg, self.command, self.times, self.common),
            )
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def plan(self, total: int) -> None:
        """Say how many simulations are expected in all (for the progress bar)."""
        self.expected = max(self.expected, total)

    def run(self, jobs: Sequence[Job]) -> list[Simulated]:
        """Run ``jobs`` and return their results in order."""
        self.expected = max(self.expected, self.count + len(jobs))
        if self._pool is None:
            out = []
            for job in jobs:
                out.append(_run(self.cfg, self.command, self.times, self.common, job))
                self._tick()
            return out
        from concurrent.futures import as_completed

        futures = {self._pool.submit(_run_in_worker, job): i for i, job in enumerate(jobs)}
        results: list[Simulated | None] = [None] * len(jobs)
        for fut in as_completed(futures):
            results[futures[fut]] = fut.result()
            self._tick()
        return [r for r in results if r is not None]

    def _tick(self) -> None:
        self.count += 1
        if self.progress is not None:
            self.progress(self.count, max(self.expected, self.count))


def as_run_options(settings, flow) -> dict[str, Any]:
    """Keyword arguments of :func:`eftcli.simulate.simulate` that rehearse the test as run:
    the compensation settings of the test and the flow table (plant and compensator)."""
    return {"flow": flow, **settings.simulate_options()}


__all__ = [
    "Job",
    "SimulationPool",
    "Simulated",
    "as_run_options",
    "plant_delay",
    "with_values",
]
