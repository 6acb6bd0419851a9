"""Ground-motion records: readers that return :class:`~eftcli.data.Trace` objects in
in/s^2 (in/s, in for velocity and displacement records), whatever the file's units.

Formats are registered in one place, :data:`FORMATS` (one :class:`RecordFormat` each:
a sniffer and a reader); ``read_records(path)`` picks the first format whose sniffer
accepts the file, or the one named by ``format``, and returns every trace the file holds;
``read_record(path)`` returns the one acceleration to use, asking for ``component`` when
the file holds several.  Every reader is written here from the format's documented
layout and shares the bad-input rules of :mod:`eftcli.records._parse` (line ends, size,
ranges, messages naming file and line); only :class:`~eftcli.errors.EftError` leaves them.

==========  =========================================================  =====================
name        format                                                     components per file
==========  =========================================================  =====================
knet        K-NET / KiK-net ASCII (NIED), .NS .EW .UD, .NS1 ... .UD2   1
cosmos      COSMOS v1.20 V1 / V2 / V2c                                 1 or more
dmg         CSMIP / DMG Volume 2 (corrected)                           3 (x acc, vel, disp)
smc         USGS SMC                                                   1
esm         ESM ASCII (Engineering Strong-Motion database)             1
geonet      GeoNet V1A / V2A                                           3 (x acc, vel, disp)
at2         PEER AT2 (and VT2, DT2)                                    1
text        plain text / CSV: one column (+ dt) or time, acceleration  1
==========  =========================================================  =====================
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..data import Trace
from ..errors import OptionError, UnknownFormatError
from ..fileio import check_input
from . import _parse, at2, cosmos, dmg, esm, geonet, knet, smc, text
from ._trace import component_of, quantity_of
from ._units import ACCELERATION


@dataclass(frozen=True)
class RecordFormat:
    """One registered record format.

    Attributes
    ----------
    name : str
        Registry key (``--format``).
    title : str
        What it is, for messages and the README.
    suffixes : tuple of str
        File-name endings of this format (lower case), used to find records in a folder.
    sniff : callable
        ``sniff(path, head) -> bool``: whether the file (its first 8 KB, line ends
        normalised) is of this format.
    read : callable
        ``read(path, lines, units, dt) -> list[Trace]``: every trace of the file.
    """

    name: str
    title: str
    suffixes: tuple[str, ...]
    sniff: Callable[[Path, str], bool]
    read: Callable[..., list[Trace]]


#: The registry, in sniffing order: formats recognised by their content first, then by
#: their suffix, the AT2 and text readers last.
FORMATS: dict[str, RecordFormat] = {
    f.name: f
    for f in (
        RecordFormat("knet", "K-NET/KiK-net ASCII", knet.SUFFIXES, knet._is_knet, knet._read_knet),
        RecordFormat(
            "cosmos", "COSMOS V1/V2/V2c", cosmos.SUFFIXES, cosmos._is_cosmos, cosmos._read_cosmos
        ),
        RecordFormat("esm", "ESM ASCII", esm.SUFFIXES, esm._is_esm, esm._read_esm),
        RecordFormat(
            "geonet", "GeoNet V1A/V2A", geonet.SUFFIXES, geonet._is_geonet, geonet._read_geonet
        ),
        RecordFormat("smc", "USGS SMC", smc.SUFFIXES, smc._is_smc, smc._read_smc),
        RecordFormat("dmg", "CSMIP/DMG V2", dmg.SUFFIXES, dmg._is_dmg, dmg._read_dmg),
        RecordFormat("at2", "PEER AT2", at2.SUFFIXES, at2._is_at2, at2._read_at2),
        RecordFormat("text", "text/CSV", text.SUFFIXES, text._is_text, text._read_text),
    )
}

#: Every file-name ending of a registered format (``eft screen`` searches folders for them).
RECORD_SUFFIXES: tuple[str, ...] = tuple(s for f in FORMATS.values() for s in f.suffixes)


def detect_format(path: str | os.PathLike[str]) -> str:
    """Name of the registered format of a file (by content, then by suffix).

    Raises
    ------
    UnknownFormatError
        When no format accepts the file; the message lists the supported formats.
    """
    p = check_input(path)
    head = _parse.head_text(p)
    for name, f in FORMATS.items():
        if f.sniff(p, head):
            return name
    raise UnknownFormatError(
        f"{p}: not a recognised ground-motion record; supported formats: "
        + ", ".join(f"{f.name} ({f.title})" for f in FORMATS.values())
        + " (use --format to name one)"
    )


def read_records(
    path: str | os.PathLike[str],
    format: str | None = None,
    units: str | None = None,
    dt: float | None = None,
) -> list[Trace]:
    """Read every trace (component and quantity) of a ground-motion record file.

    Parameters
    ----------
    path : path-like
        Record file.
    format : str, optional
        A :data:`FORMATS` name, instead of detecting the format.
    units : {"g", "m/s2", "cm/s2", "in/s2", "ft/s2"}, optional
        Acceleration units where the file does not state them (text files).  Where the
        header states units, a different ``units`` is an error.
    dt : float, optional
        Time step, s, for one-column text files; for other formats it must agree with the
        header's (a wrong step is an error, not a silently stretched record).

    Returns
    -------
    list of Trace
        In the file's order; samples in in/s^2, in/s or in; provenance with the file's
        SHA-256, header text and header values (``dict(trace.provenance.header)``).

    Raises
    ------
    UnknownFormatError
        If no format accepts the file (the message lists the supported formats).
    FormatError, OptionError
        For a malformed file or inconsistent options (naming the file and line).
    """
    p = check_input(path)
    if format is not None:
        if format not in FORMATS:
            raise UnknownFormatError(
                f"unknown record format {format!r}; supported: {', '.join(FORMATS)}"
            )
        name = format
    else:
        name = detect_format(p)
    return FORMATS[name].read(p, _parse.read_lines(p), units=units, dt=dt)


def component_names(traces: list[Trace]) -> list[str]:
    """The component label of each trace (its header's, else its position, 1-based)."""
    return [component_of(t) or str(i) for i, t in enumerate(traces, start=1)]


def select_component(traces: list[Trace], component: str | None, source: str) -> Trace:
    """The trace of ``component`` among the accelerations of a file (or its only one).

    Accelerations are preferred: a CSMIP/DMG or GeoNet V2 component also holds velocity and
    displacement sections, which are not offered when the file holds an acceleration.
    ``component`` matches a label case-insensitively, or a 1-based position.

    Raises
    ------
    OptionError
        When several components remain and ``component`` is not given (the message lists
        them and names ``--component`` and ``--all-components``), or it matches none.
    """
    acc = [t for t in traces if quantity_of(t) == ACCELERATION]
    pool = acc or traces
    names = component_names(pool)
    if component is None:
        if len(pool) == 1:
            return pool[0]
        raise OptionError(
            f"{source} holds {len(pool)} components ({', '.join(names)}): pass --component "
            "NAME (or its position 1..{n}) or --all-components".replace("{n}", str(len(pool)))
        )
    want = component.strip().lower()
    for t, n in zip(pool, names, strict=True):
        if n.lower() == want:
            return t
    if want.isdigit() and 1 <= int(want) <= len(pool):
        return pool[int(want) - 1]
    raise OptionError(f"{source}: no component {component!r}; components: {', '.join(names)}")


def read_record(
    path: str | os.PathLike[str],
    format: str | None = None,
    units: str | None = None,
    dt: float | None = None,
    component: str | None = None,
) -> Trace:
    """Read the ground-motion record of a file: one trace (see :func:`read_records`).

    Parameters
    ----------
    component : str, optional
        Which component of a file that holds several (a label such as ``"360 Deg"``,
        ``"HNE"``, or a 1-based position).

    Returns
    -------
    Trace
        The acceleration (``name="ground_acceleration"``, in/s^2); a velocity or
        displacement only when the file holds no acceleration.
    """
    traces = read_records(path, format=format, units=units, dt=dt)
    return select_component(traces, component, str(path))


__all__ = [
    "FORMATS",
    "RECORD_SUFFIXES",
    "RecordFormat",
    "component_names",
    "detect_format",
    "read_record",
    "read_records",
    "select_component",
]
