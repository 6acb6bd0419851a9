"""Capacity check of Appendix 3 ("Match Test and Equipment Capacity")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from eftcli.config import from_dict, load_system
from eftcli.data import Trace
from eftcli.design.capacity import check_capacity, required_spool
from eftcli.errors import MissingKeyError
from eftcli.flowtable import FlowCurve
from eftcli.force_commands import make_sweep


def sweep(amplitude):
    return make_sweep(amplitude, 10.0, 32.0, 0.002).trace


def by_name(result):
    return {i.name: i for i in result.items}


def test_two_kip_sweep_needs_about_55_percent_opening(sdof_system):
    # Sections 6.3/6.4: the 2.0 kip sinesweep required about 55% spool opening.
    r = check_capacity(load_system(sdof_system), sweep(2.0), FlowCurve.thesis_table_4_2())
    items = by_name(r)
    assert 0.50 < items["required spool opening"].value < 0.60
    assert r.passed and r.verdict == "pass"
    # The peak velocity is near the structure's resonance (1.56 Hz reached at t = 5 s).
    assert 4.0 < items["peak structural velocity"].time < 7.5
    assert items["command voltage"].value == pytest.approx(0.25 * 2.0, rel=1e-6)
    # The 0.5 kip sweep needs about a quarter of it (linear structure in that range).
    small = by_name(
        check_capacity(load_system(sdof_system), sweep(0.5), FlowCurve.thesis_table_4_2())
    )
    assert (
        small["required spool opening"].value < 0.3 * items["required spool opening"].value + 0.05
    )


def test_larger_sweep_exceeds_velocity_and_opening_limits(sdof_system):
    r = check_capacity(load_system(sdof_system), sweep(3.0), FlowCurve.thesis_table_4_2())
    items = by_name(r)
    assert not r.passed and r.verdict == "fail"
    assert not items["peak structural velocity"].passed
    assert not items["required spool opening"].passed
    assert items["peak effective force"].passed and items["command voltage"].passed
    assert items["required spool opening"].margin < 0


def test_force_and_voltage_limits_and_damping():
    cfg = from_dict(
        {
            "structure": {"mass": 0.04, "stiffness": 3.96, "damping_ratio": 0.01},
            "actuator": {"area": 12.73, "capacity": 35.0},
            "servovalve": {"rated_flow": 90.0, "rated_pressure": 1.0, "flow_gain": 1003.0},
            "hydraulics": {"supply_pressure": 2.65},
            "controller": {"force_conversion": 0.5},
        }
    )
    t = np.arange(0, 2, 0.002)
    force = Trace(25.0 * np.sin(2 * math.pi * 8 * t) * np.sin(np.pi * t / 2), 0.002, "kip")
    items = by_name(check_capacity(cfg, force))
    assert not items["peak effective force"].passed  # 25 > 17.5 kip
    assert not items["command voltage"].passed  # 12.5 > 10 V
    assert not items["structural damping ratio"].passed  # 1% < 2%
    assert items["structural damping ratio"].margin == pytest.approx(-0.5)


def test_required_spool_eq_6_1():
    lin = FlowCurve.linear(1000.0)
    a, ps = 10.0, 3.0
    v = np.array([0.0, 10.0, -10.0, 10.0, 10.0])
    f = np.array([5.0, 0.0, 0.0, 15.0, 30.0])
    x = required_spool(f, v, a, ps, lin)
    assert x[0] == 0.0
    assert x[1] == pytest.approx(0.1) and x[2] == pytest.approx(-0.1)
    assert x[3] == pytest.approx(0.1 / math.sqrt(1 - 15.0 / 30.0))  # load-pressure influence
    assert math.isinf(x[4])  # the force equals A P_s: no opening passes the flow
    # Beyond the table the opening is extrapolated (> 1), never clipped to look safe.
    assert required_spool(np.array([0.0]), np.array([150.0]), a, ps, lin)[0] == pytest.approx(1.5)


def test_missing_keys_name_the_key():
    cfg = from_dict(
        {
            "structure": {"mass": 0.04, "stiffness": 3.96, "damping": 0.024},
            "actuator": {"area": 12.73},
        }
    )
    with pytest.raises(MissingKeyError, match="supply_pressure|rated_flow"):
        check_capacity(cfg, Trace(np.zeros(5), 0.01, "kip"))


def test_result_json(sdof_system):
    import json

    r = check_capacity(load_system(sdof_system), sweep(0.5))
    d = r.to_dict()
    json.dumps(d, allow_nan=False)
    # The five checks of Appendix 3 in its order, then no step at either end of the command,
    # then the actuator stroke (the system file gives it; counts were 5, then 7, as checks
    # were added).
    assert d["flow_curve"] == "linear K_v" and len(d["checks"]) == 8
    assert [c["name"] for c in d["checks"]] == [
        "peak effective force",
        "peak structural velocity",
        "required spool opening",
        "command voltage",
        "structural damping ratio",
        "force at command start",
        "force at command end",
        "peak structural displacement",
    ]


def test_displacement_beyond_half_the_stroke_fails(sdof_system):
    """A command that would drive the cart past the actuator's +-5 in travel is refused."""
    cfg = load_system(sdof_system)
    r = check_capacity(cfg, sweep(0.5))
    item = {c.name: c for c in r.items}["peak structural displacement"]
    assert item.limit == pytest.approx(5.0) and item.passed
    # A slow 14 kip push (quasi-static, well below the 17.5 kip force limit): beyond the 1 in
    # precompression the stiffness is 2 kip/in, so x = 1 + (14 - 3.96)/2 = 6.0 in > 5 in.
    t = np.arange(0, 20.0, 0.002)
    f = 14.0 * np.sin(np.pi * t / t[-1]) ** 2
    r = check_capacity(cfg, Trace(f, 0.002, "kip"))
    item = {c.name: c for c in r.items}["peak structural displacement"]
    assert item.value > 5.0 and not item.passed and not r.passed


