"""Careful text parsing shared by every ground-motion reader.

A record file may come from any agency, any decade and any operating system, or be
damaged.  Every reader goes through these helpers, so that the same rules hold for all:

* **Lines**: a UTF-8 byte-order mark is dropped; lines may end in LF, CRLF, CR or the
  CR CR LF of files copied twice between systems (each counts as one line end), so line
  numbers in messages are the ones an editor shows.
* **Size**: a file larger than :data:`MAX_FILE_BYTES` or holding more than
  :data:`MAX_POINTS` samples is refused before it is parsed (no record is that large;
  a 200 MB file of digits must not exhaust the memory).
* **Numbers**: every number parsed is finite and within its physical range (the time
  step within :data:`DT_RANGE`, accelerations within :data:`MAX_ACCELERATION_G`...); a
  message names the file, the line and the range, and quotes at most :data:`eftcli.errors.QUOTE_LIMIT`
  characters of the offending line.
* **Errors**: only :class:`~eftcli.errors.EftError` subclasses leave a reader.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import FormatError, InputFileError, OptionError, quoted
from ..fileio import check_input
from ..limits import TIME_STEP

#: Largest record file read, bytes.  A record of 5 million samples written with 20
#: characters per value is 100 MB; a larger file is not a ground-motion record.
MAX_FILE_BYTES = 128 * 2**20
#: Most samples one record may hold (5e6: 14 h at 100 Hz, 83 min at 1 kHz; 40 MB of floats).
MAX_POINTS = 5_000_000
#: Time steps accepted, s: :data:`eftcli.limits.TIME_STEP` (100 kHz to 1 Hz), as for lab
#: runs and command files.  Strong-motion records are sampled at 50 Hz to 1 kHz; a step
#: beyond this range is a unit mistake (a time column in ms, DT in samples per second) or
#: damage.
DT_RANGE = (TIME_STEP.low, TIME_STEP.high)
#: Largest |ground acceleration| accepted, g: more than twice the largest ever recorded
#: (about 4 g).  Beyond it the file's units are wrong (cm/s^2 read as g) or it is damaged.
MAX_ACCELERATION_G = 10.0
#: Largest |ground velocity| accepted, in/s (about 10 m/s; recorded peaks stay below 4 m/s).
MAX_VELOCITY = 400.0
#: Largest |ground displacement| accepted, in (about 25 m; processed records stay below 10 m).
MAX_DISPLACEMENT = 1000.0

# One Fortran-style real; in fixed-width files negative values may touch ("-.64E-02-.60E-02").
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?")
_INT = re.compile(r"[-+]?\d{1,12}")
_WS = re.compile(r"\s+")


def read_lines(path: str | Path) -> list[str]:
    """The lines of a record file, without line ends (see the module docstring).

    Raises
    ------
    InputFileError
        For a missing or unreadable file.
    FormatError
        For a file larger than :data:`MAX_FILE_BYTES`, or a binary file (NUL bytes).
    """
    p = check_input(path)
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise FormatError(
            f"{p}: {size / 2**20:.0f} MB is larger than any ground-motion record "
            f"(at most {MAX_FILE_BYTES // 2**20} MB, {MAX_POINTS} samples)"
        )
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InputFileError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    if b"\x00" in data[:65536]:
        raise FormatError(f"{p}: a binary file (NUL bytes), not a text ground-motion record")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    text = text.replace("\r\r\n", "\n").replace("\r\n", "\n").replace("\r", "\n")
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return lines


def head_text(path: Path, nbytes: int = 8192) -> str:
    """The first bytes of a file as text with normalised line ends (for format sniffing)."""
    with open(path, "rb") as fh:
        data = fh.read(nbytes)
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    text = data.decode("latin-1")
    return text.replace("\r\r\n", "\n").replace("\r\n", "\n").replace("\r", "\n")


def where(path: Path, line: int | None) -> str:
    """``"path: line N"`` (1-based) or ``"path"``."""
    return f"{path}: line {line}" if line is not None else str(path)


def to_float(text: str, path: Path, line: int | None, what: str) -> float:
    """Parse one real (Fortran D exponents accepted); it must be finite.

    Raises
    ------
    FormatError
        Naming the file, the line and ``what``, quoting the text.
    """
    t = text.strip()
    m = NUMBER.fullmatch(t)
    if m is None:
        raise FormatError(f"{where(path, line)}: {what} is not a number: {quoted(t)}")
    v = float(t.replace("D", "E").replace("d", "e"))
    if not math.isfinite(v):
        raise FormatError(f"{where(path, line)}: {what} is not finite: {quoted(t)}")
    return v


def to_int(text: str, path: Path, line: int | None, what: str) -> int:
    """Parse one integer of at most 12 digits (a longer one is no header value of a record)."""
    t = text.strip()
    if _INT.fullmatch(t) is None:
        raise FormatError(f"{where(path, line)}: {what} is not an integer: {quoted(t)}")
    return int(t)


def int_in_range(text: str, lo: int, hi: int, path: Path, line: int | None, what: str) -> int:
    """:func:`to_int` of ``text``, within ``lo`` to ``hi`` (:func:`in_range`)."""
    return int(in_range(to_int(text, path, line, what), lo, hi, path, line, what))


def in_range(
    value: float,
    lo: float,
    hi: float,
    path: Path,
    line: int | None,
    what: str,
    unit: str = "",
    hint: str = "",
) -> float:
    """Return ``value`` when ``lo <= value <= hi``; else a FormatError naming the range."""
    if not (math.isfinite(value) and lo <= value <= hi):
        u = f" {unit}" if unit else ""
        raise FormatError(
            f"{where(path, line)}: {what} {value:.6g}{u} is outside {lo:g} to {hi:g}{u}"
            + (f" ({hint})" if hint else "")
        )
    return value


def check_dt(dt: float, path: Path, line: int | None, what: str = "time step") -> float:
    """A time step within :data:`DT_RANGE`, s."""
    return in_range(
        dt,
        *DT_RANGE,
        path,
        line,
        what,
        "s",
        "a step in ms or a sample rate read as a step?" if dt > DT_RANGE[1] else "",
    )


def check_stated_dt(given: float | None, step: float, path: Path, stated: str) -> None:
    """A ``--record-dt`` must agree with the header's step (a wrong one would stretch the record).

    ``stated`` says where the header states it, e.g. ``"DT = 0.01 s (line 4)"``.
    """
    if given is not None and abs(given - step) > 1e-9 * step:
        raise OptionError(f"{path}: --record-dt {given:g} s disagrees with the header's {stated}")


def check_npts(n: int, path: Path, line: int | None, what: str = "number of points") -> int:
    """A sample count from 2 to :data:`MAX_POINTS`."""
    return int(in_range(n, 2, MAX_POINTS, path, line, what))


def parse_free(lines: Sequence[str], first: int, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Numbers separated by blanks (or touching, Fortran style) on ``lines``.

    Parameters
    ----------
    lines : sequence of str
        The data lines.
    first : int
        Line number (1-based) of ``lines[0]`` in the file, for messages.

    Returns
    -------
    values : numpy.ndarray
    ends : numpy.ndarray of int
        Cumulative count of values at the end of each line (``line_of`` maps an index to
        its line).

    Raises
    ------
    FormatError
        For a token that is not a number (line and column named), a non-finite value, or
        more than :data:`MAX_POINTS` values.
    """
    fast = _free_fast(lines)
    if fast is not None:
        return fast
    tokens: list[str] = []
    ends = np.empty(len(lines), dtype=np.int64)
    for i, line in enumerate(lines):
        found = NUMBER.findall(line)
        if sum(map(len, found)) != len(_WS.sub("", line)):
            _raise_bad_token(line, first + i, path)
        tokens.extend(found)
        ends[i] = len(tokens)
        if len(tokens) > MAX_POINTS:
            raise FormatError(f"{where(path, first + i)}: more than {MAX_POINTS} values")
    values = _floats(tokens)
    bad = ~np.isfinite(values)
    if bad.any():
        k = int(np.argmax(bad))
        n = line_of(k, ends, first)
        raise FormatError(f"{where(path, n)}: value is not finite: {quoted(tokens[k])}")
    return values, ends


