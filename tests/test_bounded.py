"""Bounded reads (eftcli.bounded): a child process with a time limit."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from eftcli.bounded import bounded_call, bounded_stream
from eftcli.errors import FormatError, OptionError


def _loop() -> None:
    while True:
        pass


def _raise(exc: BaseException) -> None:
    raise exc


def test_the_result_comes_back_from_the_child():
    assert bounded_call(lambda a, b: np.arange(a) * b, 5, 2.0, timeout=10, what="x").tolist() == [
        0.0,
        2.0,
        4.0,
        6.0,
        8.0,
    ]
    pid = bounded_call(os.getpid, timeout=10, what="x")
    assert pid != os.getpid()  # it really ran elsewhere


def test_a_hang_is_stopped_at_the_time_limit():
    t0 = time.monotonic()
    with pytest.raises(FormatError, match=r"^f.h5: not read within 0.5 s"):
        bounded_call(_loop, timeout=0.5, what="f.h5")
    assert time.monotonic() - t0 < 5


def test_errors_and_crashes_of_the_child():
    with pytest.raises(OptionError, match="kept as it is"):
        bounded_call(_raise, OptionError("kept as it is"), timeout=10, what="f")
    with pytest.raises(FormatError, match=r"^f: unreadable \(KeyError: 'x'\)"):
        bounded_call(_raise, KeyError("x"), timeout=10, what="f")
    with pytest.raises(FormatError, match=r"crashed \(killed by signal 9\)"):
        bounded_call(lambda: os.kill(os.getpid(), 9), timeout=10, what="f")


def test_a_stream_keeps_what_came_before_a_hang():
    def emit_then_hang(emit, n):
        for i in range(n):
            emit(i)
        _loop()

    items, failure = bounded_stream(emit_then_hang, 3, timeout=0.5, what="f")
    assert items == [0, 1, 2] and "not read within" in failure
    items, failure = bounded_stream(lambda emit: emit("a"), timeout=10, what="f")
    assert items == ["a"] and failure is None
