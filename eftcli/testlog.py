"""The test-log header of a campaign: who tests what, when, with which equipment.

The ``[campaign]`` table of the pipeline file (``pipelines/<name>/pipeline.toml``; any TOML
file with the table will do for ``eft report --log``) fills the header of the campaign
report (:mod:`eftcli.report`); what it does not give is left blank in the report, to be
filled in and signed by hand::

    [campaign]
    test-id = "CART-2026-07"
    date = 2026-12-13                     # a TOML date or text
    operator = "J. Smith"
    specimen = "SDOF cart, precompressed springs (Table 4.1)"
    laboratory = "Structures lab, bay 2"
    supply-pressure = 2.65                # ksi, measured before the test (Section 7.1.2)
    header-sha256 = "52e9..."             # sha256sum of the eft_nonlinear.h compiled into the DSP
    notes = "..."

    [campaign.equipment."load cell"]      # one table per item (any name)
    model = "..."
    serial = "..."
    calibration = 2026-06-01              # date or certificate
    note = "..."

It lives in the pipeline file, not in the system file: it describes one campaign, not the
test system the commands compute with, and changing it re-runs only the report (a system
file's change re-runs every step).  Keys are checked as strictly as the system file's: an
unknown key, a value of the wrong kind, or a supply pressure beyond 20 ksi (a value in psi)
is an error naming the file, the table and the key.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .errors import ConfigError
from .results import Result, quantity

#: Largest plausible supply pressure, ksi (beyond it the value is taken for psi).
MAX_SUPPLY_PRESSURE = 20.0


@dataclass(frozen=True)
class Equipment(Result):
    """One item of the test's equipment as the test log lists it."""

    name: str = quantity("", "", "the item (actuator, load cell, ...)")
    model: str = quantity("", "", "make and model", default="")
    serial: str = quantity("", "", "serial number", default="")
    calibration: str = quantity("", "", "last calibration: date or certificate", default="")
    note: str = quantity("", "", "free text", default="")


@dataclass(frozen=True)
class TestLog(Result):
    """The ``[campaign]`` table: the test log's header (empty text: not given)."""

    __test__ = False  # not a pytest test class despite its name

    test_id: str = quantity("", "Appendix 3", "test identifier", default="")
    date: str = quantity("", "", "date of the test", default="")
    operator: str = quantity("", "", "who runs the test", default="")
    specimen: str = quantity("", "", "what is tested", default="")
    laboratory: str = quantity("", "", "where", default="")
    supply_pressure: float | None = quantity(
        "ksi", "Section 7.1.2", "supply pressure measured before the test", default=None
    )
    header_sha256: str = quantity(
        "", "Appendix 6", "SHA-256 of the eft_nonlinear.h compiled into the DSP program", default=""
    )
    notes: str = quantity("", "", "free text", default="")
    equipment: tuple[Equipment, ...] = quantity("", "", "the equipment, one item each", default=())
    source: str = quantity("", "", "the file the table was read from", default="")


#: Keys of ``[campaign]`` (as written in the file) -> field of :class:`TestLog`.
_KEYS = {
    "test-id": "test_id",
    "date": "date",
    "operator": "operator",
    "specimen": "specimen",
    "laboratory": "laboratory",
    "supply-pressure": "supply_pressure",
    "header-sha256": "header_sha256",
    "notes": "notes",
}
_EQUIPMENT_KEYS = ("model", "serial", "calibration", "note")


def _text(value: Any, where: str) -> str:
    if isinstance(value, bool) or not isinstance(value, str | int | float | _dt.date):
        raise ConfigError(f"{where} must be text (or a date), got {value!r}")
    return value.isoformat() if isinstance(value, _dt.date) else str(value)


def campaign_log(table: Mapping[str, Any], where: str, source: str = "") -> TestLog:
    """A :class:`TestLog` from a ``[campaign]`` table, checked.

    Parameters
    ----------
    table : mapping
        The table as TOML reads it.
    where : str
        The file and table for messages (``"pipeline.toml: [campaign]"``).
    source : str
        The file, recorded in the result.

    Raises
    ------
    ConfigError
        An unknown key, a value of the wrong kind, an implausible supply pressure or an
        ``equipment`` entry that is not a table of the known keys; the message names the
        key.
    """
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} must be a table")
    values: dict[str, Any] = {"source": source}
    equipment: list[Equipment] = []
    for key, value in table.items():
        if key == "equipment":
            if not isinstance(value, Mapping):
                raise ConfigError(
                    f'{where} equipment: one table per item, [campaign.equipment."name"]'
                )
            for name, entry in value.items():
                at = f"{where} equipment.{name}"
                if not isinstance(entry, Mapping):
                    raise ConfigError(f"{at} must be a table with {', '.join(_EQUIPMENT_KEYS)}")
                for k in entry:
                    if k not in _EQUIPMENT_KEYS:
                        raise ConfigError(
                            f"{at}: unknown key {k!r}; keys: {', '.join(_EQUIPMENT_KEYS)}"
                        )
                equipment.append(
                    Equipment(str(name), **{k: _text(entry[k], f"{at}.{k}") for k in entry})
                )
            continue
        field = _KEYS.get(key)
        if field is None:
            raise ConfigError(
                f"{where}: unknown key {key!r}; keys: {', '.join([*_KEYS, 'equipment'])}"
            )
        if field == "supply_pressure":
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f"{where} {key} must be a number (ksi), got {value!r}")
            p = float(value)
            if not (math.isfinite(p) and 0 < p <= MAX_SUPPLY_PRESSURE):
                raise ConfigError(
                    f"{where} {key} = {value!r}: a supply pressure in ksi is positive and at "
                    f"most {MAX_SUPPLY_PRESSURE:g} (a value in psi?)"
                )
            values[field] = p
        else:
            values[field] = _text(value, f"{where} {key}")
    return TestLog(**values, equipment=tuple(equipment))


def read_test_log(path: str | os.PathLike[str]) -> TestLog:
    """The ``[campaign]`` table of a TOML file (a pipeline file) as a :class:`TestLog`;
    an empty log (every value blank) when the file has no such table.

    Raises
    ------
    InputFileError, ConfigError
        A missing or invalid file, or an invalid table (:func:`campaign_log`).
    """
    from .fileio import read_toml

    data = read_toml(path)
    return campaign_log(data.get("campaign", {}), f"{path}: [campaign]", source=str(path))


__all__ = ["Equipment", "TestLog", "campaign_log", "read_test_log"]
