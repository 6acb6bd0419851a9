"""The system file: loading, derived quantities (Table 4.1 numbers) and validation errors."""

from __future__ import annotations

import pytest
from conftest import LINE_END_VARIANTS, line_end_variant

from eftcli.config import SCHEMA, from_dict, load_system, readiness
from eftcli.constants import G
from eftcli.errors import ConfigError, MissingKeyError


def test_table_4_1_system_derived_values(sdof_system):
    cfg = load_system(sdof_system)
    assert cfg.require("structure.mass") == pytest.approx(15.5 / G)
    # K_a = V_t/(4 beta_e) = 12.73*10/400 = 0.3182 in^3/ksi (Section 4.3, Eq. 4.7)
    assert cfg.require("actuator.compressibility") == pytest.approx(0.3182, abs=1e-3)
    # K_v = 616 sqrt(2.65) = 1003 in^3/s (Eq. 4.7)
    assert cfg.require("servovalve.flow_gain") == pytest.approx(1003, abs=0.5)
    # Natural frequency of the cart about 1.56-1.6 Hz (Section 5.1)
    assert 1.5 < cfg.natural_frequency_hz() < 1.65
    assert cfg.require("structure.damping_ratio") == pytest.approx(0.030, abs=0.002)
    assert cfg.spring == "precompressed"
    assert cfg.sha256 and len(cfg.sha256) == 64
    assert all(not missing for missing in readiness(cfg).values())


def test_damping_from_ratio_and_back():
    cfg = from_dict({"structure": {"mass": 0.04, "stiffness": 4.0, "damping_ratio": 0.05}})
    # c = 2 zeta sqrt(k m) = 2 x 0.05 x sqrt(0.16) = 0.04 kip*s/in (by hand)
    assert cfg.require("structure.damping") == pytest.approx(0.04, rel=1e-12)
    assert cfg.require("structure.damping_ratio") == 0.05
    # Table 4.1 / Section 4.4: W = 15.5 kip, k = 3.96 kip/in and c = 0.024 kip*s/in are
    # "about 3.0% of critical"; back from 3.0% the thesis's c within 1%.
    cart = from_dict({"structure": {"weight": 15.5, "stiffness": 3.96, "damping_ratio": 0.030}})
    assert cart.require("structure.damping") == pytest.approx(0.024, rel=0.01)


def test_derived_valve_gain_and_delay():
    cfg = from_dict(
        {
            "servovalve": {
                "lvdt_gain": 90.91,
                "max_stroke": 0.11,
                "spool_area": 0.3044,
                "pilot_flow_gain": 0.644,
            }
        }
    )
    assert cfg.require("servovalve.gain") == pytest.approx(0.1, rel=1e-3)  # Eq. 3.47
    assert cfg.require("servovalve.delay") == pytest.approx(0.0052, abs=1e-4)  # Eq. 4.6: 5.2 ms


def test_defaults():
    cfg = from_dict({})
    assert cfg.require("hydraulics.bulk_modulus") == 100.0
    assert cfg.require("compensation.alpha") == 0.1
    assert cfg.require("compensation.sample_period") == 0.0005
    assert cfg.require("actuator.constant_leakage") == 0.0


def test_missing_key_names_key_and_purpose():
    cfg = from_dict({"structure": {"stiffness": 4.0}}, source="s.toml")
    with pytest.raises(
        MissingKeyError, match=r"s.toml: \[structure\] mass .* required for make-command"
    ):
        cfg.require("structure.mass", "make-command")
    assert not cfg.has("structure.mass")
    assert cfg.optional("structure.mass") is None


@pytest.mark.parametrize(
    "data,match",
    [
        ({"structur": {}}, r"unknown table \[structur\]"),
        ({"structure": {"mas": 1.0}}, r"unknown key \[structure\] mas"),
        ({"structure": {"mass": -1.0}}, r"\[structure\] mass must be positive"),
        ({"structure": {"mass": 0.0}}, r"\[structure\] mass must be positive"),
        ({"structure": {"damping": float("nan")}}, r"\[structure\] damping must be finite"),
        ({"structure": {"stiffness": float("inf")}}, r"\[structure\] stiffness must be finite"),
        ({"actuator": {"area": "big"}}, r"\[actuator\] area must be a number"),
        ({"actuator": {"area": True}}, r"\[actuator\] area must be a number"),
        ({"structure": {"mass": 1.0, "weight": 386.1}}, "not both"),
        ({"structure": {"stiffness_2": 2.0}}, "needs precompression"),
        ({"structure": {"precompression": 1.0}}, "needs stiffness_2"),
    ],
)
def test_invalid_values(data, match):
    with pytest.raises(ConfigError, match=match):
        from_dict(data)


