"""Units: the acceleration units accepted by the ground-motion readers, and the display
units a summary may show a value in.

Readers convert samples to in/s^2 (the project's unit) on reading; the factor
multiplies a value in the named unit to give in/s^2.  :func:`convert` turns a value of a
result (in the unit its field declares, :mod:`eftcli.results`) into a display unit
(``s`` -> ``ms``, a fraction -> ``%``).
"""

from __future__ import annotations

from .constants import IN_PER_CM, IN_PER_FT, IN_PER_M, G
from .errors import OptionError

#: in/s^2 per unit, keyed by the names accepted by ``--units``.
ACCELERATION_UNITS: dict[str, float] = {
    "g": G,
    "m/s2": IN_PER_M,
    "cm/s2": IN_PER_CM,
    "in/s2": 1.0,
    "ft/s2": IN_PER_FT,
}

#: Spellings found in record headers, mapped to the names above.
_HEADER_SPELLINGS: dict[str, str] = {
    "G": "g",
    "G'S": "g",
    "CM/S/S": "cm/s2",
    "CM/SEC/SEC": "cm/s2",
    "CM/S2": "cm/s2",
    "CM/S^2": "cm/s2",
    "CM/SEC2": "cm/s2",
    "CM/SEC^2": "cm/s2",
    "GAL": "cm/s2",
    "M/S/S": "m/s2",
    "M/SEC/SEC": "m/s2",
    "M/S2": "m/s2",
    "M/S^2": "m/s2",
    "IN/S/S": "in/s2",
    "IN/SEC/SEC": "in/s2",
    "IN/S2": "in/s2",
    "IN/S^2": "in/s2",
    "FT/S/S": "ft/s2",
    "FT/SEC/SEC": "ft/s2",
    "FT/S2": "ft/s2",
}


def acceleration_factor(unit: str) -> float:
    """Return the factor converting ``unit`` to in/s^2.

    Parameters
    ----------
    unit : str
        One of ``g``, ``m/s2``, ``cm/s2``, ``in/s2``, ``ft/s2``.

    Raises
    ------
    OptionError
        If the unit is not supported; the message lists the supported ones.
    """
    try:
        return ACCELERATION_UNITS[unit]
    except KeyError:
        raise OptionError(
            f"unknown acceleration unit {unit!r}; supported: {', '.join(ACCELERATION_UNITS)}"
        ) from None


#: Factor turning a value in the first unit into the second (display units of summaries).
_DISPLAY: dict[tuple[str, str], float] = {
    ("s", "ms"): 1e3,
    ("ms", "s"): 1e-3,
    ("-", "%"): 100.0,
    ("fraction", "%"): 100.0,
}


def convert(value: float, unit: str, to: str) -> float:
    """``value`` (in ``unit``) expressed in ``to``: s <-> ms, a fraction or ``-`` -> %.

    Raises
    ------
    OptionError
        For a pair of units this table does not convert.
    """
    if unit == to:
        return value
    try:
        return value * _DISPLAY[(unit, to)]
    except KeyError:
        raise OptionError(f"cannot convert {unit!r} to {to!r}") from None


def unit_from_header(text: str) -> str | None:
    """Map a unit spelling from a record header (e.g. ``G``, ``CM/SEC/SEC``) to a unit name.

    Returns ``None`` when the spelling is not recognised, so the caller can ask for
    ``--units`` with a message naming the file.
    """
    return _HEADER_SPELLINGS.get(text.strip().upper().rstrip(".,"))
