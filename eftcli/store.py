"""The campaign file: one HDF5 file per test campaign collecting every lab step's results.

Each step of the Appendix 3 procedure (``identify/valve``, ``design/gain``, ``check``,
...) records its result here with units and provenance, so the report and a later
reader know what was found, from which data, by which command, when.

Layout (HDF5, h5py)::

    bytes 0-511                    the checksum block (HDF5 "user block", see below)
    /                              attrs: format="eftcli-campaign", format_version, created_utc
    /steps/<step...>/              a step group (attr eft_step=True, current="v002")
    /steps/<step...>/v001/         one version: attrs step, version, status, note,
                                   created_utc (ISO 8601, UTC), command_line, tool_version,
                                   workdir, sequence (1, 2, ... across all steps: the order
                                   of recording), content_sha256 (of everything in the group)
        result/<key>               one dataset per result value, attr ``units``
                                   (values that are not scalars or numeric arrays are stored
                                   as JSON text with attr ``encoding="json"``)
        inputs/path, inputs/sha256 the input files and their SHA-256 at the time of the run
        outputs/path, outputs/sha256  files imported by ``eft store add`` (what the step wrote)
        tables/<name>/<column>     1-D column datasets, attr ``units``

Versions are never deleted or modified: a re-run adds ``v003`` and moves the step's
``current`` pointer to it.

Names.  Step names are parts of letters, digits, ``_``, ``-`` and ``.`` separated by
``/`` (no part of dots only, none like ``v001``); table names are one such part.  A
result key or column name that HDF5 would read as a path (``a/b``, ``.``) or that holds
``%`` or NUL is stored under an escaped name (``a%2Fb``) with the key itself in the
dataset's ``key_json`` attribute (JSON text), so every key reads back as it was given.

Values.  Numbers are stored as what they are (64-bit integers, doubles, booleans) or
refused: an integer beyond 64 bits, NaN or infinity in a result value is an error naming
the key (a table column may hold NaN: the empty cell of a control point a run does not
cover), so nothing non-finite reaches the file.

Interrupted writes: every write is *copy-on-write*.  The existing campaign file is
copied to a temporary file ``.<name>.eft-store-XXXX.tmp`` in the same directory, the new
version is added to the copy, the copy is sealed (checksum) and flushed to disk, and
``os.replace`` switches it into place - an atomic rename on POSIX.  We chose this over
writing in place and updating a "current" pointer last because HDF5 (without SWMR) has no
journal: a process killed while HDF5 rewrites its metadata can corrupt the *whole* file,
including earlier versions, not just the new group.  With copy-on-write an interruption at
any point leaves either the old file or the new one, never a damaged one; the temporary
copy a killed writer leaves behind is removed by the next write.  Concurrent writers
(``make -j``) are serialised with an advisory lock on ``<file>.lock``, created only once the
write is known to be possible.  A campaign file reached through a symbolic link is written
through it: the link's target gets the version (and its lock).

Damaged files.  The first 512 bytes (an HDF5 user block, which the library skips) hold
the SHA-256 of the rest of the file, written with every version.  A reader checks it
before the HDF5 library sees a byte, and parses the checked bytes themselves: a file
changed by anything but eftcli - one byte inserted, a truncated copy, a disk error - is
refused at once (the library can loop for ever on such a file) with the error
``damaged campaign file ...: last good version <step>/vNNN``, found by a scan of the file
in a child process with a time limit (:mod:`eftcli.bounded`).  ``eft store check`` runs
that scan and verifies each version's own ``content_sha256``; ``eft store repair`` copies
every readable version to a new file.  Files of the first format (without the checksum) are
read by the same bounded scan and rebuilt, sealed, in memory; they gain the checksum on disk
with their next version.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import hashlib
import io
import json
import math
import os
import re
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import quote as _url_quote

import numpy as np

from ._version import __version__
from .errors import EftError, FormatError, InputFileError, MissingKeyError, OptionError, quoted
from .fileio import atomic_path, check_input, sha256_file, temp_prefix

FORMAT = "eftcli-campaign"
#: 1: the first layout; 2: with the checksum block and each version's content_sha256.
FORMAT_VERSION = 2
STATUSES = ("ok", "failed", "missing")
_VERSION_RE = re.compile(r"^v(\d{3,})$")
_PART_RE = re.compile(r"^[A-Za-z0-9_.-]+$")
#: Longest step, table, key or column name, characters.
MAX_NAME_CHARS = 200
#: Longest note, characters (a command line longer than this is stored cut, marked "...").
MAX_TEXT_CHARS = 10_000
#: Tag of the temporary copies a write makes (``.<name>.eft-store-XXXX.tmp``).
TEMP_TAG = "eft-store-"
_RESERVED = ("result", "inputs", "outputs", "tables")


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
        SHA-256 now, ``"missing"`` when the file no longer exists, or ``"unreadable"``.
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
            try:
                current = sha256_file(p) if p.is_file() else "missing"
            except (EftError, OSError):  # e.g. no longer readable
                current = "unreadable"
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


# -- names -----------------------------------------------------------------------------
def utc_now() -> str:
    """Current UTC time as ISO 8601 with seconds, e.g. ``2026-12-13T11:50:02Z``."""
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def _good_part(part: str) -> bool:
    return bool(_PART_RE.match(part)) and part.strip(".") != ""


def _check_step(step: str) -> str:
    parts = step.split("/")
    if (
        not isinstance(step, str)
        or len(step) > MAX_NAME_CHARS
        or not all(_good_part(p) for p in parts)
        or any(_VERSION_RE.match(p) for p in parts)
    ):
        raise OptionError(
            f"step name {quoted(step, 60)}: use letters, digits, '_', '-', '.' separated by '/' "
            f"(e.g. identify/valve; at most {MAX_NAME_CHARS} characters), no part like v001 "
            "or of dots only"
        )
    if parts[-1] in _RESERVED:
        raise OptionError(f"step name {step!r}: its last part is a reserved word")
    return step


def _check_table_name(name: str) -> str:
    if not (isinstance(name, str) and len(name) <= MAX_NAME_CHARS and _good_part(name)):
        raise OptionError(
            f"table name {quoted(name, 60)}: use letters, digits, '_', '-', '.' "
            f"(not dots only; at most {MAX_NAME_CHARS} characters)"
        )
    return name


def _h5_name(key: str, what: str) -> str:
    """The HDF5 link name of a result key or column: ``key`` itself when HDF5 reads it as a
    plain name, else an escaped form (the key is then kept in the ``key`` attribute)."""
    if not isinstance(key, str) or len(key) > MAX_NAME_CHARS:
        raise OptionError(f"{what} {quoted(key, 60)}: at most {MAX_NAME_CHARS} characters")
    if key and key != "." and not any(c in key for c in "/%\0") and _encodable(key):
        return key
    return _url_quote(key, safe="", errors="backslashreplace").replace(".", "%2E") or "%"


def _key_of(name: str, obj: Any) -> str:
    key = obj.attrs.get("key_json")
    return name if key is None else str(json.loads(key))


def _encodable(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def _safe_text(text: str) -> str:
    """Text HDF5 can store: UTF-8-encodable (a non-UTF-8 file name keeps its bytes as
    ``\\xNN``), without NUL."""
    if not _encodable(text):
        text = text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    return text.replace("\0", "\\0")


# -- values ----------------------------------------------------------------------------
_INT64 = (-(2**63), 2**63 - 1)


def _check_number(value: Any, where: str) -> None:
    """Refuse, recursively, integers beyond 64 bits and NaN or infinite floats."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return
    if isinstance(value, int):
        if not _INT64[0] <= value <= _INT64[1]:
            raise OptionError(
                f"{where}: the integer {quoted(value, 40)} does not fit the campaign file's "
                "64-bit integers"
            )
    elif isinstance(value, float):
        if not math.isfinite(value):
            raise OptionError(f"{where}: {value!r} is not a finite number (refused)")
    elif isinstance(value, np.generic | np.ndarray):
        a = np.asarray(value)
        if a.dtype.kind in "fc" and not bool(np.all(np.isfinite(a))):
            raise OptionError(f"{where}: NaN or infinity (refused)")
        if a.dtype.kind == "O":
            for i, v in enumerate(a.ravel().tolist()):
                _check_number(v, f"{where}[{i}]")
    elif isinstance(value, Mapping):
        for k, v in value.items():
            _check_number(v, f"{where}.{k}")
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            _check_number(v, f"{where}[{i}]")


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
    if not isinstance(value, list | tuple) or not value:
        return None
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError, OverflowError):
        return None
    return arr if arr.dtype.kind in "biuf" else None


