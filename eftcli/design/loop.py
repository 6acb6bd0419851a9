"""Stability of the force loop as it runs: PD controller, leakage and the DSP's compensation.

Appendix 3 (and :mod:`eftcli.design.stability`) finds the largest P gain of the linear
model of Eq. (5.1) with the controller's P gain alone.  The loop a lab runs differs in
two ways, and both are modelled here:

* the controller is the PD controller ``v = (G_p + G_d s) e`` of Eq. (3.1) with the system
  file's G_d (Section 4.5: 0.2 ms), whose phase lead at the ~60 Hz servovalve mode raises
  the limit;
* for its first 10 s the DSP only averages its input offsets and outputs nothing
  (``ii > 10/DT`` in Appendix 6; :data:`eftcli.limits.OFFSET_AVERAGING_TIME`): the
  servo-controller then holds the actuator in closed-loop force control with zero command
  and **no compensation**; afterwards the compensation of Section 5.4.1 acts,

      V_c(s) = level A / (K_v,c K_s G_p) (T_ld s + 1) / (alpha T_ld s + 1) e^(-s T/2) s X(s),

  the velocity fed forward through the inverse flow gain (Eq. 5.5, with the compensator's
  own flow gain K_v,c: the slope of its table at the null point), the phase lead (Eq. 5.6
  with T_ld = (T_d - G_d/G_p)/(1 - alpha)) and the inverse valve and P gains (``Kfix`` of
  Appendix 6), held for one DSP period (the zero-order hold, a delay of T/2, here as a
  first-order Pade term; the discrete lead of Eq. 6.4 is taken as its continuous original).

Both loops must be stable.  With the structure m s^2 + c s + k = S(s), the actuator
act(s) = (K_a s + C_l) S(s) + A^2 s (Eq. 3.37 with proportional leakage), the valve
V(s) = x_vmax (tau A_v s^2 + A_v s + K_3 K_vp) (Eq. A3.2) and K = K_v K_vp A, the
characteristic polynomials are

    start-up (no compensation):  act V + K (G_p + G_d s) C_F S,
    compensated:                 act V D_c + K (G_p + G_d s) (C_F S D_c - s N_c),

with V_c = (N_c / D_c) s X.  The first is Eq. (5.1) with the PD controller (and equals
:func:`eftcli.design.stability.characteristic_polynomial` of a model with ``d_gain``).
The limit of each loop is the smallest G_p at which a root reaches the imaginary axis,
found from the roots (scan, then Brent); for the compensated loop the compensator is
redesigned at every G_p as the DSP would be (K_c and T_ld depend on G_p).

The constant leakage Q_c sign(P_L) of Section 7.1.1 is no linear term: for a load-pressure
oscillation of amplitude P_a it acts as a proportional leakage 4 Q_c / (pi P_a) (its
describing function), which damps small oscillations and vanishes for large ones.  It is
therefore left out of the limits (conservative: an oscillation that reached the amplitude
where it no longer helps would grow) and reported as the amplitude below which it would
hold an oscillation (:attr:`StabilityAssessment.constant_leakage_amplitude`).

Units: s, in, in^2, in^3/s, ksi, kip, V; G_p dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..config import SystemConfig
from ..errors import OptionError
from ..limits import LEAKAGE_RANGE, PLAUSIBLE_D_GAIN
from ..results import Result, quantity
from .stability import LinearModel

_PURPOSE = "the stability of the loop as run (eft check)"

#: Largest P gain searched, -.  Far beyond any servo-controller setting of the thesis (0.6-1.0).
MAX_GAIN_SEARCHED = 20.0
#: Largest proportional leakage searched for the leakage that would make a gain stable, in^3/s/ksi.
MAX_LEAKAGE_SEARCHED = 500.0
#: Largest D gain searched for the D gain that would make a gain stable, s.
MAX_D_GAIN_SEARCHED = 0.005
#: Roots faster than this multiple of the structure's natural frequency belong to the
#: servovalve and actuator (the ~60 Hz mode, 40 times the cart's 1.6 Hz); slower ones, but
#: faster than :data:`SLOW_ROOT`, are the structural mode.
FAST_ROOT = 4.0
#: Roots slower than this multiple of the natural frequency are the real poles of leakage and
#: friction-free drift, not the structural mode.
SLOW_ROOT = 0.25


@dataclass(frozen=True)
class Compensator:
    """The DSP's velocity feedback compensation linearized at the null point (Section 5.4.1).

    Attributes
    ----------
    level : float
        Compensation level, fraction.
    area : float
        Piston area A the DSP uses, in^2.
    flow_gain : float
        Slope of the compensator's flow curve at the null point K_v,c, in^3/s.
    valve_gain : float
        K_s, 1/V.
    delay : float
        Servovalve delay T_d the compensator assumes, s.
    alpha : float
        Phase-lead constant, -.
    sample_period : float
        DSP period T, s.
    """

    level: float
    area: float
    flow_gain: float
    valve_gain: float
    delay: float
    alpha: float
    sample_period: float

    def lead_time(self, p_gain: float, d_gain: float) -> float:
        """T_ld = (T_d - G_d/G_p)/(1 - alpha), s (Eq. 5.6, Section 5.4.1)."""
        return (self.delay - d_gain / p_gain) / (1.0 - self.alpha)

    def transfer(self, p_gain: float, d_gain: float) -> tuple[np.ndarray, np.ndarray]:
        """(N_c, D_c): V_c = N_c/D_c s X, V per in/s, at the gains the DSP is set for."""
        t_ld = self.lead_time(p_gain, d_gain)
        kc = self.level * self.area / (self.flow_gain * self.valve_gain * p_gain)
        half = self.sample_period / 4.0  # first-order Pade of the hold's delay T/2
        num = kc * np.convolve([t_ld, 1.0], [-half, 1.0])
        den = np.convolve([self.alpha * t_ld, 1.0], [half, 1.0])
        return num, den

    def smallest_gain(self, d_gain: float) -> float:
        """Smallest G_p with a positive lead time (G_d/G_p < T_d), -."""
        return d_gain / self.delay if d_gain > 0 else 0.0

    @classmethod
    def from_config(
        cls,
        cfg: SystemConfig,
        flow=None,
        *,
        level: float = 1.0,
        delay: float | None = None,
    ) -> Compensator:
        """The compensation of a system file; ``flow`` is the compensator's flow curve
        (``None``: the linear K_v), ``delay`` overrides ``servovalve.delay`` (s)."""
        if not (math.isfinite(level) and level > 0):
            raise OptionError(f"compensation level must be positive, got {level!r}")
        kv = cfg.require("servovalve.flow_gain", _PURPOSE) if flow is None else flow.initial_gain()
        t_d = cfg.require("servovalve.delay", _PURPOSE) if delay is None else float(delay)
        return cls(
            level=float(level),
            area=cfg.require("actuator.area", _PURPOSE),
            flow_gain=float(kv),
            valve_gain=cfg.require("servovalve.gain", _PURPOSE),
            delay=float(t_d),
            alpha=cfg.require("compensation.alpha", _PURPOSE),
            sample_period=cfg.require("compensation.sample_period", _PURPOSE),
        )


def _add(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum of two coefficient arrays (highest power first) of any lengths."""
    if a.size < b.size:
        a, b = b, a
    out = a.copy()
    out[a.size - b.size :] += b
    return out


