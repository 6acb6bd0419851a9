"""The sections of the campaign report (:mod:`eftcli.report`), declared once per step kind.

A :class:`Section` names the steps it shows (``"identify/valve"``, or ``"check/*"`` for
every recorded ``check/<command>``), its title, how its result is read (the step's
registered result type, :mod:`eftcli.pipeline.registry`, unless the section names one),
the HTML of its body (by default every recorded field of the result with its unit and
thesis source) and its figures - the very functions the commands' ``--plot`` draws
(:mod:`eftcli.plots`).  Steps of the campaign file no section names get a generic section
at the end.

A new kind of step plugs its section in with one declaration, as the evaluation of a
recorded test (``eft evaluate``, step ``evaluate/<test>``) does under the "Tests" heading
(:mod:`eftcli.report_tests`)::

    from eftcli.report_sections import FigureSpec, Section, register_section

    register_section(
        Section(
            "evaluate/*",
            "Evaluated test",
            body=evaluation_html,                   # (result, step, campaign) -> HTML
            figures=(FigureSpec(tracking_figure_of, "Force against command (Fig. 6.14)",
                                output="_tracking.png"),),
            assess=evaluation_findings,             # (result, step, campaign) -> findings
            verdict=lambda ev: ev.verdict == "pass",
            group="Tests",
        )
    )

The findings of the step (its verdict against limits) come from
:data:`eftcli.report_findings.RULES` or the section's ``assess`` function.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import report_html as H
from .report_findings import Campaign, Finding, comparisons
from .results import Result
from .store import Version


@dataclass(frozen=True)
class FigureSpec:
    """One figure of a section: ``draw(result, step, campaign)`` returns a matplotlib Figure.

    ``output``: how the name of the PNG file the step's command drew of it ends (e.g.
    ``"_tracking.png"``), for a section of several figures; the report embeds that file
    while it has the SHA-256 recorded with the step (the one PNG of a one-figure section
    needs no name).
    """

    draw: Callable[[Any, str, Campaign], Any]
    caption: str
    output: str = ""


@dataclass(frozen=True)
class Section:
    """One kind of report section.

    Attributes
    ----------
    pattern : str
        A step name, or ``"<prefix>/*"`` for each recorded step under the prefix.
    title : str
        The section's title (``": <item>"`` is added for a ``/*`` pattern).
    result : type, optional
        The :class:`~eftcli.results.Result` type the step's version is read with (default:
        the step's registered type; a step with neither is shown as its recorded values).
    body : callable, optional
        ``body(result, step, campaign) -> str`` (HTML); default :func:`result_html`.
    figures : tuple of FigureSpec
        The section's figures, drawn from its result.
    assess : callable, optional
        ``assess(result, step, campaign) -> list of Finding``: the section's own findings
        (besides the rules of :mod:`eftcli.report_findings`).
    group : str
        A heading of the navigation the section belongs under (e.g. ``"Tests"``).
    verdict : callable, optional
        ``verdict(result) -> bool``: the step's own pass/fail, worn as its badge (PASS or
        FAIL; a PASS with findings of its own is amber, never green).
    tables : bool
        Show the version's recorded tables (their first rows) below the figures; ``False``
        where the tables are the figures' data (the ratio curves of a test).
    optional : bool
        A step kind a campaign need not have (the recorded tests, before the first test or
        for a pipeline without ``[tests]``): no "not run" section when none is recorded.
    """

    pattern: str
    title: str
    result: type | None = None
    body: Callable[[Any, str, Campaign], str] | None = None
    figures: tuple[FigureSpec, ...] = ()
    assess: Callable[[Any, str, Campaign], list[Finding]] | None = None
    group: str = ""
    verdict: Callable[[Any], bool] | None = None
    tables: bool = True
    optional: bool = False

    def matches(self, step: str) -> bool:
        """Whether the section shows ``step``."""
        if self.pattern.endswith("/*"):
            return step.startswith(self.pattern[:-1])
        return step == self.pattern

    @property
    def many(self) -> bool:
        """One section per recorded step under a prefix."""
        return self.pattern.endswith("/*")


# -- generic HTML of a result -------------------------------------------------------------
def _is_results(x: Any) -> bool:
    return isinstance(x, tuple) and bool(x) and all(isinstance(i, Result) for i in x)


def records_table(rows: Sequence[Result]) -> str:
    """Results of one type (e.g. a tuple of rows) as a table, one column per field."""
    kind = type(rows[0])
    fields = [f.name for f in kind.recorded_fields()]
    units = kind.units()
    heads = [f"{n} [{units[n]}]" if units.get(n) not in (None, "", "-") else n for n in fields]
    return H.table([[_plain(getattr(r, n)) for n in fields] for r in rows], heads)


def _plain(x: Any) -> Any:
    if isinstance(x, Result):
        return x.to_dict()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray | tuple):
        return [_plain(v) for v in x]
    return x


def result_html(result: Any, step: str = "", camp: Campaign | None = None) -> str:
    """Every recorded field of a result with its unit and thesis source; nested results,
    rows and long values folded away (by attribute: :meth:`Result.recorded_fields`)."""
    if not isinstance(result, Result):
        return ""
    units = {**type(result).units(), **result.record_units()}
    sources = type(result).sources()
    scalars, parts = [], []
    for f in result.recorded_fields():
        name, x = f.name, getattr(result, f.name)
        if isinstance(x, Result):
            parts.append(H.folded(f"{name}: {type(x).__name__}", result_html(x)))
        elif _is_results(x):
            parts.append(H.folded(f"{name} ({len(x)} rows)", records_table(x)))
        elif isinstance(x, str) and ("\n" in x and len(x) > 80):
            parts.append(H.folded(f"{name} ({x.count(chr(10)) + 1} lines)", H.pre(x)))
        elif isinstance(x, dict) and len(x) > 6:
            rows = [(k, _plain(v)) for k, v in x.items()]
            parts.append(H.folded(f"{name} ({len(x)} values)", H.table(rows, ("key", "value"))))
        elif isinstance(x, dict):  # e.g. confidence_95: one row per quantity, in its unit
            for k, v in x.items():
                unit = units.get(name) or units.get(str(k), "")
                scalars.append((f"{name}.{k}", _plain(v), unit, sources.get(name, "")))
        elif isinstance(x, np.ndarray | tuple | list) and len(x) > 8:
            parts.append(H.folded(f"{name} ({len(x)} values)", H.pre(H.fmt(_plain(x)))))
        else:
            scalars.append((name, _plain(x), units.get(name, ""), sources.get(name, "")))
    head = H.table(scalars, ("quantity", "value", "unit", "thesis")) if scalars else ""
    return head + "".join(parts)


def recorded_html(v: Version, result: Any) -> str:
    """The version's recorded values that the result type does not declare (or all of them
    for a step without a result type), folded away."""
    declared = set()
    if isinstance(result, Result):
        declared = {f.name for f in result.recorded_fields()}
        declared |= set(result.to_dict())
    rows = [(k, _plain(x), v.units.get(k, "")) for k, x in v.result.items() if k not in declared]
    if not rows:
        return ""
    table = H.table(rows, ("quantity", "value", "unit"))
    if result is None:
        return table
    return H.folded(f"also recorded ({len(rows)} values)", table)


def tables_html(v: Version, max_rows: int = 25) -> str:
    """The version's tables (not time histories, which the figures show), first rows."""
    out = ""
    for name, cols in v.tables.items():
        if not cols or "time" in cols:
            continue
        n = len(next(iter(cols.values())))
        names = list(cols)
        heads = [
            f"{c} [{v.units[f'{name}.{c}']}]" if f"{name}.{c}" in v.units else c for c in names
        ]
        shown = n if n <= max_rows else min(n, 10)
        rows = [[_cell_value(cols[c][i]) for c in names] for i in range(shown)]
        more = f" (first {shown} of {n} rows; eft store export writes all)" if n > shown else ""
        label = " (Table A3.1 layout)" if name == "flow_curve" else ""
        out += f"<h3>table {H.esc(name)}{label}{H.esc(more)}</h3>" + H.table(rows, heads)
    return out


