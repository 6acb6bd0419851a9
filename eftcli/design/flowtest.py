"""Planning the flow-curve identification tests (Appendix 3, "Identify Servovalve Flow Property").

With the actuator in displacement control running in the air (Fig. A3.2), the DC error e
follows the command u through

    G_eu(s) = A s / (A s + C_d G_p K_s K_v),                                 Eq. (A3.5)

where C_d is the displacement conversion factor (V/in).  The test frequency is the one at
which the error is 90% of the command,

    |G_eu| = A w / sqrt((A w)^2 + (C_d G_p K_s K_v)^2) = 0.9,               Eq. (A3.6)

i.e. w = (0.9 / sqrt(1 - 0.81)) C_d G_p K_s K_v / A.  With the initial flow gain
(1003 in^3/s) this is 5.2 Hz; with the secant gain through the flow at full opening
(600 in^3/s) it is 3.1 Hz (the thesis tested at 3 Hz).

At that frequency the spool opening is x_v = K_s G_p (0.9 C_d X) for a displacement
amplitude X, so the amplitude that reaches a target opening is X = x_v / (0.9 C_d G_p K_s).
Each amplitude is checked against the +-10 V command range (C_d X) and the half stroke:
with C_d = 2 V/in and K_s = 0.1 an opening of 0.9 already needs the full 10 V (5 in), so
larger openings cannot be reached this way (the thesis measured up to 0.8 and extrapolated
beyond, Table A3.1).

Units: in, in^2, in^3/s, V, Hz.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ..config import SystemConfig
from ..errors import OptionError
from ..limits import SIGNAL_RANGE
from ..results import Result, quantity

_PURPOSE = "the flow-test plan (eft design flow-test)"


def error_ratio(area: float, loop_gain: float, frequency_hz: float) -> float:
    """|G_eu| of Eq. (A3.5) at ``frequency_hz`` (Hz) for ``loop_gain`` = C_d G_p K_s K_v (in^3/s/in... in^2/s)."""
    aw = area * 2 * math.pi * frequency_hz
    return aw / math.hypot(aw, loop_gain)


def frequency_for_ratio(area: float, loop_gain: float, ratio: float = 0.9) -> float:
    """Frequency (Hz) at which |G_eu| = ``ratio``, Eq. (A3.6).

    Parameters
    ----------
    area : float
        Piston area A, in^2.
    loop_gain : float
        C_d G_p K_s K_v, in^3/s per in (= in^2/s).
    ratio : float
        Error-to-command ratio, 0 < ratio < 1 (0.9 in Appendix 3).
    """
    if not 0 < ratio < 1:
        raise OptionError(f"error ratio must lie in (0, 1), got {ratio!r}")
    return ratio / math.sqrt(1 - ratio * ratio) * loop_gain / area / (2 * math.pi)


@dataclass(frozen=True, kw_only=True)
class Opening(Result):
    """A test that reaches a target spool opening.

    ``stroke_fraction`` is ``None`` without an actuator stroke in the system file;
    ``within_range`` is False when the command exceeds the +-10 V signal range or (with a
    stroke) the half stroke: such a test cannot be run as planned.
    """

    spool_opening: float = quantity("fraction", "Appendix 3", "target spool opening")
    amplitude: float = quantity("in", "Eq. A3.5", "displacement command amplitude X")
    stroke_fraction: float | None = quantity("-", "", "X over the half stroke")
    piston_amplitude: float = quantity(
        "in", "Eq. A3.5", "piston amplitude sqrt(1 - ratio^2) X (the linear model's |1 - G_eu|)"
    )
    command_voltage: float = quantity("V", "Fig. 3.3", "peak displacement command C_d X")
    within_range: bool = quantity("", "Fig. 3.3", "fits +-10 V and the half stroke")


@dataclass(frozen=True, kw_only=True)
class FlowTestPlan(Result):
    """Frequencies and amplitudes of the flow identification tests (Appendix 3)."""

    frequency_initial: float = quantity("Hz", "Eq. A3.6", "test frequency with the initial K_v")
    frequency_secant: float = quantity("Hz", "Eq. A3.6", "test frequency with the secant gain")
    flow_gain: float = quantity("in^3/s", "Eq. 4.7", "initial flow gain K_v")
    secant_gain: float = quantity("in^3/s", "Appendix 3", "secant flow gain Q / x_v")
    p_gain: float = quantity("-", "Section 4.2.1", "controller P gain in displacement control")
    displacement_conversion: float = quantity("V/in", "Table 4.1", "C_d")
    valve_gain: float = quantity("1/V", "Eq. 3.47", "K_s")
    area: float = quantity("in^2", "Section 4.3", "piston area A")
    ratio: float = quantity("-", "Appendix 3", "error ratio |G_eu| at the design frequency")
    openings: tuple[Opening, ...] = quantity("", "Appendix 3", "one test per target opening")


def flow_test_plan(
    cfg: SystemConfig,
    *,
    secant_flow: float = 600.0,
    secant_spool: float = 1.0,
    openings: Sequence[float] = (0.2, 0.4, 0.6, 0.8, 0.9),
    p_gain: float = 1.0,
    ratio: float = 0.9,
) -> FlowTestPlan:
    """Frequencies (Eq. A3.6) and amplitudes of the sinusoidal flow-identification tests.

    Parameters
    ----------
    cfg : SystemConfig
        Uses ``actuator.area``, ``servovalve.flow_gain``, ``servovalve.gain`` and
        ``controller.displacement_conversion`` (and ``actuator.stroke`` when given).
    secant_flow : float
        Flow of the point the secant passes through, in^3/s (600 in Appendix 3).
    secant_spool : float
        Spool opening of that point, fraction (1.0: the flow at full opening).
    openings : sequence of float
        Target spool openings, fractions in (0, 1].
    p_gain : float
        Controller P gain in displacement control during the test, - (1.0 as in the
        thesis's identification tests, Section 4.2.1; it reproduces 5.2 and 3.1 Hz).
    ratio : float
        DC error over command at the test frequency (0.9, Appendix 3).

    Returns
    -------
    FlowTestPlan
    """
    for name, v in (
        ("--secant-flow", secant_flow),
        ("--secant-spool", secant_spool),
        ("--p-gain", p_gain),
    ):
        if not (math.isfinite(v) and v > 0):
            raise OptionError(f"{name} must be positive, got {v!r}")
    if secant_spool > 1:
        raise OptionError(f"--secant-spool must not exceed 1 (full opening), got {secant_spool!r}")
    for x in openings:
        if not (math.isfinite(x) and 0 < x <= 1):
            raise OptionError(f"--openings values must lie in (0, 1], got {x!r}")
    a = cfg.require("actuator.area", _PURPOSE)
    k_v = cfg.require("servovalve.flow_gain", _PURPOSE)
    k_s = cfg.require("servovalve.gain", _PURPOSE)
    c_d = cfg.require("controller.displacement_conversion", _PURPOSE)
    k_sec = secant_flow / secant_spool
    f_init = frequency_for_ratio(a, c_d * p_gain * k_s * k_v, ratio)
    f_sec = frequency_for_ratio(a, c_d * p_gain * k_s * k_sec, ratio)
    stroke = cfg.optional("actuator.stroke")
    rows = []
    for x in openings:
        amp = x / (ratio * c_d * p_gain * k_s)
        volts = c_d * amp
        fits = volts <= SIGNAL_RANGE.value * (1 + 1e-9) and (
            stroke is None or amp <= 0.5 * stroke * (1 + 1e-9)
        )
        rows.append(
            Opening(
                spool_opening=float(x),
                amplitude=amp,
                stroke_fraction=None if stroke is None else amp / (0.5 * stroke),
                piston_amplitude=math.sqrt(1 - ratio * ratio) * amp,
                command_voltage=volts,
                within_range=fits,
            )
        )
    return FlowTestPlan(
        frequency_initial=f_init,
        frequency_secant=f_sec,
        flow_gain=k_v,
        secant_gain=k_sec,
        p_gain=p_gain,
        displacement_conversion=c_d,
        valve_gain=k_s,
        area=a,
        ratio=ratio,
        openings=tuple(rows),
    )


__all__ = ["FlowTestPlan", "Opening", "error_ratio", "flow_test_plan", "frequency_for_ratio"]
