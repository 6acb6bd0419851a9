"""The campaign report: one self-contained HTML file a lab can put in its test log.

Built from the campaign file (:mod:`eftcli.store`), each step's result read back by its
result type (:func:`eftcli.report_findings.read_campaign`), and laid out to be read in this
order:

1. **the verdict**, on the first screen: GO / MARGINAL / NO-GO for each command with the one
   or two reasons ``eft check`` gives (NOT CHECKED without a check, RE-CHECK when the check's
   inputs changed since it ran);
2. **the test-log header**: test id, date, operator, specimen, the equipment with serials
   and calibrations, the supply pressure, the controller and DSP settings and the SHA-256 of
   the exported DSP header against the one compiled, from the ``[campaign]`` table
   (:mod:`eftcli.testlog`) and the campaign file, with blanks to fill in and sign by hand;
3. **the warnings** (:mod:`eftcli.report_findings`), errors first;
4. **one section per step** (:mod:`eftcli.report_sections`): its values with units and
   thesis sources, its figures (the functions the commands' ``--plot`` draws), its tables and
   provenance.  A section's badge is green ("ok") only when the step ran and nothing it shows
   fails or warns.

A step that was never recorded, or was recorded as ``missing``, appears as "not run" -
never with invented values.  A figure that cannot be drawn is an error of the report (listed
with the warnings and in its section), never left out silently.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import report_html as H
from ._version import __version__
from .report_findings import (
    COMPARE_TOLERANCE,
    LEVELS,
    Campaign,
    Card,
    Finding,
    findings,
    read_campaign,
)
from .report_sections import (
    SECTIONS,
    Section,
    recorded_html,
    result_html,
    result_type,
    section_of,
    tables_html,
)
from .report_tests import TestVerdict, test_verdicts  # also declares the Tests sections
from .store import Version, current_versions, utc_now

#: The words of the first screen, by ``eft check`` verdict.
WORDS = {"pass": "GO", "marginal": "MARGINAL", "fail": "NO-GO"}


@dataclass(frozen=True)
class CommandVerdict(Card):
    """The go/no-go of one command as the first screen shows it.

    ``word`` is GO, MARGINAL or NO-GO (the verdict of ``eft check``), NOT CHECKED (no check
    recorded) or RE-CHECK (an input of the check changed since it ran); ``reasons`` the one
    or two reasons.
    """

    command: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "command": self.command,
            "word": self.word,
            "reasons": list(self.reasons),
            "step": self.step,
        }


@dataclass(frozen=True)
class SectionSummary:
    """One section of the report: its step, status and number of figures."""

    step: str
    title: str
    status: str
    figures: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "title": self.title,
            "status": self.status,
            "figures": self.figures,
        }


@dataclass(frozen=True)
class Report:
    """The built report: HTML text, its verdicts (of the commands, and of the evaluated
    tests), sections and findings."""

    html: str
    verdicts: tuple[CommandVerdict, ...]
    sections: tuple[SectionSummary, ...]
    findings: tuple[Finding, ...]
    store: str
    created_utc: str = field(default_factory=utc_now)
    tests: tuple[TestVerdict, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "store": self.store,
            "created_utc": self.created_utc,
            "verdicts": [v.to_dict() for v in self.verdicts],
            "tests": [t.to_dict() for t in self.tests],
            "sections": [s.to_dict() for s in self.sections],
            "findings": [f.to_dict() for f in self.findings],
        }


def _slug(step: str) -> str:
    return "s-" + "".join(c if c.isalnum() else "-" for c in step)


# -- the first screen -----------------------------------------------------------------------
def command_verdicts(camp: Campaign) -> list[CommandVerdict]:
    """The go/no-go of every command of the campaign (its ``commands/`` or ``check/`` steps)."""
    names = sorted(
        {s.split("/", 1)[1] for s in camp.items("commands")}
        | {s.split("/", 1)[1] for s in camp.items("check")}
    )
    out = []
    for name in names:
        step = f"check/{name}"
        v, r = camp.versions.get(step), camp.result(step)
        if v is None or v.status == "missing":
            out.append(
                CommandVerdict("NOT CHECKED", ("eft check has not run",), step, command=name)
            )
        elif r is None:
            why = camp.unreadable.get(step, "the check recorded no verdict")
            out.append(CommandVerdict("NOT CHECKED", (why,), step, command=name))
        else:
            word = WORDS.get(r.verdict, "NO-GO")
            reasons = r.reasons
            stale = camp.stale(step)
            if stale:
                changed = ", ".join(s.path for s in stale)
                reasons = (f"inputs changed since the check ran ({changed}): run it again",)
                word = "RE-CHECK" if word == "GO" else word
            out.append(
                CommandVerdict(word, tuple(reasons) or ("every limit passes",), step, command=name)
            )
    return out


def _tests_html(tests: list[TestVerdict]) -> str:
    """The first screen's line of evaluated tests: PASS / FAIL with the failed checks."""
    if not tests:
        return ""
    cards = "".join(
        f'<div class="card {t.css}" data-word="{H.esc(t.word)}"><span class="word">'
        f'{H.esc(t.word)}</span><a class="cmd" href="#{_slug(t.step)}">{H.esc(t.test)}</a>'
        f"<ul>{''.join(f'<li>{H.esc(r)}</li>' for r in t.reasons[:3])}</ul></div>"
        for t in tests
    )
    return (
        '<h2 class="tests">Recorded tests <span class="small">(eft evaluate, eft diagnose)'
        f'</span></h2><div class="verdicts">{cards}</div>'
    )


