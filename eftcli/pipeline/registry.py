"""The step registry: each step of the lab procedure declared once.

A :class:`Step` names the ``eft`` command it runs and lists that command's arguments as
*tokens*: literal option names (``"--out"``) and typed sources of values - the pipeline's
system file (:class:`System`), its lab runs (:class:`Runs`), a file this step writes
(:class:`Out`), a file another step writes (:class:`Output`, which also orders the two
steps), a value of the step's entry in a per-item table (:class:`Entry`; the entry's name
is :data:`ITEM`), the campaign file (:class:`Store`) and the step's own options from
``pipeline.toml`` (:data:`OPTIONS`, written in the command's option vocabulary).  Paths and
step names may name the entry (``{item}``) or a value of it (``{command}``: the
``[commands]`` entry a recorded test played).  The step records its result in the campaign file itself (its
``--store`` option) or the runner imports the files it wrote (:class:`Import`).

The steps of Appendix 3 are registered below in the order of the procedure; a new step
is one more :func:`register` call, e.g. the evaluation of each recorded test of the
``[tests]`` table against the command it played::

    register(
        Step(
            "evaluate/{item}",
            target="evaluate",
            title="Evaluate the recorded test",
            command=("evaluate",),
            each="tests",
            args=(Entry("recorded"), "--command", Output("commands/{command}",
                  "commands/{command}.txt"), "--config", SYSTEM, OPTIONS,
                  "--out", Out("tests/{item}/evaluation.json"), "--store", STORE, "--force"),
            options="evaluate",
        )
    )

Per-item tables: ``[commands.<name>]`` (each entry's other keys are the options of its
command) and ``[tests.<id>]`` (the recorded tests: only the keys its steps read, see
:data:`EACH`).

This module holds declarations only (no typer, no file access): :mod:`eftcli.pipeline.plan`
turns them into the command lines of one pipeline, and ``eft run`` runs those.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from ..config import SystemRecord
from ..design.compensation import CompensationDesign
from ..design.flowtest import FlowTestPlan
from ..design.gonogo import GoNoGo
from ..design.stability import GainDesign
from ..errors import OptionError
from ..force_commands import CommandFile
from ..identify.flow import FlowResult
from ..identify.structure import DampingResult, StiffnessResult
from ..identify.valve import ValveResult
from ..posttest.diagnose import Diagnosis
from ..posttest.tracking import Evaluation
from ..simulate.results import SimulationSummary


# -- sources of argument values -----------------------------------------------------------
@dataclass(frozen=True)
class System:
    """The pipeline's system file (an input of the step)."""


@dataclass(frozen=True)
class Store:
    """The pipeline's campaign file (``<build>/campaign.h5``)."""


@dataclass(frozen=True)
class PipelineFile:
    """The pipeline file itself (an input of the step: its ``[campaign]`` table)."""


@dataclass(frozen=True)
class Runs:
    """A lab run (or a list of runs) named in the ``[runs]`` table: inputs of the step."""

    key: str


@dataclass(frozen=True)
class Out:
    """A file the step writes, relative to the build directory (``{item}``: the entry).

    ``writes`` names the files the command writes for this argument when they are not the
    argument itself (``--plot ev.png`` writing ``ev_tracking.png``, ...; ``()`` for a
    directory the command writes optional files into): those are the step's outputs.
    """

    path: str
    writes: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Output:
    """A file another step writes (an input of this step, which runs after that one)."""

    step: str
    path: str


@dataclass(frozen=True)
class Entry:
    """A value of the step's entry in a per-item table (``[commands.<item>]``).

    With ``path=True`` the value is a file (relative to the pipeline file): an input.
    """

    key: str
    path: bool = True


@dataclass(frozen=True)
class Item:
    """The name of the step's entry in its per-item table (``shakedown-01``)."""


@dataclass(frozen=True)
class _Options:
    """The step's options from ``pipeline.toml``, in the command's own option vocabulary."""


SYSTEM = System()
STORE = Store()
PIPELINE_FILE = PipelineFile()
OPTIONS = _Options()
ITEM = Item()

Token = str | System | Store | PipelineFile | Runs | Out | Output | Entry | Item | _Options

