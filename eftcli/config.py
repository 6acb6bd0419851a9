"""The system file: a TOML description of the test system (structure, actuator,
servovalve, hydraulics, controller, compensation), shared by every command.

Units are the thesis's: kip, in, s, ksi, in^3/s, mass in kip*s^2/in.  The servovalve's
rated flow is given in gpm as in product specifications and converted here.

Load with :func:`load_system`; every later step asks the returned
:class:`SystemConfig` for the values it needs with :meth:`SystemConfig.require`,
which raises :class:`~eftcli.errors.MissingKeyError` naming the key and the step.

Defaults and derived values (each documented on its property):

* ``structure.mass`` from ``weight``: m = W / g, g = 386.1 in/s^2.
* ``structure.damping`` from ``damping_ratio``: c = 2 zeta sqrt(k m) (and back).
* ``actuator.compressibility``: K_a = V_t / (4 beta_e) with V_t = area x stroke
  (Section 4.3, the second Eq. 4.7).
* ``servovalve.flow_gain``: K_v = K_v,spec sqrt(P_s / P_rated) from
  ``initial_flow_gain`` (Eq. 3.24, first Eq. 4.7: 616 sqrt(2.65) = 1003 in^3/s).
* ``servovalve.gain``: K_s = 1 / (K_3 x_vmax) (Eq. 3.47) when not given.
* ``servovalve.delay``: T_d = A_v / (K_3 K_vp) (Eq. 4.6) when not given.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

from .constants import G
from .errors import ConfigError, MissingKeyError, quoted
from .fileio import check_input, read_toml, sha256_file
from .limits import (
    DAMPING_UNCERTAINTY,
    DELAY_UNCERTAINTY,
    DISPLACEMENT_DEVIATION,
    FLOW_CURVE_UNCERTAINTY,
    LEAKAGE_SPREAD,
    SUPPLY_PRESSURE_UNCERTAINTY,
    TRACKING_RATIO,
)
from .results import Result, quantity


@dataclass(frozen=True)
class KeySpec:
    """One key of the system file: its unit, meaning and thesis source."""

    unit: str
    meaning: str
    source: str = ""
    default: float | None = None
    allow_zero: bool = True
    #: Largest plausible value in ``unit``; beyond it the value is taken as a unit mistake
    #: (psi for ksi, ms for s, percent for a fraction) and refused.
    maximum: float | None = None
    #: Smallest plausible non-zero value in ``unit`` (default: :data:`UNIT_RANGES`).
    minimum: float | None = None

    def bounds(self) -> tuple[float, float]:
        """``(smallest, largest)`` plausible non-zero value, in ``unit``: the key's own
        ``minimum``/``maximum`` where given, else the range of its unit (:data:`UNIT_RANGES`)."""
        low, high = UNIT_RANGES.get(self.unit, UNIT_RANGES_OTHER)
        return (
            low if self.minimum is None else self.minimum,
            high if self.maximum is None else self.maximum,
        )


#: Physical range ``(smallest non-zero, largest)`` of a system-file value by its unit: far
#: wider than any EFT test system (Table 4.1: a 15.5 kip cart, a 35 kip actuator, a 90 gpm
#: valve at 2.65 ksi), so a value outside is a unit mistake, a typo or a damaged file.  The
#: smallest non-zero value applies to keys that must be positive (a weight above a pound, a
#: pressure above 50 psi); zero stays allowed where the key allows it (no friction, no
#: leakage), and a key that may be zero may also be as small as it likes.  Beyond these
#: ranges the derived quantities would overflow or vanish.
UNIT_RANGES: dict[str, tuple[float, float]] = {
    "kip*s^2/in": (1e-3 / G, 1e5 / G),  # the weight range below, over g
    "kip": (1e-3, 1e5),  # 1 lb to 100,000 kip
    "kip/in": (1e-4, 1e6),
    "kip*s/in": (1e-6, 1e4),
    "-": (1e-3, 100.0),
    "in": (1e-4, 1e3),
    "in^2": (1e-4, 1e4),
    "in^3/ksi": (1e-6, 1e5),
    "in^3/s/ksi": (1e-6, 1e5),
    "in^3/s": (1e-3, 1e6),
    "gpm": (1e-3, 1e5),
    "ksi": (0.05, 1e3),  # 50 psi up
    "1/V": (1e-6, 1e3),
    "s": (1e-6, 10.0),
    "in^3/s/V": (1e-6, 1e5),
    "V/in": (1e-6, 1e5),
    "V/kip": (1e-6, 1e5),
    "V/(in/s)": (1e-6, 1e5),
}
#: Range of a value in a unit not listed in :data:`UNIT_RANGES`.
UNIT_RANGES_OTHER = (1e-9, 1e9)


# Schema: table -> key -> spec.  Order is the order printed by `eft config check`.
SCHEMA: dict[str, dict[str, KeySpec]] = {
    "structure": {
        "mass": KeySpec("kip*s^2/in", "structural mass m", "Eq. 3.38", allow_zero=False),
        "weight": KeySpec("kip", "structural weight W (m = W/g)", "Section 4.4", allow_zero=False),
        "stiffness": KeySpec(
            "kip/in", "initial stiffness k", "Eq. 3.38, Fig. 4.10", allow_zero=False
        ),
        "damping": KeySpec("kip*s/in", "viscous damping coefficient c", "Eq. 3.38"),
        "damping_ratio": KeySpec("-", "viscous damping ratio zeta", "Section 4.4", maximum=1.0),
        "friction": KeySpec("kip", "Coulomb friction F_c", "Eq. 3.38", default=0.0),
        "stiffness_2": KeySpec(
            "kip/in", "second (reduced or post-yield) stiffness", "Sections 4.4, 8"
        ),
        "precompression": KeySpec(
            "in", "spring precompression (nonlinear-elastic cart)", "Section 4.4"
        ),
        "yield_displacement": KeySpec(
            "in", "yield displacement (bilinear hysteretic frame)", "Chapter 8", allow_zero=False
        ),
    },
    "actuator": {
        "area": KeySpec("in^2", "piston area A", "Section 4.3", allow_zero=False),
        "capacity": KeySpec("kip", "load capacity", "Appendix 3", allow_zero=False),
        "stroke": KeySpec(
            "in", "total stroke (for V_t = A x stroke)", "Section 4.3", allow_zero=False
        ),
        "compressibility": KeySpec(
            "in^3/ksi", "compressibility K_a = V_t/(4 beta_e)", "Eq. 3.37, Section 4.3"
        ),
        "leakage": KeySpec("in^3/s/ksi", "proportional leakage C_l", "Eq. 3.37, Eq. 4.8"),
        "constant_leakage": KeySpec(
            "in^3/s", "constant leakage flow", "Section 7.1.1", default=0.0
        ),
    },
    "servovalve": {
        "rated_flow": KeySpec(
            "gpm", "rated flow at the rated pressure drop", "Appendix 3", allow_zero=False
        ),
        "rated_pressure": KeySpec(
            "ksi", "pressure drop of the ratings", "Appendix 3", allow_zero=False, maximum=20.0
        ),
        "initial_flow_gain": KeySpec(
            "in^3/s",
            "specified initial flow gain (per unit opening) at the rated pressure",
            "Section 4.2.4",
            allow_zero=False,
        ),
        "flow_gain": KeySpec(
            "in^3/s",
            "initial no-load flow gain K_v at the supply pressure",
            "Eq. 3.24, Eq. 4.7",
            allow_zero=False,
        ),
        "gain": KeySpec("1/V", "valve gain K_s", "Eq. 3.47, Eq. 4.5", allow_zero=False),
        "delay": KeySpec("s", "response delay T_d", "Eq. 4.6, Section 4.2.3", maximum=0.1),
        "pilot_flow_gain": KeySpec(
            "in^3/s/V", "pilot-stage flow gain K_vp", "Eq. 3.4, Eq. 4.3", allow_zero=False
        ),
        "pilot_time_constant": KeySpec(
            "s", "pilot-stage time constant tau", "Eq. 3.4, Eq. 4.1", maximum=0.1
        ),
        "spool_area": KeySpec("in^2", "main-stage spool area A_v", "Eq. 3.6", allow_zero=False),
        "lvdt_gain": KeySpec(
            "V/in", "spool LVDT sensitivity K_3", "Eq. 3.3, Eq. 4.4", allow_zero=False
        ),
        "max_stroke": KeySpec(
            "in", "maximum spool stroke x_vmax", "Section 3.2.4", allow_zero=False
        ),
    },
    "hydraulics": {
        "supply_pressure": KeySpec(
            "ksi",
            "supply pressure P_s (effective drop across the valve)",
            "Eq. 3.24, Section 7.1.2",
            allow_zero=False,
            maximum=20.0,
        ),
        "bulk_modulus": KeySpec(
            "ksi",
            "effective bulk modulus beta_e",
            "Eq. 3.37",
            default=100.0,
            allow_zero=False,
            maximum=1000.0,
        ),
    },
    "controller": {
        "p_gain": KeySpec("-", "proportional gain G_p", "Eq. 3.1, Section 4.5", allow_zero=False),
        "d_gain": KeySpec(
            "s", "derivative gain G_d", "Eq. 3.1, Section 4.5", default=0.0, maximum=0.05
        ),
        "force_conversion": KeySpec(
            "V/kip", "force conversion factor C_F", "Section 3.2.1", allow_zero=False
        ),
        "displacement_conversion": KeySpec(
            "V/in", "displacement conversion factor", "Table 4.1", allow_zero=False
        ),
    },
    "compensation": {
        "velocity_sensitivity": KeySpec(
            "V/(in/s)", "velocity transducer sensitivity S_v", "Eq. 6.2", allow_zero=False
        ),
        "alpha": KeySpec(
            "-", "phase-lead constant alpha", "Eq. 5.6", default=0.1, allow_zero=False, maximum=0.99
        ),
        "sample_period": KeySpec(
            "s", "DSP sample period T", "Eq. 6.4", default=0.0005, allow_zero=False, maximum=0.01
        ),
        "command_factor": KeySpec(
            "-",
            "factor on the command the DSP passes on (dac_1 = spool*Kfix + cmd*factor)",
            "Appendix 6 (1.02), Section 7.1.1",
            default=1.0,
            allow_zero=False,
            maximum=1.5,
        ),
    },
    # The lab's own interlocks (the limits at which the controller trips the hydraulics).
    "limits": {
        "displacement_interlock": KeySpec(
            "in",
            "actuator displacement interlock (default half the stroke)",
            "eftcli (Appendix 3: match test and equipment capacity)",
            allow_zero=False,
        ),
        "force_interlock": KeySpec(
            "kip",
            "actuator force interlock (default the actuator capacity)",
            "eftcli (Appendix 3: load capacity)",
            allow_zero=False,
        ),
    },
    # Uncertainties the robust rehearsal (eft check --robust) runs the corners of.
    "uncertainty": {
        "flow_curve": KeySpec(
            "-",
            "relative error of the flow curve",
            FLOW_CURVE_UNCERTAINTY.source,
            default=FLOW_CURVE_UNCERTAINTY.value,
            maximum=0.5,
        ),
        "delay": KeySpec(
            "s",
            "error of the compensated servovalve delay",
            DELAY_UNCERTAINTY.source,
            default=DELAY_UNCERTAINTY.value,
            maximum=0.01,
        ),
        "supply_pressure": KeySpec(
            "-",
            "relative swing of the supply pressure (flow with its square root)",
            SUPPLY_PRESSURE_UNCERTAINTY.source,
            default=SUPPLY_PRESSURE_UNCERTAINTY.value,
            maximum=0.5,
        ),
        "damping": KeySpec(
            "-",
            "relative error of the structural damping",
            DAMPING_UNCERTAINTY.source,
            default=DAMPING_UNCERTAINTY.value,
            maximum=0.9,
        ),
        "leakage_min": KeySpec(
            "in^3/s/ksi",
            "smallest proportional leakage (default 4/5.5 of C_l, Eq. 4.8)",
            LEAKAGE_SPREAD.source,
        ),
        "leakage_max": KeySpec(
            "in^3/s/ksi",
            "largest proportional leakage (default 8/5.5 of C_l, Eq. 4.8)",
            LEAKAGE_SPREAD.source,
        ),
    },
    # limits of the verdict of an evaluated test (eft evaluate); defaults: eftcli.limits
    "evaluation": {
        "ratio_fn_min": KeySpec(
            "-",
            "force/command Fourier ratio near f_n, lowest accepted",
            TRACKING_RATIO.source,
            default=TRACKING_RATIO.low,
            maximum=1.0,
        ),
        "ratio_fn_max": KeySpec(
            "-",
            "force/command Fourier ratio near f_n, highest accepted",
            TRACKING_RATIO.source,
            default=TRACKING_RATIO.high,
            maximum=10.0,
        ),
        "displacement_tolerance": KeySpec(
            "-",
            "peak displacement deviation from the expected, fraction",
            DISPLACEMENT_DEVIATION.source,
            default=DISPLACEMENT_DEVIATION.value,
            maximum=1.0,
        ),
    },
}


def _name(text: str) -> str:
    """A table or key name for a message: as it is when short, else quoted and cut."""
    return text if len(text) <= 40 and text.isprintable() else quoted(text, 40)


def _positive_or_zero(table: str, key: str, value: Any, spec: KeySpec, where: str) -> float:
    """A system-file value as a float, after checking it is a finite number in its range."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(
            f"{where}: [{table}] {key} must be a number ({spec.unit}), got {quoted(value, 40)}"
        )
    try:
        v = float(value)
    except OverflowError:  # an integer of hundreds of digits: beyond any range
        v = math.inf if value > 0 else -math.inf
    return check_range(table, key, v, spec, where, shown=value)


