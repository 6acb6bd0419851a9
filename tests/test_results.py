"""The result convention (eftcli.results): units and sources from field metadata, JSON dicts."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from eftcli.results import Column, Result, detail, quantity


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


@dataclass(frozen=True, kw_only=True)
class _Inner(Result):
    c: float = quantity("s", "", "a time")


@dataclass(frozen=True, kw_only=True)
class _Step(Result):
    gain: float = quantity("1/V", "Eq. A3.4", "a gain")
    twice: float = quantity("1/V", "", "derived: 2 gain", init=False)
    curve: np.ndarray = quantity("in", "", "a recorded array")
    pairs: tuple[tuple[float, float], ...] = quantity("rad/s", "", "pairs")
    inner: _Inner | None = quantity("", "", "a nested result")
    samples: np.ndarray | None = detail("kept in memory only")

    def __post_init__(self) -> None:
        object.__setattr__(self, "twice", 2.0 * self.gain)

    def tables(self):
        return {"data": {"x": Column(self.curve, "in"), "n": Column(np.arange(self.curve.size))}}


def _step() -> _Step:
    return _Step(
        gain=0.1,
        curve=np.array([1.0, 2.0]),
        pairs=((-1.0, 2.0), (3.0, 0.0)),
        inner=_Inner(c=0.5),
        samples=np.zeros(1000),
    )


def test_details_are_neither_in_the_dict_nor_recorded():
    r = _step()
    d = r.to_dict()
    assert "samples" not in d and "samples" not in _Step.units()
    assert d == {
        "gain": 0.1,
        "twice": 0.2,
        "curve": [1.0, 2.0],
        "pairs": [[-1.0, 2.0], [3.0, 0.0]],
        "inner": {"c": 0.5},
    }
    rec = r.to_record()
    assert rec.units == {
        "gain": "1/V",
        "twice": "1/V",
        "curve": "in",
        "pairs": "rad/s",
        "data.x": "in",
    }
    assert set(rec.tables) == {"data"} and list(rec.tables["data"]) == ["x", "n"]


def test_store_round_trip_by_attribute(tmp_path):
    from eftcli.store import read_version, record_result

    r = _step()
    store = tmp_path / "c.h5"
    record_result(store, "identify/thing", **r.to_record().kwargs())
    v = read_version(store, "identify/thing")
    assert v.units["data.x"] == "in" and v.units["gain"] == "1/V"
    back = _Step.from_version(v)
    assert back.gain == 0.1 and back.twice == 0.2
    assert isinstance(back.curve, np.ndarray) and back.curve.tolist() == [1.0, 2.0]
    assert back.pairs == ((-1.0, 2.0), (3.0, 0.0))
    assert back.inner == _Inner(c=0.5)
    assert back.samples is None  # details are not recorded
    # the JSON form (--out) reads back the same way
    assert _Step.from_dict(json.loads(json.dumps(r.to_dict()))).to_dict() == r.to_dict()


def test_value_in_converts_from_the_declared_unit():
    assert _Inner(c=0.0052).value_in("c", "ms") == 5.2
