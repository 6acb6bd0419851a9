"""PEER AT2 ground-motion files (the format of ``I-ELC180.AT2``).

Layout: three header lines (database, event/station/component, quantity and
units), a fourth line with the number of points and the time step in one of three
styles, then the values, several per line, in Fortran E notation::

    NPTS=  4000, DT= .01000 SEC            (legacy PEER)
    NPTS=  5371, DT=   .0050 SEC,          (NGA-West2)
    4164    0.0100    NPTS, DT             (older PEER)
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..data import Provenance, Trace
from ..errors import FormatError, OptionError
from ..fileio import read_text, sha256_file
from ..units import acceleration_factor, unit_from_header

_NPTS_DT_KEYED = re.compile(
    r"NPTS\s*=\s*(?P<npts>[-+]?\d+)\s*,?\s*DT\s*=\s*(?P<dt>[-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?)",
    re.IGNORECASE,
)
_NPTS_DT_POSITIONAL = re.compile(
    r"^\s*(?P<npts>[-+]?\d+)\s+(?P<dt>[-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?)\s+NPTS\s*,\s*DT",
    re.IGNORECASE,
)
_UNITS = re.compile(r"UNITS\s+OF\s+(?P<u>[A-Za-z/^0-9'.]+)", re.IGNORECASE)
# One Fortran-style real; values may touch ("-.64E-02-.60E-02") in fixed-width files.
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?")


def _header_dims(line: str) -> tuple[str, str] | None:
    m = _NPTS_DT_KEYED.search(line) or _NPTS_DT_POSITIONAL.search(line)
    return (m.group("npts"), m.group("dt")) if m else None


def _is_at2(path: Path, head: str) -> bool:
    """True when one of the first 6 lines carries an NPTS/DT header."""
    if path.suffix.lower() == ".at2":
        return True
    return any(_header_dims(line) for line in head.splitlines()[:6])


def _parse_values(lines: list[str], first_line: int, path: Path) -> np.ndarray:
    values: list[float] = []
    for n, line in enumerate(lines, start=first_line):
        for token in line.split():
            pos = 0
            while pos < len(token):
                m = _NUMBER.match(token, pos)
                if m is None:
                    col = line.find(token) + pos + 1
                    raise FormatError(
                        f"{path}: line {n}, column {col}: not a number: {token[pos:]!r}"
                    )
                text = m.group(0).replace("D", "E").replace("d", "e")
                v = float(text)
                if not math.isfinite(v):
                    raise FormatError(f"{path}: line {n}: non-finite value {m.group(0)!r}")
                values.append(v)
                pos = m.end()
    return np.array(values, dtype=float)


def _read_at2(path: Path, units: str | None = None, dt: float | None = None) -> Trace:
    """Read an AT2 file; see the module docstring for the layout.

    Raises
    ------
    FormatError
        For a header without NPTS/DT, dt <= 0, a value count that disagrees with
        NPTS, NaN or non-numeric tokens (naming line and column).
    """
    lines = read_text(path).splitlines()
    dims_line = None
    for i, line in enumerate(lines[:6]):
        if _header_dims(line):
            dims_line = i
            break
    if dims_line is None:
        raise FormatError(
            f"{path}: AT2 header has no NPTS and DT (expected within the first 6 lines)"
        )
    npts_s, dt_s = _header_dims(lines[dims_line])  # type: ignore[misc]
    npts = int(npts_s)
    file_dt = float(dt_s.replace("D", "E").replace("d", "e"))
    if npts <= 0:
        raise FormatError(f"{path}: line {dims_line + 1}: NPTS must be positive, got {npts}")
    if not (math.isfinite(file_dt) and file_dt > 0):
        raise FormatError(f"{path}: line {dims_line + 1}: DT must be positive, got {dt_s}")
    if dt is not None and not math.isclose(dt, file_dt, rel_tol=1e-9):
        raise OptionError(f"{path}: --dt {dt:g} s disagrees with the header's DT = {file_dt:g} s")
    header = lines[:dims_line]
    header_units = None
    for line in header:
        m = _UNITS.search(line)
        if m:
            header_units = unit_from_header(m.group("u"))
            if header_units is None:
                raise FormatError(
                    f"{path}: unrecognised units in header: {m.group('u')!r}; pass --units"
                )
    if header_units and units and header_units != units:
        raise OptionError(
            f"{path}: --units {units} disagrees with the header's units ({header_units})"
        )
    unit = header_units or units
    if unit is None:
        raise FormatError(f"{path}: header does not state the units; pass --units")
    values = _parse_values(lines[dims_line + 1 :], dims_line + 2, path)
    if values.size != npts:
        raise FormatError(
            f"{path}: header says NPTS={npts} but the file holds {values.size} values"
        )
    factor = acceleration_factor(unit)
    description = " | ".join(s.strip() for s in header if s.strip())
    prov = Provenance(str(path), sha256_file(path), description, (f"read AT2 ({unit} -> in/s^2)",))
    return Trace(values * factor, file_dt, "in/s^2", name="ground_acceleration", provenance=prov)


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
