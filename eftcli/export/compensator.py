"""Portable C99 compensator (``eft export compensator``): the Appendix 6 algorithm as a step
function over a state struct, free of any vendor real-time library.

Writes three files into a directory:

* ``eft_compensator.h`` / ``eft_compensator.c`` - the algorithm (fixed sources): offset
  removal (Section 6.4), load-pressure correction (Eq. 6.1, Section 5.5.2), inverse flow
  lookup that clamps or extrapolates and counts saturation, the phase lead of Eq. (6.4) and
  the command sum;
* ``eft_compensator_params.c`` - the constants of one test system (system file and flow
  table), with a provenance comment.

Inputs and output of ``eft_comp_step`` are voltages: command C_F F (V), velocity S_v x'
(V), spool opening (V, ``spool_full_scale`` at full opening) and load C_F F_measured (V).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from .._version import __version__
from ..config import SystemConfig
from ..errors import InputFileError, OptionError
from ..flowtable import FlowCurve
from ..limits import OFFSET_AVERAGING_TIME, SIGNAL_RANGE
from ._common import c_array, c_number, substitute, template, utc_now, validate_table

_PURPOSE = "the C compensator (eft export compensator)"
MODES = {"none": 0, "linear": 1, "nonlinear": 2}
BEYOND = {"clamp": 0, "extrapolate": 1}
MAXPTS = 64
#: Largest compensation level accepted, fraction.  Over-compensation contaminates the command
#: at the structure's resonance and can make the test unstable (Sections 5.4.2, 6.6.2); 1.5 leaves
#: room for deliberate over-compensation studies and refuses a level given in percent.
MAX_LEVEL = 1.5
FILES = ("eft_compensator.h", "eft_compensator.c", "eft_compensator_params.c")


@dataclass(frozen=True)
class CompensatorExport:
    """What :func:`export_compensator` wrote.

    Attributes
    ----------
    files : tuple of Path
        The header, the algorithm source and the constants source.
    mode : str
        ``"none"``, ``"linear"`` or ``"nonlinear"``.
    beyond : str
        ``"clamp"`` or ``"extrapolate"``.
    lead_time : float
        T_ld, s.
    sample_period : float
        s.
    lead_coefficients : tuple of float
        (c_cur, c_in, c_out), -.
    offset_samples : int
        Samples averaged for the initial offsets.
    npts : int
        Flow-table points.
    """

    files: tuple[Path, ...]
    mode: str
    beyond: str
    lead_time: float
    sample_period: float
    lead_coefficients: tuple[float, float, float]
    offset_samples: int
    npts: int

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dictionary (s)."""
        c_cur, c_in, c_out = self.lead_coefficients
        return {
            "files": [str(f) for f in self.files],
            "mode": self.mode,
            "beyond": self.beyond,
            "lead_time": self.lead_time,
            "sample_period": self.sample_period,
            "lead_coefficients": {"c_cur": c_cur, "c_in": c_in, "c_out": c_out},
            "offset_samples": self.offset_samples,
            "npts": self.npts,
        }


def compensator_values(
    cfg: SystemConfig,
    flow: FlowCurve | None,
    *,
    mode: str = "nonlinear",
    beyond: str = "clamp",
    level: float = 1.0,
    offset_time: float = OFFSET_AVERAGING_TIME.value,
    command_gain: float | None = None,
    spool_full_scale: float = SIGNAL_RANGE.value,
    delay: float | None = None,
    date: str | None = None,
) -> dict[str, object]:
    """Placeholder values of ``eft_compensator_params.c.in`` (see :func:`export_compensator`)."""
    from ..design.compensation import lead_coefficients, lead_time

    if command_gain is None:
        command_gain = cfg.require("compensation.command_factor", _PURPOSE)
    if mode not in MODES:
        raise OptionError(f"--mode must be one of {', '.join(MODES)}, got {mode!r}")
    if beyond not in BEYOND:
        raise OptionError(f"--beyond must be one of {', '.join(BEYOND)}, got {beyond!r}")
    for name, v in (
        ("--level", level),
        ("--command-gain", command_gain),
        ("--spool-full-scale", spool_full_scale),
    ):
        if not (math.isfinite(v) and v > 0):
            raise OptionError(f"{name} must be positive, got {v!r}")
    if level > MAX_LEVEL:
        raise OptionError(
            f"--level {level:g}: the level is a fraction (1 = full compensation), at most "
            f"{MAX_LEVEL:g}; over-compensation can make the test unstable (Section 6.6.2)"
        )
    if not (math.isfinite(offset_time) and offset_time >= 0):
        raise OptionError(f"--offset-time must be non-negative, got {offset_time!r} s")
    k_v = cfg.require("servovalve.flow_gain", _PURPOSE)
    curve = FlowCurve.linear(k_v) if flow is None else flow
    if curve.npts > MAXPTS:
        raise OptionError(
            f"{curve.provenance.source}: at most {MAXPTS} flow-table points, got {curve.npts}"
        )
    validate_table(curve.spool, curve.flow, curve.provenance.source, curve.npts)
    period = cfg.require("compensation.sample_period", _PURPOSE)
    alpha = cfg.require("compensation.alpha", _PURPOSE)
    t_ld = lead_time(cfg, delay)
    c_cur, c_in, c_out = lead_coefficients(t_ld, alpha, period)
    return {
        "flow_source": curve.provenance.source,
        "flow_sha256": curve.provenance.sha256 or "(generated in memory)",
        "config_source": cfg.source,
        "config_sha256": cfg.sha256 or "(generated in memory)",
        "version": __version__,
        "date": date or utc_now(),
        "lead_time": c_number(t_ld),
        "sample_period": c_number(period),
        "npts": curve.npts,
        "xflow": c_array(curve.flow, indent=35 + len(str(curve.npts))),
        "yspool": c_array(curve.spool, indent=36 + len(str(curve.npts))),
        "mode": MODES[mode],
        "beyond": BEYOND[beyond],
        "level": c_number(level),
        "area": c_number(cfg.require("actuator.area", _PURPOSE)),
        "p_gain": c_number(cfg.require("controller.p_gain", _PURPOSE)),
        "valve_gain": c_number(cfg.require("servovalve.gain", _PURPOSE)),
        "supply_pressure": c_number(cfg.require("hydraulics.supply_pressure", _PURPOSE)),
        "flow_gain": c_number(k_v),
        "c_cur": c_number(c_cur),
        "c_in": c_number(c_in),
        "c_out": c_number(c_out),
        "velocity_sensitivity": c_number(
            cfg.require("compensation.velocity_sensitivity", _PURPOSE)
        ),
        "force_conversion": c_number(cfg.require("controller.force_conversion", _PURPOSE)),
        "spool_full_scale": c_number(spool_full_scale),
        "command_gain": c_number(command_gain),
        "offset_samples": int(round(offset_time / period)),
    }


