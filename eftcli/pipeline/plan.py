"""The command lines of one pipeline, and which of them are out of date.

:func:`plan` turns the registered steps (:mod:`eftcli.pipeline.registry`) and a pipeline
file (:mod:`eftcli.pipeline.file`) into :class:`Task` objects: the ``eft`` arguments of
each step, the files it reads and writes, and the steps it must follow.  The option
names of ``pipeline.toml`` are checked against the command's own options
(:class:`Param`, given by the command line layer), so a command's new option is usable in
a pipeline file as soon as the command has it.

A recorded step is *up to date* (:func:`freshness`) when the campaign file's current
version of it ran without failing, with the same command line, and every input has the
SHA-256 recorded then - and the files it writes still exist.  Nothing else is kept (no
stamp files): the campaign file is the record.  The report, which the campaign file does
not record, is up to date when it is newer than the campaign file and than its inputs (the
pipeline file, whose ``[campaign]`` table heads it).

Paths on the command lines are relative to the working directory when they lie inside it
(so a pipeline run from the repository root prints ``sample_data/...`` and ``build/...``),
absolute otherwise.
"""

from __future__ import annotations

import os
import shlex
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError, OptionError
from .file import SYNTH_RUNS, Pipeline
from .registry import (
    STEPS,
    Entry,
    Import,
    Out,
    Output,
    PipelineFile,
    Runs,
    Step,
    Store,
    System,
    _Options,
)

#: Name of the campaign file in a pipeline's build directory.
CAMPAIGN = "campaign.h5"


@dataclass(frozen=True)
class Param:
    """One parameter of an ``eft`` command, as a pipeline file may set it.

    Attributes
    ----------
    key : str
        Its name in ``pipeline.toml``: the option without the dashes (``"f-max"``) or the
        argument's name (``"record"``).
    option : str or None
        The option as written on the command line (``"--f-max"``); ``None`` for an argument.
    flag : bool
        An option without a value (``--fit-mass``): ``true`` adds it, ``false`` leaves it out.
    multiple : bool
        A repeatable option: a list gives it once per element.
    path : bool
        Its value is a file: relative to the pipeline file, and an input of the step.
    """

    key: str
    option: str | None
    flag: bool = False
    multiple: bool = False
    path: bool = False


#: The parameters of an eft command, by ``pipeline.toml`` key (``signature(("identify", "valve"))``).
Signature = Callable[[tuple[str, ...]], Mapping[str, Param]]


@dataclass(frozen=True)
class Task:
    """One step of one pipeline, ready to run.

    Attributes
    ----------
    name : str
        Campaign step name (``"check/record"``).
    step : Step
        Its declaration.
    item : str or None
        The command entry of a per-item step.
    args : tuple of str
        The ``eft`` arguments (without ``eft``).
    inputs, outputs : tuple of str
        Files read and written, as on the command line.
    deps : tuple of str
        Tasks that must finish first.
    reads : tuple of str
        The tasks among ``deps`` whose outputs this task reads (the others only order it).
    imports : tuple of str
        Outputs the runner imports into the campaign file (:class:`~eftcli.pipeline.registry.Import`).
    error : str
        Why the task cannot be made (e.g. a run missing from ``[runs]``); empty when it can.
    """

    name: str
    step: Step
    item: str | None
    args: tuple[str, ...]
    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    deps: tuple[str, ...] = ()
    reads: tuple[str, ...] = ()
    imports: tuple[str, ...] = ()
    error: str = ""

    @property
    def command_line(self) -> str:
        """The command as a shell would run it (``eft identify valve ...``), as recorded."""
        return shlex.join(["eft", *self.args])

    @property
    def target(self) -> str:
        return self.step.target


