"""Safe file handling shared by every reader and writer.

* Outputs are written to a temporary file in the destination directory and
  renamed into place, so an interrupted or failed write never leaves a
  half-written file behind.
* An existing output is never replaced unless ``overwrite=True`` (``--force``).
* Inputs are only ever opened for reading.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from .errors import InputFileError, NonFiniteValueError, OutputExistsError


def check_input(path: str | os.PathLike[str]) -> Path:
    """Return ``path`` as a :class:`Path` after checking it is a readable regular file.

    Raises
    ------
    InputFileError
        Naming the file, when it is missing, a directory or unreadable.
    """
    p = Path(path)
    if not p.exists():
        raise InputFileError(f"{p}: no such file")
    if not p.is_file():
        raise InputFileError(f"{p}: not a regular file")
    if not os.access(p, os.R_OK):
        raise InputFileError(f"{p}: not readable (permission denied)")
    return p


def _decode(data: bytes) -> str:
    """UTF-8 (a byte-order mark dropped), falling back to Latin-1 for legacy records."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def read_text(path: str | os.PathLike[str]) -> str:
    """Read a text input file (UTF-8, falling back to Latin-1 for legacy records).

    A UTF-8 byte-order mark (usual in files exported on Windows) is dropped.  Lines may
    end in LF, CRLF or CR: readers split with :meth:`str.splitlines`, which takes all three.
    """
    return _decode(check_input(path).read_bytes())


def read_text_sha256(path: str | os.PathLike[str]) -> tuple[str, str]:
    """:func:`read_text` and the hexadecimal SHA-256 of the same bytes (one read of the file)."""
    data = check_input(path).read_bytes()
    return _decode(data), hashlib.sha256(data).hexdigest()


def csv_rows(text: str, source: object) -> Iterator[tuple[int, list[str]]]:
    """``(line number, cells)`` of each CSV row of ``text``, skipping blank and ``#`` lines.

    Lines end in LF, CRLF or CR (all three are taken); a row without quotes is split at
    commas, one with quotes is read by the :mod:`csv` module.

    Raises
    ------
    FormatError
        Naming ``source`` and the line, for a row the csv module cannot read (e.g. a field
        longer than its limit or an unterminated quote).
    """
    import csv

    from .errors import FormatError

    for n, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        if '"' not in line:
            yield n, line.split(",")
            continue
        try:
            yield n, next(csv.reader([line]), [])
        except csv.Error as exc:
            raise FormatError(f"{source}: line {n}: not a CSV row ({exc})") from None


