"""USGS SMC records (the National Strong-Motion Project's format): one component per file.

Layout::

    11 text lines      line 1 the data type: "1 UNCORRECTED ACCELEROGRAM",
                       "2 CORRECTED ACCELEROGRAM" (3 velocity, 4 displacement);
                       line 3 starts with the station code, line 6 holds the station name
    48 integers        6 lines of (8I10): 1 = the "missing" value, 13 = vertical
                       orientation (0 up, 180 down, 90 horizontal), 14 = horizontal
                       orientation (degrees), 16 = comment lines, 17 = points
    50 reals           10 lines of (5E15.7): 1 = the "missing" value, 2 = sample rate, 1/s
    comment lines      each starting with "|"
    data               (8E10.4) or similar: 8 values to a line in 10 columns each,
                       acceleration in cm/s^2 (velocity cm/s, displacement cm)

Values are cut by column (they may touch).
"""

from __future__ import annotations

from pathlib import Path

from ..data import Trace
from ..errors import FormatError, quoted
from . import _parse
from ._trace import fixed_locator, record_trace
from ._units import ACCELERATION, DISPLACEMENT, VELOCITY, unit_of

SUFFIXES = (".smc",)
TEXT_LINES, INT_LINES, REAL_LINES = 11, 6, 10
DATA_PER_LINE, DATA_WIDTH = 8, 10
_TYPES = {
    "1": ACCELERATION,
    "2": ACCELERATION,
    "3": VELOCITY,
    "4": DISPLACEMENT,
}
_UNITS = {ACCELERATION: "cm/s/s", VELOCITY: "cm/s", DISPLACEMENT: "cm"}


def _is_smc(path: Path, head: str) -> bool:
    """True for an .smc file or a first line like "2 CORRECTED ACCELEROGRAM"."""
    if path.suffix.lower() in SUFFIXES:
        return True
    first = head.split("\n", 1)[0].strip().upper()
    return first[:2] in ("1 ", "2 ", "3 ", "4 ") and (
        "ACCELEROGRAM" in first or "VELOCITY" in first or "DISPLACEMENT" in first
    )


def _read_smc(
    path: Path, lines: list[str], units: str | None = None, dt: float | None = None
) -> list[Trace]:
    """Read an SMC file (see the module docstring).

    Raises
    ------
    FormatError
        For an unknown data type, a truncated header, a sample rate or point count out of
        range, values that do not fill the layout or a sample beyond the physical range.
    OptionError
        When ``dt`` disagrees with the header.
    """
    first = lines[0].strip().upper() if lines else ""
    code = first.split()[0] if first.split() else ""
    if code not in _TYPES:
        raise FormatError(
            f"{path}: line 1: SMC data type {quoted(first)} is not an accelerogram, "
            "velocity or displacement (1-4)"
        )
    quantity = _TYPES[code]
    n_int = TEXT_LINES
    ints = _parse.parse_fixed(lines[n_int : n_int + INT_LINES], n_int + 1, 48, 10, 8, path)
    n_real = n_int + INT_LINES
    reals = _parse.parse_fixed(lines[n_real : n_real + REAL_LINES], n_real + 1, 50, 15, 5, path)
    ncom = int(
        _parse.in_range(ints[15], 0, 10000, path, n_int + 2, "number of comment lines (integer 16)")
    )
    npts = _parse.check_npts(int(ints[16]), path, n_int + 3, "number of points (integer 17)")
    rate = _parse.in_range(reals[1], 1.0, 1e5, path, n_real + 1, "sample rate (real 2)", "1/s")
    step = 1.0 / rate
    _parse.check_stated_dt(dt, step, path, f"sample rate {rate:g}/s")
    d0 = n_real + REAL_LINES + ncom
    nlines = -(-npts // DATA_PER_LINE)
    values = _parse.parse_fixed(
        lines[d0 : d0 + nlines], d0 + 1, npts, DATA_WIDTH, DATA_PER_LINE, path
    )
    missing = ints[0]
    vert, horiz = ints[12], ints[13]
    if vert in (0, 180):
        component = "Up" if vert == 0 else "Down"
    elif horiz != missing:
        component = f"{int(horiz)} Deg"
    else:
        component = ""
    _q, unit, factor = unit_of(_UNITS[quantity])  # type: ignore[misc]
    header = {
        "station": lines[2][:4].strip() if len(lines) > 2 else "",
        "station name": lines[5][10:40].strip() if len(lines) > 5 else "",
        "component": component,
        "event": lines[1].strip() if len(lines) > 1 else "",
        "data type": first,
        "units": unit,
        "dt": f"{step:g} s ({rate:g}/s)",
        "npts": str(npts),
    }
    return [
        record_trace(
            values,
            step,
            quantity,
            unit,
            factor,
            path,
            "SMC",
            header,
            " | ".join(t.strip() for t in lines[:TEXT_LINES] if t.strip()),
            fixed_locator(d0 + 1, DATA_PER_LINE),
        )
    ]