def check_range(
    table: str, key: str, v: float, spec: KeySpec, where: str, shown: Any = None, how: str = ""
) -> float:
    """Return ``v`` when it is finite and within ``spec``'s range, else raise.

    Raises
    ------
    ConfigError
        Naming the key, the value (at most 40 characters of it), the unit and the range.
    """
    text = quoted(shown, 40) if isinstance(shown, int) else f"{v:g}"
    low, high = spec.bounds()
    if math.isnan(v) or (math.isinf(v) and not isinstance(shown, int)):
        raise ConfigError(f"{where}: [{table}] {key}{how} must be finite, got {text}")
    if v < 0 or (v == 0 and not spec.allow_zero):
        bound = "non-negative" if spec.allow_zero else "positive"
        raise ConfigError(
            f"{where}: [{table}] {key}{how} must be {bound} ({spec.unit}), got {text}"
        )
    if v > high:
        raise ConfigError(
            f"{where}: [{table}] {key}{how} = {text} is beyond the plausible {high:g} {spec.unit} "
            f"(range {low:g} to {high:g}); the system file takes {spec.unit} "
            "(a value in psi, ms or percent?)"
        )
    if 0 < v < low and not spec.allow_zero:
        raise ConfigError(
            f"{where}: [{table}] {key}{how} = {text} is below the plausible {low:g} {spec.unit} "
            f"(range {low:g} to {high:g})"
        )
    return v


