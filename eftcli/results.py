"""Results that carry their own units: the convention every step's result type follows.

A step's result is a frozen dataclass whose fields are declared with :func:`quantity`, so
that the unit and the thesis source of each value are written once, beside the value::

    @dataclass(frozen=True)
    class ValveFit(Result):
        valve_gain: float = quantity("1/V", "Eq. A3.4", "servovalve gain K_s")
        delay: float = quantity("s", "Eq. 4.6", "2 zeta/omega")

``ValveFit.units()`` is then ``{"valve_gain": "1/V", "delay": "s"}``, and the command line,
the campaign store and the report all read ``fit.delay`` by attribute and its unit from the
field, never a key found by substring or a unit list kept elsewhere.

Into and out of the campaign store (:mod:`eftcli.store`):

* :meth:`Result.to_record` gives the values, units and tables that
  :func:`eftcli.store.record_result` writes (``record_result(store, step, **r.to_record().kwargs())``);
* :meth:`Result.from_version` rebuilds the result from a stored version
  (:func:`eftcli.store.read_version`), and :meth:`Result.from_dict` from the JSON a command
  wrote with ``--out``.

Fields declared with :func:`detail` (measured samples, objects for plots) live in memory
only: they are neither written to JSON nor recorded, and a result read back has them as
``None`` unless the class rebuilds them from its tables (:meth:`Result._details`).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, NamedTuple, Self

import numpy as np

#: Metadata keys of a :func:`quantity` field.
UNIT, SOURCE, DOC = "unit", "source", "doc"
#: Metadata key marking a :func:`detail` field (kept in memory, not recorded).
DETAIL = "detail"


def quantity(unit: str, source: str = "", doc: str = "", **kwargs: Any) -> Any:
    """A dataclass field with its unit, thesis source and meaning as metadata.

    Parameters
    ----------
    unit : str
        Unit of the value ("-" for a dimensionless number, "" for text or a flag).
    source : str
        Thesis equation or section, e.g. ``"Eq. 4.6"``.
    doc : str
        One line saying what the value is.
    **kwargs
        Passed to :func:`dataclasses.field` (``default``, ``default_factory``, ``init``...).
    """
    return dataclasses.field(metadata={UNIT: unit, SOURCE: source, DOC: doc}, **kwargs)


def detail(doc: str = "", **kwargs: Any) -> Any:
    """A field kept in memory only (samples, plot data): not in ``to_dict()`` nor recorded.

    Defaults to ``None`` (a result read back from the store has no details unless the class
    rebuilds them from its tables).
    """
    kwargs.setdefault("default", None)
    return dataclasses.field(metadata={DETAIL: True, DOC: doc}, repr=False, compare=False, **kwargs)


class Column(NamedTuple):
    """One column of a result's table: 1-D values and their unit."""

    values: Any
    unit: str = ""


@dataclasses.dataclass(frozen=True)
class Record:
    """A result as the campaign store keeps it (the arguments of ``record_result``).

    Attributes
    ----------
    result : dict
        JSON-ready values by key.
    units : dict
        Unit of each value and of each table column (``"table.column"`` keys).
    tables : dict
        ``{table: {column: 1-D array}}``.
    """

    result: dict[str, Any]
    units: dict[str, str]
    tables: dict[str, dict[str, Any]]

    def kwargs(self) -> dict[str, Any]:
        """``{"result": ..., "units": ..., "tables": ...}`` for :func:`eftcli.store.record_result`."""
        return {"result": self.result, "units": self.units, "tables": self.tables}


def _jsonable(value: Any) -> Any:
    if isinstance(value, Result):
        return value.to_dict()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        # JSON has no inf/nan: written as text so a reader sees it was not a number.
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def _types(hint: Any) -> tuple[Any, ...]:
    """The alternatives of a type hint (``X | None`` -> ``(X, NoneType)``)."""
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return tuple(args)
    return (hint,)