@dataclass(frozen=True)
class Plan:
    """Every task of a pipeline, in the order of the procedure.

    Attributes
    ----------
    pipeline : Pipeline
    build : Path
        The build directory (absolute).
    store : str
        The campaign file, as on the command lines.
    tasks : tuple of Task
    """

    pipeline: Pipeline
    build: Path
    store: str
    tasks: tuple[Task, ...]
    _by_name: dict[str, Task] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._by_name.update({t.name: t for t in self.tasks})

    def task(self, name: str) -> Task:
        return self._by_name[name]

    def select(self, names: Sequence[str] = ()) -> list[Task]:
        """The tasks of the named targets or steps and every task they need (all by default).

        Raises
        ------
        OptionError
            An unknown step (the message lists the targets).
        ConfigError
            A selected task cannot be made (its error, e.g. a missing run).
        """
        if not names:
            wanted = set(self._by_name)
        else:
            wanted = set()
            known_targets = list(dict.fromkeys(t.target for t in self.tasks))
            for n in names:
                hits = {t.name for t in self.tasks if n in (t.target, t.name)}
                if not hits:
                    raise OptionError(
                        f"{self.pipeline.path}: no step {n!r}; steps: {', '.join(known_targets)}"
                    )
                wanted |= hits
            stack = list(wanted)
            while stack:
                for d in self._by_name[stack.pop()].deps:
                    if d not in wanted:
                        wanted.add(d)
                        stack.append(d)
        out = [t for t in self.tasks if t.name in wanted]
        for t in out:
            if t.error:
                raise ConfigError(t.error)
        return out

    def downstream(self, name: str) -> list[Task]:
        """Every task that depends on ``name``, directly or through others."""
        found: set[str] = set()
        changed = True
        while changed:
            changed = False
            for t in self.tasks:
                if t.name not in found and (name in t.deps or found & set(t.deps)):
                    found.add(t.name)
                    changed = True
        return [t for t in self.tasks if t.name in found]


def display(path: str | os.PathLike[str], cwd: Path) -> str:
    """A path as a command line shows it: relative to ``cwd`` when inside it, else absolute."""
    p = Path(os.path.abspath(path))
    try:
        return str(p.relative_to(cwd))
    except ValueError:
        return str(p)


def format_value(value: Any) -> str:
    """A ``pipeline.toml`` value as command-line text (``50``, ``0.2``, ``0:12``)."""
    if isinstance(value, bool):  # pragma: no cover - flags never reach here
        return "true" if value else "false"
    return str(value)


def option_args(
    options: Mapping[str, Any],
    params: Mapping[str, Param],
    *,
    where: str,
    reserved: Iterable[str] = (),
    resolve: Callable[[Any], str],
) -> tuple[list[str], list[str]]:
    """Command-line arguments (and input files) of a step's options from the pipeline file.

    Parameters
    ----------
    options : mapping
        ``{key: value}`` as written in ``pipeline.toml``.
    params : mapping
        The command's parameters (:class:`Param`) by key.
    where : str
        The table, for messages (``"pipeline.toml: [identify.valve]"``).
    reserved : iterable of str
        Keys the step sets itself (``out``, ``store``...): refused here.
    resolve : callable
        Turns a path value (relative to the pipeline file) into command-line text.

    Raises
    ------
    ConfigError
        Naming the table and the key: an option the command does not have, one the step
        sets itself, a flag that is not true/false, a list for a single option.
    """
    args: list[str] = []
    inputs: list[str] = []
    reserved = set(reserved)
    for key, value in options.items():
        param = params.get(key)
        if param is None or param.option is None:
            valid = ", ".join(k for k, p in params.items() if p.option and k not in reserved)
            raise ConfigError(f"{where}: {key}: not an option of this step; options: {valid}")
        if key in reserved:
            raise ConfigError(f"{where}: {key}: set by the pipeline itself, not in the file")
        if param.flag:
            if not isinstance(value, bool):
                raise ConfigError(f"{where}: {key} is a flag: write {key} = true (or false)")
            if value:
                args.append(param.option)
            continue
        if isinstance(value, bool):
            raise ConfigError(f"{where}: {key} takes a value, not true/false")
        values = value if isinstance(value, list) else [value]
        if isinstance(value, list) and not param.multiple:
            raise ConfigError(f"{where}: {key} takes one value, not a list")
        for v in values:
            text = resolve(v) if param.path else format_value(v)
            if param.path:
                inputs.append(text)
            args += [param.option, text]
    return args, inputs


