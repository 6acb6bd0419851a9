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
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

#: Metadata keys of a :func:`quantity` field.
UNIT, SOURCE, DOC = "unit", "source", "doc"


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
        Passed to :func:`dataclasses.field` (``default``, ``default_factory``, ...).
    """
    return dataclasses.field(metadata={UNIT: unit, SOURCE: source, DOC: doc}, **kwargs)


def _jsonable(value: Any) -> Any:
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


class Result:
    """Mixin of a step's result dataclass: units from field metadata, a JSON-ready dict."""

    @classmethod
    def units(cls) -> dict[str, str]:
        """Unit of every field declared with :func:`quantity`, by field name."""
        return {
            f.name: f.metadata[UNIT]
            for f in dataclasses.fields(cls)  # type: ignore[arg-type]
            if UNIT in f.metadata
        }

    @classmethod
    def sources(cls) -> dict[str, str]:
        """Thesis source of every field that states one, by field name."""
        return {
            f.name: f.metadata[SOURCE]
            for f in dataclasses.fields(cls)  # type: ignore[arg-type]
            if f.metadata.get(SOURCE)
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of every field (numpy values as Python numbers and lists)."""
        return _jsonable(self)


__all__ = ["DOC", "SOURCE", "UNIT", "Result", "quantity"]
