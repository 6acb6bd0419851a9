"""`eft report`: the campaign report, one self-contained HTML file (figures embedded)."""

from __future__ import annotations

from pathlib import Path

import typer

from .common import FORCE, note, print_table


def report(
    store: Path = typer.Argument(
        ..., help="Campaign file (HDF5), e.g. build/sdof-cart/campaign.h5."
    ),
    out: Path = typer.Option(..., "--out", "-o", help="HTML file to write."),
    base: Path = typer.Option(
        None,
        "--base",
        help="Directory the recorded input paths are relative to (default: where each step ran).",
    ),
    title: str = typer.Option(
        None, "--title", help="Page title (default: from the campaign's directory)."
    ),
    log: Path = typer.Option(
        None,
        "--log",
        help="TOML file whose [campaign] table heads the test log (a pipeline file); "
        "blanks to fill in by hand without it.",
    ),
    redraw: bool = typer.Option(
        False,
        "--redraw",
        help="Draw every figure from the campaign file, also where the step's --plot file is "
        "unchanged since it was recorded (by default that file is embedded).",
    ),
    force: bool = FORCE,
) -> None:
    """Write the campaign report: the go/no-go of each command first, the test log, the
    warnings, then each Appendix 3 step."""
    from ..fileio import check_output, write_text
    from ..report import build_report
    from ..testlog import read_test_log

    check_output(out, force)
    test_log = None if log is None else read_test_log(log)
    rep = build_report(store, base=base, title=title, log=test_log, redraw=redraw)
    write_text(out, rep.html, overwrite=force)
    for v in rep.verdicts:
        note(f"{v.command}: {v.word}" + "".join(f"\n  {r}" for r in v.reasons[:2]))
    print_table(
        f"{out}: {len(rep.sections)} sections",
        [(s.step, s.status, s.figures) for s in rep.sections],
        ("step", "status", "figures"),
    )

    for f in rep.findings:
        note(f"{f.level} ({f.step}): {f.message}")


def register(app: typer.Typer) -> None:
    """Add the top-level `report` command to the root app."""
    app.command("report")(report)
