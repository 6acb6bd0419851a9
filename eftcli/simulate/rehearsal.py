"""Rehearse a command file on the simulated test system, as ``eft simulate`` does (Section 6.4).

:func:`rehearse_files` reads the command file, the system file and the flow tables, checks
the tables against the system, takes the defaults the system file and the procedure give
(the command factor of Appendix 6, the DSP's 10-s start-up with its disturbance), runs
:func:`eftcli.simulate.results.rehearse` and returns a :class:`FileRehearsal`: the runs and
their summaries together with what a lab must read (:meth:`FileRehearsal.messages`), the
provenance an output file carries and what a campaign file records.

Units: kip, in, s, ksi, in^3/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .core import SensorNoise
from .results import SUMMARY_UNITS, Rehearsal


@dataclass(frozen=True)
class RehearsalFiles:
    """The files a rehearsal reads.

    Attributes
    ----------
    command : Path
        Force command file (Appendix 5 format, kip).
    system : Path
        System file (TOML).
    flow : Path or None
        Flow table CSV of the plant's servovalve (spool fraction, in^3/s); ``None``: the
        linear K_v x_v (Eq. 3.45).
    compensator_flow : Path or None
        Flow table the compensator uses (over/under compensation, Fig. 5.21); ``None``:
        ``flow``.
    """

    command: Path
    system: Path
    flow: Path | None = None
    compensator_flow: Path | None = None

    def paths(self) -> list[Path]:
        """The files given, in the order above (the inputs of a campaign record)."""
        return [p for p in (self.command, self.system, self.flow, self.compensator_flow) if p]


@dataclass(frozen=True)
class RehearsalOptions:
    """How to rehearse (the options of ``eft simulate``), with the defaults of the procedure.

    Attributes
    ----------
    levels : tuple of float
        Compensation levels, fraction; several are rehearsed side by side.
    compensation : {"none", "linear", "nonlinear"}
        Velocity feedback compensation computed as the DSP does (Section 6.4).
    delay : float or None
        Servovalve delay the compensator assumes, s; default ``[servovalve] delay``.
    valve_model : {"second-order", "first-order", "gain"}
        Servovalve model of the plant (Eq. 3.7, Eq. 3.7 with tau = 0, Eq. 3.47).
    p_gain, d_gain : float or None
        Controller gains G_p (-) and G_d (s); default the system file's.
    step : float or None
        Integration step, s; default from the fastest mode of the model.
    check_step : bool
        Also run at half the step and require the force to change < 0.1 % of its peak.
    noise : SensorNoise
        Sensor noise RMS (kip, in, in/s, fraction).
    seed : int
        Seed of the noise generator.
    command_gain : float or None
        Factor the DSP applies to the command, -; default ``[compensation] command_factor``.
    startup : float or None
        DSP start-up before the command, s; default
        :data:`eftcli.limits.OFFSET_AVERAGING_TIME` with a compensation, 0 without.
    allow_step : bool
        Rehearse a command that does not start or end at 0 kip (refused otherwise).
    """

    levels: tuple[float, ...] = (1.0,)
    compensation: str = "none"
    delay: float | None = None
    valve_model: str = "second-order"
    p_gain: float | None = None
    d_gain: float | None = None
    step: float | None = None
    check_step: bool = False
    noise: SensorNoise = field(default_factory=SensorNoise)
    seed: int = 0
    command_gain: float | None = None
    startup: float | None = None
    allow_step: bool = False

    def command_factor(self, cfg) -> float:
        """The command gain used, -: the option, else ``[compensation] command_factor``."""
        if self.command_gain is not None:
            return self.command_gain
        return cfg.require("compensation.command_factor", "eft simulate")

    def startup_time(self) -> float:
        """The DSP start-up rehearsed, s: the option, else the 10-s offset averaging of
        Appendix 6 with a compensation and none without (there is no DSP to start)."""
        from ..limits import OFFSET_AVERAGING_TIME

        if self.startup is not None:
            return self.startup
        return OFFSET_AVERAGING_TIME.value if self.compensation != "none" else 0.0


@dataclass(frozen=True)
class FileRehearsal:
    """A rehearsal of a command file (see :func:`rehearse_files`).

    Attributes
    ----------
    files : RehearsalFiles
    cfg : eftcli.config.SystemConfig
    command : eftcli.data.Trace
        The command as read, kip.
    rehearsal : Rehearsal
        The runs (one per level) and their summaries.
    command_gain : float
        The command factor used, -.
    startup : float
        The DSP start-up rehearsed, s.
    """

    files: RehearsalFiles
    cfg: Any
    command: Any
    rehearsal: Rehearsal
    command_gain: float
    startup: float

    def messages(self) -> tuple[list[str], list[list[tuple[str, str]]]]:
        """What a lab must read: the command's warnings, then for each run (in the order of
        :attr:`Rehearsal.labels`) its ``("warning" | "note", text)`` lines."""
        from ..force_commands import mass_warnings
        from .results import rehearsal_warnings

        cfg = self.cfg
        common = mass_warnings(self.command, cfg.require("structure.mass", "eft simulate"))
        per_run = []
        reh = self.rehearsal
        for res, summ in zip(reh.results, reh.summaries, strict=True):
            lines = [
                ("warning", m)
                for m in rehearsal_warnings(
                    cfg, summ.to_dict(), linear_flow=self.files.flow is None
                )
            ]
            if summ.step_warning:
                lines.append(("warning", f"{summ.step_warning} (rehearsed with --allow-step)"))
            if summ.expected_note:
                lines.append(("note", summ.expected_note))
            if res.saturated:
                lines.append(
                    (
                        "note",
                        f"{res.saturated} DSP samples needed a flow beyond the compensator's "
                        "flow table (held at full opening)",
                    )
                )
            per_run.append(lines)
        return common, per_run

    def provenance(self) -> dict[str, Any]:
        """The root attributes of the HDF5 output: the files read (with their SHA-256 as read),
        the command gain (-) and the start-up (s)."""
        f = self.files
        return {
            "command_file": str(f.command),
            "command_sha256": self.command.provenance.sha256,
            "system_file": str(f.system),
            "system_sha256": self.cfg.sha256 or "",
            "flow_table": str(f.flow) if f.flow else "linear K_v",
            "command_gain": float(self.command_gain),
            "startup": float(self.startup),
        }

    def record(self) -> tuple[dict[str, Any], dict[str, str], dict[str, Any]]:
        """What a campaign file records: ``(result, units, tables)``.

        The summary (by level for several runs) with the settings, the units of the values
        and of the table columns, and each run's time histories (``time`` first, s).
        """
        reh = self.rehearsal
        if len(reh.labels) == 1:
            result = reh.summaries[0].to_dict()
            tables = {"channels": _table(reh.results[0])}
        else:
            result = {lb: s.to_dict() for lb, s in zip(reh.labels, reh.summaries, strict=True)}
            tables = {lb: _table(r) for lb, r in zip(reh.labels, reh.results, strict=True)}
        result["settings"] = reh.results[0].settings.to_dict()
        units = {**SUMMARY_UNITS, **reh.results[0].run.units, "time": "s"}
        return result, units, tables


def _table(result) -> dict:
    """The time histories of a run as a campaign table (``time`` first), s and channel units."""
    run = result.run
    return {"time": run.times(), **run.channels}


def rehearse_files(files: RehearsalFiles, options: RehearsalOptions) -> FileRehearsal:
    """Read the files, check the flow tables against the system file and rehearse.

    Raises
    ------
    InputFileError, FormatError, ConfigError
        For a missing or malformed file (named).
    OptionError, ConvergenceError
        For bad options (named) or a simulation that diverges.
    """
    from ..config import load_system
    from ..design.compensation import check_flow_table
    from ..flowtable import read_flow_table
    from ..force_commands import read_command
    from .core import startup_disturbance
    from .results import rehearse

    cfg = load_system(files.system)
    command = read_command(files.command)
    plant_flow = read_flow_table(files.flow) if files.flow is not None else None
    comp_flow = (
        read_flow_table(files.compensator_flow) if files.compensator_flow is not None else None
    )
    for curve, option in ((plant_flow, "--flow"), (comp_flow, "--compensator-flow")):
        if curve is not None:
            check_flow_table(curve, cfg, option)
    gain = options.command_factor(cfg)
    startup = options.startup_time()
    reh = rehearse(
        cfg,
        command,
        levels=options.levels,
        flow=plant_flow,
        compensation=options.compensation,
        delay=options.delay,
        compensator_flow=comp_flow,
        valve_model=options.valve_model,
        p_gain=options.p_gain,
        d_gain=options.d_gain,
        step=options.step,
        check_step=options.check_step,
        noise=options.noise,
        seed=options.seed,
        command_gain=gain,
        allow_step=options.allow_step,
        startup=startup,
        initial_force=startup_disturbance(cfg) if startup else 0.0,
    )
    return FileRehearsal(files, cfg, command, reh, gain, startup)


@dataclass(frozen=True)
class RehearsalOutput:
    """Where the runs go: HDF5 (one group per level for several; the summaries and
    :meth:`FileRehearsal.provenance` as attributes) or, for one run, CSV.

    Attributes
    ----------
    path : Path
    csv : bool
        Write CSV (time s, command kip, force kip, ...) instead of HDF5.
    overwrite : bool
        Replace an existing file (``--force``).
    """

    path: Path
    csv: bool = False
    overwrite: bool = False

    def check(self, options: RehearsalOptions) -> None:
        """Refuse, before any work, an existing file without ``overwrite`` and CSV for
        several levels."""
        from ..errors import OptionError
        from ..fileio import check_output

        check_output(self.path, self.overwrite)
        if self.csv and len(options.levels) > 1:
            raise OptionError("--csv holds one run; give one --level or write HDF5")

    def write(self, done: FileRehearsal) -> Path:
        """Write the runs (:func:`eftcli.simulate.io.write_hdf5` or ``write_csv``)."""
        from .io import write_csv, write_hdf5

        reh = done.rehearsal
        if self.csv:
            return write_csv(self.path, reh.results[0], overwrite=self.overwrite)
        runs = [
            (lb, r, s.to_dict())
            for lb, r, s in zip(reh.labels, reh.results, reh.summaries, strict=True)
        ]
        return write_hdf5(self.path, runs, attrs=done.provenance(), overwrite=self.overwrite)


__all__ = [
    "FileRehearsal",
    "RehearsalFiles",
    "RehearsalOptions",
    "RehearsalOutput",
    "rehearse_files",
]
