"""The warnings of the campaign report (:mod:`eftcli.report`), listed first on its page.

* structural damping below 2% of critical (Section 8.5.2, Appendix 3);
* spool openings above 60% (Appendix 3 "Match Test and Equipment Capacity");
* the controller P gain beyond the Routh limit of the linear model (Section 4.5);
* identified values more than 10% away from the system file's, which the design, check
  and rehearsal steps read (they never read the identified values);
* peak displacements beyond the structure's yield displacement or half the actuator stroke;
* stale steps: an input's SHA-256 differs from the one recorded when the step ran;
* failed steps (e.g. a capacity check that exceeded a limit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import report_html as H
from .limits import MAX_SPOOL_OPENING, MIN_DAMPING_RATIO
from .store import Version

#: Relative difference between an identified value and the system file's value above which
#: the report warns that the design steps (which read the system file) used another value.
COMPARE_TOLERANCE = 0.10


@dataclass(frozen=True)
class Finding:
    """One warning of the report: ``level`` error|warning|info, the step, the message."""

    level: str
    step: str
    message: str

    def to_dict(self) -> dict[str, str]:
        return {"level": self.level, "step": self.step, "message": self.message}


def num(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(float(value)) else None


def _walk_numbers(obj: Any, prefix: str = "") -> list[tuple[str, float]]:
    out: list[tuple[str, float]] = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.extend(_walk_numbers(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(obj, list) and obj and isinstance(obj[0], dict):
        for i, v in enumerate(obj):
            name = v.get("name", v.get("check", i)) if isinstance(v, dict) else i
            out.extend(_walk_numbers(v, f"{prefix}[{name}]"))
    elif (x := num(obj)) is not None:
        out.append((prefix, x))
    return out


def find_table(v: Version, columns: tuple[str, ...]) -> dict[str, np.ndarray] | None:
    for cols in v.tables.values():
        if all(c in cols for c in columns):
            return cols
    return None


#: Identified value -> system-file key it should match: (step, result key, system key, unit
#: of the identified value).  The system file's unit is read from the campaign.
COMPARED: tuple[tuple[str, str, str, str], ...] = (
    ("identify/valve", "gain", "servovalve.gain", "1/V"),
    ("identify/valve", "delay_ms", "servovalve.delay", "ms"),
    ("identify/flow", "initial_flow_gain", "servovalve.flow_gain", "in^3/s"),
    ("identify/stiffness", "stiffness", "structure.stiffness", "kip/in"),
    ("identify/stiffness", "stiffness_2", "structure.stiffness_2", "kip/in"),
    ("identify/stiffness", "precompression", "structure.precompression", "in"),
    ("identify/damping", "damping_ratio", "structure.damping_ratio", "-"),
    ("identify/damping", "damping_coefficient", "structure.damping", "kip*s/in"),
    ("identify/damping", "friction", "structure.friction", "kip"),
    ("identify/damping", "mass", "structure.mass", "kip*s^2/in"),
    ("identify/damping", "natural_frequency_hz", "natural_frequency_hz", "Hz"),
)
#: Unit conversions of the comparison: (identified unit, system unit) -> factor that turns a
#: system-file value into the identified unit.
_CONVERT = {("ms", "s"): 1000.0, ("s", "ms"): 0.001}


@dataclass(frozen=True)
class Comparison:
    """An identified value against the system file's value, both in ``unit``.

    ``difference`` = identified - system file (``unit``); ``relative`` = difference / system
    file value (None when the system file's value is 0).
    """

    step: str
    key: str
    identified: float
    system_key: str
    system_value: float
    unit: str
    difference: float
    relative: float | None


def comparisons(versions: dict[str, Version]) -> list[Comparison]:
    system = versions.get("system")
    if system is None or system.status == "missing":
        return []
    out = []
    for step, key, skey, unit in COMPARED:
        v = versions.get(step)
        got = num(v.result.get(key)) if v is not None and v.status == "ok" else None
        ref = num(system.result.get(skey))
        if v is None or got is None or ref is None:
            continue
        unit_got = v.units.get(key, unit)
        unit_ref = system.units.get(skey, unit_got)
        if unit_got != unit_ref:
            if (unit_got, unit_ref) not in _CONVERT:
                continue  # not comparable: never compare numbers in different units
            ref *= _CONVERT[(unit_got, unit_ref)]
        diff = got - ref
        rel = diff / ref if ref != 0 else None
        out.append(Comparison(step, key, got, skey, ref, unit_got, diff, rel))
    return out


def findings(versions: dict[str, Version], base: Path | None) -> list[Finding]:
    out: list[Finding] = []
    for step, v in versions.items():
        if v.status == "failed":
            failed = [
                f"{c.get('name')} {H.fmt(c.get('value'))} {c.get('unit', '')} (limit {H.fmt(c.get('limit'))})"
                for c in v.result.get("checks", [])
                if isinstance(c, dict) and c.get("passed") is False
            ]
            why = "; ".join(failed) or v.note or "see its section"
            out.append(Finding("error", step, f"{step} FAILED: {why}"))
    for step in ("system", "identify/damping"):
        v = versions.get(step)
        key = "structure.damping_ratio" if step == "system" else "damping_ratio"
        z = num(v.result.get(key)) if v else None
        if z is not None and z < MIN_DAMPING_RATIO.value:
            out.append(
                Finding(
                    "warning",
                    step,
                    f"structural damping {100 * z:.2f}% of critical is below "
                    f"{100 * MIN_DAMPING_RATIO.value:.0f}%: the test system may become unstable (Section 8.5.2)",
                )
            )
    gain = versions.get("design/gain")
    if gain is not None and gain.result.get("stable") is False:
        out.append(
            Finding(
                "warning",
                "design/gain",
                (
                    f"controller P gain {H.fmt(gain.result.get('p_gain'))} exceeds the Routh limit "
                    f"{H.fmt(gain.result.get('max_p_gain'))} of the linear model of Eq. (5.1) with "
                    f"leakage C_l = {H.fmt(gain.result.get('leakage'))} in^3/s/ksi and no D gain "
                    "(Section 4.5, Appendix 3); the margin must come from a small D gain "
                    "(Section 4.5) or a leakage larger than assumed (Section 7.1.1): confirm "
                    "the loop is stable at this gain on the actuator before the test"
                ),
            )
        )
    for step, v in versions.items():  # spool demand: capacity checks and rehearsals only
        if not step.startswith(("check", "rehearse/")):
            continue
        peaks = []
        if step.startswith("rehearse/") and (t := find_table(v, ("spool",))) is not None:
            peaks.append(
                ("simulated spool", float(np.nanmax(np.abs(np.asarray(t["spool"], float)))))
            )
        for key, x in _walk_numbers(v.result):
            low = key.lower()
            last = low.rsplit(".", 1)[-1]
            if "spool" in low and last not in ("limit", "margin", "time", "passed"):
                peaks.append((key, abs(x)))
        for key, x in peaks:
            if x > MAX_SPOOL_OPENING.value:
                out.append(
                    Finding(
                        "warning",
                        step,
                        f"{key}: spool opening {100 * x:.0f}% exceeds "
                        f"{100 * MAX_SPOOL_OPENING.value:.0f}% (Appendix 3)",
                    )
                )
    out.extend(_comparison_findings(versions))
    out.extend(_displacement_findings(versions))
    for step, v in versions.items():
        for s in v.stale_inputs(base):
            now = "is gone" if s.current == "missing" else "changed"
            out.append(
                Finding(
                    "warning",
                    step,
                    f"stale: input {s.path} {now} since {step} ran "
                    f"(SHA-256 {s.recorded[:12]} then, {s.current[:12]} now): re-run make",
                )
            )
    return out


def _comparison_findings(versions: dict[str, Version]) -> list[Finding]:
    out = []
    for c in comparisons(versions):
        if c.relative is not None and abs(c.relative) > COMPARE_TOLERANCE:
            out.append(
                Finding(
                    "warning",
                    c.step,
                    f"identified {c.key} {H.fmt(c.identified)} {c.unit} differs from the system "
                    f"file's {c.system_key} {H.fmt(c.system_value)} {c.unit} by "
                    f"{100 * c.relative:+.1f}% (more than {100 * COMPARE_TOLERANCE:.0f}%): the "
                    "design, check and rehearsal steps used the system file's value",
                )
            )
    return out


def _displacement_findings(versions: dict[str, Version]) -> list[Finding]:
    """Peak displacements of checks and rehearsals beyond yield or half the stroke."""
    system = versions.get("system")
    if system is None or system.status == "missing":
        return []
    limits = []
    if (dy := num(system.result.get("structure.yield_displacement"))) is not None:
        limits.append(("warning", dy, "the yield displacement", "the structure yields"))
    if (stroke := num(system.result.get("actuator.stroke"))) is not None:
        limits.append(("error", stroke / 2, "half the actuator stroke", "the piston bottoms out"))
    out = []
    for step, v in versions.items():
        if not step.startswith(("check/", "rehearse/")) or v.status == "missing":
            continue
        peaks = [
            (k, abs(x))
            for k, x in ((k, num(x)) for k, x in v.result.items())
            if x is not None and k.startswith("peak_displacement") and v.units.get(k, "in") == "in"
        ]
        if not peaks:
            continue
        key, peak = max(peaks, key=lambda kv: kv[1])
        for level, limit, what, means in limits:
            if peak > limit:
                out.append(
                    Finding(
                        level,
                        step,
                        f"{key} {peak:.3g} in exceeds {what} {limit:.3g} in of the system file: "
                        f"{means}",
                    )
                )
    return out
