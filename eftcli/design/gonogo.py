"""The go/no-go of a command: everything ``eft check`` decides before oil flows.

One :class:`CheckItem` row per limit, in six groups:

* **expected response** - the Appendix 3 capacity check of :func:`eftcli.design.capacity.check_capacity`
  (peak force, velocity, required spool opening and the measured part of the flow table,
  command voltage, damping, zero ends, displacement against the interlock);
* **command** - how fast the command changes (a jump anywhere) and its energy above the
  compensation band (:func:`eftcli.force_commands.command_content`);
* **stability** - the controller P gain against the limit of the loop as run: PD controller,
  leakage, the DSP's start-up without compensation and the compensated loop
  (:func:`eftcli.design.loop.assess`); the row's rule says what would have to change;
* **rehearsal** - the command rehearsed on the Chapter 3 model as the lab runs it: 10 s of
  DSP start-up (offset averaging, no compensation, from a 1 lbf disturbance: Appendix 6),
  then the command with the compensation; its growth during start-up, actuator force,
  spool, displacement and velocity against the same limits;
* **signals** - every voltage against the +-10 V converters: the DSP's output ``dac_1``
  (command plus compensation), the velocity transducer, the load cell, the spool and
  displacement LVDTs;
* **DSP header** (with a header file) - every value of an ``eft_nonlinear.h`` against the
  system file (:func:`eftcli.export.header.header_disagreements`).

With ``robust=True`` the rows are evaluated again at every corner of the stated
uncertainties (:class:`Uncertainty`: flow curve, compensated delay, supply pressure with the
flow scaled by its square root, leakage, structural damping; 2^5 = 32 corners, in parallel
processes) and each row gets its worst value and the corner that gives it.  Verdicts:
``pass`` (every row passes at the nominal point and at every corner), ``marginal`` (the
nominal point passes, a corner does not), ``fail`` (a row fails at the nominal point).

How a corner is applied: the plant (the simulated servovalve, actuator and structure)
takes the corner's flow curve (the nominal one times the flow factor times the square
root of the pressure factor), supply pressure, leakage and damping; the DSP keeps the
nominal system file and flow curve (it cannot know), with its delay shifted by the
corner's delay.
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field, replace
from itertools import product
from typing import Any

import numpy as np

from ..config import SystemConfig, from_dict
from ..data import Trace
from ..errors import ConfigError, ConvergenceError
from ..flowtable import FlowCurve
from ..limits import (
    MAX_ENERGY_ABOVE_BAND,
    MAX_SPOOL_OPENING,
    MAX_STARTUP_GROWTH,
    OFFSET_AVERAGING_TIME,
    SIGNAL_RANGE,
)
from ..results import Result, quantity
from .capacity import CheckItem, check_capacity, displacement_rule, margin

_PURPOSE = "the go/no-go check (eft check)"

#: Verdicts of :class:`GoNoGo`, best first.
VERDICTS = ("pass", "marginal", "fail")
#: Groups of rows in the order their failures are given as reasons (causes first).
REASON_ORDER = ("stability", "DSP header", "command", "expected response", "rehearsal", "signals")


@dataclass(frozen=True)
class Corner(Result):
    """One corner of the uncertainties (the nominal point has factors 1 and offset 0)."""

    flow: float = quantity("-", "Section 5.6.2", "factor on the plant's flow curve")
    delay: float = quantity("s", "Section 5.6.3", "offset of the compensated delay")
    supply_pressure: float = quantity("-", "Section 7.1.2", "factor on the supply pressure")
    leakage: float = quantity("in^3/s/ksi", "Eq. 4.8", "proportional leakage C_l")
    damping: float = quantity("-", "Section 8.3", "factor on the structural damping")

    def label(self, nominal_leakage: float) -> str:
        """Short description, e.g. ``"flow +2%, delay -1 ms, pressure +8%, C_l 4, damping -10%"``."""
        parts = []
        for name, f in (("flow", self.flow), ("pressure", self.supply_pressure)):
            if f != 1.0:
                parts.append(f"{name} {100 * (f - 1):+.3g}%")
        if self.delay:
            parts.append(f"delay {1e3 * self.delay:+.3g} ms")
        if not math.isclose(self.leakage, nominal_leakage, rel_tol=1e-12):
            parts.append(f"C_l {self.leakage:.3g} in^3/s/ksi")
        if self.damping != 1.0:
            parts.append(f"damping {100 * (self.damping - 1):+.3g}%")
        return ", ".join(parts) or "nominal"


@dataclass(frozen=True)
class Uncertainty(Result):
    """The uncertainties of the robust rehearsal (``[uncertainty]`` of the system file)."""

    flow_curve: float = quantity("-", "Section 5.6.2", "relative error of the flow curve")
    delay: float = quantity("s", "Sections 5.6.3, 6.6.3", "error of the compensated delay")
    supply_pressure: float = quantity("-", "Section 7.1.2", "relative swing of P_s")
    leakage_min: float = quantity("in^3/s/ksi", "Eq. 4.8", "smallest proportional leakage")
    leakage_max: float = quantity("in^3/s/ksi", "Eq. 4.8", "largest proportional leakage")
    damping: float = quantity("-", "Section 8.3", "relative error of the structural damping")

    @classmethod
    def from_config(
        cls, cfg: SystemConfig, leakage_range: tuple[float, float] | None = None
    ) -> Uncertainty:
        """The system file's ``[uncertainty]`` (defaults of :mod:`eftcli.limits`);
        ``leakage_range`` (in^3/s/ksi) overrides its leakage bounds."""
        lo, hi = (
            (
                cfg.require("uncertainty.leakage_min", _PURPOSE),
                cfg.require("uncertainty.leakage_max", _PURPOSE),
            )
            if leakage_range is None
            else leakage_range
        )
        if not (0 <= lo <= hi):
            raise ConfigError(
                f"{cfg.source}: the leakage range {lo:g}-{hi:g} in^3/s/ksi must run from a "
                "smaller to a larger non-negative value"
            )
        return cls(
            flow_curve=cfg.require("uncertainty.flow_curve", _PURPOSE),
            delay=cfg.require("uncertainty.delay", _PURPOSE),
            supply_pressure=cfg.require("uncertainty.supply_pressure", _PURPOSE),
            leakage_min=float(lo),
            leakage_max=float(hi),
            damping=cfg.require("uncertainty.damping", _PURPOSE),
        )

    def corners(self) -> tuple[Corner, ...]:
        """Every combination of the two ends of each uncertainty (2^5 = 32 corners; an
        uncertainty of 0, or equal leakage bounds, is not varied: fewer corners)."""
        combos = product(
            (-self.flow_curve, self.flow_curve),
            (-self.delay, self.delay),
            (-self.supply_pressure, self.supply_pressure),
            (self.leakage_min, self.leakage_max),
            (-self.damping, self.damping),
        )
        unique = dict.fromkeys(
            (abs(f) and f, abs(d) and d, abs(p) and p, cl, abs(z) and z)
            for f, d, p, cl, z in combos
        )
        return tuple(Corner(1 + f, d, 1 + p, cl, 1 + z) for f, d, p, cl, z in unique)


@dataclass(frozen=True)
class Rehearsed(Result):
    """Peaks of the rehearsal (times in the command's time: the start-up is negative)."""

    startup: float = quantity("s", "Appendix 6", "DSP start-up before the command")
    startup_growth: float = quantity(
        "-", "Appendix 6", "force in the start-up's last second over the initial disturbance"
    )
    peak_force: float = quantity("kip", "", "peak |F| of the actuator")
    force_time: float = quantity("s", "", "time of peak_force")
    peak_spool: float = quantity("-", "", "peak |x_v|")
    opening_time: float = quantity("s", "", "time of peak_spool")
    peak_displacement: float = quantity("in", "", "peak |x|")
    displacement_time: float = quantity("s", "", "time of peak_displacement")
    peak_velocity: float = quantity("in/s", "", "peak |x'|")
    velocity_time: float = quantity("s", "", "time of peak_velocity")
    peak_output_voltage: float = quantity("V", "Appendix 6 dac_1", "peak |C_F f u + V_c|")
    output_time: float = quantity("s", "", "time of peak_output_voltage")
    saturated: int = quantity("samples", "Section 6.4", "DSP samples beyond the flow table")
    diverged: str = quantity("", "", "why the rehearsal stopped (empty when it ran to the end)")


def _peak(x: np.ndarray, t: np.ndarray) -> tuple[float, float]:
    if x.size == 0:
        return 0.0, 0.0
    k = int(np.argmax(np.abs(x)))
    return float(abs(x[k])), float(t[k])


def _rehearsed(result, cfg: SystemConfig, command_factor: float) -> Rehearsed:
    from ..simulate.results import startup_growth

    run = result.run
    ch = run.channels
    t0 = result.settings.startup
    t = run.times() - t0
    f = ch["force"]
    growth = startup_growth(result)
    c_f = cfg.require("controller.force_conversion", _PURPOSE)
    dac = c_f * command_factor * ch["command"] + ch["compensation"]
    pf, tf = _peak(f, t)
    ps, ts = _peak(ch["spool"], t)
    px, tx = _peak(ch["displacement"], t)
    pv, tv = _peak(ch["velocity"], t)
    pd, td = _peak(dac, t)
    return Rehearsed(t0, growth, pf, tf, ps, ts, px, tx, pv, tv, pd, td, int(result.saturated), "")


def _diverged(message: str, startup: float) -> Rehearsed:
    inf = math.inf
    return Rehearsed(startup, inf, inf, 0.0, inf, 0.0, inf, 0.0, inf, 0.0, inf, 0.0, 0, message)


@dataclass(frozen=True)
class _Case:
    """One evaluation: the plant's system file and flow curve, the compensator's delay."""

    plant_cfg: SystemConfig
    dsp_cfg: SystemConfig
    command: Trace
    plant_flow: FlowCurve
    dsp_flow: FlowCurve
    table_given: bool
    compensation: str
    level: float
    delay: float
    startup: float
    advise: bool


@dataclass(frozen=True)
class _Outcome:
    items: tuple[CheckItem, ...]
    rehearsed: Rehearsed
    stability: Any
    extra: dict = field(default_factory=dict)


_EXPECTED: dict[tuple, Any] = {}


def _expected(cfg: SystemConfig, command: Trace):
    """The expected response, computed once per structure and command in each process
    (the corners share it but for their two damping values)."""
    import hashlib

    from ..response import expected_response

    key = (
        tuple(sorted(cfg.values.get("structure", {}).items())),
        hashlib.sha1(np.ascontiguousarray(command.samples).tobytes()).hexdigest(),
        command.dt,
    )
    if key not in _EXPECTED:
        if len(_EXPECTED) > 8:
            _EXPECTED.clear()
        _EXPECTED[key] = expected_response(cfg, command)
    return _EXPECTED[key]


def _evaluate(case: _Case) -> _Outcome:
    """Every corner-dependent row for one case (runs in a worker process for the corners)."""
    from ..simulate import simulate, startup_disturbance
    from .capacity import capacities
    from .loop import Compensator, assess, plant_model

    cfg, dsp_cfg = case.plant_cfg, case.dsp_cfg
    # without a table the plant's curve is the linear K_v x_v (scaled at a corner)
    cap = check_capacity(cfg, case.command, case.plant_flow, expected=_expected(cfg, case.command))
    items = list(cap.items)

    # -- stability of the loop as run ------------------------------------------------------
    plant = replace(plant_model(cfg), flow_gain=float(case.plant_flow.initial_gain()))
    comp = (
        None
        if case.compensation == "none"
        else Compensator.from_config(dsp_cfg, case.dsp_flow, level=case.level, delay=case.delay)
    )
    g_p = cfg.require("controller.p_gain", _PURPOSE)
    stab = assess(
        plant,
        g_p,
        comp,
        constant_leakage=cfg.require("actuator.constant_leakage", _PURPOSE),
        advise=case.advise,
    )
    items.append(
        CheckItem(
            "controller P gain (stability of the loop as run)",
            g_p,
            stab.limit,
            "-",
            "max",
            None,
            stab.advice() if case.advise else f"servovalve-mode limit of the {stab.binding} loop",
            "stability",
        )
    )
    if stab.compensated is not None:
        zeta = cfg.require("structure.damping_ratio", _PURPOSE)
        items.append(
            CheckItem(
                "compensated structural damping (fraction of the structure's own)",
                stab.compensated.structure_damping_ratio / zeta,
                0.0,
                "-",
                "min",
                None,
                f"the damping ratio of the compensated loop's structural mode over the "
                f"structure's own {100 * zeta:.3g}% (1 with exact compensation); "
                + stab.structure_advice(),
                "stability",
            )
        )

    # -- rehearsal -------------------------------------------------------------------------
    factor = dsp_cfg.require("compensation.command_factor", _PURPOSE)
    try:
        res = simulate(
            cfg,
            case.command,
            flow=case.plant_flow,
            compensation=case.compensation,
            level=case.level,
            delay=case.delay if case.compensation != "none" else None,
            compensator_flow=case.dsp_flow,
            compensator_config=dsp_cfg,
            startup=case.startup,
            initial_force=startup_disturbance(cfg),
            command_gain=factor,
        )
        reh = _rehearsed(res, cfg, factor)
    except ConvergenceError as exc:
        reh = _diverged(str(exc), case.startup)
    caps = capacities(cfg, _PURPOSE)
    force_limit = cfg.require("limits.force_interlock", _PURPOSE)
    rules = {
        "force": (
            "the actuator's force interlock ([limits] force_interlock)"
            if cfg.given("limits.force_interlock") is not None
            else f"the actuator capacity {force_limit:.4g} kip (set [limits] force_interlock "
            "for the lab's interlock)"
        ),
    }
    rehearsal = [
        CheckItem(
            "rehearsed start-up growth (no compensation)",
            reh.startup_growth,
            MAX_STARTUP_GROWTH.value,
            "-",
            "max",
            -case.startup,
            f"{case.startup:g} s of DSP offset averaging with 0 V output (Appendix 6): the "
            "force in the last second over the disturbance it starts from "
            f"({1e3 * startup_disturbance(cfg):.3g} lbf); above 1 the uncompensated loop is "
            "unstable",
            "rehearsal",
        ),
        CheckItem(
            "rehearsed actuator force",
            reh.peak_force,
            force_limit,
            "kip",
            "max",
            reh.force_time,
            rules["force"],
            "rehearsal",
        ),
        CheckItem(
            "rehearsed spool opening",
            reh.peak_spool,
            MAX_SPOOL_OPENING.value,
            "-",
            "max",
            reh.opening_time,
            "simulated spool against the 60% of Appendix 3",
            "rehearsal",
        ),
        CheckItem(
            "rehearsed structural velocity",
            reh.peak_velocity,
            caps.max_velocity,
            "in/s",
            "max",
            reh.velocity_time,
            "80% of the flow capacity over the piston area, Appendix 3",
            "rehearsal",
        ),
    ]
    interlock = cfg.optional("limits.displacement_interlock")
    if interlock is not None:
        rehearsal.append(
            CheckItem(
                "rehearsed structural displacement",
                reh.peak_displacement,
                interlock,
                "in",
                "max",
                reh.displacement_time,
                displacement_rule(cfg),
                "rehearsal",
            )
        )
    items += rehearsal

    # -- signals against the converters -----------------------------------------------------
    volts = SIGNAL_RANGE.value
    exp = cap.expected
    te = case.command.times()
    ev, tev = _peak(exp.velocity, te)
    ex, tex = _peak(exp.displacement, te)
    s_v = dsp_cfg.require("compensation.velocity_sensitivity", _PURPOSE)
    c_f = dsp_cfg.require("controller.force_conversion", _PURPOSE)
    v_peak, v_time = (reh.peak_velocity, reh.velocity_time) if reh.peak_velocity > ev else (ev, tev)
    cmd_peak, cmd_time = case.command.peak()
    f_peak, f_time = (
        (reh.peak_force, reh.force_time)
        if reh.peak_force > abs(cmd_peak)
        else (abs(cmd_peak), cmd_time)
    )
    signals = [
        CheckItem(
            "DSP output voltage (dac_1)",
            reh.peak_output_voltage,
            volts,
            "V",
            "max",
            reh.output_time,
            f"command x {factor:g} plus compensation, rehearsed (Appendix 6 dac_1); +-10 V DAC",
            "signals",
        ),
        CheckItem(
            "velocity transducer voltage",
            s_v * v_peak,
            volts,
            "V",
            "max",
            v_time,
            f"S_v = {s_v:g} V/(in/s) times the peak velocity (expected or rehearsed); +-10 V ADC",
            "signals",
        ),
        CheckItem(
            "load cell voltage",
            c_f * f_peak,
            volts,
            "V",
            "max",
            f_time,
            f"C_F = {c_f:g} V/kip times the peak force (command or rehearsed); +-10 V ADC",
            "signals",
        ),
    ]
    k3, xv = cfg.optional("servovalve.lvdt_gain"), cfg.optional("servovalve.max_stroke")
    if k3 is not None and xv is not None:
        signals.append(
            CheckItem(
                "internal LVDT voltage",
                k3 * xv * reh.peak_spool,
                volts,
                "V",
                "max",
                reh.opening_time,
                f"K_3 x_vmax = {k3 * xv:.4g} V at full opening times the rehearsed spool; +-10 V ADC",
                "signals",
            )
        )
    c_d = cfg.optional("controller.displacement_conversion")
    if c_d is not None:
        x_peak, x_time = (
            (reh.peak_displacement, reh.displacement_time)
            if reh.peak_displacement > ex
            else (ex, tex)
        )
        signals.append(
            CheckItem(
                "displacement LVDT voltage",
                c_d * x_peak,
                volts,
                "V",
                "max",
                x_time,
                f"{c_d:g} V/in times the peak displacement (expected or rehearsed); +-10 V ADC",
                "signals",
            )
        )
    items += signals
    extra = {
        "actuator_capacity": cap.actuator_capacity,
        "flow_capacity": cap.flow_capacity,
        "peak_displacement": cap.peak_displacement,
    }
    return _Outcome(tuple(items), reh, stab, extra)


@dataclass(frozen=True)
class RobustRow(Result):
    """The worst of one row over the corners."""

    name: str = quantity("", "", "the row")
    worst_value: float = quantity("", "", "value at the worst corner (the row's unit)")
    worst_limit: float = quantity("", "", "limit at the worst corner (the row's unit)")
    worst_margin: float = quantity("-", "", "smallest margin over the corners")
    worst_corner: str = quantity("", "", "the corner that gives it")
    corners_failed: int = quantity("", "", "corners at which the row fails")


@dataclass(frozen=True)
class GoNoGo(Result):
    """Result of :func:`go_no_go` (``eft check``)."""

    command: str = quantity("", "", "the command file")
    verdict: str = quantity("", "", "pass, marginal or fail")
    reasons: tuple[str, ...] = quantity("", "", "the one or two rows that decide the verdict")
    items: tuple[CheckItem, ...] = quantity("", "", "the rows at the nominal point")
    robust: tuple[RobustRow, ...] = quantity("", "", "the worst of each row over the corners")
    uncertainty: Uncertainty | None = quantity("", "", "the uncertainties of the corners")
    corners: tuple[Corner, ...] = quantity("", "", "the corners run")
    stability: Any = quantity("", "", "the stability of the loop as run (nominal)")
    rehearsal: Rehearsed = quantity("", "", "the nominal rehearsal's peaks")
    content: Any = quantity("", "", "rate of change and content of the command")
    actuator_capacity: float = quantity("kip", "Appendix 3", "actuator load capacity")
    flow_capacity: float = quantity("in^3/s", "Appendix 3", "servovalve flow capacity")
    peak_displacement: float = quantity("in", "Section 2.1", "peak expected displacement")
    flow_curve: str = quantity("", "", "source of the flow curve used")
    compensation: str = quantity("", "Section 6.4", "compensation rehearsed")
    corners_failed: int = quantity("", "", "corners at which a row fails")

    @property
    def passed(self) -> bool:
        """True when the verdict is ``pass``."""
        return self.verdict == "pass"

    def robust_row(self, name: str) -> RobustRow | None:
        """The robust summary of the row ``name`` (``None`` without ``robust``)."""
        return next((r for r in self.robust if r.name == name), None)

    @property
    def first_to_break(self) -> str:
        """The row with the smallest margin over the corners and its corner, when it fails
        there (empty when every corner passes, or without ``robust``)."""
        worst = min(self.robust, key=lambda r: r.worst_margin, default=None)
        if worst is None or worst.worst_margin >= 0:
            return ""
        return f"{worst.name} at {worst.worst_corner}"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready result: ``verdict``, ``reasons``, ``checks`` (one dict per row, with
        ``worst_value``, ``worst_limit``, ``worst_margin``, ``worst_corner`` and
        ``corners_failed`` when robust), the capacities, stability, rehearsal and content."""
        from .capacity import _number

        rows = []
        for item in self.items:
            d = item.to_dict()
            r = self.robust_row(item.name)
            if r is not None:
                d.update(
                    worst_value=_number(r.worst_value),
                    worst_limit=_number(r.worst_limit),
                    worst_margin=_number(r.worst_margin),
                    worst_corner=r.worst_corner,
                    corners_failed=r.corners_failed,
                )
            rows.append(d)
        out: dict[str, Any] = {
            "verdict": self.verdict,
            "reasons": list(self.reasons),
            "actuator_capacity": self.actuator_capacity,
            "flow_capacity": self.flow_capacity,
            "peak_displacement": self.peak_displacement,
            "flow_curve": self.flow_curve,
            "compensation": self.compensation,
            "checks": rows,
            "stability": self.stability.to_dict(),
            "rehearsal": self.rehearsal.to_dict(),
            "content": self.content.to_dict(),
        }
        if self.uncertainty is not None:
            out["robust"] = {
                "uncertainty": self.uncertainty.to_dict(),
                "corners": len(self.corners),
                "corners_failed": self.corners_failed,
                "first_to_break": self.first_to_break,
            }
        return out

    @classmethod
    def from_dict(cls, data: Any, tables: Any = None) -> GoNoGo:
        """The result from :meth:`to_dict` (``check.json``, or the campaign file's ``check/``
        step): the rows with their robust summaries, the stability, rehearsal and content.

        The corners are made again from the recorded uncertainties (they are not recorded
        one by one); ``command`` is not recorded (empty).
        """
        from .loop import StabilityAssessment

        rows = data.get("checks") or []
        robust = data.get("robust") or {}
        uncertainty = Uncertainty.from_dict(robust["uncertainty"]) if robust else None

        def part(kind: Any, key: str) -> Any:
            value = data.get(key)
            return kind.from_dict(value) if isinstance(value, dict) else None

        from ..force_commands import CommandContent

        return cls(
            command=str(data.get("command", "")),
            verdict=str(data.get("verdict", "")),
            reasons=tuple(data.get("reasons") or ()),
            items=tuple(CheckItem.from_dict(r) for r in rows),
            robust=tuple(RobustRow.from_dict(r) for r in rows if "worst_margin" in r),
            uncertainty=uncertainty,
            corners=uncertainty.corners() if uncertainty is not None else (),
            stability=part(StabilityAssessment, "stability"),
            rehearsal=part(Rehearsed, "rehearsal"),
            content=part(CommandContent, "content"),
            actuator_capacity=_float(data.get("actuator_capacity")),
            flow_capacity=_float(data.get("flow_capacity")),
            peak_displacement=_float(data.get("peak_displacement")),
            flow_curve=str(data.get("flow_curve", "")),
            compensation=str(data.get("compensation", "")),
            corners_failed=int(robust.get("corners_failed", 0)),
        )


def _float(value: Any) -> float:
    """A recorded number (``"inf"``/``"nan"`` written as text) as a float; NaN when absent."""
    return math.nan if value is None else float(value)


def _reasons(items, robust, verdict: str) -> tuple[str, ...]:
    def text(name, value, limit, unit, where=""):
        u = "" if unit == "-" else f" {unit}"
        return f"{name}{where}: {_fmt(value)}{u} against {_fmt(limit)}{u}"

    # causes before consequences: an unstable loop or a wrong header explains the rest
    rank = {i.name: REASON_ORDER.index(i.group) for i in items}
    if verdict == "fail":
        bad = sorted((i for i in items if not i.passed), key=lambda i: (rank[i.name], i.margin))
        return tuple(text(i.name, i.value, i.limit, i.unit) for i in bad[:2])
    if verdict == "marginal":
        units = {i.name: i.unit for i in items}
        bad = sorted(
            (r for r in robust if r.worst_margin < 0),
            key=lambda r: (rank[r.name], r.worst_margin),
        )
        return tuple(
            text(r.name, r.worst_value, r.worst_limit, units[r.name], f" at {r.worst_corner}")
            for r in bad[:2]
        )
    return ()


def _fmt(x: float) -> str:
    return f"{x:.4g}" if math.isfinite(x) else str(x)


def corner_config(cfg: SystemConfig, corner: Corner) -> SystemConfig:
    """The system file as the plant is at ``corner``: supply pressure, leakage and damping."""
    values = copy.deepcopy(cfg.values)
    hyd = values.setdefault("hydraulics", {})
    hyd["supply_pressure"] = (
        cfg.require("hydraulics.supply_pressure", _PURPOSE) * corner.supply_pressure
    )
    values.setdefault("actuator", {})["leakage"] = corner.leakage
    st = values.setdefault("structure", {})
    key = "damping" if "damping" in st else "damping_ratio"
    st[key] = cfg.require(f"structure.{key}", _PURPOSE) * corner.damping
    return from_dict(values, f"{cfg.source} [{corner.label(cfg.require('actuator.leakage'))}]")


def go_no_go(
    cfg: SystemConfig,
    command: Trace,
    *,
    flow: FlowCurve | None = None,
    compensation: str = "nonlinear",
    level: float = 1.0,
    header=None,
    robust: bool = False,
    leakage_range: tuple[float, float] | None = None,
    startup: float = OFFSET_AVERAGING_TIME.value,
    workers: int | None = None,
) -> GoNoGo:
    """The go/no-go of an effective-force command (see the module docstring).

    Parameters
    ----------
    cfg : SystemConfig
        The system file (needs the keys of the capacity check, the stability analysis and
        the simulator).
    command : Trace
        The effective-force command, kip.
    flow : FlowCurve or None
        The identified flow table (checked against K_v by the caller); ``None``: the linear
        K_v x_v for the plant and the compensator.
    compensation : {"nonlinear", "linear", "none"}
        The compensation the DSP will run.
    level : float
        Compensation level, fraction.
    header : path-like or None
        An ``eft_nonlinear.h`` to compare with the system file (and ``flow``).
    robust : bool
        Also run the corners of :class:`Uncertainty`.
    leakage_range : (float, float) or None
        Leakage bounds of the corners, in^3/s/ksi (default ``[uncertainty]``).
    startup : float
        DSP start-up rehearsed before the command, s (Appendix 6: 10 s).
    workers : int or None
        Processes for the corners (default: the CPUs available).
    """
    from ..force_commands import command_content

    table_given = flow is not None
    k_v = cfg.require("servovalve.flow_gain", _PURPOSE)
    nominal_curve = flow if flow is not None else FlowCurve.linear(k_v)
    delay = cfg.require("servovalve.delay", _PURPOSE)
    base = _Case(
        cfg, cfg, command, nominal_curve, nominal_curve, table_given, compensation, level,
        delay, startup, True,
    )  # fmt: skip
    content = command_content(command)
    common = [
        CheckItem(
            "command rate of change",
            content.max_rate,
            content.rate_limit,
            "kip/s",
            "max",
            content.rate_time,
            f"a command within 0-{content.band:g} Hz changes at most 2 pi f peak|u| per second "
            "(Bernstein); faster is a step the servo-system cannot follow (Eq. 4.6, Section 5.1.2)",
            "command",
        ),
        CheckItem(
            f"command energy above {content.band:g} Hz",
            content.energy_above_band,
            MAX_ENERGY_ABOVE_BAND.value,
            "-",
            "max",
            None,
            MAX_ENERGY_ABOVE_BAND.text() + "; the compensation is designed for 0-20 Hz "
            "(Appendix 3, Section 5.4.2)",
            "command",
        ),
    ]
    if header is not None:
        from ..export.header import header_disagreements

        diffs = header_disagreements(header, cfg, flow)
        common.append(
            CheckItem(
                f"DSP header {os.path.basename(os.fspath(header))} matches the system file",
                float(len(diffs)),
                0.0,
                "values",
                "max",
                None,
                "; ".join(diffs) or "every value of the header equals the system file's",
                "DSP header",
            )
        )
    corners: tuple[Corner, ...] = ()
    uncertainty = None
    cases = [base]
    if robust:
        uncertainty = Uncertainty.from_config(cfg, leakage_range)
        corners = uncertainty.corners()
        for c in corners:
            cases.append(
                replace(
                    base,
                    plant_cfg=corner_config(cfg, c),
                    plant_flow=nominal_curve.scaled(c.flow * math.sqrt(c.supply_pressure)),
                    delay=delay + c.delay,
                    advise=False,
                )
            )
    outcomes = _run(cases, workers)
    nominal = outcomes[0]
    items = tuple(nominal.items) + tuple(common)
    robust_rows: tuple[RobustRow, ...] = ()
    failed_at = np.zeros(len(corners), dtype=bool)
    if robust:
        cl0 = cfg.require("actuator.leakage", _PURPOSE)
        rows = []
        for j, item in enumerate(nominal.items):
            worst = None
            flags = []
            for c, out in zip(corners, outcomes[1:], strict=True):
                ci = out.items[j]
                m = margin(ci.value, ci.limit, ci.kind)
                flags.append(m >= 0)
                if worst is None or m < worst[0]:
                    worst = (m, ci, c)
            assert worst is not None
            m, ci, c = worst
            rows.append(
                RobustRow(item.name, ci.value, ci.limit, m, c.label(cl0), flags.count(False))
            )
            failed_at |= ~np.array(flags)
        for item in common:  # the same at every corner
            rows.append(
                RobustRow(
                    item.name,
                    item.value,
                    item.limit,
                    item.margin,
                    "every corner",
                    0 if item.passed else len(corners),
                )
            )
            if not item.passed:
                failed_at[:] = True
        robust_rows = tuple(rows)
    if not all(i.passed for i in items):
        verdict = "fail"
    elif any(r.worst_margin < 0 for r in robust_rows):
        verdict = "marginal"
    else:
        verdict = "pass"
    result = GoNoGo(
        command=command.provenance.source,
        verdict=verdict,
        reasons=_reasons(items, robust_rows, verdict),
        items=items,
        robust=robust_rows,
        uncertainty=uncertainty,
        corners=corners,
        stability=nominal.stability,
        rehearsal=nominal.rehearsed,
        content=content,
        actuator_capacity=nominal.extra["actuator_capacity"],
        flow_capacity=nominal.extra["flow_capacity"],
        peak_displacement=nominal.extra["peak_displacement"],
        flow_curve=nominal_curve.provenance.source if table_given else "linear K_v",
        compensation=compensation,
        corners_failed=int(failed_at.sum()),
    )
    return result


def _run(cases: list[_Case], workers: int | None) -> list[_Outcome]:
    """Evaluate the cases: the first here, the others in parallel processes."""
    first = _evaluate(cases[0])
    rest = cases[1:]
    if not rest:
        return [first]
    n = workers or min(len(rest), len(os.sched_getaffinity(0)))
    if n <= 1:
        return [first, *(_evaluate(c) for c in rest)]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=n) as pool:
        return [first, *pool.map(_evaluate, rest, chunksize=max(1, len(rest) // (4 * n)))]


__all__ = [
    "REASON_ORDER",
    "VERDICTS",
    "Corner",
    "GoNoGo",
    "Rehearsed",
    "RobustRow",
    "Uncertainty",
    "corner_config",
    "go_no_go",
]
