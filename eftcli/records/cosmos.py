"""COSMOS strong-motion data format v1.20 (``.V1``, ``.V2``, and ``.V2c``, channels combined).

Layout of one channel (COSMOS Strong Motion Data Format, ver. 1.20, 2001)::

    Corrected accelerogram   (Format v01.20 with 13 text lines) Src: ...   <- text line 1
    ...                                                  <- the declared number of text lines;
    ... Values used when parameter or data value is unknown/unspecified:   -999, -999.0
    100 Integer-header values follow on  10 lines, Format= (10I8)
    ... 10 lines ...
    100 Real-header values follow on  17 lines, Format= (6F13.6)
    ... 17 lines ...
      2 Comment line(s) follow, each starting with a "|":
    | ...
      8000 acceleration pts, approx   40 secs, units=cm/sec2 (04), Format=(8F10.5)
    ... ceil(8000/8) lines, fixed columns ...
    End-of-data for Chan  1 acceleration

A V2 channel may hold more data sections (velocity, displacement) before its end line;
a ``.V2c`` (or any COSMOS file) may hold several channels one after the other.  The
reader takes, per channel: the time step from real-header value 62 (sampling interval,
ms), the number of points, quantity, units and Fortran layout from the data-section line
(values are cut by column: they may touch), the station from text line 5 (``Code:``),
the component from the ``Chan N: ... Deg`` text, the event from text line 2 and the peak
from real-header value 64.  Null values (line 13) mean "not stated".
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from ..data import Trace
from ..errors import FormatError, quoted
from . import _parse
from ._trace import fixed_locator, read_blocks, record_trace
from ._units import quantity_word, unit_of

SUFFIXES = (".v1", ".v2", ".v2c", ".v1c")
_TEXT_LINES = re.compile(r"\(Format\s+v?\s*[\d.]+\s+with\s+(?P<n>\d+)\s+text\s+lines\)", re.I)
_NULLS = re.compile(r"unknown/unspecified\s*:\s*(?P<i>[-+]?\d+)\s*,\s*(?P<r>\S+)", re.I)
_BLOCK = re.compile(
    r"^\s*(?P<n>\d+)\s+(?P<what>Integer|Real)-header\s+values\s+follow\s+on\s+(?P<lines>\d+)\s+lines?\s*,\s*Format\s*=\s*(?P<fmt>.*)$",
    re.I,
)
_COMMENTS = re.compile(r"^\s*(?P<n>\d+)\s+Comment\s+line", re.I)
_DATA = re.compile(
    r"^\s*(?P<n>\d+)\s+(?P<what>[A-Za-z]+)\s+pts\s*,.*?units\s*=\s*(?P<unit>[^\s,(]+).*?Format\s*=\s*(?P<fmt>\(.*\))",
    re.I,
)
_END = re.compile(r"^\s*End[-\s]of[-\s]data", re.I)
_CHANNEL = re.compile(r"Chan\s*(?P<no>\d+)\s*:\s*(?P<dir>[A-Za-z0-9.]+(?:\s+Deg)?)", re.I)
_CODE = re.compile(r"Code\s*:\s*(?P<c>\S+)", re.I)
#: 1-based real-header numbers used (COSMOS v1.20 table of real-header parameters).
REAL_SAMPLING_INTERVAL_MS = 62
REAL_PEAK = 64


def _is_cosmos(path: Path, head: str) -> bool:
    """True when line 1 declares the COSMOS format and its number of text lines."""
    return bool(_TEXT_LINES.search(head.split("\n", 1)[0]))


def _read_cosmos(
    path: Path, lines: list[str], units: str | None = None, dt: float | None = None
) -> list[Trace]:
    """Read every channel and data section of a COSMOS file (see the module docstring).

    Raises
    ------
    FormatError
        For a missing or malformed block line (naming the line), a sampling interval or
        point count out of range, values that do not fill the declared layout, or a
        sample beyond the physical range.
    OptionError
        When ``dt`` disagrees with the header.
    """
    return read_blocks(path, lines, lambda i: _channel(path, lines, i, dt), "COSMOS channel")


def _expect(
    path: Path, lines: list[str], i: int, pattern: re.Pattern[str], what: str
) -> re.Match[str]:
    if i >= len(lines):
        raise FormatError(f"{path}: file ends before the {what} line (line {i + 1})")
    m = pattern.match(lines[i])
    if m is None:
        raise FormatError(f"{path}: line {i + 1}: expected the {what} line, got {quoted(lines[i])}")
    return m


def _channel(path: Path, lines: list[str], i: int, dt: float | None) -> tuple[list[Trace], int]:
    m = _TEXT_LINES.search(lines[i])
    if m is None:
        raise FormatError(
            f"{path}: line {i + 1}: expected a COSMOS channel header '(Format v01.20 with 13 text lines)', "
            f"got {quoted(lines[i])}"
        )
    ntext = _parse.int_in_range(m.group("n"), 1, 100, path, i + 1, "number of text lines")
    text = lines[i : i + ntext]
    if len(text) < ntext:
        raise FormatError(f"{path}: line {i + 1}: the file ends inside the {ntext} text lines")
    nulls = _NULLS.search(text[-1])
    null_real = (
        float(nulls.group("r").rstrip(".,"))
        if nulls and _parse.NUMBER.fullmatch(nulls.group("r").rstrip(".,"))
        else -999.0
    )
    i += ntext
    blocks: dict[str, list[float]] = {}
    for what in ("Integer", "Real"):
        b = _expect(path, lines, i, _BLOCK, f"{what}-header")
        count = _parse.int_in_range(
            b.group("n"), 1, 1000, path, i + 1, f"number of {what}-header values"
        )
        per, width = _parse.fortran_layout(b.group("fmt"), path, i + 1)
        nlines = _parse.to_int(b.group("lines"), path, i + 1, f"number of {what}-header lines")
        if nlines != -(-count // per):
            raise FormatError(
                f"{path}: line {i + 1}: {count} values in format {b.group('fmt').strip()} "
                f"take {-(-count // per)} lines, not {nlines}"
            )
        blocks[what] = list(
            _parse.parse_fixed(lines[i + 1 : i + 1 + nlines], i + 2, count, width, per, path)
        )
        i += 1 + nlines
    c = _expect(path, lines, i, _COMMENTS, "comment-count")
    ncom = _parse.int_in_range(c.group("n"), 0, 10000, path, i + 1, "number of comment lines")
    i += 1 + ncom
    real = blocks["Real"]

    def real_at(k: int) -> float | None:
        v = real[k - 1] if len(real) >= k else None
        return None if v is None or v == null_real or not math.isfinite(v) else v

    interval = real_at(REAL_SAMPLING_INTERVAL_MS)
    if interval is None:
        raise FormatError(
            f"{path}: real-header value {REAL_SAMPLING_INTERVAL_MS} (sampling interval, ms) is not stated"
        )
    step = _parse.check_dt(
        interval / 1000.0, path, None, "sampling interval (real header 62, ms/1000)"
    )
    _parse.check_stated_dt(dt, step, path, f"sampling interval {step:g} s")
    joined = "\n".join(text)
    chan = _CHANNEL.search(joined)
    code = _CODE.search(text[4] if len(text) > 4 else "")
    base = {
        "station": code.group("c") if code else (text[4].strip() if len(text) > 4 else ""),
        "component": chan.group("dir").strip() if chan else "",
        "channel": chan.group("no") if chan else "",
        "event": text[1].strip() if len(text) > 1 else "",
        "data type": text[0][:25].strip(),
    }
    peak = real_at(REAL_PEAK)
    traces: list[Trace] = []
    while i < len(lines) and not _TEXT_LINES.search(lines[i]):
        if not lines[i].strip():
            i += 1
            continue
        if _END.match(lines[i]):
            i += 1
            continue
        d = _expect(path, lines, i, _DATA, "data-section ('... pts, ... units=..., Format=(...)')")
        npts = _parse.check_npts(
            _parse.to_int(d.group("n"), path, i + 1, "number of points"), path, i + 1
        )
        per, width = _parse.fortran_layout(d.group("fmt"), path, i + 1)
        u = unit_of(d.group("unit"))
        if u is None:
            raise FormatError(f"{path}: line {i + 1}: unknown units {quoted(d.group('unit'))}")
        quantity, unit, factor = u
        named = quantity_word(d.group("what"))
        if named is not None and named != quantity:
            raise FormatError(
                f"{path}: line {i + 1}: a {d.group('what')} section in {unit}, which is a {quantity}"
            )
        nlines = -(-npts // per)
        values = _parse.parse_fixed(lines[i + 1 : i + 1 + nlines], i + 2, npts, width, per, path)
        header = {
            **base,
            "units": unit,
            "dt": f"{step:g} s",
            "npts": str(npts),
        }
        if peak is not None and not traces:
            header["peak"] = f"{peak:g} {unit} (real header {REAL_PEAK})"
        traces.append(
            record_trace(
                values,
                step,
                quantity,
                unit,
                factor,
                path,
                "COSMOS",
                header,
                " | ".join(t.strip() for t in text if t.strip()),
                fixed_locator(i + 2, per),
            )
        )
        i += 1 + nlines
    if not traces:
        raise FormatError(f"{path}: COSMOS channel at line {i + 1} has no data section")
    return traces, i