def test_malformed_toml_names_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[structure]\nmass = = 1\n")
    with pytest.raises(ConfigError, match=r"bad.toml: invalid TOML.*line 2"):
        load_system(p)


def test_schema_every_key_has_a_unit():
    for table, keys in SCHEMA.items():
        for key, spec in keys.items():
            assert spec.unit, f"{table}.{key}"


@pytest.mark.parametrize(
    "table,key,value",
    [
        ("hydraulics", "supply_pressure", 2650.0),  # psi typed for ksi
        ("servovalve", "rated_pressure", 1000.0),
        ("hydraulics", "bulk_modulus", 200000.0),
        ("servovalve", "delay", 5.0),  # ms typed for s
        ("controller", "d_gain", 0.2),
        ("compensation", "alpha", 1.0),
        ("compensation", "sample_period", 0.5),
        ("structure", "damping_ratio", 3.0),  # percent typed for a fraction
    ],
)
def test_implausible_values_are_unit_mistakes(table, key, value):
    with pytest.raises(
        ConfigError, match=rf"\[{table}\] {key} = {value:g} is beyond the plausible"
    ):
        from_dict({table: {key: value}})


def test_missing_key_names_the_alternative():
    cfg = from_dict({"structure": {"stiffness": 4.0}}, source="s.toml")
    with pytest.raises(MissingKeyError, match=r"mass .* or \[structure\] weight"):
        cfg.require("structure.mass", "make-command")


def test_consistency_of_valve_gain():
    from eftcli.config import consistency

    ok = from_dict({"servovalve": {"gain": 0.1, "lvdt_gain": 90.91, "max_stroke": 0.11}})
    assert consistency(ok) == []
    off = from_dict({"servovalve": {"gain": 0.5, "lvdt_gain": 90.91, "max_stroke": 0.11}})
    assert "imply" in consistency(off)[0]


# -- the validation boundary -------------------------------------------------------------------
@pytest.mark.parametrize(
    "replace,match",
    [
        (
            "weight = " + "9" * 400,
            r"\[structure\] weight = '9999.*\(400 characters\) is beyond the plausible 100000 kip",
        ),
        (
            "weight = 5e-324",
            r"\[structure\] weight = 4.94066e-324 is below the plausible 0.001 kip \(range 0.001 to 100000",
        ),
        ("weight = " + "9" * 4400, r"invalid TOML: Exceeds the limit \(4300 digits\)"),
        ("weight = -" + "9" * 400, r"\[structure\] weight must be positive"),
        ("weight = nan", r"weight must be finite"),
    ],
)
def test_numbers_beyond_their_physical_range_name_the_key_and_range(
    tmp_path, replace, match, sdof_system
):
    p = tmp_path / "s.toml"
    p.write_text(sdof_system.read_text().replace("weight = 15.5", replace))
    with pytest.raises(ConfigError, match=match):
        load_system(p)


