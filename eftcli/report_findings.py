"""What the campaign report (:mod:`eftcli.report`) reads and what it warns about.

:func:`read_campaign` reads each step's current version back as its result type
(:meth:`eftcli.results.Result.from_version`), so that every rule below reads values by
attribute - the check's rows, the rehearsal's peaks, the identified parameters - and never
finds a value by a substring of its key.  :func:`findings` gives the warnings, listed first
on the report's page, each tied to its step (whose section then wears no green badge):

* a check that fails or is marginal (its one or two reasons), any other failed step;
* the loop as run unstable at the controller's P gain (the limit ``eft check`` applies);
* structural damping below 2% of critical (Section 8.5.2, Appendix 3);
* a rehearsal whose DSP start-up grows or whose spool opening exceeds 60% (Appendix 3);
* identified values more than 10% away from the system file's, which the design, check
  and rehearsal steps read (they never read the identified values);
* fits that do not follow their data (valve fit error, damping residual, flow gain);
* peak displacements beyond the structure's yield displacement or half the actuator stroke;
* a DSP header compiled with another SHA-256 than the one exported;
* stale steps (an input's SHA-256 differs from the one recorded when the step ran);
* a step whose result could not be read back, and a figure that could not be drawn.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import report_html as H
from .limits import MAX_SPOOL_OPENING, MAX_STARTUP_GROWTH, MIN_DAMPING_RATIO
from .store import Version

#: Relative difference between an identified value and the system file's value above which
#: the report warns that the design steps (which read the system file) used another value.
COMPARE_TOLERANCE = 0.10
#: Finding levels, worst first.
LEVELS = ("error", "warning", "info")


@dataclass(frozen=True)
class Finding:
    """One warning of the report: ``level`` error|warning|info, the step, the message."""

    level: str
    step: str
    message: str

    def to_dict(self) -> dict[str, str]:
        return {"level": self.level, "step": self.step, "message": self.message}


@dataclass(frozen=True)
class Card:
    """One card of the report's first screen: its word (GO, NO-GO, PASS, FAIL...), the
    reasons shown under it, and the step whose section it links to."""

    word: str
    reasons: tuple[str, ...]
    step: str

    @property
    def css(self) -> str:
        """The card's CSS class: its word in lower case (``NO-GO`` -> ``no-go``)."""
        return self.word.lower().replace(" ", "-")


@dataclass
class Campaign:
    """A campaign file's current versions with each step's result read back by type.

    Attributes
    ----------
    versions : dict
        ``{step: Version}``, the current version of each recorded step.
    base : Path or None
        Directory recorded relative input paths are relative to (None: where each ran).
    results : dict
        ``{step: result}``: the step's result type read from its version (steps that have
        no result type, were recorded as ``missing`` or could not be read are absent).
    unreadable : dict
        ``{step: message}``: why a step's result could not be read back.
    """

    versions: dict[str, Version]
    base: Path | None = None
    results: dict[str, Any] = field(default_factory=dict)
    unreadable: dict[str, str] = field(default_factory=dict)
    _stale: dict[str, list[Any]] = field(default_factory=dict, repr=False)

    def stale(self, step: str) -> list[Any]:
        """The inputs of ``step`` that changed since it ran (each file hashed once)."""
        if step not in self._stale:
            self._stale[step] = self.versions[step].stale_inputs(self.base)
        return self._stale[step]

    def result(self, step: str) -> Any:
        """The result of ``step`` (``None`` when absent or not readable)."""
        return self.results.get(step)

    def items(self, prefix: str) -> list[str]:
        """The recorded steps ``<prefix>/<item>``, sorted (e.g. ``check/record``)."""
        return sorted(s for s in self.versions if s.startswith(prefix + "/"))

    def system_value(self, key: str) -> float | None:
        """A value of the recorded system file by dotted key (``"structure.damping_ratio"``)."""
        system = self.result("system")
        return None if system is None else system.values.get(key)

    @property
    def natural_frequency(self) -> float | None:
        """f_n of the recorded system file, Hz."""
        system = self.result("system")
        return None if system is None else system.natural_frequency_hz


def read_campaign(
    versions: dict[str, Version], kind_of: Callable[[str], type | None], base: Path | None = None
) -> Campaign:
    """Read each version's result with its result type (``kind_of(step)``; ``None``: none)."""
    camp = Campaign(versions, base)
    for step, v in versions.items():
        kind = kind_of(step)
        if kind is None or v.status == "missing":
            continue
        try:
            camp.results[step] = kind.from_version(v)
        except Exception as exc:  # a malformed record: shown in the report, never hidden
            camp.unreadable[step] = f"{type(exc).__name__}: {exc}"
    return camp


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