def _verdict_html(
    verdicts: list[CommandVerdict], found: list[Finding], tests: list[TestVerdict] = ()
) -> str:
    def warned(v: CommandVerdict) -> str:
        steps = {f"{kind}/{v.command}" for kind in ("commands", "check", "rehearse")}
        n = sum(f.step in steps and f.level in ("error", "warning") for f in found)
        return f'<li><a href="#warnings">{n} finding(s)</a> for this command</li>' if n else ""

    cards = "".join(
        f'<div class="card {v.css}" data-word="{H.esc(v.word)}"><span class="word">'
        f'{H.esc(v.word)}</span><a class="cmd" href="#{_slug(v.step)}">{H.esc(v.command)}</a>'
        f"<ul>{''.join(f'<li>{H.esc(r)}</li>' for r in v.reasons[:2])}{warned(v)}</ul></div>"
        for v in verdicts
    )
    if not verdicts:
        cards = '<div class="card not-checked"><span class="word">NO COMMANDS</span></div>'
    counts = {lv: sum(f.level == lv for f in found) for lv in LEVELS}
    worst = "no-go" if any(v.word != "GO" for v in verdicts) or not verdicts else "go"
    failed = sum(t.word != "PASS" for t in tests)
    tested = "none" if not tests else ("fail" if failed else "pass")
    evaluated = f"{len(tests)} test(s) evaluated, {failed} failed; " if tests else ""
    return (
        f'<section id="verdict" data-verdict="{worst}" data-tests="{tested}"><h2>Go / no-go '
        'of each command <span class="small">(eft check)</span></h2>'
        f'<div class="verdicts">{cards}</div>{_tests_html(list(tests))}<p class="small">'
        f"{evaluated}{counts['error']} error(s), {counts['warning']} warning(s) in the "
        'campaign: <a href="#warnings">warnings</a> &middot; <a href="#testlog">test log</a>'
        "</p></section>"
    )


# -- the test-log header ----------------------------------------------------------------------
def _blank(value: Any) -> Any:
    return H.BLANK if value in (None, "") else value


