"""``eft run``: run a pipeline's steps that are out of date, in one process.

The steps, their command lines, whether each is up to date and what a failure stops come
from :mod:`eftcli.pipeline` (:func:`eftcli.pipeline.run.run_plan`); this module gives it
the commands' options (:func:`signature`, read from the commands themselves) and runs each
command in this process (:func:`invoke`: the same ``eft`` command a shell would run,
without starting a new interpreter for each), capturing each one's output when several
run at once.
"""

from __future__ import annotations

import io
import os
import sys
import threading
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import typer

from .common import note, print_table
from .exit_codes import EXIT_OK

# -- the commands, introspected ----------------------------------------------------------
_GROUP: Any = None
_SIGNATURES: dict[tuple[str, ...], dict[str, Any]] = {}


def _group() -> Any:
    """The root ``eft`` command group (built once)."""
    global _GROUP
    if _GROUP is None:
        import typer.main

        from .main import app

        _GROUP = typer.main.get_command(app)
    return _GROUP


def _is_path(annotation: Any) -> bool:
    if annotation is Path:
        return True
    return any(_is_path(a) for a in typing.get_args(annotation))


def signature(command: tuple[str, ...]) -> dict[str, Any]:
    """The parameters of ``eft <command>`` as a pipeline file may set them (by key)."""
    from ..pipeline.plan import Param

    if command in _SIGNATURES:
        return _SIGNATURES[command]
    node = _group()
    for part in command:
        node = node.commands[part]
    params: dict[str, Any] = {}
    for p in node.params:
        annotation = getattr(getattr(p, "type_descriptor", None), "annotation", None)
        if p.param_type_name == "argument":
            params[p.name] = Param(p.name, None, path=_is_path(annotation))
            continue
        long = [o for o in p.opts if o.startswith("--")]
        if not long:
            continue
        params[long[0][2:]] = Param(
            long[0][2:],
            long[0],
            flag=bool(getattr(p, "is_flag", False)),
            multiple=bool(p.multiple),
            path=_is_path(annotation),
        )
    _SIGNATURES[command] = params
    return params


def invoke(args: Sequence[str]) -> int:
    """Run ``eft <args>`` in this process; its exit code (errors printed as by ``eft``)."""
    from .common import INVOKED_ARGS

    token = INVOKED_ARGS.set(tuple(args))
    try:
        rv = _group().main(args=list(args), prog_name="eft", standalone_mode=False)
    except Exception as exc:
        # Usage errors of the option parser, as `eft` prints them (see EftGroup.main).
        if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):
            typer.echo(f"error: {exc.format_message()} (see --help)", err=True)
            return int(exc.exit_code)
        raise
    finally:
        INVOKED_ARGS.reset(token)
    return rv if isinstance(rv, int) else EXIT_OK


# -- output of steps run in parallel ---------------------------------------------------------
class _Router(io.TextIOBase):
    """Standard output (or error) that a thread running a step can capture for itself."""

    def __init__(self, real: Any, local: threading.local) -> None:
        self.real = real
        self.local = local

    def _target(self) -> Any:
        return getattr(self.local, "buffer", None) or self.real

    def write(self, text: str) -> int:  # type: ignore[override]
        return self._target().write(text)

    def flush(self) -> None:
        self._target().flush()

    def isatty(self) -> bool:
        return self._target() is self.real and bool(getattr(self.real, "isatty", lambda: False)())

    @property
    def encoding(self) -> str:  # type: ignore[override]
        return getattr(self.real, "encoding", "utf-8")


# -- the command ---------------------------------------------------------------------------------
def run(
    pipeline: str | None = typer.Argument(
        None,
        help="Pipeline: a name under pipelines/ (e.g. sdof-cart), a directory or a pipeline.toml.",
    ),
    steps: list[str] | None = typer.Argument(
        None,
        help="Steps to bring up to date (a make target such as structure, or a step such as "
        "check/record), with what they need; default: all.",
    ),
    dry_run: bool = typer.Option(
        False, "--dry-run", "-n", help="List what would run and why; run nothing."
    ),
    list_steps: bool = typer.Option(
        False,
        "--list",
        help="Show the steps and their status (without a pipeline: the registered steps).",
    ),
    jobs: int = typer.Option(1, "--jobs", "-j", help="Steps run at once (independent ones)."),
    build: Path | None = typer.Option(
        None, "--build", help="Build directory (default build/<pipeline name>)."
    ),
    rerun: bool = typer.Option(
        False, "--rerun", help="Run the named steps (all without names) even when up to date."
    ),
    sample_data: bool = typer.Option(
        False,
        "--sample-data",
        help="Instead: make the pipeline's lab runs with eft synth ([synth] tables), "
        "overwriting them.",
    ),
) -> None:
    """Run the steps of a pipeline that are out of date and record them (Appendix 3).

    A step is up to date when the campaign file's current version of it has the same
    command line and its inputs the same SHA-256, and its outputs exist.  A failed step
    (a capacity check exit 1, or bad input) stops what is downstream of it; the exit code
    is then that of the failed step.
    """
    from ..errors import OptionError

    if jobs < 1:
        raise OptionError(f"--jobs {jobs}: must be at least 1")
    if pipeline is None:
        if not list_steps:
            raise OptionError("give a pipeline (e.g. eft run sdof-cart), or --list")
        _list_registry()
        return
    from ..pipeline import find_pipeline, load_pipeline

    pipe = load_pipeline(find_pipeline(pipeline))
    cwd = Path(os.getcwd())
    if sample_data:
        _sample_data(pipe, cwd)
        return
    from ..pipeline.plan import plan

    p = plan(pipe, signature, build=build, cwd=cwd)
    tasks = p.select(steps or ())
    if list_steps or dry_run:
        _show(p, tasks, cwd, listing=list_steps, rerun=rerun, named=steps or ())
        return
    code = _run(p, tasks, cwd, jobs=jobs, rerun=rerun, named=steps or ())
    if code != EXIT_OK:
        raise typer.Exit(code)


