"""The compiled time stepper of the test-system model (numba, compiled once and cached).

This module imports numba at its top, so it is itself imported only inside the functions
that run a simulation (``eft --help`` never loads it).  Everything here works on plain
float arrays; :mod:`eftcli.simulate.model` packs the parameters (index map
:data:`eftcli.simulate.model.P`) and :mod:`eftcli.simulate` wraps the results.

Integration: classical fourth-order Runge-Kutta with a fixed step ``h = T / nsub`` that
divides the DSP sample period T, so the zero-order-hold steps of the compensation signal
and the command's sample points fall on step boundaries.  Non-smooth parts are handled
between steps: the spool end stops (clip to [-1, 1]), the sticking Coulomb friction of
Fig. 3.8 and the committed state of the hysteretic spring.

States ``y = [x, x', P_L, x_v, Q_vp]``: displacement (in), velocity (in/s), load pressure
(ksi), spool opening (fraction) and pilot flow (in^3/s).

Speed: the states, the parameters and the DSP's state live in local scalars (the packed
parameter arrays are unpacked once into tuples, :func:`deriv` takes and returns scalars), so
the compiled loop keeps them in registers instead of reloading them from arrays that the
output could alias; ``benchmarks/bench_simulate.py`` compares it with a plain one-function
loop of the same equations (``benchmarks/floor_kernel.py``).

Compilation time (paid once; afterwards the machine code is loaded from numba's cache,
see :mod:`eftcli.simulate.warmup`) is kept short by design: few jitted functions, the four
RK4 stages through one call site of :func:`deriv`, no array allocation inside the kernel
(the caller passes the output array), float mode codes instead of ``int()`` conversions,
``error_model="numpy"`` (no ZeroDivisionError branches; a division by zero gives a
non-finite state, reported as :data:`NOT_FINITE`), no Python wrappers for the helpers
that are only called from compiled code, and a ``general`` argument (``None`` or an
array) that lets numba prune, at compile time, the branches a run does not need: force
control of the structure (with the DSP compensation) and the other control modes are two
specialisations, each compiled when first used.  Every array argument must be writable
(a read-only array would be another specialisation).

The structure's spring and friction are the helpers of :mod:`eftcli.sdof_kernel` (one
definition for every integrator of Eq. 3.38).  numba's cache checks only this file, not
those helpers nor the :mod:`eftcli.limits` value frozen in here; :mod:`eftcli.jit`
flushes this module's cached kernels when any of these sources changed (:data:`SOURCES`).
"""

from __future__ import annotations

import math

import numpy as np

from .. import limits, sdof_kernel
from ..jit import key_on_sources, njit
from ..limits import SIGNAL_RANGE
from ..sdof_kernel import friction_force, spring_commit, spring_trial, sticks

# parameter indices (must match eftcli.simulate.model.PARAM_NAMES)
_M, _C, _K, _FC, _SPRING, _K2, _XB = 0, 1, 2, 3, 4, 5, 6
_A, _KA, _CL, _QC, _PS = 7, 8, 9, 10, 11
_VALVE, _TAU, _KVP, _AV, _K3, _XVMAX, _KS, _GP, _GD, _CONV, _CONTROL, _LOAD = (
    12,
    13,
    14,
    15,
    16,
    17,
    18,
    19,
    20,
    21,
    22,
    23,
)

# DSP parameter indices (must match eftcli.simulate.dsp.DspParams.packed)
_D_MODE, _D_LEVEL, _D_AREA, _D_GP, _D_KS, _D_PS, _D_KV, _D_CCUR, _D_CIN, _D_COUT = range(10)
_D_START = 10  # DSP samples of offset averaging before the compensation acts (Appendix 6)

VLIM = SIGNAL_RANGE.value  # V, limit check of Fig. 3.3 (a float global numba freezes)

#: numba options of the functions called from Python, and of the helpers called only from
#: compiled code (no Python wrappers: less to compile).
_ENTRY = {"cache": True, "error_model": "numpy"}
_HELPER = {**_ENTRY, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}

# status codes of simulate_kernel
OK, NOT_FINITE, RUNAWAY = 0, 1, 2


@njit(**_HELPER)
def interp(x, xs, ys):
    """Piecewise-linear interpolation of (xs, ys) at x, holding the end values beyond."""
    n = xs.size
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    return ys[lo] + (x - xs[lo]) * (ys[hi] - ys[lo]) / (xs[hi] - xs[lo])