def _reserved(step: Step, params: Mapping[str, Param]) -> set[str]:
    """Keys the step's own tokens set (its literal options and arguments)."""
    literal = {t for t in step.args if isinstance(t, str)}
    return {k for k, p in params.items() if p.option in literal or p.option is None}


def _make_task(
    step: Step,
    item: str | None,
    pipeline: Pipeline,
    params: Mapping[str, Param],
    build: Path,
    cwd: Path,
) -> Task:
    def fmt(text: str) -> str:
        return text.replace("{item}", item or "")

    name = fmt(step.name)
    entry = pipeline.commands.get(item, {}) if item is not None else {}
    args: list[str] = []
    inputs: list[str] = []
    outputs: list[str] = []
    deps: list[str] = []
    consumed = {t.key for t in step.args if isinstance(t, Entry)}
    error = ""

    def resolve(value: Any) -> str:
        return display(pipeline.resolve(str(value)), cwd)

    for token in step.args:
        if isinstance(token, str):
            args.append(token)
        elif isinstance(token, System):
            text = display(pipeline.system, cwd)
            args.append(text)
            inputs.append(text)
        elif isinstance(token, Store):
            args.append(display(build / CAMPAIGN, cwd))
        elif isinstance(token, PipelineFile):
            text = display(pipeline.path, cwd)
            args.append(text)
            inputs.append(text)
        elif isinstance(token, Runs):
            files = pipeline.runs.get(token.key)
            if not files:
                error = error or (
                    f"{pipeline.path}: [runs] {token.key} is needed by step {name} "
                    f"(eft {' '.join(step.command)})"
                )
                continue
            texts = [display(f, cwd) for f in files]
            args += texts
            inputs += texts
        elif isinstance(token, Out):
            text = display(build / fmt(token.path), cwd)
            args.append(text)
            outputs.append(text)
        elif isinstance(token, Output):
            text = display(build / fmt(token.path), cwd)
            args.append(text)
            inputs.append(text)
            deps.append(fmt(token.step))
        elif isinstance(token, Entry):
            if token.key not in entry:
                error = error or f"{pipeline.path}: [commands.{item}] needs {token.key}"
                continue
            text = resolve(entry[token.key]) if token.path else format_value(entry[token.key])
            args.append(text)
            if token.path:
                inputs.append(text)
        elif isinstance(token, _Options):
            if step.each is not None and step.options and "{item}" in step.options:
                opts = {k: v for k, v in entry.items() if k not in consumed}
                where = f"{pipeline.path}: [commands.{item}] (eft {' '.join(step.command)})"
            else:
                opts = pipeline.step_options(step.options)
                where = f"{pipeline.path}: [{step.options}] (eft {' '.join(step.command)})"
            try:
                more, files = option_args(
                    opts, params, where=where, reserved=_reserved(step, params), resolve=resolve
                )
            except ConfigError as exc:
                error = error or str(exc)
                continue
            args += more
            inputs += files
    imports: list[str] = []
    if isinstance(step.record, Import):
        imports = [display(build / fmt(o.path), cwd) for o in step.record.files]
    return Task(
        name=name,
        step=step,
        item=item,
        args=(*step.command, *args),
        inputs=tuple(dict.fromkeys(inputs)),
        outputs=tuple(dict.fromkeys([*outputs, *imports])),
        deps=tuple(dict.fromkeys(deps)),
        reads=tuple(dict.fromkeys(deps)),
        imports=tuple(imports),
        error=error,
    )