def _as_json(value: Any, where: str) -> str:
    try:
        return json.dumps(value, default=_json_default, allow_nan=False)
    except (TypeError, ValueError, RecursionError) as exc:
        raise OptionError(f"{where}: not storable ({str(exc)[:80]})") from None


def _check_result(result: Mapping[str, Any]) -> None:
    """Everything :func:`_write_value` will write, checked before the file is touched."""
    names: dict[str, str] = {}
    for key, value in result.items():
        where = f"result value {quoted(key, 60)}"
        name = _h5_name(str(key), "result key")
        if name in names:
            raise OptionError(f"{where}: given twice")
        names[name] = str(key)
        _check_number(value, where)
        if not isinstance(value, bool | int | float | str | np.generic) and (
            _numeric_array(value) is None
        ):
            _as_json(value, where)


def _write_value(group: Any, key: str, value: Any, unit: str | None) -> None:
    import h5py

    name = _h5_name(key, "result key")
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool | int | float):
        ds = group.create_dataset(name, data=value)
    elif isinstance(value, str) and "\0" not in value and _encodable(value):
        ds = group.create_dataset(name, data=value, dtype=h5py.string_dtype())
    elif (arr := _numeric_array(value)) is not None:
        ds = group.create_dataset(name, data=arr)
    else:
        ds = group.create_dataset(name, data=_as_json(value, key), dtype=h5py.string_dtype())
        ds.attrs["encoding"] = "json"
    if name != key:
        ds.attrs["key_json"] = json.dumps(key)  # ASCII: any key, NUL included, reads back
    if unit:
        ds.attrs["units"] = _safe_text(unit)