def _cell_value(x: Any) -> Any:
    """A table cell: numpy scalars as Python, NaN (no value) as an empty cell."""
    x = x.item() if isinstance(x, np.generic) else x
    return "" if isinstance(x, float) and math.isnan(x) else x


# -- bodies of the Appendix 3 steps ---------------------------------------------------------
def _system_body(system: Any, step: str, camp: Campaign) -> str:
    from .config import SCHEMA

    rows = []
    for key, value in system.values.items():
        table, name = key.split(".")
        how = "derived" if key in system.derived else "given"
        rows.append((key, value, SCHEMA[table][name].unit, how, SCHEMA[table][name].source))
    rows.append(("natural frequency f_n", system.natural_frequency_hz, "Hz", "derived", "Eq. 3.38"))
    rows.append(("spring model", system.spring, "", "derived", "Section 4.4"))
    return (
        _comparison_html(camp)
        + "<h3>The system file</h3>"
        + H.table(rows, ("quantity", "value", "unit", "source", "thesis"))
    )


def _comparison_html(camp: Campaign) -> str:
    """Identified values against the system file the later steps used."""
    rows = [
        (
            f"{c.step}: {c.key}",
            c.identified,
            c.system_key,
            c.system_value,
            c.unit,
            f"{c.difference:+.4g}",
            "-" if c.relative is None else f"{100 * c.relative:+.1f}%",
        )
        for c in comparisons(camp)
    ]
    if not rows:
        return ""
    return (
        "<h3>Identified values against the system file</h3>"
        '<p class="small">The design, check and rehearsal steps read the system file, not the '
        "identified values; difference = identified - system file (in the unit shown), "
        "relative = difference / system file value.</p>"
        + H.table(
            rows,
            ("identified", "value", "system file", "value", "unit", "difference", "relative"),
        )
    )


