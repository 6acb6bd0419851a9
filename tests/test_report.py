"""Tests of the campaign report (eftcli.report, eftcli.report_sections, eftcli.report_findings)
and `eft report`, on campaigns made by the commands themselves (`eft run` on the shipped
sample runs, then one command that fails its check), with a real headless browser.
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from eftcli import store
from eftcli.cli.main import app
from eftcli.report import build_report
from eftcli.report_findings import comparisons, read_campaign
from eftcli.report_sections import SECTIONS, result_type
from eftcli.results import Result, quantity
from eftcli.testlog import read_test_log

# The campaign is built once per module; its tests share the worker that built it.
pytestmark = pytest.mark.xdist_group("report")

REPO = Path(__file__).resolve().parents[1]
CART = REPO / "pipelines" / "sdof-cart"
CHROMIUM = shutil.which("chromium") or (
    "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None
)
CAMPAIGN = """
[campaign]
test-id = "LAB-TEST-7"
date = 2026-12-13
operator = "A. Operator"
specimen = "the Table 4.1 cart"
supply-pressure = 2.71
header-sha256 = "{sha}"

[campaign.equipment."load cell"]
model = "LC-50"
serial = "SN-4471"
calibration = 2026-06-01
"""


def eft(*args: str) -> tuple[int, str]:
    res = CliRunner().invoke(app, list(args))
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        raise res.exception
    return res.exit_code, res.output


def _edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new)


@dataclass(frozen=True)
class Lab:
    root: Path
    build: Path
    pipe: Path
    printed: str  # what `eft report` printed

    @property
    def store(self) -> Path:
        return self.build / "campaign.h5"


@pytest.fixture(scope="module")
def lab(tmp_path_factory: pytest.TempPathFactory) -> Lab:
    """The sdof-cart pipeline on the shipped sample runs (shorter commands), run by `eft run`;
    then a third command (a 30 kip sweep) whose check fails, and `eft report` by hand."""
    root = tmp_path_factory.mktemp("lab")
    pipe = root / "pipelines" / "cart"
    pipe.mkdir(parents=True)
    shutil.copy(CART / "system.toml", pipe / "system.toml")
    text = (
        (CART / "pipeline.toml").read_text().replace("../../sample_data/", f"{REPO}/sample_data/")
    )
    # the 2-kip sweep shorter; the record and the shakedown sweep as their recorded tests
    text = _edit(
        text,
        "amplitude = 2.0\nf-max = 10\nduration = 32\n",
        "amplitude = 2.0\nf-max = 10\nduration = 6\n",
    )
    text = re.sub(r"\n\[campaign\]\n.*?\nspecimen = [^\n]*\n", "\n", text, flags=re.S)  # ours below
    assert "[campaign]" not in text and "[synth.valve-sweep]" in text
    (pipe / "pipeline.toml").write_text(text + CAMPAIGN.format(sha="0" * 64))
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(root)
        code, out = eft("run", "cart")
        assert code == 0, out
        shutil.copy(root / "build/cart/report.html", root / "build/cart/go.html")
        shutil.copy(root / "build/cart/eft_nonlinear.h", root / "eft_nonlinear.h")
        text += "\n[commands.big]\n# 30 kip: beyond half the 35 kip actuator\namplitude = 30.0\nf-max = 5\nduration = 4\n"
        (pipe / "pipeline.toml").write_text(text + CAMPAIGN.format(sha="0" * 64))
        code, out = eft("run", "cart")
        assert code == 1 and "[check/big] a capacity limit is exceeded" in out, out
        # the report runs after the failed check, and leads with its NO-GO
        assert "report: build/cart/report.html" in out
        assert 'data-verdict="no-go"' in (root / "build/cart/report.html").read_text()
        code, out = eft(
            "report", "build/cart/campaign.h5", "--log", "pipelines/cart/pipeline.toml",
            "--out", "build/cart/nogo.html",
        )  # fmt: skip
        assert code == 0, out
        assert "big: NO-GO" in out and "record: GO" in out
    return Lab(root, root / "build" / "cart", pipe, out)


@pytest.fixture(scope="module")
def nogo(lab: Lab) -> str:
    return (lab.build / "nogo.html").read_text()


def _sections(html: str) -> dict[str, tuple[str, str]]:
    """``{step: (data-status, inner HTML)}`` of each section of the page."""
    out = {}
    for m in re.finditer(
        r'<section class="step" id="[^"]+" data-step="([^"]+)"(?: data-status="([^"]*)")?>(.*?)</section>',
        html,
        re.S,
    ):
        out[m.group(1)] = (m.group(2) or "", m.group(3))
    return out


def test_first_screen_gives_the_verdict_of_each_command_with_its_reasons(lab, nogo) -> None:
    check = json.loads((lab.build / "check-big.json").read_text())
    assert check["verdict"] == "fail" and check["reasons"]
    verdict = nogo[nogo.index('<section id="verdict"') :]
    verdict = verdict[: verdict.index("</section>")]
    cards = {
        cmd: word
        for word, cmd in re.findall(
            r'data-word="([^"]+)"><span class="word">[^<]+</span><a[^>]*>([^<]+)</a>', verdict
        )
    }
    assert cards == {
        "big": "NO-GO",
        "record": "GO",
        "shakedown": "GO",
        "sweep": "GO",
        "elcentro-01": "PASS",  # the recorded tests, evaluated
        "shakedown-01": "FAIL",
    }
    for reason in check["reasons"][:2]:  # the check's own words, first screen
        assert html.escape(reason) in verdict
    # the verdict comes before the navigation, the test log and the warnings
    assert nogo.index('id="verdict"') < nogo.index("<nav>") < nogo.index('id="testlog"')
    assert nogo.index('id="testlog"') < nogo.index('id="warnings"')
    go = (lab.build / "go.html").read_text()
    assert 'data-verdict="go"' in go and 'data-verdict="no-go"' in nogo


def test_no_green_badge_beside_a_failed_number(lab, nogo) -> None:
    sections = _sections(nogo)
    assert sections["check/big"][0] == "failed" and sections["commands/big"][0] == "error"
    assert sections["check/record"][0] == "ok"
    for step, (status, inner) in sections.items():
        if 'class="badge ok"' in inner or status == "ok":
            assert 'class="fail"' not in inner and 'class="marg"' not in inner, step
            assert "UNSTABLE" not in inner and "NO-GO" not in inner, step
    # every failed row of the failed check is red, with its value and limit
    check = json.loads((lab.build / "check-big.json").read_text())
    inner = sections["check/big"][1]
    failed = [r for r in check["checks"] if not r["passed"]]
    assert inner.count('<td class="fail">FAIL</td>') == len(failed) > 0
    assert inner.count('<td class="pass">ok</td>') == len(check["checks"]) - len(failed)


def test_an_unstable_loop_is_a_failure_not_an_ok(tmp_path: Path) -> None:
    """G_p = 1.0 on the cart: the loop as run is unstable (limit 0.8746 at G_p = 0.8059)."""
    system = tmp_path / "system.toml"
    system.write_text(_edit((CART / "system.toml").read_text(), "p_gain = 0.8059", "p_gain = 1.0"))
    camp = tmp_path / "c.h5"
    assert eft("config", "check", str(system), "--store", str(camp))[0] == 0
    code, out = eft(
        "design",
        "gain",
        "--config",
        str(system),
        "--out",
        str(tmp_path / "g.json"),
        "--store",
        str(camp),
    )
    assert code == 0, out
    gain = json.loads((tmp_path / "g.json").read_text())
    assert gain["stable"] is False and gain["p_gain_margin"] < 0
    rep = build_report(camp)
    status, inner = _sections(rep.html)["design/gain"]
    assert status == "error" and 'class="badge ok"' not in inner
    assert (
        f"{100 * gain['p_gain_margin']:+.1f}%" in inner
        and '<td class="fail">UNSTABLE</td>' in inner
    )
    errors = [f.message for f in rep.findings if f.level == "error" and f.step == "design/gain"]
    assert errors and f"{gain['p_gain_limit']:.4g}" in errors[0]
    # the margin is that of the loop as run, not of the P-only Routh limit
    p_only = (gain["max_p_gain"] - gain["p_gain"]) / gain["max_p_gain"]
    assert f"{100 * p_only:+.1f}%" not in inner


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
                "--hide-scrollbars",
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
def test_no_go_is_visible_without_scrolling_in_headless_chromium(lab, tmp_path: Path) -> None:
    page = lab.build / "nogo.html"
    url = page.resolve().as_uri()
    dom = _chromium(["--window-size=1400,900", "--virtual-time-budget=5000", "--dump-dom", url])
    assert dom.returncode == 0, dom.stderr[-2000:]
    m = re.search(r'<section id="verdict"[^>]*>', dom.stdout)
    assert m is not None
    tag = m.group(0)
    # the page's script: the verdict box lies inside the window's viewport (of a 1400x900
    # window; headless Chromium keeps part of the window's height for itself)
    assert 'data-visible="yes"' in tag, tag
    top, bottom, width, height = (
        int(x) for x in re.search(r'data-box="([^"]+)"', tag).group(1).split(":")
    )
    assert width == 1400 and 600 < height <= 900 and 0 <= top < bottom <= height
    # every figure decoded and every section laid out
    html = page.read_text()
    n_img = html.count("<img ")
    assert n_img >= 8 and f'data-images="{n_img}:{n_img}"' in dom.stdout
    n_sec = html.count('<section class="step"')
    assert f'data-sections="{n_sec}:{n_sec}"' in dom.stdout
    # and independently of the script: the red of the NO-GO card is on the first screen
    shot = tmp_path / "first.png"
    res = _chromium(["--window-size=1400,900", f"--screenshot={shot}", url])
    assert res.returncode == 0 and shot.is_file(), res.stderr[-2000:]
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)[..., :3]
    assert img.shape[:2] == (900, 1400)
    red = np.abs(img - np.array([0xB0, 0x00, 0x20]) / 255).max(axis=2) < 0.08
    green = np.abs(img - np.array([0x2A, 0x7A, 0x2A]) / 255).max(axis=2) < 0.08
    assert red.sum() > 300 and green.sum() > 300  # the NO-GO card and the two GO cards
    rows = np.flatnonzero(red.any(axis=1))
    # the NO-GO card (the first red) in the upper half; the red of the failed shakedown
    # test's card below it still on the first screen: no scrolling needed for either
    assert rows.min() < 450 and rows.max() < 900


def test_numbers_are_the_commands_own(lab, nogo) -> None:
    """The report's values are those the commands wrote (their JSON), read by attribute."""
    valve = json.loads((lab.build / "valve.json").read_text())
    damping = json.loads((lab.build / "damping.json").read_text())
    gain = json.loads((lab.build / "gain.json").read_text())
    sections = _sections(nogo)
    from eftcli.report_html import fmt

    inner = sections["identify/valve"][1]
    for key in ("gain", "natural_frequency_hz", "damping_ratio", "delay_ms", "fit_rms_error"):
        assert f'<td>{key}</td><td class="num">{fmt(valve[key])}</td>' in inner, key
    inner = sections["identify/damping"][1]
    lo, hi = damping["confidence_95"]["damping_ratio"]
    assert f"<td>confidence_95.damping_ratio</td><td>[{fmt(lo, 4)}, {fmt(hi, 4)}]</td>" in inner
    inner = sections["design/gain"][1]
    assert f'<td class="num">{fmt(gain["p_gain_limit"])}</td>' in inner
    assert f"{100 * gain['p_gain_margin']:+.1f}%" in inner
    rows = {
        r["name"]: r for r in json.loads((lab.build / "check-record.json").read_text())["checks"]
    }
    inner = sections["check/record"][1]
    for name, row in rows.items():
        cell = f'<td>{html.escape(name)}</td><td class="num">{fmt(row["value"])}</td>'
        assert cell in inner, name
    # the identified delay against the system file's 5.2 ms, in ms
    camp = read_campaign(store.current_versions(lab.store), result_type)
    delay = next(c for c in comparisons(camp) if c.key == "delay_ms")
    assert delay.unit == "ms" and delay.system_value == pytest.approx(5.2)
    assert delay.difference == pytest.approx(valve["delay_ms"] - 5.2)