# -- identified values against the system file ----------------------------------------------
#: Identified value -> system-file key it should match: (step, result field, system key).
COMPARED: tuple[tuple[str, str, str], ...] = (
    ("identify/valve", "gain", "servovalve.gain"),
    ("identify/valve", "delay_ms", "servovalve.delay"),
    ("identify/flow", "initial_flow_gain", "servovalve.flow_gain"),
    ("identify/stiffness", "stiffness", "structure.stiffness"),
    ("identify/stiffness", "stiffness_2", "structure.stiffness_2"),
    ("identify/stiffness", "precompression", "structure.precompression"),
    ("identify/damping", "damping_ratio", "structure.damping_ratio"),
    ("identify/damping", "damping_coefficient", "structure.damping"),
    ("identify/damping", "friction", "structure.friction"),
    ("identify/damping", "mass", "structure.mass"),
    ("identify/damping", "natural_frequency_hz", "natural_frequency_hz"),
)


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


def comparisons(camp: Campaign) -> list[Comparison]:
    """Each identified value of :data:`COMPARED` against the system file, in the identified
    value's unit (the system file's converted by :func:`eftcli.units.convert`)."""
    from .config import SCHEMA
    from .errors import EftError
    from .units import convert

    system = camp.result("system")
    if system is None:
        return []
    out = []
    for step, key, skey in COMPARED:
        r = camp.result(step)
        if r is None or camp.versions[step].status != "ok":
            continue
        got = getattr(r, key)
        if skey == "natural_frequency_hz":
            ref, unit_ref = system.natural_frequency_hz, "Hz"
        else:
            table, name = skey.split(".")
            ref, unit_ref = system.values.get(skey), SCHEMA[table][name].unit
        if got is None or ref is None or not math.isfinite(got):
            continue
        unit = r.record_units().get(key, "")
        try:
            ref = convert(ref, unit_ref, unit)
        except EftError:
            continue  # not comparable: never compare numbers in different units
        diff = got - ref
        rel = diff / ref if ref != 0 else None
        out.append(Comparison(step, key, got, skey, ref, unit, diff, rel))
    return out


# -- the rules ------------------------------------------------------------------------------
def _checks(camp: Campaign) -> Iterator[Finding]:
    for step in camp.items("check"):
        r = camp.result(step)
        if r is None:
            continue
        why = "; ".join(r.reasons)
        if r.verdict == "fail":
            failed = [i for i in r.items if not i.passed]
            why = why or "; ".join(f"{i.name} {H.fmt(i.value)} {i.unit}" for i in failed)
            yield Finding("error", step, f"NO-GO: {why}")
        elif r.verdict == "marginal":
            yield Finding("warning", step, f"MARGINAL (a corner of the uncertainties fails): {why}")


def _failed(camp: Campaign) -> Iterator[Finding]:
    for step, v in camp.versions.items():
        if v.status == "failed" and not (step.startswith("check/") and camp.result(step)):
            yield Finding("error", step, f"{step} FAILED: {v.note or 'see its section'}")
        if step in camp.unreadable:
            yield Finding(
                "error", step, f"the recorded result cannot be read: {camp.unreadable[step]}"
            )


def _stability(camp: Campaign) -> Iterator[Finding]:
    design = camp.result("design/gain")
    if design is None:
        return
    g = design.result
    if g.p_gain_limit is not None and not g.stable:
        yield Finding(
            "error",
            "design/gain",
            f"the loop as run is UNSTABLE at G_p = {g.p_gain:.4g}: its limit is "
            f"{g.p_gain_limit:.4g} (margin {_pct(g.p_gain_margin)}, {g.p_gain_limit_loop} loop); "
            + (g.loop_text or ""),
        )
    elif not g.stable_p_only:
        limit = "" if g.p_gain_limit is None else f" (limit {g.p_gain_limit:.4g})"
        yield Finding(
            "info",
            "design/gain",
            f"G_p = {g.p_gain:.4g} is above the P-only Routh limit {g.max_p_gain:.4g} of "
            f"Appendix 3; the loop as run (D gain, leakage) is stable{limit}",
        )


def _damping(camp: Campaign) -> Iterator[Finding]:
    limit = MIN_DAMPING_RATIO.value
    ident = camp.result("identify/damping")
    for step, z in (
        ("system", camp.system_value("structure.damping_ratio")),
        ("identify/damping", None if ident is None else ident.damping_ratio),
    ):
        if z is not None and z < limit:
            yield Finding(
                "warning",
                step,
                f"structural damping {100 * z:.2f}% of critical is below {100 * limit:.0f}%: "
                "the test system may become unstable (Section 8.5.2)",
            )


def _rehearsals(camp: Campaign) -> Iterator[Finding]:
    for step in camp.items("rehearse"):
        r = camp.result(step)
        if r is None:
            continue
        if r.startup_growth > MAX_STARTUP_GROWTH.value:
            yield Finding(
                "error",
                step,
                f"the force grows {r.startup_growth:.3g} times over the {r.startup:g} s DSP "
                "start-up (no compensation, Appendix 6): the uncompensated loop is unstable",
            )
        if r.peak_spool > MAX_SPOOL_OPENING.value:
            yield Finding(
                "warning",
                step,
                f"rehearsed spool opening {100 * r.peak_spool:.0f}% exceeds "
                f"{100 * MAX_SPOOL_OPENING.value:.0f}% (Appendix 3)",
            )