#: Equipment the test log lists by default, with what the system file says of it.
_EQUIPMENT: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    ("actuator", (("actuator.capacity", "kip"), ("actuator.stroke", "in stroke"))),
    ("servovalve", (("servovalve.rated_flow", "gpm rated"),)),
    ("load cell", (("controller.force_conversion", "V/kip"),)),
    ("displacement LVDT", (("controller.displacement_conversion", "V/in"),)),
    ("velocity transducer", (("compensation.velocity_sensitivity", "V/(in/s)"),)),
    ("spool LVDT", (("servovalve.lvdt_gain", "V/in"),)),
    ("servo-controller", ()),
    ("DSP", (("compensation.sample_period", "s sample period"),)),
    ("hydraulic power supply", (("hydraulics.supply_pressure", "ksi"),)),
)
#: Controller and DSP settings of the test log: (label, system key, unit).
_SETTINGS = (
    ("P gain G_p", "controller.p_gain", "-"),
    ("D gain G_d", "controller.d_gain", "s"),
    ("force conversion C_F", "controller.force_conversion", "V/kip"),
    ("displacement conversion", "controller.displacement_conversion", "V/in"),
    ("velocity sensitivity S_v", "compensation.velocity_sensitivity", "V/(in/s)"),
    ("phase-lead constant alpha", "compensation.alpha", "-"),
    ("DSP sample period T", "compensation.sample_period", "s"),
    ("command factor (Appendix 6 cmd*1.02)", "compensation.command_factor", "-"),
    ("displacement interlock", "limits.displacement_interlock", "in"),
    ("force interlock", "limits.force_interlock", "kip"),
)


def _testlog_html(camp: Campaign, log: Any) -> tuple[str, list[Finding]]:
    """The test-log header and its findings (a compiled header that is not the exported one)."""
    found: list[Finding] = []
    src = f"[campaign] of {log.source}" if log is not None and log.source else "to fill in"
    if log is None:
        from .testlog import TestLog

        log = TestLog()
    head = H.table(
        [
            ("test id", _blank(log.test_id)),
            ("date", _blank(log.date)),
            ("operator", _blank(log.operator)),
            ("specimen", _blank(log.specimen)),
            ("laboratory", _blank(log.laboratory)),
            ("notes", _blank(log.notes)),
        ],
        ("", src),
    )
    given = {e.name: e for e in log.equipment}
    rows = []
    for name, keys in _EQUIPMENT:
        e = given.pop(name, None)
        said = ", ".join(
            f"{H.fmt(camp.system_value(k))} {u}"
            for k, u in keys
            if camp.system_value(k) is not None
        )
        rows.append(_equipment_row(name, e, said))
    rows += [_equipment_row(name, e, "") for name, e in given.items()]
    equipment = H.table(
        rows,
        ("item", "model", "serial", "calibration", "system file", "note", "checked (initials)"),
    )
    design_p = camp.system_value("hydraulics.supply_pressure")
    pressure = H.table(
        [
            ("supply pressure, system file (design)", design_p, "ksi"),
            ("supply pressure measured before the test", _blank(log.supply_pressure), "ksi"),
        ],
        ("", "value", "unit"),
    )
    comp = camp.result("design/compensation")
    settings = [
        (label, camp.system_value(key), unit, H.BLANK)
        for label, key, unit in _SETTINGS
        if camp.system_value(key) is not None
    ]
    if comp is not None:
        settings.append(("lead time T_ld (Eq. 5.6)", comp.lead_time, "s", H.BLANK))
        settings.append(("compensation gain K_c (Eq. 6.2)", comp.compensation_gain, "-", H.BLANK))
    controller = H.table(settings, ("setting", "system file", "unit", "as set (initials)"))
    header = camp.versions.get("export/header")
    exported = next((o for o in header.outputs if o.path.endswith(".h")), None) if header else None
    sha = exported.sha256 if exported is not None else None
    compiled = log.header_sha256.strip().lower()
    not_exported = header is not None and header.status == "missing"
    if not_exported:
        # the header was not exported again (its upstream failed): nothing to compare with
        exported_cell: Any = H.verdict_cell(False, f"not exported ({header.note})")
    else:
        exported_cell = exported.path if exported else H.BLANK
    if not_exported and compiled:
        match = H.verdict_cell(False, "NOT EXPORTED")
        found.append(
            Finding(
                "error",
                "export/header",
                f"the DSP was compiled with a header of SHA-256 {compiled[:16]}... "
                f"({log.source}), but the current header is not exported: {header.note}",
            )
        )
    elif sha is not None and compiled:
        match = H.verdict_cell(compiled == sha, "same" if compiled == sha else "DIFFERENT")
        if compiled != sha:
            found.append(
                Finding(
                    "error",
                    "export/header",
                    f"the DSP was compiled with a header of SHA-256 {compiled[:16]}... "
                    f"({log.source}), not the exported {exported.path} ({sha[:16]}...)",
                )
            )
    else:
        match = H.BLANK
    dsp = H.table(
        [
            ("exported eft_nonlinear.h", exported_cell, _blank(sha)),
            ("header compiled into the DSP program", "", _blank(compiled)),
            ("the two agree", "", match),
        ],
        ("", "file", "SHA-256"),
    )
    sign = (
        '<table class="sign"><tbody>'
        + "".join(
            f'<tr><th>{H.esc(w)}</th><td class="blank"></td><th>date</th><td class="blank"></td></tr>'
            for w in ("prepared by", "checked by", "test director")
        )
        + "</tbody></table>"
    )
    html = (
        '<section class="step" id="testlog" data-step="testlog"><h2>Test log</h2>'
        '<p class="small">Filled from the [campaign] table of the pipeline file and the campaign '
        "file; blanks are filled in and signed by hand.</p>"
        + head
        + "<h3>Equipment</h3>"
        + equipment
        + "<h3>Hydraulics</h3>"
        + pressure
        + "<h3>Controller and DSP settings</h3>"
        + controller
        + "<h3>DSP header as compiled</h3>"
        + dsp
        + "<h3>Signatures</h3>"
        + sign
        + "</section>"
    )
    return html, found


