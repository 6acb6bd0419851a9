"""Units as record headers spell them, and the quantity (acceleration, velocity, displacement).

Readers convert samples to the project's units on reading: in/s^2, in/s or in.  A header's
unit phrase ("UNITS OF G", "The units are (g)", "units=cm/sec2 (04)", "in cm/sec2.",
"UNITS: cm/s^2", "mm/s/s") is mapped by :func:`find_unit`; the quantity follows from the
unit itself (cm/s is a velocity) and from words such as VELOCITY in the header.
"""

from __future__ import annotations

import re

from ..constants import IN_PER_CM, IN_PER_FT, IN_PER_M
from ..units import ACCELERATION_UNITS

ACCELERATION, VELOCITY, DISPLACEMENT = "acceleration", "velocity", "displacement"

#: Project unit and trace name of each quantity.
PROJECT_UNITS = {ACCELERATION: "in/s^2", VELOCITY: "in/s", DISPLACEMENT: "in"}
TRACE_NAMES = {
    ACCELERATION: "ground_acceleration",
    VELOCITY: "ground_velocity",
    DISPLACEMENT: "ground_displacement",
}

_LENGTH = {"cm": IN_PER_CM, "mm": IN_PER_CM / 10, "m": IN_PER_M, "in": 1.0, "ft": IN_PER_FT}

#: (quantity, unit name, factor to the project unit) of each spelling, upper case,
#: without blanks.  The unit names of accelerations are those of ``--units``.
_SPELLINGS: dict[str, tuple[str, str, float]] = {}


def _add(quantity: str, name: str, factor: float, *spellings: str) -> None:
    for s in spellings:
        _SPELLINGS[s] = (quantity, name, factor)


_add(ACCELERATION, "g", ACCELERATION_UNITS["g"], "G", "G'S", "GS", "(G)", "G(9.81M/S2)")
_add(ACCELERATION, "g/10", ACCELERATION_UNITS["g"] / 10, "G/10")
_add(ACCELERATION, "mg", ACCELERATION_UNITS["g"] / 1000, "MG", "MILLI-G")
for _len in ("CM", "MM", "M", "IN", "FT"):
    _f = _LENGTH[_len.lower()]
    _name = f"{_len.lower()}/s2"
    _sp = [
        f"{_len}/{s}"
        for s in ("S/S", "SEC/SEC", "S2", "S^2", "S**2", "SEC2", "SEC^2", "SEC**2", "SS")
    ] + [f"{_len}S^-2", f"{_len}*S^-2", f"{_len}S-2", f"{_len}.S-2", f"{_len}/S/S."]
    _add(ACCELERATION, _name, _f, *_sp)
    _add(
        VELOCITY,
        f"{_len.lower()}/s",
        _f,
        f"{_len}/S",
        f"{_len}/SEC",
        f"{_len}S^-1",
        f"{_len}/S.",
        f"{_len}/SEC.",
    )
    _add(DISPLACEMENT, _len.lower(), _f, _len, f"{_len}.")
_add(ACCELERATION, "cm/s2", IN_PER_CM, "GAL", "GALS", "CM/SEC/SEC.", "CM/SEC2.")
_add(ACCELERATION, "mm/s2", IN_PER_CM / 10, "MM/S/S", "MM/SEC/SEC")

# "UNITS OF G", "UNITS ARE (g)", "UNITS: cm/s^2", "units=cm/sec2", "IN UNITS OF CM/SEC/SEC"
_PHRASE = re.compile(
    r"UNITS?\s*(?:(?:OF|ARE|IS|IN)(?=[\s(])|[:=])?\s*(?:(?:OF|IN)(?=[\s(]))?\s*[:=]?\s*\(?\s*"
    r"(?P<u>[A-Z0-9/^*.'\-]+?)\s*\)?(?=[\s,;)(]|$)",
    re.IGNORECASE,
)


def unit_of(spelling: str) -> tuple[str, str, float] | None:
    """(quantity, unit name, factor to in/s^2, in/s or in) of a unit spelling, or ``None``."""
    s = re.sub(r"\s+", "", spelling.upper()).strip(",;:")
    s = s.removeprefix("(").removesuffix(")")
    if s in _SPELLINGS:
        return _SPELLINGS[s]
    return _SPELLINGS.get(s.rstrip("."))


def find_unit(text: str) -> tuple[tuple[str, str, float], str] | None:
    """The first unit phrase in ``text`` that names a known unit.

    Returns ``((quantity, unit, factor), spelling)`` or ``None``; ``spelling`` is the text
    found after the word UNITS, so that a caller can name an unknown unit in its message.
    """
    for m in _PHRASE.finditer(text):
        u = unit_of(m.group("u"))
        if u is not None:
            return u, m.group("u")
    return None


def unit_phrase(text: str) -> str | None:
    """The spelling after the first word UNITS in ``text`` (known or not), or ``None``."""
    m = _PHRASE.search(text)
    return m.group("u") if m else None


def quantity_word(text: str) -> str | None:
    """ACCELERATION, VELOCITY or DISPLACEMENT named in ``text`` (the first of them), or ``None``."""
    m = re.search(r"\b(ACCEL\w*|VELOC\w*|DISPL\w*)", text, re.IGNORECASE)
    if m is None:
        return None
    w = m.group(1).upper()
    return (
        ACCELERATION if w.startswith("ACC") else VELOCITY if w.startswith("VEL") else DISPLACEMENT
    )


__all__ = [
    "ACCELERATION",
    "DISPLACEMENT",
    "PROJECT_UNITS",
    "TRACE_NAMES",
    "VELOCITY",
    "find_unit",
    "quantity_word",
    "unit_of",
    "unit_phrase",
]