def _decode(hint: Any, value: Any) -> Any:
    """A recorded (JSON) value back in the type the field declares."""
    if value is None:
        return None
    for t in _types(hint):
        origin = typing.get_origin(t) or t
        if isinstance(origin, type) and issubclass(origin, Result) and isinstance(value, Mapping):
            return origin.from_dict(value)
        if origin is np.ndarray:
            return np.asarray(value)
        if origin is tuple and isinstance(value, list):
            inner = typing.get_args(t)
            item = inner[0] if inner else Any
            return tuple(_decode(item, v) for v in value)
        if origin is float and isinstance(value, str) and value in ("nan", "inf", "-inf"):
            return float(value)
        if origin is float and isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
    return value


class Result:
    """Mixin of a step's result dataclass: units from field metadata, JSON and store records."""

    # -- the declared fields --------------------------------------------------------
    @classmethod
    def recorded_fields(cls) -> tuple[dataclasses.Field, ...]:
        """The fields written to JSON and recorded (every field but the :func:`detail` ones)."""
        return tuple(
            f
            for f in dataclasses.fields(cls)  # type: ignore[arg-type]
            if not f.metadata.get(DETAIL, False)
        )

    @classmethod
    def units(cls) -> dict[str, str]:
        """Unit of every field declared with :func:`quantity`, by field name."""
        return {f.name: f.metadata[UNIT] for f in cls.recorded_fields() if UNIT in f.metadata}

    @classmethod
    def sources(cls) -> dict[str, str]:
        """Thesis source of every field that states one, by field name."""
        return {f.name: f.metadata[SOURCE] for f in cls.recorded_fields() if f.metadata.get(SOURCE)}

    def value_in(self, name: str, unit: str) -> float:
        """The value of field ``name`` converted from its declared unit to ``unit``
        (:func:`eftcli.units.convert`: s <-> ms, a fraction -> %)."""
        from .units import convert

        return convert(getattr(self, name), self.units()[name], unit)

    # -- out: JSON and the campaign store ------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of every recorded field (numpy values as Python numbers and lists)."""
        return {f.name: _jsonable(getattr(self, f.name)) for f in self.recorded_fields()}

    def record_units(self) -> dict[str, str]:
        """Units of this result's recorded values (the declared ones; non-empty only)."""
        return {k: u for k, u in self.units().items() if u}

    def tables(self) -> dict[str, dict[str, Column]]:
        """Tables recorded beside the values: ``{name: {column: Column(values, unit)}}``."""
        return {}

    def to_record(self) -> Record:
        """Values, units and tables as the campaign store records them."""
        units = self.record_units()
        tables: dict[str, dict[str, Any]] = {}
        for name, cols in self.tables().items():
            tables[name] = {}
            for col, column in cols.items():
                tables[name][col] = column.values
                if column.unit:
                    units[f"{name}.{col}"] = column.unit
        return Record(self.to_dict(), units, tables)

    # -- in: JSON and the campaign store -------------------------------------------------
    @classmethod
    def _from_record(cls, values: dict[str, Any]) -> dict[str, Any]:
        """Hook: turn decoded recorded values into constructor arguments (default: as they are)."""
        return values

    @classmethod
    def _details(cls, tables: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
        """Hook: detail fields rebuilt from the recorded tables (default: none)."""
        return {}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], tables: Mapping | None = None) -> Self:
        """The result from its ``to_dict()`` form (e.g. the JSON written with ``--out``).

        Keys that are not fields are ignored; a recorded field that is absent is ``None``.
        Fields derived in ``__post_init__`` (declared with ``init=False``) take their
        recorded value.
        """
        hints = typing.get_type_hints(cls)
        values = {
            f.name: _decode(hints.get(f.name, Any), data.get(f.name))
            for f in cls.recorded_fields()
            if f.init
        }
        values = cls._from_record(values)
        if tables:
            values.update(cls._details(tables))
        result = cls(**values)
        # Values derived in __post_init__ (init=False fields) are restored as recorded: the
        # details they were derived from are not recorded.
        for f in cls.recorded_fields():
            if not f.init and f.name in data:
                object.__setattr__(result, f.name, _decode(hints.get(f.name, Any), data[f.name]))
        return result

    @classmethod
    def from_version(cls, version: Any) -> Self:
        """The result recorded in a campaign-store version (:class:`eftcli.store.Version`)."""
        return cls.from_dict(version.result, version.tables)


__all__ = ["DETAIL", "DOC", "SOURCE", "UNIT", "Column", "Record", "Result", "detail", "quantity"]