def _equipment_row(name: str, e: Any, said: str) -> list[Any]:
    if e is None:
        return [name, H.BLANK, H.BLANK, H.BLANK, said, "", H.BLANK]
    return [
        name,
        _blank(e.model),
        _blank(e.serial),
        _blank(e.calibration),
        said,
        e.note,
        H.BLANK,
    ]


# -- sections ---------------------------------------------------------------------------------
def _provenance_html(v: Version, camp: Campaign) -> str:
    changed = {s.path for s in camp.stale(v.step)}
    rows = [
        (
            "input",
            r.path,
            r.sha256[:16],
            "CHANGED since the run" if r.path in changed else "unchanged",
        )
        for r in v.inputs
    ]
    rows += [("output", r.path, r.sha256[:16], "") for r in v.outputs]
    meta = (
        f"version v{v.version:03d} recorded {H.esc(v.created_utc)} by eftcli {H.esc(v.tool_version)}"
        f"<br>command: <code>{H.esc(v.command_line or '(not recorded)')}</code>"
    )
    return f'<p class="small">{meta}</p>' + (
        H.table(rows, ("role", "file", "SHA-256 (first 16)", "now")) if rows else ""
    )


def _recorded_png(v: Version, base: Path | None, suffix: str = "") -> bytes | None:
    """The PNG the step's command wrote (``--plot``), when the version records exactly one
    (whose name ends with ``suffix``) and the file still has the recorded SHA-256 (else
    ``None``: the report draws it)."""
    import hashlib

    pngs = [o for o in v.outputs if o.path.lower().endswith(suffix or ".png")]
    if len(pngs) != 1:
        return None
    p = v.resolve(pngs[0].path, base)
    try:
        data = p.read_bytes()
    except OSError:
        return None
    return data if hashlib.sha256(data).hexdigest() == pngs[0].sha256 else None


def _figures(
    sec: Section, result: Any, step: str, camp: Campaign, redraw: bool
) -> tuple[str, int, list[Finding]]:
    """The section's figures as embedded PNGs; a figure that fails is an error shown.

    A figure of a step whose command wrote it (``--plot``, recorded with its SHA-256) is
    that file, unchanged: the same function drew it from the same result (the one PNG of a
    one-figure section, else the PNG named as its :attr:`FigureSpec.output`).  Otherwise
    (or with ``redraw``) it is drawn from the result read back from the campaign file.
    """
    from .plots import png_bytes

    html, n, found = "", 0, []
    for spec in sec.figures:
        if not redraw and (len(sec.figures) == 1 or spec.output):
            png = _recorded_png(camp.versions[step], camp.base, spec.output)
            if png is not None:
                html += H.image(png, spec.caption)
                n += 1
                continue
        try:
            fig = spec.draw(result, step, camp)
            png = png_bytes(fig)
        except Exception as exc:  # shown in the section and listed as an error, never hidden
            message = f"figure not drawn ({spec.caption}): {type(exc).__name__}: {exc}"
            found.append(Finding("error", step, message))
            html += f'<p class="figure-error"><b>ERROR</b>: {H.esc(message)}</p>'
            continue
        html += H.image(png, spec.caption)
        n += 1
    return html, n, found


