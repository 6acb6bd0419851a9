"""ESM ASCII records (Engineering Strong-Motion database, Europe): one component per file.

Layout: header lines ``KEY: value`` (64 in the current files), then the samples, one or
more to a line.  The reader uses::

    EVENT_NAME / EVENT_ID, NETWORK, STATION_CODE, STREAM (component, e.g. HNE),
    DATA_TYPE: ACCELERATION | VELOCITY | DISPLACEMENT,
    UNITS: cm/s^2 (cm/s, cm), NDATA, SAMPLING_INTERVAL_S,
    PGA_CM/S^2 (PGV_CM/S, PGD_CM), PROCESSING, LOW_CUT_FREQUENCY_HZ, HIGH_CUT_FREQUENCY_HZ

The header's ``SAMPLING_INTERVAL_S`` is the time step: a ``--record-dt`` that disagrees is
an error.  The header ends at the first line that is not ``KEY: value``.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..data import Trace
from ..errors import FormatError, OptionError, quoted
from . import _parse
from ._trace import locator, record_trace
from ._units import ACCELERATION, DISPLACEMENT, VELOCITY, unit_of

SUFFIXES = (".asc",)
_KEY = re.compile(r"^(?P<k>[A-Z][A-Z0-9_/^.\-]*)\s*:\s?(?P<v>.*)$")
_PEAK_KEY = {ACCELERATION: "PGA_CM/S^2", VELOCITY: "PGV_CM/S", DISPLACEMENT: "PGD_CM"}
#: Header lines at most (current files hold 64).
MAX_HEADER_LINES = 200


def _is_esm(path: Path, head: str) -> bool:
    """True when the header holds the ESM keys SAMPLING_INTERVAL_S and NDATA."""
    return "SAMPLING_INTERVAL_S" in head and "NDATA" in head and "STATION_CODE" in head


def _read_esm(
    path: Path, lines: list[str], units: str | None = None, dt: float | None = None
) -> list[Trace]:
    """Read an ESM ASCII file (see the module docstring).

    Raises
    ------
    FormatError
        For a missing key, NDATA or SAMPLING_INTERVAL_S out of range, a value count that
        differs from NDATA, or unknown units.
    OptionError
        When ``dt`` or ``units`` disagrees with the header.
    """
    head: dict[str, tuple[str, int]] = {}
    first = 0
    for i, line in enumerate(lines[:MAX_HEADER_LINES]):
        m = _KEY.match(line.strip())
        if m is None:
            first = i
            break
        head[m.group("k")] = (m.group("v").strip(), i + 1)
    else:
        first = min(len(lines), MAX_HEADER_LINES)

    def get(key: str) -> tuple[str, int]:
        if key not in head:
            raise FormatError(f"{path}: ESM header has no {key} line")
        return head[key]

    n_text, n_line = get("NDATA")
    npts = _parse.check_npts(_parse.to_int(n_text, path, n_line, "NDATA"), path, n_line, "NDATA")
    dt_text, dt_line = get("SAMPLING_INTERVAL_S")
    step = _parse.check_dt(
        _parse.to_float(dt_text, path, dt_line, "SAMPLING_INTERVAL_S"),
        path,
        dt_line,
        "SAMPLING_INTERVAL_S",
    )
    _parse.check_stated_dt(dt, step, path, f"SAMPLING_INTERVAL_S = {step:g} s (line {dt_line})")
    u_text, u_line = get("UNITS")
    u = unit_of(u_text)
    if u is None:
        raise FormatError(f"{path}: line {u_line}: unknown UNITS {quoted(u_text)}")
    quantity, unit, factor = u
    stated = head.get("DATA_TYPE", ("", 0))[0].upper()
    for q in (ACCELERATION, VELOCITY, DISPLACEMENT):
        if q.upper() in stated and q != quantity:
            raise FormatError(f"{path}: DATA_TYPE {stated} but UNITS {u_text} are a {quantity}")
    if units is not None and quantity == ACCELERATION and units != unit:
        raise OptionError(f"{path}: --units {units} disagrees with the header's units ({unit})")
    values, ends = _parse.parse_free(lines[first:], first + 1, path)
    if values.size != npts:
        raise FormatError(
            f"{path}: NDATA = {npts} (line {n_line}) but the file holds {values.size} values"
        )

    def val(key: str) -> str:
        return head.get(key, ("", 0))[0]

    header = {
        "station": ".".join(v for v in (val("NETWORK"), val("STATION_CODE")) if v),
        "component": val("STREAM"),
        "event": val("EVENT_NAME") or val("EVENT_ID"),
        "units": unit,
        "dt": f"{step:g} s",
        "npts": str(npts),
        "processing": val("PROCESSING"),
    }
    peak = val(_PEAK_KEY[quantity])
    if peak:
        header["peak"] = (
            f"{peak} {'cm/s2' if quantity == ACCELERATION else unit} (header {_PEAK_KEY[quantity]})"
        )
    description = " | ".join(f"{k}: {v}" for k, (v, _) in head.items() if v)
    return [
        record_trace(
            values,
            step,
            quantity,
            unit,
            factor,
            path,
            "ESM",
            header,
            description,
            locator(ends, first + 1),
        )
    ]