@dataclass(frozen=True)
class SystemConfig:
    """A validated system file.

    ``values`` holds the keys exactly as given (floats in the units of
    :data:`SCHEMA`); the properties below add defaults and derived quantities.
    Use :meth:`require` to get a value a step needs.

    Attributes
    ----------
    values : dict
        ``{table: {key: value}}`` as read from the file (after validation).
    source : str
        Path of the file, or ``"memory"``.
    sha256 : str or None
        SHA-256 of the file's bytes.
    """

    values: dict[str, dict[str, float]]
    source: str = "memory"
    sha256: str | None = None
    _cache: dict[str, float] = field(default_factory=dict, repr=False, compare=False)

    # -- access -------------------------------------------------------------------
    def given(self, dotted: str) -> float | None:
        """The value of ``table.key`` as written in the file, or ``None`` when absent."""
        table, key = dotted.split(".")
        return self.values.get(table, {}).get(key)

    def has(self, dotted: str) -> bool:
        """True when ``table.key`` is given or can be derived from given keys."""
        try:
            self.require(dotted)
        except MissingKeyError:
            return False
        return True

    def require(self, dotted: str, purpose: str = "this step") -> float:
        """Return the value of ``table.key`` (given, defaulted or derived).

        Parameters
        ----------
        dotted : str
            ``"table.key"``, e.g. ``"servovalve.flow_gain"``.
        purpose : str
            What needs it, for the error message (e.g. ``"linear compensation"``).

        Raises
        ------
        MissingKeyError
            Naming the key, the file and ``purpose``, when the key is neither given
            nor derivable.
        """
        table, key = dotted.split(".")
        if table not in SCHEMA or key not in SCHEMA[table]:
            raise ConfigError(f"unknown system-file key [{table}] {key}")
        derive = _DERIVED.get(dotted)
        value = self.given(dotted)
        if value is None and derive is not None:
            value = derive(self, purpose)
            if value is not None:
                # A derived value is held to the same range as a given one.
                check_range(
                    table,
                    key,
                    value,
                    SCHEMA[table][key],
                    self.source,
                    how=f" (derived: {_ALTERNATIVES.get(dotted, 'from other keys').removeprefix('or ')})",
                )
        if value is None:
            value = SCHEMA[table][key].default
        if value is None:
            alternative = _ALTERNATIVES.get(dotted)
            raise MissingKeyError(
                f"{self.source}: [{table}] {key} ({SCHEMA[table][key].unit}, "
                f"{SCHEMA[table][key].meaning}) is required for {purpose}"
                + (f"; give it, {alternative}" if alternative else "")
            )
        return float(value)

    def optional(self, dotted: str) -> float | None:
        """Return ``table.key`` when given or derivable, else ``None`` (for optional model features)."""
        return self.require(dotted) if self.has(dotted) else None

    # -- structure model -------------------------------------------------------------
    @property
    def spring(self) -> str:
        """Structural spring model: ``"linear"``, ``"precompressed"`` (Section 4.4) or ``"hysteretic"`` (Chapter 8)."""
        if self.given("structure.stiffness_2") is None:
            return "linear"
        if self.given("structure.precompression") is not None:
            return "precompressed"
        return "hysteretic"

    def natural_frequency_hz(self) -> float:
        """Undamped natural frequency f_n = sqrt(k/m)/(2 pi), Hz (initial stiffness)."""
        k = self.require("structure.stiffness", "the natural frequency")
        m = self.require("structure.mass", "the natural frequency")
        return math.sqrt(k / m) / (2 * math.pi)

    def summary(self) -> list[tuple[str, float, str, str]]:
        """Every given, defaulted and derivable value as ``(key, value, unit, note)`` rows."""
        rows: list[tuple[str, float, str, str]] = []
        for table, keys in SCHEMA.items():
            for key, spec in keys.items():
                dotted = f"{table}.{key}"
                if self.given(dotted) is not None:
                    note = "given"
                elif self.has(dotted):
                    note = (
                        "derived" if dotted in _DERIVED and self._derivable(dotted) else "default"
                    )
                else:
                    continue
                rows.append((dotted, self.require(dotted), spec.unit, note))
        return rows

    def _derivable(self, dotted: str) -> bool:
        try:
            return _DERIVED[dotted](self, "") is not None
        except MissingKeyError:
            return False

    def record(self) -> SystemRecord:
        """The file's values as the campaign records them (step ``system``)."""
        rows = self.summary()
        fn = (
            self.natural_frequency_hz()
            if self.has("structure.stiffness") and self.has("structure.mass")
            else None
        )
        return SystemRecord(
            values={key: value for key, value, _, _ in rows},
            derived=tuple(key for key, _, _, how in rows if how != "given"),
            spring=self.spring,
            natural_frequency_hz=fn,
        )