#: The per-item tables of a pipeline file: ``[commands.<name>]`` and ``[tests.<id>]``.
EACH = ("commands", "tests")
#: ``{key}`` in a path or step name: the entry (``{item}``) or one of its values.
TEMPLATE = re.compile(r"\{([a-z][a-z0-9_-]*)\}")


@dataclass(frozen=True)
class Import:
    """Record a step by importing the files it wrote (``eft store add``).

    Attributes
    ----------
    files : tuple of Out
        The step's outputs to import (JSON values, CSV/HDF5 tables, command files...).
    max_rows : int, optional
        Keep every k-th row of longer tables (see :func:`eftcli.store_import.import_files`).
    units : callable, optional
        Returns ``{key: unit}`` of the imported values, from the library that wrote them.
    """

    files: tuple[Out, ...]
    max_rows: int | None = None
    units: Callable[[], dict[str, str]] | None = None


@dataclass(frozen=True)
class Step:
    """One step of the procedure.

    Attributes
    ----------
    name : str
        Campaign-file step name, e.g. ``"identify/valve"``; ``"{item}"`` for a step made
        once per entry of the table ``each`` (``"check/{item}"``).
    target : str
        The group it belongs to for ``eft run <pipeline> <target>`` and ``make <target>``
        (``"structure"`` is ``identify/stiffness`` and ``identify/damping``).
    title : str
        The step in the words of Appendix 3.
    command : tuple of str
        The ``eft`` command, e.g. ``("identify", "valve")``.
    args : tuple of tokens
        The command's arguments in order (literal strings and the sources above).
    options : str, optional
        Dotted name of the ``pipeline.toml`` table holding the step's options
        (``"identify.valve"``); for a per-item step, options come from its entry too.
    each : str, optional
        A per-item step: one step per entry of this table (one of :data:`EACH`).
    when : str, optional
        With ``each``: only for entries that have this key, not set to false (``"!key"``:
        that lack it).
    after : tuple of str
        Targets (or step names) that must finish first besides the :class:`Output` sources;
        ``"*"`` for every other step.
    always : bool
        Run even when a step it follows failed or was not run (the report, which then
        shows the NO-GO and the steps not run).
    record : Import, optional
        How the runner records the step; ``None`` when the command records itself
        (``--store``) or the step is not recorded (``recorded=False``).
    recorded : bool
        Whether the step has versions in the campaign file (the report has none: it is
        up to date when it is newer than the campaign file).
    result : type, optional
        The :class:`eftcli.results.Result` type of the recorded result
        (:func:`eftcli.pipeline.read_result` reads it back).
    """

    name: str
    target: str
    title: str
    command: tuple[str, ...]
    args: tuple[Token, ...]
    options: str | None = None
    each: str | None = None
    when: str | None = None
    after: tuple[str, ...] = ()
    always: bool = False
    record: Import | None = None
    recorded: bool = True
    result: type | None = field(default=None, compare=False)

    def applies_to(self, entry: dict[str, Any]) -> bool:
        """Whether a per-item step is made for ``entry`` (its ``when`` condition)."""
        if self.when is None:
            return True
        if self.when.startswith("!"):
            return self.when[1:] not in entry
        return entry.get(self.when, False) is not False

    @property
    def display_name(self) -> str:
        """The name with its item spelled for a listing: ``check/<command>`` for an entry of
        ``[commands]``, ``evaluate/<test>`` for one of ``[tests]``."""
        if self.each is None:
            return self.name
        return self.name.replace("{item}", f"<{self.each.removesuffix('s')}>")

    def runs_keys(self) -> tuple[str, ...]:
        """The ``[runs]`` keys the step reads."""
        return tuple(t.key for t in self.args if isinstance(t, Runs))

    def entry_keys(self) -> set[str]:
        """The keys of its entry a per-item step reads: its :class:`Entry` values, its
        ``when`` key and the values its paths and name are made of (``{command}``)."""
        keys = {t.key for t in self.args if isinstance(t, Entry)}
        if self.when:
            keys.add(self.when.lstrip("!"))
        texts = [self.name, *self.after]
        for t in self.args:
            if isinstance(t, Out):
                texts += [t.path, *(t.writes or ())]
            elif isinstance(t, Output):
                texts += [t.step, t.path]
        keys |= {k for text in texts for k in TEMPLATE.findall(text)}
        return keys - {"item"}


