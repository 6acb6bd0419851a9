"""The changes a diagnosis proposes, as new files beside the old ones (never over them).

* :func:`proposed_system_text` - the system file with the proposed values: each changed
  line keeps its comment and gains ``was <old> (eft diagnose)``; a key the file lacks is
  added to its table (the table is added when missing).  The result is validated as a
  system file before it is returned.
* :func:`proposed_flow_text` - the flow table with its ``flow`` column multiplied by the
  fitted flow scale (real flow = flow_scale x table, Section 5.6.2); every other column and
  line kept.
* :func:`proposed_path` - ``<stem>.proposed<suffix>`` beside the old file (or in a folder).
* :func:`unified_diff` - the change, for the terminal.
"""

from __future__ import annotations

import csv
import difflib
import io
import os
import re
from collections.abc import Mapping
from pathlib import Path

from ..errors import ConfigError, FormatError
from ..fileio import read_text

_TABLE = re.compile(r"^\s*\[([A-Za-z0-9_]+)\]\s*(#.*)?$")
_KEY = re.compile(
    r"^(?P<lead>\s*)(?P<key>[A-Za-z0-9_]+)(?P<eq>\s*=\s*)(?P<value>[^#]*?)(?P<gap>\s*)(?P<comment>#.*)?$"
)


def proposed_path(
    path: str | os.PathLike[str], folder: str | os.PathLike[str] | None = None
) -> Path:
    """``<stem>.proposed<suffix>`` in ``folder`` (default: beside ``path``)."""
    p = Path(path)
    where = Path(folder) if folder is not None else p.parent
    return where / f"{p.stem}.proposed{p.suffix}"


def _fmt(value: float) -> str:
    # 4 significant digits: a fitted value is not known better (its interval is printed)
    text = f"{value:.4g}"
    return text if any(c in text for c in ".en") else text + ".0"


def proposed_system_text(path: str | os.PathLike[str], changes: Mapping[str, float]) -> str:
    """The system file's text with ``{"table.key": value}`` changed (see the module).

    Raises
    ------
    ConfigError
        When the result is not a valid system file (e.g. a value beyond its plausible range).
    """
    import tomllib

    from ..config import from_dict

    lines = read_text(path).splitlines()
    todo = dict(changes)
    table = ""
    ends: dict[str, int] = {}
    for i, line in enumerate(lines):
        m = _TABLE.match(line)
        if m:
            table = m.group(1)
            ends[table] = i + 1
            continue
        km = _KEY.match(line)
        if km and table:
            ends[table] = i + 1
            dotted = f"{table}.{km.group('key')}"
            if dotted in todo:
                new = _fmt(todo.pop(dotted))
                old = km.group("value").strip()
                comment = km.group("comment") or "#"
                note = f"was {old} (eft diagnose)"
                comment = (
                    f"# {note}; {comment.lstrip('#').strip()}" if comment != "#" else f"# {note}"
                )
                lines[i] = f"{km.group('lead')}{km.group('key')}{km.group('eq')}{new}   {comment}"
    for dotted, value in todo.items():
        t, key = dotted.split(".")
        entry = f"{key} = {_fmt(value)}   # added (eft diagnose)"
        if t in ends:
            at = ends[t]
            lines.insert(at, entry)
            for name, e in ends.items():
                if e >= at:
                    ends[name] = e + 1
        else:
            lines += ["", f"[{t}]", entry]
            ends[t] = len(lines)
    text = "\n".join(lines) + "\n"
    try:
        from_dict(tomllib.loads(text), f"{path} (proposed)")
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: the proposed system file does not parse ({exc})") from None
    return text


def proposed_flow_text(path: str | os.PathLike[str], scale: float) -> str:
    """The flow table's text with its ``flow`` column multiplied by ``scale``.

    Raises
    ------
    FormatError
        When the file has no ``flow`` column.
    """
    from ..flowtable import read_flow_table

    text = read_text(path)
    out = [
        f"# eft diagnose: flow x {scale:.6g} (the valve passes flow_scale x the table of {Path(path).name})"
    ]
    col = None
    for line in text.splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            out.append(line)
            continue
        row = next(csv.reader(io.StringIO(line)))
        if col is None:
            header = [h.strip().lower() for h in row]
            if "flow" not in header:
                raise FormatError(f"{path}: line 1: no 'flow' column")
            col = header.index("flow")
            out.append(line)
            continue
        row[col] = f"{float(row[col]) * scale:.6g}"
        buf = io.StringIO()
        csv.writer(buf, lineterminator="").writerow(row)
        out.append(buf.getvalue())
    new = "\n".join(out) + "\n"
    # the proposed table must be a valid, strictly increasing flow curve
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False, encoding="utf-8") as fh:
        fh.write(new)
        tmp = fh.name
    try:
        read_flow_table(tmp)
    finally:
        os.unlink(tmp)
    return new


def unified_diff(
    old_path: str | os.PathLike[str], new_text: str, new_path: str | os.PathLike[str]
) -> str:
    """A unified diff from the old file to the proposed text."""
    old = read_text(old_path).splitlines(keepends=True)
    new = new_text.splitlines(keepends=True)
    return "".join(difflib.unified_diff(old, new, str(old_path), str(new_path)))


__all__ = ["proposed_flow_text", "proposed_path", "proposed_system_text", "unified_diff"]