@dataclass(frozen=True, kw_only=True)
class SystemRecord(Result):
    """The system file as the campaign records it: every given, defaulted and derived value.

    Recorded under its dotted key (``"structure.mass"``) with the unit of :data:`SCHEMA`,
    then ``spring``, ``natural_frequency_hz`` and ``derived_keys`` (the keys not written in
    the file).

    Attributes
    ----------
    values : dict
        ``{"table.key": value}`` in the units of :data:`SCHEMA`.
    derived : tuple of str
        The keys of ``values`` that are derived or defaulted, not given.
    """

    values: dict[str, float] = quantity("", "", "every value by dotted key (units of SCHEMA)")
    derived: tuple[str, ...] = quantity("", "", "keys derived or defaulted, not given")
    spring: str = quantity("", "Section 4.4, Chapter 8", "spring model of the structure")
    natural_frequency_hz: float | None = quantity(
        "Hz", "Eq. 3.38", "undamped natural frequency sqrt(k/m) / (2 pi)"
    )

    def to_dict(self) -> dict[str, Any]:
        """The values by dotted key, then the spring model, f_n and the derived keys."""
        return {
            **self.values,
            "spring": self.spring,
            "natural_frequency_hz": self.natural_frequency_hz,
            "derived_keys": [*self.derived, "spring", "natural_frequency_hz"],
        }

    def record_units(self) -> dict[str, str]:
        units = {}
        for dotted in self.values:
            table, key = dotted.split(".")
            units[dotted] = SCHEMA[table][key].unit
        return {**units, "natural_frequency_hz": "Hz"}

    @classmethod
    def from_dict(cls, data: Any, tables: Any = None) -> SystemRecord:
        values = {k: float(v) for k, v in data.items() if "." in k and isinstance(v, int | float)}
        derived = tuple(k for k in data.get("derived_keys", ()) if k in values)
        fn = data.get("natural_frequency_hz")
        return cls(
            values=values,
            derived=derived,
            spring=str(data.get("spring", "")),
            natural_frequency_hz=None if fn is None else float(fn),
        )