@njit(**_HELPER)
def spring_force(x, prm, xc, zc):
    """Restoring force f_s(x), kip, from the committed state (xc, zc) of the spring: the one
    definition of :func:`eftcli.sdof_kernel.spring_trial` (linear, precompressed of Section
    4.4, bilinear hysteretic of Chapter 8) with the plant's packed parameters."""
    return spring_trial(x, prm[_SPRING], prm[_K], prm[_K2], prm[_XB], xc, zc)[0]


@njit(**_ENTRY)
def spring_series(prm, x):
    """Spring force along a displacement path x (in), kip (for tests and static loading)."""
    out = np.empty(x.size)
    xc, zc = 0.0, 0.0
    for i in range(x.size):
        out[i] = spring_force(x[i], prm, xc, zc)
        zc = spring_commit(x[i], prm[_SPRING], prm[_XB], xc, zc)
        xc = x[i]
    return out


@njit(**_HELPER)
def deriv(x, xd, pl, xv, q, u, du, vc, prm, fs, fq, stuck, xc, zc, general):
    """Time derivatives of the states ``(x, x', P_L, x_v, Q_vp)`` and what the output records.

    u, du : command and its time derivative (kip and kip/s in force control, in and in/s in
    displacement control, V and V/s for the open-loop valve test); vc : compensation
    voltage (V, zero-order hold, added to the command voltage, Section 6.4).  general :
    ``None`` for force control of the structure (the branches of the other control modes
    and loads are then pruned at compile time), any array otherwise.

    Returns ``(x', x'', P_L', x_v', Q_vp', v, x_v, F, a, Q_L)``: the five derivatives, the
    valve command v (V), the spool opening (the gain model's x_v = K_s v), the actuator
    force F (kip), the structure's acceleration a (in/s^2, 0 unless it is loaded) and the
    load flow Q_L (in^3/s).  Scalars in and out: the integrator keeps the states in
    registers (no array traffic in the inner loop).
    """
    control = prm[_CONTROL]
    load = prm[_LOAD]
    valve = prm[_VALVE]
    a = prm[_A]
    d0 = d1 = d2 = d3 = d4 = 0.0
    force = a * pl
    if general is not None and (load != 0.0 or control == 3.0):
        force = 0.0
    # -- structure (Eq. 3.38 with Fig. 3.8 sticking friction) / unloaded piston -------------
    acc = 0.0
    v = 0.0
    duv = 0.0
    if general is None or load == 0.0:
        if not stuck:
            fnet = force - prm[_C] * xd - spring_force(x, prm, xc, zc)
            acc = (fnet - friction_force(xd, fnet, prm[_FC])) / prm[_M]
            d0 = xd
            d1 = acc
    # -- controller (Eq. 3.1) and the spool for the gain model -------------------------------
    conv = prm[_CONV]
    if general is None or control == 0.0:
        uv = conv * u + vc
        duv = conv * du
        if uv > VLIM:
            uv, duv = VLIM, 0.0
        elif uv < -VLIM:
            uv, duv = -VLIM, 0.0
        e = uv - conv * force
    elif control == 1.0:
        e = conv * (u - x)
    elif control == 2.0:
        e = u
    else:
        e = 0.0
    if valve == 2.0:
        v = prm[_GP] * e  # Eq. 3.46
        if v > VLIM:
            v = VLIM
        elif v < -VLIM:
            v = -VLIM
        xv = prm[_KS] * v  # Eq. 3.47
        if xv > 1.0:
            xv = 1.0
        elif xv < -1.0:
            xv = -1.0
    ql = 0.0
    if general is None or (control != 3.0 and load != 2.0):
        # load flow Q_L = Q(x_v) sqrt(1 - sign(x_v) P_L / P_s) (Eq. 3.24); unloaded: Q(x_v)
        ql = interp(xv, fs, fq)
        if general is None or load == 0.0:
            r = 1.0
            if xv > 0.0:
                r = 1.0 - pl / prm[_PS]
            elif xv < 0.0:
                r = 1.0 + pl / prm[_PS]
            ql = ql * math.sqrt(r) if r > 0.0 else 0.0
    # -- actuator (Eq. 3.37 + constant leakage of Section 7.1.1) -----------------------------
    pld = 0.0
    if general is None or (load == 0.0 and control != 3.0):
        qc = 0.0
        if pl > 0.0:
            qc = prm[_QC]
        elif pl < 0.0:
            qc = -prm[_QC]
        pld = (ql - prm[_CL] * pl - a * xd - qc) / prm[_KA]
        d2 = pld
    elif load == 1.0:
        xd_air = ql / a  # unloaded piston: P_L ~ 0, A x' = Q_L (Section 4.2.5)
        d0 = xd_air
        xd = xd_air
    # -- valve command with the D gain (continuous part; ZOH jumps are applied as impulses) --
    if valve != 2.0:
        if general is None or control == 0.0:
            de = duv - conv * a * pld
        elif control == 1.0:
            de = conv * (du - xd)
        else:
            de = 0.0
        v = prm[_GP] * e + prm[_GD] * de
        if v > VLIM:
            v = VLIM
        elif v < -VLIM:
            v = -VLIM
        scale = 1.0 / (prm[_AV] * prm[_XVMAX])
        inner = v - prm[_K3] * prm[_XVMAX] * xv  # Eq. 3.3
        if valve == 0.0:
            dxv = q * scale  # Eq. 3.6
            d4 = (prm[_KVP] * inner - q) / prm[_TAU]  # Eq. 3.4
        else:
            dxv = prm[_KVP] * inner * scale  # Eqs. 3.4/3.6 with tau = 0
        if (xv >= 1.0 and dxv > 0.0) or (xv <= -1.0 and dxv < 0.0):
            dxv = 0.0
        d3 = dxv
    return d0, d1, d2, d3, d4, v, xv, force, acc if load == 0.0 else 0.0, ql


