"""`eft store ...`: browse and extend the campaign file (HDF5) of a test campaign."""

from __future__ import annotations

from pathlib import Path

import typer

from .common import FORCE, command_line, note, print_table

STORE_ARG = typer.Argument(..., help="Campaign file (HDF5), e.g. build/sdof-cart/campaign.h5.")


def _parse_pairs(pairs: list[str], option: str) -> dict[str, str]:
    from ..errors import OptionError

    out: dict[str, str] = {}
    for item in pairs:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise OptionError(f"{option} {item!r}: expected KEY=VALUE")
        out[key.strip()] = value.strip()
    return out


def _value(text: str) -> object:
    """A --set value: number, true/false, or text."""
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _brief(value: object) -> object:
    if isinstance(value, list | dict):
        import json

        text = json.dumps(value)
        return text if len(text) <= 70 else text[:67] + "..."
    return value


def ls(
    store: Path = STORE_ARG,
    all_versions: bool = typer.Option(
        False, "--all", help="List every version, not only the current one."
    ),
) -> None:
    """List the steps recorded in a campaign file, their versions and status."""
    from ..store import list_versions

    versions = list_versions(store)
    rows = []
    for v in versions:
        if not all_versions and not v.current:
            continue
        count = sum(1 for w in versions if w.step == v.step)
        stale = len(v.stale_inputs())
        rows.append(
            (
                v.step,
                f"v{v.version:03d}" + ("" if all_versions or count == 1 else f" of {count}"),
                v.status,
                v.created_utc,
                f"{stale} changed" if stale else "unchanged",
                ", ".join(v.tables) or "-",
            )
        )
    print_table(
        f"{store}: {len({v.step for v in versions})} steps, {len(versions)} versions",
        rows,
        ("step", "version", "status", "recorded (UTC)", "inputs", "tables"),
    )


def show(
    store: Path = STORE_ARG,
    path: str = typer.Argument(
        ..., help="Step, e.g. identify/valve (current) or identify/valve/v001."
    ),
) -> None:
    """Show one recorded version: result values with units, provenance and tables."""
    from ..store import read_version

    v = read_version(store, path)
    note(f"{v.path}  status={v.status}  recorded {v.created_utc}  eftcli {v.tool_version}")
    note(f"command: {v.command_line or '(not recorded)'}")
    if v.note:
        note(f"note: {v.note}")
    print_table("result", [(k, _brief(val), v.units.get(k, "")) for k, val in v.result.items()])
    stale = {s.path for s in v.stale_inputs()}
    files = [
        ("input", i.path, i.sha256[:16], "changed" if i.path in stale else "") for i in v.inputs
    ]
    files += [("output", o.path, o.sha256[:16], "") for o in v.outputs]
    if files:
        print_table("files (SHA-256)", files, ("role", "path", "sha256", "since"))
    for name, cols in v.tables.items():
        n = len(next(iter(cols.values()))) if cols else 0
        units = ", ".join(f"{c} [{v.units.get(f'{name}.{c}', '-')}]" for c in cols)
        note(f"table {name}: {n} rows: {units}")  # note() prints "[in/s]" as it is


def export(
    store: Path = STORE_ARG,
    path: str = typer.Argument(
        ..., help="Table: <step>[/vNNN][/tables]/<name>, e.g. identify/flow/flow."
    ),
    out: Path = typer.Option(..., "--out", "-o", help="CSV file to write."),
    force: bool = FORCE,
) -> None:
    """Write a table of the campaign file to CSV."""
    from ..store import export_table

    table = export_table(store, path, out, overwrite=force)
    note(f"wrote {out}: {table.nrows} rows from {table.path}")
    print_table("columns", [(c, table.units.get(c, "")) for c in table.columns], ("column", "unit"))