def _badge(
    v: Version, step: str, camp: Campaign, found: list[Finding], sec: Section | None = None
) -> tuple[str, str]:
    """The section's status and badge: never green beside something that fails or warns."""
    levels = {f.level for f in found if f.step == step}
    result = camp.result(step)
    if sec is not None and sec.verdict is not None and result is not None:
        # a step with a pass/fail of its own (an evaluated test) wears it
        passed = bool(sec.verdict(result))
        status = "ok" if passed else "error"
        if "error" in levels or v.status == "failed":
            status = "failed" if v.status == "failed" else "error"
        elif "warning" in levels and status == "ok":
            status = "warning"
        word = "PASS" if passed else "FAIL"
        return status, f'<span class="badge {status}">{word}</span>'
    if step.startswith(("check/", "commands/")):
        # a check, and the command it checks, wear the command's go/no-go
        name = step.split("/", 1)[1]
        word = next((c.word for c in command_verdicts(camp) if c.command == name), "NO-GO")
        status = {"GO": "ok", "MARGINAL": "warning"}.get(word, "error")
        if word in ("NOT CHECKED", "RE-CHECK"):
            status = "warning"
        if "error" in levels:
            status = "error"
        elif "warning" in levels and status == "ok":
            status = "warning"  # GO, with a warning of its own (amber, not green)
        if v.status == "failed":
            status = "failed"
        return status, f'<span class="badge {status}">{H.esc(word)}</span>'
    if v.status == "failed" or "error" in levels:
        status = "failed" if v.status == "failed" else "error"
    elif "warning" in levels:
        status = "warning"
    else:
        status = v.status
    badges = H.badge(status)
    if camp.stale(step):
        badges += H.badge("stale")
    return status, badges


def _section(
    sec: Section | None,
    step: str,
    title: str,
    camp: Campaign,
    found: list[Finding],
    redraw: bool = False,
) -> tuple[str, SectionSummary]:
    sid = _slug(step)
    v = camp.versions.get(step)
    if v is None or v.status == "missing":
        why = v.note if v is not None else "no result recorded in the campaign file"
        body = f"<p><b>not run</b>: {H.esc(why)}</p>"
        if v is not None:
            body += _provenance_html(v, camp)
        html = (
            f'<section class="step" id="{sid}" data-step="{H.esc(step)}" data-status="not run">'
            f'<h2>{H.esc(title)} <span class="small">({H.esc(step)})</span>{H.badge("not run")}'
            f"</h2>{body}</section>"
        )
        return html, SectionSummary(step, title, "not run", 0)
    result = camp.result(step)
    body = ""
    if v.status == "failed":
        body += (
            f"<p><b>FAILED</b>: {H.esc(v.note or 'the step reported a failure (see below)')}</p>"
        )
    if step in camp.unreadable:
        body += f"<p><b>ERROR</b>: the recorded result cannot be read: {H.esc(camp.unreadable[step])}</p>"
    figures, n_fig = "", 0
    if sec is not None and result is not None:
        if sec.assess is not None:
            found.extend(sec.assess(result, step, camp))
        body += (sec.body or result_html)(result, step, camp)
        figures, n_fig, bad = _figures(sec, result, step, camp, redraw)
        found.extend(bad)
    elif result is not None:
        body += result_html(result, step, camp)
    if step.startswith("commands/"):
        name = step.split("/", 1)[1]
        verdict = next((c for c in command_verdicts(camp) if c.command == name), None)
        if verdict is not None:
            body += (
                f'<p>Go/no-go (eft check): <a href="#{_slug(verdict.step)}">'
                f"<b>{H.esc(verdict.word)}</b></a></p>"
            )
    tables = tables_html(v) if sec is None or sec.tables else ""
    body += figures + recorded_html(v, result) + tables + _provenance_html(v, camp)
    status, badges = _badge(v, step, camp, found, sec)
    html = (
        f'<section class="step" id="{sid}" data-step="{H.esc(step)}" data-status="{H.esc(status)}">'
        f'<h2>{H.esc(title)} <span class="small">({H.esc(step)})</span>{badges}</h2>{body}</section>'
    )
    return html, SectionSummary(step, title, status, n_fig)