def _read_value(ds: Any) -> Any:
    if not hasattr(ds, "dtype"):
        raise FormatError(f"{ds.name}: a result value must be a dataset")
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
    paths = [_safe_text(r.path) for r in records]
    g.create_dataset("path", data=paths, dtype=h5py.string_dtype())
    g.create_dataset("sha256", data=[r.sha256 for r in records], dtype=h5py.string_dtype())


def _read_files(parent: Any, name: str) -> tuple[InputRecord, ...]:
    if name not in parent:
        return ()
    g = parent[name]
    paths = [str(v) for v in g["path"].asstr()[()]]
    shas = [str(v) for v in g["sha256"].asstr()[()]]
    return tuple(InputRecord(p, s) for p, s in zip(paths, shas, strict=True))


def _column_array(name: str, column: str, values: Any) -> np.ndarray:
    where = f"table {name!r} column {quoted(column, 60)}"
    try:
        arr = np.asarray(values)
    except (ValueError, TypeError, OverflowError) as exc:
        raise OptionError(f"{where}: not a column of values ({str(exc)[:80]})") from None
    if arr.ndim != 1:
        raise OptionError(f"{where} must be 1-D, got shape {arr.shape}")
    if arr.dtype.kind == "f" and bool(np.any(np.isinf(arr))):
        raise OptionError(f"{where}: infinite values (refused; NaN marks a missing value)")
    if arr.dtype.kind in "OSU":
        for v in arr.tolist():
            if isinstance(v, int | float) and not isinstance(v, bool):
                _check_number(v, where)
        arr = np.asarray([_safe_text(str(v)) for v in arr], dtype=object)
    elif arr.dtype.kind not in "biuf":
        raise OptionError(f"{where}: {arr.dtype} values cannot be stored")
    return arr


# -- integrity -------------------------------------------------------------------------
#: Size of the checksum block at the start of the file (the HDF5 user block), bytes.
USERBLOCK = 512
_MAGIC = b"eftcli-campaign checksum\n"
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
#: Largest campaign file read, bytes (a campaign of results and short tables is a few MB).
MAX_CAMPAIGN_BYTES = 1 << 30


def _checksum_block(sha256: str, size: int) -> bytes:
    return (_MAGIC + f"sha256 {sha256}\nbytes {size}\n".encode()).ljust(USERBLOCK, b"\0")