def test_figures_are_the_commands_figures_and_every_one_is_drawn(lab, nogo) -> None:
    sections = _sections(nogo)
    for step in (
        "identify/valve", "identify/flow", "identify/stiffness", "identify/damping",
        "design/gain", "commands/record", "commands/sweep", "commands/big",
        "commands/shakedown", "rehearse/record", "rehearse/sweep", "rehearse/shakedown",
    ):  # fmt: skip
        assert sections[step][1].count("<img ") == 1, step
    assert sections["rehearse/big"][0] == "not run"  # downstream of the failed check
    for step in ("evaluate/elcentro-01", "evaluate/shakedown-01"):
        assert sections[step][1].count("<img ") == 3, step
    assert sections["diagnose/shakedown-01"][1].count("<img ") == 1
    assert nogo.count("<img ") == 12 + 2 * 3 + 1 and "figure not drawn" not in nogo
    # the figure of each step is the very file its command drew (--plot), unchanged
    import base64

    for step, png in (
        ("identify/valve", "valve.png"),
        ("rehearse/sweep", "rehearse/sweep.png"),
        ("diagnose/shakedown-01", "tests/shakedown-01/diagnosis.png"),
    ):
        src = re.search(r'src="data:image/png;base64,([^"]+)"', sections[step][1]).group(1)
        assert base64.b64decode(src) == (lab.build / png).read_bytes(), step
    # the table eft report prints says the same
    for step in ("identify/valve", "rehearse/sweep"):
        assert re.search(rf"{re.escape(step)}\s*.\s*ok\s*.\s*1", lab.printed), step