# -- derived quantities ------------------------------------------------------------------
def _mass(cfg: SystemConfig, purpose: str) -> float | None:
    w = cfg.given("structure.weight")
    return None if w is None else w / G  # m = W/g, kip*s^2/in


def _weight(cfg: SystemConfig, purpose: str) -> float | None:
    m = cfg.given("structure.mass")
    return None if m is None else m * G


def _damping(cfg: SystemConfig, purpose: str) -> float | None:
    zeta = cfg.given("structure.damping_ratio")
    if zeta is None:
        return None
    k = cfg.require("structure.stiffness", purpose or "damping from damping_ratio")
    m = cfg.require("structure.mass", purpose or "damping from damping_ratio")
    return 2.0 * zeta * math.sqrt(k * m)  # c = 2 zeta sqrt(k m)


def _damping_ratio(cfg: SystemConfig, purpose: str) -> float | None:
    c = cfg.given("structure.damping")
    if c is None:
        return None
    k = cfg.require("structure.stiffness", purpose or "damping_ratio from damping")
    m = cfg.require("structure.mass", purpose or "damping_ratio from damping")
    return c / (2.0 * math.sqrt(k * m))


def _compressibility(cfg: SystemConfig, purpose: str) -> float | None:
    a, s = cfg.given("actuator.area"), cfg.given("actuator.stroke")
    if a is None or s is None:
        return None
    beta = cfg.require("hydraulics.bulk_modulus", purpose)
    return a * s / (4.0 * beta)  # K_a = V_t / (4 beta_e), V_t = A x stroke (Section 4.3)