def _seal(path: Path) -> None:
    """Write the checksum block of a finished campaign file: SHA-256 and size of the rest."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as fh:
        fh.seek(USERBLOCK)
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
            size += len(chunk)
    with open(path, "r+b") as fh:
        fh.write(_checksum_block(h.hexdigest(), size))
        fh.flush()
        os.fsync(fh.fileno())


def seal_bytes(data: bytes) -> bytes:
    """``data`` (a campaign file with the user block) with its checksum block written."""
    rest = data[USERBLOCK:]
    return _checksum_block(hashlib.sha256(rest).hexdigest(), len(rest)) + rest


def _integrity(data: bytes) -> tuple[str, str]:
    """``(state, why)`` of a campaign file's bytes: ``"sealed"`` (checksum right),
    ``"legacy"`` (an HDF5 file without the checksum block), ``"damaged"`` (checksum block
    present, checksum wrong) or ``"foreign"`` (not HDF5 at all)."""
    if data.startswith(_MAGIC):
        head = data[:USERBLOCK].rstrip(b"\0").decode("ascii", "replace").splitlines()
        fields = dict(line.split(" ", 1) for line in head[1:] if " " in line)
        size = len(data) - USERBLOCK
        if fields.get("bytes") != str(size):
            return "damaged", (
                f"it holds {max(size, 0)} bytes after the checksum block, "
                f"{fields.get('bytes', '?')} were written"
            )
        if fields.get("sha256") != hashlib.sha256(data[USERBLOCK:]).hexdigest():
            return "damaged", "its bytes no longer match the checksum written with them"
        return "sealed", ""
    if data.startswith(_HDF5_SIGNATURE):
        return "legacy", ""  # the first format: no checksum block
    if data[USERBLOCK:].startswith(_HDF5_SIGNATURE):
        return "damaged", "its checksum block is damaged"
    return "foreign", ""


def _read_bytes(p: Path) -> bytes:
    size = p.stat().st_size
    if size > MAX_CAMPAIGN_BYTES:
        raise FormatError(
            f"{p}: {size / 2**20:.0f} MiB: larger than any campaign file "
            f"({MAX_CAMPAIGN_BYTES >> 20} MiB; results and short tables take a few MB)"
        )
    return p.read_bytes()


def _h5_from_bytes(data: bytes):  # -> h5py.File
    """An h5py file reading exactly ``data`` (the checked bytes, not the path again)."""
    import h5py

    return h5py.File(io.BytesIO(data), "r")


def _campaign(store: str | os.PathLike[str]) -> tuple[Path, bytes]:
    """The bytes of a campaign file that is safe to parse in-process: the checked bytes of
    a sealed file, or those of a sealed rebuild of a file of the first format.

    Raises
    ------
    DamagedFileError
        When the checksum fails, or when a file of the first format does not read in the
        bounded scan (the message names the last good version).
    FormatError
        When the file is not an HDF5 campaign file.
    """
    from .store_integrity import damaged_error, upgrade_legacy

    p = check_input(store)
    data = _read_bytes(p)
    state, why = _integrity(data)
    if state == "damaged":
        raise damaged_error(p, data, why)
    if state == "foreign":
        what = "an empty file" if not data else "not an HDF5 file"
        raise FormatError(f"{p}: not an HDF5 campaign file ({what})")
    if state == "legacy":  # never parsed here: rebuilt, sealed, from the bounded scan
        data = upgrade_legacy(p, data)
    return p, data


def _open_read(store: str | os.PathLike[str]):  # -> h5py.File
    p, data = _campaign(store)
    try:
        f = _h5_from_bytes(data)
    except OSError as exc:  # a checked file always opens; this is a foreign HDF5 user block
        raise FormatError(f"{p}: not an HDF5 campaign file ({exc})") from None
    if f.attrs.get("format") != FORMAT:
        f.close()
        raise FormatError(f"{p}: not an eftcli campaign file (no format={FORMAT!r} attribute)")
    return f


def _format_attr(path: Path) -> str:
    import h5py

    with h5py.File(path, "r") as f:
        return str(f.attrs.get("format", ""))


def is_campaign(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is an eftcli campaign file (for commands that take a campaign file
    or a lab run).  A sealed file is known by its first bytes; a file of the first format is
    asked for its ``format`` attribute in a bounded read (a damaged file can hang HDF5)."""
    from .bounded import bounded_call, read_timeout

    p = Path(path)
    if not p.is_file():
        return False
    with open(p, "rb") as fh:
        head = fh.read(len(_MAGIC))
    if head == _MAGIC:
        return True
    if not head.startswith(_HDF5_SIGNATURE):
        return False
    try:
        fmt = bounded_call(_format_attr, p, timeout=read_timeout(0), what=str(p))
    except EftError:
        return False
    return fmt == FORMAT


