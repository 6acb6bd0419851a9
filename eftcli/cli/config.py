"""``eft config check``: validate a system file and print every value with its unit."""

from __future__ import annotations

from pathlib import Path

import typer

from .common import STORE, check_store, note, print_table, record_step, warn


def register(app: typer.Typer) -> None:
    """Add the ``config`` group to the root app."""
    grp = typer.Typer(help="The system file (TOML): validate and inspect.", no_args_is_help=True)
    grp.command("check")(check)
    app.add_typer(grp, name="config")


def check(
    file: Path = typer.Argument(..., help="System file (TOML; kip, in, s, ksi, in^3/s)."),
    store: Path | None = STORE,
) -> None:
    """Validate a system file; print each value with its unit and the derived quantities."""
    from ..config import SCHEMA, consistency, load_system, readiness

    check_store(store)
    cfg = load_system(file)
    rows = []
    for dotted, value, unit, how in cfg.summary():
        table, key = dotted.split(".")
        rows.append((dotted, value, unit, how, SCHEMA[table][key].source))
    print_table(f"System file {file}", rows, ("key", "value", "unit", "", "thesis"))
    derived = []
    if cfg.has("structure.mass") and cfg.has("structure.stiffness"):
        derived.append(("natural frequency f_n", cfg.natural_frequency_hz(), "Hz"))
    derived.append(("spring model", cfg.spring, ""))
    print_table("Derived", derived)
    ready = readiness(cfg)
    print_table(
        "Steps",
        [
            (step, "ready" if not miss else "missing " + ", ".join(miss))
            for step, miss in ready.items()
        ],
        ("step", "status"),
    )
    for message in consistency(cfg):
        warn(message)
    note(f"sha256 {cfg.sha256}")
    record_step(store, "system", cfg.record(), inputs=[file])
