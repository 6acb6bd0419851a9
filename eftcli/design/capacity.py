"""Match test and equipment capacity (Appendix 3), the check behind ``eft check``.

For an effective-force command F(t) (kip) and a system file:

1. peak |F| against 50% of the actuator load capacity;
2. peak |x'| of the expected structural response (:func:`eftcli.response.expected_response`,
   Newmark-beta with Newton-Raphson, Section 2.1) against 80% of the servovalve flow
   capacity over the piston area;
3. the spool opening each instant requires, from Eq. (6.1) with compressibility and leakage
   omitted, A x' = Q(x_v) sqrt(1 - sign(x_v) P_L / P_s) with P_L = F / A, inverted through
   the flow curve (or Q = K_v x_v without one), against 60%.  Appendix 3 sets this limit
   "if the maximum force likely happens at the same moment as the maximum velocity"; the
   required opening already combines force and velocity at every instant, so it is checked
   over the whole record;
4. the command voltage C_F |F| against the +-10 V of the signal path;
5. the structural damping ratio against the 2% minimum of Section 8.5.2;
6. the force at the first and at the last sample of the command against
   :data:`eftcli.limits.MAX_END_FORCE`: a command that does not start at zero is a step the actuator
   must follow at once (the controller is switched to the command from rest), and one
   that does not end at zero leaves a step when the signal generator drops back to 0 V.
   A step excites the lightly damped servovalve mode (Section 5.1.2) and, in force
   control, slams the structure; the commands ``eft make-command`` writes are tapered to
   exactly 0 at both ends (Section 6.1.2 plays the file sample by sample);
7. the peak |x| of the expected response against the displacement interlock
   (``[limits] displacement_interlock``; by default half the stroke ``actuator.stroke``: the
   piston starts centred, so it can travel +-stroke/2 before it hits an end stop).
   Appendix 3 does not list it, but an effective force that drives the structure beyond
   the actuator's travel cannot be applied at all;
8. with a flow table that marks extrapolated points (``eft identify flow``), the required
   opening against the measured part of the table: beyond it the table is extrapolated
   linearly, and above 60% opening that overstates the valve (Section 4.2.5).

A limit exceeded is a verdict, not an error: :class:`CapacityCheck.passed` is False and the
command line exits with code 1.  Bad input raises :class:`~eftcli.errors.EftError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import SystemConfig
from ..data import Trace
from ..flowtable import FlowCurve
from ..limits import MAX_END_FORCE, MAX_SPOOL_OPENING, MIN_DAMPING_RATIO, SIGNAL_RANGE
from ..results import Result, quantity
from .compensation import capacities

_PURPOSE = "the capacity check (eft check)"


@dataclass(frozen=True)
class CheckItem(Result):
    """One line of the capacity check (and of the go/no-go, :mod:`eftcli.design.gonogo`).

    Attributes
    ----------
    name : str
        What is checked (e.g. ``"peak effective force"``).
    value : float
        Demand, in ``unit``.
    limit : float
        Limit, in ``unit``.
    unit : str
        Unit of value and limit.
    kind : str
        ``"max"`` (value must not exceed limit) or ``"min"`` (value must reach limit).
    time : float or None
        Time of the demand, s (``None`` for properties such as damping).
    rule : str
        The rule and its source.
    group : str
        What the row checks: ``"expected response"``, ``"command"``, ``"stability"``,
        ``"signals"``, ``"rehearsal"`` or ``"DSP header"``.

    A row read back (:meth:`~eftcli.results.Result.from_dict` of :meth:`to_dict`, e.g. from
    ``check.json`` or the campaign file) has the same margin and verdict: both are derived
    from the value, the limit and the kind.
    """

    name: str = quantity("", "Appendix 3", "what is checked")
    value: float = quantity("", "", "demand, in the row's unit")
    limit: float = quantity("", "", "limit, in the row's unit")
    unit: str = quantity("", "", "unit of value and limit")
    kind: str = quantity("", "", "max: value must not exceed limit; min: value must reach it")
    time: float | None = quantity("s", "", "time of the demand (None for a property)")
    rule: str = quantity("", "", "the rule and its source")
    group: str = quantity("", "", "what the row checks", default="expected response")

    @property
    def margin(self) -> float:
        """Relative margin: (limit - value)/limit for ``"max"``, (value - limit)/limit for
        ``"min"``; < 0 fails.  Against a limit of 0 it is the difference itself (-value for
        ``"max"``, value for ``"min"``: a damping ratio of 3% has a margin of 0.03)."""
        return margin(self.value, self.limit, self.kind)

    @property
    def passed(self) -> bool:
        """True when the limit is respected."""
        return self.margin >= 0.0

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dictionary (an unbounded demand is written as the string ``"inf"``)."""
        return {
            "name": self.name,
            "group": self.group,
            "value": _number(self.value),
            "limit": _number(self.limit),
            "unit": self.unit,
            "kind": self.kind,
            "time": self.time,
            "rule": self.rule,
            "margin": _number(self.margin),
            "passed": self.passed,
        }