def test_a_figure_whose_file_changed_is_drawn_from_the_campaign_file(lab, tmp_path: Path) -> None:
    """The report draws the figure with the command's function from the result read back:
    where the --plot file changed or is gone, its drawing is the command's, pixel for pixel
    but for the rounding of the recorded values."""
    import base64
    import io

    import matplotlib.image as mpimg

    build = tmp_path / "build" / "cart"
    shutil.copytree(lab.build, build)
    (build / "valve.png").write_bytes(b"not the figure")  # changed since it was recorded
    (build / "gain.png").unlink()  # gone
    rep = build_report(build / "campaign.h5", base=tmp_path)  # the copy's recorded paths
    sections = _sections(rep.html)

    def image(step: str) -> bytes:
        return base64.b64decode(re.search(r'base64,([^"]+)"', sections[step][1]).group(1))

    assert image("identify/flow") == (lab.build / "flow.png").read_bytes()  # unchanged: the file
    for step, name in (("identify/valve", "valve.png"), ("design/gain", "gain.png")):
        drawn = mpimg.imread(io.BytesIO(image(step)))
        written = mpimg.imread(lab.build / name)  # what the command drew
        assert drawn.shape == written.shape, step
        assert np.abs(drawn - written).mean() < 0.002, step
    assert not any(
        f.level == "error" and f.step.startswith(("identify", "design")) for f in rep.findings
    )


