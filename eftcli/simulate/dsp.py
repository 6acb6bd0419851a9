"""The DSP's velocity feedback compensation, sample by sample (Section 6.4, Appendix 6).

Each DSP sample (period T, 0.5 ms in the thesis) takes the structural velocity x' (in/s),
the spool opening x_v (fraction) and the measured force F (kip) and computes:

1. the compensation flow ``Q_c = level * A x'`` (Section 5.3; ``level`` scales it, e.g. 93%
   in Section 8.5.2);
2. ``linear``: the spool opening ``Q_c / K_v`` (Eq. 5.5); ``nonlinear``: the load-pressure
   correction ``Q_c / sqrt(1 - sign(x_v) P_L / P_s)`` with ``P_L = F / A`` (Section 5.5.2),
   then the inverse of the piecewise-linear flow curve by linear interpolation (Section 6.4);
3. the discrete phase lead ``y_k = c_cur u_k + c_in u_{k-1} + c_out y_{k-1}`` (Eq. 6.4) with
   T_ld = (T_d - G_d / G_p) / (1 - alpha) (Eq. 5.6 with the controller lead of Section 5.4.1;
   :func:`eftcli.design.compensation.lead_time`);
4. division by ``K_s G_p`` (``Kfix = 1/Ks/Gp`` of Appendix 6): the compensation voltage V_c
   added to the command voltage and held until the next sample (zero-order hold).

Beyond the flow table the required opening is held at +-1 (the thesis's ``lookup()``
returned 0 there, silently dropping the compensation); such samples are counted as
``saturated``.  The same compiled routine (:func:`eftcli.simulate.kernel.dsp_step`) runs
inside the simulator, so this is the single implementation of the algorithm.

Two parts of the Appendix 6 listing are not modelled here:

How the simulator treats the rest of the Appendix 6 listing:

* **Start-up and offset removal.**  The DSP averages its four inputs (command, velocity,
  spool, load) over the first 10 s, outputting 0 V (so the servo-controller holds the
  actuator in force control with zero command and no compensation), and subtracts these
  averages from every later sample (``adc_i_i``; Section 6.4: the spool signal "always
  contained offsets").  A simulation given ``startup`` (s; ``eft simulate`` and ``eft check``
  use :data:`eftcli.limits.OFFSET_AVERAGING_TIME`) does the same: :attr:`DspParams.startup_samples`
  DSP samples of averaging with zero output, the command played after them, the averages
  removed from the velocity, spool and force samples afterwards.  The simulated sensors have
  no offsets of their own (their noise has zero mean), so a real offset, which would flip
  the sign test near x_v = 0, is not represented.
* **Command factor.**  The listing writes ``dac_1 = spool*Kfix + cmd*1.02``: the command is
  passed on 2% larger, offsetting small constant leakages (Section 7.1.1).  Here the
  command is multiplied by the simulation's ``command_gain`` (default 1; the system file's
  ``[compensation] command_factor`` in ``eft simulate`` and ``eft check``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import OptionError

MODES = ("none", "linear", "nonlinear")


@dataclass(frozen=True)
class DspParams:
    """Constants of the DSP compensation.

    Attributes
    ----------
    mode : str
        ``"none"``, ``"linear"`` or ``"nonlinear"``.
    level : float
        Compensation level, fraction (1 = full compensation).
    area : float
        Piston area A, in^2.
    p_gain : float
        Controller P gain G_p, -.
    valve_gain : float
        Valve gain K_s, 1/V.
    supply_pressure : float
        P_s, ksi.
    flow_gain : float
        Initial no-load flow gain K_v, in^3/s (linear mode).
    flow_spool, flow_flow : tuple of float
        The compensator's flow curve: spool (fraction) and flow (in^3/s) (nonlinear mode).
    c_cur, c_in, c_out : float
        Phase-lead coefficients of Eq. (6.4), -.
    sample_period : float
        DSP sample period T, s.
    lead_time : float
        T_ld used for the coefficients, s.
    startup_samples : int
        DSP samples of offset averaging before the compensation acts (output 0 meanwhile;
        Appendix 6), -.
    """

    mode: str
    level: float
    area: float
    p_gain: float
    valve_gain: float
    supply_pressure: float
    flow_gain: float
    flow_spool: tuple[float, ...]
    flow_flow: tuple[float, ...]
    c_cur: float
    c_in: float
    c_out: float
    sample_period: float
    lead_time: float
    startup_samples: int = 0

    @classmethod
    def from_config(
        cls, cfg, flow=None, mode: str = "nonlinear", level: float = 1.0, delay: float | None = None
    ) -> DspParams:
        """Build the DSP constants from a system file.

        Parameters
        ----------
        cfg : eftcli.config.SystemConfig
            Needs ``actuator.area``, ``controller.p_gain``, ``servovalve.gain``,
            ``servovalve.flow_gain``, ``servovalve.delay`` (or ``delay``),
            ``compensation.alpha``, ``compensation.sample_period`` and, for the nonlinear
            mode, ``hydraulics.supply_pressure``.
        flow : eftcli.flowtable.FlowCurve or None
            The compensator's flow curve (nonlinear mode); ``None`` uses the linear K_v x_v.
        mode : str
            ``"none"``, ``"linear"`` or ``"nonlinear"``.
        level : float
            Compensation level, fraction (> 0).
        delay : float or None
            Servovalve delay T_d the compensator assumes, s (default: the system file's).
        """
        from ..design.compensation import lead_coefficients, lead_time
        from ..flowtable import FlowCurve

        if mode not in MODES:
            raise OptionError(f"unknown compensation {mode!r}; choose one of {', '.join(MODES)}")
        if not (np.isfinite(level) and level > 0):
            raise OptionError(f"compensation level must be positive, got {level!r}")
        purpose = f"{mode} compensation"
        period = cfg.require("compensation.sample_period", purpose)
        if mode == "none":
            z = (0.0, 0.0, 0.0)
            return cls(
                "none",
                0.0,
                1.0,
                1.0,
                1.0,
                1.0,
                1.0,
                (-1.0, 0.0, 1.0),
                (-1.0, 0.0, 1.0),
                *z,
                period,
                0.0,
            )
        kv = cfg.require("servovalve.flow_gain", purpose)
        ps = cfg.require("hydraulics.supply_pressure", purpose) if mode == "nonlinear" else 1.0
        curve = FlowCurve.linear(kv) if flow is None else flow
        t_ld = lead_time(cfg, delay)
        c_cur, c_in, c_out = lead_coefficients(
            t_ld, cfg.require("compensation.alpha", purpose), period
        )
        return cls(
            mode=mode,
            level=float(level),
            area=cfg.require("actuator.area", purpose),
            p_gain=cfg.require("controller.p_gain", purpose),
            valve_gain=cfg.require("servovalve.gain", purpose),
            supply_pressure=ps,
            flow_gain=kv,
            flow_spool=tuple(float(s) for s in curve.spool),
            flow_flow=tuple(float(q) for q in curve.flow),
            c_cur=c_cur,
            c_in=c_in,
            c_out=c_out,
            sample_period=period,
            lead_time=t_ld,
        )

    def packed(self) -> np.ndarray:
        """Parameters in the order the compiled :func:`~eftcli.simulate.kernel.dsp_step` reads."""
        return np.array(
            [
                float(MODES.index(self.mode)),
                self.level,
                self.area,
                self.p_gain,
                self.valve_gain,
                self.supply_pressure,
                self.flow_gain,
                self.c_cur,
                self.c_in,
                self.c_out,
                float(self.startup_samples),
            ]
        )

    def curve(self) -> tuple[np.ndarray, np.ndarray]:
        """The compensator's flow curve as (spool, flow) arrays."""
        return np.array(self.flow_spool), np.array(self.flow_flow)

    def to_dict(self) -> dict:
        """JSON-ready constants (units: see the attributes)."""
        return {
            "mode": self.mode,
            "level": self.level,
            "area": self.area,
            "p_gain": self.p_gain,
            "valve_gain": self.valve_gain,
            "supply_pressure": self.supply_pressure,
            "flow_gain": self.flow_gain,
            "lead_time": self.lead_time,
            "lead_coefficients": {"c_cur": self.c_cur, "c_in": self.c_in, "c_out": self.c_out},
            "sample_period": self.sample_period,
            "startup_samples": self.startup_samples,
            "flow_curve": {"spool": list(self.flow_spool), "flow": list(self.flow_flow)},
        }


@dataclass(frozen=True)
class DspOutput:
    """Result of :func:`compensation_series`.

    Attributes
    ----------
    compensation : numpy.ndarray
        Compensation voltage V_c added to the command voltage, V (one per sample).
    saturated : int
        Number of samples whose required flow lay beyond the flow table (or, in the linear
        mode, whose required opening exceeded +-1).
    """

    compensation: np.ndarray
    saturated: int


def compensation_series(params: DspParams, command, velocity, spool, force) -> DspOutput:
    """Run the DSP algorithm over sampled inputs (all at the DSP period).

    Parameters
    ----------
    params : DspParams
    command : array
        Force command, kip (read by the DSP; it does not enter the compensation).
    velocity : array
        Structural velocity x', in/s.
    spool : array
        Spool opening x_v, fraction.
    force : array
        Measured force F, kip.

    Returns
    -------
    DspOutput
    """
    from . import kernel

    # writable copies: the compiled routine is specialised (and cached) for writable arrays
    arrays = [np.array(a, dtype=float) for a in (command, velocity, spool, force)]
    sizes = {a.size for a in arrays}
    if len(sizes) != 1 or any(a.ndim != 1 for a in arrays):
        raise OptionError(
            f"command, velocity, spool and force must be 1-D of equal length, got {sorted(sizes)}"
        )
    out = np.zeros(arrays[0].size)
    fs, fq = params.curve()
    nsat = kernel.dsp_series(params.packed(), fs, fq, *arrays, out)
    out.setflags(write=False)
    return DspOutput(out, int(nsat))
