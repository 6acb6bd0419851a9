"""Ground-motion records: readers that return an acceleration :class:`~eftcli.data.Trace`
in in/s^2, whatever the file's units.

Formats are registered in one place, :data:`FORMATS`; each has an ``_is_x`` sniffer and
a ``_read_x`` reader.  ``read_record(path)`` picks the first format whose sniffer
accepts the file, or the one named by ``format``; an unknown file gets an error that
lists the supported formats.

Supported:

* ``at2`` - PEER strong-motion AT2 files, in the three header styles
  (legacy ``NPTS=  4000, DT= .01000 SEC``, NGA-West2 ``NPTS=  5371, DT=   .0050 SEC,``
  and the older ``4164    0.0100    NPTS, DT``); units from the header
  (``UNITS OF G``, ``CM/SEC/SEC``...).
* ``text`` - plain text or CSV: one acceleration column (time step from ``dt``) or
  time and acceleration columns; units from ``units`` (the file does not say).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from ..data import Trace
from ..errors import UnknownFormatError
from ..fileio import check_input
from . import at2, text

#: name -> (sniffer(path, head_text) -> bool, reader(path, units, dt) -> Trace)
FORMATS: dict[str, tuple[Callable[[Path, str], bool], Callable[..., Trace]]] = {
    "at2": (at2._is_at2, at2._read_at2),
    "text": (text._is_text, text._read_text),
}


def read_record(
    path: str | os.PathLike[str],
    format: str | None = None,
    units: str | None = None,
    dt: float | None = None,
) -> Trace:
    """Read a ground-motion record.

    Parameters
    ----------
    path : path-like
        Record file.
    format : {"at2", "text"}, optional
        Force a format instead of sniffing it.
    units : {"g", "m/s2", "cm/s2", "in/s2", "ft/s2"}, optional
        Units of the samples where the file does not state them (text files).  For
        an AT2 file whose header states units, a different ``units`` is an error.
    dt : float, optional
        Time step, s, for one-column text files.

    Returns
    -------
    Trace
        ``name="ground_acceleration"``, samples in in/s^2, provenance with the file's
        SHA-256 and header text.

    Raises
    ------
    UnknownFormatError
        If no format accepts the file (the message lists the supported formats).
    FormatError, OptionError
        For a malformed file or inconsistent options (naming the file and line).
    """
    p = check_input(path)
    with open(p, "rb") as fh:
        head = fh.read(4096).decode("latin-1")
    if format is not None:
        if format not in FORMATS:
            raise UnknownFormatError(
                f"unknown record format {format!r}; supported: {', '.join(FORMATS)}"
            )
        return FORMATS[format][1](p, units=units, dt=dt)
    for _name, (sniff, read) in FORMATS.items():
        if sniff(p, head):
            return read(p, units=units, dt=dt)
    raise UnknownFormatError(
        f"{p}: not a recognised ground-motion record; supported formats: "
        + ", ".join(FORMATS)
        + " (PEER AT2; text/CSV with one column and --dt, or time and acceleration columns)"
    )


__all__ = ["FORMATS", "read_record"]