def margin(value: float, limit: float, kind: str) -> float:
    """Relative margin of ``value`` against ``limit`` (see :attr:`CheckItem.margin`)."""
    if math.isnan(value) or math.isnan(limit):
        return -math.inf
    if kind == "max":
        if not math.isfinite(value):
            return -math.inf
        if math.isinf(limit):
            return math.inf
        return -value if limit == 0 else (limit - value) / limit
    return value if limit == 0 else (value - limit) / limit


def _number(x: float) -> float | str:
    # JSON has no inf/nan: written as text so a reader sees it was not a number
    if isinstance(x, float) and not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return x


@dataclass(frozen=True)
class CapacityCheck:
    """Result of :func:`check_capacity`.

    Attributes
    ----------
    items : tuple of CheckItem
        The five checks in the order of Appendix 3, then the force at the command's first
        and last sample (no step at either end).
    actuator_capacity : float
        kip.
    flow_capacity : float
        in^3/s.
    peak_displacement : float
        Peak |x| of the expected response, in.
    required_spool : numpy.ndarray
        Required spool opening at each sample, fraction (may exceed 1 or be infinite where
        the force exceeds what the supply pressure can hold).
    flow_curve : str
        Source of the flow curve used (``"linear K_v"`` when none was given).
    expected : eftcli.response.ExpectedResponse or None
        The expected response the checks were made on.
    """

    items: tuple[CheckItem, ...]
    actuator_capacity: float
    flow_capacity: float
    peak_displacement: float
    required_spool: np.ndarray
    flow_curve: str
    expected: Any = None

    @property
    def passed(self) -> bool:
        """True when every check passes."""
        return all(i.passed for i in self.items)

    @property
    def verdict(self) -> str:
        """``"pass"`` or ``"fail"``."""
        return "pass" if self.passed else "fail"

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary (kip, in, in/s, in^3/s, V)."""
        return {
            "verdict": self.verdict,
            "actuator_capacity": self.actuator_capacity,
            "flow_capacity": self.flow_capacity,
            "peak_displacement": self.peak_displacement,
            "flow_curve": self.flow_curve,
            "checks": [i.to_dict() for i in self.items],
        }


def required_spool(
    force: np.ndarray, velocity: np.ndarray, area: float, supply_pressure: float, curve: FlowCurve
) -> np.ndarray:
    """Spool opening that Eq. (6.1) requires at each instant, fraction.

    Q(x_v) = A x' / sqrt(1 - sign(x') F / (A P_s)) (the opening has the sign of the flow),
    then x_v = Q^-1 by the flow curve, extended linearly beyond its ends.  Where
    sign(x') F >= A P_s no opening can pass the flow: the result is +-inf there.
    """
    v = np.asarray(velocity, dtype=float)
    f = np.asarray(force, dtype=float)
    sgn = np.where(v >= 0, 1.0, -1.0)
    root = 1.0 - sgn * f / (area * supply_pressure)
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(root > 0, area * v / np.sqrt(np.where(root > 0, root, 1.0)), sgn * np.inf)
    q = np.where(v == 0.0, 0.0, q)
    finite = np.isfinite(q)
    x = np.where(finite, 0.0, q)
    x[finite] = curve.spool_for(q[finite], beyond="extrapolate")
    return x


def displacement_rule(cfg: SystemConfig) -> str:
    """The rule of the displacement rows: the lab's interlock, or half the stroke by default."""
    if cfg.given("limits.displacement_interlock") is not None:
        return "the actuator's displacement interlock ([limits] displacement_interlock)"
    return (
        f"half the actuator stroke {cfg.require('actuator.stroke', _PURPOSE):g} in (piston centred "
        "at the start; set [limits] displacement_interlock for the lab's interlock)"
    )


def measured_range(curve: FlowCurve) -> tuple[float, float] | None:
    """Smallest and largest spool opening of the measured (not extrapolated) points of a
    flow table, or ``None`` when the table marks no point as extrapolated."""
    ext = curve.extrapolated
    if ext.size != curve.npts or not ext.any() or ext.all():
        return None
    measured = curve.spool[~ext]
    lo, hi = float(measured.min()), float(measured.max())
    if lo >= 0 or hi <= 0:
        return None
    return lo, hi


def check_capacity(
    cfg: SystemConfig, force: Trace, flow: FlowCurve | None = None, *, expected=None
) -> CapacityCheck:
    """Run the Appendix 3 capacity check of an effective-force command.

    Parameters
    ----------
    cfg : SystemConfig
        Needs the structure (mass, stiffness, damping), ``actuator.area``,
        ``actuator.capacity`` (or the supply pressure), ``servovalve.rated_flow``,
        ``servovalve.rated_pressure``, ``hydraulics.supply_pressure``,
        ``controller.force_conversion`` and, without ``flow``, ``servovalve.flow_gain``.
    force : Trace
        The effective force command, kip.
    flow : FlowCurve, optional
        Identified no-load flow curve; default the linear K_v x_v (Eq. 3.45).
    expected : eftcli.response.ExpectedResponse, optional
        The expected response of ``cfg``'s structure under ``force``, when already computed.

    Returns
    -------
    CapacityCheck
    """
    from ..response import expected_response

    caps = capacities(cfg, _PURPOSE)
    area = cfg.require("actuator.area", _PURPOSE)
    p_s = cfg.require("hydraulics.supply_pressure", _PURPOSE)
    c_f = cfg.require("controller.force_conversion", _PURPOSE)
    zeta = cfg.require("structure.damping_ratio", _PURPOSE)
    if flow is None:
        curve = FlowCurve.linear(cfg.require("servovalve.flow_gain", _PURPOSE))
        curve_name = "linear K_v"
    else:
        curve, curve_name = flow, flow.provenance.source
    resp = expected_response(cfg, force) if expected is None else expected
    f = np.asarray(force.samples, dtype=float)
    t = force.times()
    f_peak, t_f = force.peak()
    k_v = int(np.argmax(np.abs(resp.velocity)))
    xv = required_spool(f, resp.velocity, area, p_s, curve)
    k_x = int(np.argmax(np.abs(xv)))
    items = (
        CheckItem(
            "peak effective force",
            abs(f_peak),
            caps.max_force,
            "kip",
            "max",
            t_f,
            f"50% of the actuator capacity {caps.actuator_capacity:.4g} kip ({caps.actuator_capacity_source}), Appendix 3",
        ),
        CheckItem(
            "peak structural velocity",
            float(abs(resp.velocity[k_v])),
            caps.max_velocity,
            "in/s",
            "max",
            float(t[k_v]),
            f"80% of the flow capacity {caps.flow_capacity:.4g} in^3/s over A = {area:g} in^2, Appendix 3",
        ),
        CheckItem(
            "required spool opening",
            float(abs(xv[k_x])),
            MAX_SPOOL_OPENING.value,
            "-",
            "max",
            float(t[k_x]),
            f"Eq. 6.1 with {curve_name}; 60% limit, Appendix 3 and Section 4.2.5",
        ),
        CheckItem(
            "command voltage",
            abs(f_peak) * c_f,
            SIGNAL_RANGE.value,
            "V",
            "max",
            t_f,
            f"C_F = {c_f:g} V/kip times the peak force; +-10 V signal range",
        ),
        CheckItem(
            "structural damping ratio",
            zeta,
            MIN_DAMPING_RATIO.value,
            "-",
            "min",
            None,
            "at least 2% of critical for a stable EFT test, Section 8.5.2 and Appendix 3",
        ),
        CheckItem(
            "force at command start",
            float(abs(f[0])),
            MAX_END_FORCE.value,
            "kip",
            "max",
            float(t[0]),
            "a command must start at 0: a nonzero first sample is a step the actuator must follow",
        ),
        CheckItem(
            "force at command end",
            float(abs(f[-1])),
            MAX_END_FORCE.value,
            "kip",
            "max",
            float(t[-1]),
            "a command must end at 0: the signal generator returns to 0 V after the last sample",
        ),
    )
    interlock = cfg.optional("limits.displacement_interlock")
    if interlock is not None:
        k_d = int(np.argmax(np.abs(resp.displacement)))
        items = (
            *items,
            CheckItem(
                "peak structural displacement",
                float(abs(resp.displacement[k_d])),
                interlock,
                "in",
                "max",
                float(t[k_d]),
                displacement_rule(cfg),
            ),
        )
    edges = measured_range(curve) if flow is not None else None
    if edges is not None:
        lo, hi = edges
        ratio = np.where(xv >= 0, xv / hi, xv / lo)  # > 1 beyond the measured points
        k_e = int(np.argmax(ratio))
        side = hi if xv[k_e] >= 0 else lo
        items = (
            *items,
            CheckItem(
                "required spool opening within the measured flow table",
                float(abs(xv[k_e])),
                float(abs(side)),
                "-",
                "max",
                float(t[k_e]),
                f"{curve_name} is measured from {lo:g} to {hi:g} and extrapolated beyond "
                "(Table A3.1); extrapolated flow above 60% opening overstates the valve "
                "(Section 4.2.5), so the compensation and this check are not conservative there",
            ),
        )
    xv.setflags(write=False)
    return CapacityCheck(
        items,
        caps.actuator_capacity,
        caps.flow_capacity,
        resp.peaks()["displacement"],
        xv,
        curve_name,
        resp,
    )


__all__ = [
    "CapacityCheck",
    "CheckItem",
    "check_capacity",
    "displacement_rule",
    "margin",
    "measured_range",
    "required_spool",
]