_PLAIN = re.compile(r"[\s0-9eE+\-.]*")


def _free_fast(lines: Sequence[str]) -> tuple[np.ndarray, np.ndarray] | None:
    """The common case, blank-separated numbers only, at numpy speed (``None``: use the slow path)."""
    text = "\n".join(lines)
    if _PLAIN.fullmatch(text) is None:
        return None
    tokens = text.split()
    if len(tokens) > MAX_POINTS:
        return None
    try:
        with np.errstate(over="ignore"):
            values = np.array(tokens, dtype=float)
    except ValueError:  # touching values, "1.2.3", "--1": the slow path splits or names them
        return None
    if not np.all(np.isfinite(values)):
        return None
    ends = np.cumsum([len(ln.split()) for ln in lines], dtype=np.int64)
    return values, ends


def _floats(tokens: list[str]) -> np.ndarray:
    if not tokens:
        return np.empty(0)
    if any("D" in t or "d" in t for t in tokens):
        tokens = [t.replace("D", "E").replace("d", "e") for t in tokens]
    with np.errstate(over="ignore"):
        return np.array(tokens, dtype=float)


def _raise_bad_token(line: str, n: int, path: Path) -> None:
    pos = 0
    while pos < len(line):
        if line[pos].isspace():
            pos += 1
            continue
        m = NUMBER.match(line, pos)
        if m is None:
            bad = line[pos:].split()[0] if line[pos:].split() else line[pos:]
            raise FormatError(f"{path}: line {n}, column {pos + 1}: not a number: {quoted(bad)}")
        pos = m.end()
    raise FormatError(
        f"{path}: line {n}: not a list of numbers: {quoted(line)}"
    )  # pragma: no cover


