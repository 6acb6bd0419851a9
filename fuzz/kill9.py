"""kill -9 of campaign-file writers at random moments: no version lost, no temporary file
left after the next write, the file intact.

A forked writer records versions in a loop and reports each one after
:func:`eftcli.store.record_result` returns; the parent kills it with SIGKILL after a
random delay (so anywhere in a write: copying, adding the version, sealing, renaming,
holding the lock), then starts the next writer.  At the end every reported version must
be in the file (a version written but killed before it was reported may be there too),
each exactly once, ``eft store check`` must pass, and one more write must leave no
temporary copy behind.
"""

from __future__ import annotations

import os
import random
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class KillReport:
    """What :func:`kill_writers` found."""

    kills: int
    committed: int
    in_file: int
    lost: int
    duplicated: int
    temp_files_after_kills: int
    temp_files_after_next_write: int
    check_ok: bool

    @property
    def ok(self) -> bool:
        return (
            self.lost == 0
            and self.duplicated == 0
            and self.temp_files_after_next_write == 0
            and self.check_ok
        )


def _writer(store: Path, fd: int, first: int) -> None:
    from eftcli.store import record_result

    i = first
    while True:
        record_result(
            store,
            f"step{i % 3}",
            {"i": i, "text": "x" * (i % 50)},
            tables={"t": {"x": np.arange(200.0) + i}},
            command_line=f"writer {i}",
        )
        os.write(fd, f"{i}\n".encode())
        i += 1


def _temp_files(store: Path) -> list[Path]:
    from eftcli.fileio import temp_prefix
    from eftcli.store import TEMP_TAG

    return sorted(store.parent.glob(temp_prefix(store, TEMP_TAG) + "*.tmp"))


def kill_writers(
    store: Path, kills: int, seed: int = 0, max_delay: float | None = None
) -> KillReport:
    """Run ``kills`` writers into ``store``, each killed (SIGKILL) after a random delay.

    The delay is uniform up to ``max_delay`` s; by default three times one write's duration
    measured first (so that most writers commit a version or two and die inside the next,
    however busy the machine is).
    """
    from eftcli.store import list_versions, record_result
    from eftcli.store_integrity import check_campaign

    rng = random.Random(seed)
    t0 = time.monotonic()
    record_result(store, "before", {"kills": kills})  # imports h5py before the writers fork
    t1 = time.monotonic()
    record_result(store, "before", {"kills": kills})
    if max_delay is None:
        max_delay = 3.0 * (time.monotonic() - t1) + 0.2 * (t1 - t0)
    committed: list[int] = []
    next_i = 0
    for k in range(kills):
        rfd, wfd = os.pipe()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the writer
            try:
                os.close(rfd)
                _writer(store, wfd, next_i)
            finally:
                os._exit(0)
        os.close(wfd)
        time.sleep(rng.uniform(0.0, max_delay))
        data = b""
        if k == kills - 1 and not committed:
            # A run with nothing committed checks nothing: on a machine so busy that every
            # delay fell inside a writer's first write, the last writer is killed only after
            # it reported one version.
            while b"\n" not in data and (chunk := os.read(rfd, 65536)):
                data += chunk
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        while chunk := os.read(rfd, 65536):
            data += chunk
        os.close(rfd)
        done = [int(x) for x in data.decode().split("\n")[:-1] if x]  # complete lines only
        committed += done
        # The next writer starts past what this one may have written without reporting it.
        next_i = max([next_i, *committed]) + 10
    temps_after_kills = len(_temp_files(store))
    found = [v.result["i"] for v in list_versions(store, full=True) if "i" in v.result]
    lost = len(set(committed) - set(found))
    duplicated = len(found) - len(set(found))
    record_result(store, "after", {"kills": kills})
    return KillReport(
        kills=kills,
        committed=len(committed),
        in_file=len(found),
        lost=lost,
        duplicated=duplicated,
        temp_files_after_kills=temps_after_kills,
        temp_files_after_next_write=len(_temp_files(store)),
        check_ok=check_campaign(store).ok,
    )


__all__ = ["KillReport", "kill_writers"]
