"""Fuzzing every reader: mutated inputs give a clean result or an EftError, nothing else.

A few hundred seeded mutations per reader (``fuzz/targets.py``: byte flips, inserted and
deleted bytes, truncation, spliced tokens such as ``1e308``, a 400-digit integer, a BOM
or CR line ends) plus the hand-made inputs of every failure class found before.  Each
must come out as a clean result whose numbers are all finite, or as an
:class:`~eftcli.errors.EftError`; any other exception, a non-finite value or an input
that takes longer than :data:`HANG_S` fails the test.  ``make fuzz`` runs 10,000+ per
reader.
"""

from __future__ import annotations

import signal
import sys
import threading
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from fuzz.targets import TARGETS, Outcome, mutated, run_one  # noqa: E402

#: Inputs per target in the normal test run (a few seconds each; HDF5 reads fork a child).
COUNTS = {
    "run-hdf5": 20,
    "campaign": 15,
    "store-add-json": 20,
    "store-add-csv": 15,
    "static-csv": 40,
}
DEFAULT_COUNT = 120
#: An input taking longer than this is a hang.
HANG_S = 20.0


def _run(target_name: str, data: bytes, workdir: Path, index: int) -> Outcome:
    def alarm(signum, frame):  # pragma: no cover - only on a hang
        raise TimeoutError(f"input {index} took more than {HANG_S:g} s")

    main = threading.current_thread() is threading.main_thread()
    if main:
        old = signal.signal(signal.SIGALRM, alarm)
        signal.setitimer(signal.ITIMER_REAL, HANG_S)
    try:
        return run_one(TARGETS[target_name], data, workdir, index)
    finally:
        if main:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)


@pytest.fixture
def short_time_limits(monkeypatch):
    """Bounded reads give up sooner than in real use, so that hangs cost little here."""
    import eftcli.bounded as bounded
    import eftcli.store_integrity as integrity

    monkeypatch.setattr(bounded, "READ_TIMEOUT_S", 2.0)
    monkeypatch.setattr(integrity, "QUICK_SCAN_S", 0.5)


@pytest.mark.parametrize("name", list(TARGETS))
def test_reader_gives_a_clean_result_or_an_eft_error(name, tmp_path, short_time_limits):
    target = TARGETS[name]
    seeds = target.seeds(tmp_path)
    for data in seeds:  # the seeds themselves are healthy
        out = _run(name, data, tmp_path, 0)
        assert out.kind == "clean", (name, out)
    count = COUNTS.get(name, DEFAULT_COUNT)
    kinds: dict[str, int] = {}
    failures = []
    for i, data in enumerate(mutated(target, seeds, seed=12, count=count)):
        out = _run(name, data, tmp_path, i)
        kinds[out.kind] = kinds.get(out.kind, 0) + 1
        if out.kind not in ("clean", "refused"):
            failures.append((i, out.kind, out.detail))
    assert not failures, f"{name}: {len(failures)} of {count} inputs: {failures[:5]}"
    # The mutations do damage the inputs (a run whose inputs all read would prove nothing).
    assert kinds.get("refused", 0) >= count // 10, kinds


def test_mutations_are_reproducible_from_the_seed():
    target = TARGETS["command"]
    seeds = [b"# n\n3\n0.01\n\n\n\n\n\n\n\n0\n1\n0\n"]
    a = list(mutated(target, seeds, seed=5, count=40))
    b = list(mutated(target, seeds, seed=5, count=40))
    assert a == b and len(set(a)) > 20
