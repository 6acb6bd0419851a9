"""Tests of the campaign report (eftcli.report) and `eft report`, incl. a real headless browser."""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from eftcli import store
from eftcli.cli.main import app
from eftcli.force_commands import make_sweep, write_command
from eftcli.report import STEPS, Report, build_report
from eftcli.report_findings import comparisons
from eftcli.store_import import import_files

REPO = Path(__file__).resolve().parents[1]
SYSTEM = REPO / "pipelines" / "sdof-cart" / "system.toml"
CHROMIUM = shutil.which("chromium") or (
    "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None
)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A campaign with ok, failed, missing, absent and stale steps and known warnings."""
    d = tmp_path_factory.mktemp("campaign")
    camp = d / "campaign.h5"
    # A lightly damped system: 1% < 2% must be warned about.
    text = SYSTEM.read_text().replace("damping = 0.024 ", "damping_ratio = 0.01 ")
    system = d / "system.toml"
    system.write_text(text)
    import_files(camp, "system", [system], inputs=[system])
    store.record_result(
        camp,
        "identify/valve",
        {"gain": 0.1, "natural_frequency_hz": 58.0, "damping_ratio": 0.8, "delay_ms": 4.4},
        units={"delay_ms": "ms"},
    )
    spool = np.round(np.linspace(-1, 1, 21), 1)
    flow = 1003.0 * spool / (1 + 0.9 * np.abs(spool))
    store.record_result(
        camp,
        "identify/flow",
        {"initial_flow_gain": 1003.0},
        tables={
            "flow": {
                "spool": spool,
                "flow": flow,
                "extrapolated": np.abs(spool) > 0.85,
                "run_1in": flow * 1.01,
            }
        },
    )
    fv = d / "free_vibration.csv"
    t = np.arange(0, 5, 0.01)
    fv.write_text(
        "time,displacement\n"
        + "".join(
            f"{a:.3f},{b:.6f}\n"
            for a, b in zip(t, np.exp(-0.2 * t) * np.cos(2 * np.pi * 1.58 * t), strict=True)
        )
    )
    store.record_result(
        camp, "identify/damping", {"damping_ratio": 0.02, "natural_frequency_hz": 1.58}, inputs=[fv]
    )
    cmd = d / "sweep.txt"
    write_command(cmd, make_sweep(2.0, 5.0, 8.0, 0.002).trace, "test sweep")
    import_files(camp, "commands/sweep", [cmd])
    store.record_result(
        camp,
        "check/sweep",
        {
            "verdict": "fail",
            "checks": [
                {
                    "name": "required spool opening",
                    "unit": "-",
                    "value": 0.72,
                    "limit": 0.6,
                    "margin": -0.2,
                    "passed": False,
                }
            ],
        },
        status="failed",
        note="required spool opening exceeds 60%",
        inputs=[cmd],
    )
    store.record_result(
        camp, "export/header", {}, status="missing", note="eft export header is not available"
    )
    tt = np.arange(0, 4, 0.005)
    store.record_result(
        camp,
        "rehearse/sweep",
        {"peak_spool": 0.5},
        tables={
            "rehearse": {
                "time": tt,
                "command": np.sin(tt),
                "force": 0.98 * np.sin(tt),
                "spool": 0.65 * np.sin(tt),
            }
        },
    )
    # A step whose input changes after it ran: stale.
    wobble = d / "wobble.csv"
    wobble.write_text("a\n1\n")
    store.record_result(
        camp,
        "identify/stiffness",
        {"stiffness": 3.96},
        units={"stiffness": "kip/in"},
        inputs=[wobble],
    )
    wobble.write_text("a\n2\n")
    return camp


@pytest.fixture(scope="module")
def built(campaign: Path) -> Report:
    """The report of the campaign, built once for the tests that read it."""
    return build_report(campaign)


@pytest.fixture(scope="module")
def report_file(campaign: Path) -> Path:
    out = campaign.parent / "report.html"
    res = CliRunner().invoke(app, ["report", str(campaign), "--out", str(out)])
    assert res.exit_code == 0, res.output
    return out


def test_warnings_first_and_each_kind_present(built: Report) -> None:
    rep = built
    html = rep.html
    first_step = html.index('data-step="system"')
    assert html.index('id="warnings"') < first_step
    messages = [f.message for f in rep.findings]
    assert any("1.00% of critical is below 2%" in m for m in messages)  # system damping 1%
    assert not any("2.00% of critical" in m for m in messages)  # 2% identified: not below
    assert any("simulated spool: spool opening 65%" in m for m in messages)
    assert any("72%" in m for m in messages)  # the failed capacity check's demand
    assert any(f.level == "error" and f.step == "check/sweep" for f in rep.findings)
    assert any("FAILED: required spool opening 0.72 - (limit 0.6)" in m for m in messages)
    stale = [f for f in rep.findings if "stale" in f.message]
    assert [f.step for f in stale] == ["identify/stiffness"]
    assert not any("peak_spool" in m for m in messages)  # 50%: no warning


def test_every_step_has_a_section_and_absent_ones_say_not_run(built: Report) -> None:
    rep = built
    status = {s.step: s.status for s in rep.sections}
    fixed = [p for p, _ in STEPS if not p.endswith("*")]
    assert set(fixed) <= set(status)
    assert status["export/header"] == "not run"  # recorded as missing
    assert status["design/gain"] == "not run"  # never recorded
    assert status["check/sweep"] == "failed" and status["identify/valve"] == "ok"
    sections = re.findall(
        r'<section class="step" id="([^"]+)" data-step="([^"]+)" data-status="([^"]+)"', rep.html
    )
    assert {s for _, s, _ in sections} >= set(fixed)
    assert {st for _, s, st in sections if s == "design/gain"} == {"not run"}
    figures = {s.step: s.figures for s in rep.sections}
    for step in (
        "identify/valve",
        "identify/flow",
        "identify/damping",
        "commands/sweep",
        "rehearse/sweep",
    ):
        assert figures[step] == 1, step
    assert rep.html.count("<img ") == sum(figures.values())


def test_self_contained(report_file: Path) -> None:
    html = report_file.read_text()
    srcs = re.findall(r'<img[^>]* src="([^"]+)"', html)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert not re.search(r'(src|href)="(https?:|//|file:)', html)
    assert "<link" not in html


def test_cli_report_refuses_to_overwrite(campaign: Path, report_file: Path) -> None:
    res = CliRunner().invoke(app, ["report", str(campaign), "--out", str(report_file)])
    assert res.exit_code == 2 and "exists" in res.output
    res = CliRunner().invoke(
        app,
        ["report", str(campaign.parent / "absent.h5"), "--out", str(campaign.parent / "x.html")],
    )
    assert res.exit_code == 2 and not (campaign.parent / "x.html").exists()


def _chromium(args: list[str], timeout: float = 60.0) -> subprocess.CompletedProcess:
    profile = tempfile.mkdtemp(prefix="eft-chromium-")
    try:
        return subprocess.run(
            [
                CHROMIUM,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                f"--user-data-dir={profile}",
                *args,
            ],
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    finally:
        shutil.rmtree(profile, ignore_errors=True)


@pytest.mark.skipif(CHROMIUM is None, reason="chromium (Debian package) is not installed")
def test_renders_in_headless_chromium(report_file: Path, tmp_path: Path) -> None:
    url = report_file.resolve().as_uri()
    dom = _chromium(["--virtual-time-budget=5000", "--dump-dom", url])
    assert dom.returncode == 0, dom.stderr[-2000:]
    html = report_file.read_text()
    n_img = html.count("<img ")
    # the page's own script marks each decoded image; every one must have rendered
    assert f'data-images="{n_img}:{n_img}"' in dom.stdout
    assert (
        dom.stdout.count('data-rendered="yes"') == n_img and 'data-rendered="no"' not in dom.stdout
    )
    for sid in re.findall(r'<section class="step" id="([^"]+)"', html):
        assert f'id="{sid}"' in dom.stdout
    # the page's script marks each section laid out with a visible heading
    n_sec = html.count('<section class="step"')
    assert n_sec >= len(STEPS) + 1  # every step and the warnings
    assert f'data-sections="{n_sec}:{n_sec}"' in dom.stdout
    shown = re.findall(r'<section class="step"[^>]*data-shown="(yes|no)"', dom.stdout)
    assert shown == ["yes"] * n_sec
    shot = tmp_path / "shot.png"
    res = _chromium(["--window-size=1100,2400", f"--screenshot={shot}", url])
    assert res.returncode == 0 and shot.is_file(), res.stderr[-2000:]
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)[..., :3]
    assert img.shape[0] >= 2000 and img.shape[1] >= 1000
    dark = (img.mean(axis=2) < 0.5).mean()
    assert 0.005 < dark < 0.5, dark  # text and figures drawn, not a blank (or black) page
    assert img.std() > 0.05


def test_comparison_table_units_and_sign(campaign: Path, built: Report) -> None:
    """Identified - system file, in the identified value's unit (ms for the valve delay)."""
    from eftcli.config import load_system

    td_ms = 1000.0 * load_system(SYSTEM).require("servovalve.delay")  # s in the system file
    rows = {(c.step, c.key): c for c in comparisons(store.current_versions(campaign))}
    delay = rows[("identify/valve", "delay_ms")]  # 4.4 ms identified
    assert delay.unit == "ms" and delay.system_value == pytest.approx(td_ms)
    assert delay.difference == pytest.approx(4.4 - td_ms)
    assert delay.relative == pytest.approx((4.4 - td_ms) / td_ms)
    assert td_ms > 4.4 / (1 - 0.1)  # the file's T_d is > 10% above 4.4 ms: a warning
    k = rows[("identify/stiffness", "stiffness")]
    assert k.difference == pytest.approx(0.0) and k.unit == "kip/in"
    zeta = rows[("identify/damping", "damping_ratio")]  # 2% identified, 1% in the system file
    assert zeta.difference == pytest.approx(0.01) and zeta.relative == pytest.approx(1.0)
    html = built.html
    table = html[html.index("Identified values against the system file") :]
    table = table[: table.index("</table>")]
    assert "<th>difference</th>" in table and "<th>relative</th>" in table
    rel = f"{100 * (4.4 - td_ms) / td_ms:+.1f}%"
    assert f"{4.4 - td_ms:+.4g}</td>" in table and rel in table and "+100.0%" in table
    messages = [f.message for f in built.findings]
    assert any("delay_ms 4.4 ms" in m and rel in m for m in messages)
    assert not any("identified stiffness" in m for m in messages)  # 0%: no warning


