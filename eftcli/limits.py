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
#: Time the DSP averages its inputs to find their offsets before it outputs anything
#: (``ii > 10/DT`` in Appendix 6; Section 6.4).
OFFSET_AVERAGING_TIME = Limit(
    10.0, "s", "Section 6.4, Appendix 6", "the DSP averages its input offsets before it compensates"
)


# -- after the test: the evaluation and the shakedown diagnosis (eftcli.posttest) --------
#: Force/command Fourier amplitude ratio near f_n that an evaluated test must reach, and
#: must not exceed (defaults of the system file's ``[evaluation]`` table).
TRACKING_RATIO_MIN = Limit(
    0.9,
    "-",
    "eftcli (Figs. 6.22-6.25: no obvious drop of the force near f_n)",
    "force/command Fourier ratio near f_n at least 0.9",
)
TRACKING_RATIO_MAX = Limit(
    1.1,
    "-",
    "eftcli (Fig. 5.21: no spike of the force near f_n)",
    "force/command Fourier ratio near f_n at most 1.1",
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
    "COMMAND_FACTOR_TOLERANCE",
    "DELAY_TOLERANCE",
    "DISPLACEMENT_DEVIATION",
    "FLOW_SCALE_TOLERANCE",
    "HF_LINE_PROMINENCE",
    "P_GAIN_MARGIN",
    "SUSTAINED_LINE_PROMINENCE",
    "SUSTAINED_LINE_RMS",
    "TRACKING_RATIO_MAX",
    "TRACKING_RATIO_MIN",
    "FORCE_FRACTION",
    "MAX_END_FORCE",
    "MAX_SPOOL_OPENING",
    "MIN_DAMPING_RATIO",
    "OFFSET_AVERAGING_TIME",
    "SIGNAL_RANGE",
    "VELOCITY_FRACTION",
    "Limit",
]