def _fits(camp: Campaign) -> Iterator[Finding]:
    from .identify.structure import RESIDUAL_NOISE_WARNING
    from .identify.valve import FIT_ERROR_WARNING
    from .limits import FLOW_GAIN_RATIO

    valve = camp.result("identify/valve")
    if valve is not None and valve.fit_rms_error > FIT_ERROR_WARNING:
        yield Finding(
            "warning",
            "identify/valve",
            f"the Eq. (A3.4) fit misses the measured response by {_pct(valve.fit_rms_error)} "
            f"RMS (more than {FIT_ERROR_WARNING:.0%}): lower --f-max",
        )
    damping = camp.result("identify/damping")
    if damping is not None and not damping.follows_record:
        yield Finding(
            "warning",
            "identify/damping",
            f"the fitted free vibration misses the record by {damping.residual_to_noise:.1f} "
            f"times its noise (more than {RESIDUAL_NOISE_WARNING:g}): check the spring model",
        )
    flow = camp.result("identify/flow")
    if flow is not None and flow.gain_plausible is False:
        yield Finding(
            "warning",
            "identify/flow",
            f"initial flow gain {flow.initial_flow_gain:.4g} in^3/s is "
            f"{flow.initial_flow_gain_ratio:.3g} times the system file's K_v: "
            + FLOW_GAIN_RATIO.text(),
        )


def _comparison_findings(camp: Campaign) -> Iterator[Finding]:
    for c in comparisons(camp):
        if c.relative is not None and abs(c.relative) > COMPARE_TOLERANCE:
            yield Finding(
                "warning",
                c.step,
                f"identified {c.key} {H.fmt(c.identified)} {c.unit} differs from the system "
                f"file's {c.system_key} {H.fmt(c.system_value)} {c.unit} by "
                f"{100 * c.relative:+.1f}% (more than {100 * COMPARE_TOLERANCE:.0f}%): the "
                "design, check and rehearsal steps used the system file's value",
            )


def _displacements(camp: Campaign) -> Iterator[Finding]:
    """Peak displacements of checks and rehearsals beyond yield or half the stroke."""
    limits = []
    if (dy := camp.system_value("structure.yield_displacement")) is not None:
        limits.append(("warning", dy, "the yield displacement", "the structure yields"))
    if (stroke := camp.system_value("actuator.stroke")) is not None:
        limits.append(("error", stroke / 2, "half the actuator stroke", "the piston bottoms out"))
    for step in [*camp.items("check"), *camp.items("rehearse")]:
        r = camp.result(step)
        if r is None:
            continue
        if step.startswith("check/"):
            peaks = [("expected peak displacement", r.peak_displacement)]
            if r.rehearsal is not None:
                peaks.append(("rehearsed peak displacement", r.rehearsal.peak_displacement))
        elif r.expected is not None:
            peaks = [
                ("simulated peak displacement", r.expected.peak_displacement_simulated),
                ("expected peak displacement", r.expected.peak_displacement_expected),
            ]
        else:
            peaks = []
        peaks = [(k, abs(x)) for k, x in peaks if x is not None and math.isfinite(x)]
        if not peaks:
            continue
        what_peak, peak = max(peaks, key=lambda kv: kv[1])
        for level, limit, what, means in limits:
            if peak > limit:
                yield Finding(
                    level,
                    step,
                    f"{what_peak} {peak:.3g} in exceeds {what} {limit:.3g} in of the system "
                    f"file: {means}",
                )


def _stale(camp: Campaign) -> Iterator[Finding]:
    for step in camp.versions:
        for s in camp.stale(step):
            now = "is gone" if s.current == "missing" else "changed"
            yield Finding(
                "warning",
                step,
                f"stale: input {s.path} {now} since {step} ran "
                f"(SHA-256 {s.recorded[:12]} then, {s.current[:12]} now): re-run eft run",
            )


#: The rules, in the order their findings are listed.
RULES: tuple[Callable[[Campaign], Iterator[Finding]], ...] = (
    _checks,
    _failed,
    _stability,
    _rehearsals,
    _damping,
    _fits,
    _comparison_findings,
    _displacements,
    _stale,
)


def findings(camp: Campaign) -> list[Finding]:
    """Every finding of :data:`RULES` on the campaign, worst level first (stable)."""
    out = [f for rule in RULES for f in rule(camp)]
    return sorted(out, key=lambda f: LEVELS.index(f.level))


__all__ = [
    "COMPARE_TOLERANCE",
    "COMPARED",
    "LEVELS",
    "RULES",
    "Campaign",
    "Card",
    "Comparison",
    "Finding",
    "comparisons",
    "findings",
    "read_campaign",
]