def _gain_body(design: Any, step: str, camp: Campaign) -> str:
    g = design.result
    out = ""
    if g.p_gain_limit is not None:
        ok = g.p_gain_margin >= 0
        out += "<h3>The loop as run (the limit eft check applies)</h3>" + H.table(
            [
                ("controller P gain G_p", g.p_gain, "-", ""),
                ("P gain limit of the loop as run", g.p_gain_limit, "-", g.p_gain_limit_loop),
                (
                    "margin (limit - G_p) / limit",
                    f"{100 * g.p_gain_margin:+.1f}%",
                    "",
                    H.verdict_cell(ok, "stable" if ok else "UNSTABLE"),
                ),
            ],
            ("quantity", "value", "unit", ""),
        )
        if g.loop_text:
            out += f'<p class="small">{H.esc(g.loop_text)}</p>'
    out += "<h3>Appendix 3's analysis: the P controller alone (for information)</h3>" + H.table(
        [
            ("max P gain (Routh)", g.max_p_gain, "-"),
            ("max P gain (roots)", g.max_p_gain_roots, "-"),
            ("crossing mode frequency", g.crossing_frequency_hz, "Hz"),
            ("max P gain with the D gain G_d (roots)", g.max_p_gain_with_d_gain, "-"),
            (
                f"P-only model at G_p = {g.p_gain:.4g}",
                "stable" if g.stable_p_only else "unstable (P only)",
                "",
            ),
        ],
        ("quantity", "value", "unit"),
    )
    col = g.routh_first_column
    if col:
        n = len(col)
        rows = [(f"s^{n - 1 - i}", c, "+" if c > 0 else "-") for i, c in enumerate(col)]
        out += f"<h3>Routh array, first column at G_p = {H.esc(H.fmt(g.p_gain))} (P only)</h3>"
        out += H.table(rows, ("row", "first column", "sign"))
    poles = g.pole_list()
    if poles:
        rows = [(p.real, p.imag, p.frequency_hz, p.damping_ratio) for p in poles]
        out += f"<h3>Poles at G_p = {H.esc(H.fmt(g.p_gain))} (P only)</h3>"
        out += H.table(rows, ("real, rad/s", "imag, rad/s", "frequency, Hz", "damping ratio"))
    return out + H.folded("every recorded value", result_html(g))


