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


@dataclass(frozen=True)
class Window:
    """A range a value is expected in (both ends included).

    Attributes
    ----------
    low, high : float
        The ends, in ``unit``.
    unit : str
        Unit of both ends ("-" for a ratio).
    source : str
        Where it comes from.
    rule : str
        The rule in words.
    """

    low: float
    high: float
    unit: str
    source: str
    rule: str

    def contains(self, x: float) -> bool:
        """True when ``low <= x <= high``."""
        return self.low <= x <= self.high

    def text(self) -> str:
        """The rule with its ends and source."""
        unit = "" if self.unit == "-" else f" {self.unit}"
        return f"{self.rule} ({self.low:g}-{self.high:g}{unit}, {self.source})"

    def check(self, value: float, where: str, error: type[Exception]) -> float:
        """Return ``value`` as a float when it is a finite number within the window, else
        raise ``error`` naming ``where``, the value (40 characters at most) and the ends."""
        try:
            v = float(value)
        except (OverflowError, TypeError, ValueError):
            v = math.nan
        if not (math.isfinite(v) and self.contains(v)):
            from .errors import quoted

            shown = f"{value:g}" if isinstance(value, float) else quoted(value, 40)
            unit = "" if self.unit == "-" else f" {self.unit}"
            raise error(
                f"{where}: {shown}{unit} is outside {self.low:g} to {self.high:g}{unit} "
                f"({self.rule})"
            )
        return v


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

#: A flow table's initial slope against the system file's K_v (``servovalve.flow_gain``):
#: outside it the table is in other units (gpm is 3.85x smaller) or scaled, and the
#: compensation built on it would be off by that factor (``eft identify flow`` warns,
#: ``eft check --flow``, ``eft simulate --flow`` and ``eft export header`` refuse it).
FLOW_GAIN_RATIO = Window(
    0.7,
    1.3,
    "-",
    "eftcli (Section 4.2.4: K_v from the specification, Eq. 4.7)",
    "a flow table's initial slope within 0.7-1.3 times the system file's K_v",
)
#: The servo-system's proportional leakage as the thesis estimates it for its actuator
#: (Eq. 4.8: 4.2 in^3/s/ksi from the valve's null flow, "significant uncertainties").
LEAKAGE_RANGE = Window(
    4.0,
    8.0,
    "in^3/s/ksi",
    "Eq. 4.8, Section 4.3",
    "proportional leakage of a servo-system without an added leakage passage",
)
#: Largest D gain the thesis's practice supports: "a few tenths of a millisecond such as
#: 0.2 ms" (Section 5.4.1); a larger one amplifies noise (Section 4.5).
PLAUSIBLE_D_GAIN = Limit(
    0.0005, "s", "Sections 4.5, 5.4.1", "controller D gain of a few tenths of a millisecond"
)
#: Frequency band the compensation is designed for: the second-order valve model fits
#: 0-20 Hz best (Appendix 3, Fig. A3.1) and the delay of the first-order inverse holds over
#: the 0-10 Hz of interest (Section 5.4.1); beyond 20 Hz the force is dominated by the
#: lightly damped servovalve mode (Section 5.4.2, Fig. 5.12).
COMPENSATION_BAND = Limit(
    20.0, "Hz", "Appendix 3, Sections 5.4.1-5.4.2", "command content within 0-20 Hz"
)
#: Largest share of a command's energy above :data:`COMPENSATION_BAND` (about 14% of its
#: RMS).  Earthquake records put well under 1% there (El Centro 1940: 0.09%; Section 4.6:
#: their content above 10 Hz is small); a 20 Hz square wave puts 19%.
MAX_ENERGY_ABOVE_BAND = Limit(
    0.02, "-", "eftcli", "at most 2% of the command's energy above the compensation band"
)
#: Uncertainties of the robust rehearsal (``eft check --robust``), each a default of the
#: system file's ``[uncertainty]`` table.
FLOW_CURVE_UNCERTAINTY = Limit(
    0.02,
    "-",
    "Section 5.6.2, Fig. 5.21",
    "the flow curve may be off by 2% (1% over-compensation already shows spikes)",
)
DELAY_UNCERTAINTY = Limit(
    0.001,
    "s",
    "Sections 5.6.3, 6.6.3",
    "the servovalve delay may differ from the compensated one by 1 ms (Fig. 6.40 tests 5 +-2 ms)",
)
SUPPLY_PRESSURE_UNCERTAINTY = Limit(
    0.08,
    "-",
    "Section 7.1.2",
    "the supply pressure swings 8% about its average (2860 psi at rest, 2650 psi used); "
    "the flow with its square root",
)
DAMPING_UNCERTAINTY = Limit(
    0.10,
    "-",
    "Section 8.3",
    "the structural damping may differ by 10% (9.2% in the shake-table study, 8.2% in EFT)",
)
#: Relative spread of the leakage about the system file's C_l in the robust rehearsal when
#: the system file states no range: Eq. 4.8's 4-8 about the 5.5 the thesis used.
LEAKAGE_SPREAD = Window(
    4.0 / 5.5,
    8.0 / 5.5,
    "-",
    "Eq. 4.8, Section 4.5",
    "leakage between 0.73 and 1.45 times the system file's C_l (4-8 about 5.5)",
)
#: Initial load-pressure disturbance of the rehearsed start-up, as a force: an unstable loop
#: grows from it, a stable one lets it decay (the real loop starts from noise and switch-on
#: transients; Section 6.6.3 saw a 1-kip, 64-Hz oscillation start "by some random input").
#: Coulomb friction holds oscillations much smaller than itself, so the rehearsal starts
#: from ten times the structure's friction when that is larger
#: (:func:`eftcli.simulate.startup_disturbance`).
STARTUP_DISTURBANCE = Limit(
    0.05, "kip", "eftcli", "the rehearsed start-up begins from a 50 lbf force disturbance"
)
#: Growth of the force oscillation over the rehearsed start-up (last second against the
#: disturbance): above 1 the uncompensated loop is unstable.
MAX_STARTUP_GROWTH = Limit(
    1.0, "-", "Appendix 6 (10 s with no compensation)", "no growing oscillation during start-up"
)
#: make-command refuses (unless ``--allow-unusual``) a scale factor beyond this.
MAX_SCALE = Limit(100.0, "-", "eftcli", "a record scaled by at most 100")
#: make-command refuses (unless ``--allow-unusual``) a PGA target beyond this.
MAX_PGA = Limit(2.0, "g", "eftcli", "a peak ground acceleration of at most 2 g")
#: make-command refuses (unless ``--allow-unusual``) a structural weight beyond this: a
#: weight given in lb reads 1000 times too large (the thesis's structures weigh 10-15.5 kip).
MAX_WEIGHT = Limit(
    1000.0, "kip", "eftcli (Sections 4.4, 8.1)", "a structural weight of at most 1000 kip"
)
#: make-command warns when the command's peak falls short of the record's strongest sample
#: by more than this fraction: a peak between the output samples (a record step that the
#: output step does not divide) or inside a taper window.
MAX_PEAK_SHORTFALL = Limit(
    0.001, "-", "eftcli", "the command's peak within 0.1% of the record's strongest sample"
)