def plan(
    pipeline: Pipeline,
    signature: Signature,
    *,
    build: str | os.PathLike[str] | None = None,
    cwd: str | os.PathLike[str] | None = None,
    steps: Sequence[Step] | None = None,
) -> Plan:
    """Every task of ``pipeline``: one per registered step (per command entry for the
    per-item steps), in the order of the procedure.

    Parameters
    ----------
    pipeline : Pipeline
    signature : callable
        The parameters of an eft command (:class:`Param` by key), from the command line layer.
    build : path-like, optional
        Build directory; default ``build/<pipeline name>`` in ``cwd``.
    cwd : path-like, optional
        Directory the commands run in (default: the current one).
    steps : sequence of Step, optional
        The steps to plan (default: every registered one).
    """
    here = Path(os.path.abspath(cwd or os.getcwd()))
    out_dir = Path(os.path.abspath(here / (build or Path("build") / pipeline.name)))
    tasks: list[Task] = []
    for step in steps if steps is not None else STEPS:
        params = signature(step.command)
        if step.each is None:
            tasks.append(_make_task(step, None, pipeline, params, out_dir, here))
            continue
        items = pipeline.commands if step.each == "commands" else {}
        for item, entry in items.items():
            if step.applies_to(entry):
                tasks.append(_make_task(step, item, pipeline, params, out_dir, here))
    tasks = _ordered(tasks)
    names = {t.name for t in tasks}
    final = []
    for t in tasks:
        deps = list(t.deps)
        for a in t.step.after:
            a = a.replace("{item}", t.item or "")
            if a == "*":
                deps += [o.name for o in tasks if o.name != t.name]
            else:
                deps += [o.name for o in tasks if a in (o.target, o.name) and o.name != t.name]
        missing = [d for d in deps if d not in names]
        error = t.error or (
            f"{pipeline.path}: step {t.name} needs {', '.join(missing)}, which this pipeline "
            "does not make"
            if missing
            else ""
        )
        final.append(
            _replace(t, deps=tuple(dict.fromkeys(d for d in deps if d in names)), error=error)
        )
    return Plan(pipeline, out_dir, display(out_dir / CAMPAIGN, here), tuple(_topological(final)))


def _topological(tasks: list[Task]) -> list[Task]:
    """Every task after the ones it depends on, otherwise in the given order.

    Raises
    ------
    ConfigError
        When the steps depend on each other in a circle.
    """
    done: set[str] = set()
    out: list[Task] = []
    rest = list(tasks)
    while rest:
        ready = next((t for t in rest if all(d in done for d in t.deps)), None)
        if ready is None:
            raise ConfigError(
                "the steps depend on each other in a circle: " + ", ".join(t.name for t in rest)
            )
        out.append(ready)
        done.add(ready.name)
        rest.remove(ready)
    return out


def _ordered(tasks: list[Task]) -> list[Task]:
    """Tasks of the same step next to each other, steps in registry order (stable)."""
    order = {id(s): i for i, s in enumerate(STEPS)}
    return sorted(tasks, key=lambda t: order.get(id(t.step), len(order)))


def _replace(task: Task, **changes: Any) -> Task:
    import dataclasses

    return dataclasses.replace(task, **changes)


# -- up to date? ---------------------------------------------------------------------------
def freshness(task: Task, current: Any, store: Path, cwd: Path) -> str:
    """Why ``task`` must run, or ``""`` when it is up to date.

    Parameters
    ----------
    task : Task
    current : eftcli.store.Version or None
        The campaign file's current version of the task's step (``None``: never recorded).
    store : Path
        The campaign file.
    cwd : Path
        The directory the command lines are relative to (recorded relative inputs are
        looked for there, as the command line names them).
    """
    if not task.step.recorded:
        for out in task.outputs:
            if not (cwd / out).exists():
                return f"output {out} is missing"
        if not store.is_file():
            return "no campaign file yet"
        written = min((cwd / o).stat().st_mtime for o in task.outputs) if task.outputs else 0.0
        if store.stat().st_mtime > written:
            return f"the campaign file {display(store, cwd)} changed since it was written"
        for inp in task.inputs:  # e.g. the pipeline file's [campaign] table of the report
            if (cwd / inp).is_file() and (cwd / inp).stat().st_mtime > written:
                return f"input {inp} changed since it was written"
        return ""
    if current is None:
        return "not run yet (no version in the campaign file)"
    if current.status != "ok":
        return f"its last run {current.status}" + (f": {current.note}" if current.note else "")
    if current.command_line != task.command_line:
        return _what_changed(current.command_line, task.command_line)
    recorded = {r.path for r in current.inputs}
    for inp in task.inputs:
        if inp not in recorded:
            return f"input {inp} was not an input of the recorded run"
    for s in current.stale_inputs(base=cwd):
        return f"input {s.path} " + ("is gone" if s.current == "missing" else "changed")
    for out in task.outputs:
        if not (cwd / out).exists():
            return f"output {out} is missing"
    return ""


