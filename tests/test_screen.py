"""eft screen's library: the largest passing scale against a bisection with the capacity
check, the binding limit, mixed folders with bad files, and the CSV/HTML outputs."""

from __future__ import annotations

from dataclasses import replace

import pytest
import record_samples as rs
from conftest import SAMPLE_DATA, SDOF_SYSTEM

from eftcli.config import load_system
from eftcli.design.capacity import check_capacity
from eftcli.flowtable import FlowCurve
from eftcli.force_commands import make_command
from eftcli.records import read_record
from eftcli.records.at2 import write_at2
from eftcli.records.synthetic import synthetic_record
from eftcli.screen import (
    CSV_COLUMNS,
    find_records,
    largest_passing_scale,
    screen_records,
    to_csv,
    to_html,
)


def _bisection(cfg, cmd, flow, rel=1e-4):
    lo, hi = 0.0, 1.0
    while check_capacity(cfg, replace(cmd, samples=cmd.samples * hi), flow).passed:
        hi *= 2
    while hi - lo > rel * hi:
        mid = 0.5 * (lo + hi)
        if check_capacity(cfg, replace(cmd, samples=cmd.samples * mid), flow).passed:
            lo = mid
        else:
            hi = mid
    return lo, check_capacity(cfg, replace(cmd, samples=cmd.samples * hi), flow)


@pytest.mark.parametrize("flow", [None, FlowCurve.thesis_table_4_2()], ids=["linear", "table4.2"])
def test_largest_passing_scale_matches_a_bisection_with_the_check(flow):
    cfg = load_system(SDOF_SYSTEM)
    rec = read_record(SAMPLE_DATA / "elcentro.at2")
    cmd = make_command(rec, mass=cfg.require("structure.mass"), scale=1.0, end=15.0).trace
    found = largest_passing_scale(cfg, cmd, flow)
    ref, failing = _bisection(cfg, cmd, flow)
    assert found.scale == pytest.approx(ref, rel=0.005)
    assert found.scale <= ref * (1 + 1e-4)  # it passes: never above the bisection's boundary
    assert check_capacity(cfg, replace(cmd, samples=cmd.samples * found.scale), flow).passed
    failed = [i.name for i in failing.items if not i.passed]
    assert found.binding_limit in failed
    assert found.evaluations < 8


def test_no_scale_passes_when_the_damping_is_too_low(tmp_path):
    text = SDOF_SYSTEM.read_text().replace("damping = 0.024 ", "damping = 0.01 ")
    (tmp_path / "s.toml").write_text(text)
    cfg = load_system(tmp_path / "s.toml")
    cmd = make_command(synthetic_record(duration=5), mass=0.04, scale=1.0).trace
    found = largest_passing_scale(cfg, cmd)
    assert found.scale == 0 and found.binding_limit == "structural damping ratio"


def _folder(tmp_path):
    d = tmp_path / "records"
    (d / "sub").mkdir(parents=True)
    for i, pga in enumerate((0.1, 0.3)):
        write_at2(
            str(d / f"syn{i}.at2"), synthetic_record(duration=6, pga=pga, seed=i), ("T", "E, S, 0")
        )
    x = rs.signal(600, dt=0.01, peak=150.0)
    (d / "sub" / "k.V2").write_text("\n".join(rs.cosmos_channel(x, 0.01, 1, "360 Deg")) + "\n")
    (d / "bad.at2").write_text("not a record\n")
    (d / "notes.md").write_text("# not searched\n")
    return d


def test_screen_a_mixed_folder_with_a_bad_file(tmp_path):
    d = _folder(tmp_path)
    assert [p.name for p in find_records([d])] == ["bad.at2", "k.V2", "syn0.at2", "syn1.at2"]
    seen = []
    res = screen_records(
        [d], load_system(SDOF_SYSTEM), workers=1, on_progress=lambda k, n, p: seen.append((k, n))
    )
    assert res.files == 4 and res.failed == 1 and seen[-1] == (4, 4)
    good = [r for r in res.rows if not r.error]
    assert [r.max_pga_g for r in good] == sorted((r.max_pga_g for r in good), reverse=True)
    assert {r.format for r in good} == {"at2", "cosmos"}
    assert all(r.max_scale > 0 and r.binding_limit for r in good)
    assert res.rows[-1].error.startswith(str(d / "bad.at2"))
    csv = to_csv(res).splitlines()
    assert csv[0].split(",")[: len(CSV_COLUMNS)] == list(CSV_COLUMNS)
    assert len(csv) == 5
    assert "<table>" in to_html(res) and "bad.at2" in to_html(res)


def test_pool_gives_the_same_rows(tmp_path):
    d = _folder(tmp_path)
    cfg = load_system(SDOF_SYSTEM)
    one = screen_records([d], cfg, workers=1)
    two = screen_records([d], cfg, workers=2)
    assert to_csv(one) == to_csv(two)
