"""``eft run``: run a pipeline's steps that are out of date, in one process.

The steps, their command lines and whether each is up to date come from
:mod:`eftcli.pipeline`; this module runs the commands themselves in-process (the same
``eft`` command a shell would run, without starting a new interpreter for each), records
the steps that do not record themselves, and stops what is downstream of a step that
fails - a capacity check that exceeds a limit (exit 1) or bad input (exit 2) - removing
the outputs of those downstream steps so that none of them can be mistaken for current.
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
from .exit_codes import EXIT_LIMIT, EXIT_OK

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
    store = p.build / "campaign.h5"
    if list_steps or dry_run:
        _show(p, tasks, store, cwd, listing=list_steps, rerun=rerun, named=steps or ())
        return
    code = _Runner(p, tasks, store, cwd, jobs=jobs, rerun=rerun, named=steps or ()).run()
    if code != EXIT_OK:
        raise typer.Exit(code)


def _current(store: Path) -> dict[str, Any]:
    """The current version of each recorded step (metadata only)."""
    if not store.is_file():
        return {}
    from ..store import list_versions

    return {v.step: v for v in list_versions(store) if v.current}


def _forced(task: Any, rerun: bool, named: Sequence[str]) -> bool:
    return rerun and (not named or any(n in (task.name, task.target) for n in named))


def _show(
    p: Any,
    tasks: list[Any],
    store: Path,
    cwd: Path,
    *,
    listing: bool,
    rerun: bool,
    named: Sequence[str],
) -> None:
    """``--dry-run`` and ``--list``: each step's status and, for a dry run, its command."""
    from ..pipeline.plan import freshness

    versions = _current(store)
    will: dict[str, str] = {}
    rows = []
    for t in tasks:
        why = (
            "asked to re-run"
            if _forced(t, rerun, named)
            else freshness(t, versions.get(t.name), store, cwd)
        )
        if not why and not t.step.recorded and any(d in will for d in t.deps):
            why = "steps before it run (the campaign file changes)"
        if not why:
            ups = [d for d in t.reads if d in will]
            if ups:
                why = f"it reads the output of {', '.join(ups)}, which runs first (if that changes)"
        if why:
            will[t.name] = why
        v = versions.get(t.name)
        rows.append(
            (
                t.name,
                t.target,
                "out of date: " + why if why else "up to date",
                v.created_utc if v else "-",
            )
        )
    if listing:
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
            runs.setdefault(s.name.replace("{item}", "<command>"), []).append(
                "eft " + " ".join(s.command)
            )
        what = "; ".join(f"{name}: {' or '.join(cmds)}" for name, cmds in runs.items())
        titles = list(dict.fromkeys(s.title for s in steps))
        rows.append((target, what, titles[0] if len(titles) == 1 else titles[0].split(":")[0]))
    print_table(
        "Steps: eft run <pipeline> <step> (make <step>); <command>: each entry of [commands]",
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


class _Runner:
    """Runs the out-of-date tasks of a plan (one at a time, or ``jobs`` at once)."""

    def __init__(
        self,
        plan: Any,
        tasks: list[Any],
        store: Path,
        cwd: Path,
        *,
        jobs: int,
        rerun: bool,
        named: Sequence[str],
    ) -> None:
        self.plan = plan
        self.tasks = tasks
        self.store = store
        self.cwd = cwd
        self.jobs = jobs
        self.rerun = rerun
        self.named = named
        self.versions = _current(store)
        self.state: dict[str, str] = {}  # name -> ran | fresh | failed | skipped
        self.codes: dict[str, int] = {}

    # -- one task ---------------------------------------------------------------------------
    def _why(self, task: Any) -> str:
        from ..pipeline.plan import freshness

        if _forced(task, self.rerun, self.named):
            return "asked to re-run"
        return freshness(task, self.versions.get(task.name), self.store, self.cwd)

    def _execute(self, task: Any) -> int:
        """Run one task's command and record it when the runner records it."""
        for out in task.outputs:
            (self.cwd / out).parent.mkdir(parents=True, exist_ok=True)
        code = invoke(task.args)
        if code == EXIT_OK and task.imports:
            from ..store_import import import_files

            spec = task.step.record
            import_files(
                self.store,
                task.name,
                task.imports,
                inputs=task.inputs,
                units=spec.units() if spec.units else None,
                command_line=task.command_line,
                max_rows=spec.max_rows,
            )
        return code

    def _blocked_by(self, task: Any) -> str | None:
        return next((d for d in task.deps if self.state.get(d) in ("failed", "skipped")), None)

    def _finish(self, task: Any, code: int) -> None:
        self.codes[task.name] = code
        if code == EXIT_OK:
            self.state[task.name] = "ran"
            return
        self.state[task.name] = "failed"
        downstream = self.plan.downstream(task.name)
        removed = []
        for t in downstream:
            for out in t.outputs:
                p = self.cwd / out
                if p.is_file():
                    p.unlink()
                    removed.append(out)
        gone = f"; outputs of the steps downstream removed: {', '.join(removed)}" if removed else ""
        if code == EXIT_LIMIT and task.step.target == "check":
            note(
                f"[{task.name}] a capacity limit is exceeded: the chain stops here "
                f"(see {task.outputs[0] if task.outputs else task.name}){gone}"
            )
        else:
            note(
                f"[{task.name}] failed (exit {code}): the steps downstream of it are not run{gone}"
            )

    # -- the whole plan -----------------------------------------------------------------------
    def run(self) -> int:
        self.plan.build.mkdir(parents=True, exist_ok=True)
        if self.jobs == 1:
            for t in self.tasks:
                self._step(t)
        else:
            self._parallel()
        return self._summary()

    def _step(self, task: Any) -> None:
        blocker = self._blocked_by(task)
        if blocker is not None:
            self.state[task.name] = "skipped"
            return
        why = self._why(task)
        if not why:
            self.state[task.name] = "fresh"
            return
        typer.echo(f"[{task.name}] {task.command_line}")
        self._finish(task, self._execute(task))

    def _parallel(self) -> None:
        from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

        local = threading.local()
        real_out, real_err = sys.stdout, sys.stderr
        sys.stdout, sys.stderr = _Router(real_out, local), _Router(real_err, local)

        def work(task: Any) -> tuple[int, str]:
            local.buffer = io.StringIO()
            try:
                code = self._execute(task)
            finally:
                text = local.buffer.getvalue()
                local.buffer = None
            return code, text

        try:
            pending = list(self.tasks)
            running: dict[Any, Any] = {}
            with ThreadPoolExecutor(max_workers=self.jobs) as pool:
                while pending or running:
                    for t in list(pending):
                        if self._blocked_by(t) is not None:
                            self.state[t.name] = "skipped"
                            pending.remove(t)
                        elif all(self.state.get(d) in ("ran", "fresh") for d in t.deps):
                            if len(running) >= self.jobs:
                                break
                            pending.remove(t)
                            if not self._why(t):
                                self.state[t.name] = "fresh"
                                continue
                            running[pool.submit(work, t)] = t
                    if not running:
                        if pending:  # every remaining task waits on one that is not planned
                            raise RuntimeError(f"eft run: cannot order {pending[0].name}")
                        break
                    done, _ = wait(running, return_when=FIRST_COMPLETED)
                    for fut in done:
                        t = running.pop(fut)
                        code, text = fut.result()
                        real_out.write(f"[{t.name}] {t.command_line}\n{text}")
                        real_out.flush()
                        self._finish(t, code)
        finally:
            sys.stdout, sys.stderr = real_out, real_err

    def _summary(self) -> int:
        ran = [n for n, s in self.state.items() if s == "ran"]
        fresh = [n for n, s in self.state.items() if s == "fresh"]
        failed = [n for n, s in self.state.items() if s == "failed"]
        skipped = [n for n, s in self.state.items() if s == "skipped"]
        name = self.plan.pipeline.name
        if not ran and not failed:
            note(
                f"{name}: nothing to run, all {len(fresh)} steps are up to date ({self.plan.store})"
            )
        else:
            parts = [f"{len(ran)} run", f"{len(fresh)} up to date"]
            if failed:
                parts.append(f"{len(failed)} failed ({', '.join(failed)})")
            if skipped:
                parts.append(f"{len(skipped)} not run ({', '.join(skipped)})")
            note(f"{name}: " + ", ".join(parts))
        report = next((t for t in self.tasks if t.step.target == "report"), None)
        if report is not None and self.state.get(report.name) in ("ran", "fresh"):
            note(f"report: {report.outputs[0]}")
        return max((self.codes[n] for n in failed), default=EXIT_OK)


def register(app: typer.Typer) -> None:
    """Add ``eft run`` to the root app."""
    app.command("run")(run)


__all__ = ["invoke", "register", "run", "signature"]
