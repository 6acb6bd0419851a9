"""``eft_nonlinear.h`` for the DSP program of Appendix 6.

A drop-in replacement for the thesis's header: the same names and types (``DT``,
``IO_MAX``, ``V_SENS``, ``MAXPTS``, ``Tl_DEF``, ``ALPHA``, the variable declarations and
``double Xflow[MAXPTS]``/``double Yspool[MAXPTS]``), with the values of an identified flow
table and the system file, and a comment block recording its provenance.

``Tl_DEF`` is written so that the listing's ``Tl = Tl_DEF/(1-ALPHA)`` is this tool's lead
time T_ld = (T_d - G_d/G_p)/(1 - alpha) (Eq. 5.6, Section 5.4.1): Tl_DEF = (1 - alpha) T_ld.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from .._version import __version__
from ..config import SystemConfig
from ..flowtable import FlowCurve
from ._common import c_array, c_number, substitute, utc_now, validate_table

_PURPOSE = "the DSP header (eft export header)"


@dataclass(frozen=True)
class HeaderExport:
    """What :func:`export_header` wrote.

    Attributes
    ----------
    path : Path
        The header file.
    npts : int
        MAXPTS, number of flow-table points.
    sample_period : float
        DT, s.
    lead_time : float
        T_ld = Tl_DEF/(1 - ALPHA), s.
    tl_def : float
        Tl_DEF, s.
    velocity_sensitivity : float
        V_SENS, V/(in/s).
    """

    path: Path
    npts: int
    sample_period: float
    lead_time: float
    tl_def: float
    velocity_sensitivity: float

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dictionary (s, V/(in/s))."""
        return {
            "path": str(self.path),
            "npts": self.npts,
            "sample_period": self.sample_period,
            "lead_time": self.lead_time,
            "tl_def": self.tl_def,
            "velocity_sensitivity": self.velocity_sensitivity,
        }


def header_values(
    curve: FlowCurve, cfg: SystemConfig, date: str | None = None
) -> dict[str, object]:
    """Placeholder values of the header template (validated table; numbers as C literals)."""
    from ..design.compensation import controller_lead, lead_time

    src = curve.provenance.source
    validate_table(curve.spool, curve.flow, src, curve.npts)
    alpha = cfg.require("compensation.alpha", _PURPOSE)
    dt = cfg.require("compensation.sample_period", _PURPOSE)
    t_ld = lead_time(cfg)
    return {
        "flow_source": src,
        "flow_sha256": curve.provenance.sha256 or "(generated in memory)",
        "extrapolated": extrapolated_points(curve),
        "config_source": cfg.source,
        "config_sha256": cfg.sha256 or "(generated in memory)",
        "version": __version__,
        "date": date or utc_now(),
        "lead_time": c_number(t_ld),
        "delay": c_number(cfg.require("servovalve.delay", _PURPOSE)),
        "controller_lead": c_number(controller_lead(cfg)),
        "dt": c_number(dt),
        "dt_ms": f"{dt * 1e3:g}",
        "v_sens": c_number(cfg.require("compensation.velocity_sensitivity", _PURPOSE)),
        "npts": curve.npts,
        "tl_def": c_number((1.0 - alpha) * t_ld),
        "alpha": c_number(alpha),
        "valve_gain": c_number(cfg.require("servovalve.gain", _PURPOSE)),
        "p_gain": c_number(cfg.require("controller.p_gain", _PURPOSE)),
        "area": c_number(cfg.require("actuator.area", _PURPOSE)),
        "force_conversion": c_number(cfg.require("controller.force_conversion", _PURPOSE)),
        "supply_pressure": c_number(cfg.require("hydraulics.supply_pressure", _PURPOSE)),
        "xflow": c_array(curve.flow, indent=24),
        "yspool": c_array(curve.spool, indent=25),
    }


def extrapolated_points(curve: FlowCurve) -> str:
    """The spool openings of the table's extrapolated points, for the provenance comment."""
    ext = curve.extrapolated
    if ext.size != curve.npts or not ext.any():
        return "none marked"
    return ", ".join(f"{v:g}" for v in curve.spool[ext])


def render_header(curve: FlowCurve, cfg: SystemConfig, date: str | None = None) -> str:
    """Text of ``eft_nonlinear.h`` for ``curve`` and ``cfg`` (see the module docstring).

    Raises
    ------
    FormatError
        When the table is unusable (see :func:`eftcli.export._common.validate_table`).
    MissingKeyError
        When the system file lacks a key the header needs.
    """
    return substitute("eft_nonlinear.h.in", header_values(curve, cfg, date))


def export_header(
    curve: FlowCurve,
    cfg: SystemConfig,
    out: str | os.PathLike[str],
    overwrite: bool = False,
    date: str | None = None,
) -> HeaderExport:
    """Validate, render and atomically write ``eft_nonlinear.h``; nothing is written on error."""
    from ..design.compensation import lead_time
    from ..fileio import check_output, write_text

    check_output(out, overwrite)
    text = render_header(curve, cfg, date)
    path = write_text(out, text, overwrite)
    alpha = cfg.require("compensation.alpha", _PURPOSE)
    t_ld = lead_time(cfg)
    return HeaderExport(
        path,
        curve.npts,
        cfg.require("compensation.sample_period", _PURPOSE),
        t_ld,
        (1 - alpha) * t_ld,
        cfg.require("compensation.velocity_sensitivity", _PURPOSE),
    )


__all__ = ["HeaderExport", "export_header", "header_values", "render_header"]