def _show(
    p: Any, tasks: list[Any], cwd: Path, *, listing: bool, rerun: bool, named: Sequence[str]
) -> None:
    """``--dry-run`` and ``--list``: each step's status and, for a dry run, its command."""
    from ..pipeline.run import current_versions, dry_run

    will = dry_run(p, tasks, cwd=cwd, rerun=rerun, named=named)
    if listing:
        versions = current_versions(p.build / "campaign.h5")
        rows = [
            (
                t.name,
                t.target,
                "out of date: " + will[t.name] if t.name in will else "up to date",
                versions[t.name].created_utc if t.name in versions else "-",
            )
            for t in tasks
        ]
        print_table(
            f"{p.pipeline.name}: {len(tasks)} steps ({p.store})",
            rows,
            ("step", "make target", "status", "recorded (UTC)"),
        )
        return
    for t in tasks:
        if t.name in will:
            typer.echo(f"would run [{t.name}]: {will[t.name]}")
            typer.echo(f"    {t.command_line}")
    note(
        f"{p.pipeline.name}: {len(will)} of {len(tasks)} steps would run"
        if will
        else f"{p.pipeline.name}: nothing to run, all {len(tasks)} steps are up to date"
    )


def _list_registry() -> None:
    """The registered steps: make target, what it runs, the step in the words of Appendix 3."""
    from ..pipeline.registry import targets

    rows = []
    for target, steps in targets().items():
        runs: dict[str, list[str]] = {}
        for s in steps:
            runs.setdefault(s.display_name, []).append("eft " + " ".join(s.command))
        what = "; ".join(f"{name}: {' or '.join(cmds)}" for name, cmds in runs.items())
        titles = list(dict.fromkeys(s.title for s in steps))
        rows.append((target, what, titles[0] if len(titles) == 1 else titles[0].split(":")[0]))
    print_table(
        "Steps: eft run <pipeline> <step> (make <step>); <command>: each entry of [commands], "
        "<test>: each entry of [tests]",
        rows,
        ("step", "campaign step: command", "Appendix 3"),
    )


def _sample_data(pipe: Any, cwd: Path) -> None:
    from ..pipeline.plan import synth_tasks

    tasks = synth_tasks(pipe, signature, cwd=cwd)
    if not tasks:
        note(f"{pipe.path}: no [synth] tables: no lab runs to make")
    for t in tasks:
        Path(cwd / t.outputs[0]).parent.mkdir(parents=True, exist_ok=True)
        typer.echo(t.command_line)
        code = invoke(t.args)
        if code != EXIT_OK:
            raise typer.Exit(code)


def _execute(task: Any) -> tuple[int, None]:
    """Run a task's command in this process, its output going where ours goes."""
    return invoke(task.args), None


def _parallel(jobs: int):  # -> contextmanager yielding an Execute
    """Run commands from ``jobs`` threads, each capturing its command's output for itself."""
    import contextlib

    @contextlib.contextmanager
    def routed():
        local = threading.local()
        real_out, real_err = sys.stdout, sys.stderr
        sys.stdout, sys.stderr = _Router(real_out, local), _Router(real_err, local)

        def execute(task: Any) -> tuple[int, str]:
            local.buffer = io.StringIO()
            try:
                code = invoke(task.args)
            finally:
                text = local.buffer.getvalue()
                local.buffer = None
            return code, text

        try:
            yield execute
        finally:
            sys.stdout, sys.stderr = real_out, real_err

    return routed()


def _run(
    p: Any, tasks: list[Any], cwd: Path, *, jobs: int, rerun: bool, named: Sequence[str]
) -> int:
    import contextlib

    from ..pipeline.run import run_plan

    def log(text: str) -> None:
        typer.echo(text)

    with _parallel(jobs) if jobs > 1 else contextlib.nullcontext(_execute) as execute:
        outcome = run_plan(p, tasks, execute, cwd=cwd, jobs=jobs, rerun=rerun, named=named, log=log)
    note(outcome.summary())
    report = next((t for t in tasks if t.step.target == "report"), None)
    if report is not None and outcome.state.get(report.name) in ("ran", "fresh"):
        note(f"report: {report.outputs[0]}")
    return outcome.exit_code


def register(app: typer.Typer) -> None:
    """Add ``eft run`` to the root app."""
    app.command("run")(run)


__all__ = ["invoke", "register", "run", "signature"]
