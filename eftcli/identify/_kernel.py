"""Compiled SDOF integrator of Eq. (3.38) with sticking Coulomb friction (numba).

Imported only inside :func:`eftcli.identify.structure.simulate_sdof` (numba is heavy).

Integration: velocity-Verlet (Heun predictor for the viscous term), ``nsub`` steps per
sample, the input force interpolated linearly.  Friction (Fig. 3.8): while sliding it is
``F_c`` against the direction of motion; when the velocity reaches zero within a step the
crossing is located by linear interpolation, and the structure sticks there if the driving
force ``|F - f_s(x)|`` does not exceed ``F_c``; otherwise it slides back for the rest of
the step.  While stuck it stays at rest until the driving force exceeds ``F_c``.

Springs (codes as :class:`eftcli.response.SpringModel` kinds): 0 linear ``k x``;
1 precompressed (``k`` within the breakpoint, ``k2`` beyond, Section 4.4); 2 bilinear
kinematic-hardening hysteretic (Chapter 8) with committed state ``(xc, fcm)``.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def spring(x, kind, k, k2, xb, xc, fcm):
    """Restoring force f_s(x), kip."""
    if kind == 0:
        return k * x
    if kind == 1:
        if abs(x) <= xb:
            return k * x
        return math.copysign(k * xb + k2 * (abs(x) - xb), x)
    f = fcm + k * (x - xc)
    upper = k2 * x + (k - k2) * xb
    lower = k2 * x - (k - k2) * xb
    if f > upper:
        return upper
    if f < lower:
        return lower
    return f


@njit(cache=True)
def _step(x, v, fs, p0, p1, fric, h, m, c, kind, k, k2, xb, xc, fcm):
    a0 = (p0 - c * v - fs - fric) / m
    xn = x + h * v + 0.5 * h * h * a0
    fsn = spring(xn, kind, k, k2, xb, xc, fcm)
    a1 = (p1 - c * (v + h * a0) - fsn - fric) / m
    vn = v + 0.5 * h * (a0 + a1)
    return xn, vn, fsn


@njit(cache=True)
def sdof_response(m, c, fc, kind, k, k2, xb, x0, v0, force, dt, nsub, out_x, out_v):
    """Fill ``out_x`` (in) and ``out_v`` (in/s) at the samples of ``force`` (kip)."""
    n = force.size
    h = dt / nsub
    x = x0
    v = v0
    fs = spring(x, kind, k, k2, xb, 0.0, 0.0)  # initial offset reached monotonically
    xc = x
    fcm = fs
    stuck = False
    direction = 1.0
    if v != 0.0:
        direction = math.copysign(1.0, v)
    elif fc > 0.0 and abs(force[0] - fs) <= fc:
        stuck = True
    else:
        direction = math.copysign(1.0, force[0] - fs)
    out_x[0] = x
    out_v[0] = v
    for i in range(1, n):
        for j in range(1, nsub + 1):
            p0 = force[i - 1] + (force[i] - force[i - 1]) * (j - 1) / nsub
            p1 = force[i - 1] + (force[i] - force[i - 1]) * j / nsub
            if stuck:
                drive = p1 - fs
                if abs(drive) <= fc:
                    continue
                stuck = False
                direction = math.copysign(1.0, drive)
                v = 0.0
            xn, vn, fsn = _step(x, v, fs, p0, p1, direction * fc, h, m, c, kind, k, k2, xb, xc, fcm)
            if fc > 0.0 and vn * direction <= 0.0:
                theta = v / (v - vn) if v != vn else 1.0
                xs = x + theta * (xn - x)
                fss = spring(xs, kind, k, k2, xb, xc, fcm)
                ps = p0 + theta * (p1 - p0)
                if abs(ps - fss) <= fc:
                    x = xs
                    v = 0.0
                    fs = fss
                    xc = x
                    fcm = fs
                    stuck = True
                    continue
                direction = -direction
                xc = xs
                fcm = fss
                xn, vn, fsn = _step(
                    xs,
                    0.0,
                    fss,
                    ps,
                    p1,
                    direction * fc,
                    (1.0 - theta) * h,
                    m,
                    c,
                    kind,
                    k,
                    k2,
                    xb,
                    xc,
                    fcm,
                )
            x = xn
            v = vn
            fs = fsn
            xc = x
            fcm = fs
        out_x[i] = x
        out_v[i] = v
    return 0
