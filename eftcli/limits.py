"""Every limit of the EFT procedure, defined once with its thesis source.

A :class:`Limit` holds the number, its unit, where it comes from and the rule it expresses;
the capacity check, the simulator, the flow-test plan, the report and the rule texts the
commands print all read it from here (``limits.MAX_SPOOL_OPENING.value``), so that a limit
is never written twice.  Limits a lab sets for its own equipment (interlocks, transducer
ranges) belong in the system file, not here: these are the procedure's own.
"""

from __future__ import annotations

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
#: How far the identified initial flow gain may lie from the specified K_v (Eq. 4.7) before
#: the flow table is suspect: beyond it the runs' units are likely wrong (time in ms,
#: displacement in mm, spool in % or V), not the valve.
FLOW_GAIN_TOLERANCE = Limit(
    0.3,
    "-",
    "eftcli (Eq. 4.7: K_v from the valve specification)",
    "identified initial flow gain within 30% of the specified K_v (ratio 0.7 to 1.3)",
)
#: Time the DSP averages its inputs to find their offsets before it outputs anything
#: (``ii > 10/DT`` in Appendix 6; Section 6.4).
OFFSET_AVERAGING_TIME = Limit(
    10.0, "s", "Section 6.4, Appendix 6", "the DSP averages its input offsets before it compensates"
)

__all__ = [
    "FLOW_GAIN_TOLERANCE",
    "FORCE_FRACTION",
    "MAX_END_FORCE",
    "MAX_SPOOL_OPENING",
    "MIN_DAMPING_RATIO",
    "OFFSET_AVERAGING_TIME",
    "SIGNAL_RANGE",
    "VELOCITY_FRACTION",
    "Limit",
]