def _flow_gain(cfg: SystemConfig, purpose: str) -> float | None:
    kv0 = cfg.given("servovalve.initial_flow_gain")
    if kv0 is None:
        return None
    ps = cfg.require("hydraulics.supply_pressure", purpose or "flow_gain from initial_flow_gain")
    pr = cfg.require("servovalve.rated_pressure", purpose or "flow_gain from initial_flow_gain")
    return kv0 * math.sqrt(ps / pr)  # K_v proportional to sqrt(P_s), Eq. 3.24 / 4.7


def _valve_gain(cfg: SystemConfig, purpose: str) -> float | None:
    k3, xv = cfg.given("servovalve.lvdt_gain"), cfg.given("servovalve.max_stroke")
    if k3 is None or xv is None:
        return None
    return 1.0 / (k3 * xv)  # K_s = 1/(K_3 x_vmax), Eq. 3.47


def _delay(cfg: SystemConfig, purpose: str) -> float | None:
    av, k3, kvp = (
        cfg.given(f"servovalve.{k}") for k in ("spool_area", "lvdt_gain", "pilot_flow_gain")
    )
    if av is None or k3 is None or kvp is None:
        return None
    return av / (k3 * kvp)  # T_d = 2 zeta/omega_n = A_v/(K_3 K_vp), Eq. 4.6


def _displacement_interlock(cfg: SystemConfig, purpose: str) -> float | None:
    stroke = cfg.given("actuator.stroke")
    return None if stroke is None else stroke / 2.0  # piston centred: +-stroke/2 of travel


def _force_interlock(cfg: SystemConfig, purpose: str) -> float | None:
    cap = cfg.given("actuator.capacity")
    if cap is not None:
        return cap
    a, ps = cfg.given("actuator.area"), cfg.given("hydraulics.supply_pressure")
    return None if a is None or ps is None else a * ps  # P_s A (Appendix 3)


def _leakage_bound(factor: float):
    def derive(cfg: SystemConfig, purpose: str) -> float | None:
        cl = cfg.given("actuator.leakage")
        return None if cl is None else factor * cl

    return derive


_DERIVED = {
    "structure.mass": _mass,
    "structure.weight": _weight,
    "structure.damping": _damping,
    "structure.damping_ratio": _damping_ratio,
    "actuator.compressibility": _compressibility,
    "servovalve.flow_gain": _flow_gain,
    "servovalve.gain": _valve_gain,
    "servovalve.delay": _delay,
    "limits.displacement_interlock": _displacement_interlock,
    "limits.force_interlock": _force_interlock,
    "uncertainty.leakage_min": _leakage_bound(LEAKAGE_SPREAD.low),
    "uncertainty.leakage_max": _leakage_bound(LEAKAGE_SPREAD.high),
}

