"""Running a plan: the out-of-date tasks in order (or several at once), recorded, and what
is downstream of a failed task stopped.

:func:`run_plan` decides what runs and what happens after; running a task's ``eft``
command is the caller's (``eft run`` runs it in-process, :mod:`eftcli.cli.run`), given as
``execute(task) -> exit code``.  After a task succeeds the runner records it when the
registry says so (:class:`~eftcli.pipeline.registry.Import`: the files it wrote).  When a
task fails - a capacity check that exceeds a limit exits 1, bad input exits 2 - the tasks
downstream of it are not run and their outputs from an earlier run are removed, so that
none of them can be mistaken for current; independent tasks still run.  Messages go to
``log`` (the library prints nothing).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..cli.exit_codes import EXIT_LIMIT, EXIT_OK
from .plan import Plan, Task, freshness

#: Runs a task's command: returns its exit code and, when it captured it, the command's output.
Execute = Callable[[Task], tuple[int, str | None]]


def current_versions(store: Path) -> dict[str, Any]:
    """The current version of each recorded step of a campaign file (metadata only)."""
    if not store.is_file():
        return {}
    from ..store import list_versions

    return {v.step: v for v in list_versions(store) if v.current}


def forced(task: Task, rerun: bool, named: Sequence[str]) -> bool:
    """Whether ``--rerun`` asks for ``task`` (the named steps, or all when none is named)."""
    return rerun and (not named or any(n in (task.name, task.target) for n in named))


@dataclass
class RunOutcome:
    """What a run did: the state of each task and the exit codes of the failed ones.

    ``state`` maps a task to ``"ran"``, ``"fresh"`` (up to date), ``"failed"`` or
    ``"skipped"`` (downstream of a failure).
    """

    pipeline: str
    store: str
    state: dict[str, str] = field(default_factory=dict)
    codes: dict[str, int] = field(default_factory=dict)

    def names(self, state: str) -> list[str]:
        return [n for n, s in self.state.items() if s == state]

    @property
    def exit_code(self) -> int:
        """0, or the largest exit code of a failed task (2 bad input before 1 a limit)."""
        return max((self.codes[n] for n in self.names("failed")), default=EXIT_OK)

    def summary(self) -> str:
        """One line: how many tasks ran, were up to date, failed, were not run."""
        ran, fresh = self.names("ran"), self.names("fresh")
        failed, skipped = self.names("failed"), self.names("skipped")
        if not ran and not failed:
            return (
                f"{self.pipeline}: nothing to run, all {len(fresh)} steps are up to date "
                f"({self.store})"
            )
        parts = [f"{len(ran)} run", f"{len(fresh)} up to date"]
        if failed:
            parts.append(f"{len(failed)} failed ({', '.join(failed)})")
        if skipped:
            parts.append(f"{len(skipped)} not run ({', '.join(skipped)})")
        return f"{self.pipeline}: " + ", ".join(parts)


class _Runner:
    def __init__(
        self,
        plan: Plan,
        tasks: Sequence[Task],
        execute: Execute,
        *,
        cwd: Path,
        rerun: bool,
        named: Sequence[str],
        log: Callable[[str], None],
    ) -> None:
        self.plan = plan
        self.tasks = list(tasks)
        self.execute = execute
        self.cwd = cwd
        self.rerun = rerun
        self.named = named
        self.log = log
        self.store = plan.build / "campaign.h5"
        self.versions = current_versions(self.store)
        self.outcome = RunOutcome(plan.pipeline.name, plan.store)

    @property
    def state(self) -> dict[str, str]:
        return self.outcome.state

    def why(self, task: Task) -> str:
        if forced(task, self.rerun, self.named):
            return "asked to re-run"
        return freshness(task, self.versions.get(task.name), self.store, self.cwd)

    def blocked(self, task: Task) -> bool:
        return any(self.state.get(d) in ("failed", "skipped") for d in task.deps)

    def ready(self, task: Task) -> bool:
        return all(self.state.get(d) in ("ran", "fresh") for d in task.deps)

    def execute_and_record(self, task: Task) -> tuple[int, str | None]:
        for out in task.outputs:
            (self.cwd / out).parent.mkdir(parents=True, exist_ok=True)
        code, text = self.execute(task)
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
        return code, text

    def finish(self, task: Task, code: int) -> None:
        self.outcome.codes[task.name] = code
        if code == EXIT_OK:
            self.state[task.name] = "ran"
            return
        self.state[task.name] = "failed"
        removed = []
        for t in self.plan.downstream(task.name):
            for out in t.outputs:
                p = self.cwd / out
                if p.is_file():
                    p.unlink()
                    removed.append(out)
        gone = f"; outputs of the steps downstream removed: {', '.join(removed)}" if removed else ""
        if code == EXIT_LIMIT and task.step.target == "check":
            self.log(
                f"[{task.name}] a capacity limit is exceeded: the chain stops here "
                f"(see {task.outputs[0] if task.outputs else task.name}){gone}"
            )
        else:
            self.log(
                f"[{task.name}] failed (exit {code}): the steps downstream of it are not run{gone}"
            )

    def one_at_a_time(self) -> None:
        for t in self.tasks:
            if self.blocked(t):
                self.state[t.name] = "skipped"
            elif not self.why(t):
                self.state[t.name] = "fresh"
            else:
                self.log(f"[{t.name}] {t.command_line}")
                code, text = self.execute_and_record(t)
                if text:
                    self.log(text.rstrip("\n"))
                self.finish(t, code)

    def at_once(self, jobs: int) -> None:
        from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

        pending = list(self.tasks)
        running: dict[Any, Task] = {}
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            while pending or running:
                for t in list(pending):
                    if self.blocked(t):
                        self.state[t.name] = "skipped"
                        pending.remove(t)
                    elif self.ready(t) and len(running) < jobs:
                        pending.remove(t)
                        if self.why(t):
                            running[pool.submit(self.execute_and_record, t)] = t
                        else:
                            self.state[t.name] = "fresh"
                if not running:
                    if pending:  # cannot happen for a plan (its tasks are in order)
                        raise RuntimeError(f"cannot order {pending[0].name}")
                    break
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in done:
                    t = running.pop(fut)
                    code, text = fut.result()
                    self.log(
                        f"[{t.name}] {t.command_line}" + (f"\n{text.rstrip()}" if text else "")
                    )
                    self.finish(t, code)


def run_plan(
    plan: Plan,
    tasks: Sequence[Task],
    execute: Execute,
    *,
    cwd: str | Path,
    jobs: int = 1,
    rerun: bool = False,
    named: Sequence[str] = (),
    log: Callable[[str], None] = lambda text: None,
) -> RunOutcome:
    """Run the tasks of ``plan`` that are out of date (see :func:`~eftcli.pipeline.plan.freshness`).

    Parameters
    ----------
    plan : Plan
    tasks : sequence of Task
        The tasks to consider (:meth:`Plan.select`), in the plan's order.
    execute : callable
        Runs a task's command: ``execute(task) -> (exit code, captured output or None)``.
        With ``jobs > 1`` it is called from several threads at once.
    cwd : path-like
        The directory the command lines are relative to.
    jobs : int
        Tasks run at once (independent ones); 1 runs them in order.
    rerun : bool
        Run the ``named`` tasks (all when none is named) even when up to date.
    named : sequence of str
        The steps named on the command line.
    log : callable
        Receives each message: ``[step] command`` before a task runs (with ``jobs > 1``,
        after it ran, with its output) and what a failure stopped.

    Returns
    -------
    RunOutcome
    """
    runner = _Runner(plan, tasks, execute, cwd=Path(cwd), rerun=rerun, named=named, log=log)
    plan.build.mkdir(parents=True, exist_ok=True)
    if jobs == 1:
        runner.one_at_a_time()
    else:
        runner.at_once(jobs)
    return runner.outcome


def dry_run(
    plan: Plan,
    tasks: Sequence[Task],
    *,
    cwd: str | Path,
    rerun: bool = False,
    named: Sequence[str] = (),
) -> dict[str, str]:
    """Which tasks a run would run and why: ``{task: reason}`` (the others are up to date).

    A task that is up to date now but reads the output of one that runs first is listed
    (it runs if that output changes); the report runs when any task before it runs.
    """
    store = plan.build / "campaign.h5"
    versions = current_versions(store)
    will: dict[str, str] = {}
    for t in tasks:
        why = (
            "asked to re-run"
            if forced(t, rerun, named)
            else freshness(t, versions.get(t.name), store, Path(cwd))
        )
        if not why and not t.step.recorded and any(d in will for d in t.deps):
            why = "steps before it run (the campaign file changes)"
        if not why:
            ups = [d for d in t.reads if d in will]
            if ups:
                why = f"it reads the output of {', '.join(ups)}, which runs first (if that changes)"
        if why:
            will[t.name] = why
    return will


__all__ = ["Execute", "RunOutcome", "current_versions", "dry_run", "forced", "run_plan"]
