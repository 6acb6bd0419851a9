"""Plain text and CSV ground-motion records.

* One column: acceleration samples; the time step comes from ``dt`` (``--dt``).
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

from ..data import Provenance, Trace
from ..errors import FormatError, OptionError
from ..fileio import read_text, sha256_file
from ..units import acceleration_factor

_SPLIT = re.compile(r"[,;\t ]+")


def _is_text(path: Path, head: str) -> bool:
    """True for .txt/.csv/.dat files, or when the first rows are delimited numbers."""
    if path.suffix.lower() in (".txt", ".csv", ".dat", ".tsv"):
        return True
    data_lines = [ln for ln in head.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    for ln in data_lines[1:4] or data_lines[:1]:
        try:
            [float(t) for t in _SPLIT.split(ln.strip()) if t]
        except ValueError:
            return False
    return bool(data_lines)


def _read_text(path: Path, units: str | None = None, dt: float | None = None) -> Trace:
    """Read a one- or two-column text/CSV record (see the module docstring).

    Raises
    ------
    FormatError
        For non-numeric or non-finite values (naming the line), a ragged column
        count, a non-uniform or non-increasing time column, or too few samples.
    OptionError
        For missing ``units``, a missing or non-positive ``dt`` with one column, or
        ``dt`` given together with a time column.
    """
    if units is None:
        raise OptionError(
            f"{path}: text records do not state their units; pass --units g|m/s2|cm/s2|in/s2|ft/s2"
        )
    factor = acceleration_factor(units)
    rows: list[list[float]] = []
    first_line = None
    ncol = None
    for n, raw in enumerate(read_text(path).splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        tokens = [t for t in _SPLIT.split(line) if t]
        try:
            vals = [float(t) for t in tokens]
        except ValueError:
            if not rows:  # a header row before the data
                continue
            bad = next(t for t in tokens if not _is_float(t))
            raise FormatError(f"{path}: line {n}: not a number: {bad!r}") from None
        if not all(math.isfinite(v) for v in vals):
            raise FormatError(f"{path}: line {n}: non-finite value in {line!r}")
        if ncol is None:
            ncol, first_line = len(vals), n
            if ncol not in (1, 2):
                raise FormatError(
                    f"{path}: line {n}: expected 1 column (acceleration) or 2 (time, acceleration), got {ncol}"
                )
        elif len(vals) != ncol:
            raise FormatError(f"{path}: line {n}: expected {ncol} columns, got {len(vals)}")
        rows.append(vals)
    if len(rows) < 2:
        raise FormatError(f"{path}: a record needs at least 2 samples, found {len(rows)}")
    data = np.array(rows, dtype=float)
    if ncol == 1:
        if dt is None:
            raise OptionError(f"{path}: one-column record: pass --dt (time step, s)")
        if not (math.isfinite(dt) and dt > 0):
            raise OptionError(f"--dt must be positive, got {dt!r} s")
        step, acc, t0 = dt, data[:, 0], 0.0
    else:
        if dt is not None:
            raise OptionError(f"{path}: the file has a time column; do not pass --dt")
        t = data[:, 0]
        d = np.diff(t)
        if np.any(d <= 0):
            k = int(np.argmax(d <= 0))
            raise FormatError(
                f"{path}: time column not increasing at data row {k + 2} (line >= {first_line + k + 1})"
            )
        step = float((t[-1] - t[0]) / (t.size - 1))
        dev = np.abs(d - step)
        if np.any(dev > 1e-6 * step + 1e-12):
            k = int(np.argmax(dev))
            raise FormatError(
                f"{path}: time column is not uniformly spaced (step {d[k]:g} s at data row {k + 2}, mean {step:g} s)"
            )
        acc, t0 = data[:, 1], float(t[0])
    prov = Provenance(str(path), sha256_file(path), "", (f"read text ({units} -> in/s^2)",))
    return Trace(acc * factor, step, "in/s^2", name="ground_acceleration", provenance=prov, t0=t0)


def _is_float(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True
