"""Idle CPUs (eftcli.parallel)."""

from __future__ import annotations

import os

from eftcli.parallel import idle_cpus


def test_idle_cpus_are_the_cpus_the_other_processes_leave(monkeypatch):
    n = len(os.sched_getaffinity(0))
    monkeypatch.setattr(os, "getloadavg", lambda: (1.0, 1.0, 1.0))  # this process alone
    assert idle_cpus() == n
    monkeypatch.setattr(os, "getloadavg", lambda: (n + 5.0, 1.0, 1.0))  # a busy machine
    assert idle_cpus() == 1
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert idle_cpus() == n