def _pieces(plant: LinearModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    struct = np.array([plant.mass, plant.damping, plant.stiffness])
    act = _add(
        np.convolve([plant.compressibility, plant.leakage], struct), np.array([plant.area**2, 0.0])
    )
    valve = plant.max_stroke * np.array(
        [
            plant.pilot_time_constant * plant.spool_area,
            plant.spool_area,
            plant.lvdt_gain * plant.pilot_flow_gain,
        ]
    )
    k = plant.flow_gain * plant.pilot_flow_gain * plant.area
    return struct, act, valve, k


def loop_polynomial(
    plant: LinearModel, p_gain: float, compensator: Compensator | None = None
) -> np.ndarray:
    """Characteristic polynomial of the loop (highest power first); see the module docstring.

    ``plant.d_gain`` is the controller's G_d (s); ``compensator`` ``None`` is the start-up
    loop (no compensation).
    """
    struct, act, valve, k = _pieces(plant)
    ctrl = np.array([plant.d_gain, p_gain])
    av = np.convolve(act, valve)
    if compensator is None:
        return _add(av, k * plant.force_conversion * np.convolve(ctrl, struct))
    num, den = compensator.transfer(p_gain, plant.d_gain)
    inner = _add(plant.force_conversion * np.convolve(struct, den), -np.append(num, 0.0))
    return _add(np.convolve(av, den), k * np.convolve(ctrl, inner))


@dataclass(frozen=True)
class LoopLimit(Result):
    """Stability of one loop: its high-frequency limit and its structural mode at G_p.

    Two modes can go unstable (Sections 5.6.1-5.6.2): the lightly damped servovalve mode
    near 60 Hz, when the P gain is too large (``limit``: the smallest G_p at which a root
    faster than 4 f_n reaches the imaginary axis; ``inf`` when none does up to
    :data:`MAX_GAIN_SEARCHED`), and, with compensation, the structural mode near f_n, when
    the compensation over-compensates the natural velocity feedback by more than the
    structural damping holds (``structure_damping_ratio`` below zero; a larger P gain
    narrows that, so it is checked at the controller's G_p).
    """

    loop: str = quantity("", "", "start-up (no compensation) or compensated")
    stable: bool = quantity("", "", "True when every root at the controller's G_p is stable")
    limit: float = quantity(
        "-", "Section 4.5", "largest G_p at which the high-frequency (servovalve) mode is stable"
    )
    crossing_frequency_hz: float = quantity(
        "Hz", "Section 5.6.1", "frequency of the high-frequency mode at the limit"
    )
    structure_frequency_hz: float = quantity(
        "Hz", "Section 5.6.2", "frequency of the structural mode at G_p"
    )
    structure_damping_ratio: float = quantity(
        "-", "Section 5.6.2", "damping ratio of the structural mode at G_p (below 0: unstable)"
    )


def _roots(plant: LinearModel, g: float, compensator: Compensator | None) -> np.ndarray:
    return np.roots(loop_polynomial(plant, g, compensator))


def _fn(plant: LinearModel) -> float:
    return math.sqrt(plant.stiffness / plant.mass) if plant.stiffness > 0 else 2 * math.pi


def loop_limit(
    plant: LinearModel, p_gain: float, compensator: Compensator | None = None
) -> LoopLimit:
    """High-frequency limit and structural mode of one loop (see :class:`LoopLimit`), from the roots."""
    from .roots import brent_root

    lo = 1e-3
    if compensator is not None:
        lo = max(lo, 1.0001 * compensator.smallest_gain(plant.d_gain))
    w_n = _fn(plant)
    name = "start-up (no compensation)" if compensator is None else "compensated"

    def fast_real(g: float) -> float:
        r = _roots(plant, g, compensator)
        fast = r[np.abs(r) > FAST_ROOT * w_n]
        return float(np.max(fast.real)) if fast.size else -math.inf

    grid = np.geomspace(lo, MAX_GAIN_SEARCHED, 100)
    limit, crossing = math.inf, math.nan
    prev = lo
    for g in grid:
        if fast_real(g) >= 0:
            limit = lo if g == grid[0] else brent_root(fast_real, prev, g, xtol=1e-12, rtol=1e-10)
            r = _roots(plant, limit * (1 + 1e-9), compensator)
            fast = r[np.abs(r) > FAST_ROOT * w_n]
            crossing = float(abs(fast[int(np.argmax(fast.real))]) / (2 * math.pi))
            break
        prev = g
    roots = _roots(plant, p_gain, compensator)
    slow = roots[
        (np.abs(roots) <= FAST_ROOT * w_n) & (roots.imag >= 0) & (np.abs(roots) > SLOW_ROOT * w_n)
    ]
    if slow.size:
        worst = slow[int(np.argmin(-slow.real / np.abs(slow)))]
        zeta, f_s = float(-worst.real / abs(worst)), float(abs(worst) / (2 * math.pi))
    else:
        zeta, f_s = math.nan, math.nan
    ok = bool(np.max(roots.real) < 0)
    return LoopLimit(name, ok, limit, crossing, f_s, zeta)


def _needed(stable, current: float, upper: float, tolerance: float = 1e-5) -> float | None:
    """Smallest x in [current, upper] with stable(x) (assumed to hold beyond it), or None."""
    if not stable(upper):
        return None
    lo, hi = current, upper
    if stable(lo):
        return lo
    while hi - lo > tolerance * max(hi, 1e-9):
        mid = 0.5 * (lo + hi)
        if stable(mid):
            hi = mid
        else:
            lo = mid
    return hi


@dataclass(frozen=True)
class StabilityAssessment(Result):
    """Stability of the loop as run at the controller's P gain (``eft check``'s P gain row).

    ``limit`` is the largest gain both loops allow for their high-frequency mode (the
    smaller of the two :attr:`LoopLimit.limit`); ``binding`` names the loop that sets it.
    The compensated loop's structural mode is judged on its own
    (:attr:`structure_damping_ratio`).  The ``*_needed`` fields say what would make the
    high-frequency mode stable at ``p_gain`` (``None`` when nothing in the range searched
    does, or when it is stable already), each tested with the other parameters as they are.
    """

    p_gain: float = quantity("-", "Eq. 3.1", "controller P gain G_p")
    d_gain: float = quantity("s", "Eq. 3.1, Section 4.5", "controller D gain G_d")
    leakage: float = quantity("in^3/s/ksi", "Eq. 3.37, Eq. 4.8", "proportional leakage C_l")
    startup: LoopLimit = quantity("", "Appendix 6", "the loop during the DSP's offset averaging")
    compensated: LoopLimit | None = quantity("", "Section 5.4.1", "the loop with compensation")
    limit: float = quantity("-", "Section 4.5", "largest G_p of the loop as run (servovalve mode)")
    binding: str = quantity("", "", "the loop whose limit is the smaller")
    margin: float = quantity("-", "", "(limit - G_p) / limit; below zero the loop is unstable")
    leakage_needed: float | None = quantity(
        "in^3/s/ksi", "Fig. 7.2", "proportional leakage at which G_p would be stable"
    )
    d_gain_needed: float | None = quantity(
        "s", "Section 4.5", "D gain at which G_p would be stable"
    )
    constant_leakage: float = quantity("in^3/s", "Section 7.1.1", "constant leakage Q_c")
    constant_leakage_amplitude: float | None = quantity(
        "ksi",
        "Section 7.1.1",
        "load-pressure amplitude below which Q_c would hold an oscillation (4 Q_c/(pi dC_l))",
    )

    @property
    def structure_damping_ratio(self) -> float | None:
        """Damping ratio of the compensated loop's structural mode at G_p (``None`` without
        compensation), -."""
        return None if self.compensated is None else self.compensated.structure_damping_ratio

    @property
    def stable(self) -> bool:
        """True when both loops are stable at the P gain (both modes)."""
        return self.startup.stable and (self.compensated is None or self.compensated.stable)

    def advice(self) -> str:
        """What is true and what would have to change to what (one line), for the P gain row."""
        loops = f"start-up (no compensation, Appendix 6) limit {self.startup.limit:.4g}"
        if self.compensated is not None:
            loops += f", compensated limit {self.compensated.limit:.4g}"
        head = (
            f"PD controller G_p + G_d s (G_d = {1e3 * self.d_gain:g} ms), C_l = "
            f"{self.leakage:g} in^3/s/ksi: {loops}"
        )
        if self.margin >= 0:
            return (
                f"{head}; the servovalve mode is stable with a margin of {100 * self.margin:.1f}%"
            )
        sub = self.compensated if self.binding == "compensated" else self.startup
        assert sub is not None
        parts = [
            f"{head}; at G_p = {self.p_gain:g} the servovalve mode of the {sub.loop} loop is "
            f"unstable (about {sub.crossing_frequency_hz:.3g} Hz)",
            f"G_p at most {self.limit:.4g}",
        ]
        if self.leakage_needed is not None:
            lo, hi = LEAKAGE_RANGE.low, LEAKAGE_RANGE.high
            where = (
                f"within the {lo:g}-{hi:g} of Eq. 4.8"
                if self.leakage_needed <= hi
                else f"beyond the {lo:g}-{hi:g} of Eq. 4.8: only with an added cross-port "
                "leakage passage (needle valve, Section 6.6.1), which raises the "
                "tracking error (Eq. 5.4)"
            )
            parts.append(f"or leakage C_l >= {self.leakage_needed:.3g} in^3/s/ksi ({where})")
        else:
            parts.append(f"no leakage up to {MAX_LEAKAGE_SEARCHED:g} in^3/s/ksi makes it stable")
        if self.d_gain_needed is not None:
            plausible = (
                "a few tenths of a millisecond, Section 5.4.1"
                if self.d_gain_needed <= PLAUSIBLE_D_GAIN.value
                else f"beyond the {1e3 * PLAUSIBLE_D_GAIN.value:g} ms of Section 5.4.1: "
                "the D gain amplifies noise (Section 4.5)"
            )
            parts.append(f"or D gain G_d >= {1e3 * self.d_gain_needed:.3g} ms ({plausible})")
        else:
            parts.append(f"no D gain up to {1e3 * MAX_D_GAIN_SEARCHED:g} ms makes it stable")
        if self.constant_leakage_amplitude is not None:
            parts.append(
                f"the constant leakage {self.constant_leakage:g} in^3/s would hold load-pressure "
                f"oscillations below {self.constant_leakage_amplitude:.3g} ksi only (Section 7.1.1)"
            )
        return "; ".join(parts)

    def structure_advice(self) -> str:
        """The rule of the structural-mode row (compensated loop)."""
        c = self.compensated
        if c is None:
            return ""
        return (
            f"compensated loop at G_p = {self.p_gain:g}: structural mode at "
            f"{c.structure_frequency_hz:.3g} Hz; over-compensation (a valve passing more flow "
            "than the compensator's curve) lowers its damping and below zero the structure's "
            "vibration grows (Sections 5.6.2, 8.5.2): lower the compensation level or "
            "re-identify the flow curve"
        )


def _hf_stable(plant: LinearModel, p_gain: float, compensator: Compensator | None) -> bool:
    """True when the high-frequency roots of both loops are stable at ``p_gain``."""
    w_n = _fn(plant)
    for comp in (None, compensator) if compensator is not None else (None,):
        r = _roots(plant, p_gain, comp)
        fast = r[np.abs(r) > FAST_ROOT * w_n]
        if fast.size and np.max(fast.real) >= 0:
            return False
    return True


def assess(
    plant: LinearModel,
    p_gain: float,
    compensator: Compensator | None = None,
    *,
    constant_leakage: float = 0.0,
    advise: bool = True,
) -> StabilityAssessment:
    """Stability of the loop as run at ``p_gain`` (see :class:`StabilityAssessment`).

    Parameters
    ----------
    plant : LinearModel
        The linear model with the controller's D gain (``plant.d_gain``, s).
    p_gain : float
        Controller P gain G_p, -.
    compensator : Compensator or None
        The DSP's compensation after the start-up; ``None``: the start-up loop only.
    constant_leakage : float
        Q_c, in^3/s (Section 7.1.1; see the module docstring).
    advise : bool
        Also search the leakage and D gain that would make an unstable gain stable.
    """
    if not (math.isfinite(p_gain) and p_gain > 0):
        raise OptionError(f"controller P gain must be positive, got {p_gain!r}")
    start = loop_limit(plant, p_gain, None)
    comp = None if compensator is None else loop_limit(plant, p_gain, compensator)
    limit, binding = start.limit, start.loop
    if comp is not None and comp.limit < limit:
        limit, binding = comp.limit, comp.loop
    margin = 1.0 if math.isinf(limit) else (limit - p_gain) / limit
    leak_needed = d_needed = amplitude = None
    if margin < 0 and advise:
        leak_needed = _needed(
            lambda cl: _hf_stable(replace(plant, leakage=cl), p_gain, compensator),
            plant.leakage,
            MAX_LEAKAGE_SEARCHED,
        )
        top = MAX_D_GAIN_SEARCHED
        if compensator is not None:  # the lead time T_d - G_d/G_p must stay positive
            top = min(top, 0.999 * p_gain * compensator.delay)
        d_needed = _needed(
            lambda gd: _hf_stable(replace(plant, d_gain=gd), p_gain, compensator),
            plant.d_gain,
            top,
        )
        if leak_needed is not None and constant_leakage > 0:
            amplitude = 4.0 * constant_leakage / (math.pi * (leak_needed - plant.leakage))
    return StabilityAssessment(
        p_gain=float(p_gain),
        d_gain=plant.d_gain,
        leakage=plant.leakage,
        startup=start,
        compensated=comp,
        limit=limit,
        binding=binding,
        margin=margin,
        leakage_needed=leak_needed,
        d_gain_needed=d_needed,
        constant_leakage=float(constant_leakage),
        constant_leakage_amplitude=amplitude,
    )


def plant_model(cfg: SystemConfig, *, leakage: float | None = None) -> LinearModel:
    """The linear model of a system file with its controller D gain (``controller.d_gain``)."""
    model = LinearModel.from_config(cfg, leakage)
    return model.with_d_gain(cfg.require("controller.d_gain", _PURPOSE))


def assess_config(
    cfg: SystemConfig,
    *,
    compensation: str = "nonlinear",
    flow=None,
    level: float = 1.0,
    delay: float | None = None,
    advise: bool = True,
) -> StabilityAssessment:
    """:func:`assess` for a system file at its ``controller.p_gain`` (``flow``: the compensator's
    flow curve; ``compensation`` ``"none"`` checks the start-up loop only)."""
    comp = (
        None
        if compensation == "none"
        else Compensator.from_config(cfg, flow, level=level, delay=delay)
    )
    return assess(
        plant_model(cfg),
        cfg.require("controller.p_gain", _PURPOSE),
        comp,
        constant_leakage=cfg.require("actuator.constant_leakage", _PURPOSE),
        advise=advise,
    )


__all__ = [
    "Compensator",
    "LoopLimit",
    "StabilityAssessment",
    "assess",
    "assess_config",
    "loop_limit",
    "loop_polynomial",
    "plant_model",
]
