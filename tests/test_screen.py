"""eft screen's library: the largest passing scale against a bisection with eft check itself
(go_no_go: capacity, stability, content, signals, interlocks, the rehearsal), the binding row,
"no scale passes" for rows that do not depend on the scale, the robust column, mixed folders
with bad files, and the CSV/HTML outputs."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import record_samples as rs
from conftest import SAMPLE_DATA, SDOF_SYSTEM

from eftcli.config import load_system
from eftcli.data import Trace
from eftcli.design.capacity import check_capacity
from eftcli.design.gonogo import go_no_go
from eftcli.flowtable import FlowCurve
from eftcli.force_commands import make_command
from eftcli.records import read_record
from eftcli.records.at2 import write_at2
from eftcli.records.synthetic import synthetic_record
from eftcli.screen import (
    CSV_COLUMNS,
    ROBUST_COLUMNS,
    CheckOptions,
    ScreenOptions,
    columns,
    find_records,
    largest_passing_scale,
    screen_records,
    to_csv,
    to_html,
    utilisation,
)

TABLE = FlowCurve.thesis_table_4_2()
#: Only the flow curve is uncertain (+-2 %): two corners, so a robust check is 3 rehearsals.
FLOW_ONLY = (
    "\n[uncertainty]\nflow_curve = 0.02\ndelay = 0.0\nsupply_pressure = 0.0\n"
    "leakage_min = 5.5\nleakage_max = 5.5\ndamping = 0.0\n"
)


def _system(tmp_path, edit=lambda t: t, extra=""):
    p = tmp_path / "system.toml"
    p.write_text(edit(SDOF_SYSTEM.read_text()) + extra)
    return load_system(p)


def _elcentro(cfg, end=12.0):
    rec = read_record(SAMPLE_DATA / "elcentro.at2")
    return make_command(rec, mass=cfg.require("structure.mass"), scale=1.0, end=end).trace


def _scaled(cmd, s):
    return replace(cmd, samples=cmd.samples * s)


def _bisection(passes, rel=5e-4):
    """Largest passing scale by plain bisection on ``passes(scale)`` (from a passing start)."""
    lo, hi = 0.0, 1.0
    while passes(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > rel * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if passes(mid) else (lo, mid)
    return lo, hi


def _check(cfg, cmd, flow, **kw):
    return lambda s: go_no_go(cfg, _scaled(cmd, s), flow=flow, **kw).passed


@pytest.mark.parametrize("flow", [None, TABLE], ids=["linear", "table4.2"])
def test_largest_passing_scale_matches_a_bisection_with_eft_check(flow):
    cfg = load_system(SDOF_SYSTEM)
    cmd = _elcentro(cfg, end=8.0)
    found = largest_passing_scale(cfg, cmd, flow)
    ref, above = _bisection(_check(cfg, cmd, flow))
    assert found.scale == pytest.approx(ref, rel=0.005)
    assert found.scale < above  # it passes: never above the bisection's failing scale
    assert go_no_go(cfg, _scaled(cmd, found.scale), flow=flow).verdict == "pass"
    failing = go_no_go(cfg, _scaled(cmd, above), flow=flow)
    assert found.binding_limit in [i.name for i in failing.items if not i.passed]
    assert found.checks == 1 and found.capacity_checks <= 12  # the capacity rows bind here
    assert found.resolution <= 0.002


def test_capacity_rows_are_the_rows_of_eft_check():
    # the search takes a failing capacity row for a failing eft check: the same numbers
    cfg = load_system(SDOF_SYSTEM)
    cmd = _elcentro(cfg)
    for flow in (None, TABLE):
        for s in (0.5, 1.3):
            cap = check_capacity(cfg, _scaled(cmd, s), flow)
            full = {i.name: i for i in go_no_go(cfg, _scaled(cmd, s), flow=flow).items}
            for i in cap.items:
                assert (full[i.name].value, full[i.name].limit) == (i.value, i.limit)


@pytest.mark.parametrize(
    ("edit", "extra", "binding"),
    [
        (lambda t: t, "\n[limits]\nforce_interlock = 6.0\n", "rehearsed actuator force"),
        (
            lambda t: t.replace("velocity_sensitivity = 0.196", "velocity_sensitivity = 0.5"),
            "",
            "velocity transducer voltage",
        ),
    ],
    ids=["force-interlock", "velocity-transducer"],
)
def test_a_row_beyond_the_capacity_rows_binds(tmp_path, edit, extra, binding):
    # a rehearsed force against a 6 kip interlock, a 0.5 V/(in/s) transducer on a 10 V ADC:
    # the capacity rows alone pass a scale that eft check fails
    cfg = _system(tmp_path, edit, extra)
    cmd = _elcentro(cfg, end=8.0)
    check = _check(cfg, cmd, None)
    cap_lo, _ = _bisection(lambda s: check_capacity(cfg, _scaled(cmd, s)).passed, rel=1e-3)
    assert not check(cap_lo)
    found = largest_passing_scale(cfg, cmd)
    ref, above = _bisection(check)
    assert found.scale == pytest.approx(ref, rel=0.005) and found.scale < above
    assert check(found.scale)
    assert found.binding_limit == binding
    assert binding in [i.name for i in go_no_go(cfg, _scaled(cmd, above)).items if not i.passed]


def test_no_scale_passes_when_the_p_gain_is_above_the_loop_limit(tmp_path):
    cfg = _system(tmp_path, lambda t: t.replace("p_gain = 0.8059 ", "p_gain = 1.0 "))
    cmd = _elcentro(cfg, end=6.0)
    found = largest_passing_scale(cfg, cmd)
    assert not found.passes and math.isnan(found.scale)
    assert found.binding_limit == "controller P gain (stability of the loop as run)"
    assert found.no_scale.startswith("no scale passes: controller P gain")
    assert found.checks <= 3
    for s in (1e-3, 0.1, 1.0):  # the check itself fails at every scale, for that row
        res = go_no_go(cfg, _scaled(cmd, s))
        assert not next(i for i in res.items if i.name == found.binding_limit).passed


def test_no_scale_passes_with_energy_above_the_compensation_band():
    # a command with a 30 Hz component: its share of energy above 20 Hz is the same at any scale
    cfg = load_system(SDOF_SYSTEM)
    t = np.arange(0, 6.0, 0.002)
    env = np.sin(np.pi * t / t[-1]) ** 2
    f = 0.5 * env * (np.sin(2 * np.pi * 1.5 * t) + 0.3 * np.sin(2 * np.pi * 30 * t))
    found = largest_passing_scale(cfg, Trace(f, 0.002, "kip", name="force"))
    assert not found.passes and found.binding_limit == "command energy above 20 Hz"
    assert found.checks == 2  # at the capacity end, then at the vanishing scale


def test_no_scale_passes_when_the_damping_is_too_low(tmp_path):
    cfg = _system(tmp_path, lambda t: t.replace("damping = 0.024 ", "damping = 0.01 "))
    cmd = make_command(synthetic_record(duration=5), mass=0.04, scale=1.0).trace
    found = largest_passing_scale(cfg, cmd)
    assert not found.passes and found.binding_limit == "structural damping ratio"
    assert found.checks == 0  # a capacity row: no rehearsal needed


def test_robust_scale_passes_the_robust_check_and_names_its_corner(tmp_path):
    cfg = _system(tmp_path, extra=FLOW_ONLY)
    cmd = _elcentro(cfg, end=8.0)
    found = largest_passing_scale(cfg, cmd, TABLE, check=CheckOptions(robust=True), workers=1)
    assert found.passes and found.scale_robust < found.scale
    at = go_no_go(cfg, _scaled(cmd, found.scale_robust), flow=TABLE, robust=True, workers=1)
    assert at.verdict == "pass"
    above = go_no_go(
        cfg, _scaled(cmd, found.scale_robust * 1.002), flow=TABLE, robust=True, workers=1
    )
    assert above.verdict != "pass"
    row = above.robust_row(found.binding_limit_robust)
    assert row is not None and row.worst_margin < 0
    assert found.binding_corner_robust == row.worst_corner == "flow +2%"


def test_adapter_levels_agree_with_the_checks():
    cfg = load_system(SDOF_SYSTEM)
    cmd = _elcentro(cfg, end=6.0)
    u = utilisation(cfg, cmd, None, 2.0, level="capacity")
    assert u.verdict == check_capacity(cfg, _scaled(cmd, 2.0)).verdict == "fail"
    assert {r.name for r in u.failed()} == {
        i.name for i in check_capacity(cfg, _scaled(cmd, 2.0)).items if not i.passed
    }
    n = utilisation(cfg, cmd, None, 0.5, level="nominal")
    res = go_no_go(cfg, _scaled(cmd, 0.5))
    assert n.verdict == res.verdict == "pass" and len(n.rows) == len(res.items)
    assert n.ratio() < 1


def _folder(tmp_path):
    d = tmp_path / "records"
    (d / "sub").mkdir(parents=True)
    for i, pga in enumerate((0.1, 0.3)):
        write_at2(
            str(d / f"syn{i}.at2"),
            synthetic_record(duration=6, dt=0.005, pga=pga, seed=i),
            ("T", "E, S, 0"),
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
    cfg = load_system(SDOF_SYSTEM)
    res = screen_records([d], cfg, workers=1, on_progress=lambda k, n, p: seen.append((k, n)))
    assert res.files == 4 and res.failed == 1 and seen[-1] == (4, 4)
    good = [r for r in res.rows if not r.error]
    passing = [r for r in good if not r.no_scale]
    # syn0 passes; syn1 (0.005 s noise) and the COSMOS excerpt hold too much above 20 Hz
    assert [p.rsplit("/", 1)[-1] for p in (r.file for r in passing)] == ["syn0.at2"]
    assert {r.binding_limit for r in good if r.no_scale} == {"command energy above 20 Hz"}
    assert [r.max_pga_g for r in passing] == sorted((r.max_pga_g for r in passing), reverse=True)
    assert {r.format for r in good} == {"at2", "cosmos"}
    assert all(r.binding_limit and r.checks >= 1 for r in good)
    for r in passing:  # every screened scale passes eft check, read as the screen reads it
        cmd = make_command(read_record(r.file), mass=cfg.require("structure.mass"), scale=1.0)
        assert go_no_go(cfg, _scaled(cmd.trace, r.max_scale)).passed
    assert res.rows[-1].error.startswith(str(d / "bad.at2"))
    csv = to_csv(res).splitlines()
    assert csv[0].split(",") == list(columns(res))
    assert not set(ROBUST_COLUMNS) & set(csv[0].split(","))
    assert len(csv) == 5
    assert "<table>" in to_html(res) and "bad.at2" in to_html(res)


def test_screen_robust_columns(tmp_path):
    d = tmp_path / "r"
    d.mkdir()
    write_at2(str(d / "a.at2"), synthetic_record(duration=5, pga=0.2, seed=3), ("T", "E, S, 0"))
    cfg = _system(tmp_path, extra=FLOW_ONLY)
    opts = ScreenOptions(check=CheckOptions(robust=True))
    res = screen_records([d], cfg, TABLE, opts, workers=1)
    (row,) = res.rows
    head = to_csv(res).splitlines()[0].split(",")
    assert head == list(CSV_COLUMNS) and set(ROBUST_COLUMNS) <= set(head)
    assert row.max_scale_robust <= row.max_scale and row.binding_corner_robust
    assert row.max_pga_g_robust == pytest.approx(
        row.max_pga_g * row.max_scale_robust / row.max_scale
    )


def test_pool_gives_the_same_rows(tmp_path):
    d = _folder(tmp_path)
    cfg = load_system(SDOF_SYSTEM)
    one = screen_records([d], cfg, workers=1)
    two = screen_records([d], cfg, workers=2)
    assert to_csv(one) == to_csv(two)