def test_a_figure_that_fails_is_an_error_shown(lab, tmp_path: Path) -> None:
    """A damping result imported without its records (eft store add of its JSON) cannot be
    drawn: the report says so in the section and as an error, and the CLI prints it."""
    camp = tmp_path / "c.h5"
    code, out = eft("store", "add", str(camp), "identify/damping", str(lab.build / "damping.json"))
    assert code == 0, out
    code, out = eft("report", str(camp), "--out", str(tmp_path / "r.html"))
    assert code == 0 and "error (identify/damping): figure not drawn" in out
    status, inner = _sections((tmp_path / "r.html").read_text())["identify/damping"]
    assert status == "error" and "no measured and fitted records" in inner


def test_test_log_header_from_the_campaign_table(lab, nogo) -> None:
    log = nogo[nogo.index('id="testlog"') :]
    log = log[: log.index("</section>")]
    for text in (
        "LAB-TEST-7",
        "2026-12-13",
        "A. Operator",
        "the Table 4.1 cart",
        "LC-50",
        "SN-4471",
        "2026-06-01",
    ):
        assert f">{text}<" in log, text
    assert (
        '<td class="num">2.71</td>' in log and '<td class="num">2.65</td>' in log
    )  # measured, design
    assert log.count('class="blank"') >= 20  # laboratory, serials, calibrations, initials...
    # the header was not exported again after the failed check: nothing to compare with
    assert store.read_version(lab.store, "export/header").status == "missing"
    assert '<td class="fail">NOT EXPORTED</td>' in log
    assert "error (export/header): the DSP was compiled with a header" in lab.printed
    printed = " ".join(lab.printed.split())  # the console wraps long lines
    assert "but the current header is not exported: not run: check/big failed" in printed
    exported = [
        v for v in store.list_versions(lab.store) if v.step == "export/header" and v.outputs
    ]
    sha = next(o.sha256 for o in exported[-1].outputs if o.path.endswith("eft_nonlinear.h"))
    # the same header as exported: "same"; no [campaign] table: blanks to fill in
    camp = lab.root / "header.h5"
    assert (
        eft("store", "add", str(camp), "export/header", str(lab.root / "eft_nonlinear.h"))[0] == 0
    )
    same = lab.root / "same.toml"
    same.write_text(CAMPAIGN.format(sha=sha))
    rep = build_report(camp, log=read_test_log(same))
    assert '<td class="pass">same</td>' in rep.html
    assert not any("compiled with a header" in f.message for f in rep.findings)
    # another header compiled (all zeros): DIFFERENT, an error naming the exported file
    other = lab.root / "other.toml"
    other.write_text(CAMPAIGN.format(sha="0" * 64))
    rep = build_report(camp, log=read_test_log(other))
    assert f">{sha}<" in rep.html and '<td class="fail">DIFFERENT</td>' in rep.html
    assert any(
        "compiled with a header" in f.message and "eft_nonlinear.h" in f.message
        for f in rep.findings
    )
    blank = build_report(camp).html
    head = blank[blank.index('id="testlog"') :]
    assert (
        "LAB-TEST-7" not in head and head[: head.index("</section>")].count('class="blank"') >= 30
    )


