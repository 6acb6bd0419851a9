"""Turn parsed samples into a record :class:`~eftcli.data.Trace` (units, range check, provenance)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..constants import G
from ..data import Provenance, Trace
from ..errors import FormatError
from ..fileio import sha256_file
from . import _parse
from ._units import ACCELERATION, DISPLACEMENT, PROJECT_UNITS, TRACE_NAMES, VELOCITY

#: Largest |value| of each quantity in project units (in/s^2, in/s, in), with the unit
#: a message names.
_LIMITS = {
    ACCELERATION: (_parse.MAX_ACCELERATION_G * G, _parse.MAX_ACCELERATION_G, "g", G),
    VELOCITY: (_parse.MAX_VELOCITY, _parse.MAX_VELOCITY, "in/s", 1.0),
    DISPLACEMENT: (_parse.MAX_DISPLACEMENT, _parse.MAX_DISPLACEMENT, "in", 1.0),
}


def record_trace(
    values: np.ndarray,
    dt: float,
    quantity: str,
    unit: str,
    factor: float,
    path: Path,
    fmt: str,
    header: dict[str, str],
    description: str = "",
    line_of: Callable[[int], int] | None = None,
    t0: float = 0.0,
    history: tuple[str, ...] = (),
) -> Trace:
    """A record trace in project units, after checking every sample's physical range.

    Parameters
    ----------
    values : numpy.ndarray
        Samples in ``unit``.
    dt : float
        Time step, s (already range-checked by the reader, with its line).
    quantity : str
        ``"acceleration"``, ``"velocity"`` or ``"displacement"``.
    unit, factor : str, float
        The file's unit and the factor to in/s^2, in/s or in.
    path, fmt : Path, str
        File and format name (provenance and messages).
    header : dict
        Header values (station, component, event, units, dt, npts, stated peak...).
    line_of : callable, optional
        Maps a sample index to its line, so that an out-of-range sample is named by line.

    Raises
    ------
    FormatError
        For a sample beyond the physical range of its quantity (e.g. 10 g), naming the
        line and suggesting the units are wrong.
    """
    limit, shown_limit, shown_unit, shown_factor = _LIMITS[quantity]
    with np.errstate(invalid="ignore", over="ignore"):
        out = values * factor
        over = ~(np.abs(out) <= limit)
    if over.any():
        k = int(np.argmax(over))
        line = line_of(k) if line_of is not None else None
        raise FormatError(
            f"{_parse.where(path, line)}: {quantity} {values[k]:.6g} {unit} "
            f"({out[k] / shown_factor:.4g} {shown_unit}) is outside +-{shown_limit:g} {shown_unit}: "
            "are the units right (--units) or is the file damaged?"
        )
    head = {"format": fmt, **header}
    head.setdefault("units", unit)
    head.setdefault("dt", f"{dt:g} s")
    head.setdefault("npts", str(values.size))
    prov = Provenance(
        str(path),
        sha256_file(path),
        description,
        (f"read {fmt} {quantity} ({unit} -> {PROJECT_UNITS[quantity]})", *history),
        tuple((k, str(v)) for k, v in head.items() if str(v).strip()),
    )
    return Trace(
        out, dt, PROJECT_UNITS[quantity], name=TRACE_NAMES[quantity], provenance=prov, t0=t0
    )


def read_blocks(
    path: Path,
    lines: list[str],
    read_block: Callable[[int], tuple[list[Trace], int]],
    what: str,
) -> list[Trace]:
    """The traces of a file of consecutive blocks (channels, components).

    ``read_block(i)`` reads the block starting at line index ``i`` and returns its traces
    and the index after it; blank lines between blocks are skipped.

    Raises
    ------
    FormatError
        When the file holds no block.
    """
    traces: list[Trace] = []
    i = 0
    while i < len(lines):
        if not lines[i].strip():
            i += 1
            continue
        got, i = read_block(i)
        traces.extend(got)
    if not traces:
        raise FormatError(f"{path}: no {what} found")
    return traces


def quantity_of(trace: Trace) -> str:
    """The quantity of a record trace (from its units)."""
    for q, u in PROJECT_UNITS.items():
        if trace.units == u:
            return q
    raise FormatError(f"{trace.provenance.source}: not a ground-motion trace (units {trace.units})")


def component_of(trace: Trace) -> str:
    """The component a record trace's header names ("" when it names none)."""
    return dict(trace.provenance.header).get("component", "")


def locator(ends: np.ndarray, first: int) -> Callable[[int], int]:
    """A ``line_of`` for values parsed by :func:`_parse.parse_free` (cumulative counts)."""
    return lambda k: _parse.line_of(k, ends, first)


def fixed_locator(first: int, per_line: int) -> Callable[[int], int]:
    """A ``line_of`` for values in fixed columns, ``per_line`` to a line from line ``first``."""
    return lambda k: first + k // per_line