def _digest_group(group: Any) -> str:
    """SHA-256 of everything in a version group (attributes, datasets, sub-groups) except
    its own ``content_sha256`` attribute: the same bytes give the same digest."""
    h = hashlib.sha256()

    def attrs(obj: Any) -> None:
        for k in sorted(obj.attrs):
            if k == "content_sha256":
                continue
            v = obj.attrs[k]
            v = v.decode("utf-8", "replace") if isinstance(v, bytes) else v
            v = v.tolist() if isinstance(v, np.ndarray | np.generic) else v
            h.update(json.dumps([k, v], default=str).encode())

    def walk(g: Any) -> None:
        attrs(g)
        for name in sorted(g):
            obj = g[name]
            h.update(json.dumps(["name", name, type(obj).__name__]).encode())
            if hasattr(obj, "dtype"):
                attrs(obj)
                if obj.dtype.kind in "OSU":
                    data = obj.asstr()[()]
                    h.update(json.dumps(data if isinstance(data, str) else list(data)).encode())
                else:
                    a = np.ascontiguousarray(obj[()])
                    h.update(f"{a.dtype.str}{a.shape}".encode())
                    h.update(a.tobytes())
            else:
                walk(obj)

    walk(group)
    return h.hexdigest()


# -- writing ---------------------------------------------------------------------------
def _target(store: str | os.PathLike[str]) -> Path:
    """The file a write goes to: through any symbolic link, to its target."""
    p = Path(store)
    return Path(os.path.realpath(p)) if p.is_symlink() else p


def check_writable(store: str | os.PathLike[str], step: str | None = None) -> Path:
    """Check, before any work, that a version can be recorded in ``store`` (``--store``).

    The directory must exist and be writable; an existing file must be a readable,
    undamaged campaign file (or one of the first format that reads); ``step``, when given,
    must be a valid step name.  Nothing is created (no lock file either).

    Returns
    -------
    Path
        The file that will be written (the target of a symbolic link).

    Raises
    ------
    InputFileError, FormatError, DamagedFileError, OptionError
        Naming the file or the step.
    """
    if step is not None:
        _check_step(step)
    dest = _target(store)
    parent = dest.parent if str(dest.parent) else Path(".")
    if not parent.is_dir():
        raise InputFileError(f"{store}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputFileError(f"{store}: directory {parent} is not writable")
    if dest.exists():
        if not dest.is_file():
            raise InputFileError(f"{store}: not a regular file")
        _open_read(dest).close()
    return dest


@contextlib.contextmanager
def _locked(store: Path) -> Iterator[None]:
    import fcntl

    with open(store.with_name(store.name + ".lock"), "a") as lock:
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock.fileno(), fcntl.LOCK_UN)


def _remove_stale_copies(dest: Path) -> None:
    """Remove the temporary copies killed writers left (called holding the lock: no live
    writer of this file has one)."""
    prefix = temp_prefix(dest, TEMP_TAG)
    for p in dest.parent.glob(f"{prefix}*.tmp"):
        with contextlib.suppress(OSError):
            p.unlink()


def _start_copy(dest: Path, tmp: Path) -> str:
    """Put the current campaign (if any) into ``tmp``; return the h5py mode to continue in.

    A file of the first format is copied as its sealed rebuild (:func:`_campaign`), so it
    gains the checksum with this version."""
    if not dest.exists():
        return "w"
    _, data = _campaign(dest)
    tmp.write_bytes(data)
    return "r+"


