"""Seeded mutation fuzzing of the record readers: whatever the bytes, ``read_record`` and
``read_records`` either return clean traces (finite samples within their physical range, a
time step within 1e-5..1 s) or raise an :class:`~eftcli.errors.EftError` with a one-line
message of bounded length; never another exception.

Each case mutates a valid sample of one format (flipped and inserted bytes, deleted or
doubled lines, numbers replaced by extremes such as 1e308 or 400 digits, changed line
ends, truncation).  The cases are fixed by the seed (a few seconds in all).
"""

from __future__ import annotations

import random

import numpy as np
import pytest
import record_samples as rs

from eftcli.constants import G
from eftcli.errors import QUOTE_LIMIT, EftError
from eftcli.records import read_record, read_records
from eftcli.records._parse import DT_RANGE, MAX_ACCELERATION_G, MAX_POINTS

CASES_PER_FORMAT = 150
EXTREMES = [
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "9" * 400,
    "0",
    "-0",
    "1e-320",
    "1.2.3",
    "--1",
    "",
    "1_0",
]


def _mutate(data: bytes, rng: random.Random) -> bytes:
    lines = data.split(b"\n")
    for _ in range(rng.randint(1, 3)):
        if not lines:
            lines = [b""]
        kind = rng.randrange(8)
        if kind == 0 and any(lines):  # flip bytes
            b = bytearray(b"\n".join(lines) or b" ")
            for _ in range(rng.randint(1, 4)):
                b[rng.randrange(len(b))] = rng.randrange(256)
            lines = bytes(b).split(b"\n")
        elif kind == 1:  # replace one number by an extreme
            i = rng.randrange(len(lines))
            words = lines[i].split(b" ")
            j = rng.randrange(len(words))
            words[j] = rng.choice(EXTREMES).encode()
            lines[i] = b" ".join(words)
        elif kind == 2 and len(lines) > 1:  # delete lines
            i = rng.randrange(len(lines))
            del lines[i : i + rng.randint(1, 3)]
        elif kind == 3:  # double a line
            i = rng.randrange(len(lines))
            lines.insert(i, lines[i])
        elif kind == 4:  # truncate
            cut = rng.randrange(len(lines) + 1)
            lines = lines[:cut]
        elif kind == 5:  # a very long line
            i = rng.randrange(len(lines))
            lines[i] = lines[i] + rng.choice([b"9", b"x", b" 1"]) * rng.randint(100, 5000)
        elif kind == 6:  # insert random bytes
            i = rng.randrange(len(lines))
            lines.insert(i, bytes(rng.randrange(256) for _ in range(rng.randint(1, 40))))
        else:  # change a header number (the first digits of an early line)
            i = rng.randrange(min(len(lines), 30))
            lines[i] = lines[i].replace(b"0", rng.choice([b"00000", b"9", b"-", b"1e308"]), 1)
    sep = rng.choice([b"\n", b"\r\n", b"\r", b"\r\r\n"])
    out = sep.join(lines)
    return (b"\xef\xbb\xbf" + out) if rng.random() < 0.1 else out


def _check_clean(trace) -> None:
    assert DT_RANGE[0] <= trace.dt <= DT_RANGE[1]
    assert 2 <= trace.npts <= MAX_POINTS
    assert np.all(np.isfinite(trace.samples))
    if trace.units == "in/s^2":
        assert np.max(np.abs(trace.samples)) <= MAX_ACCELERATION_G * G


@pytest.mark.parametrize("fmt", sorted(rs.format_samples()))
def test_mutated_records_give_clean_results_or_eft_errors(tmp_path, fmt):
    name, data = rs.format_samples()[fmt]
    rng = random.Random(f"records-{fmt}")
    outcomes = {"read": 0, "error": 0}
    for case in range(CASES_PER_FORMAT):
        p = tmp_path / f"{case}{name}"
        p.write_bytes(_mutate(data, rng))
        units = "g" if fmt == "text" else None
        try:
            traces = read_records(p, units=units)
        except EftError as exc:
            msg = str(exc)
            assert "\n" not in msg.strip(), msg
            # the file name, the frame of the message and at most QUOTE_LIMIT quoted characters
            assert len(msg) <= len(str(p)) + 3 * QUOTE_LIMIT + 200, msg
            outcomes["error"] += 1
            continue
        for t in traces:
            _check_clean(t)
        try:
            _check_clean(read_record(p, units=units, component="1"))
        except EftError:
            pass
        outcomes["read"] += 1
    # the mutations must exercise both paths (a fuzzer that never reads proves nothing)
    assert outcomes["error"] > 0 and outcomes["read"] > 0, outcomes
