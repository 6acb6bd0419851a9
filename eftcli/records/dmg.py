"""CSMIP / DMG Volume 2 (corrected) records (California Strong Motion Instrumentation
Program, formerly the Division of Mines and Geology): several components per file.

Layout: each component is a text header, an integer and a real header, then three data
sections, each introduced by a line that states everything the reader needs::

    15200 points of accel data equally spaced at  .005 sec, in cm/sec2. (8f10.6)
     ... values ...
    15200 points of veloc data equally spaced at  .005 sec, in cm/sec.  (8f10.6)
     ...
    15200 points of displ data equally spaced at  .005 sec, in cm.      (8f10.6)
     ...
    /&  ---------- End of data for channel  1 ----------

(older files: ``2000 POINTS OF ACCEL DATA EQUALLY SPACED AT .020 SEC, IN UNITS OF
CM/SEC/SEC``).  Rather than count header lines, which differ between processing vintages,
the reader finds these section lines; values are cut by the stated Fortran columns (they
may touch), or split at blanks when no format is stated.  The component is the
``Chan N: ... Deg`` text of the component's header, the station its line 6 (or the
``Station No.`` text), the peak the ``Peak acceleration = ...`` line.  Volume 1
(uncorrected, unevenly digitised) files are not read.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..data import Trace
from ..errors import FormatError, quoted
from . import _parse
from ._trace import fixed_locator, locator, record_trace
from ._units import ACCELERATION, DISPLACEMENT, VELOCITY, unit_of

SUFFIXES = (".v2",)
_SECTION = re.compile(
    r"^\s*(?P<n>\d+)\s+POINTS\s+OF\s+(?P<what>ACCEL|VELOC|DISPL)\w*\s+DATA\s+EQUALLY\s+SPACED\s+AT\s+(?P<dt>\S+?)\s*SEC\b\.?,?(?P<rest>.*)$",
    re.IGNORECASE,
)
_UNITS = re.compile(
    r"\b(?:IN\s+UNITS\s+OF|UNITS\s+OF|IN)\s+(?P<u>[A-Z0-9/^*.]+?)[.,]?(?=\s|\(|$)", re.I
)
_FORMAT = re.compile(r"\(\s*\d+\s*[FE]\s*\d+(?:\.\d+)?\s*\)", re.I)
_END = re.compile(r"^\s*/&")
_CHANNEL = re.compile(r"Chan(?:nel)?\s*(?P<no>\d+)\s*:\s*(?P<dir>[A-Za-z0-9.]+(?:\s+Deg)?)", re.I)
_PEAK = re.compile(
    r"Peak\s+acc\w*\s*=\s*(?P<v>[-+]?(?:\d+\.?\d*|\.\d+)(?:[Ee][-+]?\d+)?)\s*(?P<u>[A-Za-z/0-9^*]+)?",
    re.I,
)
_STATION = re.compile(r"Station\s+No\.?\s*(?P<s>[^\n]*)", re.I)
_QUANTITY = {"ACCEL": ACCELERATION, "VELOC": VELOCITY, "DISPL": DISPLACEMENT}


def _is_dmg(path: Path, head: str) -> bool:
    """True when the file starts like a CSMIP/DMG Volume 2 file or holds its section line."""
    first = head.split("\n", 1)[0].upper()
    if "(FORMAT V" in first:  # COSMOS
        return False
    return "CORRECTED ACCELEROGRAM" in first or any(
        _SECTION.match(ln) for ln in head.split("\n")[:200]
    )


def _read_dmg(
    path: Path, lines: list[str], units: str | None = None, dt: float | None = None
) -> list[Trace]:
    """Read every component and data section of a CSMIP/DMG V2 file (see the module docstring).

    Raises
    ------
    FormatError
        For a file without a data-section line (e.g. Volume 1), a step or point count out
        of range, values that do not fill the declared layout, unknown units or a sample
        beyond the physical range.
    OptionError
        When ``dt`` disagrees with the header.
    """
    traces: list[Trace] = []
    blocks: list[tuple[int, int]] = []
    start = 0
    for i, line in enumerate(lines):
        if _END.match(line):
            blocks.append((start, i))
            start = i + 1
    if start < len(lines) and any(ln.strip() for ln in lines[start:]):
        blocks.append((start, len(lines)))
    for channel, (b0, b1) in enumerate(blocks, start=1):
        i = b0
        while i < b1:
            m = _SECTION.match(lines[i])
            if m is None:
                i += 1
                continue
            trace, i = _section(path, lines, i, b1, m, b0, channel, dt)
            traces.append(trace)
    if not traces:
        first = lines[0].upper() if lines else ""
        what = (
            "a Volume 1 (uncorrected) file: use the Volume 2 (corrected) file"
            if "UNCORRECTED" in first
            else "no section line such as '15200 points of accel data equally spaced at .005 sec, in cm/sec2.'"
        )
        raise FormatError(f"{path}: CSMIP/DMG file with {what}")
    return traces


def _section(
    path: Path,
    lines: list[str],
    i: int,
    stop: int,
    m: re.Match[str],
    block_start: int,
    channel: int,
    dt: float | None,
) -> tuple[Trace, int]:
    n = i + 1
    npts = _parse.check_npts(_parse.to_int(m.group("n"), path, n, "number of points"), path, n)
    step = _parse.check_dt(_parse.to_float(m.group("dt"), path, n, "time step"), path, n)
    _parse.check_stated_dt(dt, step, path, f"{step:g} s (line {n})")
    quantity = _QUANTITY[m.group("what").upper()]
    rest = m.group("rest")
    um = _UNITS.search(rest)
    u = unit_of(um.group("u")) if um else None
    if u is None:
        raise FormatError(
            f"{path}: line {n}: the section line states no known units: {quoted(lines[i])}"
        )
    if u[0] != quantity:
        raise FormatError(f"{path}: line {n}: {m.group('what')} data in {u[1]}, a {u[0]} unit")
    _q, unit, factor = u
    fm = _FORMAT.search(rest)
    if fm is not None:
        per, width = _parse.fortran_layout(fm.group(0), path, n)
        nlines = -(-npts // per)
        values = _parse.parse_fixed(
            lines[i + 1 : min(stop, i + 1 + nlines)], n + 1, npts, width, per, path
        )
        where_of = fixed_locator(n + 1, per)
        end = i + 1 + nlines
    else:
        j = i + 1
        while j < stop and not _SECTION.match(lines[j]):
            j += 1
        values, ends = _parse.parse_free(lines[i + 1 : j], n + 1, path)
        if values.size != npts:
            raise FormatError(
                f"{path}: line {n} announces {npts} points, {values.size} values follow"
            )
        where_of = locator(ends, n + 1)
        end = j
    text = "\n".join(lines[block_start:i])
    chan = _CHANNEL.search(text)
    station = _STATION.search(text)
    header = {
        "station": station.group("s").strip() if station else "",
        "component": chan.group("dir").strip() if chan else f"channel {channel}",
        "channel": chan.group("no") if chan else str(channel),
        "event": lines[block_start + 1].strip() if block_start + 1 < i else "",
        "units": unit,
        "dt": f"{step:g} s",
        "npts": str(npts),
    }
    peak = _PEAK.search(text)
    if peak is not None and quantity == ACCELERATION:
        header["peak"] = f"{peak.group('v')} {peak.group('u') or unit} (header peak acceleration)"
    trace = record_trace(
        values,
        step,
        quantity,
        unit,
        factor,
        path,
        "CSMIP/DMG",
        header,
        " | ".join(t.strip() for t in lines[block_start : min(i, block_start + 8)] if t.strip()),
        where_of,
    )
    return trace, end