def _what_changed(old: str, new: str) -> str:
    """How a command line changed, option by option (``--f-max 10 -> 8``)."""
    import difflib

    a, b = shlex.split(old), shlex.split(new)
    parts = []
    for op, i1, i2, j1, j2 in difflib.SequenceMatcher(a=a, b=b, autojunk=False).get_opcodes():
        before, after = " ".join(a[i1:i2]), " ".join(b[j1:j2])
        context = a[i1 - 1] + " " if i1 and a[i1 - 1].startswith("--") and op == "replace" else ""
        if op == "replace":
            parts.append(f"{context}{before} -> {after}")
        elif op == "delete":
            parts.append(f"without {before}")
        elif op == "insert":
            parts.append(f"with {after}")
    return "its command line changed" + (f" ({'; '.join(parts)})" if parts else "")


def synth_tasks(
    pipeline: Pipeline, signature: Signature, cwd: str | os.PathLike[str] | None = None
) -> list[Task]:
    """The ``eft synth`` commands that make the pipeline's lab runs (``[synth.*]`` tables).

    An option given as a list as long as the run list is one value per run (e.g. the
    amplitudes of the flow runs); each command writes one file of ``[runs]``.

    Raises
    ------
    ConfigError
        A ``[synth]`` table without its runs, or a per-run list of the wrong length.
    """
    here = Path(os.path.abspath(cwd or os.getcwd()))
    step = Step(
        "sample-data", target="sample-data", title="Synthetic lab runs", command=("synth",), args=()
    )
    out: list[Task] = []
    for kind, runs_key in SYNTH_RUNS.items():
        if kind not in pipeline.synth:
            continue
        files = pipeline.runs.get(runs_key)
        where = f"{pipeline.path}: [synth.{kind}]"
        if not files:
            raise ConfigError(f"{where}: [runs] {runs_key} names no file to write")
        params = signature(("synth", kind))
        options = pipeline.synth[kind]
        for i, f in enumerate(files):
            opts: dict[str, Any] = {}
            for key, value in options.items():
                p = params.get(key)
                if isinstance(value, list) and p is not None and not p.multiple:
                    if len(value) != len(files):
                        raise ConfigError(
                            f"{where}: {key} has {len(value)} values for {len(files)} runs "
                            f"([runs] {runs_key})"
                        )
                    value = value[i]
                opts[key] = value
            args, inputs = option_args(
                opts,
                params,
                where=where,
                reserved={"config", "out", "force"},
                resolve=lambda v: display(pipeline.resolve(str(v)), here),
            )
            system = display(pipeline.system, here)
            target = display(f, here)
            out.append(
                Task(
                    name=f"synth/{kind}/{Path(f).stem}",
                    step=step,
                    item=None,
                    args=("synth", kind, "--config", system, *args, "--out", target, "--force"),
                    inputs=(system, *inputs),
                    outputs=(target,),
                )
            )
    return out


__all__ = [
    "CAMPAIGN",
    "Param",
    "Plan",
    "Signature",
    "Task",
    "display",
    "freshness",
    "option_args",
    "plan",
    "synth_tasks",
]
