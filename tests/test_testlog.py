"""The [campaign] table (eftcli.testlog): the test log's header, checked like the system file."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from eftcli.errors import ConfigError
from eftcli.pipeline import load_pipeline
from eftcli.testlog import TestLog, campaign_log, read_test_log

REPO = Path(__file__).resolve().parents[1]


def test_every_key_and_the_equipment(tmp_path: Path) -> None:
    import datetime

    table = {
        "test-id": "T-1",
        "date": datetime.date(2026, 12, 13),
        "operator": "A. Operator",
        "specimen": "cart",
        "laboratory": "bay 2",
        "supply-pressure": 2.7,
        "header-sha256": "ab" * 32,
        "notes": "first shakedown",
        "equipment": {
            "load cell": {
                "model": "LC-50",
                "serial": 4471,
                "calibration": datetime.date(2026, 6, 1),
            },
            "LVDT": {"note": "spare"},
        },
    }
    log = campaign_log(table, "f.toml: [campaign]", source="f.toml")
    assert (log.test_id, log.date, log.operator, log.supply_pressure) == (
        "T-1",
        "2026-12-13",
        "A. Operator",
        2.7,
    )
    assert [(e.name, e.serial, e.calibration, e.note) for e in log.equipment] == [
        ("load cell", "4471", "2026-06-01", ""),
        ("LVDT", "", "", "spare"),
    ]
    assert TestLog.from_dict(log.to_dict()) == log  # recorded and read back alike


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"operater": "x"}, "unknown key 'operater'; keys: test-id, date"),
        ({"operator": ["x"]}, "operator must be text"),
        ({"supply-pressure": 2650}, "supply-pressure = 2650: a supply pressure in ksi"),
        ({"supply-pressure": "2.65"}, "supply-pressure must be a number (ksi)"),
        ({"supply-pressure": 0}, "is positive"),
        ({"equipment": {"actuator": "MTS"}}, "equipment.actuator must be a table"),
        ({"equipment": {"actuator": {"serail": "1"}}}, "equipment.actuator: unknown key 'serail'"),
        ({"equipment": ["actuator"]}, "one table per item"),
    ],
)
def test_bad_tables_are_refused_naming_the_key(table, message) -> None:
    with pytest.raises(ConfigError, match="f.toml: \\[campaign\\]") as err:
        campaign_log(table, "f.toml: [campaign]")
    assert message in str(err.value)


def test_a_file_without_the_table_gives_blanks(tmp_path: Path) -> None:
    p = tmp_path / "x.toml"
    p.write_text('system = "s.toml"\n')
    log = read_test_log(p)
    assert log == TestLog(source=str(p)) and log.operator == "" and log.supply_pressure is None


def test_the_pipeline_file_checks_its_campaign_table(tmp_path: Path) -> None:
    pipe = tmp_path / "cart"
    shutil.copytree(REPO / "pipelines" / "sdof-cart", pipe)
    toml = pipe / "pipeline.toml"
    text = toml.read_text().replace("../../sample_data/", f"{REPO}/sample_data/")
    toml.write_text(text)
    p = load_pipeline(toml)
    assert p.campaign is not None and p.campaign.test_id == "SDOF-CART-DEMO"
    toml.write_text(text.replace('test-id = "SDOF-CART-DEMO"', 'test_id = "SDOF-CART-DEMO"'))
    with pytest.raises(ConfigError, match=r"pipeline.toml: \[campaign\]: unknown key 'test_id'"):
        load_pipeline(toml)