@dataclass(frozen=True)
class _Evaluated(Result):
    ratio_fn: float = quantity("-", "Fig. 5.13", "force/command Fourier ratio near f_n")
    verdict: str = quantity("", "", "pass or fail")


def test_a_new_step_kind_plugs_in_with_one_section_declaration(lab, tmp_path: Path) -> None:
    from eftcli.plots import new_figure
    from eftcli.report_findings import Finding
    from eftcli.report_sections import FigureSpec, Section, register_section

    def figure(result, step, camp):
        fig, axes = new_figure(1, 1)
        axes[0, 0].plot([0, 1], [result.ratio_fn, result.ratio_fn])
        return fig

    def assess(result, step, camp):
        return [] if result.verdict == "pass" else [Finding("error", step, "the test fails")]

    camp = tmp_path / "c.h5"
    for name, r in (("one", _Evaluated(0.98, "pass")), ("two", _Evaluated(0.71, "fail"))):
        store.record_result(camp, f"inspect/{name}", **r.to_record().kwargs())
    declared = register_section(
        Section(
            "inspect/*",
            "Inspected test",
            result=_Evaluated,
            figures=(FigureSpec(figure, "ratio"),),
            assess=assess,
            group="Inspections",
        )
    )
    try:
        with pytest.raises(Exception, match="declared twice"):
            register_section(Section("inspect/*", "again"))
        rep = build_report(camp)
    finally:
        SECTIONS.remove(declared)
    status = {s.step: (s.status, s.figures) for s in rep.sections}
    assert status["inspect/one"] == ("ok", 1) and status["inspect/two"] == ("error", 1)
    assert rep.html.index('id="g-s-Inspections"') < rep.html.index('data-step="inspect/one"')
    assert '<td>ratio_fn</td><td class="num">0.71</td><td>-</td><td>Fig. 5.13</td>' in rep.html
    assert any(f.step == "inspect/two" and f.level == "error" for f in rep.findings)