# What else a missing key can be derived from (for the error message).
_ALTERNATIVES = {
    "structure.mass": "or [structure] weight (kip)",
    "structure.weight": "or [structure] mass (kip*s^2/in)",
    "structure.damping": "or [structure] damping_ratio",
    "structure.damping_ratio": "or [structure] damping (kip*s/in)",
    "actuator.compressibility": "or [actuator] area and stroke (K_a = A stroke / (4 beta_e))",
    "servovalve.flow_gain": "or [servovalve] initial_flow_gain with rated_pressure and [hydraulics] supply_pressure",
    "servovalve.gain": "or [servovalve] lvdt_gain and max_stroke (K_s = 1/(K_3 x_vmax))",
    "servovalve.delay": "or [servovalve] spool_area, lvdt_gain and pilot_flow_gain (Eq. 4.6)",
    "limits.displacement_interlock": "or [actuator] stroke (half of it)",
    "limits.force_interlock": "or [actuator] capacity",
    "uncertainty.leakage_min": "or [actuator] leakage",
    "uncertainty.leakage_max": "or [actuator] leakage",
}


def structural_mass(
    cfg: SystemConfig | None = None,
    *,
    weight: float | None = None,
    mass: float | None = None,
    purpose: str = "this step",
) -> float:
    """The structural mass m, kip*s^2/in, from what a command was given.

    A weight W (kip) gives m = W / g (g = 386.1 in/s^2, Eq. 3.38); a mass is taken as it
    is; otherwise the system file's ``[structure] mass`` (or weight).  A weight or mass
    given beside the system file takes precedence over it.

    Raises
    ------
    OptionError
        Both a weight and a mass, a non-positive value, or nothing to take the mass from.
    MissingKeyError
        The system file has neither mass nor weight.
    """
    from .errors import OptionError

    if weight is not None and mass is not None:
        raise OptionError("give --weight (kip) or --mass (kip*s^2/in), not both")
    for option, value, unit in (("--weight", weight, "kip"), ("--mass", mass, "kip*s^2/in")):
        if value is not None and not (value > 0 and math.isfinite(value)):
            raise OptionError(f"{option} must be positive ({unit}), got {value:g}")
    if weight is not None:
        return weight / G  # m = W/g
    if mass is not None:
        return float(mass)
    if cfg is None:
        raise OptionError(
            "give the structural weight --weight (kip), the mass --mass (kip*s^2/in) or a "
            "--config with [structure] mass or weight"
        )
    return cfg.require("structure.mass", purpose)


def consistency(cfg: SystemConfig) -> list[str]:
    """Warnings about given values that disagree with what other given values imply.

    The valve gain K_s given beside the LVDT gain and stroke is compared with
    1/(K_3 x_vmax) (Eq. 3.47); a difference above 5 % is reported (the simulator uses the
    inner-loop model, the compensation uses K_s).
    """
    out: list[str] = []
    ks, k3, xv = (cfg.given(f"servovalve.{k}") for k in ("gain", "lvdt_gain", "max_stroke"))
    if ks is not None and k3 is not None and xv is not None:
        implied = 1.0 / (k3 * xv)
        if abs(ks - implied) > 0.05 * implied:
            out.append(
                f"[servovalve] gain = {ks:g} 1/V but lvdt_gain and max_stroke imply "
                f"1/(K_3 x_vmax) = {implied:.4g} 1/V (Eq. 3.47)"
            )
    return out


# Keys that may not both be given (the second would be derived from the first).
_EXCLUSIVE = [
    ("structure.mass", "structure.weight"),
    ("structure.damping", "structure.damping_ratio"),
    ("structure.precompression", "structure.yield_displacement"),
]


