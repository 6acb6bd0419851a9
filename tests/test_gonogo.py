"""The go/no-go of ``eft check`` (eftcli.design.gonogo): stability of the loop as run,
rehearsal with the DSP start-up, signals, interlocks, command content, robust corners."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from eftcli.cli.main import app
from eftcli.config import load_system
from eftcli.data import Trace
from eftcli.design.gonogo import GoNoGo, Uncertainty, go_no_go
from eftcli.flowtable import FlowCurve, read_flow_table
from eftcli.force_commands import make_command, make_sweep, write_command
from eftcli.records import read_record

ROOT = Path(__file__).resolve().parents[1]
CART = ROOT / "pipelines" / "sdof-cart" / "system.toml"
ONE_STORY = ROOT / "pipelines" / "one-story" / "system.toml"
TABLE_4_2 = ROOT / "sample_data" / "sdof-cart" / "table_4_2_flow.csv"
runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def system(tmp_path, base=CART, extra="", **values) -> Path:
    """A copy of a shipped system file with ``key = value`` lines replaced and text appended."""
    text = base.read_text()
    for key, value in values.items():
        text, n = re.subn(rf"(?m)^{key}\s*=.*$", f"{key} = {value!r}", text)
        assert n == 1, key
    p = tmp_path / f"system_{len(list(tmp_path.glob('system_*')))}.toml"
    p.write_text(text + "\n" + extra)
    return p


def failed(result) -> list[str]:
    return sorted(i.name for i in result.items if not i.passed)


def row(result, name):
    return next(i for i in result.items if i.name == name)


@pytest.fixture(scope="module")
def elcentro_15s():
    p = ROOT.parent / "shared" / "records" / "I-ELC180.AT2"
    if not p.is_file():
        pytest.skip("../shared/records/I-ELC180.AT2 not available")
    return read_record(p)


def _elcentro(rec, pga, end=15.0):
    cfg = load_system(CART)
    return make_command(rec, mass=cfg.require("structure.mass"), pga=pga, start=0, end=end).trace


def test_cart_with_el_centro_035g_passes_and_the_robust_check_names_a_corner(elcentro_15s):
    cfg = load_system(CART)
    cmd = _elcentro(elcentro_15s, 0.35)
    flow = read_flow_table(TABLE_4_2)
    nominal = go_no_go(cfg, cmd, flow=flow)
    assert nominal.verdict == "pass" and failed(nominal) == []
    assert nominal.rehearsal.startup == 10.0 and nominal.rehearsal.startup_growth < 1e-3
    # The robust check on the strong part (the 30-s record's timing is benchmarks/bench_check.py)
    strong = _elcentro(elcentro_15s, 0.35, end=6.0)
    robust = go_no_go(cfg, strong, flow=flow, robust=True, startup=2.0)
    assert len(robust.corners) == 32 and robust.verdict == "marginal"
    d = robust.to_dict()
    assert d["verdict"] == "marginal" and d["robust"]["first_to_break"]
    for r in d["checks"]:
        assert {"worst_value", "worst_corner", "worst_margin"} <= set(r), r["name"]
    # The required opening is largest at low supply pressure with less flow (Section 7.1.2) ...
    spool = robust.robust_row("required spool opening")
    assert "pressure -8%" in spool.worst_corner and "flow -2%" in spool.worst_corner
    # ... and over-compensation (more flow than the compensator's curve) drives the cart's
    # 3%-damped structural mode unstable (Section 5.6.2): the corner that breaks first.
    name = "compensated structural damping (fraction of the structure's own)"
    damping = robust.robust_row(name)
    assert damping.worst_value < 0 and "flow +2%" in damping.worst_corner
    assert "pressure +8%" in damping.worst_corner
    assert robust.reasons[0].startswith(name) and " at flow +2%" in robust.reasons[0]


def test_cart_at_038g_fails_on_a_4_in_displacement_interlock(tmp_path, elcentro_15s):
    cfg = load_system(system(tmp_path, extra="[limits]\ndisplacement_interlock = 4.0\n"))
    res = go_no_go(cfg, _elcentro(elcentro_15s, 0.38))
    assert res.verdict == "fail"
    disp = row(res, "peak structural displacement")
    assert not disp.passed and disp.limit == 4.0 and disp.value == pytest.approx(4.01, abs=0.01)
    assert "interlock" in disp.rule
    # Without the interlock the default is half the 10 in stroke, and 0.38 g passes.
    default = go_no_go(load_system(CART), _elcentro(elcentro_15s, 0.38))
    assert row(default, "peak structural displacement").limit == 5.0
    assert default.verdict == "pass"


def test_a_velocity_transducer_that_saturates_the_adc_fails_with_its_voltage(tmp_path):
    """The P510 reads 0.196 V/(in/s); a 0.582 V/(in/s) transducer (Eq. 6.2's S_v of the thesis's
    first set-up) puts 3 times the voltage on the ADC."""
    cmd = tmp_path / "sweep.txt"
    write_command(cmd, make_sweep(2.0, 10.0, 16.0, 0.002).trace, "2 kip sweep to 10 Hz")
    ok = go_no_go(load_system(CART), make_sweep(2.0, 10.0, 16.0, 0.002).trace)
    v_ok = row(ok, "velocity transducer voltage")
    assert v_ok.passed and v_ok.value == pytest.approx(0.196 * ok.rehearsal.peak_velocity, rel=0.05)
    bad = system(tmp_path, velocity_sensitivity=0.582)
    out = tmp_path / "check.json"
    r = invoke("check", cmd, "--config", bad, "--out", out)
    assert r.exit_code == 1, r.output
    d = json.loads(out.read_text())
    v = next(c for c in d["checks"] if c["name"] == "velocity transducer voltage")
    assert v["passed"] is False and v["value"] > 10.0 and v["unit"] == "V"
    assert v["value"] == pytest.approx(0.582 / 0.196 * v_ok.value, rel=0.05)
    assert "velocity transducer voltage" in r.output and "EXCEEDED" in r.output


def test_a_20_hz_square_wave_fails_on_rehearsed_force_rate_and_content():
    """17.15 kip is 49% of the 35 kip actuator: the Appendix 3 force check passes, but the
    rehearsed actuator overshoots its capacity (Section 5.1.2: the servovalve mode)."""
    t = np.arange(0, 2.0 + 1e-9, 0.002)
    sq = 17.15 * np.sign(np.sin(2 * np.pi * 20 * t + 1e-9))
    sq[0] = sq[-1] = 0.0
    res = go_no_go(load_system(CART), Trace(sq, 0.002, "kip", name="force"))
    assert res.verdict == "fail"
    assert row(res, "peak effective force").passed
    bad = set(failed(res))
    assert {"command rate of change", "command energy above 20 Hz"} <= bad
    assert "rehearsed actuator force" in bad and res.rehearsal.peak_force > 35.0
    # A 20 Hz square wave puts 1 - 8/pi^2 of its energy in its harmonics (closed form).
    assert row(res, "command energy above 20 Hz").value == pytest.approx(1 - 8 / np.pi**2, rel=0.02)


def test_a_step_inside_a_command_fails_check_warns_in_show_and_simulate_refuses(tmp_path):
    s = np.zeros(1001)
    s[1:-1] = (
        3.0  # [0, 3, 3, ..., 3, 0] kip: steps right after the first sample and before the last
    )
    p = tmp_path / "step.txt"
    write_command(p, Trace(s, 0.002, "kip"), "a step")
    res = go_no_go(load_system(CART), Trace(s, 0.002, "kip"))
    rate = row(res, "command rate of change")
    assert not rate.passed and rate.value == pytest.approx(1500.0) and rate.time == 0.002
    shown = invoke("show", p)
    assert shown.exit_code == 0 and "jumps at 0.002 s" in shown.output
    sim = invoke("simulate", p, "--config", CART, "--out", tmp_path / "s.h5")
    assert sim.exit_code == 2 and "jumps" in sim.output and "--allow-step" in sim.output


@pytest.mark.parametrize("factor", [1 / 3.85, 0.001, 1000.0], ids=["gpm", "x0.001", "x1000"])
def test_flow_tables_in_other_units_are_refused_everywhere(tmp_path, factor):
    c = FlowCurve.thesis_table_4_2()
    flow = tmp_path / "flow.csv"
    flow.write_text(
        "spool,flow\n"
        + "".join(
            f"{float(s)!r},{float(q) * factor!r}\n" for s, q in zip(c.spool, c.flow, strict=True)
        )
    )
    cmd = tmp_path / "sweep.txt"
    write_command(cmd, make_sweep(0.5, 10.0, 2.0, 0.002).trace, "sweep")
    out = tmp_path / "never"
    for args in (
        ("check", cmd, "--config", CART, "--flow", flow, "--out", out),
        ("simulate", cmd, "--config", CART, "--flow", flow, "--out", out),
        ("export", "header", flow, "--config", CART, "--out", out),
    ):
        r = invoke(*args)
        assert r.exit_code == 2, (args[0], r.output)
        assert "flow.csv" in r.output and "K_v" in r.output and "Traceback" not in r.output
        assert not out.exists()


def test_a_p_gain_above_the_limit_fails_with_the_limit_and_the_advice(tmp_path):
    cmd = tmp_path / "sweep.txt"
    write_command(cmd, make_sweep(0.5, 10.0, 2.0, 0.002).trace, "sweep")
    out = tmp_path / "check.json"
    r = invoke("check", cmd, "--config", system(tmp_path, p_gain=0.95), "--out", out)
    assert r.exit_code == 1, r.output
    d = json.loads(out.read_text())
    p = next(c for c in d["checks"] if "P gain" in c["name"])
    assert p["passed"] is False and p["value"] == 0.95
    assert p["limit"] == pytest.approx(0.875, abs=0.005)  # PD model, C_l = 5.5 (cart)
    for words in ("G_p at most 0.87", "leakage C_l >=", "D gain G_d >=", "start-up"):
        assert words in p["rule"], p["rule"]
    assert d["verdict"] == "fail" and "P gain" in d["reasons"][0]
    # The start-up rehearsal (no compensation for 10 s) shows the same instability.
    grow = next(c for c in d["checks"] if c["name"].startswith("rehearsed start-up"))
    assert grow["passed"] is False and grow["value"] > 100


def test_the_one_story_demo_is_stable_in_its_own_simulator():
    """G_p = 1.0 with the needle-valve leakage (Section 6.6.1): the P gain row passes and the
    10 s start-up without compensation lets the disturbance die out."""
    cfg = load_system(ONE_STORY)
    res = go_no_go(cfg, make_sweep(1.0, 10.0, 4.0, 0.002).trace)
    p = row(res, "controller P gain (stability of the loop as run)")
    assert p.passed and p.value == 1.0 and p.limit > 1.1
    assert row(res, "rehearsed start-up growth (no compensation)").value < 1e-3
    assert res.verdict == "pass", failed(res)


def test_header_check_refuses_a_header_that_disagrees(tmp_path):
    from eftcli.export.header import export_header

    curve = FlowCurve.thesis_table_4_2()
    cmd = make_sweep(0.5, 10.0, 2.0, 0.002).trace
    good = tmp_path / "good.h"
    export_header(curve, load_system(CART), good)
    res = go_no_go(load_system(CART), cmd, flow=curve, header=good)
    assert row(res, "DSP header good.h matches the system file").passed
    other = tmp_path / "other.h"  # exported for a controller at G_p = 1.0
    export_header(curve, load_system(system(tmp_path, p_gain=1.0)), other)
    bad = go_no_go(load_system(CART), cmd, flow=curve, header=other)
    hdr = row(bad, "DSP header other.h matches the system file")
    # G_p and, through the controller lead G_d/G_p, the lead time Tl_DEF
    assert not hdr.passed and hdr.value == 2.0 and bad.verdict == "fail"
    assert "EFT_GP (Gp of main()) is 1 in the header, 0.8059" in hdr.rule and "Tl_DEF" in hdr.rule
    # The thesis's own header defines none of the constants: every one of them disagrees.
    thesis_like = tmp_path / "thesis.h"
    thesis_like.write_text(
        "\n".join(ln for ln in good.read_text().splitlines() if "#define EFT_" not in ln)
    )
    none = go_no_go(load_system(CART), cmd, header=thesis_like)
    h = row(none, "DSP header thesis.h matches the system file")
    assert h.value == 6.0 and "EFT_GP (Gp of main()) is not defined" in h.rule


def test_uncertainty_defaults_and_overrides(tmp_path):
    u = Uncertainty.from_config(load_system(CART))
    assert (u.flow_curve, u.delay, u.supply_pressure, u.damping) == (0.02, 0.001, 0.08, 0.1)
    assert (u.leakage_min, u.leakage_max) == pytest.approx((4.0, 8.0))  # Eq. 4.8 for C_l = 5.5
    one = Uncertainty.from_config(load_system(ONE_STORY))
    assert (one.leakage_min, one.leakage_max) == pytest.approx((27 * 4 / 5.5, 27 * 8 / 5.5))
    custom = system(tmp_path, extra="[uncertainty]\nsupply_pressure = 0.04\nleakage_min = 5.0\n")
    u2 = Uncertainty.from_config(load_system(custom), leakage_range=None)
    assert u2.supply_pressure == 0.04 and u2.leakage_min == 5.0 and len(u2.corners()) == 32
    assert Uncertainty.from_config(load_system(CART), (2.0, 3.0)).leakage_max == 3.0


def test_cli_robust_marginal_exits_1_unless_accepted(tmp_path):
    from eftcli.store import current_versions

    cmd = tmp_path / "sweep.txt"
    write_command(cmd, make_sweep(0.5, 10.0, 2.0, 0.002).trace, "sweep")
    out = tmp_path / "check.json"
    store = tmp_path / "campaign.h5"
    # only the flow curve and the supply pressure vary: 4 corners
    fixed = "[uncertainty]\ndelay = 0.0\ndamping = 0.0\nleakage_min = 5.5\nleakage_max = 5.5\n"
    sys = system(tmp_path, extra=fixed)
    r = invoke("check", cmd, "--config", sys, "--robust", "--out", out, "--store", store)
    assert r.exit_code == 1, r.output
    assert "verdict: marginal" in r.output and "worst corner" in r.output
    d = json.loads(out.read_text())
    assert d["verdict"] == "marginal" and d["robust"]["corners"] == 4
    # a valve passing 2% more flow at 8% more pressure over-compensates the cart by 6%
    assert "flow +2%, pressure +8%" in d["robust"]["first_to_break"]
    p = next(c for c in d["checks"] if "P gain" in c["name"])
    assert p["passed"] and {"worst_value", "worst_corner"} <= set(p)
    v = current_versions(store)["check/sweep"]
    assert v.status == "failed" and v.result["verdict"] == "marginal" and v.result["reasons"]
    # read back by attribute, from check.json and from the campaign file alike
    for back in (GoNoGo.from_dict(d), GoNoGo.from_version(v)):
        assert back.verdict == "marginal" and list(back.reasons) == d["reasons"]
        assert len(back.corners) == 4 and back.corners_failed == d["robust"]["corners_failed"]
        assert back.first_to_break == d["robust"]["first_to_break"]
        row = back.robust_row(p["name"])
        assert (row.worst_value, row.worst_corner) == (p["worst_value"], p["worst_corner"])
        assert [i.passed for i in back.items] == [c["passed"] for c in d["checks"]]
        assert back.stability.limit == d["stability"]["limit"]
        assert back.to_dict() == d  # check.json's keys and values, unchanged
    ok = invoke("check", cmd, "--config", sys, "--robust", "--accept-marginal")
    assert ok.exit_code == 0 and "verdict: marginal" in ok.output


def test_an_uncertainty_of_zero_is_not_varied():
    assert len(Uncertainty(0.02, 0.0, 0.08, 5.5, 5.5, 0.0).corners()) == 4
    assert len(Uncertainty(0.0, 0.0, 0.0, 5.5, 5.5, 0.0).corners()) == 1