def test_comparison_never_mixes_units(tmp_path: Path) -> None:
    from eftcli.config import load_system

    camp = tmp_path / "c.h5"
    import_files(camp, "system", [SYSTEM], inputs=[SYSTEM])
    td = load_system(SYSTEM).require("servovalve.delay")  # s
    store.record_result(camp, "identify/valve", {"delay_ms": td + 0.0002}, units={"delay_ms": "s"})
    store.record_result(
        camp, "identify/stiffness", {"stiffness": 3.0}, units={"stiffness": "kip/ft"}
    )
    rows = {(c.step, c.key): c for c in comparisons(store.current_versions(camp))}
    assert rows[("identify/valve", "delay_ms")].difference == pytest.approx(0.0002)  # in s
    assert ("identify/stiffness", "stiffness") not in rows  # kip/ft: not comparable


def test_displacement_beyond_yield_or_half_stroke(tmp_path: Path) -> None:
    camp = tmp_path / "c.h5"
    system = REPO / "pipelines" / "one-story" / "system.toml"  # yield 1.16 in, stroke 10 in
    import_files(camp, "system", [system], inputs=[system])
    store.record_result(
        camp, "check/small", {"peak_displacement": 0.9}, units={"peak_displacement": "in"}
    )
    store.record_result(
        camp, "check/big", {"peak_displacement": -1.3}, units={"peak_displacement": "in"}
    )
    store.record_result(
        camp,
        "rehearse/huge",
        {"peak_displacement_expected": 5.5, "peak_displacement_simulated": 5.2},
        units={"peak_displacement_expected": "in", "peak_displacement_simulated": "in"},
    )
    found = build_report(camp).findings
    by_step = {}
    for f in found:
        by_step.setdefault(f.step, []).append(f)
    assert "check/small" not in by_step
    assert [f.level for f in by_step["check/big"]] == ["warning"]
    assert "1.3 in exceeds the yield displacement 1.16 in" in by_step["check/big"][0].message
    huge = {f.level: f.message for f in by_step["rehearse/huge"]}
    assert "half the actuator stroke 5 in" in huge["error"] and "5.5 in" in huge["error"]
