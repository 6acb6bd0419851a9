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

Compilation time (paid once; afterwards the machine code is loaded from numba's cache,
see :mod:`eftcli.simulate.warmup`) is kept short by design: few jitted functions, the four
RK4 stages through one call site of :func:`deriv`, no array allocation inside the kernel
(the caller passes the work arrays), float mode codes instead of ``int()`` conversions,
``error_model="numpy"`` (no ZeroDivisionError branches; a division by zero gives a
non-finite state, reported as :data:`NOT_FINITE`), no Python wrappers for the helpers
that are only called from compiled code, and a ``general`` argument (``None`` or an
array) that lets numba prune, at compile time, the branches a run does not need: force
control of the structure (with the DSP compensation) and the other control modes are two
specialisations, each compiled when first used.  Every array argument must be writable
(a read-only array would be another specialisation).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..limits import SIGNAL_RANGE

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
    """Restoring force f_s(x), kip, from the committed state (xc, zc) of a hysteretic spring.

    Linear: k x.  Precompressed (Section 4.4): k x for |x| <= x_b, then stiffness_2 beyond,
    continuous.  Bilinear hysteretic (Chapter 8): k2 x + (k - k2) z with the elastic-perfectly
    plastic part z = clip(zc + x - xc, -x_y, x_y).
    """
    k = prm[_K]
    model = prm[_SPRING]
    if model == 0.0:
        return k * x
    k2, xb = prm[_K2], prm[_XB]
    if model == 1.0:
        ax = abs(x)
        if ax <= xb:
            return k * x
        return math.copysign(k * xb + k2 * (ax - xb), x)
    z = zc + x - xc
    if z > xb:
        z = xb
    elif z < -xb:
        z = -xb
    return k2 * x + (k - k2) * z


@njit(**_ENTRY)
def spring_series(prm, x):
    """Spring force along a displacement path x (in), kip (for tests and static loading)."""
    out = np.empty(x.size)
    xc, zc = 0.0, 0.0
    for i in range(x.size):
        out[i] = spring_force(x[i], prm, xc, zc)
        if prm[_SPRING] == 2.0:  # commit the elastic-perfectly plastic part
            z, xb = zc + x[i] - xc, prm[_XB]
            zc = xb if z > xb else (-xb if z < -xb else z)
        xc = x[i]
    return out


@njit(**_HELPER)
def deriv(y, u, du, vc, prm, fs, fq, stuck, xc, zc, dy, aux, general):
    """Time derivatives dy of the states y; aux = [v (V), x_v, F (kip), x'' (in/s^2), Q_L].

    u, du : command and its time derivative (kip and kip/s in force control, in and in/s in
    displacement control, V and V/s for the open-loop valve test); vc : compensation
    voltage (V, zero-order hold, added to the command voltage, Section 6.4).  general :
    ``None`` for force control of the structure (the branches of the other control modes
    and loads are then pruned at compile time), any array otherwise.
    """
    control = prm[_CONTROL]
    load = prm[_LOAD]
    valve = prm[_VALVE]
    a = prm[_A]
    x, xd, pl, xv = y[0], y[1], y[2], y[3]
    for i in range(5):
        dy[i] = 0.0
    force = a * pl
    if general is not None and (load != 0.0 or control == 3.0):
        force = 0.0
    # -- structure (Eq. 3.38 with Fig. 3.8 sticking friction) / unloaded piston -------------
    acc = 0.0
    v = 0.0
    duv = 0.0
    if general is None or load == 0.0:
        fsp = spring_force(x, prm, xc, zc)
        if not stuck:
            fnet = force - prm[_C] * xd - fsp
            fc = prm[_FC]
            if xd > 0.0:
                fr = fc
            elif xd < 0.0:
                fr = -fc
            elif abs(fnet) > fc:
                fr = math.copysign(fc, fnet)
            else:
                fr = fnet
            acc = (fnet - fr) / prm[_M]
            dy[0] = xd
            dy[1] = acc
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
        dy[2] = pld
    elif load == 1.0:
        xd_air = ql / a  # unloaded piston: P_L ~ 0, A x' = Q_L (Section 4.2.5)
        dy[0] = xd_air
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
            dxv = y[4] * scale  # Eq. 3.6
            dy[4] = (prm[_KVP] * inner - y[4]) / prm[_TAU]  # Eq. 3.4
        else:
            dxv = prm[_KVP] * inner * scale  # Eqs. 3.4/3.6 with tau = 0
        if (xv >= 1.0 and dxv > 0.0) or (xv <= -1.0 and dxv < 0.0):
            dxv = 0.0
        dy[3] = dxv
    aux[0] = v
    aux[1] = xv
    aux[2] = force
    aux[3] = acc if load == 0.0 else 0.0
    aux[4] = ql