def test_tests_sections_show_each_evaluated_test(lab, nogo) -> None:
    """The Tests sections: the numbers and verdict of each evaluation as `eft evaluate` wrote
    them, a FAIL badge (never green) beside the failed shakedown, its diagnosis with the
    evidence and the ratio before and after the change, the command's own figures."""
    import base64

    from eftcli.report_html import fmt

    sections = _sections(nogo)
    ev = json.loads((lab.build / "tests/shakedown-01/evaluation.json").read_text())
    status, inner = sections["evaluate/shakedown-01"]
    assert ev["verdict"] == "fail" and status == "error"
    assert '<span class="badge error">FAIL</span>' in inner and "badge ok" not in inner
    for key in ("rms_tracking_error", "peak_tracking_error", "ratio_fn", "ratio_low",
                "ratio_low_expected", "phase_fn", "peak_spool_measured"):  # fmt: skip
        assert f'<td class="num">{fmt(ev[key])}</td>' in inner, key
    disp = next(r for r in ev["responses"] if r["quantity_name"] == "displacement")
    row = "".join(
        f'<td class="num">{fmt(disp[k])}</td>'
        for k in ("peak_measured", "peak_expected", "peak_simulated")
    )
    assert row in inner
    failed = [c for c in ev["checks"] if not c["ok"]]
    assert inner.count('<td class="fail">FAIL</td>') == len(failed) == 2
    assert inner.count('<td class="pass">ok</td>') == len(ev["checks"]) - len(failed)
    assert f'<td class="num">{fmt(ev["tail"]["frequency"])}</td>' in inner  # after the command
    for name in ("tracking", "response", "force_velocity"):  # the files eft evaluate drew
        png = (lab.build / f"tests/shakedown-01/evaluation_{name}.png").read_bytes()
        assert base64.b64encode(png).decode() in inner, name
    good = sections["evaluate/elcentro-01"]
    assert good[0] == "ok" and '<span class="badge ok">PASS</span>' in good[1]
    # the diagnosis: the finding, its evidence, the proposed change, the ratio before/after
    dg = json.loads((lab.build / "tests/shakedown-01/diagnosis.json").read_text())
    status, inner = sections["diagnose/shakedown-01"]
    (finding,) = dg["findings"]
    assert finding["cause"] == "delay_undercompensated" and status == "warning"
    assert html.escape(finding["evidence"]) in inner
    assert f"<td>{fmt(finding['current'], 5)} -&gt; {fmt(finding['proposed'], 5)}</td>" in inner
    for r in dg["ratios"]:
        assert f'<td>{r["label"]}</td><td class="num">{fmt(r["ratio_fn"])}</td>' in inner
    assert "No file proposed" in inner and dg["proposed_files"] == {}
    # the warnings list both, errors first
    messages = [(f.level, f.step) for f in _findings(nogo)]
    assert ("error", "evaluate/shakedown-01") in messages
    assert ("warning", "diagnose/shakedown-01") in messages
    # drawn again from the campaign file (--redraw): the same figures, none missing
    rep = build_report(lab.store, redraw=True)
    counts = {s.step: s.figures for s in rep.sections}
    assert counts["evaluate/shakedown-01"] == 3 and counts["diagnose/shakedown-01"] == 1
    assert not any("figure not drawn" in f.message for f in rep.findings)


def _findings(page: str):
    from eftcli.report_findings import Finding

    items = re.findall(r'<li class="(error|warning|info)">[^:]+: \[([^\]]+)\] ', page)
    return [Finding(level, step, "") for level, step in items]


