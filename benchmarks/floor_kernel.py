"""The floor reference of the simulator benchmark: the equations of the rehearsal written as one
plain numba loop (scalars in local variables, one function, no mode switches, nothing shared).

It integrates exactly what :func:`eftcli.simulate.simulate` integrates for a force-controlled
rehearsal with the second-order valve, the precompressed spring of the cart (Section 4.4), the
sticking Coulomb friction (Fig. 3.8), a flow table with the load-pressure influence (Eq. 3.24)
and the DSP's nonlinear velocity feedback compensation (Section 6.4, Eq. 6.4, the zero-order
hold and the D gain's impulse on its steps): classical RK4, the command interpolated linearly,
the four stages written out.  No sensor noise, no DSP start-up, no constant leakage, no
hysteretic spring, no other control mode: what a programmer would write for this one case.

``bench_simulate.py`` runs it beside the package's kernel, interleaved, and checks that both
give the same force (to 1e-9 of its peak) before it compares their times: the kernel's target
is to stay within 1.5x of this loop.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

VLIM = 10.0  # V, the signal range of Fig. 3.3


@njit(cache=True, error_model="numpy")
def _interp(x, xs, ys):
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


@njit(cache=True, error_model="numpy")
def _spring(x, k, k2, xb):
    ax = abs(x)
    if ax <= xb:
        return k * x
    return math.copysign(k * xb + k2 * (ax - xb), x)


@njit(cache=True, error_model="numpy")
def _rhs(x, xd, pl, xv, q, u, du, vc, stuck, p, fs, fq):
    m, c, k, fc, k2, xb, a, ka, cl, ps, tau, kvp, av, k3, xvm, gp, gd, cf = p
    force = a * pl
    acc = 0.0
    dx = 0.0
    if not stuck:
        fnet = force - c * xd - _spring(x, k, k2, xb)
        if xd > 0.0:
            fr = fc
        elif xd < 0.0:
            fr = -fc
        elif abs(fnet) > fc:
            fr = math.copysign(fc, fnet)
        else:
            fr = fnet
        acc = (fnet - fr) / m
        dx = xd
    uv = cf * u + vc
    duv = cf * du
    if uv > VLIM:
        uv, duv = VLIM, 0.0
    elif uv < -VLIM:
        uv, duv = -VLIM, 0.0
    e = uv - cf * force
    ql = _interp(xv, fs, fq)
    r = 1.0
    if xv > 0.0:
        r = 1.0 - pl / ps
    elif xv < 0.0:
        r = 1.0 + pl / ps
    ql = ql * math.sqrt(r) if r > 0.0 else 0.0
    pld = (ql - cl * pl - a * xd) / ka
    v = gp * e + gd * (duv - cf * a * pld)
    v = min(max(v, -VLIM), VLIM)
    dxv = q * (1.0 / (av * xvm))
    if (xv >= 1.0 and dxv > 0.0) or (xv <= -1.0 and dxv < 0.0):
        dxv = 0.0
    dq = (kvp * (v - k3 * xvm * xv) - q) / tau
    return dx, acc, pld, dxv, dq, v, force


@njit(cache=True, error_model="numpy")
def floor_simulate(p, fs, fq, d, cfs, cfq, cmd, cmd_dt, period, nsub, nper, every, out):
    """Integrate ``nper`` DSP periods of ``nsub`` RK4 steps; ``out`` (9, n) as the kernel's
    (command, force, x, x', x'', x_v, P_L, V_c, v every ``every`` steps).

    p : m, c, k, F_c, k2, x_b, A, K_a, C_l, P_s, tau, K_vp, A_v, K_3, x_vmax, G_p, G_d, C_F.
    d : level, A, K_s, G_p, P_s, c_cur, c_in, c_out (the nonlinear DSP compensation).
    """
    m, c, k, fc, k2, xb, a, ka, cl, ps, tau, kvp, av, k3, xvm, gp, gd, cf = p
    level, da, dks, dgp, dps, c_cur, c_in, c_out = d
    h = period / nsub
    x = xd = pl = xv = q = 0.0
    stuck = fc > 0.0 and abs(a * pl - _spring(x, k, k2, xb)) <= fc
    vc = 0.0
    lead_in = lead_out = 0.0
    ncmd = cmd.size
    n_out = 0
    step = 0
    for kp in range(nper + 1):
        for j in range(nsub):
            tm = kp * period + (j + 0.5) * h
            ic = math.floor(tm / cmd_dt)
            if ic >= ncmd - 1:
                um, du = cmd[ncmd - 1], 0.0
            else:
                du = (cmd[ic + 1] - cmd[ic]) / cmd_dt
                um = cmd[ic] + du * (tm - ic * cmd_dt)
            if j == 0 and kp < nper:
                # the DSP sample: nonlinear compensation (Section 6.4) and the lead of Eq. 6.4
                flow = level * da * xd
                plm = a * pl / da
                r = 1.0 - plm / dps if xv > 0.0 else 1.0 + plm / dps
                if r < 0.01:
                    r = 0.01
                req = _interp(flow / math.sqrt(r), cfq, cfs)
                lead = c_cur * req + c_in * lead_in + c_out * lead_out
                lead_in, lead_out = req, lead
                vnew = lead / (dks * dgp)
                q += kvp * gd * (vnew - vc) / tau
                vc = vnew
            u0 = um - 0.5 * h * du
            k1 = _rhs(x, xd, pl, xv, q, u0, du, vc, stuck, p, fs, fq)
            if step % every == 0 and n_out < out.shape[1]:
                out[0, n_out] = u0
                out[1, n_out] = k1[6]
                out[2, n_out] = x
                out[3, n_out] = xd
                out[4, n_out] = k1[1]
                out[5, n_out] = xv
                out[6, n_out] = pl
                out[7, n_out] = vc
                out[8, n_out] = k1[5]
                n_out += 1
            if kp == nper:
                break
            hh = 0.5 * h
            k2_ = _rhs(
                x + hh * k1[0],
                xd + hh * k1[1],
                pl + hh * k1[2],
                xv + hh * k1[3],
                q + hh * k1[4],
                um,
                du,
                vc,
                stuck,
                p,
                fs,
                fq,
            )
            k3_ = _rhs(
                x + hh * k2_[0],
                xd + hh * k2_[1],
                pl + hh * k2_[2],
                xv + hh * k2_[3],
                q + hh * k2_[4],
                um,
                du,
                vc,
                stuck,
                p,
                fs,
                fq,
            )
            k4_ = _rhs(
                x + h * k3_[0],
                xd + h * k3_[1],
                pl + h * k3_[2],
                xv + h * k3_[3],
                q + h * k3_[4],
                um + 0.5 * h * du,
                du,
                vc,
                stuck,
                p,
                fs,
                fq,
            )
            xd_old = xd
            w = h / 6.0
            x += w * (k1[0] + 2.0 * k2_[0] + 2.0 * k3_[0] + k4_[0])
            xd += w * (k1[1] + 2.0 * k2_[1] + 2.0 * k3_[1] + k4_[1])
            pl += w * (k1[2] + 2.0 * k2_[2] + 2.0 * k3_[2] + k4_[2])
            xv += w * (k1[3] + 2.0 * k2_[3] + 2.0 * k3_[3] + k4_[3])
            q += w * (k1[4] + 2.0 * k2_[4] + 2.0 * k3_[4] + k4_[4])
            step += 1
            xv = min(max(xv, -1.0), 1.0)
            drive = a * pl - _spring(x, k, k2, xb)
            if stuck:
                if abs(drive) > fc:
                    stuck = False
            elif xd_old * xd <= 0.0 and abs(drive) <= fc:
                stuck = True
                xd = 0.0
    return n_out


def floor_inputs(result, command_samples: np.ndarray, cmd_dt: float):
    """The floor's arguments from a :class:`eftcli.simulate.SimulationResult` of the same
    run (its plant and DSP constants, so both integrate the same numbers)."""
    pl, dsp, st = result.plant, result.dsp, result.settings
    p = (
        pl.mass,
        pl.damping,
        pl.stiffness,
        pl.friction,
        pl.stiffness_2,
        pl.break_displacement,
        pl.area,
        pl.compressibility,
        pl.leakage,
        pl.supply_pressure,
        pl.pilot_time_constant,
        pl.pilot_flow_gain,
        pl.spool_area,
        pl.lvdt_gain,
        pl.max_stroke,
        pl.p_gain,
        pl.d_gain,
        pl.conversion,
    )
    d = (
        dsp.level,
        dsp.area,
        dsp.valve_gain,
        dsp.p_gain,
        dsp.supply_pressure,
        dsp.c_cur,
        dsp.c_in,
        dsp.c_out,
    )
    period, nsub = st.sample_period, st.substeps
    nper = int(round((command_samples.size - 1) * cmd_dt / period))
    every = int(round(st.output_dt / st.step))
    return (
        p,
        np.array(pl.flow_spool),
        np.array(pl.flow_flow),
        d,
        np.array(dsp.flow_spool),
        np.array(dsp.flow_flow),
        np.array(command_samples, dtype=float),
        float(cmd_dt),
        period,
        nsub,
        nper,
        every,
    )
