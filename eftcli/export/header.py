"""``eft_nonlinear.h`` for the DSP program of Appendix 6.

A drop-in replacement for the thesis's header: the same names and types (``DT``,
``IO_MAX``, ``V_SENS``, ``MAXPTS``, ``Tl_DEF``, ``ALPHA``, the variable declarations and
``double Xflow[MAXPTS]``/``double Yspool[MAXPTS]``), with the values of an identified flow
table and the system file, and a comment block recording its provenance.

``Tl_DEF`` is written so that the listing's ``Tl = Tl_DEF/(1-ALPHA)`` is this tool's lead
time T_ld = (T_d - G_d/G_p)/(1 - alpha) (Eq. 5.6, Section 5.4.1): Tl_DEF = (1 - alpha) T_ld.

The listing's ``main()`` hard-codes ``Ks = 0.1; Gp = 1.0012; A = 12.73; CF = 0.25;
Ps = 2.65;`` and ``isr_t1()`` ``cmd*1.02``; the header defines them from the system file
(``EFT_KS``, ``EFT_GP``, ``EFT_A``, ``EFT_CF``, ``EFT_PS``, ``EFT_CMD_FACTOR``) and names
the lines to replace.  :data:`MAIN_REPLACEMENTS` holds those replacements once;
:func:`patch_listing` applies them to the listing's text and :func:`sed_script` writes them
as a sed script (``eft export header --sed FILE``).  :func:`header_disagreements` reads a
header back and lists every value that differs from a system file (``eft check --header``).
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
        "command_factor": c_number(cfg.require("compensation.command_factor", _PURPOSE)),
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


#: The listing's hard-coded constants and their defines: (variable of main(), define).
MAIN_CONSTANTS = (
    ("Ks", "EFT_KS"),
    ("Gp", "EFT_GP"),
    ("A", "EFT_A"),
    ("CF", "EFT_CF"),
    ("Ps", "EFT_PS"),
)
#: The command factor of isr_t1() (``dac_1 = spool*Kfix+cmd*1.02;``) and its define.
COMMAND_FACTOR_DEFINE = "EFT_CMD_FACTOR"
#: Every replacement :func:`patch_listing` makes, as (what it changes, Python pattern,
#: replacement); :func:`sed_script` writes the same edits for sed.
MAIN_REPLACEMENTS = tuple(
    (
        f"{var} = <value>; -> {var} = {define};",
        rf"(?m)^(\s*){var} = [^;]*;",
        rf"\g<1>{var} = {define};",
    )
    for var, define in MAIN_CONSTANTS
) + (
    (
        f"cmd*1.02 -> cmd*{COMMAND_FACTOR_DEFINE}",
        r"\+cmd\*[0-9.eE+-]+;",
        f"+cmd*{COMMAND_FACTOR_DEFINE};",
    ),
)


def patch_listing(listing: str) -> str:
    """The Appendix 6 listing with its hard-coded constants replaced by the header's defines.

    Raises
    ------
    FormatError
        When a line to replace is not found exactly once (the listing differs from the
        printed one).
    """
    import re

    from ..errors import FormatError

    out = listing
    for what, pattern, repl in MAIN_REPLACEMENTS:
        out, n = re.subn(pattern, repl, out)
        if n != 1:
            raise FormatError(f"the listing has {n} lines for {what}, expected exactly 1")
    return out


def sed_script() -> str:
    """The edits of :func:`patch_listing` as a POSIX sed script (``sed -f SCRIPT eft_nonlinear.c``)."""
    lines = [
        "# eftcli: replace the constants the Appendix 6 listing (eft_nonlinear.c) hard-codes",
        "# with the defines of the generated eft_nonlinear.h:  sed -f THIS eft_nonlinear.c",
    ]
    for var, define in MAIN_CONSTANTS:
        lines.append(f"s/^\\([[:space:]]*\\){var} = [^;]*;/\\1{var} = {define};/")
    lines.append(f"s/+cmd\\*[0-9.eE+-]*;/+cmd*{COMMAND_FACTOR_DEFINE};/")
    return "\n".join(lines) + "\n"


def _header_numbers(text: str) -> tuple[dict[str, float], dict[str, list[float]]]:
    import re

    defines = {}
    for m in re.finditer(r"(?m)^#define\s+(\w+)\s+([-+0-9.eE]+)F?\b", text):
        try:
            defines[m.group(1)] = float(m.group(2))
        except ValueError:
            continue
    arrays = {}
    for name in ("Xflow", "Yspool"):
        m = re.search(rf"double\s+{name}\s*\[\s*\w+\s*\]\s*=\s*\{{([^}}]*)\}}", text)
        if m is not None:
            arrays[name] = [float(v) for v in m.group(1).replace("\n", " ").split(",") if v.strip()]
    return defines, arrays


def header_disagreements(
    path: str | os.PathLike[str], cfg: SystemConfig, curve: FlowCurve | None = None
) -> list[str]:
    """Every value of an ``eft_nonlinear.h`` that differs from what the system file (and the
    flow table, when given) make it: DT, V_SENS, ALPHA, Tl_DEF, the ``EFT_*`` constants of
    ``main()`` and, with ``curve``, MAXPTS, Xflow and Yspool (relative tolerance 1e-9).

    A define that is missing is a disagreement too: a header without ``EFT_GP`` leaves the
    listing's ``Gp = 1.0012`` in place.

    Raises
    ------
    InputFileError, FormatError
        When the file is missing or holds no ``#define`` of the header at all.
    """
    import math

    from ..design.compensation import lead_time
    from ..errors import FormatError
    from ..fileio import read_text

    text = read_text(path)
    defines, arrays = _header_numbers(text)
    if "DT" not in defines and "MAXPTS" not in defines:
        raise FormatError(f"{path}: not an eft_nonlinear.h (no #define DT or MAXPTS)")
    purpose = "checking the DSP header (--header)"
    alpha = cfg.require("compensation.alpha", purpose)
    want = {
        "DT": (cfg.require("compensation.sample_period", purpose), "DSP sample period, s"),
        "V_SENS": (cfg.require("compensation.velocity_sensitivity", purpose), "V/(in/s)"),
        "ALPHA": (alpha, "lead constant"),
        "Tl_DEF": ((1.0 - alpha) * lead_time(cfg), "(1-alpha) T_ld, s"),
        "EFT_KS": (cfg.require("servovalve.gain", purpose), "Ks of main(), 1/V"),
        "EFT_GP": (cfg.require("controller.p_gain", purpose), "Gp of main()"),
        "EFT_A": (cfg.require("actuator.area", purpose), "A of main(), in^2"),
        "EFT_CF": (cfg.require("controller.force_conversion", purpose), "CF of main(), V/kip"),
        "EFT_PS": (cfg.require("hydraulics.supply_pressure", purpose), "Ps of main(), ksi"),
        "EFT_CMD_FACTOR": (
            cfg.require("compensation.command_factor", purpose),
            "command factor of isr_t1() (cmd*1.02 in the listing)",
        ),
    }
    out = []
    for name, (value, what) in want.items():
        got = defines.get(name)
        if got is None:
            out.append(f"{name} ({what}) is not defined: the system file gives {value:.6g}")
        elif not math.isclose(got, value, rel_tol=1e-9, abs_tol=1e-15):
            out.append(
                f"{name} ({what}) is {got:.6g} in the header, {value:.6g} in the system file"
            )
    if curve is not None:
        n = defines.get("MAXPTS")
        if n is None or int(n) != curve.npts:
            out.append(f"MAXPTS is {n!r} in the header, the flow table has {curve.npts} points")
        for name, values in (("Xflow", curve.flow), ("Yspool", curve.spool)):
            got = arrays.get(name)
            if got is None or len(got) != len(values):
                out.append(
                    f"{name} has {0 if got is None else len(got)} values, the flow table {len(values)}"
                )
            elif not all(
                math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)
                for a, b in zip(got, values, strict=True)
            ):
                out.append(f"{name} differs from the flow table {curve.provenance.source}")
    return out


__all__ = [
    "COMMAND_FACTOR_DEFINE",
    "MAIN_CONSTANTS",
    "MAIN_REPLACEMENTS",
    "HeaderExport",
    "export_header",
    "header_disagreements",
    "header_values",
    "patch_listing",
    "render_header",
    "sed_script",
]