def test_findings_from_real_outputs(lab, tmp_path: Path) -> None:
    """Damping below 2% (a system file of 1%), a stale step, displacement beyond yield."""
    camp = tmp_path / "c.h5"
    system = tmp_path / "system.toml"
    system.write_text(
        _edit((CART / "system.toml").read_text(), "damping = 0.024 ", "damping_ratio = 0.01 ")
    )
    assert eft("config", "check", str(system), "--store", str(camp))[0] == 0
    fv = tmp_path / "fv.csv"
    shutil.copy(REPO / "sample_data/sdof-cart/free_vibration.csv", fv)
    static = REPO / "sample_data/sdof-cart/static_load.csv"
    code, out = eft(
        "identify",
        "stiffness",
        str(static),
        "--bilinear",
        "--out",
        str(tmp_path / "k.json"),
        "--store",
        str(camp),
    )
    assert code == 0, out
    code, out = eft(
        "identify", "damping", str(fv), "--weight", "15.5", "--stiffness-from", str(tmp_path / "k.json"),
        "--out", str(tmp_path / "d.json"), "--store", str(camp),
    )  # fmt: skip
    assert code == 0, out
    lines = fv.read_text().splitlines()
    lines[3] = lines[3] + "1"
    fv.write_text("\n".join(lines) + "\n")  # changed after the fit: stale
    one_story = tmp_path / "one.h5"  # yield displacement 1.16 in; the cart's record check
    code, _ = eft(
        "config", "check", str(REPO / "pipelines/one-story/system.toml"), "--store", str(one_story)
    )
    assert code == 0
    record = json.loads((lab.build / "check-record.json").read_text())
    store.record_result(one_story, "check/record", record)
    rep = build_report(camp)
    messages = [(f.level, f.step, f.message) for f in rep.findings]
    assert any(s == "system" and "1.00% of critical is below 2%" in m for _, s, m in messages)
    assert not any(s == "identify/damping" and "of critical" in m for _, s, m in messages)
    assert [s for lv, s, m in messages if "stale" in m] == ["identify/damping"]
    assert _sections(rep.html)["identify/damping"][1].count('class="badge stale"') == 1
    assert 'data-step="identify/damping" data-status="warning"' in rep.html
    peak = record["peak_displacement"]
    found = build_report(one_story).findings
    beyond = [f for f in found if f.step == "check/record" and "yield displacement" in f.message]
    assert (peak > 1.16) == bool(beyond)


def test_self_contained_and_refuses_to_overwrite(lab, nogo) -> None:
    srcs = re.findall(r'<img[^>]* src="([^"]+)"', nogo)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert not re.search(r'(src|href)="(https?:|//|file:)', nogo)
    assert "<link" not in nogo
    out = lab.build / "nogo.html"
    code, text = eft("report", str(lab.store), "--out", str(out))
    assert code == 2 and "exists" in text
    code, text = eft("report", str(lab.build / "absent.h5"), "--out", str(lab.build / "x.html"))
    assert code == 2 and not (lab.build / "x.html").exists()
    bad = lab.root / "bad.toml"
    bad.write_text('[campaign]\noperater = "x"\n')
    code, text = eft(
        "report", str(lab.store), "--log", str(bad), "--out", str(lab.build / "y.html")
    )
    assert code == 2 and "operater" in text and not (lab.build / "y.html").exists()


def test_a_campaign_without_recorded_tests_has_no_tests_sections(lab) -> None:
    """Before the first test (or for a pipeline without [tests]) the Tests sections are not
    listed as "not run"; a missing go/no-go still is."""
    camp = lab.root / "no-tests.h5"
    assert (
        eft("store", "add", str(camp), "export/header", str(lab.root / "eft_nonlinear.h"))[0] == 0
    )
    rep = build_report(camp)
    steps = [s.step for s in rep.sections]
    assert not [s for s in steps if s.split("/")[0] in ("test", "evaluate", "diagnose")]
    assert "check/*" in steps and "export/header" in steps
    assert ">Tests</h2>" not in rep.html
    assert not any("test/*" in f.message for f in rep.findings)