def _write_version(
    f: Any,
    step: str,
    number: int | None,
    attrs: Mapping[str, Any],
    result: Mapping[str, Any],
    units: Mapping[str, str],
    in_recs: Iterable[InputRecord],
    out_recs: Iterable[InputRecord],
    tables: Mapping[str, Mapping[str, np.ndarray]],
    current: bool = True,
) -> str:
    """Add one version group (next number, or ``number``) to the open campaign ``f``."""
    import h5py

    sg = f.require_group("steps/" + step)
    sg.attrs["eft_step"] = True
    if number is None:
        numbers = [int(m.group(1)) for k in sg if (m := _VERSION_RE.match(k))]
        number = max(numbers, default=0) + 1
    vname = f"v{number:03d}"
    vg = sg.create_group(vname, track_order=True)
    vg.attrs.update({k: _safe_text(v) if isinstance(v, str) else v for k, v in attrs.items()})
    vg.attrs["step"] = step
    vg.attrs["version"] = number
    if "sequence" not in attrs:
        # The order of recording across steps (created_utc has only seconds).
        vg.attrs["sequence"] = int(f.attrs.get("sequence", 0)) + 1
    f.attrs["sequence"] = max(int(f.attrs.get("sequence", 0)), int(vg.attrs["sequence"]))
    rg = vg.create_group("result", track_order=True)
    for key, value in result.items():
        _write_value(rg, str(key), value, units.get(str(key)))
    _write_files(vg, "inputs", in_recs)
    _write_files(vg, "outputs", out_recs)
    tg = vg.create_group("tables", track_order=True)
    for name, cols in tables.items():
        g = tg.create_group(name, track_order=True)
        for col, arr in cols.items():
            cname = _h5_name(col, f"table {name!r} column")
            if arr.dtype == object:
                ds = g.create_dataset(cname, data=arr, dtype=h5py.string_dtype())
            else:
                ds = g.create_dataset(cname, data=arr)
            if cname != col:
                ds.attrs["key_json"] = json.dumps(col)
            unit = units.get(f"{name}.{col}", units.get(col))
            if unit:
                ds.attrs["units"] = _safe_text(unit)
    vg.attrs["content_sha256"] = _digest_group(vg)
    if current:
        sg.attrs["current"] = vname  # the pointer moves last
    return str(vg.name)


def _commit(dest: Path, add: Any) -> str:
    """Copy-on-write under the lock: ``add(h5py_file) -> str`` adds to a copy of ``dest``,
    which is sealed and renamed onto ``dest``."""
    import h5py

    with _locked(dest):
        _remove_stale_copies(dest)
        with atomic_path(dest, overwrite=True, tag=TEMP_TAG) as tmp:
            mode = _start_copy(dest, tmp)
            kwargs = {"userblock_size": USERBLOCK} if mode == "w" else {}
            with h5py.File(tmp, mode, track_order=True, **kwargs) as f:
                if mode == "w":
                    f.attrs["format"] = FORMAT
                    f.attrs["format_version"] = FORMAT_VERSION
                    f.attrs["created_utc"] = utc_now()
                    f.attrs["tool_version"] = __version__
                where = add(f)
            _seal(tmp)
    return where