def test_a_step_at_either_end_of_the_command_fails(sdof_system):
    cfg = load_system(sdof_system)
    base = sweep(0.5)
    assert check_capacity(cfg, base).passed  # starts and ends at exactly 0
    for where, k in (("start", 0), ("end", -1)):
        f = base.samples.copy()
        f[k] = 0.05  # a 50 lb step: small against every Appendix 3 limit
        r = check_capacity(cfg, Trace(f, base.dt, "kip"))
        items = by_name(r)
        assert not r.passed and r.verdict == "fail"
        assert [i.name for i in r.items if not i.passed] == [f"force at command {where}"]
        assert items[f"force at command {where}"].value == pytest.approx(0.05)
        assert items[f"force at command {where}"].time == pytest.approx(float(base.times()[k]))
    # A negative step is a step too; a rounding residue far below 1 lbf is not.
    f = base.samples.copy()
    f[0], f[-1] = -0.05, 1e-9
    items = by_name(check_capacity(cfg, Trace(f, base.dt, "kip")))
    assert not items["force at command start"].passed
    assert items["force at command end"].passed


def test_required_spool_beyond_the_measured_table_fails(sdof_system):
    """An identified table marks the points no run covered (Table A3.1 extrapolates beyond
    them): a required opening there fails, even below the 60% limit."""
    cfg = load_system(sdof_system)
    t42 = FlowCurve.thesis_table_4_2()
    measured_to_03 = FlowCurve(t42.spool, t42.flow, np.abs(t42.spool) > 0.3 + 1e-9)
    r = check_capacity(cfg, sweep(2.0), measured_to_03)
    item = by_name(r)["required spool opening within the measured flow table"]
    assert item.limit == pytest.approx(0.3) and item.value > 0.3 and not item.passed
    assert by_name(r)["required spool opening"].passed  # below 60%
    r2 = check_capacity(cfg, sweep(2.0), t42)  # Table 4.2: measured to 0.8
    assert by_name(r2)["required spool opening within the measured flow table"].passed
    # without extrapolation marks (or without a table) there is no such row
    assert "required spool opening within the measured flow table" not in by_name(
        check_capacity(cfg, sweep(1.0), FlowCurve(t42.spool, t42.flow))
    )


def test_displacement_interlock_of_the_system_file(sdof_system):
    from pathlib import Path

    text = Path(sdof_system).read_text() + "\n[limits]\ndisplacement_interlock = 1.0\n"
    import tomllib

    cfg = from_dict(tomllib.loads(text))
    item = by_name(check_capacity(cfg, sweep(0.5)))["peak structural displacement"]
    assert item.limit == 1.0 and "interlock" in item.rule
