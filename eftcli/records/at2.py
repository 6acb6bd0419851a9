"""PEER AT2 ground-motion files (the format of ``I-ELC180.AT2``).

Layout: header lines (database, event/station/component, quantity and units; usually
three, more in older files), a line with the number of points and the time step in one
of three styles, then the values, several per line, in Fortran E notation::

    NPTS=  4000, DT= .01000 SEC            (legacy PEER)
    NPTS=  5371, DT=   .0050 SEC,          (NGA-West2)
    4164    0.0100    NPTS, DT             (older PEER)

The NPTS/DT line is searched for in the first :data:`HEADER_LINES` lines (older files put
it on line 7), in either order of the keys.  The units come from any unit phrase of the
header ("UNITS OF G", "The units are (g)", "CM/SEC/SEC", "m/s^2"...); a velocity (``.VT2``)
or displacement (``.DT2``) file is read as such, from its units or its quantity line.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..data import Trace
from ..errors import FormatError, OptionError, quoted
from ..units import acceleration_factor
from . import _parse
from ._trace import locator, record_trace
from ._units import ACCELERATION, DISPLACEMENT, VELOCITY, find_unit, quantity_word, unit_phrase

#: Header lines searched for the NPTS/DT line (real headers hold 4 to 10 lines).
HEADER_LINES = 40
SUFFIXES = (".at2", ".vt2", ".dt2")

_KEY_NPTS = re.compile(r"\bNPTS\s*[=:]\s*(?P<v>[^\s,;]+)", re.IGNORECASE)
_KEY_DT = re.compile(r"\bDT\s*[=:]\s*(?P<v>[^\s,;]+)", re.IGNORECASE)
_POSITIONAL = re.compile(r"^\s*(?P<npts>\S+)\s+(?P<dt>\S+)\s+NPTS\s*,\s*DT\b", re.IGNORECASE)
_SUFFIX_QUANTITY = {".at2": ACCELERATION, ".vt2": VELOCITY, ".dt2": DISPLACEMENT}


def _dims(line: str) -> tuple[str, str] | None:
    """The NPTS and DT texts of a header line, in any of the styles (or ``None``)."""
    m = _POSITIONAL.search(line)
    if m:
        return m.group("npts"), m.group("dt")
    n, d = _KEY_NPTS.search(line), _KEY_DT.search(line)
    if n and d:
        return n.group("v"), d.group("v")
    return None


def _is_at2(path: Path, head: str) -> bool:
    """True for an .AT2/.VT2/.DT2 file or when a header line carries NPTS and DT."""
    if path.suffix.lower() in SUFFIXES:
        return True
    return any(_dims(line) for line in head.split("\n")[:HEADER_LINES])


def _read_at2(
    path: Path, lines: list[str], units: str | None = None, dt: float | None = None
) -> list[Trace]:
    """Read a PEER AT2 (or VT2/DT2) file; see the module docstring for the layout.

    Raises
    ------
    FormatError
        For a header without NPTS/DT, NPTS or DT out of range, a value count that
        disagrees with NPTS, a non-numeric or non-finite value (naming line and column),
        unknown header units or a sample beyond the physical range.
    OptionError
        For ``dt`` or ``units`` that disagree with the header.
    """
    dims_line = next((i for i, ln in enumerate(lines[:HEADER_LINES]) if _dims(ln)), None)
    if dims_line is None:
        raise FormatError(
            f"{path}: AT2 header has no NPTS and DT (searched the first {HEADER_LINES} lines)"
        )
    n_line = dims_line + 1
    npts_s, dt_s = _dims(lines[dims_line])  # type: ignore[misc]
    npts = _parse.check_npts(_parse.to_int(npts_s, path, n_line, "NPTS"), path, n_line, "NPTS")
    file_dt = _parse.check_dt(_parse.to_float(dt_s, path, n_line, "DT"), path, n_line, "DT")
    _parse.check_stated_dt(dt, file_dt, path, f"DT = {file_dt:g} s (line {n_line})")
    header = lines[:dims_line]
    text = "\n".join(header)
    found = find_unit(text)
    quantity = quantity_word(" ".join(header[2:3]) or text) or _SUFFIX_QUANTITY.get(
        path.suffix.lower(), ACCELERATION
    )
    if found is not None:
        (unit_quantity, unit, factor), _spelling = found
        quantity = unit_quantity
        if units is not None and quantity == ACCELERATION and units != unit:
            raise OptionError(f"{path}: --units {units} disagrees with the header's units ({unit})")
    else:
        spelled = unit_phrase(text)
        if units is None:
            if spelled:
                raise FormatError(
                    f"{path}: unrecognised units in header: {quoted(spelled)}; pass --units"
                )
            raise FormatError(f"{path}: header does not state the units; pass --units")
        if quantity != ACCELERATION:
            raise FormatError(f"{path}: a {quantity} record whose header states no known units")
        unit, factor = units, acceleration_factor(units)
    values, ends = _parse.parse_free(lines[dims_line + 1 :], dims_line + 2, path)
    if values.size != npts:
        raise FormatError(
            f"{path}: header says NPTS={npts} (line {n_line}) but the file holds {values.size} values"
        )
    title = header[1].strip() if len(header) > 1 else ""
    fields = [f.strip() for f in title.split(",") if f.strip()]
    head: dict[str, str] = {}
    if len(fields) >= 2:
        head["component"] = fields[-1].split()[0]
        head["station"] = fields[-2]
        head["event"] = ", ".join(fields[:-2])
    elif title:
        head["event"] = title
    head["units"] = unit
    head["dt"] = f"{file_dt:g} s"
    head["npts"] = str(npts)
    description = " | ".join(s.strip() for s in header if s.strip())
    return [
        record_trace(
            values,
            file_dt,
            quantity,
            unit,
            factor,
            path,
            "AT2",
            head,
            description,
            locator(ends, dims_line + 2),
        )
    ]


def write_at2(path: str, trace: Trace, header: tuple[str, str], overwrite: bool = False) -> None:
    """Write an acceleration trace (in/s^2) as a legacy-style AT2 file in units of g.

    Parameters
    ----------
    path : str
        Output file.
    trace : Trace
        Ground acceleration, in/s^2.
    header : (str, str)
        The first two header lines (database/processing, event/station/component).
    """
    from ..constants import G
    from ..fileio import write_text

    if trace.units != "in/s^2":
        raise OptionError(f"write_at2 needs a trace in in/s^2, got {trace.units}")
    g = trace.samples / G
    out = [
        header[0],
        header[1],
        "ACCELERATION TIME HISTORY IN UNITS OF G",
        f"NPTS= {trace.npts:6d}, DT= {trace.dt:.5f} SEC",
    ]
    for i in range(0, g.size, 5):
        out.append("".join(f"{v:15.7E}" for v in g[i : i + 5]))
    write_text(path, "\n".join(out) + "\n", overwrite)