def parse_fixed(
    lines: Sequence[str], first: int, count: int, width: int, per_line: int, path: Path
) -> np.ndarray:
    """``count`` numbers in fixed columns of ``width`` characters, ``per_line`` to a line.

    The Fortran layout the file declares (e.g. ``(8F10.5)``): values may fill their
    columns and touch, so they are cut by column, not split at blanks.  A blank field is
    an error (a missing value must not become a zero).

    Raises
    ------
    FormatError
        For too few lines, a field that is not a number (line and column named) or a
        non-finite value.
    """
    nlines = -(-count // per_line)
    if len(lines) < nlines:
        raise FormatError(
            f"{path}: {count} values need {nlines} lines of {per_line} from line {first}, "
            f"the file ends after {len(lines)}"
        )
    out = np.empty(count)
    k = 0
    for i in range(nlines):
        line = lines[i]
        m = min(per_line, count - k)
        for j in range(m):
            field = line[j * width : (j + 1) * width]
            t = field.strip()
            if NUMBER.fullmatch(t) is None:
                raise FormatError(
                    f"{path}: line {first + i}, column {j * width + 1}: expected a number "
                    f"in columns {j * width + 1}-{(j + 1) * width}, got {quoted(field)}"
                )
            out[k] = float(t.replace("D", "E").replace("d", "e"))
            k += 1
    bad = ~np.isfinite(out)
    if bad.any():
        i = int(np.argmax(bad))
        raise FormatError(f"{path}: line {first + i // per_line}: value is not finite")
    return out


def line_of(index: int, ends: np.ndarray, first: int) -> int:
    """Line number (1-based) holding value ``index`` given the cumulative counts ``ends``."""
    return first + int(np.searchsorted(ends, index, side="right"))


def fortran_layout(text: str, path: Path, line: int) -> tuple[int, int]:
    """``(per_line, width)`` of a Fortran format such as ``(8F10.5)``, ``(10I8)``, ``5E15.7``."""
    m = re.search(r"\(?\s*(\d+)\s*\(?\s*[FEIGD]\s*(\d+)", text, re.IGNORECASE)
    if m is None:
        raise FormatError(
            f"{path}: line {line}: no Fortran format such as (8F10.5) in {quoted(text)}"
        )
    # (digits counted first: int() of a 4,300-digit run raises, and no format has one)
    if max(len(m.group(1)), len(m.group(2))) > 3:
        raise FormatError(f"{path}: line {line}: implausible Fortran format {quoted(m.group(0))}")
    per_line, width = int(m.group(1)), int(m.group(2))
    if not (1 <= per_line <= 100 and 1 <= width <= 40):
        raise FormatError(f"{path}: line {line}: implausible Fortran format {quoted(m.group(0))}")
    return per_line, width


__all__ = [
    "DT_RANGE",
    "MAX_ACCELERATION_G",
    "MAX_DISPLACEMENT",
    "MAX_FILE_BYTES",
    "MAX_POINTS",
    "MAX_VELOCITY",
    "check_dt",
    "check_npts",
    "check_stated_dt",
    "fortran_layout",
    "head_text",
    "in_range",
    "int_in_range",
    "line_of",
    "parse_fixed",
    "parse_free",
    "read_lines",
    "to_float",
    "to_int",
]
