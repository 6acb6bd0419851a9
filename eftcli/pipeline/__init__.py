"""The lab procedure as a pipeline: the step registry, pipeline files and their plans.

* :mod:`eftcli.pipeline.registry` - every step of Appendix 3 declared once: the ``eft``
  command it runs, its inputs and outputs, how it is recorded, its result type.
* :mod:`eftcli.pipeline.file` - ``pipelines/<name>/pipeline.toml``: the system file, the
  lab runs, the commands and each step's options.
* :mod:`eftcli.pipeline.plan` - the command lines of a pipeline and which are out of date
  against the campaign file.

``eft run <pipeline>`` (:mod:`eftcli.cli.run`) runs what is out of date.  From a notebook,
:func:`read_result` reads a step's result back from a campaign file by attribute::

    from eftcli.pipeline import read_result
    valve = read_result("build/sdof-cart/campaign.h5", "identify/valve")
    valve.delay_ms, valve.frequency_response.coherence
"""

from __future__ import annotations

import os
from typing import Any

from .file import Pipeline, find_pipeline, load_pipeline
from .registry import STEPS, Step, register, targets


def step_of(name: str) -> Step:
    """The registered step of a campaign step name (``"check/record"`` -> ``check/{item}``).

    Raises
    ------
    KeyError
        When no registered step has that name.
    """
    for s in STEPS:
        if s.name == name or (
            "{item}" in s.name and name.startswith(s.name.split("{item}")[0]) and "/" in name
        ):
            return s
    raise KeyError(name)


def read_result(store: str | os.PathLike[str], step: str) -> Any:
    """The current result of ``step`` in a campaign file, as its result type.

    Raises
    ------
    MissingKeyError
        The campaign file has no such step.
    OptionError
        The step has no result type (its record is imported files, e.g. a command file).
    """
    from ..errors import OptionError
    from ..store import read_version

    try:
        kind = step_of(step).result
    except KeyError:
        kind = None
    if kind is None:
        raise OptionError(
            f"step {step!r} has no result type; read it with eftcli.store.read_version"
        )
    return kind.from_version(read_version(store, step))


__all__ = [
    "STEPS",
    "Pipeline",
    "Step",
    "find_pipeline",
    "load_pipeline",
    "read_result",
    "register",
    "step_of",
    "targets",
]
