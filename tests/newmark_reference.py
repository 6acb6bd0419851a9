"""Plain-Python Newmark-beta + Newton-Raphson integration of Eq. (3.38): the independent check of
the compiled expected response (:func:`eftcli.response.expected_response`, which runs
:func:`eftcli.sdof_kernel.newmark_response`).

Written independently of the package on purpose: the hysteretic spring here keeps its
committed state as the committed *force* (the elastic predictor ``f_c + k (x - x_c)`` clipped to
the two hardening lines ``k2 x +- (k - k2) x_y``), while the package keeps the committed
elastic-perfectly-plastic part ``z``; the two agree to round-off, so a disagreement beyond that
is a defect in one of them.  Not part of the package (tests and benchmarks only).

Units: kip, in, s; mass kip*s^2/in.
"""

from __future__ import annotations

import math

import numpy as np

GAMMA, BETA = 0.5, 0.25  # average acceleration (Section 2.1)


def spring_trial(kind, k, k2, d, x, x_committed=0.0, f_committed=0.0):
    """Restoring force (kip) and tangent (kip/in) at x (in) from the committed state (in, kip)."""
    if kind == "linear":
        return k * x, k
    if kind == "precompressed":
        if abs(x) <= d:
            return k * x, k
        return math.copysign(k * d + k2 * (abs(x) - d), x), k2
    f = f_committed + k * (x - x_committed)
    upper = k2 * x + (k - k2) * d
    lower = k2 * x - (k - k2) * d
    if f > upper:
        return upper, k2
    if f < lower:
        return lower, k2
    return f, k


def spring_series(kind, k, k2, d, x):
    """Restoring force along a displacement path from rest, kip."""
    out = np.empty(len(x))
    xc = fc = 0.0
    for i, xi in enumerate(x):
        fc, _ = spring_trial(kind, k, k2, d, float(xi), xc, fc)
        xc = float(xi)
        out[i] = fc
    return out


class NotConverged(RuntimeError):
    """Newton-Raphson did not converge in a step."""


def newmark_reference(
    m, c, f_c, spring, p, dt, *, x0=0.0, v0=0.0, substeps=1, tolerance=1e-9, max_iterations=50
):
    """Displacement, velocity, acceleration, spring force, friction force at the samples of p.

    ``spring`` is ``(kind, k, k2, breakpoint)``; ``p`` the effective force, kip, every ``dt`` s.
    """
    kind, k, k2, d = spring
    p = np.asarray(p, dtype=float)
    n = p.size
    h = dt / substeps
    a1 = 1.0 / (BETA * h * h)
    a2 = 1.0 / (BETA * h)
    a3 = 1.0 / (2.0 * BETA) - 1.0
    b1 = GAMMA / (BETA * h)
    b2 = 1.0 - GAMMA / BETA
    b3 = h * (1.0 - GAMMA / (2.0 * BETA))
    k_dyn = m * a1 + c * b1
    scale = max(float(np.max(np.abs(p))), f_c, k * max(abs(x0), 1e-3), c * abs(v0))
    tol = tolerance * scale

    def trial(x, xc, fc):
        return spring_trial(kind, k, k2, d, x, xc, fc)

    xs, vs, accs, fss, ffs = (np.empty(n) for _ in range(5))
    x, v = float(x0), float(v0)
    fs, _ = trial(x, 0.0, 0.0)
    stuck = False
    if v == 0.0 and f_c > 0.0 and abs(p[0] - fs) <= f_c:
        stuck, ff, acc = True, p[0] - fs, 0.0
    else:
        direction = math.copysign(1.0, v) if v != 0.0 else math.copysign(1.0, p[0] - fs)
        ff = direction * f_c
        acc = (p[0] - c * v - fs - ff) / m
    xs[0], vs[0], accs[0], fss[0], ffs[0] = x, v, acc, fs, ff

    def slide(x_n, v_n, a_n, f_n, p_next, fric):
        x_new = x_n + h * v_n
        for _ in range(max_iterations):
            f_new, k_t = trial(x_new, x_n, f_n)
            a_new = a1 * (x_new - x_n) - a2 * v_n - a3 * a_n
            v_new = b1 * (x_new - x_n) + b2 * v_n + b3 * a_n
            r = p_next - fric - m * a_new - c * v_new - f_new
            if abs(r) <= tol:
                return x_new, v_new, a_new, f_new
            x_new += r / (k_dyn + k_t)
        raise NotConverged(f"unbalanced force {abs(r):.3g} kip")

    for i in range(1, n):
        for j in range(1, substeps + 1):
            p_next = p[i - 1] + (p[i] - p[i - 1]) * j / substeps
            if stuck:
                drive = p_next - fs
                if abs(drive) <= f_c:
                    ff, acc, v = drive, 0.0, 0.0
                    continue
                stuck = False
                ff = math.copysign(f_c, drive)
                x, v, acc, fs = slide(x, 0.0, 0.0, fs, p_next, ff)
                continue
            direction = math.copysign(1.0, v) if v != 0.0 else math.copysign(1.0, ff or 1.0)
            fric = direction * f_c
            xn, vn, an, fsn = slide(x, v, acc, fs, p_next, fric)
            if f_c > 0.0 and vn * direction <= 0.0:
                # reversed within the step: stick there if the driving force is below F_c
                f_stop, _ = trial(xn, x, fs)
                if abs(p_next - f_stop) <= f_c:
                    x, fs, v, acc, ff, stuck = xn, f_stop, 0.0, 0.0, p_next - f_stop, True
                    continue
                fric = -fric
                xn, vn, an, fsn = slide(x, v, acc, fs, p_next, fric)
            x, v, acc, fs, ff = xn, vn, an, fsn, fric
        xs[i], vs[i], accs[i], fss[i], ffs[i] = x, v, acc, fs, ff
    return xs, vs, accs, fss, ffs