def from_dict(
    data: dict[str, Any], source: str = "memory", sha256: str | None = None
) -> SystemConfig:
    """Validate a parsed system file and return a :class:`SystemConfig`.

    Raises
    ------
    ConfigError
        For an unknown table or key, a non-numeric, negative or non-finite value,
        or two keys that exclude each other (each message names the key).
    """
    values: dict[str, dict[str, float]] = {}
    for table, content in data.items():
        if table not in SCHEMA:
            raise ConfigError(
                f"{source}: unknown table [{_name(table)}]; tables: {', '.join(SCHEMA)}"
            )
        if not isinstance(content, dict):
            raise ConfigError(f"{source}: [{table}] must be a table")
        values[table] = {}
        for key, value in content.items():
            if key not in SCHEMA[table]:
                raise ConfigError(
                    f"{source}: unknown key [{table}] {_name(key)}; "
                    f"keys: {', '.join(SCHEMA[table])}"
                )
            values[table][key] = _positive_or_zero(table, key, value, SCHEMA[table][key], source)
    cfg = SystemConfig(values, source, sha256)
    for a, b in _EXCLUSIVE:
        if cfg.given(a) is not None and cfg.given(b) is not None:
            raise ConfigError(
                f"{source}: give either [{a.split('.')[0]}] {a.split('.')[1]} or {b.split('.')[1]}, not both"
            )
    if (
        cfg.given("structure.stiffness_2") is not None
        and cfg.spring == "hysteretic"
        and cfg.given("structure.yield_displacement") is None
    ):
        raise ConfigError(
            f"{source}: [structure] stiffness_2 needs precompression (nonlinear-elastic cart) "
            "or yield_displacement (bilinear hysteretic frame)"
        )
    for k in ("precompression", "yield_displacement"):
        if cfg.given(f"structure.{k}") is not None and cfg.given("structure.stiffness_2") is None:
            raise ConfigError(f"{source}: [structure] {k} needs stiffness_2")
    return cfg


def load_system(path: str | os.PathLike[str]) -> SystemConfig:
    """Read and validate a system file.

    Parameters
    ----------
    path : path-like
        TOML file with the tables of :data:`SCHEMA`.

    Returns
    -------
    SystemConfig

    Raises
    ------
    InputFileError
        If the file is missing or unreadable.
    ConfigError
        If the TOML is malformed (with line and column) or a value is invalid.
    """
    p = check_input(path)
    return from_dict(read_toml(p), str(p), sha256_file(p))


#: Keys each later step needs, for `eft config check` (step -> keys).
STEP_REQUIREMENTS: dict[str, tuple[str, ...]] = {
    "make-command": ("structure.mass",),
    "design gain": (
        "structure.mass",
        "structure.stiffness",
        "structure.damping",
        "actuator.area",
        "actuator.compressibility",
        "actuator.leakage",
        "servovalve.flow_gain",
        "servovalve.pilot_flow_gain",
        "servovalve.pilot_time_constant",
        "servovalve.spool_area",
        "servovalve.lvdt_gain",
        "servovalve.max_stroke",
        "controller.force_conversion",
    ),
    "design flow-test": (
        "actuator.area",
        "servovalve.flow_gain",
        "servovalve.gain",
        "controller.displacement_conversion",
    ),
    "design compensation": (
        "actuator.area",
        "actuator.leakage",
        "servovalve.flow_gain",
        "servovalve.gain",
        "servovalve.delay",
        "controller.p_gain",
        "controller.force_conversion",
        "compensation.velocity_sensitivity",
    ),
    # eft check: the capacity check, the stability of the loop as run and the rehearsal
    "check": (
        "structure.mass",
        "structure.stiffness",
        "structure.damping",
        "structure.friction",
        "servovalve.flow_gain",
        "actuator.area",
        "actuator.capacity",
        "actuator.compressibility",
        "actuator.leakage",
        "servovalve.rated_flow",
        "servovalve.rated_pressure",
        "servovalve.gain",
        "servovalve.delay",
        "servovalve.pilot_flow_gain",
        "servovalve.pilot_time_constant",
        "servovalve.spool_area",
        "servovalve.lvdt_gain",
        "servovalve.max_stroke",
        "hydraulics.supply_pressure",
        "controller.p_gain",
        "controller.force_conversion",
        "compensation.velocity_sensitivity",
    ),
    "simulate": (
        "structure.mass",
        "structure.stiffness",
        "structure.damping",
        "actuator.area",
        "actuator.compressibility",
        "actuator.leakage",
        "servovalve.flow_gain",
        "servovalve.pilot_flow_gain",
        "servovalve.pilot_time_constant",
        "servovalve.spool_area",
        "servovalve.lvdt_gain",
        "servovalve.max_stroke",
        "hydraulics.supply_pressure",
        "controller.p_gain",
        "controller.force_conversion",
    ),
}


def readiness(cfg: SystemConfig) -> dict[str, list[str]]:
    """For each later step, the keys it needs that are missing (empty list: ready)."""
    return {step: [k for k in keys if not cfg.has(k)] for step, keys in STEP_REQUIREMENTS.items()}


__all__ = [
    "SCHEMA",
    "STEP_REQUIREMENTS",
    "KeySpec",
    "SystemConfig",
    "SystemRecord",
    "from_dict",
    "load_system",
    "readiness",
    "structural_mass",
]