@njit(**_HELPER)
def dsp_step(dp, cfs, cfq, lead_in, lead_out, cmd, vel, spo, force):
    """One sample of the DSP compensation (Section 6.4, Appendix 6).

    dp : packed :class:`~eftcli.simulate.dsp.DspParams` (array or tuple); cfs, cfq : the
    compensator's flow curve; lead_in, lead_out : the phase lead's previous input and output;
    cmd (kip), vel (in/s), spo (spool fraction), force (kip): the sampled inputs.  Returns
    ``(V_c, saturated, lead_in, lead_out)``: the compensation voltage (V), 1 when the required
    flow lay beyond the flow table, and the lead's new state.
    """
    mode = dp[_D_MODE]
    if mode == 0.0:
        return 0.0, 0, lead_in, lead_out
    flow = dp[_D_LEVEL] * dp[_D_AREA] * vel  # compensation flow A x'
    sat = 0
    if mode == 1.0:
        req = flow / dp[_D_KV]  # Eq. 5.5
        if req > 1.0 or req < -1.0:
            sat = 1
    else:
        pl = force / dp[_D_AREA]  # load pressure from the measured force
        if spo > 0.0:
            r = 1.0 - pl / dp[_D_PS]
        else:
            r = 1.0 + pl / dp[_D_PS]
        if r < 0.01:  # beyond P_s the correction would be unbounded: cap it at 10x
            r = 0.01
            sat = 1
        flow = flow / math.sqrt(r)  # load-pressure influence (Section 5.5.2)
        if flow < cfq[0] or flow > cfq[cfq.size - 1]:
            sat = 1
        req = interp(flow, cfq, cfs)  # inverse of the flow curve, held at +-1 beyond it
    # phase lead, Eq. (6.4)
    y = dp[_D_CCUR] * req + dp[_D_CIN] * lead_in + dp[_D_COUT] * lead_out
    return y / (dp[_D_KS] * dp[_D_GP]), sat, req, y  # inverse valve gain and P gain (Section 6.4)


@njit(**_ENTRY)
def dsp_series(dp, cfs, cfq, cmd, vel, spo, force, out):
    """Run :func:`dsp_step` over sampled inputs; writes V_c into out, returns #saturated."""
    lead_in = lead_out = 0.0
    nsat = 0
    for k in range(cmd.size):
        vc, s, lead_in, lead_out = dsp_step(
            dp, cfs, cfq, lead_in, lead_out, cmd[k], vel[k], spo[k], force[k]
        )
        out[k] = vc
        nsat += s
    return nsat


@njit(**_HELPER)
def _plant_tuple(prm):
    """The packed plant parameters as a tuple (held in registers by the compiled loop)."""
    return (
        prm[0], prm[1], prm[2], prm[3], prm[4], prm[5], prm[6], prm[7],
        prm[8], prm[9], prm[10], prm[11], prm[12], prm[13], prm[14], prm[15],
        prm[16], prm[17], prm[18], prm[19], prm[20], prm[21], prm[22], prm[23],
    )  # fmt: skip


