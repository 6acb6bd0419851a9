"""Reader of recorded lab runs (Appendix 3 identification tests): CSV or HDF5 -> :class:`Run`.

Formats
-------
* **CSV**: a header row naming the columns, one of which is the time column
  (``time``, s, by default); every other column is a channel.  A header may carry
  the unit in brackets, e.g. ``displacement [in]`` or ``spool (fraction)``; otherwise
  the unit is taken from :data:`DEFAULT_UNITS` by channel name.  Lines starting with
  ``#`` are comments.  Empty cells are read as missing values (NaN).
* **HDF5** (``.h5``, ``.hdf5``): one 1-D dataset per channel in the root group, all
  of equal length, each optionally with a ``units`` attribute.  The time base is the
  ``time`` dataset (s), or, without one, a root attribute ``dt`` (s) or ``rate`` (Hz).

Checks (each a one-line error naming the file, and the line or sample):
duplicated or decreasing times, gaps (a step > 1.5 x the median step), irregular
sampling (a step differing from the median by more than 1 %), missing values
(NaN; ``drop_nan=True`` trims incomplete rows at the start and end of the run only,
because dropping interior rows would open a gap; how many, and which lines, is recorded
in the provenance history), and runs shorter than
``min_samples``.

Units: a channel whose file declares a unit (header or ``units`` attribute) other than
the one the analysis expects (``units={"displacement": "in"}``) is an error naming the
column, unless ``scale`` converts it; a declared time unit other than s is an error.

``scale={"spool": 0.1}`` multiplies a channel after reading, e.g. to turn volts into
units (spool LVDT: 10 V = 100 % opening, so 0.1 per V); each scaling is recorded in
the provenance history, and the source file's SHA-256 in ``provenance.sha256``.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .data import Provenance, Run
from .errors import FormatError, OptionError, quoted
from .fileio import check_input, csv_rows, read_text, sha256_file
from .limits import MAX_MAGNITUDE, MAX_MAGNITUDE_OTHER, MAX_SAMPLES, MAX_TIME, TIME_STEP

#: Units of the channels the simulator writes and the identify commands read.
DEFAULT_UNITS: dict[str, str] = {
    "time": "s",
    "displacement": "in",
    "velocity": "in/s",
    "acceleration": "in/s^2",
    "force": "kip",
    "spool": "fraction",
    "valve_command": "V",
    "load_pressure": "ksi",
    "command": "kip",
}

#: Relative tolerance on the time step before sampling counts as irregular.
STEP_TOLERANCE = 0.01
#: A step longer than this many median steps is reported as a gap.
GAP_FACTOR = 1.5

#: Other spellings of the project's units accepted in headers and ``units`` attributes.
_UNIT_SPELLINGS = {
    "inch": "in",
    "inches": "in",
    "kips": "kip",
    "in/sec": "in/s",
    "volt": "v",
    "volts": "v",
    "sec": "s",
    "-": "fraction",
}


def _canonical_unit(unit: str) -> str:
    u = unit.strip().lower()
    return _UNIT_SPELLINGS.get(u, u)


def _check_units(
    path: Path,
    declared: Mapping[str, str],
    expected: Mapping[str, str],
    scaled: Iterable[str],
    time: str | None,
) -> None:
    """Refuse a channel whose recorded unit (header or ``units`` attribute) is not the one
    the analysis expects, unless ``--scale`` converts it; the time must be in s."""
    t_unit = None if time is None else declared.get(time)
    if t_unit is not None and _canonical_unit(t_unit) != "s":
        raise FormatError(f"{path}: time column {time!r} is in {t_unit!r}; it must be in s")
    for name, unit in expected.items():
        got = declared.get(name)
        if got is None or name in scaled or _canonical_unit(got) == _canonical_unit(unit):
            continue
        raise FormatError(
            f"{path}: column {name!r} is recorded in {got!r}, the analysis needs {unit!r}; "
            f"convert it with --scale {name}=FACTOR ({unit} per {got})"
        )


_UNIT_IN_HEADER = re.compile(r"^\s*(?P<name>[^\[\(]+?)\s*[\[\(](?P<unit>[^\]\)]*)[\]\)]\s*$")


def parse_scale(items: Iterable[str], option: str = "--scale") -> dict[str, float]:
    """Parse ``COL=FACTOR`` strings into ``{column: factor}``.

    Raises
    ------
    OptionError
        Naming ``option`` and the item, for a missing ``=``, an empty column name,
        a non-numeric, zero or non-finite factor, or a column given twice.
    """
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise OptionError(f"{option} {item!r}: expected COL=FACTOR, e.g. spool=0.1")
        try:
            factor = float(value)
        except ValueError:
            raise OptionError(f"{option} {item!r}: factor {value!r} is not a number") from None
        if not math.isfinite(factor) or factor == 0.0:
            raise OptionError(f"{option} {item!r}: factor must be finite and non-zero")
        if name in out:
            raise OptionError(f"{option}: column {name!r} given twice")
        out[name] = factor
    return out


#: Longest column name accepted (a longer one is a damaged header, not a channel).
MAX_NAME_CHARS = 80


def _split_header(cell: str) -> tuple[str, str | None]:
    m = _UNIT_IN_HEADER.match(cell)
    if m:
        return m.group("name").strip(), m.group("unit").strip()
    return cell.strip(), None


def _read_csv(path: Path) -> tuple[dict[str, np.ndarray], dict[str, str], list[int]]:
    """Columns, units from the header, and the file line number of each data row.

    A UTF-8 byte-order mark and LF, CRLF or CR line ends are accepted (:func:`read_text`).
    """
    rows: list[list[str]] = []
    line_no: list[int] = []
    for n, cells in csv_rows(read_text(path), path):
        rows.append(cells)
        line_no.append(n)
        if len(rows) > MAX_SAMPLES.value + 1:
            raise FormatError(
                f"{path}: more than {MAX_SAMPLES.value:,} rows ({MAX_SAMPLES.text()})"
            )
    if not rows:
        raise FormatError(f"{path}: empty file (expected a header row and data)")
    header = [_split_header(c) for c in rows[0]]
    names = [h[0] for h in header]
    for i, name in enumerate(names):
        if not name:
            raise FormatError(f"{path}: line {line_no[0]}: column {i + 1} has no name")
        if len(name) > MAX_NAME_CHARS:
            raise FormatError(
                f"{path}: line {line_no[0]}: column {i + 1} has a name of {len(name)} "
                f"characters (at most {MAX_NAME_CHARS}): {quoted(name, 40)}"
            )
        try:
            float(name)
        except ValueError:
            pass
        else:
            raise FormatError(f"{path}: line {line_no[0]}: expected a header row, got numbers")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise FormatError(f"{path}: line {line_no[0]}: duplicated column {dup[0]!r}")
    ncol = len(names)
    data = np.empty((len(rows) - 1, ncol))
    for r, (row, n) in enumerate(zip(rows[1:], line_no[1:], strict=True)):
        if len(row) != ncol:
            raise FormatError(f"{path}: line {n}: {len(row)} values, header has {ncol} columns")
        for c, cell in enumerate(row):
            cell = cell.strip()
            if not cell:
                data[r, c] = np.nan
                continue
            try:
                data[r, c] = float(cell)
            except ValueError:
                raise FormatError(
                    f"{path}: line {n}, column {names[c]!r}: {quoted(cell)} is not a number"
                ) from None
    columns = {name: data[:, c] for c, name in enumerate(names)}
    units = {name: unit[:MAX_NAME_CHARS] for name, unit in header if unit is not None}
    return columns, units, line_no[1:]


def _h5_scalar(value: object) -> float | None:
    """A numeric HDF5 attribute as a float (``None`` when it is not a real number)."""
    a = np.asarray(value)
    if a.size != 1 or a.dtype.kind not in "iuf":
        return None
    v = float(a.reshape(()))
    return v if math.isfinite(v) else None


def _h5_text(value: object) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, str):
        return value
    a = np.asarray(value)
    if a.size == 1 and a.dtype.kind in "SUO":
        return _h5_text(a.reshape(()).item())
    return str(value)


def _hdf5_columns(
    path: Path, time: str, need_time: bool
) -> tuple[dict[str, np.ndarray], dict[str, str], float | None]:
    """The root datasets of a lab-run HDF5 file (runs in :func:`bounded_call`'s child)."""
    import h5py

    columns: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    try:
        fh = h5py.File(path, "r")
    except OSError as exc:
        raise FormatError(f"{path}: not a readable HDF5 file ({exc})") from None
    with fh:
        for name in fh:
            if not isinstance(fh.get(name, getlink=True), h5py.HardLink):
                continue  # soft and external links are not channels of this file
            obj = fh[name]
            if not isinstance(obj, h5py.Dataset):
                continue
            shown = quoted(name, 40)
            kind = obj.dtype.kind
            if kind not in "biuf" or obj.dtype.names is not None:
                raise FormatError(
                    f"{path}: dataset {shown} holds {obj.dtype} values, not numbers "
                    "(a channel is a 1-D numeric dataset)"
                )
            if len(obj.shape) != 1:
                raise FormatError(f"{path}: dataset {shown} must be 1-D, has shape {obj.shape}")
            if obj.shape[0] > MAX_SAMPLES.value:
                raise FormatError(
                    f"{path}: dataset {shown} has {obj.shape[0]:,} samples ({MAX_SAMPLES.text()})"
                )
            if len(name) > MAX_NAME_CHARS:
                raise FormatError(
                    f"{path}: dataset {shown}: a name of {len(name)} characters "
                    f"(at most {MAX_NAME_CHARS})"
                )
            columns[name] = np.asarray(obj[()], dtype=float)
            u = obj.attrs.get("units")
            if u is not None:
                units[name] = _h5_text(u)[:MAX_NAME_CHARS]
        dt = None
        if need_time and time not in columns:
            if "dt" in fh.attrs:
                dt = _h5_scalar(fh.attrs["dt"])
                if dt is None:
                    raise FormatError(f"{path}: root attribute 'dt' (s) is not a finite number")
            elif "rate" in fh.attrs:
                rate = _h5_scalar(fh.attrs["rate"])
                if rate is None or rate <= 0:
                    raise FormatError(
                        f"{path}: root attribute 'rate' (Hz) must be a positive number, got "
                        f"{quoted(fh.attrs['rate'], 40)}"
                    )
                dt = 1.0 / rate
            else:
                raise FormatError(
                    f"{path}: no {time!r} dataset and no root attribute 'dt' (s) or 'rate' (Hz)"
                )
    return columns, units, dt


def _read_hdf5(
    path: Path, time: str, need_time: bool = True
) -> tuple[dict[str, np.ndarray], dict[str, str], float | None]:
    """Root datasets, their units and the time step attribute, read with a time limit
    (:mod:`eftcli.bounded`: a damaged file can hang the HDF5 library)."""
    from .bounded import bounded_call, read_timeout

    columns, units, dt = bounded_call(
        _hdf5_columns,
        path,
        time,
        need_time,
        timeout=read_timeout(path.stat().st_size),
        what=str(path),
    )
    if not columns:
        raise FormatError(f"{path}: no datasets in the root group")
    return columns, units, dt


def _check_magnitudes(
    path: Path,
    columns: Mapping[str, np.ndarray],
    units: Mapping[str, str],
    where: Callable[[int], str],
) -> None:
    """Refuse a channel value beyond the physical range of its unit (:data:`MAX_MAGNITUDE`)."""
    for name, a in columns.items():
        unit = units.get(name, "")
        limit = _MAGNITUDE.get(_canonical_unit(unit), MAX_MAGNITUDE_OTHER)
        bad = np.flatnonzero(~(np.abs(a) <= limit))
        if bad.size:
            k = int(bad[0])
            raise FormatError(
                f"{path}: {where(k)}, column {name!r}: {a[k]:g} {unit} is beyond the physical "
                f"range +-{limit:g} {unit} (a unit mistake, or a damaged file?)"
            )


_MAGNITUDE = {_canonical_unit(u): v for u, v in MAX_MAGNITUDE.items()}


def _check_time(path: Path, t: np.ndarray, where: Callable[[int], str]) -> tuple[float, float]:
    """Return ``(t0, dt)`` after checking the time column is strictly increasing and uniform."""
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        k = int(bad[0])
        kind = "duplicated" if d[k] == 0 else "decreasing"
        raise FormatError(f"{path}: {where(k + 1)}: {kind} time {t[k + 1]:g} s after {t[k]:g} s")
    dt = float(np.median(d))
    gaps = np.flatnonzero(d > GAP_FACTOR * dt)
    if gaps.size:
        k = int(gaps[0])
        raise FormatError(
            f"{path}: {where(k + 1)}: gap of {d[k]:g} s after t = {t[k]:g} s "
            f"(time step {dt:g} s); {gaps.size} gap(s) in all"
        )
    irregular = np.flatnonzero(np.abs(d - dt) > STEP_TOLERANCE * dt)
    if irregular.size:
        k = int(irregular[0])
        raise FormatError(
            f"{path}: {where(k + 1)}: irregular sampling, step {d[k]:g} s against the median "
            f"{dt:g} s (tolerance {STEP_TOLERANCE:.0%})"
        )
    # Least-squares step over the whole run: robust to rounding of printed times.
    n = t.size
    k = np.arange(n)
    dt_fit = float(np.polyfit(k, t, 1)[0])
    return float(t[0]), dt_fit


def _span(where: Callable[[int], str], lo: int, hi: int) -> str:
    """`` (line 2 to 5)`` for rows ``lo..hi-1``; empty when there are none."""
    if hi <= lo:
        return ""
    last = where(hi - 1).rsplit(" ", 1)[-1]
    return f" ({where(lo)})" if hi - lo == 1 else f" ({where(lo)} to {last})"


def read_run(
    path: str | os.PathLike[str],
    *,
    time: str = "time",
    scale: Mapping[str, float] | None = None,
    drop_nan: bool = False,
    min_samples: int = 16,
    require: Iterable[str] = (),
    units: Mapping[str, str] | None = None,
) -> Run:
    """Read a recorded lab run.

    Parameters
    ----------
    path : path-like
        CSV file (header row + time column) or HDF5 file (``.h5``/``.hdf5``).
    time : str
        Name of the time column / dataset, s.
    scale : mapping, optional
        ``{channel: factor}`` applied after reading (e.g. ``{"spool": 0.1}`` for a
        spool LVDT read in volts, 10 V = full opening).
    drop_nan : bool
        Trim rows with missing values at the start and end of the run (safe: the
        time base stays uniform).  Missing values inside the run are always an error.
    min_samples : int
        Fewest samples accepted.
    require : iterable of str
        Channels that must be present (checked here so the error names the file).
    units : mapping, optional
        ``{channel: unit}`` the analysis expects (e.g. ``{"displacement": "in"}``): a
        channel whose file declares another unit is an error unless ``scale`` converts
        it (a scaled channel takes the expected unit).  A declared time unit must be s.

    Returns
    -------
    Run
        Channels (time removed), ``dt`` (s), ``t0`` (s), units, and a provenance with
        the source path and its SHA-256.

    Raises
    ------
    InputFileError
        If the file is missing or unreadable.
    FormatError
        For a malformed file, missing time column, NaN, duplicated/decreasing times,
        gaps, irregular sampling or a too-short run (naming the line or sample).
    OptionError
        For a ``scale`` or ``require`` channel that is not in the file.
    """
    p = check_input(path)
    sha = sha256_file(p)
    expected = dict(units or {})
    is_hdf5 = p.suffix.lower() in (".h5", ".hdf5")
    if is_hdf5:
        columns, declared, dt_attr = _read_hdf5(p, time)
        line_no = None
    else:
        columns, declared, line_no = _read_csv(p)
        dt_attr = None
        if time not in columns:
            raise FormatError(
                f"{p}: line 1: no time column {time!r} (columns: {', '.join(columns)}); use --time"
            )
    lengths = {a.size for a in columns.values()}
    if len(lengths) != 1:
        raise FormatError(f"{p}: datasets have different lengths {sorted(lengths)}")
    scale = dict(scale or {})
    # --scale time=0.001 converts a time column recorded in ms to s.
    time_factor = scale.pop(time, None)
    if time_factor is not None and time in columns:
        columns[time] = columns[time] * time_factor
    _check_units(p, declared, expected, list(scale), None if time_factor else time)

    def where(k: int) -> str:
        return f"line {line_no[k]}" if line_no is not None else f"sample {k}"

    names = list(columns)
    stacked = np.column_stack([columns[n] for n in names]) if names else np.empty((0, 0))
    finite = np.all(np.isfinite(stacked), axis=1)
    history: list[str] = []
    if not np.all(finite):
        good = np.flatnonzero(finite)
        if drop_nan and good.size:
            lo, hi = int(good[0]), int(good[-1]) + 1
            n_end = stacked.shape[0] - hi
            history.append(
                f"--drop-nan: dropped {lo + n_end} incomplete row(s) of {stacked.shape[0]}: "
                f"{lo} at the start{_span(where, 0, lo)}, {n_end} at the end"
                f"{_span(where, hi, stacked.shape[0])}"
            )
            stacked = stacked[lo:hi]
            if line_no is not None:
                line_no = line_no[lo:hi]
            finite = finite[lo:hi]
        if not np.all(finite):
            k = int(np.argmin(finite))
            c = int(np.argmin(np.isfinite(stacked[k])))
            hint = (
                "; --drop-nan trims incomplete rows only at the start and end"
                if drop_nan
                else "; --drop-nan trims incomplete rows at the start and end"
            )
            what = "missing value (NaN)" if np.isnan(stacked[k, c]) else "infinite value"
            raise FormatError(f"{p}: {where(k)}, column {names[c]!r}: {what}{hint}")
    columns = {n: stacked[:, i] for i, n in enumerate(names)}
    npts = stacked.shape[0]
    if npts < min_samples:
        raise FormatError(f"{p}: run too short: {npts} samples, at least {min_samples} needed")
    if time_factor is not None:
        history.append(f"time scaled by {time_factor:g} (to s)")
    if time in columns:
        t = columns.pop(time)
        beyond = np.flatnonzero(~(np.abs(t) <= MAX_TIME.value))
        if beyond.size:
            k = int(beyond[0])
            raise FormatError(f"{p}: {where(k)}: time {t[k]:g} s is beyond +-{MAX_TIME.value:g} s")
        t0, dt = _check_time(p, t, where)
        what = f"{p}: time column {time!r}"
    else:
        if dt_attr is None:
            raise FormatError(f"{p}: no time step (root attribute 'dt' or 'rate')")
        t0, dt = 0.0, float(dt_attr)
        what = f"{p}: root attribute 'dt' or 'rate'"
    dt = TIME_STEP.check(dt, what, FormatError)
    if not columns:
        raise FormatError(f"{p}: no channels besides the time column {time!r}")
    for name in require:
        if name not in columns:
            raise OptionError(f"{p}: no channel {name!r}; channels: {', '.join(columns)}")
    for name, factor in (scale or {}).items():
        if name not in columns:
            raise OptionError(
                f"--scale {name}={factor:g}: {p} has no column {name!r}; "
                f"channels: {', '.join(columns)}"
            )
        columns[name] = columns[name] * factor
        history.append(f"{name} scaled by {factor:g}")
    unit_map = {n: declared.get(n, expected.get(n, DEFAULT_UNITS.get(n, ""))) for n in columns}
    for name, factor in (scale or {}).items():
        # A scale factor converts the recorded unit (e.g. V) to the project's unit.
        unit_map[name] = expected.get(
            name, DEFAULT_UNITS.get(name, f"{unit_map[name] or '1'} x {factor:g}")
        )
    _check_magnitudes(p, columns, unit_map, where)
    fmt = "HDF5" if is_hdf5 else "CSV"
    prov = Provenance(
        str(p), sha, f"{fmt} lab run, {npts} samples at {1.0 / dt:g} Hz", tuple(history)
    )
    return Run(columns, dt, unit_map, prov, t0)


@dataclass(frozen=True)
class ColumnTable:
    """Columns of a measurement table without a time base (e.g. a static loading test).

    Attributes
    ----------
    columns : dict
        Column samples by name.
    units : dict
        Unit of each column.
    provenance : Provenance
        Source file, its SHA-256 and processing history.
    """

    columns: dict[str, np.ndarray]
    units: dict[str, str]
    provenance: Provenance

    def column(self, name: str) -> np.ndarray:
        """One column; raises :class:`OptionError` listing the columns when absent."""
        if name not in self.columns:
            raise OptionError(
                f"{self.provenance.source}: no column {name!r}; columns: {', '.join(self.columns)}"
            )
        return self.columns[name]


def read_table(
    path: str | os.PathLike[str],
    *,
    scale: Mapping[str, float] | None = None,
    min_samples: int = 3,
    require: Iterable[str] = (),
    units: Mapping[str, str] | None = None,
) -> ColumnTable:
    """Read a CSV (header row) or HDF5 table whose rows are not a time series.

    Used for the static loading test (columns ``displacement`` (in), ``force`` (kip),
    Fig. 4.10).  Missing values and too few rows are errors naming the file and line;
    ``units`` are checked as in :func:`read_run`.
    """
    p = check_input(path)
    sha = sha256_file(p)
    expected = dict(units or {})
    if p.suffix.lower() in (".h5", ".hdf5"):
        columns, declared, _ = _read_hdf5(p, "time", need_time=False)
        line_no = None
    else:
        columns, declared, line_no = _read_csv(p)
    _check_units(p, declared, expected, list(scale or {}), None)
    lengths = {a.size for a in columns.values()}
    if len(lengths) != 1:
        raise FormatError(f"{p}: columns have different lengths {sorted(lengths)}")
    for name, a in columns.items():
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            where = f"line {line_no[bad[0]]}" if line_no is not None else f"row {bad[0]}"
            what = "missing value (NaN)" if np.isnan(a[bad[0]]) else "infinite value"
            raise FormatError(f"{p}: {where}, column {name!r}: {what}")
    n = lengths.pop()
    if n < min_samples:
        raise FormatError(f"{p}: {n} rows, at least {min_samples} needed")
    for name in require:
        if name not in columns:
            raise OptionError(f"{p}: no column {name!r}; columns: {', '.join(columns)}")
    history = []
    for name, factor in (scale or {}).items():
        if name not in columns:
            raise OptionError(f"--scale {name}={factor:g}: {p} has no column {name!r}")
        columns[name] = columns[name] * factor
        history.append(f"{name} scaled by {factor:g}")
    unit_map = {nm: declared.get(nm, expected.get(nm, DEFAULT_UNITS.get(nm, ""))) for nm in columns}
    for name in scale or {}:
        unit_map[name] = expected.get(name, DEFAULT_UNITS.get(name, unit_map[name]))
    _check_magnitudes(
        p,
        columns,
        unit_map,
        lambda k: f"line {line_no[k]}" if line_no is not None else f"row {k}",
    )
    return ColumnTable(
        columns, unit_map, Provenance(str(p), sha, f"table, {n} rows", tuple(history))
    )


__all__ = ["DEFAULT_UNITS", "ColumnTable", "parse_scale", "read_run", "read_table"]
