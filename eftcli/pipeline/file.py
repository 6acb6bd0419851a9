"""The pipeline file ``pipelines/<name>/pipeline.toml``: one test campaign.

It names the system file, the lab runs, the commands to test with and each step's
options, in the vocabulary of the ``eft`` commands (an option ``--f-max 50`` is written
``f-max = 50``, a flag ``--fit-mass`` is ``fit-mass = true``, a repeatable option takes a
list).  Paths are relative to the pipeline file.  Layout::

    system = "system.toml"                 # the system file (required)

    [runs]                                 # the lab runs of the identification steps
    valve-sweep = "../../sample_data/sdof-cart/valve_sweep.csv"
    flow-runs = ["...flow_1in.csv", "...flow_2in.csv"]
    static-load = "..."
    free-vibration = "..."

    [commands.record]                      # eft make-command <record> ...
    record = "../../sample_data/synthetic_record.at2"
    config = "system.toml"
    pga = 0.2
    [commands.sweep]                       # no record: eft make-sweep ...
    amplitude = 2.0

    [identify.valve]                       # the options of each step, by step name
    f-max = 50
    [check]                                # options of every command's check
    [rehearse]                             # ... and rehearsal

    [synth.valve-sweep]                    # eft run <pipeline> --sample-data: eft synth
    noise = 0.01                           # options making each run of [runs]

    [campaign]                             # the test log's header (eftcli.testlog)
    test-id = "CART-01"
    operator = "..."

Which tables and keys are valid follows from the step registry
(:mod:`eftcli.pipeline.registry`); the options themselves are checked against the
commands when the command lines are made (:mod:`eftcli.pipeline.plan`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError, InputFileError
from .registry import STEPS

#: Name of the pipeline file in a pipeline directory.
FILE_NAME = "pipeline.toml"
#: Directory searched for a pipeline given by name.
PIPELINES_DIR = "pipelines"

#: The ``[synth]`` tables: eft synth command -> the ``[runs]`` key whose files it makes.
SYNTH_RUNS = {
    "valve-sweep": "valve-sweep",
    "flow-run": "flow-runs",
    "free-vibration": "free-vibration",
    "static-load": "static-load",
}


@dataclass(frozen=True)
class Pipeline:
    """A loaded pipeline file.

    Attributes
    ----------
    name : str
        The pipeline's name (its directory's name).
    path : Path
        The pipeline file.
    system : Path
        The system file (absolute).
    runs : dict
        ``{key: [absolute paths]}`` of the ``[runs]`` table (one path or a list each).
    commands : dict
        ``{name: entry}`` of the ``[commands]`` table (entry: option -> value).
    options : dict
        ``{dotted table: {option: value}}`` of the step option tables (``"identify.valve"``).
    synth : dict
        ``{synth command: {option: value}}`` of the ``[synth]`` tables.
    campaign : eftcli.testlog.TestLog or None
        The ``[campaign]`` table (the report's test-log header), checked; ``None`` without.
    """

    name: str
    path: Path
    system: Path
    runs: dict[str, list[Path]]
    commands: dict[str, dict[str, Any]]
    options: dict[str, dict[str, Any]] = field(default_factory=dict)
    synth: dict[str, dict[str, Any]] = field(default_factory=dict)
    campaign: Any = None

    @property
    def directory(self) -> Path:
        """The directory of the pipeline file (relative paths are relative to it)."""
        return self.path.parent

    def resolve(self, value: str | os.PathLike[str]) -> Path:
        """A path written in the pipeline file, as an absolute path."""
        return _resolve(self.directory, value)

    def step_options(self, table: str | None) -> dict[str, Any]:
        """The options of a step's table (empty when the file has none)."""
        return dict(self.options.get(table, {})) if table else {}


def _option_tables() -> set[str]:
    return {s.options for s in STEPS if s.options and "{item}" not in s.options}


def _runs_keys() -> set[str]:
    return {k for s in STEPS for k in s.runs_keys()}


def find_pipeline(name: str | os.PathLike[str], root: str | os.PathLike[str] = ".") -> Path:
    """The pipeline file of ``name``: a ``pipeline.toml``, a directory holding one, or the
    name of a directory under ``pipelines/``.

    Raises
    ------
    InputFileError
        Naming what was looked for and the pipelines there are.
    """
    p = Path(name)
    candidates = (
        [p] if p.suffix == ".toml" else [p / FILE_NAME, Path(root) / PIPELINES_DIR / p / FILE_NAME]
    )
    for c in candidates:
        if c.is_file():
            return c
    there = sorted(q.parent.name for q in (Path(root) / PIPELINES_DIR).glob(f"*/{FILE_NAME}"))
    raise InputFileError(
        f"no pipeline {str(name)!r} ({' or '.join(str(c) for c in candidates)} not found); "
        f"pipelines: {', '.join(there) or '(none)'}"
    )


def _path_list(value: Any, where: str) -> list[str]:
    if isinstance(value, str):
        return [value]
    if isinstance(value, list) and value and all(isinstance(v, str) for v in value):
        return list(value)
    raise ConfigError(f"{where}: expected a file name or a list of file names, got {value!r}")


def _table(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: must be a table of options")
    for k, v in value.items():
        if isinstance(v, Mapping):
            raise ConfigError(
                f"{where}: {k!r} is a table; option values are numbers, text, true/false or lists"
            )
    return dict(value)


def load_pipeline(path: str | os.PathLike[str]) -> Pipeline:
    """Read and check a pipeline file (tables and keys; option values are checked later).

    Raises
    ------
    InputFileError
        When the file (or its system file) is missing.
    ConfigError
        Invalid TOML (with line and column), an unknown table or ``[runs]`` key, or a value
        of the wrong kind; the message names the file and the key.
    """
    from ..fileio import read_toml

    data = read_toml(path)
    p = Path(os.path.abspath(path))
    name = p.parent.name
    where = str(path)
    if not isinstance(data.get("system"), str):
        raise ConfigError(f'{where}: system = "<file>" (the system file) is required')
    system = _resolve(p.parent, data["system"])
    if not system.is_file():
        raise InputFileError(f"{where}: system file {data['system']} ({system}) not found")

    runs: dict[str, list[Path]] = {}
    known_runs = _runs_keys()
    for key, value in _table(data.get("runs", {}), f"{where}: [runs]").items():
        if key not in known_runs:
            raise ConfigError(
                f"{where}: [runs] {key}: unknown run; runs: {', '.join(sorted(known_runs))}"
            )
        runs[key] = [_resolve(p.parent, v) for v in _path_list(value, f"{where}: [runs] {key}")]

    commands: dict[str, dict[str, Any]] = {}
    raw = data.get("commands", {})
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{where}: [commands] must hold one table per command, [commands.<name>]")
    for cname, entry in raw.items():
        commands[str(cname)] = _table(entry, f"{where}: [commands.{cname}]")

    options: dict[str, dict[str, Any]] = {}
    tables = _option_tables()
    known_top = {"system", "runs", "commands", "synth", "campaign"} | {
        t.split(".")[0] for t in tables
    }
    for key in data:
        if key not in known_top:
            raise ConfigError(
                f"{where}: unknown key or table {key!r}; tables: "
                + ", ".join(sorted(known_top - {"system"}))
            )
    for dotted in sorted(tables):
        node: Any = data
        for part in dotted.split("."):
            node = node.get(part) if isinstance(node, Mapping) else None
        if node is not None:
            options[dotted] = _table(node, f"{where}: [{dotted}]")
    for top in {t.split(".")[0] for t in tables if "." in t}:  # e.g. [identify.bogus]
        subs = {t.split(".", 1)[1] for t in tables if t.startswith(top + ".")}
        for sub in data.get(top, {}) if isinstance(data.get(top), Mapping) else ():
            if sub not in subs:
                raise ConfigError(
                    f"{where}: unknown table [{top}.{sub}]; [{top}.*] tables: "
                    + ", ".join(sorted(subs))
                )

    synth: dict[str, dict[str, Any]] = {}
    for kind, value in _table_of_tables(data.get("synth", {}), f"{where}: [synth]").items():
        if kind not in SYNTH_RUNS:
            raise ConfigError(
                f"{where}: unknown table [synth.{kind}]; tables: "
                + ", ".join(f"synth.{k}" for k in SYNTH_RUNS)
            )
        synth[kind] = _table(value, f"{where}: [synth.{kind}]")
    campaign = None
    if "campaign" in data:
        from ..testlog import campaign_log

        campaign = campaign_log(data["campaign"], f"{where}: [campaign]", source=where)
    return Pipeline(name, p, system, runs, commands, options, synth, campaign)


def _table_of_tables(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where} must hold tables")
    return dict(value)


def _resolve(base: Path, value: str | os.PathLike[str]) -> Path:
    """An absolute path, relative ones taken from ``base`` (symbolic links kept as named)."""
    q = Path(value).expanduser()
    return q if q.is_absolute() else Path(os.path.normpath(base / q))


__all__ = ["FILE_NAME", "PIPELINES_DIR", "SYNTH_RUNS", "Pipeline", "find_pipeline", "load_pipeline"]