def read_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a TOML input file (the system file, a pipeline file).

    A UTF-8 byte-order mark is dropped and CRLF and CR line ends read as LF (TOML itself
    takes only LF and CRLF).

    Raises
    ------
    InputFileError
        If the file is missing or unreadable.
    ConfigError
        If it is not UTF-8 or not valid TOML (the message gives the line and column), or
        holds an integer of more than 4300 digits or arrays nested thousands deep.
    """
    import tomllib

    from .errors import ConfigError

    p = check_input(path)
    raw = p.read_bytes()
    if raw.startswith(b"\xef\xbb\xbf"):  # a UTF-8 byte-order mark (Windows editors)
        raw = raw[3:]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a UTF-8 text file") from None
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {str(exc)[:200]}") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise ConfigError(f"{p}: invalid TOML: {str(exc)[:120]}") from None
    except RecursionError:
        raise ConfigError(f"{p}: invalid TOML: arrays or tables nested too deeply") from None


def read_json(path: str | os.PathLike[str]) -> Any:
    """Read a JSON input file (a UTF-8 byte-order mark is dropped).

    Raises
    ------
    InputFileError
        If the file is missing or unreadable.
    FormatError
        If it is not valid JSON (with the line), holds an integer of more than 4300 digits,
        or is nested thousands deep.
    """
    from .errors import FormatError

    try:
        return json.loads(read_text(path))
    except json.JSONDecodeError as exc:
        raise FormatError(f"{path}: invalid JSON ({exc.msg}, line {exc.lineno})") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise FormatError(f"{path}: invalid JSON ({str(exc)[:100]})") from None
    except RecursionError:
        raise FormatError(f"{path}: invalid JSON (nested too deeply)") from None


def sha256_file(path: str | os.PathLike[str]) -> str:
    """Return the hexadecimal SHA-256 digest of a file's bytes."""
    h = hashlib.sha256()
    with open(check_input(path), "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def check_output(path: str | os.PathLike[str], overwrite: bool = False) -> Path:
    """Check that ``path`` may be written, before any work is done.

    Raises
    ------
    OutputExistsError
        If the file exists and ``overwrite`` is false.
    InputFileError
        If the destination directory does not exist.
    """
    p = Path(path)
    if p.exists() and not overwrite:
        raise OutputExistsError(f"{p}: output exists; pass --force to overwrite it")
    if p.is_dir():
        raise OutputExistsError(f"{p}: output path is a directory")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputFileError(f"{p}: output directory {parent} does not exist")
    return p


def _fsync_directory(directory: Path) -> None:
    """Make a rename durable (best effort: not every file system allows it)."""
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def temp_prefix(path: str | os.PathLike[str], tag: str = "") -> str:
    """Name prefix of the temporary files :func:`atomic_path` makes for ``path``."""
    return f".{Path(path).name}.{tag}"


@contextlib.contextmanager
def atomic_path(
    path: str | os.PathLike[str], overwrite: bool = False, tag: str = ""
) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    Use for writers that need a file name (h5py, matplotlib).  On any exception
    the temporary file is removed and ``path`` is left untouched.  The temporary file is
    named ``.<name>.<tag>XXXXXXXX.tmp`` (:func:`temp_prefix`), so that a writer can find
    the ones a killed process left behind.
    """
    dest = check_output(path, overwrite)
    fd, tmp = tempfile.mkstemp(prefix=temp_prefix(dest, tag), suffix=".tmp", dir=dest.parent)
    os.close(fd)
    # mkstemp creates 0600; give the output the permissions a plain open() would.
    os.chmod(tmp, 0o666 & ~_umask())
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        # Re-check just before the rename: another process may have created it.
        if dest.exists() and not overwrite:
            raise OutputExistsError(f"{dest}: output exists; pass --force to overwrite it")
        os.replace(tmp_path, dest)
        _fsync_directory(dest.parent)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


@contextlib.contextmanager
def atomic_open(
    path: str | os.PathLike[str], mode: str = "w", overwrite: bool = False
) -> Iterator[IO[Any]]:
    """Open a temporary file for writing; it replaces ``path`` only if the block succeeds."""
    with atomic_path(path, overwrite) as tmp:
        kwargs: dict[str, Any] = {} if "b" in mode else {"encoding": "utf-8", "newline": "\n"}
        with open(tmp, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())


def write_text(path: str | os.PathLike[str], text: str, overwrite: bool = False) -> Path:
    """Write ``text`` atomically to ``path`` and return the path."""
    with atomic_open(path, "w", overwrite) as fh:
        fh.write(text)
    return Path(path)


def write_json(path: str | os.PathLike[str], obj: Any, overwrite: bool = False) -> Path:
    """Write ``obj`` as indented JSON atomically (NaN and infinity are refused).

    Raises
    ------
    NonFiniteValueError
        Naming the file, when ``obj`` holds NaN or infinity (nothing is written).
    """
    try:
        text = json.dumps(obj, indent=2, allow_nan=False, sort_keys=False) + "\n"
    except ValueError:
        bad = ", ".join(non_finite_keys(obj)[:5])
        raise NonFiniteValueError(
            f"{path}: refusing to write NaN or infinity into JSON (at {bad or 'a value'})"
        ) from None
    return write_text(path, text, overwrite)


def non_finite_keys(obj: Any, prefix: str = "") -> list[str]:
    """Dotted paths of the NaN or infinite floats in nested dicts and lists (for messages)."""
    import math

    if isinstance(obj, float):
        return [] if math.isfinite(obj) else [prefix.rstrip(".") or "value"]
    if isinstance(obj, dict):
        return [k for key, v in obj.items() for k in non_finite_keys(v, f"{prefix}{key}.")]
    if isinstance(obj, list | tuple):
        return [k for i, v in enumerate(obj) for k in non_finite_keys(v, f"{prefix}{i}.")]
    try:
        import numpy as np

        if isinstance(obj, np.ndarray | np.generic) and obj.dtype.kind in "fc":
            return [] if bool(np.all(np.isfinite(obj))) else [prefix.rstrip(".") or "value"]
    except ImportError:  # pragma: no cover - numpy is a dependency
        pass
    return []


def refuse_non_finite(values: Any, what: str) -> None:
    """The last line of defence of every writer: raise when ``values`` hold NaN or infinity.

    Raises
    ------
    NonFiniteValueError
        Naming ``what`` (e.g. ``"command file out.txt"``) and the first bad index.
    """
    import numpy as np

    a = np.asarray(values, dtype=float)
    bad = np.flatnonzero(~np.isfinite(a.ravel()))
    if bad.size:
        raise NonFiniteValueError(
            f"{what}: refusing to write a non-finite value ({float(a.ravel()[bad[0]])!r} at index "
            f"{int(bad[0])}; {bad.size} in all): an upstream input is out of range"
        )