def add(
    store: Path = STORE_ARG,
    step: str = typer.Argument(..., help="Step name, e.g. design/gain."),
    files: list[Path] = typer.Argument(
        None,
        help="Files the step wrote: .json (result), .csv / .h5 (tables), .toml (system file); "
        "other files are recorded by SHA-256 only.",
    ),
    inputs: list[Path] = typer.Option(
        [], "--input", "-i", help="A file the step read (repeatable); its SHA-256 is recorded."
    ),
    units: list[str] = typer.Option(
        [], "--unit", help="KEY=UNIT for a result value or TABLE.COLUMN (repeatable)."
    ),
    values: list[str] = typer.Option(
        [], "--set", help="KEY=VALUE extra result value (repeatable)."
    ),
    status: str = typer.Option(
        "ok", "--status", help="ok, failed (the step ran and failed) or missing."
    ),
    why: str = typer.Option("", "--note", help="Free text, e.g. why the step is missing."),
    max_rows: int = typer.Option(
        None, "--max-rows", help="Keep every k-th row of longer tables so at most this many remain."
    ),
    cmd: str = typer.Option(
        "", "--command", help="Command line that produced the files (default: this command)."
    ),
) -> None:
    """Record files produced by a command without --store as a new version of a step."""
    from ..store_import import import_files

    path = import_files(
        store,
        step,
        files or [],
        inputs=inputs,
        units=_parse_pairs(units, "--unit"),
        values={k: _value(v) for k, v in _parse_pairs(values, "--set").items()},
        command_line=cmd or command_line(),
        status=status,
        note=why,
        max_rows=max_rows,
    )
    note(f"recorded {step} ({status}) as {path} in {store}")


def check(store: Path = STORE_ARG) -> None:
    """Verify a campaign file: its checksum, and that every version reads and matches its own
    content_sha256; exit code 2 (and the last good version) when it is damaged."""
    from ..errors import DamagedFileError
    from ..store_integrity import check_campaign

    c = check_campaign(store)
    print_table(
        f"{store}: checksum {c.checksum}",
        [(v.name, v.created_utc or "-", v.state, v.detail or "") for v in c.versions],
        ("version", "recorded (UTC)", "state", "detail"),
    )
    if not c.complete:
        note(f"the scan stopped early: {c.problem}")
    if c.ok:
        note(f"{store}: ok ({len(c.versions)} versions)")
        return
    last = c.last_good
    raise DamagedFileError(
        f"damaged campaign file {store}: "
        + (
            f"last good version {last.name} ({len(c.good)} of {len(c.versions)} versions good)"
            if last is not None
            else "no version is readable"
        )
        + f"; checksum {c.checksum}; eft store repair copies the good versions to a new file"
    )


def repair(
    store: Path = STORE_ARG,
    out: Path = typer.Option(..., "--out", "-o", help="New campaign file to write (HDF5)."),
    force: bool = FORCE,
) -> None:
    """Copy every good version of a damaged campaign file to a new campaign file."""
    from ..store_integrity import repair_campaign

    r = repair_campaign(store, out, overwrite=force)
    print_table(
        f"{out}: {len(r.copied)} versions copied from {store}",
        [(v.name, v.created_utc, "copied") for v in r.copied]
        + [(v.name, v.created_utc or "-", f"left: {v.state}") for v in r.left],
        ("version", "recorded (UTC)", ""),
    )
    if not r.complete:
        note("the scan of the damaged file stopped early: later versions could not be reached")
    note(f"wrote {out}")


def register(app: typer.Typer) -> None:
    """Add the `store` sub-group (ls, show, export, add, check, repair) to the root app."""
    grp = typer.Typer(
        help="Browse and extend a campaign file (HDF5): every step's results, units, provenance.",
        no_args_is_help=True,
    )
    grp.command("ls")(ls)
    grp.command("show")(show)
    grp.command("export")(export)
    grp.command("add")(add)
    grp.command("check")(check)
    grp.command("repair")(repair)
    app.add_typer(grp, name="store")
