"""The campaign report: one self-contained HTML file a lab can put in its test log.

Built from the campaign file alone (:mod:`eftcli.store`): the system, each Appendix 3
step's result with units, provenance and a thesis-style figure, warnings first (listed in
:mod:`eftcli.report_findings`).

A step that was never recorded, or was recorded as ``missing`` (its command was not
available), appears as "not run" - never with invented values.  Where a figure needs
the measured data (static test, free vibration) and the campaign holds only the fit,
the data are read from the step's recorded input file when that file still has the
recorded SHA-256; otherwise the figure is drawn from the fit alone and says so.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import report_html as H
from ._version import __version__
from .report_findings import (
    COMPARE_TOLERANCE,
    Finding,
    comparisons,
    find_table,
    findings,
    num,
)
from .store import Version, current_versions, utc_now

#: The Appendix 3 steps in report order: (step or prefix*, title).
STEPS: tuple[tuple[str, str], ...] = (
    ("system", "The test system"),
    ("identify/valve", "Identify servovalve dynamics"),
    ("identify/flow", "Identify servovalve flow property"),
    ("identify/stiffness", "Identify structural properties: static stiffness"),
    ("identify/damping", "Identify structural properties: free vibration"),
    ("design/gain", "Maximum controller P gain (Routh)"),
    ("design/flow-test", "Flow-test plan"),
    ("commands/*", "Commands"),
    ("check/*", "Match test and equipment capacity"),
    ("design/compensation", "Compensation constants"),
    ("export/header", "DSP header (eft_nonlinear.h)"),
    ("export/compensator", "Portable compensator (C99)"),
    ("rehearse/*", "Rehearsal on the simulated test system"),
)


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
    """The built report: HTML text, its sections and its warnings."""

    html: str
    sections: tuple[SectionSummary, ...]
    findings: tuple[Finding, ...]
    store: str
    created_utc: str = field(default_factory=utc_now)

    def to_dict(self) -> dict[str, Any]:
        return {
            "store": self.store,
            "created_utc": self.created_utc,
            "sections": [s.to_dict() for s in self.sections],
            "findings": [f.to_dict() for f in self.findings],
        }


# -- helpers ---------------------------------------------------------------------------
def _slug(step: str) -> str:
    return "s-" + "".join(c if c.isalnum() else "-" for c in step)


def _input_columns(
    v: Version, base: Path | None, wanted: tuple[str, ...]
) -> dict[str, np.ndarray] | None:
    """Columns of a recorded CSV input that still has its recorded SHA-256, else None."""
    from .fileio import sha256_file

    for rec in v.inputs:
        p = v.resolve(rec.path, base)
        if p.suffix.lower() != ".csv" or not p.is_file() or sha256_file(p) != rec.sha256:
            continue
        try:
            import pandas as pd

            df = pd.read_csv(p, comment="#")
        except (ValueError, OSError):
            continue
        if all(c in df.columns for c in wanted):
            return {c: df[c].to_numpy(dtype=float) for c in wanted}
    return None


def _system_html(v: Version) -> str:
    derived = set(v.result.get("derived_keys", []))
    rows = [
        (k, val, v.units.get(k, ""), "derived" if k in derived else "given")
        for k, val in v.result.items()
        if k != "derived_keys"
    ]
    return "<h3>The system file</h3>" + H.table(rows, ("quantity", "value", "unit", "source"))


def _comparison_html(versions: dict[str, Version]) -> str:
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
        for c in comparisons(versions)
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
            (
                "identified",
                "value",
                "system file",
                "value",
                "unit",
                "difference",
                "relative",
            ),
        )
    )


def _gain_html(v: Version) -> str:
    r = v.result
    out = ""
    col = r.get("routh_first_column")
    if isinstance(col, list) and col:
        n = len(col)
        rows = [(f"s^{n - 1 - i}", c, "+" if (num(c) or 0) > 0 else "-") for i, c in enumerate(col)]
        out += f"<h3>Routh array, first column at G_p = {H.esc(H.fmt(r.get('p_gain')))}</h3>"
        out += H.table(rows, ("row", "first column", "sign"))
    gmax, gp = num(r.get("max_p_gain")), num(r.get("p_gain"))
    if gmax and gp is not None:
        out += (
            f"<p>P-gain margin: (G_p,max - G_p) / G_p,max = ({H.fmt(gmax)} - {H.fmt(gp)}) / "
            f"{H.fmt(gmax)} = <b>{100 * (gmax - gp) / gmax:+.1f}%</b> "
            f"({'stable' if gp < gmax else 'beyond the Routh limit'}).</p>"
        )
    poles = r.get("poles")
    if (
        isinstance(poles, list)
        and poles
        and all(isinstance(p, list) and len(p) == 2 for p in poles)
    ):
        fr = r.get("pole_frequency_hz") or [None] * len(poles)
        zr = r.get("pole_damping_ratio") or [None] * len(poles)
        rows = [(p[0], p[1], f, z) for p, f, z in zip(poles, fr, zr, strict=False)]
        out += H.table(rows, ("real, rad/s", "imag, rad/s", "frequency, Hz", "damping ratio"))
    return out


def _flatten(result: dict[str, Any]) -> dict[str, Any]:
    """Nested objects as dotted keys (``lead_coefficients.c_cur``), one level deep."""
    out: dict[str, Any] = {}
    for k, val in result.items():
        if isinstance(val, dict) and val and all(not isinstance(x, dict) for x in val.values()):
            out.update({f"{k}.{kk}": vv for kk, vv in val.items()})
        else:
            out[k] = val
    return out


def _result_html(v: Version, skip: tuple[str, ...] = ()) -> str:
    """Result values as a table; lists of records as tables; large objects folded away."""
    scalars, lists, folded = [], [], []
    hide_text = "checks" in v.result
    columns = {c: len(a) for cols in v.tables.values() for c, a in cols.items()}
    for key, val in v.result.items():
        if key in skip or (hide_text and key.endswith("_text")):
            continue
        if isinstance(val, list) and len(val) > 8 and columns.get(key) == len(val):
            continue  # shown as a column of the step's table below
        if isinstance(val, dict) and len(val) > 6:  # e.g. a simulation's plant parameters
            rows = [(k, x, "") for k, x in _flatten(val).items()]
            folded.append((key, rows))
            continue
        for k, x in _flatten({key: val}).items():
            if isinstance(x, list) and x and all(isinstance(r, dict) for r in x):
                lists.append((k, x))
            elif isinstance(x, str) and ("\n" in x and len(x) > 80):
                lists.append((k, x))
            else:
                unit = v.units.get(k, "")
                if not unit and k.startswith("confidence_95."):
                    unit = v.units.get(k.split(".", 1)[1], "")
                scalars.append((k, x, unit))
    out = H.table(scalars, ("quantity", "value", "unit")) if scalars else ""
    for k, val in lists:
        out += f"<h3>{H.esc(k)}</h3>"
        if isinstance(val, str):
            n = val.count("\n") + 1
            out += H.folded(f"{n} lines (click to show; shown when printed)", H.pre(val))
        else:
            cols = list(dict.fromkeys(c for r in val for c in r))
            out += H.table([[r.get(c, "") for c in cols] for r in val], cols)
    for k, rows in folded:
        out += (
            f"<details><summary>{H.esc(k)} ({len(rows)} values)</summary>"
            + H.table(rows, ("quantity", "value", "unit"))
            + "</details>"
        )
    return out


def _tables_html(v: Version, skip: set[str], max_rows: int = 25) -> str:
    out = ""
    for name, cols in v.tables.items():
        if name in skip or not cols:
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


def _provenance_html(v: Version, stale: list[Any]) -> str:
    changed = {s.path for s in stale}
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


# -- figures per step --------------------------------------------------------------------
Figure = Callable[[Version, Path, dict[str, Any]], list[tuple[bytes, str]]]


def _fig_valve(v: Version, base: Path | None, ctx: dict[str, Any]) -> list[tuple[bytes, str]]:
    from .plots import report as P

    r = v.result
    g, fn, z = (
        num(r.get("gain")),
        num(r.get("natural_frequency_hz")),
        num(r.get("damping_ratio")),
    )
    if g is None or fn is None or z is None:
        return []
    data = find_table(v, ("frequency",))
    return [
        (
            P.valve_bode(g, fn, z, data, f_fit=num(r.get("f_max_hz"))),
            "Servovalve frequency response and fitted Eq. (A3.4) model (Fig. A3.1)",
        )
    ]


def _fig_flow(v: Version, base: Path | None, ctx: dict[str, Any]) -> list[tuple[bytes, str]]:
    from .plots import report as P

    t = find_table(v, ("spool", "flow"))
    if t is None:
        return []
    skip = {"spool", "flow", "extrapolated", "samples", "spread"}
    runs = {
        c: np.asarray(a, dtype=float)
        for c, a in t.items()
        if c not in skip and np.asarray(a).dtype.kind in "fiu"
    }
    return [
        (
            P.flow_curve(
                np.asarray(t["spool"], float),
                np.asarray(t["flow"], float),
                runs,
                num(v.result.get("initial_flow_gain")),
            ),
            "No-load flow curve: per-run points and mean curve (Fig. 4.8, Table A3.1)",
        )
    ]


def _fig_stiffness(v: Version, base: Path | None, ctx: dict[str, Any]) -> list[tuple[bytes, str]]:
    from .plots import report as P

    k = num(v.result.get("stiffness"))
    if k is None:
        return []
    data = find_table(v, ("displacement", "force")) or _input_columns(
        v, base, ("displacement", "force")
    )
    xmax = float(np.max(np.abs(data["displacement"]))) if data else 1.0
    x = np.linspace(-xmax, xmax, 101)
    k2, x0 = num(v.result.get("stiffness_2")), num(v.result.get("precompression"))
    if k2 is not None and x0 is not None:
        y = np.where(np.abs(x) <= x0, k * x, np.sign(x) * (k * x0 + k2 * (np.abs(x) - x0)))
        label = f"bilinear fit k = {k:.4g}, k2 = {k2:.4g} kip/in, x0 = {x0:.3g} in"
    else:
        y, label = k * x, f"linear fit k = {k:.4g} kip/in"
    note = "" if data else " (measured data not available: fit only)"
    return [
        (
            P.static_stiffness(
                data["displacement"] if data else None,
                data["force"] if data else None,
                [(label, x, y)],
            ),
            "Static loading test and fitted stiffness (Fig. 4.10)" + note,
        )
    ]


def _fig_damping(v: Version, base: Path | None, ctx: dict[str, Any]) -> list[tuple[bytes, str]]:
    from .plots import report as P

    for col in ("displacement", "velocity"):
        data = find_table(v, ("time", col)) or _input_columns(v, base, ("time", col))
        if data is not None:
            break
    if data is None:
        return []
    t, y = data["time"], data[col]
    z, fn = num(v.result.get("damping_ratio")), num(v.result.get("natural_frequency_hz"))
    env = None
    if z is not None and fn is not None:
        env = (
            t,
            float(np.max(np.abs(y[: max(5, y.size // 20)])))
            * np.exp(-z * 2 * np.pi * fn * (t - t[0])),
        )
    unit = "in" if col == "displacement" else "in/s"
    fit = num(v.result.get("fit_duration"))
    return [
        (
            P.free_vibration(
                t, y, env, f"{col}, {unit}", None if fit is None else float(t[0]) + fit
            ),
            "Free vibration and the fitted viscous decay (Fig. 4.11)",
        )
    ]


def _fig_gain(v: Version, base: Path | None, ctx: dict[str, Any]) -> list[tuple[bytes, str]]:
    from .plots import report as P

    for cols in v.tables.values():
        keys = list(cols)
        lk = next((c for c in keys if "leakage" in c), None)
        gk = next((c for c in keys if "gain" in c), None)
        if lk and gk:
            return [
                (
                    P.xy_curve(
                        np.asarray(cols[lk], float),
                        np.asarray(cols[gk], float),
                        "proportional leakage C_l, in^3/s/ksi",
                        "maximum P gain",
                        "Maximum P gain against leakage (Fig. 7.2)",
                        ctx.get("p_gain"),
                    ),
                    "Maximum stable P gain against proportional leakage (Fig. 7.2)",
                )
            ]
    return []


def _fig_command(v: Version, base: Path | None, ctx: dict[str, Any]) -> list[tuple[bytes, str]]:
    from .plots import report as P

    t = find_table(v, ("time", "force"))
    if t is None:
        return []
    return [
        (
            P.command(np.asarray(t["time"], float), np.asarray(t["force"], float), ctx.get("fn")),
            "Command and its Fourier amplitude (Figs. 6.3-6.6)",
        )
    ]


def _fig_rehearse(v: Version, base: Path | None, ctx: dict[str, Any]) -> list[tuple[bytes, str]]:
    from .plots import report as P

    t = find_table(v, ("time", "command", "force"))
    if t is None:
        return []
    spool = np.asarray(t["spool"], float) if "spool" in t else None
    return [
        (
            P.rehearsal(
                np.asarray(t["time"], float),
                np.asarray(t["command"], float),
                np.asarray(t["force"], float),
                spool,
                ctx.get("fn"),
            ),
            "Force tracking (time, Fourier amplitude) and spool demand (Figs. 5.16-5.17)",
        )
    ]


FIGURES: dict[str, Figure] = {
    "identify/valve": _fig_valve,
    "identify/flow": _fig_flow,
    "identify/stiffness": _fig_stiffness,
    "identify/damping": _fig_damping,
    "design/gain": _fig_gain,
    "commands": _fig_command,
    "rehearse": _fig_rehearse,
}


# -- warnings ----------------------------------------------------------------------------
# -- sections ----------------------------------------------------------------------------
def _section(
    step: str, title: str, v: Version | None, base: Path | None, ctx: dict[str, Any]
) -> tuple[str, SectionSummary]:
    sid = _slug(step)
    if v is None or v.status == "missing":
        why = v.note if v is not None else "no result recorded in the campaign file"
        body = f"<p><b>not run</b>: {H.esc(why)}</p>"
        if v is not None:
            body += _provenance_html(v, [])
        html = f'<section class="step" id="{sid}" data-step="{H.esc(step)}" data-status="not run"><h2>{H.esc(title)} <span class="small">({H.esc(step)})</span>{H.badge("not run")}</h2>{body}</section>'
        return html, SectionSummary(step, title, "not run", 0)
    stale = v.stale_inputs(base)
    status = v.status
    figs: list[tuple[bytes, str]] = []
    fig = FIGURES.get(step) or FIGURES.get(step.split("/")[0])
    figure_note = ""
    if fig is not None:
        try:
            figs = fig(v, base, ctx)
        except (ValueError, KeyError, IndexError) as exc:  # a figure must not sink the report
            figure_note = f'<p class="small">figure not drawn: {H.esc(exc)}</p>'
    body = ""
    if status == "failed":
        body += (
            f"<p><b>FAILED</b>: {H.esc(v.note or 'the step reported a failure (see below)')}</p>"
        )
    if step == "system":
        body += _comparison_html(ctx.get("versions", {})) + _system_html(v)
    elif step == "design/gain":
        body += _result_html(
            v,
            skip=(
                "coefficients",
                "routh_first_column",
                "routh_array",
                "poles",
                "pole_frequency_hz",
                "pole_damping_ratio",
                "leakage_curve",
            ),
        )
        body += _gain_html(v)
    else:
        body += _result_html(v)
    if step.startswith("commands/"):
        chk = ctx.get("versions", {}).get("check/" + step.split("/", 1)[1])
        verdict = "not run" if chk is None or chk.status == "missing" else chk.status
        word = {"ok": "passes", "failed": "FAILS"}.get(verdict, "not run")
        body += (
            f'<p>Capacity check (Appendix 3): <a href="#{_slug(chk.step) if chk else ""}">{word}</a>'
            f"{H.badge(verdict)}</p>"
        )
    body += "".join(H.image(png, alt) for png, alt in figs) + figure_note
    shown = {
        n
        for n, cols in v.tables.items()
        if step.startswith(("commands/", "rehearse/")) and "time" in cols
    }
    body += _tables_html(v, shown)
    body += _provenance_html(v, stale)
    badges = H.badge(status) + (H.badge("stale") if stale else "")
    html = (
        f'<section class="step" id="{sid}" data-step="{H.esc(step)}" data-status="{H.esc(status)}">'
        f'<h2>{H.esc(title)} <span class="small">({H.esc(step)})</span>{badges}</h2>{body}</section>'
    )
    return html, SectionSummary(step, title, status, len(figs))


def build_report(
    store: str | os.PathLike[str],
    *,
    base: str | os.PathLike[str] | None = None,
    title: str | None = None,
) -> Report:
    """Build the HTML report of a campaign file.

    Parameters
    ----------
    store : path-like
        Campaign HDF5 file (:mod:`eftcli.store`).
    base : path-like, optional
        Directory that the recorded relative input paths are relative to (default: the
        working directory, where ``make`` ran the steps); used for the stale-step check
        and to read measured data for figures.
    title : str, optional
        Page title (default: from the campaign file's directory name).

    Returns
    -------
    Report
    """
    versions = current_versions(store)
    # None: each version's relative paths resolve against the directory it was recorded in.
    base_dir = Path(base) if base is not None else None
    system = versions.get("system")
    ctx: dict[str, Any] = {}
    if system is not None and system.status != "missing":
        ctx["fn"] = num(system.result.get("natural_frequency_hz"))
        ctx["p_gain"] = num(system.result.get("controller.p_gain"))
    ctx["versions"] = versions
    found = findings(versions, base_dir)
    parts: list[str] = []
    summaries: list[SectionSummary] = []
    nav: list[tuple[str, str]] = [("warnings", "Warnings")]
    seen: set[str] = set()
    for pattern, title_ in STEPS:
        if pattern.endswith("/*"):
            prefix = pattern[:-1]
            names = sorted(s for s in versions if s.startswith(prefix))
            if not names:
                names = [prefix + "*"]
            for name in names:
                v = versions.get(name)
                label = f"{title_}: {name[len(prefix) :]}" if v is not None else title_
                html, summ = _section(name if v is not None else pattern, label, v, base_dir, ctx)
                parts.append(html)
                summaries.append(summ)
                seen.add(name)
            nav.append((_slug(names[0] if names[0] in versions else pattern), title_))
        else:
            html, summ = _section(pattern, title_, versions.get(pattern), base_dir, ctx)
            parts.append(html)
            summaries.append(summ)
            seen.add(pattern)
            nav.append((_slug(pattern), title_))
    for name in sorted(set(versions) - seen):  # steps this report does not know by name
        html, summ = _section(name, name, versions[name], base_dir, ctx)
        parts.append(html)
        summaries.append(summ)
    not_run = [s.step for s in summaries if s.status == "not run"]
    if not_run:
        found.append(Finding("info", "-", f"{len(not_run)} step(s) not run: {', '.join(not_run)}"))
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
    doc = H.page(name, meta, nav, warn + "".join(parts))
    return Report(doc, tuple(summaries), tuple(found), str(store))


__all__ = [
    "COMPARE_TOLERANCE",
    "Finding",
    "Report",
    "SectionSummary",
    "build_report",
]
