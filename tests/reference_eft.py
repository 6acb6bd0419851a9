"""An independent reference simulator of an EFT test, written only for the tests.

It integrates the same Chapter 3 equations as ``eftcli.simulate`` but shares none of its
code, and it differs from it wherever a real lab differs from our model, so that the
post-test analysis (``eftcli.posttest``) can be shown not to depend on our simulator's
numerical details:

* integrator: adaptive Dormand-Prince 5(4) with error control between DSP samples
  (``eftcli.simulate`` uses fixed-step RK4);
* friction: Coulomb friction smoothed as ``F_c tanh(x'/v_eps)`` and the constant leakage as
  ``Q_c tanh(P_L/p_eps)`` (``eftcli.simulate``: sticking friction, a sign switch);
* DSP (Section 6.4, Appendix 6): the command passes through the DSP (``dac_1 = spool*Kfix +
  cmd*factor``), so the controller sees the whole command as a 2 kHz zero-order hold; the
  DSP outputs 0 V while it averages its inputs' offsets (``ii > 10/DT``) and subtracts those
  averages afterwards; ``eftcli.simulate`` feeds the command continuously and starts at once;
* sensors: a recorder (sample and hold of every channel at ``rate``) writing volts with
  offsets, white noise and a polarity per channel, and a record that starts ``shift``
  samples late with respect to its own time column (the misalignment a lab sees between a
  recorder and the signal generator).

Equations (thesis numbers): controller Eq. 3.1 with the +-10 V limits of Fig. 3.3;
pilot stage and spool Eqs. 3.3-3.7; flow Eq. 3.24 with the piecewise-linear curve;
actuator Eq. 3.37 with the constant leakage of Section 7.1.1; structure Eq. 3.38 with
the precompressed spring of Section 4.4; phase lead Eq. 6.4 with T_ld = (T_d - G_d/G_p) /
(1 - alpha).  Units: kip, in, s, ksi, in^3/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

# Dormand-Prince 5(4) tableau
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = np.array(
    [
        [0, 0, 0, 0, 0, 0],
        [1 / 5, 0, 0, 0, 0, 0],
        [3 / 40, 9 / 40, 0, 0, 0, 0],
        [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
        [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
    ]
)
_B5 = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
_B4 = np.array([5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])


@dataclass(frozen=True)
class Plant:
    """Physical parameters of the test system (kip, in, s, ksi, in^3/s)."""

    mass: float
    damping: float
    stiffness: float
    stiffness_2: float
    precompression: float
    friction: float
    area: float
    compressibility: float
    leakage: float
    constant_leakage: float
    supply_pressure: float
    pilot_flow_gain: float
    pilot_time_constant: float
    spool_area: float
    lvdt_gain: float
    max_stroke: float
    p_gain: float
    d_gain: float
    force_conversion: float
    flow_spool: tuple
    flow_flow: tuple

    @classmethod
    def table_4_1(cls, flow_spool, flow_flow, **changes) -> Plant:
        """The cart of Table 4.1 (the values of pipelines/sdof-cart/system.toml, typed here)."""
        values = dict(
            mass=15.5 / 386.1,
            damping=0.024,
            stiffness=3.96,
            stiffness_2=2.0,
            precompression=1.0,
            friction=0.006,
            area=12.73,
            compressibility=12.73 * 10.0 / (4 * 100.0),
            leakage=5.5,
            constant_leakage=0.0,
            supply_pressure=2.65,
            pilot_flow_gain=0.644,
            pilot_time_constant=0.0014,
            spool_area=0.3044,
            lvdt_gain=90.91,
            max_stroke=0.11,
            p_gain=0.8059,
            d_gain=0.0002,
            force_conversion=0.25,
            flow_spool=tuple(float(s) for s in flow_spool),
            flow_flow=tuple(float(q) for q in flow_flow),
        )
        values.update(changes)
        return cls(**values)

    @property
    def valve_delay(self) -> float:
        """T_d = A_v / (K_3 K_vp), s (Eq. 4.6)."""
        return self.spool_area / (self.lvdt_gain * self.pilot_flow_gain)


@dataclass(frozen=True)
class Dsp:
    """What the DSP was compiled with (Appendix 6)."""

    flow_spool: tuple
    flow_flow: tuple
    delay: float = 0.0052  # s: the servovalve delay it compensates (Tl_DEF + G_d/G_p)
    level: float = 1.0
    alpha: float = 0.1
    period: float = 0.0005
    valve_gain: float = 0.1
    p_gain: float = 0.8059
    d_gain: float = 0.0002
    area: float = 12.73
    supply_pressure: float = 2.65
    command_factor: float = 1.0  # Appendix 6 writes cmd*1.02
    velocity_sensitivity: float = 0.196
    force_conversion: float = 0.25
    averaging_time: float = 10.0  # s of offset averaging (ii > 10/DT)


@dataclass(frozen=True)
class Recorder:
    """The data acquisition: sample rate, volts per unit, offsets, noise and polarity."""

    rate: float = 200.0
    shift: int = 2  # samples the record starts late against its time column
    noise: float = 0.01  # RMS, fraction of each channel's peak volts
    offsets: dict = field(
        default_factory=lambda: {
            "command": 0.004,
            "force": -0.03,
            "displacement": 0.05,
            "velocity": 0.02,
            "spool": -0.015,
        }
    )
    polarity: dict = field(
        default_factory=lambda: {
            "command": 1.0,
            "force": -1.0,
            "displacement": 1.0,
            "velocity": -1.0,
            "spool": 1.0,
        }
    )
    seed: int = 3


@njit(cache=True)
def _interp(x, xs, ys):
    if x <= xs[0]:
        return ys[0]
    n = xs.size
    if x >= xs[n - 1]:
        return ys[n - 1]
    i = np.searchsorted(xs, x) - 1
    return ys[i] + (x - xs[i]) * (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])


@njit(cache=True)
def _rhs(y, uv, p, fs, fq, dy):
    # p: m c k k2 xb fc A Ka Cl Qc Ps Kvp tau Av K3 xvmax Gp Gd CF
    m, c, k, k2, xb, fc = p[0], p[1], p[2], p[3], p[4], p[5]
    a, ka, cl, qc, ps = p[6], p[7], p[8], p[9], p[10]
    kvp, tau, av, k3, xvm, gp, gd, cf = p[11], p[12], p[13], p[14], p[15], p[16], p[17], p[18]
    x, v, pl, xv, qp = y[0], y[1], y[2], y[3], y[4]
    ax = abs(x)
    fsp = k * x if ax <= xb else math.copysign(k * xb + k2 * (ax - xb), x)
    dy[0] = v
    dy[1] = (a * pl - c * v - fsp - fc * math.tanh(v / 0.01)) / m
    q = _interp(xv, fs, fq)
    s = 1.0 - pl / ps if xv >= 0.0 else 1.0 + pl / ps
    ql = q * math.sqrt(s) if s > 0.0 else 0.0
    dpl = (ql - cl * pl - a * v - qc * math.tanh(pl / 2e-4)) / ka
    dy[2] = dpl
    e = uv - cf * a * pl
    vv = gp * e - gd * cf * a * dpl
    if vv > 10.0:
        vv = 10.0
    elif vv < -10.0:
        vv = -10.0
    dy[4] = (kvp * (vv - k3 * xvm * xv) - qp) / tau
    dx = qp / (av * xvm)
    if (xv >= 1.0 and dx > 0.0) or (xv <= -1.0 and dx < 0.0):
        dx = 0.0
    dy[3] = dx


@njit(cache=True)
def _integrate(y, uv, h0, t_span, p, fs, fq, ca, aa, b5, b4, scale):
    """Advance y over t_span with adaptive DOPRI5; returns the last accepted step."""
    k = np.zeros((7, 5))
    yt = np.zeros(5)
    y5 = np.zeros(5)
    t = 0.0
    h = min(h0, t_span)
    while t < t_span * (1 - 1e-12):
        h = min(h, t_span - t)
        _rhs(y, uv, p, fs, fq, k[0])
        for st in range(1, 7):
            for i in range(5):
                acc = 0.0
                for j in range(st):
                    acc += aa[st, j] * k[j, i]
                yt[i] = y[i] + h * acc
            _rhs(yt, uv, p, fs, fq, k[st])
        err = 0.0
        for i in range(5):
            s5 = 0.0
            s4 = 0.0
            for st in range(7):
                s5 += b5[st] * k[st, i]
                s4 += b4[st] * k[st, i]
            y5[i] = y[i] + h * s5
            tol = 1e-9 * scale[i] + 1e-6 * abs(y5[i])
            e = h * (s5 - s4) / tol
            err = max(err, abs(e))
        if err <= 1.0:
            t += h
            for i in range(5):
                y[i] = y5[i]
            if y[3] > 1.0:
                y[3] = 1.0
            elif y[3] < -1.0:
                y[3] = -1.0
            fac = 5.0 if err == 0.0 else min(5.0, 0.9 * err**-0.2)
        else:
            fac = max(0.2, 0.9 * err**-0.2)
        h *= fac
    return h


@njit(cache=True)
def _run(
    p, fs, fq, dsp, cfs, cfq, cmd_v, nper, every, noise_dsp, ca, aa, b5, b4, scale, out, n_avg
):
    """Integrate nper DSP periods; record [x, v, P_L, x_v, uv] every ``every`` periods."""
    y = np.zeros(5)
    # dsp: T level A Ps Ks Gp c_cur c_in c_out factor Sv CF Kvp Gd tau
    period, level, a, ps, ks, gp = dsp[0], dsp[1], dsp[2], dsp[3], dsp[4], dsp[5]
    c_cur, c_in, c_out, factor, sv, cf = dsp[6], dsp[7], dsp[8], dsp[9], dsp[10], dsp[11]
    kvp, gd, tau = dsp[12], dsp[13], dsp[14]
    uv = 0.0
    h = period / 4
    u_prev = 0.0
    y_prev = 0.0
    offs = np.zeros(4)
    n_out = 0
    for kp in range(nper):
        # recorder: sample and hold of every channel at this instant
        if kp % every == 0 and n_out < out.shape[0]:
            out[n_out, 0] = y[0]
            out[n_out, 1] = y[1]
            out[n_out, 2] = y[2]
            out[n_out, 3] = y[3]
            out[n_out, 4] = cmd_v[kp]
            n_out += 1
        # DSP inputs in volts (with the sensors' offsets and noise)
        v_cmd = cmd_v[kp] + noise_dsp[kp, 0]
        v_vel = sv * y[1] + noise_dsp[kp, 1]
        v_spo = 10.0 * y[3] + noise_dsp[kp, 2]
        v_load = cf * a * y[2] + noise_dsp[kp, 3]
        if kp < n_avg:  # offset averaging: the DSP outputs nothing yet
            offs[0] += v_cmd / n_avg
            offs[1] += v_vel / n_avg
            offs[2] += v_spo / n_avg
            offs[3] += v_load / n_avg
            new_uv = 0.0
        else:
            cmd = v_cmd - offs[0]
            vel = (v_vel - offs[1]) / sv
            spo = v_spo - offs[2]
            lpres = (v_load - offs[3]) / cf / a
            flow = level * a * vel
            r = 1.0 - lpres / ps if spo > 0.0 else 1.0 + lpres / ps
            flow = flow / math.sqrt(max(r, 0.01))
            req = _interp(flow, cfq, cfs)
            yk = c_cur * req + c_in * u_prev + c_out * y_prev
            u_prev = req
            y_prev = yk
            new_uv = yk / ks / gp + cmd * factor
        new_uv = min(10.0, max(-10.0, new_uv))
        # the D gain acts on the held step of the DSP output (Eq. 3.1): an impulse
        y[4] += kvp * gd * (new_uv - uv) / tau
        uv = new_uv
        h = _integrate(y, uv, h, period, p, fs, fq, ca, aa, b5, b4, scale)
        for i in range(5):
            if not math.isfinite(y[i]):
                return n_out
    return n_out


@dataclass(frozen=True)
class ReferenceTest:
    """A recorded test of the reference simulator: volts columns and the truth."""

    time: np.ndarray
    volts: dict
    truth: dict
    start: float  # s of record time at which the command starts (without the shift)

    def write_csv(self, path) -> None:
        cols = ["time", *self.volts]
        data = np.column_stack([self.time, *self.volts.values()])
        header = ",".join(f"{c} [V]" if c != "time" else "time [s]" for c in cols)
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.7g")


def run_reference(
    plant: Plant,
    dsp: Dsp,
    command: np.ndarray,
    command_dt: float,
    *,
    recorder: Recorder | None = None,
    lead_in: float | None = None,
    tail: float = 3.0,
    displacement_conversion: float = 2.0,
    velocity_sensitivity: float = 0.196,
) -> ReferenceTest:
    """Simulate a test and record it.

    The signal generator plays ``command`` (kip, at ``command_dt``) starting ``lead_in``
    seconds after the DSP was switched on (default: its averaging time plus 0.5 s); the
    record runs from switch-on to ``tail`` seconds after the command ends.
    """
    rec = recorder or Recorder()
    period = dsp.period
    lead = dsp.averaging_time + 0.5 if lead_in is None else lead_in
    n_lead = int(round(lead / period))
    t_cmd = np.arange(command.size) * command_dt
    n_cmd = int(round(t_cmd[-1] / period))
    tk = np.arange(n_cmd + 1) * period
    cmd_kip = np.interp(tk, t_cmd, command)
    n_tail = int(round(tail / period))
    cmd_v = np.concatenate([np.zeros(n_lead), cmd_kip, np.zeros(n_tail)]) * dsp.force_conversion
    nper = cmd_v.size
    every = int(round(1.0 / (rec.rate * period)))
    rng = np.random.default_rng(rec.seed)
    # DSP-side noise: small (the DSP sees the sensors before the recorder's own noise)
    nz = np.zeros((nper, 4))
    nz[:, 1] = 0.002 * rng.standard_normal(nper)
    nz[:, 2] = 0.002 * rng.standard_normal(nper)
    nz[:, 3] = 0.002 * rng.standard_normal(nper)
    nz += np.array([0.003, -0.01, 0.02, 0.015])  # the DSP's input offsets (it removes them)
    t_d = dsp.delay
    t_ld = (t_d - dsp.d_gain / dsp.p_gain) / (1 - dsp.alpha)
    den = period + 2 * dsp.alpha * t_ld
    c_cur, c_in = (period + 2 * t_ld) / den, (period - 2 * t_ld) / den
    c_out = -(period - 2 * dsp.alpha * t_ld) / den
    dvec = np.array(
        [
            period,
            dsp.level,
            dsp.area,
            dsp.supply_pressure,
            dsp.valve_gain,
            dsp.p_gain,
            c_cur,
            c_in,
            c_out,
            dsp.command_factor,
            dsp.velocity_sensitivity,
            dsp.force_conversion,
            plant.pilot_flow_gain,
            plant.d_gain,
            plant.pilot_time_constant,
        ]
    )
    pvec = np.array(
        [
            plant.mass,
            plant.damping,
            plant.stiffness,
            plant.stiffness_2,
            plant.precompression,
            plant.friction,
            plant.area,
            plant.compressibility,
            plant.leakage,
            plant.constant_leakage,
            plant.supply_pressure,
            plant.pilot_flow_gain,
            plant.pilot_time_constant,
            plant.spool_area,
            plant.lvdt_gain,
            plant.max_stroke,
            plant.p_gain,
            plant.d_gain,
            plant.force_conversion,
        ]
    )
    out = np.zeros((nper // every + 1, 5))
    n_avg = int(round(dsp.averaging_time / period))
    scale = np.array([1.0, 10.0, 1.0, 0.1, 0.3])
    n = _run(
        pvec,
        np.array(plant.flow_spool),
        np.array(plant.flow_flow),
        dvec,
        np.array(dsp.flow_spool),
        np.array(dsp.flow_flow),
        cmd_v,
        nper,
        every,
        nz,
        _C,
        _A,
        _B5,
        _B4,
        scale,
        out,
        n_avg,
    )
    out = out[:n]
    x, v, pl, xv, cv = out.T
    volts = {
        "command": cv,
        "force": plant.force_conversion * plant.area * pl,
        "displacement": displacement_conversion * x,
        "velocity": velocity_sensitivity * v,
        "spool": 10.0 * xv,
    }
    # the recorder: polarity, offsets, noise; the record starts `shift` samples late
    recorded = {}
    for name, s in volts.items():
        sig = rec.polarity[name] * s
        noise = rec.noise * float(np.max(np.abs(sig))) * rng.standard_normal(sig.size)
        recorded[name] = (sig + rec.offsets[name] + noise)[rec.shift :]
    m = next(iter(recorded.values())).size
    time = np.arange(m) / rec.rate
    truth = {
        "valve_delay": plant.valve_delay,
        "dsp_delay": dsp.delay,
        "p_gain": plant.p_gain,
        "constant_leakage": plant.constant_leakage,
        "command_start": n_lead * period - rec.shift / rec.rate,
    }
    return ReferenceTest(time, recorded, truth, n_lead * period)


def mapping_toml(rec: Recorder, *, test_id: str = "reference") -> str:
    """The test file that maps the reference recorder's volts columns to roles."""
    lines = ["[test]", f'id = "{test_id}"', "", "[channels]"]
    for name in ("command", "force", "displacement", "velocity", "spool"):
        pol = int(rec.polarity[name])
        lines.append(f'{name} = {{ column = "{name}", unit = "V", polarity = {pol} }}')
    return "\n".join(lines) + "\n"
