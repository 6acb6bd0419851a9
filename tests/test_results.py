"""The result convention (eftcli.results): units and sources from field metadata, JSON dicts."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from eftcli.results import Result, quantity


@dataclass(frozen=True)
class _Fit(Result):
    delay: float = quantity("s", "Eq. 4.6", "2 zeta/omega")
    gain: float = quantity("1/V", "", "servovalve gain")
    label: str = "fit"


def test_units_and_sources_come_from_the_fields():
    assert _Fit.units() == {"delay": "s", "gain": "1/V"}
    assert _Fit.sources() == {"delay": "Eq. 4.6"}


def test_to_dict_is_json_ready_and_marks_non_finite_values():
    d = _Fit(delay=np.float64(0.0052), gain=float("inf")).to_dict()
    assert d == {"delay": 0.0052, "gain": "inf", "label": "fit"}
    assert isinstance(d["delay"], float)
    json.dumps(d)
