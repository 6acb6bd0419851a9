"""K-NET and KiK-net ASCII records (NIED, Japan): one component per file.

Layout (NIED's ASCII format): 17 header lines, each a label in columns 1-18 and a value::

    Origin Time       2011/03/11 14:46:00
    Lat.              38.103
    ...
    Station Code      MYG004
    ...
    Sampling Freq(Hz) 100Hz
    Duration Time(s)  300
    Dir.              N-S
    Scale Factor      3920(gal)/6182761
    Max. Acc. (gal)   2700.088
    Last Correction   2011/03/11 14:46:51
    Memo.

then integer counts, 8 to a line.  Acceleration in gal (cm/s^2) = counts x the scale
factor.  The recorder's counts carry an offset: NIED states ``Max. Acc.`` after removing
the record's mean, so the reader removes the mean too (a step of the provenance history)
and the peak then matches the header.  File names end in ``.NS .EW .UD`` (K-NET) and
``.NS1 .EW1 .UD1`` (KiK-net borehole) or ``.NS2 .EW2 .UD2`` (surface).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..data import Trace
from ..errors import FormatError, OptionError, quoted
from . import _parse
from ._trace import locator, record_trace
from ._units import ACCELERATION, unit_of

SUFFIXES = tuple(f".{c}{s}" for c in ("ns", "ew", "ud") for s in ("", "1", "2"))
HEADER_LINES = 17
_LABEL_WIDTH = 18
_SCALE = re.compile(r"^\s*(?P<num>\S+?)\s*\((?P<unit>[^)]*)\)\s*/\s*(?P<den>\S+)\s*$")


def _is_knet(path: Path, head: str) -> bool:
    """True when the file starts with the K-NET header labels."""
    lines = head.split("\n")
    return (
        len(lines) > 14
        and lines[0].startswith("Origin Time")
        and any(ln.startswith("Scale Factor") for ln in lines[:HEADER_LINES])
    )


def _header(path: Path, lines: list[str]) -> dict[str, tuple[str, int]]:
    if len(lines) < HEADER_LINES:
        raise FormatError(
            f"{path}: a K-NET file has {HEADER_LINES} header lines, this one {len(lines)}"
        )
    out: dict[str, tuple[str, int]] = {}
    for i, line in enumerate(lines[:HEADER_LINES], start=1):
        label, value = line[:_LABEL_WIDTH].strip(), line[_LABEL_WIDTH:].strip()
        out[label] = (value, i)
    return out


def _field(path: Path, head: dict[str, tuple[str, int]], label: str) -> tuple[str, int]:
    for key, v in head.items():
        if key.lower().startswith(label.lower()):
            return v
    raise FormatError(f"{path}: K-NET header has no {label!r} line")


def _read_knet(
    path: Path, lines: list[str], units: str | None = None, dt: float | None = None
) -> list[Trace]:
    """Read a K-NET/KiK-net ASCII file (see the module docstring).

    Raises
    ------
    FormatError
        For a missing header line, a sampling frequency, scale factor or count out of
        range, non-integer counts (naming the line) or a sample beyond the physical range.
    OptionError
        When ``units`` or ``dt`` is given and disagrees with the header.
    """
    head = _header(path, lines)
    freq_text, freq_line = _field(path, head, "Sampling Freq")
    freq = _parse.to_float(
        re.sub(r"(?i)hz$", "", freq_text.strip()), path, freq_line, "sampling frequency"
    )
    _parse.in_range(freq, 1.0, 1e5, path, freq_line, "sampling frequency", "Hz")
    step = 1.0 / freq
    _parse.check_stated_dt(dt, step, path, f"{freq:g} Hz (line {freq_line})")
    scale_text, scale_line = _field(path, head, "Scale Factor")
    m = _SCALE.match(scale_text)
    if m is None:
        raise FormatError(
            f"{path}: line {scale_line}: scale factor must read like 3920(gal)/6182761, "
            f"got {quoted(scale_text)}"
        )
    num = _parse.to_float(m.group("num"), path, scale_line, "scale factor numerator")
    den = _parse.to_float(m.group("den"), path, scale_line, "scale factor denominator")
    _parse.in_range(den, 1.0, 1e12, path, scale_line, "scale factor denominator")
    _parse.in_range(num, 1e-6, 1e6, path, scale_line, "scale factor numerator")
    u = unit_of(m.group("unit"))
    if u is None or u[0] != ACCELERATION:
        raise FormatError(
            f"{path}: line {scale_line}: scale factor units {quoted(m.group('unit'))} "
            "are not an acceleration"
        )
    _quantity, unit, factor = u
    if units is not None and units != unit:
        raise OptionError(f"{path}: --units {units} disagrees with the header's units ({unit})")
    counts, ends = _parse.parse_free(lines[HEADER_LINES:], HEADER_LINES + 1, path)
    _parse.check_npts(counts.size, path, None, "number of samples")
    with np.errstate(over="ignore", invalid="ignore"):  # absurd counts: refused by the range check
        values = counts * (num / den)
        values = values - values.mean()
    header = {
        "station": _field(path, head, "Station Code")[0],
        "component": _field(path, head, "Dir.")[0] + _kik_position(path),
        "event": "origin "
        + _field(path, head, "Origin Time")[0]
        + ", M "
        + _field(path, head, "Mag.")[0],
        "units": unit,
        "dt": f"{step:g} s ({freq:g} Hz)",
        "npts": str(counts.size),
        "peak": _field(path, head, "Max. Acc.")[0] + f" {unit} (header Max. Acc.)",
        "scale factor": scale_text,
    }
    description = " | ".join(ln.strip() for ln in lines[:HEADER_LINES] if ln.strip())
    return [
        record_trace(
            values,
            step,
            ACCELERATION,
            unit,
            factor,
            path,
            "K-NET",
            header,
            description,
            locator(ends, HEADER_LINES + 1),
            history=("K-NET: recorder offset removed (mean of the record, as NIED's Max. Acc.)",),
        )
    ]


def _kik_position(path: Path) -> str:
    s = path.suffix.lower()
    return " borehole" if s.endswith("1") else " surface" if s.endswith("2") else ""