#: Every registered step, in the order of the procedure.
STEPS: list[Step] = []


def register(step: Step) -> Step:
    """Add a step to the registry (after the ones already there).

    Raises
    ------
    OptionError
        When a step of that name is registered already for the same entries, or the
        declaration is inconsistent (``{item}`` without ``each``).
    """
    if ("{item}" in step.name) != (step.each is not None):
        raise OptionError(f"step {step.name!r}: '{{item}}' in the name goes with each=")
    if step.each is not None and step.each not in EACH:
        raise OptionError(f"step {step.name!r}: each={step.each!r}; tables: {', '.join(EACH)}")
    for other in STEPS:
        if other.name == step.name and (other.when == step.when or None in (other.when, step.when)):
            raise OptionError(f"step {step.name!r} is registered twice")
    STEPS.append(step)
    return step


def targets() -> dict[str, list[Step]]:
    """The registered steps by target, in procedure order."""
    out: dict[str, list[Step]] = {}
    for s in STEPS:
        out.setdefault(s.target, []).append(s)
    return out


def find(names: Iterable[str]) -> list[Step]:
    """The steps named by targets or step names (``"{item}"`` steps by their target)."""
    by_target = targets()
    out: list[Step] = []
    for name in names:
        steps = by_target.get(name) or [s for s in STEPS if s.name == name]
        if not steps:
            raise OptionError(f"unknown step {name!r}; steps: {', '.join(by_target)}")
        out.extend(s for s in steps if s not in out)
    return out


# -- units of imported files, from the library that wrote them ------------------------------
def _rehearsal_units() -> dict[str, str]:
    from ..simulate.results import SUMMARY_UNITS

    return dict(SUMMARY_UNITS)


# -- the steps of Appendix 3 ------------------------------------------------------------------
def _recorded(out: str, plot: str | None = None) -> tuple[Token, ...]:
    """``--out`` (and ``--plot``) under the build directory, ``--store`` the campaign file,
    ``--force`` (a step replaces its own earlier outputs)."""
    figure: tuple[Token, ...] = ("--plot", Out(plot)) if plot else ()
    return ("--out", Out(out), *figure, "--store", STORE, "--force")


FLOW_TABLE = Output("identify/flow", "flow.csv")
COMMAND_FILE = Output("commands/{item}", "commands/{item}.txt")

