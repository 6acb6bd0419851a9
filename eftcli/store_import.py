"""Import the files other ``eft`` commands write into the campaign file (``eft store add``).

Commands that do not record themselves (``eft make-command``, ``eft make-sweep``, and in a
pipeline ``eft export ...`` and ``eft simulate``: see the ``Import`` steps of
:mod:`eftcli.pipeline.registry`) write JSON, CSV, HDF5 or text files; :func:`import_files`
turns those into one new version of a step of the campaign file (:mod:`eftcli.store`).
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import FormatError, OptionError
from .fileio import check_input, read_json
from .store import record_result


def _read_csv_table(path: Path) -> dict[str, np.ndarray]:
    import pandas as pd

    try:
        df = pd.read_csv(path, comment="#", encoding="utf-8-sig")
    except (ValueError, OverflowError, UnicodeDecodeError, pd.errors.ParserError) as exc:
        text = str(exc).strip().splitlines()[0][:120] if str(exc).strip() else type(exc).__name__
        raise FormatError(f"{path}: not a readable CSV table ({text})") from None
    cols: dict[str, np.ndarray] = {}
    for c in df.columns:
        s = df[c]
        if s.dtype == object:
            low = s.dropna().astype(str).str.strip().str.lower()
            if len(low) and low.isin(["true", "false"]).all() and not s.isna().any():
                cols[str(c)] = low.eq("true").to_numpy()
                continue
            cols[str(c)] = np.asarray(["" if pd.isna(v) else str(v) for v in s], dtype=object)
        else:
            cols[str(c)] = s.to_numpy()
    return cols


def _h5_attr(value: Any) -> Any:
    """A root attribute of an imported HDF5 file as a JSON-able value (JSON text decoded)."""
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    if isinstance(value, str):
        try:
            return json.loads(value) if value[:1] in "{[" else value
        except (ValueError, RecursionError):  # not JSON after all: kept as text
            return value
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value.item() if isinstance(value, np.generic) else value


def _h5_table(path: Path) -> tuple[dict[str, np.ndarray], dict[str, str], dict[str, Any]]:
    """The top-level 1-D numeric datasets and root attributes (in the bounded child)."""
    import h5py

    cols: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise FormatError(f"{path}: not a readable HDF5 file ({exc})") from None
    with f:
        attrs = {str(k): _h5_attr(v) for k, v in f.attrs.items()}
        for name in f:
            if not isinstance(f.get(name, getlink=True), h5py.HardLink):
                continue
            ds = f[name]
            if isinstance(ds, h5py.Dataset) and ds.ndim == 1 and ds.dtype.kind in "biuf":
                if ds.dtype.names is None:
                    cols[name] = ds[()]
                    u = ds.attrs.get("units", ds.attrs.get("unit"))
                    if u is not None:
                        units[name] = (
                            u.decode("utf-8", "replace") if isinstance(u, bytes) else str(u)
                        )
    return cols, units, attrs


def _read_h5_table(path: Path) -> tuple[dict[str, np.ndarray], dict[str, str], dict[str, Any]]:
    from .bounded import bounded_call, read_timeout

    cols, units, attrs = bounded_call(
        _h5_table, path, timeout=read_timeout(path.stat().st_size), what=str(path)
    )
    if not cols:
        raise FormatError(f"{path}: no 1-D numeric datasets at the top level")
    lengths = {v.size for v in cols.values()}
    if len(lengths) > 1:
        n = max(lengths, key=lambda k: sum(v.size == k for v in cols.values()))
        cols = {k: v for k, v in cols.items() if v.size == n}
    return cols, units, attrs


_TEXT_SUFFIXES = (".txt", ".log", ".cmd", ".dat", ".h")
_MAX_TEXT_BYTES = 200_000


def _import_text(
    path: Path, result: dict[str, Any], units: dict[str, str], tables: dict[str, dict[str, Any]]
) -> None:
    """A command file becomes a summary and a ``command`` table; other text, a text value."""
    from .errors import EftError
    from .force_commands import read_command

    try:
        trace = read_command(path)
    except EftError:
        if path.stat().st_size <= _MAX_TEXT_BYTES:
            result[f"{_table_name(path)}_text"] = path.read_text(encoding="utf-8", errors="replace")
        return
    peak, t_peak = trace.peak()
    result.update(
        {
            "npts": trace.npts,
            "dt": trace.dt,
            "duration": trace.duration,
            "peak_force": peak,
            "peak_time": t_peak,
            "rms_force": trace.rms(),
            "command_note": trace.provenance.description,
        }
    )
    units.update(
        {
            "dt": "s",
            "duration": "s",
            "peak_force": "kip",
            "peak_time": "s",
            "rms_force": "kip",
            "command.time": "s",
            "command.force": "kip",
        }
    )
    tables["command"] = {"time": trace.times(), "force": np.asarray(trace.samples)}


def _table_name(path: Path) -> str:
    """A campaign table name from a file name: letters, digits, '_', '-', '.' (not dots only)."""
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", path.stem)[:100]
    return name if name.strip(".") else "table"


def import_files(
    store: str | os.PathLike[str],
    step: str,
    files: Iterable[str | os.PathLike[str]],
    *,
    inputs: Iterable[str | os.PathLike[str]] = (),
    units: Mapping[str, str] | None = None,
    command_line: str = "",
    status: str = "ok",
    note: str = "",
    values: Mapping[str, Any] | None = None,
    max_rows: int | None = None,
) -> str:
    """Record files written by a command without ``--store`` as a new version of ``step``.

    * ``.json``: an object whose members become result values (a ``"units"`` member,
      ``{key: unit}``, supplies units; lists of objects become JSON text values);
    * ``.csv``: a table named after the file stem (``true``/``false`` columns as bool);
    * ``.h5``/``.hdf5``: the top-level 1-D numeric datasets as a table named after the
      stem, with their ``units`` attributes; the root attributes as result values (JSON
      text decoded; the members of a ``summary`` object become top-level values; an
      attribute ``<key>_units`` gives the unit of ``<key>``);
    * ``.toml``: a system file: every given and derived value with its unit
      (:meth:`eftcli.config.SystemConfig.summary`);
    * a command file (Appendix 5 format, ``.txt``): its summary (N, dt, duration, peak,
      RMS, note) and a table ``command`` with columns ``time`` (s) and ``force`` (kip);
    * another text file (``.txt``, ``.log``, ``.h``, up to 200 kB): its text as the value
      ``<stem>_text`` (e.g. a command's printed summary);
    * anything else (``.c``, ``.png``): recorded as an output by SHA-256 only.

    ``max_rows`` keeps every k-th row of longer tables (k recorded as
    ``<table>_decimation``), to keep the campaign file small.

    Imported files are recorded as the version's *outputs*; ``inputs`` are what the
    step read (their SHA-256 lets the report flag stale steps).

    Returns
    -------
    str
        HDF5 path of the new version.
    """
    from .config import load_system

    result: dict[str, Any] = {}
    all_units: dict[str, str] = {}
    tables: dict[str, dict[str, Any]] = {}
    files = [Path(p) for p in files]
    for p in files:
        check_input(p)
        ext = p.suffix.lower()
        if ext == ".json":
            obj = read_json(p)
            if not isinstance(obj, dict):
                raise FormatError(f"{p}: the JSON must be an object {{key: value}}")
            u = obj.pop("units", None)
            if isinstance(u, dict):
                all_units.update({str(k): str(v) for k, v in u.items() if isinstance(v, str)})
            result.update(obj)
        elif ext == ".csv":
            tables[_table_name(p)] = _read_csv_table(p)
        elif ext in (".h5", ".hdf5"):
            cols, u, attrs = _read_h5_table(p)
            tables[_table_name(p)] = cols
            summary = attrs.pop("summary", None)
            if isinstance(summary, dict):  # e.g. `eft simulate`'s summary: top-level values
                result.update(summary)
            result.update(attrs)
            all_units.update({f"{_table_name(p)}.{k}": v for k, v in u.items()})
            # A root attribute <key>_units (e.g. dt_units = "s") is the unit of <key>.
            all_units.update(
                {
                    k[: -len("_units")]: v
                    for k, v in attrs.items()
                    if k.endswith("_units") and isinstance(v, str) and k[: -len("_units")] in attrs
                }
            )
        elif ext == ".toml":
            rec = load_system(p).record().to_record()
            result.update(rec.result)
            all_units.update(rec.units)
        elif ext in _TEXT_SUFFIXES:
            _import_text(p, result, all_units, tables)
    if values:
        result.update(values)
    all_units.update(units or {})
    if max_rows is not None:
        if max_rows < 2:
            raise OptionError(f"--max-rows {max_rows}: must be at least 2")
        for name, cols in tables.items():
            n = len(next(iter(cols.values()))) if cols else 0
            if n > max_rows:
                stride = math.ceil(n / max_rows)
                tables[name] = {c: np.asarray(a)[::stride] for c, a in cols.items()}
                result[f"{name}_decimation"] = stride
                result[f"{name}_rows_in_file"] = n
    return record_result(
        store,
        step,
        result,
        units=all_units,
        inputs=inputs,
        command_line=command_line,
        tables=tables,
        outputs=files,
        status=status,
        note=note,
    )


__all__ = ["import_files"]
