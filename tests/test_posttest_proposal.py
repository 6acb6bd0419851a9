"""Proposed files (eftcli.posttest.proposal): the system file edited in place of its value
only (comments kept, the old value noted), keys added to their table, the result valid;
the flow table's flow column scaled, everything else kept."""

from __future__ import annotations

import tomllib

import numpy as np
import posttest_cases as pc
import pytest

from eftcli.config import load_system
from eftcli.errors import ConfigError
from eftcli.flowtable import read_flow_table
from eftcli.posttest.proposal import (
    proposed_flow_text,
    proposed_path,
    proposed_system_text,
    unified_diff,
)


def test_system_file_change_keeps_the_comment(tmp_path):
    text = proposed_system_text(pc.SYSTEM, {"servovalve.delay": 0.0061, "controller.p_gain": 0.83})
    data = tomllib.loads(text)
    assert data["servovalve"]["delay"] == 0.0061 and data["controller"]["p_gain"] == 0.83
    line = next(ln for ln in text.splitlines() if ln.startswith("delay"))
    assert "was 0.0052 (eft diagnose)" in line and "Eq. 4.6" in line  # the old comment is kept
    old = pc.SYSTEM.read_text().splitlines()
    new = text.splitlines()
    assert len(old) == len(new)
    assert sum(a != b for a, b in zip(old, new, strict=True)) == 2  # only the two lines


def test_missing_key_and_table_are_added(tmp_path):
    src = tmp_path / "s.toml"
    src.write_text(pc.SYSTEM.read_text().replace("constant_leakage = 0.0", "# no leak"))
    text = proposed_system_text(
        src, {"actuator.constant_leakage": 2.0, "evaluation.ratio_fn_min": 0.85}
    )
    path = tmp_path / "p.toml"
    path.write_text(text)
    cfg = load_system(path)
    assert cfg.require("actuator.constant_leakage") == 2.0
    assert cfg.require("evaluation.ratio_fn_min") == 0.85
    assert cfg.require("actuator.area") == 12.73  # the table it was added to is intact


def test_invalid_proposal_is_refused():
    with pytest.raises(ConfigError, match="beyond the plausible"):
        proposed_system_text(pc.SYSTEM, {"servovalve.delay": 5.2})  # ms for s


def test_flow_table_scaled(tmp_path):
    text = proposed_flow_text(pc.FLOW, 1.0204)
    path = tmp_path / "f.csv"
    path.write_text(text)
    new, old = read_flow_table(path), read_flow_table(pc.FLOW)
    np.testing.assert_allclose(new.flow, 1.0204 * old.flow, rtol=1e-5)
    np.testing.assert_array_equal(new.extrapolated, old.extrapolated)
    assert text.startswith("# eft diagnose: flow x 1.0204")


def test_paths_and_diff(tmp_path):
    assert proposed_path(pc.SYSTEM) == pc.SYSTEM.with_name("system.proposed.toml")
    assert proposed_path(pc.FLOW, tmp_path) == tmp_path / "table_4_2_flow.proposed.csv"
    diff = unified_diff(
        pc.SYSTEM, proposed_system_text(pc.SYSTEM, {"servovalve.delay": 0.0061}), "new.toml"
    )
    assert "-delay = 0.0052" in diff and "+delay = 0.0061" in diff
