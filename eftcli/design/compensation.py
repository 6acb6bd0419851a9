"""Constants of the velocity feedback compensation for the DSP (Sections 5.2, 5.4.1, 6.3).

* :func:`lead_coefficients` - the discrete phase-lead network, Eq. (6.3)/(6.4).
* :func:`lead_time` - the lead time T_ld = (T_d - G_d / G_p) / (1 - alpha): Eq. (5.6)
  for the servovalve delay less the controller's own lead G_d / G_p (Section 5.4.1).
* :func:`design_compensation` - everything ``eft design compensation`` reports: K_c
  (Eq. 6.2), T_ld, the lead coefficients, the low-frequency tracking error RF
  (Eq. 5.4), K_v (Eq. 4.7), the servovalve delay model (Eq. 4.6) and the equipment
  capacities of Appendix 3.

Units: s, in^2, in^3/s, ksi, kip, V.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..config import SystemConfig
from ..constants import GPM
from ..errors import ConfigError, FormatError, OptionError
from ..limits import FLOW_GAIN_RATIO, FORCE_FRACTION, MAX_SPOOL_OPENING, VELOCITY_FRACTION
from ..results import Result, quantity

_PURPOSE = "the compensation design (eft design compensation)"


def lead_coefficients(
    t_lead: float, alpha: float, sample_period: float
) -> tuple[float, float, float]:
    """Coefficients of the discrete phase-lead network, Eq. (6.3)/(6.4).

    The continuous network (T_ld s + 1) / (alpha T_ld s + 1) (Eq. 2.34) discretised
    with the trapezoid (Tustin) rule at sample period T gives

        y_k = c_cur u_k + c_in u_{k-1} + c_out y_{k-1},

    with c_cur = (T + 2 T_ld)/(T + 2 alpha T_ld), c_in = (T - 2 T_ld)/(T + 2 alpha T_ld)
    and c_out = -(T - 2 alpha T_ld)/(T + 2 alpha T_ld) (Eq. 6.4).

    Parameters
    ----------
    t_lead : float
        Lead time T_ld, s (> 0).
    alpha : float
        Lead constant alpha (0 < alpha < 1), -.
    sample_period : float
        DSP sample period T, s (> 0).

    Returns
    -------
    (c_cur, c_in, c_out) : tuple of float
        Dimensionless; their DC gain (c_cur + c_in)/(1 - c_out) is 1.

    Raises
    ------
    OptionError
        For a non-positive lead time or sample period or alpha outside (0, 1).
    """
    if not (math.isfinite(t_lead) and t_lead > 0):
        raise OptionError(f"lead time T_ld must be positive, got {t_lead!r} s")
    if not (math.isfinite(alpha) and 0 < alpha < 1):
        raise OptionError(f"lead constant alpha must lie in (0, 1), got {alpha!r}")
    if not (math.isfinite(sample_period) and sample_period > 0):
        raise OptionError(f"sample period T must be positive, got {sample_period!r} s")
    t = sample_period
    den = t + 2.0 * alpha * t_lead
    return (t + 2.0 * t_lead) / den, (t - 2.0 * t_lead) / den, -(t - 2.0 * alpha * t_lead) / den


def controller_lead(cfg: SystemConfig) -> float:
    """Lead time of the PD controller, G_d / G_p, s (Section 5.4.1); 0 when G_d = 0."""
    g_d = cfg.require("controller.d_gain", _PURPOSE)
    if g_d == 0.0:
        return 0.0
    return g_d / cfg.require("controller.p_gain", "the controller lead G_d/G_p")


def lead_time(cfg: SystemConfig, delay: float | None = None) -> float:
    """Lead time of the phase-lead network, s: T_ld = (T_d - G_d / G_p) / (1 - alpha).

    Eq. (5.6) gives T_ld = T_d / (1 - alpha) for a delay T_d to compensate.  The PD
    controller already leads by G_d / G_p (Section 5.4.1), so the delay left to
    compensate is T_d - G_d / G_p; at low frequency the network's lead
    (1 - alpha) T_ld then balances exactly that.  This is how Section 8.4 uses it:
    5.2 ms servovalve delay less the 0.2 ms controller lead = 5.0 ms, and
    T_ld = 5.0 / 0.9 = 5.6 ms (Table 4.1; Appendix 6 ``Tl = Tl_DEF/(1-ALPHA)``).

    Parameters
    ----------
    cfg : SystemConfig
        Uses ``servovalve.delay`` (unless ``delay`` is given), ``compensation.alpha``,
        ``controller.d_gain`` and, when G_d > 0, ``controller.p_gain``.
    delay : float, optional
        Servovalve response delay T_d to compensate, s; overrides the system file.

    Raises
    ------
    ConfigError
        When the result is not positive (the controller lead exceeds the delay).
    """
    t_d = cfg.require("servovalve.delay", _PURPOSE) if delay is None else float(delay)
    if not (math.isfinite(t_d) and t_d > 0):
        raise OptionError(f"servovalve delay T_d must be positive, got {t_d!r} s")
    alpha = cfg.require("compensation.alpha", _PURPOSE)
    if not alpha < 1:
        raise ConfigError(f"{cfg.source}: [compensation] alpha must be below 1, got {alpha:g}")
    t_ld = (t_d - controller_lead(cfg)) / (1.0 - alpha)
    if t_ld <= 0:
        raise ConfigError(
            f"{cfg.source}: lead time T_ld = (T_d - G_d/G_p)/(1-alpha) = {t_ld:g} s is not positive; "
            "[controller] d_gain is too large for [servovalve] delay"
        )
    return t_ld


def compensation_gain(cfg: SystemConfig) -> float:
    """Combined gain of the linear compensation loop, K_c = A / (S_v K_v K_s G_p), Eq. (6.2).

    Units: in^2 / ((V per in/s) (in^3/s) (1/V)) = dimensionless (V out per V of velocity signal).
    """
    a = cfg.require("actuator.area", _PURPOSE)
    s_v = cfg.require("compensation.velocity_sensitivity", _PURPOSE)
    k_v = cfg.require("servovalve.flow_gain", _PURPOSE)
    k_s = cfg.require("servovalve.gain", _PURPOSE)
    g_p = cfg.require("controller.p_gain", _PURPOSE)
    return a / (s_v * k_v * k_s * g_p)


def tracking_error(cfg: SystemConfig) -> float:
    """Low-frequency force tracking error RF = C_l / (C_l + A K_v C_F K_s G_p), Eq. (5.4), fraction."""
    g = (
        cfg.require("actuator.area", _PURPOSE)
        * cfg.require("servovalve.flow_gain", _PURPOSE)
        * cfg.require("controller.force_conversion", _PURPOSE)
        * cfg.require("servovalve.gain", _PURPOSE)
        * cfg.require("controller.p_gain", _PURPOSE)
    )
    c_l = cfg.require("actuator.leakage", _PURPOSE)
    return 1.0 - g / (c_l + g)


def check_flow_table(curve, cfg: SystemConfig, option: str = "--flow") -> float:
    """Refuse a flow table whose initial slope disagrees with the system file's K_v.

    The slope at the null point (:meth:`eftcli.flowtable.FlowCurve.initial_gain`) must lie
    within :data:`eftcli.limits.FLOW_GAIN_RATIO` (0.7-1.3) times ``servovalve.flow_gain``
    (Eq. 4.7); outside it the table is in other units (a table in gpm is 3.85 times too
    small) or scaled, and the compensation, the rehearsal and the spool check built on it
    would be off by that factor.

    Returns
    -------
    float
        The ratio, -.

    Raises
    ------
    FormatError
        Naming the table, the option, the ratio and the window.
    """
    k_v = cfg.require("servovalve.flow_gain", f"checking the flow table ({option})")
    slope = float(curve.initial_gain())
    ratio = slope / k_v
    if not FLOW_GAIN_RATIO.contains(ratio):
        raise FormatError(
            f"{option} {curve.provenance.source}: the table's initial slope {slope:.4g} in^3/s is "
            f"{ratio:.3g} times the system file's K_v = {k_v:.4g} in^3/s, outside "
            f"{FLOW_GAIN_RATIO.low:g}-{FLOW_GAIN_RATIO.high:g}: a table in gpm (3.85x) or "
            "scaled? flow must be in in^3/s, spool a fraction of full opening"
        )
    return ratio


@dataclass(frozen=True, kw_only=True)
class Capacities(Result):
    """Equipment capacities of Appendix 3 ("Match Test and Equipment Capacity").

    ``hydraulics.supply_pressure`` is the effective pressure drop across the valve, already
    about 90% of the gauge supply (Sections 4.2.4, 7.1.2), so Appendix 3's
    Q_rated sqrt(0.9 P_gauge / P_rated) is Q_rated sqrt(P_s / P_rated) here (147 gpm,
    564 in^3/s for the thesis system) and its "90% of the supply pressure times the piston
    area" is P_s A.
    """

    actuator_capacity: float = quantity(
        "kip", "Appendix 3", "load capacity (actuator.capacity or P_s A)"
    )
    actuator_capacity_source: str = quantity("", "", "system file or P_s A")
    flow_capacity: float = quantity("in^3/s", "Appendix 3", "servovalve flow capacity")
    flow_capacity_gpm: float = quantity("gpm", "Appendix 3", "the same in gpm")
    max_force: float = quantity(
        "kip", FORCE_FRACTION.source, "limit on the peak effective force (50% of the capacity)"
    )
    max_velocity: float = quantity(
        "in/s", VELOCITY_FRACTION.source, "limit on the peak velocity (80% flow / A)"
    )
    max_spool_opening: float = quantity(
        "fraction",
        MAX_SPOOL_OPENING.source,
        "limit on the spool opening when peak force and velocity coincide",
        default=MAX_SPOOL_OPENING.value,
    )


def capacities(cfg: SystemConfig, purpose: str = "the capacity check") -> Capacities:
    """Actuator and servovalve capacities and the Appendix 3 test limits (see :class:`Capacities`)."""
    a = cfg.require("actuator.area", purpose)
    p_s = cfg.require("hydraulics.supply_pressure", purpose)
    if cfg.given("actuator.capacity") is not None:
        cap, src = cfg.require("actuator.capacity", purpose), "system file"
    else:
        cap, src = p_s * a, "P_s A"
    q_rated = cfg.require("servovalve.rated_flow", purpose) * GPM  # in^3/s
    p_rated = cfg.require("servovalve.rated_pressure", purpose)
    q_cap = q_rated * math.sqrt(p_s / p_rated)
    return Capacities(
        actuator_capacity=cap,
        actuator_capacity_source=src,
        flow_capacity=q_cap,
        flow_capacity_gpm=q_cap / GPM,
        max_force=FORCE_FRACTION.value * cap,
        max_velocity=VELOCITY_FRACTION.value * q_cap / a,
    )


@dataclass(frozen=True, kw_only=True)
class ValveModel(Result):
    """Second-order servovalve seen as a delay, Eq. (4.6): T_d = 2 zeta/omega_n = A_v/(K_3 K_vp)."""

    delay: float = quantity("s", "Eq. 4.6", "T_d = A_v / (K_3 K_vp)")
    natural_frequency_hz: float = quantity(
        "Hz", "Eq. 4.6", "f_n = sqrt(K_3 K_vp / (tau A_v)) / (2 pi)"
    )
    damping_ratio: float = quantity("-", "Eq. 4.6", "zeta = T_d omega_n / 2")


def valve_model(cfg: SystemConfig) -> ValveModel:
    """The servovalve delay, natural frequency and damping of Eq. (4.6) from the pilot-stage keys."""
    purpose = "the servovalve delay of Eq. 4.6"
    a_v = cfg.require("servovalve.spool_area", purpose)
    k_3 = cfg.require("servovalve.lvdt_gain", purpose)
    k_vp = cfg.require("servovalve.pilot_flow_gain", purpose)
    tau = cfg.require("servovalve.pilot_time_constant", purpose)
    t_d = a_v / (k_3 * k_vp)
    if tau <= 0:
        raise ConfigError(
            f"{cfg.source}: [servovalve] pilot_time_constant must be positive for Eq. 4.6"
        )
    w_n = math.sqrt(k_3 * k_vp / (tau * a_v))
    return ValveModel(
        delay=t_d, natural_frequency_hz=w_n / (2 * math.pi), damping_ratio=0.5 * t_d * w_n
    )


#: Names of the lead coefficients of Eq. (6.4), as recorded.
LEAD_COEFFICIENTS = ("c_cur", "c_in", "c_out")


@dataclass(frozen=True, kw_only=True)
class CompensationDesign(Result):
    """The constants the DSP needs (``eft design compensation``).

    ``valve_model`` is ``None`` when the system file lacks the pilot-stage keys of Eq. (4.6),
    ``capacities`` when it lacks the rated flow or pressures.  ``lead_coefficients`` is the
    tuple (c_cur, c_in, c_out), recorded as ``{"c_cur": ..., "c_in": ..., "c_out": ...}``.
    """

    compensation_gain: float = quantity("-", "Eq. 6.2", "K_c = A / (S_v K_v K_s G_p)")
    delay: float = quantity("s", "Eq. 4.6", "servovalve response delay T_d compensated")
    alpha: float = quantity("-", "Eq. 5.6", "lead constant alpha")
    controller_lead: float = quantity("s", "Section 5.4.1", "G_d / G_p")
    lead_time: float = quantity("s", "Eq. 5.6", "T_ld = (T_d - G_d/G_p) / (1 - alpha)")
    sample_period: float = quantity("s", "Section 6.3", "DSP sample period T")
    lead_coefficients: tuple[float, float, float] = quantity(
        "-", "Eq. 6.4", "(c_cur, c_in, c_out) of the discrete phase lead"
    )
    tracking_error: float = quantity("-", "Eq. 5.4", "low-frequency tracking error RF, fraction")
    flow_gain: float = quantity("in^3/s", "Eq. 4.7", "initial no-load flow gain K_v")
    valve_gain: float = quantity("1/V", "Eq. 3.47", "K_s")
    p_gain: float = quantity("-", "Section 4.5", "controller P gain G_p")
    valve_model: ValveModel | None = quantity("", "Eq. 4.6", "the servovalve as a delay")
    capacities: Capacities | None = quantity("", "Appendix 3", "equipment capacities")

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dictionary; the lead coefficients by name."""
        d = super().to_dict()
        d["lead_coefficients"] = dict(zip(LEAD_COEFFICIENTS, self.lead_coefficients, strict=True))
        return d

    def record_units(self) -> dict[str, str]:
        # The lead coefficients are recorded as one object of named numbers (no unit of its own).
        units = super().record_units()
        units.pop("lead_coefficients", None)
        return units

    @classmethod
    def _from_record(cls, values: dict[str, object]) -> dict[str, object]:
        lead = values.get("lead_coefficients")
        if isinstance(lead, dict):
            values["lead_coefficients"] = tuple(float(lead[k]) for k in LEAD_COEFFICIENTS)
        return values