register(
    Step(
        "system",
        target="system",
        title="Describe the test system (the system file)",
        command=("config", "check"),
        args=(SYSTEM, "--store", STORE),
        result=SystemRecord,
    )
)
register(
    Step(
        "identify/valve",
        target="valve",
        title="Identify Servovalve Dynamics",
        command=("identify", "valve"),
        args=(
            Runs("valve-sweep"),
            OPTIONS,
            *_recorded("valve.json", "valve.png"),
        ),
        options="identify.valve",
        result=ValveResult,
    )
)
register(
    Step(
        "identify/flow",
        target="flow",
        title="Identify Servovalve Flow Property",
        command=("identify", "flow"),
        args=(
            Runs("flow-runs"),
            OPTIONS,
            *_recorded("flow.csv", "flow.png"),
        ),
        options="identify.flow",
        result=FlowResult,
    )
)
register(
    Step(
        "identify/stiffness",
        target="structure",
        title="Identify Structural Properties: static loading test",
        command=("identify", "stiffness"),
        args=(
            Runs("static-load"),
            OPTIONS,
            *_recorded("stiffness.json", "stiffness.png"),
        ),
        options="identify.stiffness",
        result=StiffnessResult,
    )
)
# The damping fit takes the stiffness just identified (Section 4.4: k from the static test).
register(
    Step(
        "identify/damping",
        target="structure",
        title="Identify Structural Properties: free vibration",
        command=("identify", "damping"),
        args=(
            Runs("free-vibration"),
            OPTIONS,
            "--stiffness-from",
            Output("identify/stiffness", "stiffness.json"),
            *_recorded("damping.json", "damping.png"),
        ),
        options="identify.damping",
        result=DampingResult,
    )
)
register(
    Step(
        "design/gain",
        target="gain",
        title="Determine the Maximum Controller P Gain",
        command=("design", "gain"),
        args=(
            "--config",
            SYSTEM,
            OPTIONS,
            *_recorded("gain.json", "gain.png"),
        ),
        options="design.gain",
        result=GainDesign,
    )
)
register(
    Step(
        "design/flow-test",
        target="flow-test",
        title="Plan the flow-identification tests (Eq. A3.5, A3.6)",
        command=("design", "flow-test"),
        args=(
            "--config",
            SYSTEM,
            OPTIONS,
            *_recorded("flow_test.json"),
        ),
        options="design.flow-test",
        result=FlowTestPlan,
    )
)
# Commands: an entry of [commands] with a `record` is a ground-motion command, one
# without a sinesweep (Section 4.6); both write the Appendix 5 format.
_COMMAND_OUTPUTS = ("--out", Out("commands/{item}.txt"), "--plot", Out("commands/{item}.png"))
_COMMAND_STEP = {
    "target": "commands",
    "options": "commands.{item}",
    "each": "commands",
    "record": Import((Out("commands/{item}.txt"), Out("commands/{item}.png"))),
    "result": CommandFile,
}
register(
    Step(
        "commands/{item}",
        title="Effective-force commands: a ground-motion record (Eq. 1.2, Appendix 5)",
        command=("make-command",),
        args=(Entry("record"), OPTIONS, *_COMMAND_OUTPUTS, "--force"),
        when="record",
        **_COMMAND_STEP,
    )
)
register(
    Step(
        "commands/{item}",
        title="Effective-force commands: a sinesweep (Section 4.6, Appendix 5)",
        command=("make-sweep",),
        args=(OPTIONS, *_COMMAND_OUTPUTS, "--force"),
        when="!record",
        **_COMMAND_STEP,
    )
)
# "Match Test and Equipment Capacity": exit 1 (a limit exceeded) stops what is downstream
# (the report excepted).
register(
    Step(
        "check/{item}",
        target="check",
        title="Match Test and Equipment Capacity",
        command=("check",),
        args=(
            COMMAND_FILE,
            "--config",
            SYSTEM,
            "--flow",
            FLOW_TABLE,
            OPTIONS,
            *_recorded("check-{item}.json"),
        ),
        options="check",
        each="commands",
        result=GoNoGo,
    )
)
register(
    Step(
        "export/header",
        target="header",
        title="DSP hand-off: eft_nonlinear.h (Appendix 6)",
        command=("export", "header"),
        args=(FLOW_TABLE, "--config", SYSTEM, OPTIONS, "--out", Out("eft_nonlinear.h"), "--force"),
        options="export.header",
        after=("check",),
        record=Import((Out("eft_nonlinear.h"),)),
    )
)
register(
    Step(
        "design/compensation",
        target="compensator",
        title="DSP hand-off: compensation constants (Eq. 6.2, 5.6, 6.4)",
        command=("design", "compensation"),
        args=(
            "--config",
            SYSTEM,
            OPTIONS,
            *_recorded("compensation.json"),
        ),
        options="design.compensation",
        after=("check",),
        result=CompensationDesign,
    )
)
_COMPENSATOR_FILES = tuple(
    Out(f"compensator/{name}")
    for name in ("eft_compensator.c", "eft_compensator.h", "eft_compensator_params.c")
)
register(
    Step(
        "export/compensator",
        target="compensator",
        title="DSP hand-off: portable C99 compensator (Appendix 6)",
        command=("export", "compensator"),
        args=(
            "--config",
            SYSTEM,
            "--flow",
            FLOW_TABLE,
            OPTIONS,
            "--out-dir",
            Out("compensator"),
            "--force",
        ),
        options="export.compensator",
        after=("check",),
        record=Import(_COMPENSATOR_FILES),
    )
)
# Rehearse the test on the simulated system with the nonlinear compensation (Section 6.4).
register(
    Step(
        "rehearse/{item}",
        target="rehearse",
        title="Rehearse the test on the simulated test system",
        command=("simulate",),
        args=(
            COMMAND_FILE,
            "--config",
            SYSTEM,
            "--flow",
            FLOW_TABLE,
            OPTIONS,
            "--out",
            Out("rehearse/{item}.h5"),
            "--plot",
            Out("rehearse/{item}.png"),
            "--force",
        ),
        options="rehearse",
        each="commands",
        after=("check/{item}",),
        record=Import(
            (Out("rehearse/{item}.h5"), Out("rehearse/{item}.png")),
            max_rows=20000,
            units=_rehearsal_units,
        ),
        result=SimulationSummary,
    )
)
# After the test (Appendix 3 "Tests with Small Amplitude Sinesweep Input", Sections 6.1.2,
# 6.5-6.6): each recorded test of [tests] against the [commands] entry it played - imported
# into the campaign file, evaluated, and (a shakedown: `diagnose = true`) diagnosed.  Its
# test file holds the test's id, log and settings as run and its channel mapping.
TEST_COMMAND = Output("commands/{command}", "commands/{command}.txt")
_TEST_INPUTS: tuple[Token, ...] = (
    Entry("recorded"),
    "--command",
    TEST_COMMAND,
    "--config",
    SYSTEM,
    "--test-file",
    Entry("test-file"),
    "--test-id",
    ITEM,
)
register(
    Step(
        "test/{item}",
        target="test-import",
        title="Recorded test: channels mapped, aligned to its command, offsets removed",
        command=("test", "import"),
        args=(
            *_TEST_INPUTS,
            "--out",
            Out("tests/{item}/import.json"),
            "--store",
            STORE,
            "--force",
        ),
        each="tests",
    )
)
register(
    Step(
        "evaluate/{item}",
        target="evaluate",
        title="Evaluate the recorded test: force tracking and response (Section 6.1.2)",
        command=("evaluate",),
        args=(
            *_TEST_INPUTS,
            "--flow",
            FLOW_TABLE,
            OPTIONS,
            "--out",
            Out("tests/{item}/evaluation.json"),
            "--plot",
            Out(
                "tests/{item}/evaluation.png",
                writes=tuple(
                    f"tests/{{item}}/evaluation_{n}.png"
                    for n in ("tracking", "response", "force_velocity")
                ),
            ),
            "--store",
            STORE,
            "--force",
        ),
        options="evaluate",
        each="tests",
        after=("test/{item}",),
        result=Evaluation,
    )
)
# A shakedown's diagnosis changes nothing: the proposed system file and flow table (when
# it proposes them) go beside its other outputs.
register(
    Step(
        "diagnose/{item}",
        target="diagnose",
        title="Shakedown diagnosis: what is wrong and by how much (Appendix 3, Sections 5.6, 6.6)",
        command=("diagnose",),
        args=(
            *_TEST_INPUTS,
            "--flow",
            FLOW_TABLE,
            "--proposed-dir",
            Out("tests/{item}", writes=()),
            OPTIONS,
            "--out",
            Out("tests/{item}/diagnosis.json"),
            "--plot",
            Out("tests/{item}/diagnosis.png"),
            "--store",
            STORE,
            "--no-progress",
            "--force",
        ),
        options="diagnose",
        each="tests",
        when="diagnose",
        after=("test/{item}",),
        result=Diagnosis,
    )
)
# The report runs last, also after a failure (a NO-GO check), which it then leads with.
register(
    Step(
        "report",
        target="report",
        title="Test log: the campaign report",
        command=("report",),
        args=(STORE, "--log", PIPELINE_FILE, OPTIONS, "--out", Out("report.html"), "--force"),
        options="report",
        after=("*",),
        always=True,
        recorded=False,
    )
)


__all__ = [
    "COMMAND_FILE",
    "EACH",
    "FLOW_TABLE",
    "ITEM",
    "OPTIONS",
    "PIPELINE_FILE",
    "STEPS",
    "STORE",
    "SYSTEM",
    "TEST_COMMAND",
    "Entry",
    "Import",
    "Item",
    "Out",
    "Output",
    "PipelineFile",
    "Runs",
    "Step",
    "find",
    "register",
    "targets",
]