#: make-command warns about a command longer than this (a record step given 10 times too
#: large, or the wrong segment): strong motion lasts seconds to a few minutes.
MAX_COMMAND_DURATION = Limit(
    300.0, "s", "eftcli", "a command of at most 300 s (longer than any strong motion)"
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

#: Time step of a lab run or a command file.
TIME_STEP = Window(
    1e-5,
    1.0,
    "s",
    "eftcli: 100 kHz to 1 Hz (the thesis samples at 200 Hz to 2 kHz; commands at 2 ms, Section 6.1.2)",
    "the time step of a lab run or command file",
)
#: Most samples of a lab run (per channel) or points of a command file.
MAX_SAMPLES = Limit(
    20_000_000,
    "samples",
    "eftcli (160 MB per channel; 11 h at the 2 ms of Section 6.1.2)",
    "a lab run or command holds at most 2e7 samples",
)
#: Largest |force| a command file holds (read or written).  Wider than a measured force
#: (:data:`MAX_MAGNITUDE`): ``eft make-command --allow-unusual`` writes what it is asked,
#: and ``eft check`` then fails it on capacity; beyond this it is a runaway scale or damage.
MAX_COMMAND_FORCE = Limit(
    1e9, "kip", "eftcli", "a command's forces within +-1e9 kip (a damaged file, or a runaway scale)"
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
#: Closest two spool points of a flow table may be (Table A3.1's are 0.1 apart); closer,
#: the table's slope - the flow gain the compensation divides by - loses its meaning.
MIN_SPOOL_SPACING = Limit(
    0.001,
    "-",
    "eftcli (Table A3.1: points 0.1 apart)",
    "flow-table spool points at least 0.001 apart",
)
#: Smallest flow step between neighbouring points of a strictly increasing flow table (the
#: inverse of Section 5.5.2 divides by it).
MIN_FLOW_STEP = Limit(
    0.001, "in^3/s", "eftcli (Section 5.5.2)", "flow-table flows at least 0.001 in^3/s apart"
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


# -- after the test: the evaluation and the shakedown diagnosis (eftcli.posttest) --------
#: Force/command Fourier amplitude ratio near f_n that an evaluated test must reach, and
#: must not exceed (defaults of the system file's ``[evaluation]`` table).
TRACKING_RATIO = Window(
    0.9,
    1.1,
    "-",
    "eftcli (Figs. 6.22-6.25: no obvious drop of the force near f_n; Fig. 5.21: no spike)",
    "force/command Fourier ratio near f_n within 0.9-1.1",
)
#: Largest deviation of the measured peak displacement from the expected one.
DISPLACEMENT_DEVIATION = Limit(
    0.1,
    "-",
    "eftcli (Section 6.4: the expected peaks are reached)",
    "peak displacement within 10% of the expected",
)
#: A flow curve off the valve's real flow by more than this is reported (Section 5.6.2:
#: 1% over-compensation already spikes, 2% under-compensation drops the force at f_n).
FLOW_SCALE_TOLERANCE = Limit(
    0.01, "-", "Section 5.6.2, Fig. 5.21", "flow curve within 1% of the valve's real flow"
)
#: A compensated delay off the valve's real delay by more than this is reported
#: (Sections 5.6.3, 6.6.3 compare 3, 5 and 7 ms).
DELAY_TOLERANCE = Limit(
    0.001, "s", "Sections 5.6.3, 6.6.3, Fig. 6.40", "compensated delay within 1 ms of the valve's"
)
#: A force deficit across the band beyond this (as the command factor that offsets it,
#: the x1.02 of Appendix 6) is reported as a constant leakage (Section 7.1.1).
COMMAND_FACTOR_TOLERANCE = Limit(
    0.01,
    "-",
    "Appendix 3, Section 7.1.1",
    "force within 1% of the model's across the band (command factor at most 1.01)",
)
#: A spectral line of force minus command in the servovalve-mode band that stands this far
#: above the spectrum's median is "a high-frequency vibration" (Sections 5.6.1, 6.6.3).
HF_LINE_PROMINENCE = Limit(
    30.0,
    "-",
    "eftcli (Sections 5.6.1, 6.6.3)",
    "a high-frequency line stands 30x (15 dB) above the force spectrum in its band",
)
#: A line this prominent and this strong is a sustained vibration whatever the model says
#: (Fig. 6.41: 1 kip at 64 Hz after the command ended).
SUSTAINED_LINE_PROMINENCE = Limit(
    1000.0,
    "-",
    "eftcli (Section 6.6.3, Fig. 6.41)",
    "a sustained line stands 1000x above the spectrum",
)
SUSTAINED_LINE_RMS = Limit(
    0.05,
    "-",
    "eftcli (Section 6.6.3, Fig. 6.41)",
    "a sustained high-frequency vibration of 5% of the peak command",
)
#: The P gain proposed when it is too high: this fraction of the maximum stable P gain of
#: the uncompensated model with the D gain (Section 5.6.1: below that maximum the
#: compensated system is stable too).
P_GAIN_MARGIN = Limit(
    0.95,
    "-",
    "Section 5.6.1",
    "P gain at most 95% of the maximum stable gain of the uncompensated system",
)

__all__ = [
    "MAX_COMMAND_FORCE",
    "MAX_FLOW_TABLE_POINTS",
    "MAX_MAGNITUDE",
    "MAX_MAGNITUDE_OTHER",
    "MAX_SAMPLES",
    "MAX_TIME",
    "MIN_FLOW_STEP",
    "MIN_FREE_VIBRATION_CYCLES",
    "MIN_SPOOL_SPACING",
    "TIME_STEP",
    "max_magnitude",
    "COMMAND_FACTOR_TOLERANCE",
    "DELAY_TOLERANCE",
    "DISPLACEMENT_DEVIATION",
    "FLOW_SCALE_TOLERANCE",
    "HF_LINE_PROMINENCE",
    "P_GAIN_MARGIN",
    "SUSTAINED_LINE_PROMINENCE",
    "SUSTAINED_LINE_RMS",
    "TRACKING_RATIO",
    "COMPENSATION_BAND",
    "MAX_COMMAND_DURATION",
    "DAMPING_UNCERTAINTY",
    "DELAY_UNCERTAINTY",
    "FLOW_CURVE_UNCERTAINTY",
    "FLOW_GAIN_RATIO",
    "FORCE_FRACTION",
    "LEAKAGE_RANGE",
    "LEAKAGE_SPREAD",
    "MAX_ENERGY_ABOVE_BAND",
    "MAX_PEAK_SHORTFALL",
    "MAX_PGA",
    "MAX_SCALE",
    "MAX_STARTUP_GROWTH",
    "MAX_WEIGHT",
    "PLAUSIBLE_D_GAIN",
    "STARTUP_DISTURBANCE",
    "SUPPLY_PRESSURE_UNCERTAINTY",
    "MAX_END_FORCE",
    "MAX_SPOOL_OPENING",
    "MIN_DAMPING_RATIO",
    "OFFSET_AVERAGING_TIME",
    "SIGNAL_RANGE",
    "VELOCITY_FRACTION",
    "Limit",
    "Window",
]