def design_compensation(cfg: SystemConfig, delay: float | None = None) -> CompensationDesign:
    """Compute the compensation constants of Sections 5.4.1 and 6.3 for a system file.

    Parameters
    ----------
    cfg : SystemConfig
        Needs ``actuator.area``, ``actuator.leakage``, ``servovalve.flow_gain``,
        ``servovalve.gain``, ``servovalve.delay`` (given or from Eq. 4.6),
        ``controller.p_gain``, ``controller.force_conversion`` and
        ``compensation.velocity_sensitivity``.
    delay : float, optional
        Servovalve delay T_d, s, overriding the system file.

    Returns
    -------
    CompensationDesign
    """
    t_d = cfg.require("servovalve.delay", _PURPOSE) if delay is None else float(delay)
    t_ld = lead_time(cfg, t_d)
    alpha = cfg.require("compensation.alpha", _PURPOSE)
    period = cfg.require("compensation.sample_period", _PURPOSE)
    pilot = ("spool_area", "lvdt_gain", "pilot_flow_gain", "pilot_time_constant")
    has_pilot = all(cfg.given(f"servovalve.{k}") is not None for k in pilot) and (
        (cfg.given("servovalve.pilot_time_constant") or 0.0) > 0
    )
    has_caps = all(
        cfg.has(k)
        for k in (
            "servovalve.rated_flow",
            "servovalve.rated_pressure",
            "hydraulics.supply_pressure",
        )
    )
    return CompensationDesign(
        compensation_gain=compensation_gain(cfg),
        delay=t_d,
        alpha=alpha,
        controller_lead=controller_lead(cfg),
        lead_time=t_ld,
        sample_period=period,
        lead_coefficients=lead_coefficients(t_ld, alpha, period),
        tracking_error=tracking_error(cfg),
        flow_gain=cfg.require("servovalve.flow_gain", _PURPOSE),
        valve_gain=cfg.require("servovalve.gain", _PURPOSE),
        p_gain=cfg.require("controller.p_gain", _PURPOSE),
        valve_model=valve_model(cfg) if has_pilot else None,
        capacities=capacities(cfg, _PURPOSE) if has_caps else None,
    )


__all__ = [
    "LEAD_COEFFICIENTS",
    "check_flow_table",
    "Capacities",
    "CompensationDesign",
    "ValveModel",
    "capacities",
    "compensation_gain",
    "controller_lead",
    "design_compensation",
    "lead_coefficients",
    "lead_time",
    "tracking_error",
    "valve_model",
]