@njit(**_HELPER)
def _dsp_tuple(dp):
    """The packed DSP parameters as a tuple."""
    return (dp[0], dp[1], dp[2], dp[3], dp[4], dp[5], dp[6], dp[7], dp[8], dp[9], dp[10])


@njit(**_ENTRY)
def simulate_kernel(
    prm,
    fs,
    fq,
    dp,
    cfs,
    cfq,
    cmd,
    cmd_dt,
    period,
    nsub,
    nper,
    out_every,
    y,
    noise,
    out,
    general,
):
    """Integrate the model over ``nper`` DSP periods of ``period`` s, ``nsub`` RK4 steps each.

    general : ``None`` for force control of the structure (the rehearsal of a test, with
    the DSP compensation), any array for the other control modes and loads (no
    compensation).  numba compiles one specialisation for each, only when first needed,
    each with the other's branches pruned.

    y : the five initial states, overwritten with the final ones.  noise : (nper + 1, 3)
    added to the DSP's samples of force (kip), velocity (in/s) and spool (fraction), or one
    row used for every sample (constant offsets, or zeros without noise).  out : (9, n_out)
    receives, every ``out_every`` steps, the channels command, force, x, x', x'', x_v, P_L,
    V_c, v (one contiguous row each).  Returns (status, #saturated, #out).

    The DSP's start-up (Appendix 6, ``ii > 10/DT``): for its first ``dp[_D_START]`` samples
    it only sums its inputs and outputs 0 V; afterwards it subtracts their averages (the
    offsets) from every sample it compensates.
    """
    prm = _plant_tuple(prm)
    dp = _dsp_tuple(dp)
    h = period / nsub
    n_start = dp[_D_START]
    noisy = noise.shape[0] > 1
    s0, s1, s2, s3, s4 = y[0], y[1], y[2], y[3], y[4]  # x, x', P_L, x_v, Q_vp
    xc, zc = 0.0, 0.0
    stuck = False
    if prm[_FC] > 0.0 and s1 == 0.0 and prm[_LOAD] == 0.0:
        stuck = sticks(prm[_A] * s2 - spring_force(s0, prm, xc, zc), prm[_FC])
    vc = 0.0
    lead_in = lead_out = 0.0
    off_v = off_s = off_f = 0.0
    nsat = 0
    n_out = 0
    n_max = out.shape[1]
    step = 0
    control = prm[_CONTROL]
    valve = prm[_VALVE]
    load = prm[_LOAD]
    a = prm[_A]
    fc = prm[_FC]
    ncmd = cmd.size
    status = OK
    for kp in range(nper + 1):
        t0 = kp * period
        last = kp == nper
        for j in range(nsub):
            # the command, interpolated linearly; its segment is chosen at the step's
            # midpoint and used for all four stages (a kink never falls inside a stage)
            tm = t0 + (j + 0.5) * h
            ic = math.floor(tm / cmd_dt)
            if ic >= ncmd - 1:
                u_m, du = cmd[ncmd - 1], 0.0
            else:
                du = (cmd[ic + 1] - cmd[ic]) / cmd_dt
                u_m = cmd[ic] + du * (tm - ic * cmd_dt)
            if j == 0 and general is None and dp[_D_MODE] != 0.0 and not last:
                # DSP sample (Section 6.4): force and spool as measured now, held output
                u_k = u_m - 0.5 * h * du
                f_k = a * s2
                x_k = s3
                if valve == 2.0:  # gain model: the spool follows the valve command (Eq. 3.47)
                    uv = prm[_CONV] * u_k + vc
                    uv = VLIM if uv > VLIM else (-VLIM if uv < -VLIM else uv)
                    v = prm[_GP] * (uv - prm[_CONV] * f_k)
                    v = VLIM if v > VLIM else (-VLIM if v < -VLIM else v)
                    x_k = prm[_KS] * v
                    x_k = 1.0 if x_k > 1.0 else (-1.0 if x_k < -1.0 else x_k)
                row = kp if noisy else 0
                vel_k = s1 + noise[row, 1]
                spo_k = x_k + noise[row, 2]
                f_k = f_k + noise[row, 0]
                if kp < n_start:  # offset averaging: sum the inputs, output nothing
                    off_v += vel_k
                    off_s += spo_k
                    off_f += f_k
                    if kp + 1 >= n_start:
                        off_v /= n_start
                        off_s /= n_start
                        off_f /= n_start
                    vnew = 0.0
                else:
                    vnew, sat, lead_in, lead_out = dsp_step(
                        dp,
                        cfs,
                        cfq,
                        lead_in,
                        lead_out,
                        u_k,
                        vel_k - off_v,
                        spo_k - off_s,
                        f_k - off_f,
                    )
                    nsat += sat
                jump = vnew - vc
                # D gain on the held compensation step: an impulse G_d * jump in v (Eq. 3.1)
                if valve == 0.0:
                    s4 += prm[_KVP] * prm[_GD] * jump / prm[_TAU]
                elif valve == 1.0:
                    s3 += prm[_KVP] * prm[_GD] * jump / (prm[_AV] * prm[_XVMAX])
                vc = vnew
            # the four RK4 stages through one call site (stage c: 0, 1/2, 1/2, 1); the
            # weighted sum k1 + 2 k2 + 2 k3 + k4 accumulates in that order
            y0, y1, y2, y3, y4 = s0, s1, s2, s3, s4
            w0 = w1 = w2 = w3 = w4 = 0.0
            for st in range(4):
                c = 0.0 if st == 0 else (1.0 if st == 3 else 0.5)
                u_st = u_m + (c - 0.5) * h * du
                k0, k1, k2, k3, k4, v, xv, force, acc, _ = deriv(
                    y0, y1, y2, y3, y4, u_st, du, vc, prm, fs, fq, stuck, xc, zc, general
                )
                if st == 0:
                    if step % out_every == 0 and n_out < n_max:
                        out[0, n_out] = u_st
                        out[1, n_out] = force
                        out[2, n_out] = s0
                        out[3, n_out] = k0 if load == 1.0 else s1
                        out[4, n_out] = acc
                        out[5, n_out] = xv
                        out[6, n_out] = s2
                        out[7, n_out] = vc
                        out[8, n_out] = v
                        n_out += 1
                    if last:
                        break
                    w0, w1, w2, w3, w4 = k0, k1, k2, k3, k4
                else:
                    wt = 1.0 if st == 3 else 2.0
                    w0 += wt * k0
                    w1 += wt * k1
                    w2 += wt * k2
                    w3 += wt * k3
                    w4 += wt * k4
                if st < 3:
                    ch = (1.0 if st == 2 else 0.5) * h  # the next stage's c h
                    y0 = s0 + ch * k0
                    y1 = s1 + ch * k1
                    y2 = s2 + ch * k2
                    y3 = s3 + ch * k3
                    y4 = s4 + ch * k4
            if last:
                break
            xd_old = s1
            hw = h / 6.0
            s0 += hw * w0
            s1 += hw * w1
            s2 += hw * w2
            s3 += hw * w3
            s4 += hw * w4
            step += 1
            # spool end stops
            if s3 > 1.0:
                s3 = 1.0
            elif s3 < -1.0:
                s3 = -1.0
            if general is None or load == 0.0:
                # sticking friction (Fig. 3.8): the driving force is compared with F_c
                if fc > 0.0:
                    force = a * s2 if control != 3.0 else 0.0
                    drive = force - spring_force(s0, prm, xc, zc)
                    if stuck:
                        if not sticks(drive, fc):
                            stuck = False
                    elif xd_old * s1 <= 0.0 and sticks(drive, fc):
                        stuck = True
                        s1 = 0.0
                zc = spring_commit(s0, prm[_SPRING], prm[_XB], xc, zc)
                xc = s0
            finite = (
                math.isfinite(s0)
                and math.isfinite(s1)
                and math.isfinite(s2)
                and math.isfinite(s3)
                and math.isfinite(s4)
            )
            if not finite:
                status = NOT_FINITE
                break
            if abs(s2) > 100.0 * prm[_PS] or abs(s0) > 1.0e4:
                status = RUNAWAY
                break
        if status != OK:
            break
    y[0], y[1], y[2], y[3], y[4] = s0, s1, s2, s3, s4
    return status, nsat, n_out


#: The sources compiled into this module's kernels: numba's cache is keyed on all of them
#: (:func:`eftcli.jit.key_on_sources`), not on this file alone.
SOURCES = (__file__, sdof_kernel.__file__, limits.__file__)
key_on_sources(globals(), SOURCES)