def export_compensator(
    cfg: SystemConfig,
    flow: FlowCurve | None,
    out_dir: str | os.PathLike[str],
    *,
    mode: str = "nonlinear",
    beyond: str = "clamp",
    level: float = 1.0,
    offset_time: float = OFFSET_AVERAGING_TIME.value,
    command_gain: float | None = None,
    spool_full_scale: float = SIGNAL_RANGE.value,
    delay: float | None = None,
    overwrite: bool = False,
    date: str | None = None,
) -> CompensatorExport:
    """Write the portable C99 compensator into ``out_dir`` (created when missing).

    Parameters
    ----------
    cfg : SystemConfig
        Needs ``actuator.area``, ``controller.p_gain``, ``controller.force_conversion``,
        ``servovalve.gain``, ``servovalve.flow_gain``, ``servovalve.delay``,
        ``hydraulics.supply_pressure``, ``compensation.velocity_sensitivity``,
        ``compensation.alpha`` and ``compensation.sample_period``.
    flow : FlowCurve or None
        The identified flow curve; ``None`` writes the linear K_v x_v (3 points).
    out_dir : path-like
        Output directory.
    mode : {"nonlinear", "linear", "none"}
        Compensation scheme (Sections 6.3, 6.4).
    beyond : {"clamp", "extrapolate"}
        Beyond the flow table: hold +-1 or extend the end segments (both counted).
    level : float
        Compensation level, fraction.
    offset_time : float
        Time over which the initial offsets are averaged, s (10 s in Section 6.4).
    command_gain : float or None
        Factor on the command voltage (1.02 in Appendix 6, for constant leakage); default
        the system file's ``[compensation] command_factor``.
    spool_full_scale : float
        Spool signal at full opening, V.
    delay : float, optional
        Servovalve delay T_d, s, overriding the system file.
    overwrite : bool
        Replace existing files (``--force``).

    Raises
    ------
    OutputExistsError
        When one of the files exists and ``overwrite`` is false (checked before writing).
    """
    from ..fileio import check_output, write_text

    d = Path(out_dir)
    if d.exists() and not d.is_dir():
        raise InputFileError(f"{d}: --out-dir is not a directory")
    targets = [d / f for f in FILES]
    if d.is_dir():
        for t in targets:
            check_output(t, overwrite)
    elif not (d.parent if str(d.parent) else Path(".")).is_dir():
        raise InputFileError(f"{d}: parent directory {d.parent} does not exist")
    values = compensator_values(
        cfg,
        flow,
        mode=mode,
        beyond=beyond,
        level=level,
        offset_time=offset_time,
        command_gain=command_gain,
        spool_full_scale=spool_full_scale,
        delay=delay,
        date=date,
    )
    texts = [
        template("eft_compensator.h"),
        template("eft_compensator.c"),
        substitute("eft_compensator_params.c.in", values),
    ]
    d.mkdir(exist_ok=True)
    for t, text in zip(targets, texts, strict=True):
        write_text(t, text, overwrite)
    from ..design.compensation import lead_coefficients, lead_time

    t_ld = lead_time(cfg, delay)
    period = cfg.require("compensation.sample_period", _PURPOSE)
    return CompensatorExport(
        tuple(targets),
        mode,
        beyond,
        t_ld,
        period,
        lead_coefficients(t_ld, cfg.require("compensation.alpha", _PURPOSE), period),
        int(values["offset_samples"]),
        int(values["npts"]),
    )


__all__ = [
    "BEYOND",
    "FILES",
    "MODES",
    "CompensatorExport",
    "compensator_values",
    "export_compensator",
]
