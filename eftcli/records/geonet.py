"""GeoNet (New Zealand) Volume 1 and 2 records, ``.V1A`` and ``.V2A``: three components per file.

Layout of one component (GeoNet's strong-motion file formats)::

    16 text lines       line 1 the volume ("Uncorrected accelerogram"...), line 2
                        "Site <code> ...", line 13 "Component <S00W | N90E | Up ...>"
    10 header lines     10 numbers each: rows 1-4 integers, rows 5-10 reals.  Used:
                        row 4 col 1 = points (V1), row 4 cols 4, 5, 6 = acceleration,
                        velocity and displacement points (V2), row 7 col 6 = sample
                        interval, s
    data                10 values to a line in 8 columns each (10F8.x): acceleration,
                        mm/s^2; a V2 component then holds velocity (mm/s) and
                        displacement (mm) sections of the stated lengths

The components follow one another.  Values are cut by column (they may touch).
"""

from __future__ import annotations

from pathlib import Path

from ..data import Trace
from ..errors import FormatError
from . import _parse
from ._trace import fixed_locator, read_blocks, record_trace
from ._units import ACCELERATION, DISPLACEMENT, VELOCITY, unit_of

SUFFIXES = (".v1a", ".v2a")
TEXT_LINES = 16
HEADER_LINES = 10
PER_LINE, WIDTH = 10, 8
_UNITS = {ACCELERATION: "mm/s/s", VELOCITY: "mm/s", DISPLACEMENT: "mm"}


def _is_geonet(path: Path, head: str) -> bool:
    """True for .V1A/.V2A files, or a 'Component' line 13 under an accelerogram line 1."""
    if path.suffix.lower() in SUFFIXES:
        return True
    lines = head.split("\n")
    return (
        len(lines) > 13
        and "accelerogram" in lines[0].lower()
        and lines[12].strip().lower().startswith("component")
    )


def _read_geonet(
    path: Path, lines: list[str], units: str | None = None, dt: float | None = None
) -> list[Trace]:
    """Read every component of a GeoNet V1A/V2A file (see the module docstring).

    Raises
    ------
    FormatError
        For a truncated component, a header row that is not 10 numbers, a sample
        interval or point count out of range, or a sample beyond the physical range.
    OptionError
        When ``dt`` disagrees with the header.
    """
    return read_blocks(path, lines, lambda i: _component(path, lines, i, dt), "GeoNet component")


def _component(path: Path, lines: list[str], i: int, dt: float | None) -> tuple[list[Trace], int]:
    if len(lines) < i + TEXT_LINES + HEADER_LINES:
        raise FormatError(
            f"{path}: line {i + 1}: a GeoNet component needs {TEXT_LINES} text and "
            f"{HEADER_LINES} header lines; the file ends first"
        )
    text = lines[i : i + TEXT_LINES]
    h0 = i + TEXT_LINES
    rows = []
    for r in range(HEADER_LINES):
        vals, _ = _parse.parse_free([lines[h0 + r]], h0 + r + 1, path)
        if vals.size != 10:
            raise FormatError(
                f"{path}: line {h0 + r + 1}: a GeoNet header row holds 10 numbers, got {vals.size}"
            )
        rows.append(vals)
    v2 = not text[0].lower().lstrip().startswith("uncorrected")
    counts = (
        {ACCELERATION: rows[3][3], VELOCITY: rows[3][4], DISPLACEMENT: rows[3][5]}
        if v2
        else {ACCELERATION: rows[3][0]}
    )
    step = _parse.check_dt(
        float(rows[6][5]), path, h0 + 7, "sample interval (header row 7, column 6)"
    )
    _parse.check_stated_dt(dt, step, path, f"sample interval {step:g} s")
    words = text[1].split()
    comp = text[12].split()
    base = {
        "station": words[1] if len(words) > 1 else "",
        "component": comp[1] if len(comp) > 1 else "",
        "event": text[5].strip() if len(text) > 5 else "",
        "data type": text[0].strip(),
    }
    j = h0 + HEADER_LINES
    out: list[Trace] = []
    for quantity, count in counts.items():
        n = int(count)
        if n == 0 and quantity != ACCELERATION:
            continue
        _parse.check_npts(n, path, h0 + 4, f"{quantity} points (header row 4)")
        nlines = -(-n // PER_LINE)
        values = _parse.parse_fixed(lines[j : j + nlines], j + 1, n, WIDTH, PER_LINE, path)
        _q, unit, factor = unit_of(_UNITS[quantity])  # type: ignore[misc]
        header = {**base, "units": unit, "dt": f"{step:g} s", "npts": str(n)}
        out.append(
            record_trace(
                values,
                step,
                quantity,
                unit,
                factor,
                path,
                "GeoNet",
                header,
                " | ".join(t.strip() for t in text[:6] if t.strip()),
                fixed_locator(j + 1, PER_LINE),
            )
        )
        j += nlines
    return out, j