def _row_verdict(item: Any, robust: Any) -> H.Cell:
    if not item.passed:
        return H.verdict_cell(False)
    if robust is not None and robust.worst_margin < 0:
        return H.verdict_cell(None, f"MARGINAL ({robust.corners_failed} corners)")
    return H.verdict_cell(True)


def check_rows_html(check: Any) -> str:
    """The rows of a go/no-go (``eft check``): each limit with its margin and verdict (and
    the worst corner with ``--robust``)."""
    robust = bool(check.robust)
    heads = ["group", "check", "value", "limit", "unit", "margin", "time (s)", "verdict"]
    if robust:
        heads += ["worst value", "worst margin", "worst corner"]
    rows = []
    for item in check.items:
        op = "<=" if item.kind == "max" else ">="
        r = check.robust_row(item.name)
        row = [
            item.group,
            item.name,
            item.value,
            f"{op} {H.fmt(item.limit, 4)}",
            item.unit,
            f"{100 * item.margin:.1f}%" if math.isfinite(item.margin) else str(item.margin),
            "-" if item.time is None else f"{item.time:.3f}",
            _row_verdict(item, r),
        ]
        if robust:
            row += (
                ["", "", ""]
                if r is None
                else [r.worst_value, f"{100 * r.worst_margin:.1f}%", r.worst_corner]
            )
        rows.append(row)
    return H.table(rows, heads)


def _check_body(check: Any, step: str, camp: Campaign) -> str:
    out = f"<p>verdict <b>{H.esc(check.verdict)}</b>"
    out += "".join(f"<br>{H.esc(r)}" for r in check.reasons) + "</p>"
    if check.uncertainty is not None:
        out += (
            f'<p class="small">robust: {len(check.corners)} corners of [uncertainty], '
            f"{check.corners_failed} with a row beyond its limit"
            + (f"; first to break: {H.esc(check.first_to_break)}" if check.first_to_break else "")
            + "</p>"
        )
    out += check_rows_html(check)
    rules = [(i.name, i.rule) for i in check.items]
    out += H.folded("the rule of each row", H.table(rules, ("check", "rule")))
    for name in ("stability", "rehearsal", "content", "uncertainty"):
        part = getattr(check, name)
        if isinstance(part, Result):
            out += H.folded(f"{name}: {type(part).__name__}", result_html(part))
    return out


def _files_body(result: Any, step: str, camp: Campaign) -> str:
    """The files an export step wrote, with their SHA-256 and (for text) their contents."""
    v = camp.versions[step]
    rows = [(o.path, o.sha256) for o in v.outputs]
    out = H.table(rows, ("file", "SHA-256")) if rows else ""
    for o in v.outputs:
        # the import records a text output as "<stem>_text" (eftcli.store_import)
        text = v.result.get(f"{Path(o.path).stem}_text")
        if isinstance(text, str):
            n = text.count("\n") + 1
            out += H.folded(f"{Path(o.path).name}: {n} lines (shown when printed)", H.pre(text))
    return out


# -- figures ----------------------------------------------------------------------------------
def _valve_fig(r: Any, step: str, camp: Campaign) -> Any:
    from .plots.identify import valve_figure

    return valve_figure(r)


def _flow_fig(r: Any, step: str, camp: Campaign) -> Any:
    from .plots.identify import flow_figure

    return flow_figure(r)


def _stiffness_fig(r: Any, step: str, camp: Campaign) -> Any:
    from .plots.identify import stiffness_figure

    return stiffness_figure(r)


def _damping_fig(r: Any, step: str, camp: Campaign) -> Any:
    from .plots.identify import damping_figure

    return damping_figure(r)


def _gain_fig(r: Any, step: str, camp: Campaign) -> Any:
    from .plots.design import gain_figure

    return gain_figure(r)


def _command_fig(r: Any, step: str, camp: Campaign) -> Any:
    from .errors import EftError
    from .plots.records import command_figure

    if r.trace is None:
        raise EftError(f"{step}: the command's samples were not recorded")
    return command_figure(r.trace, step, camp.natural_frequency)


