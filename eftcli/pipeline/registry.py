"""The step registry: each step of the lab procedure declared once.

A :class:`Step` names the ``eft`` command it runs and lists that command's arguments as
*tokens*: literal option names (``"--out"``) and typed sources of values - the pipeline's
system file (:class:`System`), its lab runs (:class:`Runs`), a file this step writes
(:class:`Out`), a file another step writes (:class:`Output`, which also orders the two
steps), a value of a command entry (:class:`Entry`), the campaign file (:class:`Store`) and
the step's own options from ``pipeline.toml`` (:data:`OPTIONS`, written in the command's
option vocabulary).  The step records its result in the campaign file itself (its
``--store`` option) or the runner imports the files it wrote (:class:`Import`).

The steps of Appendix 3 are registered below in the order of the procedure; a new step
(say a post-test evaluation) is one more :func:`register` call::

    register(
        Step(
            "evaluate/{item}",
            target="evaluate",
            title="Evaluate the test against the rehearsal",
            command=("evaluate",),
            each="commands",
            args=(Entry("test-run"), "--rehearsal", Output("rehearse/{item}", "rehearse/{item}.h5"),
                  OPTIONS, "--out", Out("evaluate/{item}.json"), "--store", STORE, "--force"),
            options="evaluate",
        )
    )

This module holds declarations only (no typer, no file access): :mod:`eftcli.pipeline.plan`
turns them into the command lines of one pipeline, and ``eft run`` runs those.
"""

from __future__ import annotations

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
    """A file the step writes, relative to the build directory (``{item}``: the entry)."""

    path: str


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
class _Options:
    """The step's options from ``pipeline.toml``, in the command's own option vocabulary."""


SYSTEM = System()
STORE = Store()
PIPELINE_FILE = PipelineFile()
OPTIONS = _Options()

Token = str | System | Store | PipelineFile | Runs | Out | Output | Entry | _Options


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
        A per-item step: one step per entry of this table (``"commands"``).
    when : str, optional
        With ``each``: only for entries that have this key (``"!key"``: that lack it).
    after : tuple of str
        Targets (or step names) that must finish first besides the :class:`Output` sources;
        ``"*"`` for every other step.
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
    record: Import | None = None
    recorded: bool = True
    result: type | None = field(default=None, compare=False)

    def applies_to(self, entry: dict[str, Any]) -> bool:
        """Whether a per-item step is made for ``entry`` (its ``when`` condition)."""
        if self.when is None:
            return True
        if self.when.startswith("!"):
            return self.when[1:] not in entry
        return self.when in entry

    def runs_keys(self) -> tuple[str, ...]:
        """The ``[runs]`` keys the step reads."""
        return tuple(t.key for t in self.args if isinstance(t, Runs))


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
# "Match Test and Equipment Capacity": exit 1 (a limit exceeded) stops what is downstream.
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
register(
    Step(
        "report",
        target="report",
        title="Test log: the campaign report",
        command=("report",),
        args=(STORE, "--log", PIPELINE_FILE, OPTIONS, "--out", Out("report.html"), "--force"),
        options="report",
        after=("*",),
        recorded=False,
    )
)


__all__ = [
    "COMMAND_FILE",
    "FLOW_TABLE",
    "OPTIONS",
    "PIPELINE_FILE",
    "STEPS",
    "STORE",
    "SYSTEM",
    "Entry",
    "Import",
    "Out",
    "Output",
    "PipelineFile",
    "Runs",
    "Step",
    "find",
    "register",
    "targets",
]
