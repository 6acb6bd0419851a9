"""The campaign file: one HDF5 file per test campaign collecting every lab step's results.

Each step of the Appendix 3 procedure (``identify/valve``, ``design/gain``, ``check``,
...) records its result here with units and provenance, so the report and a later
reader know what was found, from which data, by which command, when.

Layout (HDF5, h5py)::

    /                              attrs: format="eftcli-campaign", format_version, created_utc
    /steps/<step...>/              a step group (attr eft_step=True, current="v002")
    /steps/<step...>/v001/         one version: attrs step, version, status, note,
                                   created_utc (ISO 8601, UTC), command_line, tool_version
        result/<key>               one dataset per result value, attr ``units``
                                   (values that are not scalars or numeric arrays are stored
                                   as JSON text with attr ``encoding="json"``)
        inputs/path, inputs/sha256 the input files and their SHA-256 at the time of the run
        outputs/path, outputs/sha256  files imported by ``eft store add`` (what the step wrote)
        tables/<name>/<column>     1-D column datasets, attr ``units``

Versions are never deleted or modified: a re-run adds ``v003`` and moves the step's
``current`` pointer to it.

Interrupted writes: every write is *copy-on-write*.  The existing campaign file is
copied to a temporary file in the same directory, the new version is added to the
copy, the copy is flushed to disk, and ``os.replace`` switches it into place - an
atomic rename on POSIX.  We chose this over writing in place and updating a
"current" pointer last because HDF5 (without SWMR) has no journal: a process killed
while HDF5 rewrites its metadata can corrupt the *whole* file, including earlier
versions, not just the new group.  With copy-on-write an interruption at any point
leaves either the old file or the new one, never a damaged one.  Campaign files are
small (results and short tables), so the copy costs milliseconds.  Concurrent
writers (``make -j``) are serialised with an advisory lock on ``<file>.lock``.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import re
import shutil
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._version import __version__
from .errors import FormatError, InputFileError, MissingKeyError, OptionError
from .fileio import atomic_path, check_input, sha256_file

FORMAT = "eftcli-campaign"
FORMAT_VERSION = 1
STATUSES = ("ok", "failed", "missing")
_VERSION_RE = re.compile(r"^v(\d{3,})$")
_STEP_RE = re.compile(r"^[A-Za-z0-9_.-]+(/[A-Za-z0-9_.-]+)*$")


# -- result objects --------------------------------------------------------------------
@dataclass(frozen=True)
class InputRecord:
    """A file a step read (or wrote), with its SHA-256 at the time of the run."""

    path: str
    sha256: str

    def to_dict(self) -> dict[str, str]:
        return {"path": self.path, "sha256": self.sha256}


@dataclass(frozen=True)
class StaleInput:
    """An input whose file changed (or vanished) since the step ran.

    Attributes
    ----------
    path : str
        The input as recorded.
    recorded : str
        SHA-256 when the step ran.
    current : str
        SHA-256 now, or ``"missing"`` when the file no longer exists.
    """

    path: str
    recorded: str
    current: str

    def to_dict(self) -> dict[str, str]:
        return {"path": self.path, "recorded": self.recorded, "current": self.current}


@dataclass(frozen=True)
class Version:
    """One recorded version of a step.

    Attributes
    ----------
    step : str
        Step name, e.g. ``"identify/valve"``.
    version : int
        1, 2, ... in the order recorded.
    path : str
        HDF5 path of the version group, e.g. ``"/steps/identify/valve/v001"``.
    status : str
        ``"ok"``, ``"failed"`` (the step ran and failed, e.g. a capacity check) or
        ``"missing"`` (the step's command was not available).
    note : str
        Free text (why a step is missing or failed).
    created_utc : str
        ISO 8601 time of recording, UTC.
    command_line : str
        Command that produced the result.
    tool_version : str
        ``eftcli.__version__`` of the recording tool.
    current : bool
        True for the step's current (latest) version.
    result : dict
        Result values (JSON-able).
    units : dict
        Unit of each result key and table column (``"table.column"`` keys for columns).
    inputs, outputs : tuple of InputRecord
        Files read / files imported, with SHA-256.
    tables : dict
        ``{table: {column: numpy.ndarray}}``.
    """

    step: str
    version: int
    path: str
    status: str
    note: str
    created_utc: str
    command_line: str
    tool_version: str
    current: bool
    result: dict[str, Any] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    inputs: tuple[InputRecord, ...] = ()
    outputs: tuple[InputRecord, ...] = ()
    tables: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    workdir: str = ""

    def resolve(self, path: str, base: str | os.PathLike[str] | None = None) -> Path:
        """Where a recorded file is now: absolute as recorded, else relative to ``base``,
        or to the directory the recording command ran in (``workdir``), or to ``.``."""
        p = Path(path)
        if p.is_absolute():
            return p
        if base is not None:
            return Path(base) / p
        return Path(self.workdir) / p if self.workdir else p

    def to_dict(self, with_tables: bool = False) -> dict[str, Any]:
        d: dict[str, Any] = {
            "step": self.step,
            "version": self.version,
            "path": self.path,
            "status": self.status,
            "note": self.note,
            "created_utc": self.created_utc,
            "command_line": self.command_line,
            "tool_version": self.tool_version,
            "current": self.current,
            "result": self.result,
            "units": self.units,
            "inputs": [i.to_dict() for i in self.inputs],
            "outputs": [o.to_dict() for o in self.outputs],
            "tables": {
                name: ({c: v.tolist() for c, v in cols.items()} if with_tables else list(cols))
                for name, cols in self.tables.items()
            },
        }
        return d

    def stale_inputs(self, base: str | os.PathLike[str] | None = None) -> list[StaleInput]:
        """Inputs whose file now has a different SHA-256 (or is gone).

        Relative paths are resolved by :meth:`resolve` (``base``, else the directory
        the recording command ran in).
        """
        stale = []
        for rec in self.inputs:
            p = self.resolve(rec.path, base)
            current = sha256_file(p) if p.is_file() else "missing"
            if current != rec.sha256:
                stale.append(StaleInput(rec.path, rec.sha256, current))
        return stale


@dataclass(frozen=True)
class Table:
    """One table of a version: named 1-D columns of equal length, with units."""

    path: str
    columns: dict[str, np.ndarray]
    units: dict[str, str]

    @property
    def nrows(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0


# -- helpers ---------------------------------------------------------------------------
def utc_now() -> str:
    """Current UTC time as ISO 8601 with seconds, e.g. ``2026-12-13T11:50:02Z``."""
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def _check_step(step: str) -> str:
    if not _STEP_RE.match(step) or any(_VERSION_RE.match(p) for p in step.split("/")):
        raise OptionError(
            f"step name {step!r}: use letters, digits, '_', '-', '.' separated by '/' "
            "(e.g. identify/valve), no part like v001"
        )
    if step.split("/")[-1] in ("result", "inputs", "outputs", "tables"):
        raise OptionError(f"step name {step!r}: its last part is a reserved word")
    return step


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")


def _numeric_array(value: Any) -> np.ndarray | None:
    """``value`` as a float/int/bool array when it is a rectangular numeric list, else None."""
    if isinstance(value, np.ndarray):
        return value if value.dtype.kind in "biuf" else None
    if not isinstance(value, (list, tuple)) or not value:
        return None
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError):
        return None
    return arr if arr.dtype.kind in "biuf" else None


def _write_value(group: Any, key: str, value: Any, unit: str | None) -> None:
    import h5py

    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool | int | float) and not isinstance(value, complex):
        ds = group.create_dataset(key, data=value)
    elif isinstance(value, str):
        ds = group.create_dataset(key, data=value, dtype=h5py.string_dtype())
    elif (arr := _numeric_array(value)) is not None:
        ds = group.create_dataset(key, data=arr)
    else:
        text = json.dumps(value, default=_json_default, allow_nan=True)
        ds = group.create_dataset(key, data=text, dtype=h5py.string_dtype())
        ds.attrs["encoding"] = "json"
    if unit:
        ds.attrs["units"] = unit


def _read_value(ds: Any) -> Any:
    if ds.attrs.get("encoding") == "json":
        return json.loads(ds.asstr()[()])
    if ds.dtype.kind in ("O", "S", "U"):
        return ds.asstr()[()] if ds.shape == () else [str(v) for v in ds.asstr()[()]]
    data = ds[()]
    return data.item() if ds.shape == () else data.tolist()


def _write_files(parent: Any, name: str, records: Iterable[InputRecord]) -> None:
    import h5py

    records = list(records)
    g = parent.create_group(name)
    g.create_dataset("path", data=[r.path for r in records], dtype=h5py.string_dtype())
    g.create_dataset("sha256", data=[r.sha256 for r in records], dtype=h5py.string_dtype())


def _read_files(parent: Any, name: str) -> tuple[InputRecord, ...]:
    if name not in parent:
        return ()
    g = parent[name]
    paths = [str(v) for v in g["path"].asstr()[()]]
    shas = [str(v) for v in g["sha256"].asstr()[()]]
    return tuple(InputRecord(p, s) for p, s in zip(paths, shas, strict=True))


def _column_array(name: str, column: str, values: Any) -> np.ndarray:
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise OptionError(f"table {name!r} column {column!r} must be 1-D, got shape {arr.shape}")
    if arr.dtype.kind in "OSU":
        arr = np.asarray([str(v) for v in arr], dtype=object)
    return arr


@contextlib.contextmanager
def _locked(store: Path) -> Iterator[None]:
    import fcntl

    with open(store.with_name(store.name + ".lock"), "a") as lock:
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock.fileno(), fcntl.LOCK_UN)


def _open_read(store: str | os.PathLike[str]):  # -> h5py.File
    import h5py

    p = check_input(store)
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        raise FormatError(f"{p}: not an HDF5 campaign file ({exc})") from None
    if f.attrs.get("format") != FORMAT:
        f.close()
        raise FormatError(f"{p}: not an eftcli campaign file (no format={FORMAT!r} attribute)")
    return f


# -- writing ---------------------------------------------------------------------------
def record_result(
    store: str | os.PathLike[str],
    step: str,
    result: Mapping[str, Any],
    *,
    units: Mapping[str, str] | None = None,
    inputs: Iterable[str | os.PathLike[str]] = (),
    command_line: str = "",
    tables: Mapping[str, Mapping[str, Any]] | None = None,
    outputs: Iterable[str | os.PathLike[str]] = (),
    status: str = "ok",
    note: str = "",
) -> str:
    """Record a step's result as a new version in the campaign file (contract D).

    Parameters
    ----------
    store : path-like
        Campaign HDF5 file; created when missing.
    step : str
        Step name, e.g. ``"identify/valve"`` (parts separated by ``/``).
    result : mapping
        JSON-able values (scalars, lists, strings, nested dicts).
    units : mapping, optional
        Unit of each result key, e.g. ``{"delay": "s"}``; table columns as
        ``"table.column"`` (or the bare column name).
    inputs : iterable of path-like
        Files the step read; their SHA-256 is recorded (each must exist).
    command_line : str
        Command that produced the result (provenance).
    tables : mapping, optional
        ``{name: {column: 1-D array}}``, columns of equal length.
    outputs : iterable of path-like
        Files the step wrote (recorded with their SHA-256, e.g. by ``eft store add``).
    status : str
        ``"ok"``, ``"failed"`` or ``"missing"``.
    note : str
        Free text, e.g. why the step is missing.

    Returns
    -------
    str
        HDF5 path of the new version, e.g. ``"/steps/identify/valve/v002"``.

    Raises
    ------
    OptionError
        Bad step name, status, or a table with unequal or non-1-D columns.
    InputFileError
        An input or output file is missing, or the store's directory does not exist.
    FormatError
        ``store`` exists but is not a campaign file.
    """
    import h5py

    _check_step(step)
    if status not in STATUSES:
        raise OptionError(f"status {status!r}: use one of {', '.join(STATUSES)}")
    units = dict(units or {})
    in_recs = [InputRecord(str(p), sha256_file(p)) for p in inputs]
    out_recs = [InputRecord(str(p), sha256_file(p)) for p in outputs]
    tabs: dict[str, dict[str, np.ndarray]] = {}
    for name, cols in (tables or {}).items():
        if not re.match(r"^[A-Za-z0-9_.-]+$", name):
            raise OptionError(f"table name {name!r}: use letters, digits, '_', '-', '.'")
        arrays = {c: _column_array(name, c, v) for c, v in cols.items()}
        lengths = {a.size for a in arrays.values()}
        if len(lengths) > 1:
            raise OptionError(f"table {name!r}: columns have different lengths {sorted(lengths)}")
        tabs[name] = arrays
    json.dumps(dict(result), default=_json_default)  # JSON-able check before touching the file

    dest = Path(store)
    if not dest.parent.is_dir() and str(dest.parent):
        raise InputFileError(f"{dest}: directory {dest.parent} does not exist")
    # Copy-on-write: the new version is added to a copy, which replaces the file only when
    # complete (fileio.atomic_path); an interrupted write leaves the old file untouched.
    with _locked(dest), atomic_path(dest, overwrite=True) as tmp:
        if dest.exists():
            _open_read(dest).close()  # refuse to extend a file that is not ours
            shutil.copyfile(dest, tmp)
            mode = "r+"
        else:
            mode = "w"
        with h5py.File(tmp, mode, track_order=True) as f:
            if mode == "w":
                f.attrs["format"] = FORMAT
                f.attrs["format_version"] = FORMAT_VERSION
                f.attrs["created_utc"] = utc_now()
                f.attrs["tool_version"] = __version__
            sg = f.require_group("steps/" + step)
            sg.attrs["eft_step"] = True
            numbers = [int(m.group(1)) for k in sg if (m := _VERSION_RE.match(k))]
            number = max(numbers, default=0) + 1
            vname = f"v{number:03d}"
            vg = sg.create_group(vname, track_order=True)
            vg.attrs.update(
                {
                    "step": step,
                    "version": number,
                    "status": status,
                    "note": note,
                    "created_utc": utc_now(),
                    "command_line": command_line,
                    "tool_version": __version__,
                    # Relative input paths are resolved against this directory later.
                    "workdir": os.getcwd(),
                }
            )
            rg = vg.create_group("result", track_order=True)
            for key, value in result.items():
                _write_value(rg, str(key), value, units.get(str(key)))
            _write_files(vg, "inputs", in_recs)
            _write_files(vg, "outputs", out_recs)
            tg = vg.create_group("tables", track_order=True)
            for name, cols in tabs.items():
                g = tg.create_group(name, track_order=True)
                for col, arr in cols.items():
                    if arr.dtype == object:
                        ds = g.create_dataset(col, data=arr, dtype=h5py.string_dtype())
                    else:
                        ds = g.create_dataset(col, data=arr)
                    unit = units.get(f"{name}.{col}", units.get(col))
                    if unit:
                        ds.attrs["units"] = unit
            sg.attrs["current"] = vname  # the pointer moves last
            path = vg.name
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
    return str(path)


# -- reading ---------------------------------------------------------------------------
def _step_groups(f: Any) -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    if "steps" not in f:
        return out

    def visit(name: str, obj: Any) -> None:
        if hasattr(obj, "attrs") and obj.attrs.get("eft_step", False):
            out.append((name, obj))

    f["steps"].visititems(visit)
    return out


def _read_version(sg: Any, vname: str, step: str, full: bool) -> Version:
    vg = sg[vname]
    a = vg.attrs
    result: dict[str, Any] = {}
    units: dict[str, str] = {}
    tables: dict[str, dict[str, np.ndarray]] = {}
    if full:
        for key, ds in vg["result"].items():
            result[key] = _read_value(ds)
            if "units" in ds.attrs:
                units[key] = str(ds.attrs["units"])
        for name, g in vg["tables"].items():
            cols = {}
            for col, ds in g.items():
                cols[col] = (
                    np.asarray(ds.asstr()[()], dtype=object)
                    if ds.dtype.kind in ("O", "S")
                    else ds[()]
                )
                if "units" in ds.attrs:
                    units[f"{name}.{col}"] = str(ds.attrs["units"])
            tables[name] = cols
    else:
        tables = {name: {} for name in vg["tables"]}
    return Version(
        step=step,
        version=int(a["version"]),
        path=vg.name,
        status=str(a["status"]),
        note=str(a["note"]),
        created_utc=str(a["created_utc"]),
        command_line=str(a["command_line"]),
        tool_version=str(a["tool_version"]),
        current=sg.attrs.get("current") == vname,
        result=result,
        units=units,
        inputs=_read_files(vg, "inputs"),
        outputs=_read_files(vg, "outputs"),
        tables=tables,
        workdir=str(a.get("workdir", "")),
    )


def list_versions(store: str | os.PathLike[str], full: bool = False) -> list[Version]:
    """Every version of every step, by step then version (``full`` also reads values)."""
    with _open_read(store) as f:
        out = []
        for name, sg in _step_groups(f):
            vnames = sorted(k for k in sg if _VERSION_RE.match(k))
            out.extend(_read_version(sg, v, name, full) for v in vnames)
    return out


def current_versions(store: str | os.PathLike[str]) -> dict[str, Version]:
    """The current version of each step, with its values and tables: ``{step: Version}``."""
    with _open_read(store) as f:
        return {
            name: _read_version(sg, str(sg.attrs["current"]), name, True)
            for name, sg in _step_groups(f)
            if "current" in sg.attrs
        }


def _resolve(f: Any, path: str) -> tuple[Any, str, str, list[str]]:
    """Split ``path`` into (step group, step name, version name, remaining parts)."""
    parts = [p for p in path.strip("/").split("/") if p]
    if parts and parts[0] == "steps":
        parts = parts[1:]
    node = f.get("steps")
    if node is None:
        raise MissingKeyError(f"{f.filename}: the campaign file has no steps yet")
    step_parts: list[str] = []
    while parts:
        if node.attrs.get("eft_step", False):
            break
        nxt = parts.pop(0)
        if nxt not in node:
            raise MissingKeyError(f"{f.filename}: no step {'/'.join([*step_parts, nxt])!r}")
        node = node[nxt]
        step_parts.append(nxt)
    if not node.attrs.get("eft_step", False):
        raise MissingKeyError(
            f"{f.filename}: {path!r} is not a step; steps: "
            + ", ".join(n for n, _ in _step_groups(f))
        )
    if parts and _VERSION_RE.match(parts[0]):
        vname = parts.pop(0)
        if vname not in node:
            raise MissingKeyError(f"{f.filename}: step {'/'.join(step_parts)!r} has no {vname}")
    else:
        vname = str(node.attrs["current"])
    return node, "/".join(step_parts), vname, parts


def read_version(store: str | os.PathLike[str], path: str) -> Version:
    """Read one version: ``"identify/valve"`` (current) or ``"identify/valve/v001"``."""
    with _open_read(store) as f:
        sg, step, vname, rest = _resolve(f, path)
        if rest:
            raise MissingKeyError(
                f"{f.filename}: {path!r}: unexpected {'/'.join(rest)!r} after the version"
            )
        return _read_version(sg, vname, step, True)


def read_table(store: str | os.PathLike[str], path: str) -> Table:
    """Read a table: ``"<step>[/vNNN][/tables]/<name>"``; a version with one table may omit the name."""
    with _open_read(store) as f:
        sg, step, vname, rest = _resolve(f, path)
        version = _read_version(sg, vname, step, True)
    if rest and rest[0] == "tables":
        rest = rest[1:]
    if not rest:
        if len(version.tables) != 1:
            raise MissingKeyError(
                f"{store}: {version.path} has {len(version.tables)} tables; name one of: "
                + (", ".join(version.tables) or "(none)")
            )
        rest = [next(iter(version.tables))]
    name = rest[0]
    if len(rest) > 1 or name not in version.tables:
        raise MissingKeyError(
            f"{store}: {version.path} has no table {'/'.join(rest)!r}; tables: "
            + (", ".join(version.tables) or "(none)")
        )
    cols = version.tables[name]
    units = {c: version.units[f"{name}.{c}"] for c in cols if f"{name}.{c}" in version.units}
    return Table(f"{version.path}/tables/{name}", cols, units)


def export_table(
    store: str | os.PathLike[str], path: str, out: str | os.PathLike[str], overwrite: bool = False
) -> Table:
    """Write a table of the campaign file to CSV.

    The header row holds the bare column names so that every CSV reader (and every
    ``eft`` command) reads the file back; the units are returned in the :class:`Table`
    (``eft store export`` prints them).  NaN is written as an empty field, booleans as
    ``true``/``false``, floats with full precision.
    """
    import csv
    import io

    from .fileio import check_output, write_text

    check_output(out, overwrite)
    table = read_table(store, path)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(table.columns)
    w.writerow(names)
    for i in range(table.nrows):
        row = []
        for n in names:
            v = table.columns[n][i]
            if isinstance(v, np.bool_ | bool):
                row.append("true" if v else "false")
            elif isinstance(v, float | np.floating):
                row.append("" if math.isnan(v) else repr(float(v)))
            else:
                row.append(str(v.item() if isinstance(v, np.generic) else v))
        w.writerow(row)
    write_text(out, buf.getvalue(), overwrite)
    return table


__all__ = [
    "InputRecord",
    "StaleInput",
    "Table",
    "Version",
    "current_versions",
    "export_table",
    "list_versions",
    "read_table",
    "read_version",
    "record_result",
]
