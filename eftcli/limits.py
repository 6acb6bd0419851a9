"""Every limit of the EFT procedure, defined once with its thesis source.

A :class:`Limit` holds the number, its unit, where it comes from and the rule it expresses;
the capacity check, the simulator, the flow-test plan, the report and the rule texts the
commands print all read it from here (``limits.MAX_SPOOL_OPENING.value``), so that a limit
is never written twice.  Limits a lab sets for its own equipment (interlocks, transducer
ranges) belong in the system file, not here: these are the procedure's own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Limit:
    """One limit of the procedure.

    Attributes
    ----------
    value : float
        The number, in ``unit``.
    unit : str
        Its unit ("-" for a fraction or ratio).
    source : str
        Where it comes from (thesis section or equation, or "eftcli" for the tool's own).
    rule : str
        The rule in words, as the check and the report state it.
    """

    value: float
    unit: str
    source: str
    rule: str

    def text(self) -> str:
        """The rule with its number and source, e.g. for a warning or a report row."""
        unit = "" if self.unit == "-" else f" {self.unit}"
        return f"{self.rule} ({self.value:g}{unit}, {self.source})"


#: Peak effective force as a fraction of the actuator's load capacity.
FORCE_FRACTION = Limit(
    0.5, "-", "Appendix 3", "peak effective force at most half the actuator capacity"
)
#: Peak structural velocity as a fraction of the servovalve's flow capacity over the piston area.
VELOCITY_FRACTION = Limit(
    0.8, "-", "Appendix 3", "peak velocity at most 80% of the flow capacity over the piston area"
)
#: Largest spool opening a test may require.
MAX_SPOOL_OPENING = Limit(0.6, "-", "Appendix 3", "required spool opening at most 60%")
#: The +-10 V range of the controller's electrical signals and of the DSP's converters
#: (Fig. 3.3; ``IO_MAX`` of Appendix 6).
SIGNAL_RANGE = Limit(10.0, "V", "Fig. 3.3, Appendix 6 IO_MAX", "signals within +-10 V")
#: Smallest structural damping ratio for which EFT is recommended.
MIN_DAMPING_RATIO = Limit(
    0.02, "-", "Section 8.5.2", "structural damping ratio at least 2% (or the loop may go unstable)"
)
#: Largest |force| at the first and last sample of a command (1 lbf: a sixth of the cart's
#: 6 lb friction, Section 4.4, and about one count of a 16-bit +-10 V converter at
#: C_F = 0.25 V/kip).  Beyond it the first sample is a step the actuator must follow at
#: once, or the last leaves one when the signal generator returns to 0 V.
MAX_END_FORCE = Limit(
    0.001,
    "kip",
    "eftcli (Section 6.1.2 plays the file sample by sample)",
    "a command starts and ends at zero force",
)
#: Time the DSP averages its inputs to find their offsets before it outputs anything
#: (``ii > 10/DT`` in Appendix 6; Section 6.4).
OFFSET_AVERAGING_TIME = Limit(
    10.0, "s", "Section 6.4, Appendix 6", "the DSP averages its input offsets before it compensates"
)

#: Fewest cycles of motion a free-vibration fit accepts: an exponential (viscous) and a
#: linear (Coulomb) decay envelope - the two the fit separates (Section 2.1, Eq. 3.38) -
#: agree on any two peaks, so they can only be told apart over several cycles.
MIN_FREE_VIBRATION_CYCLES = Limit(
    3.0,
    "cycles",
    "eftcli (Section 4.4, Fig. 4.11: viscous damping and friction from the decay)",
    "a free-vibration fit needs at least 3 cycles of motion",
)


# -- what a reader accepts ---------------------------------------------------------------
# Every number a reader parses is finite and within the physical range of what it is; the
# ranges are generous (a wrong unit or a damaged file is far outside them), and beyond them
# the arithmetic of the procedure would overflow or lose its meaning.


@dataclass(frozen=True)
class Range:
    """The range of a number a reader accepts (inclusive bounds).

    Attributes
    ----------
    low, high : float
        Bounds, in ``unit``.
    unit : str
        Unit ("-" for a ratio).
    what : str
        What the number is, for the message (e.g. "time step").
    source : str
        Why the bounds are what they are.
    """

    low: float
    high: float
    unit: str
    what: str
    source: str

    def contains(self, value: float) -> bool:
        """True when ``value`` is a finite number within the bounds (a huge integer is not)."""
        try:
            v = float(value)
        except (OverflowError, TypeError, ValueError):
            return False
        return math.isfinite(v) and self.low <= v <= self.high

    def text(self) -> str:
        """E.g. ``"time step from 1e-05 to 1 s"``."""
        unit = "" if self.unit == "-" else f" {self.unit}"
        return f"{self.what} from {self.low:g} to {self.high:g}{unit}"

    def check(self, value: float, where: str, error: type[Exception]) -> float:
        """Return ``value`` as a float, or raise ``error`` naming ``where`` and the range."""
        if not self.contains(value):
            from .errors import quoted

            shown = f"{value:g}" if isinstance(value, float) else quoted(value, 40)
            raise error(f"{where}: {self.what} {shown} is outside {self.text()}")
        return float(value)


#: Time step of a lab run or a command file.
TIME_STEP = Range(
    1e-5,
    1.0,
    "s",
    "time step",
    "eftcli: 100 kHz to 1 Hz (the thesis samples at 200 Hz to 2 kHz; commands at 2 ms, Section 6.1.2)",
)
#: Most samples of a lab run (per channel) or points of a command file.
MAX_SAMPLES = Limit(
    20_000_000,
    "samples",
    "eftcli (160 MB per channel; 11 h at the 2 ms of Section 6.1.2)",
    "a lab run or command holds at most 2e7 samples",
)
#: Largest |time| of a lab run's time column (absolute time stamps of a data logger fit).
MAX_TIME = Limit(1e10, "s", "eftcli (about 300 years)", "times within +-1e10 s")
#: Most points of a flow table (the thesis's have 21; the DSP holds them in arrays).
MAX_FLOW_TABLE_POINTS = Limit(
    1001,
    "points",
    "eftcli (Table A3.1 has 21; Appendix 6 MAXPTS)",
    "a flow table has at most 1001 points",
)
#: Largest |value| of a measured channel, by the project unit it is in: a thousand times
#: what any EFT lab measures, so a value beyond it is a unit mistake or a damaged file.
MAX_MAGNITUDE: dict[str, float] = {
    "in": 1e3,
    "in/s": 1e4,
    "in/s^2": 1e6,
    "kip": 1e5,
    "fraction": 10.0,
    "V": 1e3,
    "ksi": 1e3,
    "in^3/s": 1e6,
}
#: Largest |value| of a channel in any other unit (beyond it squares and sums overflow).
MAX_MAGNITUDE_OTHER = 1e12


def max_magnitude(unit: str) -> float:
    """Largest |value| a reader accepts for a channel in ``unit`` (:data:`MAX_MAGNITUDE`)."""
    return MAX_MAGNITUDE.get(unit, MAX_MAGNITUDE_OTHER)


__all__ = [
    "FORCE_FRACTION",
    "MAX_END_FORCE",
    "MAX_FLOW_TABLE_POINTS",
    "MAX_MAGNITUDE",
    "MAX_MAGNITUDE_OTHER",
    "MAX_SAMPLES",
    "MAX_TIME",
    "MIN_FREE_VIBRATION_CYCLES",
    "TIME_STEP",
    "Range",
    "max_magnitude",
    "MAX_SPOOL_OPENING",
    "MIN_DAMPING_RATIO",
    "OFFSET_AVERAGING_TIME",
    "SIGNAL_RANGE",
    "VELOCITY_FRACTION",
    "Limit",
]
