"""Helpers shared by the exporters: templates, number formatting, provenance, validation."""

from __future__ import annotations

import datetime as _dt
import math
from importlib import resources
from string import Template

import numpy as np

from ..errors import FormatError


def template(name: str) -> str:
    """Text of a file in ``eftcli/export/templates``."""
    return resources.files("eftcli.export").joinpath("templates", name).read_text(encoding="utf-8")


def substitute(name: str, values: dict[str, object]) -> str:
    """Fill the ``$name`` placeholders of a template (every placeholder must be given)."""
    return Template(template(name)).substitute({k: str(v) for k, v in values.items()})


def c_number(x: float) -> str:
    """A C double literal that reads back to exactly ``x`` (17 significant digits)."""
    if not math.isfinite(x):
        raise FormatError(f"cannot write the non-finite value {x!r} into C source")
    text = repr(float(x))
    if "e" not in text and "." not in text and "inf" not in text:
        text += ".0"
    return text


def c_array(values: np.ndarray, per_line: int = 6, indent: int = 24) -> str:
    """Comma-separated C literals, wrapped ``per_line`` to a line."""
    items = [c_number(v) for v in values]
    lines = [", ".join(items[i : i + per_line]) for i in range(0, len(items), per_line)]
    return (",\n" + " " * indent).join(lines)


def utc_now() -> str:
    """Current UTC time, ISO 8601 to the second."""
    return _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


#: Largest spool opening (fraction) the table's inverse may give at zero flow.  At rest the
#: compensation requests this opening, so it appears as a step when the DSP switches the
#: compensation on (Section 6.4, after the offset averaging); 1% of full opening is about
#: 10 in^3/s for the thesis valve, ten times the scatter of the identified null point.
MAX_NULL_SPOOL = 0.01


def validate_table(
    spool: np.ndarray, flow: np.ndarray, source: str, npts: int | None = None
) -> None:
    """Refuse a flow table the DSP cannot use (Appendix 6 lookup).

    Checks: equal lengths and at least 3 points (and ``npts`` when given, the MAXPTS to be
    written), every value finite, Xflow (flow, in^3/s) strictly increasing, Yspool (spool,
    fraction) strictly increasing from exactly -1 to exactly 1, the flow negative at -1 and
    positive at 1, and the inverse at zero flow within :data:`MAX_NULL_SPOOL` of 0 (no step
    when the compensation is switched on at rest).

    Raises
    ------
    FormatError
        Naming ``source`` and the first offending point (1-based).
    """
    s = np.asarray(spool, dtype=float)
    q = np.asarray(flow, dtype=float)
    if s.ndim != 1 or s.shape != q.shape:
        raise FormatError(f"{source}: Xflow and Yspool must have the same number of points")
    if s.size < 3:
        raise FormatError(f"{source}: a flow table needs at least 3 points, got {s.size}")
    if npts is not None and npts != s.size:
        raise FormatError(f"{source}: MAXPTS = {npts} but the table has {s.size} points")
    for name, a in (("Yspool", s), ("Xflow", q)):
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise FormatError(f"{source}: {name} point {bad[0] + 1} is not finite ({a[bad[0]]!r})")
        steps = np.diff(a)
        if np.any(steps <= 0):
            k = int(np.argmax(steps <= 0))
            raise FormatError(
                f"{source}: {name} must be strictly increasing; point {k + 2} ({a[k + 1]:g}) "
                f"does not exceed point {k + 1} ({a[k]:g})"
            )
    if s[0] != -1.0 or s[-1] != 1.0:
        raise FormatError(f"{source}: Yspool must run from -1 to 1, got {s[0]:g} to {s[-1]:g}")
    if not (q[0] < 0.0 < q[-1]):
        raise FormatError(
            f"{source}: Xflow must be negative at Yspool = -1 and positive at Yspool = 1, "
            f"got {q[0]:g} and {q[-1]:g} in^3/s"
        )
    null = float(np.interp(0.0, q, s))
    if abs(null) > MAX_NULL_SPOOL:
        raise FormatError(
            f"{source}: the table's inverse gives a spool opening of {null:.4g} at zero flow "
            f"(limit +-{MAX_NULL_SPOOL:g}): the compensation would step to it when it is switched "
            "on at rest; a no-load flow curve passes through Q(0) = 0"
        )
