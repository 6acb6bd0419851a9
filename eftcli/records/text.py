"""Plain text and CSV ground-motion records.

* One column: acceleration samples; the time step comes from ``dt`` (``--record-dt``).
* Two columns: time (s) and acceleration; the time step is derived from the time
  column, which must start anywhere but be uniformly spaced (relative tolerance
  1e-6 of dt), because the command generator needs a uniform source grid.

Columns are separated by commas, semicolons, tabs or spaces.  Lines starting with
``#`` are comments; non-numeric lines are allowed only before the first value (a
header row).  Text files do not state units, so ``units`` is required.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..data import Trace
from ..errors import FormatError, OptionError, quoted
from ..units import acceleration_factor
from . import _parse
from ._trace import record_trace
from ._units import ACCELERATION

SUFFIXES = (".txt", ".csv", ".dat", ".tsv")
_SPLIT = re.compile(r"[,;\t ]+")


def _is_text(path: Path, head: str) -> bool:
    """True for .txt/.csv/.dat files, or when the first rows are delimited numbers."""
    if path.suffix.lower() in SUFFIXES:
        return True
    data_lines = [ln for ln in head.split("\n") if ln.strip() and not ln.lstrip().startswith("#")]
    for ln in data_lines[1:4] or data_lines[:1]:
        if not all(_parse.NUMBER.fullmatch(t) for t in _SPLIT.split(ln.strip()) if t):
            return False
    return bool(data_lines)


def _read_text(
    path: Path, lines: list[str], units: str | None = None, dt: float | None = None
) -> list[Trace]:
    """Read a one- or two-column text/CSV record (see the module docstring).

    Raises
    ------
    FormatError
        For non-numeric or non-finite values (naming the line), a ragged column
        count, a non-uniform or non-increasing time column, a time step outside
        1e-5 to 1 s (a time column in ms), or too few samples.
    OptionError
        For missing ``units``, a missing or out-of-range ``dt`` with one column, or
        ``dt`` given together with a time column.
    """
    if units is None:
        raise OptionError(
            f"{path}: text records do not state their units; pass --units g|m/s2|cm/s2|in/s2|ft/s2"
        )
    factor = acceleration_factor(units)
    rows: list[list[float]] = []
    line_nos: list[int] = []
    ncol = None
    for n, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        tokens = [t for t in _SPLIT.split(line) if t]
        if not all(_parse.NUMBER.fullmatch(t) for t in tokens):
            if not rows:  # a header row before the data
                continue
            bad = next(t for t in tokens if not _parse.NUMBER.fullmatch(t))
            raise FormatError(f"{path}: line {n}: not a number: {quoted(bad)}")
        vals = [_parse.to_float(t, path, n, "value") for t in tokens]
        if ncol is None:
            ncol = len(vals)
            if ncol not in (1, 2):
                raise FormatError(
                    f"{path}: line {n}: expected 1 column (acceleration) or 2 (time, acceleration), got {ncol}"
                )
        elif len(vals) != ncol:
            raise FormatError(f"{path}: line {n}: expected {ncol} columns, got {len(vals)}")
        rows.append(vals)
        line_nos.append(n)
        if len(rows) > _parse.MAX_POINTS:
            raise FormatError(f"{path}: line {n}: more than {_parse.MAX_POINTS} samples")
    if len(rows) < 2:
        raise FormatError(f"{path}: a record needs at least 2 samples, found {len(rows)}")
    data = np.array(rows, dtype=float)
    if ncol == 1:
        if dt is None:
            raise OptionError(
                f"{path}: one-column record: pass --record-dt (the record's time step, s)"
            )
        if not (math.isfinite(dt) and _parse.DT_RANGE[0] <= dt <= _parse.DT_RANGE[1]):
            raise OptionError(
                f"--record-dt {dt:g} s is outside {_parse.DT_RANGE[0]:g} to {_parse.DT_RANGE[1]:g} s"
            )
        step, acc, t0 = dt, data[:, 0], 0.0
        how = f"--record-dt {dt:g} s"
    else:
        if dt is not None:
            raise OptionError(f"{path}: the file has a time column; do not pass --record-dt")
        t = data[:, 0]
        d = np.diff(t)
        if np.any(d <= 0):
            k = int(np.argmax(d <= 0))
            raise FormatError(f"{path}: line {line_nos[k + 1]}: time column not increasing")
        step = float((t[-1] - t[0]) / (t.size - 1))
        _parse.check_dt(
            step,
            path,
            line_nos[1],
            "time step of the time column (is it in ms?)"
            if step > 1
            else "time step of the time column",
        )
        dev = np.abs(d - step)
        if np.any(dev > 1e-6 * step + 1e-12):
            k = int(np.argmax(dev))
            raise FormatError(
                f"{path}: line {line_nos[k + 1]}: time column is not uniformly spaced "
                f"(step {d[k]:g} s, mean {step:g} s)"
            )
        acc, t0 = data[:, 1], float(t[0])
        how = "time column"
    return [
        record_trace(
            acc,
            step,
            ACCELERATION,
            units,
            factor,
            path,
            "text",
            {"units": f"{units} (--units)", "dt": f"{step:g} s ({how})"},
            "",
            lambda k: line_nos[k],
            t0=t0,
        )
    ]