@njit(**_HELPER)
def dsp_step(dp, cfs, cfq, state, cmd, vel, spo, force):
    """One sample of the DSP compensation (Section 6.4, Appendix 6): returns (V_c, saturated).

    dp : packed :class:`~eftcli.simulate.dsp.DspParams`; cfs, cfq : the compensator's flow
    curve; state : [previous lead input, previous lead output], updated in place; cmd (kip),
    vel (in/s), spo (spool fraction), force (kip): the sampled inputs.
    """
    mode = dp[_D_MODE]
    if mode == 0.0:
        return 0.0, 0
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
    y = dp[_D_CCUR] * req + dp[_D_CIN] * state[0] + dp[_D_COUT] * state[1]
    state[0] = req
    state[1] = y
    return y / (dp[_D_KS] * dp[_D_GP]), sat  # inverse valve gain and P gain (Section 6.4)


@njit(**_ENTRY)
def dsp_series(dp, cfs, cfq, cmd, vel, spo, force, out):
    """Run :func:`dsp_step` over sampled inputs; writes V_c into out, returns #saturated."""
    state = np.zeros(2)
    nsat = 0
    for k in range(cmd.size):
        vc, s = dsp_step(dp, cfs, cfq, state, cmd[k], vel[k], spo[k], force[k])
        out[k] = vc
        nsat += s
    return nsat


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
    work,
    noise,
    out,
    general,
):
    """Integrate the model over ``nper`` DSP periods of ``period`` s, ``nsub`` RK4 steps each.

    general : ``None`` for force control of the structure (the rehearsal of a test, with
    the DSP compensation), any array for the other control modes and loads (no
    compensation).  numba compiles one specialisation for each, only when first needed,
    each with the other's branches pruned.

    noise : (nper, 3) sensor noise added to the DSP's samples of force (kip), velocity
    (in/s) and spool (fraction).  out : (n_out, 9) receives, every ``out_every`` steps,
    [command, force, x, x', x'', x_v, P_L, V_c, v].  Returns (status, #saturated, #out).

    The DSP's start-up (Appendix 6, ``ii > 10/DT``): for its first ``dp[_D_START]`` samples
    it only sums its inputs and outputs 0 V; afterwards it subtracts their averages (the
    offsets) from every sample it compensates.  work : (8, 5), row 7 holds those offsets.
    """
    h = period / nsub
    k1, k2, k3, k4, yt, aux, dstate = work[0], work[1], work[2], work[3], work[4], work[5], work[6]
    offsets = work[7]
    for i in range(5):
        offsets[i] = 0.0
    n_start = dp[_D_START]
    dstate[0] = 0.0
    dstate[1] = 0.0
    xc, zc = 0.0, 0.0
    stuck = False
    if prm[_FC] > 0.0 and y[1] == 0.0 and prm[_LOAD] == 0.0:
        stuck = abs(prm[_A] * y[2] - spring_force(y[0], prm, xc, zc)) <= prm[_FC]
    vc = 0.0
    nsat = 0
    n_out = 0
    step = 0
    control = prm[_CONTROL]
    valve = prm[_VALVE]
    load = prm[_LOAD]
    a = prm[_A]
    fc = prm[_FC]
    ncmd = cmd.size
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
                f_k = a * y[2]
                x_k = y[3]
                if valve == 2.0:  # gain model: the spool follows the valve command (Eq. 3.47)
                    uv = prm[_CONV] * u_k + vc
                    uv = VLIM if uv > VLIM else (-VLIM if uv < -VLIM else uv)
                    v = prm[_GP] * (uv - prm[_CONV] * f_k)
                    v = VLIM if v > VLIM else (-VLIM if v < -VLIM else v)
                    x_k = prm[_KS] * v
                    x_k = 1.0 if x_k > 1.0 else (-1.0 if x_k < -1.0 else x_k)
                nz = noise[kp]
                vel_k, spo_k, f_k = y[1] + nz[1], x_k + nz[2], f_k + nz[0]
                if kp < n_start:  # offset averaging: sum the inputs, output nothing
                    offsets[0] += vel_k
                    offsets[1] += spo_k
                    offsets[2] += f_k
                    if kp + 1 >= n_start:
                        for i in range(3):
                            offsets[i] /= n_start
                    vnew = 0.0
                else:
                    vnew, s = dsp_step(
                        dp,
                        cfs,
                        cfq,
                        dstate,
                        u_k,
                        vel_k - offsets[0],
                        spo_k - offsets[1],
                        f_k - offsets[2],
                    )
                    nsat += s
                jump = vnew - vc
                # D gain on the held compensation step: an impulse G_d * jump in v (Eq. 3.1)
                if valve == 0.0:
                    y[4] += prm[_KVP] * prm[_GD] * jump / prm[_TAU]
                elif valve == 1.0:
                    y[3] += prm[_KVP] * prm[_GD] * jump / (prm[_AV] * prm[_XVMAX])
                vc = vnew
            # the four RK4 stages through one call site (stage c: 0, 1/2, 1/2, 1)
            for st in range(4):
                c = 0.0 if st == 0 else (1.0 if st == 3 else 0.5)
                if st == 0:
                    for i in range(5):
                        yt[i] = y[i]
                else:
                    kprev = work[st - 1]
                    for i in range(5):
                        yt[i] = y[i] + c * h * kprev[i]
                u_st = u_m + (c - 0.5) * h * du
                deriv(yt, u_st, du, vc, prm, fs, fq, stuck, xc, zc, work[st], aux, general)
                if st == 0:
                    if step % out_every == 0 and n_out < out.shape[0]:
                        row = out[n_out]
                        row[0] = u_st
                        row[1] = aux[2]
                        row[2] = y[0]
                        row[3] = k1[0] if load == 1.0 else y[1]
                        row[4] = aux[3]
                        row[5] = aux[1]
                        row[6] = y[2]
                        row[7] = vc
                        row[8] = aux[0]
                        n_out += 1
                    if last:
                        break
            if last:
                break
            xd_old = y[1]
            for i in range(5):
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            step += 1
            # spool end stops
            if y[3] > 1.0:
                y[3] = 1.0
            elif y[3] < -1.0:
                y[3] = -1.0
            if general is None or load == 0.0:
                # sticking friction (Fig. 3.8): the driving force is compared with F_c
                if fc > 0.0:
                    force = a * y[2] if control != 3.0 else 0.0
                    drive = force - spring_force(y[0], prm, xc, zc)
                    if stuck:
                        if abs(drive) > fc:
                            stuck = False
                    elif xd_old * y[1] <= 0.0 and abs(drive) <= fc:
                        stuck = True
                        y[1] = 0.0
                if prm[_SPRING] == 2.0:  # commit the elastic-perfectly plastic part
                    z, xb = zc + y[0] - xc, prm[_XB]
                    zc = xb if z > xb else (-xb if z < -xb else z)
                xc = y[0]
            for i in range(5):
                if not math.isfinite(y[i]):
                    return NOT_FINITE, nsat, n_out
            if abs(y[2]) > 100.0 * prm[_PS] or abs(y[0]) > 1.0e4:
                return RUNAWAY, nsat, n_out
    return OK, nsat, n_out