def _check_text(text: str, option: str) -> str:
    if len(text) > MAX_TEXT_CHARS:
        raise OptionError(f"{option}: {len(text)} characters, at most {MAX_TEXT_CHARS}")
    return _safe_text(text)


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
        Campaign HDF5 file; created when missing.  A symbolic link is written through
        (its target gets the version).
    step : str
        Step name, e.g. ``"identify/valve"`` (parts separated by ``/``).
    result : mapping
        JSON-able values (scalars, lists, strings, nested dicts); integers within 64
        bits, floats finite.
    units : mapping, optional
        Unit of each result key, e.g. ``{"delay": "s"}``; table columns as
        ``"table.column"`` (or the bare column name).
    inputs : iterable of path-like
        Files the step read; their SHA-256 is recorded (each must exist).
    command_line : str
        Command that produced the result (provenance; cut to 10,000 characters).
    tables : mapping, optional
        ``{name: {column: 1-D array}}``, columns of equal length (NaN allowed: a missing
        value; infinity refused).
    outputs : iterable of path-like
        Files the step wrote (recorded with their SHA-256, e.g. by ``eft store add``).
    status : str
        ``"ok"``, ``"failed"`` or ``"missing"``.
    note : str
        Free text, e.g. why the step is missing (at most 10,000 characters).

    Returns
    -------
    str
        HDF5 path of the new version, e.g. ``"/steps/identify/valve/v002"``.

    Raises
    ------
    OptionError
        Bad step name, status, value (an integer beyond 64 bits, NaN or infinity), or a
        table with unequal or non-1-D columns.
    InputFileError
        An input or output file is missing, or the store's directory does not exist.
    FormatError
        ``store`` exists but is not a campaign file.
    DamagedFileError
        ``store`` is a damaged campaign file (nothing is written: repair it first).
    """
    # Everything is checked before the file (or its lock) is touched.
    _check_step(step)
    if status not in STATUSES:
        raise OptionError(f"status {quoted(status, 40)}: use one of {', '.join(STATUSES)}")
    note = _check_text(note, "--note")
    if len(command_line) > MAX_TEXT_CHARS:
        command_line = command_line[: MAX_TEXT_CHARS - 3] + "..."
    units = {
        str(k): _check_text(str(v), f"unit of {quoted(k, 40)}") for k, v in (units or {}).items()
    }
    in_recs = [InputRecord(str(p), sha256_file(p)) for p in inputs]
    out_recs = [InputRecord(str(p), sha256_file(p)) for p in outputs]
    tabs: dict[str, dict[str, np.ndarray]] = {}
    for name, cols in (tables or {}).items():
        _check_table_name(name)
        arrays = {str(c): _column_array(name, str(c), v) for c, v in cols.items()}
        names = [_h5_name(c, f"table {name!r} column") for c in arrays]
        if len(set(names)) != len(names):
            raise OptionError(f"table {name!r}: a column is given twice")
        lengths = {a.size for a in arrays.values()}
        if len(lengths) > 1:
            raise OptionError(f"table {name!r}: columns have different lengths {sorted(lengths)}")
        tabs[name] = arrays
    _check_result(result)
    dest = check_writable(store)

    attrs = {
        "status": status,
        "note": note,
        "created_utc": utc_now(),
        "command_line": _safe_text(command_line),
        "tool_version": __version__,
        # Relative input paths are resolved against this directory later.
        "workdir": _safe_text(os.getcwd()),
    }
    return _commit(
        dest,
        lambda f: _write_version(f, step, None, attrs, result, units, in_recs, out_recs, tabs),
    )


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
        for name, ds in vg["result"].items():
            key = _key_of(name, ds)
            result[key] = _read_value(ds)
            if "units" in ds.attrs:
                units[key] = str(ds.attrs["units"])
        for name, g in vg["tables"].items():
            cols = {}
            for cname, ds in g.items():
                col = _key_of(cname, ds)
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


def _resolve(f: Any, path: str, store: Any) -> tuple[Any, str, str, list[str]]:
    """Split ``path`` into (step group, step name, version name, remaining parts)."""
    parts = [p for p in path.strip("/").split("/") if p]
    if parts and parts[0] == "steps":
        parts = parts[1:]
    if not all(_good_part(p) for p in parts) or len(path) > 4 * MAX_NAME_CHARS:
        raise MissingKeyError(f"{store}: {quoted(path, 60)} is not a step name")
    node = f.get("steps")
    if node is None:
        raise MissingKeyError(f"{store}: the campaign file has no steps yet")
    step_parts: list[str] = []
    while parts:
        if node.attrs.get("eft_step", False):
            break
        nxt = parts.pop(0)
        if nxt not in node or not hasattr(node[nxt], "keys"):
            raise MissingKeyError(f"{store}: no step {'/'.join([*step_parts, nxt])!r}")
        node = node[nxt]
        step_parts.append(nxt)
    if not node.attrs.get("eft_step", False):
        raise MissingKeyError(
            f"{store}: {path!r} is not a step; steps: " + ", ".join(n for n, _ in _step_groups(f))
        )
    if parts and _VERSION_RE.match(parts[0]):
        vname = parts.pop(0)
        if vname not in node:
            raise MissingKeyError(f"{store}: step {'/'.join(step_parts)!r} has no {vname}")
    else:
        vname = str(node.attrs["current"])
    return node, "/".join(step_parts), vname, parts


def read_version(store: str | os.PathLike[str], path: str) -> Version:
    """Read one version: ``"identify/valve"`` (current) or ``"identify/valve/v001"``."""
    with _open_read(store) as f:
        sg, step, vname, rest = _resolve(f, path, store)
        if rest:
            raise MissingKeyError(
                f"{store}: {path!r}: unexpected {'/'.join(rest)!r} after the version"
            )
        return _read_version(sg, vname, step, True)


def read_table(store: str | os.PathLike[str], path: str) -> Table:
    """Read a table: ``"<step>[/vNNN][/tables]/<name>"``; a version with one table may omit the name."""
    with _open_read(store) as f:
        sg, step, vname, rest = _resolve(f, path, store)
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
    "check_writable",
    "is_campaign",
    "current_versions",
    "export_table",
    "list_versions",
    "read_table",
    "read_version",
    "record_result",
]