def _rehearsal_fig(r: Any, step: str, camp: Campaign) -> Any:
    from .errors import EftError
    from .plots.simulate import rehearsal_figure

    if r.run is None:
        raise EftError(f"{step}: the rehearsal's channels were not recorded")
    peak = None if r.expected is None else r.expected.peak_displacement_expected
    return rehearsal_figure(
        [(step.split("/", 1)[1], r.run, r.startup)],
        natural_frequency=r.natural_frequency,
        expected_peak=peak,
    )


#: The sections of the Appendix 3 steps, in report order.
SECTIONS: list[Section] = [
    Section("system", "The test system", body=_system_body),
    Section(
        "identify/valve",
        "Identify servovalve dynamics",
        figures=(
            FigureSpec(
                _valve_fig,
                "Servovalve frequency response, Eq. (A3.4) fit and coherence (Fig. A3.1)",
            ),
        ),
    ),
    Section(
        "identify/flow",
        "Identify servovalve flow property",
        figures=(
            FigureSpec(
                _flow_fig, "No-load flow curve: the runs and their mean (Fig. 4.8, Table A3.1)"
            ),
        ),
    ),
    Section(
        "identify/stiffness",
        "Identify structural properties: static stiffness",
        figures=(
            FigureSpec(_stiffness_fig, "Static loading test and fitted stiffness (Fig. 4.10)"),
        ),
    ),
    Section(
        "identify/damping",
        "Identify structural properties: free vibration",
        figures=(
            FigureSpec(
                _damping_fig, "Free vibration and the fitted Eq. (3.38) response (Fig. 4.11)"
            ),
        ),
    ),
    Section(
        "design/gain",
        "Maximum controller P gain",
        body=_gain_body,
        figures=(
            FigureSpec(_gain_fig, "Maximum P gain against leakage (Fig. 7.2) and the poles at G_p"),
        ),
    ),
    Section("design/flow-test", "Flow-test plan"),
    Section(
        "commands/*",
        "Command",
        figures=(FigureSpec(_command_fig, "Command and its Fourier amplitude (Figs. 6.3-6.6)"),),
    ),
    Section("check/*", "Go/no-go: match test and equipment capacity", body=_check_body),
    Section("design/compensation", "Compensation constants"),
    Section("export/header", "DSP header (eft_nonlinear.h)", body=_files_body),
    Section("export/compensator", "Portable compensator (C99)", body=_files_body),
    Section(
        "rehearse/*",
        "Rehearsal on the simulated test system",
        figures=(
            FigureSpec(
                _rehearsal_fig,
                "Force tracking in a zoom window, Fourier amplitudes and their ratio (Figs. 5.16-5.17), "
                "spool demand and displacement",
            ),
        ),
    ),
]


def register_section(section: Section, before: str | None = None) -> Section:
    """Add a section kind (before the section whose pattern is ``before``, else at the end).

    Raises
    ------
    OptionError
        When a section of that pattern is declared already.
    """
    from .errors import OptionError

    if any(s.pattern == section.pattern for s in SECTIONS):
        raise OptionError(f"report section {section.pattern!r} is declared twice")
    at = next((i for i, s in enumerate(SECTIONS) if s.pattern == before), len(SECTIONS))
    SECTIONS.insert(at, section)
    return section


def section_of(step: str) -> Section | None:
    """The declared section that shows ``step`` (``None``: a generic one)."""
    return next((s for s in SECTIONS if s.matches(step)), None)


def result_type(step: str) -> type | None:
    """The result type a step is read with: its section's, else the registry's."""
    sec = section_of(step)
    if sec is not None and sec.result is not None:
        return sec.result
    from .pipeline import step_of

    try:
        return step_of(step).result
    except KeyError:
        return None


__all__ = [
    "SECTIONS",
    "FigureSpec",
    "Section",
    "check_rows_html",
    "records_table",
    "recorded_html",
    "register_section",
    "result_html",
    "result_type",
    "section_of",
    "tables_html",
]
