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

from .errors import InputFileError, OutputExistsError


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


def read_text(path: str | os.PathLike[str]) -> str:
    """Read a text input file (UTF-8, falling back to Latin-1 for legacy records)."""
    p = check_input(path)
    data = p.read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def read_text_sha256(path: str | os.PathLike[str]) -> tuple[str, str]:
    """:func:`read_text` and the hexadecimal SHA-256 of the same bytes (one read of the file)."""
    p = check_input(path)
    data = p.read_bytes()
    digest = hashlib.sha256(data).hexdigest()
    try:
        return data.decode("utf-8"), digest
    except UnicodeDecodeError:
        return data.decode("latin-1"), digest


def read_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a TOML input file (the system file, a pipeline file).

    Raises
    ------
    InputFileError
        If the file is missing or unreadable.
    ConfigError
        If it is not UTF-8 or not valid TOML (the message gives the line and column).
    """
    import tomllib

    from .errors import ConfigError

    p = check_input(path)
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{p}: not a UTF-8 text file") from None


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


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], overwrite: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    Use for writers that need a file name (h5py, matplotlib).  On any exception
    the temporary file is removed and ``path`` is left untouched.
    """
    dest = check_output(path, overwrite)
    fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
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
    """Write ``obj`` as indented JSON atomically (NaN and infinity are refused)."""
    text = json.dumps(obj, indent=2, allow_nan=False, sort_keys=False) + "\n"
    return write_text(path, text, overwrite)