def test_a_p_gain_of_zero_is_refused_not_called_ready(sdof_system, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(sdof_system.read_text().replace("p_gain = 0.8059", "p_gain = 0"))
    with pytest.raises(ConfigError, match=r"\[controller\] p_gain must be positive"):
        load_system(p)


def test_a_derived_value_is_held_to_its_range(sdof_system, tmp_path):
    """rated_pressure = 5e-324 made flow_gain = inf; both ends are refused now."""
    p = tmp_path / "s.toml"
    p.write_text(sdof_system.read_text().replace("rated_pressure = 1.0", "rated_pressure = 5e-324"))
    with pytest.raises(
        ConfigError, match=r"rated_pressure = 4.94066e-324 is below the plausible 0.05 ksi"
    ):
        load_system(p)
    cfg = from_dict(
        {
            "servovalve": {"initial_flow_gain": 9e5, "rated_pressure": 0.05},
            "hydraulics": {"supply_pressure": 20.0},
        }
    )
    with pytest.raises(
        ConfigError, match=r"flow_gain \(derived: .*\) = 1.8e\+07 is beyond the plausible 1e\+06"
    ):
        cfg.require("servovalve.flow_gain")


def test_nesting_thousands_deep_is_an_error_not_a_crash(tmp_path):
    for text in ("a = " + "[" * 5000 + "]" * 5000, "a = " + "{b=" * 3000 + "1" + "}" * 3000):
        p = tmp_path / "n.toml"
        p.write_text(text + "\n")
        with pytest.raises(ConfigError, match="nested too deeply"):
            load_system(p)


@pytest.mark.parametrize("variant", LINE_END_VARIANTS)
def test_bom_and_any_line_end_read_the_same(sdof_system, tmp_path, variant):
    data = line_end_variant(sdof_system.read_bytes(), variant)
    p = tmp_path / "s.toml"
    p.write_bytes(data)
    assert load_system(p).values == load_system(sdof_system).values


def test_every_unit_of_the_schema_has_a_range():
    from eftcli.config import UNIT_RANGES

    for table, keys in SCHEMA.items():
        for key, spec in keys.items():
            low, high = spec.bounds()
            assert spec.unit in UNIT_RANGES, (table, key, spec.unit)
            assert 0 < low < high, (table, key)


def test_system_record_round_trips_through_the_campaign_store(tmp_path, sdof_system):
    from typer.testing import CliRunner

    from eftcli.cli.main import app
    from eftcli.config import SystemRecord
    from eftcli.store import read_version

    camp = tmp_path / "campaign.h5"
    res = CliRunner().invoke(app, ["config", "check", str(sdof_system), "--store", str(camp)])
    assert res.exit_code == 0, res.output
    v = read_version(camp, "system")
    assert v.inputs[0].path == str(sdof_system)
    assert v.units["structure.mass"] == "kip*s^2/in" and v.units["natural_frequency_hz"] == "Hz"
    assert v.result["structure.weight"] == 15.5  # given
    assert v.result["structure.mass"] == pytest.approx(15.5 / 386.1)  # derived: m = W/g
    assert "structure.mass" in v.result["derived_keys"]
    assert "structure.weight" not in v.result["derived_keys"]
    back = SystemRecord.from_version(v)
    assert back == load_system(sdof_system).record()
    assert back.natural_frequency_hz == pytest.approx(1.5807, abs=1e-4)  # README: f_n


def test_limits_and_uncertainty_tables(sdof_system):
    cfg = load_system(sdof_system)
    # defaults: the interlocks are half the stroke and the capacity; the leakage range is
    # Eq. 4.8's 4-8 about the 5.5 of Section 4.5, scaled to the file's C_l
    assert cfg.require("limits.displacement_interlock") == 5.0
    assert cfg.require("limits.force_interlock") == 35.0
    assert cfg.require("uncertainty.leakage_min") == pytest.approx(4.0)
    assert cfg.require("uncertainty.leakage_max") == pytest.approx(8.0)
    assert cfg.require("compensation.command_factor") == 1.0
    given = from_dict(
        {
            "actuator": {"stroke": 10.0, "capacity": 35.0},
            "limits": {"displacement_interlock": 4.0, "force_interlock": 20.0},
            "uncertainty": {"supply_pressure": 0.04},
        }
    )
    assert given.require("limits.displacement_interlock") == 4.0
    assert given.require("limits.force_interlock") == 20.0
    assert given.require("uncertainty.supply_pressure") == 0.04
    for spec in (*SCHEMA["limits"].values(), *SCHEMA["uncertainty"].values()):
        assert spec.unit and spec.meaning and spec.source
    with pytest.raises(ConfigError, match=r"\[uncertainty\] supply_pressure = 4 is beyond"):
        from_dict({"uncertainty": {"supply_pressure": 4.0}})  # percent typed for a fraction
    with pytest.raises(ConfigError, match="unknown key"):
        from_dict({"limits": {"velocity": 30.0}})
