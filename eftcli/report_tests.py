"""The "Tests" sections of the campaign report: each recorded test after it ran.

Three step kinds of the post-test work (:mod:`eftcli.posttest`) plug into the report
(:mod:`eftcli.report_sections`) here, under the "Tests" heading:

* ``test/<id>`` (``eft test import``): the test as imported - its log, the settings the DSP
  ran with, the alignment to its command, the offsets removed, the channel mapping;
* ``evaluate/<id>`` (``eft evaluate``, Section 6.1.2): the force tracking (RMS and peak
  error, the force/command Fourier ratio near f_n and at low frequency against 1 - RF of
  Eq. 5.4, the phase), measured / expected / simulated peaks, the spool demand, the
  oscillation left after the command (Section 8.5.2), the verdict against the system
  file's ``[evaluation]`` limits (a PASS / FAIL badge: never green beside a failed check)
  and the three figures of the command;
* ``diagnose/<id>`` (``eft diagnose``, Appendix 3, Sections 5.6, 6.6): each finding with its
  evidence and the proposed change, the fit of the simulator, the ratio before and after
  the change, the proposed system file / flow table as a diff, and the figure.

:func:`test_verdicts` gives the first screen its line per evaluated test (PASS / FAIL with
the failed checks and what the diagnosis proposes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from . import report_html as H
from .report_findings import Campaign, Card, Finding
from .report_sections import FigureSpec, Section, register_section, result_html

#: The words of the first screen, by ``eft evaluate`` verdict.
TEST_WORDS = {"pass": "PASS", "fail": "FAIL"}


@dataclass(frozen=True)
class TestVerdict(Card):
    """The verdict of one evaluated test as the first screen shows it."""

    __test__ = False  # not a pytest test class despite its name

    test: str

    def to_dict(self) -> dict[str, Any]:
        return {"test": self.test, "word": self.word, "reasons": list(self.reasons)}


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:+.1f}%"


def _limits(c: Any) -> str:
    if c.low is not None and c.high is not None:
        return f"{H.fmt(c.low, 4)} to {H.fmt(c.high, 4)}"
    if c.high is not None:
        return f"<= {H.fmt(c.high, 4)}"
    return f">= {H.fmt(c.low, 4)}" if c.low is not None else "-"


def failed_checks(ev: Any) -> list[str]:
    """The failed verdict checks of an evaluation, each with its value and limits."""
    return [
        f"{c.name} {H.fmt(c.value, 4)}{'' if c.unit in ('', '-') else ' ' + c.unit} outside "
        f"{_limits(c)}"
        for c in ev.checks
        if not c.ok
    ]


def _diagnosis_summary(dg: Any) -> str:
    if not dg.findings:
        return "diagnosis: nothing wrong"
    parts = [
        f"{f.cause} ({f.parameter} {H.fmt(f.current, 4)} -> {H.fmt(f.proposed, 4)} {f.unit})"
        for f in dg.findings
    ]
    return "diagnosis: " + "; ".join(parts)


def test_verdicts(camp: Campaign) -> list[TestVerdict]:
    """PASS / FAIL of every evaluated test with its failed checks (at most two) and the
    diagnosis of the same test when there is one."""
    out = []
    for step in camp.items("evaluate"):
        name = step.split("/", 1)[1]
        v, ev = camp.versions[step], camp.result(step)
        if v.status == "missing" or ev is None:
            why = v.note or camp.unreadable.get(step, "no evaluation recorded")
            out.append(TestVerdict("NOT EVALUATED", (why,), step, test=name))
            continue
        word = TEST_WORDS.get(ev.verdict, "FAIL")
        reasons = failed_checks(ev)[:2] or ["every limit of [evaluation] passes"]
        dg = camp.result(f"diagnose/{name}")
        if dg is not None:
            reasons.append(_diagnosis_summary(dg))
        out.append(TestVerdict(word, tuple(reasons), step, test=name))
    return out


# -- evaluate/<id> --------------------------------------------------------------------------
def _evaluation_body(ev: Any, step: str, camp: Campaign) -> str:
    failed = failed_checks(ev)
    head = (
        f"<p>verdict <b>{H.esc(TEST_WORDS.get(ev.verdict, ev.verdict))}</b> against the "
        "system file's [evaluation] limits" + "".join(f"<br>{H.esc(r)}" for r in failed) + "</p>"
    )
    tracking = H.table(
        [
            ("command starts at (lag)", ev.lag_s, "s of record time", ""),
            ("correlation with the command", ev.correlation, "-", ""),
            ("peak command", ev.peak_command, "kip", ""),
            ("peak measured force", ev.peak_force, "kip", ""),
            (
                "RMS tracking error",
                ev.rms_tracking_error,
                "kip",
                f"{ev.rms_tracking_error_percent:.3g}% of the peak command",
            ),
            (
                "peak tracking error",
                ev.peak_tracking_error,
                "kip",
                f"{ev.peak_tracking_error_percent:.3g}% at {ev.time_of_peak_tracking_error:.3g} s",
            ),
            ("RMS tracking error, simulated", ev.rms_tracking_error_simulated, "kip", ""),
        ],
        ("force tracking (Section 6.3)", "value", "unit", ""),
    )
    rf = 1.0 - ev.ratio_low_expected
    ratio = H.table(
        [
            (f"near f_n = {ev.natural_frequency:.4g} Hz (+-10%)", ev.ratio_fn, "Figs. 5.13, 5.21"),
            ("near f_n, simulated", ev.ratio_fn_simulated, ""),
            ("at low frequency (0.2-0.6 Hz)", ev.ratio_low, "Eq. 5.4"),
            (
                f"expected at low frequency: 1 - RF (RF = {rf:.4g})",
                ev.ratio_low_expected,
                "Eq. 5.4",
            ),
            (f"smallest 0.1-Hz bin, at {ev.min_ratio_frequency:.3g} Hz", ev.min_ratio, ""),
            (f"largest 0.1-Hz bin, at {ev.max_ratio_frequency:.3g} Hz", ev.max_ratio, ""),
            ("phase of force against command near f_n, deg", ev.phase_fn, "Fig. 5.23"),
            ("phase at 0.2-0.6 Hz, deg", ev.phase_low, ""),
        ],
        ("force / command Fourier ratio", "value", "thesis"),
    )
    resp = H.table(
        [
            (
                r.quantity_name,
                r.unit,
                r.peak_measured,
                r.peak_expected,
                r.peak_simulated,
                _pct(
                    None
                    if not r.peak_measured or not r.peak_expected
                    else r.peak_measured / r.peak_expected - 1
                ),
                r.rms_difference_expected,
                r.rms_difference_simulated,
            )
            for r in ev.responses
        ],
        (
            "response",
            "unit",
            "peak measured",
            "peak expected",
            "peak simulated",
            "measured / expected - 1",
            "RMS vs expected",
            "RMS vs simulated",
        ),
    )
    spool = H.table(
        [
            ("peak spool opening, measured", ev.peak_spool_measured, "fraction"),
            ("peak spool opening, simulated", ev.peak_spool_simulated, "fraction"),
            ("samples at the end stops", ev.saturated_samples, "samples"),
        ],
        ("spool demand (Appendix 3)", "value", "unit"),
    )
    t = ev.tail
    if t is None or t.note:
        tail = f"<p>not assessed{': ' + H.esc(t.note) if t is not None else ''}</p>"
    else:
        tail = H.table(
            [
                ("record after the command", t.duration, "s"),
                ("frequency of the oscillation", t.frequency, "Hz"),
                ("displacement amplitude, first second", t.amplitude_start, "in"),
                ("displacement amplitude, last second", t.amplitude_end, "in"),
                ("force amplitude left", t.force_amplitude, "kip"),
                ("decay as a damping ratio", t.damping_ratio, "-"),
                (
                    "dies down",
                    H.verdict_cell(bool(t.decays), "yes" if t.decays else "NO (Section 8.5.2)"),
                    "",
                ),
            ],
            ("after the command (Section 8.5.2)", "value", "unit"),
        )
    checks = H.table(
        [
            (c.name, c.value, _limits(c), c.unit, H.verdict_cell(bool(c.ok)), c.source)
            for c in ev.checks
        ],
        ("check", "value", "limits", "unit", "verdict", "limit from"),
    )
    notes = "".join(f"<p class=small>{H.esc(n)}</p>" for n in ev.notes)
    return (
        head
        + "<h3>Verdict</h3>"
        + checks
        + "<h3>Force tracking</h3>"
        + tracking
        + ratio
        + "<h3>Response: measured, expected (Eq. 3.38), simulated</h3>"
        + resp
        + spool
        + "<h3>After the command</h3>"
        + tail
        + notes
        + H.folded("every recorded value", result_html(ev))
    )


def _evaluation_assess(ev: Any, step: str, camp: Campaign) -> list[Finding]:
    out = []
    if ev.verdict != "pass":
        out.append(
            Finding("error", step, "the test FAILS its evaluation: " + "; ".join(failed_checks(ev)))
        )
    if ev.tail is not None and ev.tail.decays is False:
        out.append(
            Finding(
                "warning",
                step,
                f"the oscillation left after the command ({ev.tail.frequency:.3g} Hz) does not "
                "die down (Section 8.5.2: over-compensation)",
            )
        )
    return out


def _tracking_fig(ev: Any, step: str, camp: Campaign) -> Any:
    from .plots.posttest import tracking_figure

    return tracking_figure(ev, ev.test_id)


def _response_fig(ev: Any, step: str, camp: Campaign) -> Any:
    from .plots.posttest import response_figure

    return response_figure(ev, ev.test_id)


def _force_velocity_fig(ev: Any, step: str, camp: Campaign) -> Any:
    from .plots.posttest import force_velocity_figure

    return force_velocity_figure(ev, ev.test_id)


# -- diagnose/<id> --------------------------------------------------------------------------
def _unc(x: float, u: float, digits: int = 4) -> str:
    if u is None or not math.isfinite(u):
        return H.fmt(x, digits)
    return f"{H.fmt(x, digits)} +- {H.fmt(u, 2)}"


def _diagnosis_body(dg: Any, step: str, camp: Campaign) -> str:
    if dg.findings:
        rows = [
            (
                f.cause,
                f.parameter,
                f"{H.fmt(f.current, 5)} -> {H.fmt(f.proposed, 5)}",
                f.unit,
                "-" if f.fitted is None else _unc(f.fitted, f.uncertainty),
                f.evidence,
                f.source,
            )
            for f in dg.findings
        ]
        found = H.table(
            rows, ("cause", "parameter", "as run -> proposed", "unit", "fitted", "evidence", "rule")
        )
    else:
        found = "<p>No finding: the test matches the model as run within the tolerances.</p>"
    f = dg.fitted
    fitted = ""
    if f is not None:
        fitted = H.table(
            [
                (
                    "real flow / flow table (flow_scale)",
                    _unc(f.flow_scale, f.flow_scale_uncertainty),
                    "-",
                ),
                (
                    "servovalve delay",
                    _unc(f.servovalve_delay_ms, f.servovalve_delay_uncertainty_ms),
                    "ms",
                ),
                ("delay the DSP compensated (as run)", f.delay_as_run_ms, "ms"),
                (
                    "constant leakage",
                    _unc(f.constant_leakage, f.constant_leakage_uncertainty),
                    "in^3/s",
                ),
                ("command factor that offsets it", f.command_factor, "-"),
                (
                    "log-ratio misfit: model as run -> fitted",
                    f"{f.residual_as_run:.3g} -> {f.residual:.3g}",
                    "-",
                ),
                ("simulations, iterations", f"{f.simulations}, {f.iterations}", ""),
                (
                    "converged",
                    H.verdict_cell(bool(f.converged), "yes" if f.converged else "NO"),
                    "",
                ),
            ],
            ("the simulator fitted to the test", "value", "unit"),
        )
    from .posttest.diagnose import RatioSummary

    ratios = H.table(
        [r.row() for r in dg.ratios],
        ("force / command ratio", *RatioSummary.ROW_HEADINGS),
    )
    hf = dg.high_frequency
    line = ""
    if hf is not None and hf.assessed:
        line = (
            f"<p class=small>high-frequency line: {hf.frequency:.1f} Hz, {hf.prominence:.3g}x the "
            f"spectrum, RMS {hf.rms:.3g} kip; the model's servovalve mode {dg.model_hf_frequency:.1f} Hz; "
            f"P gain {dg.p_gain:.4g} (maximum stable with the D gain {dg.max_p_gain:.4g})</p>"
        )
    elif hf is not None:
        line = "<p class=small>high-frequency line not assessed (see the notes)</p>"
    changes = [(k, v, "system file") for k, v in dg.proposed_changes.items()]
    if dg.flow_scale_proposed != 1.0:
        changes.append(("flow table: every flow x", dg.flow_scale_proposed, "flow table"))
    if dg.command_factor_proposed != 1.0:
        changes.append(("command factor (Appendix 6 cmd*1.02)", dg.command_factor_proposed, "DSP"))
    proposal = (
        H.table(changes, ("change", "proposed value", "in"))
        if changes
        else "<p>No file proposed: nothing in the system file or the flow table to change "
        "(a finding above may concern the DSP as compiled).</p>"
    )
    diffs = camp.versions[step].result.get("proposed_diffs") or {}
    for what, text in diffs.items():
        proposal += (
            f"<p>proposed {H.esc(what)} file (beside the old one, never over it):</p>" + H.pre(text)
        )
    notes = "".join(f"<p class=small>{H.esc(n)}</p>" for n in dg.notes)
    return (
        "<h3>Findings (Appendix 3)</h3>"
        + found
        + "<h3>Proposed change</h3>"
        + proposal
        + "<h3>Ratio before and after the change</h3>"
        + ratios
        + line
        + "<h3>Fit</h3>"
        + fitted
        + notes
        + H.folded("every recorded value", result_html(dg))
    )


def _diagnosis_assess(dg: Any, step: str, camp: Campaign) -> list[Finding]:
    return [
        Finding(
            "warning",
            step,
            f"shakedown finding: {f.cause}: {f.parameter} {H.fmt(f.current, 5)} -> "
            f"{H.fmt(f.proposed, 5)} {f.unit}",
        )
        for f in dg.findings
    ]


def _diagnosis_fig(dg: Any, step: str, camp: Campaign) -> Any:
    from .plots.posttest import diagnosis_figure

    return diagnosis_figure(dg, f"{dg.test_id}: diagnosis")


# -- the sections ---------------------------------------------------------------------------
register_section(Section("test/*", "Recorded test", group="Tests", optional=True))
register_section(
    Section(
        "evaluate/*",
        "Evaluated test",
        body=_evaluation_body,
        figures=(
            FigureSpec(
                _tracking_fig,
                "Force against command, a zoom on the largest error, Fourier amplitudes and "
                "their ratio (Figs. 6.14, 6.22, 6.40)",
                output="_tracking.png",
            ),
            FigureSpec(
                _response_fig,
                "Displacement: expected, measured, simulated; after the command (Figs. 6.15, 6.23)",
                output="_response.png",
            ),
            FigureSpec(
                _force_velocity_fig,
                "Force against velocity over the Eq. (6.1) curves of constant spool opening (Fig. 6.7)",
                output="_force_velocity.png",
            ),
        ),
        assess=_evaluation_assess,
        verdict=lambda ev: ev.verdict == "pass",
        group="Tests",
        optional=True,
        tables=False,
    )
)
register_section(
    Section(
        "diagnose/*",
        "Shakedown diagnosis",
        body=_diagnosis_body,
        figures=(
            FigureSpec(
                _diagnosis_fig,
                "Force/command ratio: measured, model as run, fitted and with the proposed change",
            ),
        ),
        assess=_diagnosis_assess,
        group="Tests",
        optional=True,
        tables=False,
    )
)


__all__ = ["TEST_WORDS", "TestVerdict", "failed_checks", "test_verdicts"]