def build_report(
    store: str | os.PathLike[str],
    *,
    base: str | os.PathLike[str] | None = None,
    title: str | None = None,
    log: Any = None,
    redraw: bool = False,
) -> Report:
    """Build the HTML report of a campaign file.

    Parameters
    ----------
    store : path-like
        Campaign HDF5 file (:mod:`eftcli.store`).
    base : path-like, optional
        Directory that the recorded relative input paths are relative to (default: where
        each step ran); used for the stale-step check.
    title : str, optional
        Page title (default: from the campaign file's directory name).
    log : eftcli.testlog.TestLog, optional
        The test-log header (the ``[campaign]`` table, :func:`eftcli.testlog.read_test_log`);
        blanks without it.
    redraw : bool
        Draw every figure from the campaign file, also where the step's command wrote it
        (``--plot``) and the file is unchanged (by default that file is embedded).

    Returns
    -------
    Report
    """
    versions = current_versions(store)
    camp = read_campaign(versions, result_type, Path(base) if base is not None else None)
    found = findings(camp)
    parts: list[str] = []
    summaries: list[SectionSummary] = []
    nav: list[tuple[str, str]] = [("verdict", "Go/no-go"), ("testlog", "Test log")]
    nav.append(("warnings", "Warnings"))
    shown: set[str] = set()
    group = ""
    for sec in SECTIONS:
        steps = [s for s in sorted(versions) if sec.matches(s)] if sec.many else [sec.pattern]
        if sec.many and not steps:
            if sec.optional:
                continue
            steps = [sec.pattern]
        if sec.group and sec.group != group:
            group = sec.group
            parts.append(f'<h2 class="group" id="g-{_slug(group)}">{H.esc(group)}</h2>')
        nav.append((_slug(steps[0]), sec.title if not sec.group else f"{sec.group}: {sec.title}"))
        for step in steps:
            label = (
                f"{sec.title}: {step.split('/', 1)[1]}"
                if sec.many and step in versions
                else sec.title
            )
            html, summ = _section(sec, step, label, camp, found, redraw)
            parts.append(html)
            summaries.append(summ)
            shown.add(step)
    for step in sorted(set(versions) - shown):  # steps no section declares
        html, summ = _section(section_of(step), step, step, camp, found, redraw)
        parts.append(html)
        summaries.append(summ)
    not_run = [s.step for s in summaries if s.status == "not run"]
    if not_run:
        found.append(Finding("info", "-", f"{len(not_run)} step(s) not run: {', '.join(not_run)}"))
    verdicts = command_verdicts(camp)
    testlog, log_found = _testlog_html(camp, log)
    found = sorted([*log_found, *found], key=lambda f: LEVELS.index(f.level))
    items = "".join(
        f'<li class="{f.level}">{H.esc(f.level)}: [{H.esc(f.step)}] {H.esc(f.message)}</li>'
        for f in found
    )
    warn = (
        f'<section class="step" id="warnings" data-step="warnings"><h2>Warnings</h2>'
        f'<ul class="warnings">{items or "<li class=info>none</li>"}</ul></section>'
    )
    name = title or f"EFT campaign report: {Path(store).resolve().parent.name}"
    meta = (
        f"campaign file {H.esc(store)} &middot; generated {H.esc(utc_now())} by eftcli {H.esc(__version__)}"
        f" &middot; {len(versions)} steps recorded &middot; units: kip, in, s, ksi, in^3/s"
    )
    tests = test_verdicts(camp)
    first = _verdict_html(verdicts, found, tests)
    doc = H.page(name, meta, first, nav, testlog + warn + "".join(parts))
    return Report(
        doc, tuple(verdicts), tuple(summaries), tuple(found), str(store), tests=tuple(tests)
    )


__all__ = [
    "COMPARE_TOLERANCE",
    "WORDS",
    "CommandVerdict",
    "Finding",
    "Report",
    "SectionSummary",
    "build_report",
    "command_verdicts",
]
