"""The structure alone, compiled (numba): Eq. (3.38) with its springs and sticking friction.

    m x'' + c x' + f_s(x) + F_f = F                                     Eq. (3.38)

This module is the one definition of the structure's restoring force and friction; every
integrator of Eq. (3.38) calls these helpers:

* :func:`spring_trial` - the restoring force f_s and its tangent stiffness for the three
  springs (codes :data:`SPRING_CODES`): linear ``k x``; the precompressed cart of Section 4.4
  (``k`` within the precompression ``x_b``, ``k2`` beyond, continuous); the bilinear
  kinematic-hardening frame of Chapter 8, ``f_s = k2 x + (k - k2) z`` with the
  elastic-perfectly-plastic part ``z = clip(z_c + x - x_c, -x_y, x_y)``.
* :func:`spring_commit` - the hysteretic spring's committed state ``(x_c, z_c)``, advanced
  once a step is accepted (the elastic springs carry none: ``z_c`` stays 0).
* :func:`sticks` and :func:`friction_force` - the Coulomb friction F_c that sticks (Fig. 3.8):
  against the motion while sliding; at rest it takes the driving force itself up to F_c, so a
  driving force that does not exceed F_c neither starts the motion nor lets a structure whose
  velocity passes through zero move on.

and the two integrators built on them:

* :func:`newmark_response` - Newmark-beta average acceleration with Newton-Raphson in each
  step (Section 2.1): the expected response of :func:`eftcli.response.expected_response`
  (Section 6.1.2).
* :func:`verlet_response` - velocity Verlet with the zero-velocity crossing located inside the
  step: the fast free-vibration model of the damping fit
  (:func:`eftcli.identify.structure.simulate_sdof`).

The helpers are compiled functions without Python wrappers (``no_cpython_wrapper``), meant
to be imported into other compiled kernels (``from eftcli.sdof_kernel import spring_trial``);
numba inlines nothing across modules but links the machine code, so a kernel elsewhere pays
no call from Python.  numba's cache checks only a kernel's own file, so a module whose cached
kernels call these helpers keys its cache on this file too
(:func:`eftcli.jit.key_on_sources`, as :mod:`eftcli.simulate.kernel` does).

This module imports numba at its top: it is imported only inside the functions that
integrate (``eft --help`` never loads it).  Units: kip, in, s; mass kip*s^2/in.
"""

from __future__ import annotations

import math

from .jit import njit

#: Spring model codes (the ``kind`` argument), as the ``cfg.spring`` names.
LINEAR, PRECOMPRESSED, HYSTERETIC = 0, 1, 2
SPRING_CODES = {"linear": LINEAR, "precompressed": PRECOMPRESSED, "hysteretic": HYSTERETIC}

#: Newmark-beta average acceleration (Section 2.1).
GAMMA, BETA = 0.5, 0.25

#: status codes of the integrators
OK, NOT_CONVERGED = 0, 1

#: numba options of the functions called from Python, and of the helpers called only from
#: compiled code (no Python wrappers: less to compile).  ``error_model="numpy"``: a division
#: by zero gives a non-finite value (then reported as non-convergence), not an exception.
_ENTRY = {"cache": True, "error_model": "numpy"}
_HELPER = {**_ENTRY, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}


# -- the structure: spring and friction -----------------------------------------------------
@njit(**_HELPER)
def spring_trial(x, kind, k, k2, xb, xc, zc):
    """Restoring force f_s (kip) and tangent stiffness (kip/in) at displacement ``x`` (in).

    Parameters
    ----------
    x : float
        Trial displacement, in.
    kind : int
        :data:`LINEAR`, :data:`PRECOMPRESSED` (Section 4.4) or :data:`HYSTERETIC` (Chapter 8).
    k, k2 : float
        Initial stiffness and the stiffness beyond the breakpoint, kip/in.
    xb : float
        Precompression or yield displacement x_y, in (unused by the linear spring).
    xc, zc : float
        Committed state of the hysteretic spring (:func:`spring_commit`): displacement and
        elastic-perfectly-plastic part, in; ignored by the elastic springs.
    """
    if kind == LINEAR:
        return k * x, k
    if kind == PRECOMPRESSED:
        ax = abs(x)
        if ax <= xb:
            return k * x, k
        return math.copysign(k * xb + k2 * (ax - xb), x), k2
    z = zc + x - xc  # elastic predictor of the elastic-perfectly-plastic part
    if z > xb:
        return k2 * x + (k - k2) * xb, k2
    if z < -xb:
        return k2 * x + (k - k2) * -xb, k2
    return k2 * x + (k - k2) * z, k


@njit(**_HELPER)
def spring_commit(x, kind, xb, xc, zc):
    """Committed elastic-perfectly-plastic part ``z_c`` (in) once the step to ``x`` is accepted.

    The new committed state is ``(x, spring_commit(x, kind, xb, xc, zc))``; 0 for the
    elastic springs, which carry no state.
    """
    if kind != HYSTERETIC:
        return 0.0
    z = zc + x - xc
    if z > xb:
        return xb
    if z < -xb:
        return -xb
    return z


@njit(**_HELPER)
def sticks(drive, fc):
    """True when a structure at rest stays at rest (Fig. 3.8): ``|drive| <= F_c``, F_c > 0.

    drive : the force driving the structure at rest, F - f_s, kip; fc : F_c, kip.
    """
    return fc > 0.0 and abs(drive) <= fc


@njit(**_HELPER)
def friction_force(v, drive, fc):
    """Coulomb friction F_f of Eq. (3.38), kip, resisting the motion (Fig. 3.8).

    ``F_c`` against a velocity ``v`` (in/s); at rest the driving force ``drive`` (kip) itself
    while it does not exceed F_c (the structure stays at rest), F_c against it beyond.
    """
    if v > 0.0:
        return fc
    if v < 0.0:
        return -fc
    if sticks(drive, fc):
        return drive
    return math.copysign(fc, drive)


@njit(**_ENTRY)
def spring_path(x, kind, k, k2, xb, xc, zc, force, tangent):
    """Follow a displacement path ``x`` (in) from the committed state ``(xc, zc)``.

    Writes the restoring force (kip) and tangent (kip/in) at each point into ``force`` and
    ``tangent``, committing each point; returns the final committed ``z_c`` (in).
    """
    for i in range(x.size):
        force[i], tangent[i] = spring_trial(x[i], kind, k, k2, xb, xc, zc)
        zc = spring_commit(x[i], kind, xb, xc, zc)
        xc = x[i]
    return zc


# -- Newmark-beta + Newton-Raphson: the expected response -----------------------------------
@njit(**_HELPER)
def _newmark_coefficients(m, c, h):
    """Newmark-beta integration constants for the step ``h`` (s) and the dynamic stiffness
    ``m a1 + c b1`` (kip/in): ``(h, a1, a2, a3, b1, b2, b3, k_dyn)``."""
    a1 = 1.0 / (BETA * h * h)
    a2 = 1.0 / (BETA * h)
    a3 = 1.0 / (2.0 * BETA) - 1.0
    b1 = GAMMA / (BETA * h)
    b2 = 1.0 - GAMMA / BETA
    b3 = h * (1.0 - GAMMA / (2.0 * BETA))
    return h, a1, a2, a3, b1, b2, b3, m * a1 + c * b1


@njit(**_HELPER)
def _newmark_step(x_n, v_n, a_n, zc, p_next, fric, kind, k, k2, xb, m, c, nm, tol, max_iter):
    """One average-acceleration step with the friction force ``fric`` held; Newton-Raphson on
    the unbalanced force (``nm`` from :func:`_newmark_coefficients`).  Returns
    ``(x, v, a, f_s, converged, residual)``."""
    h, a1, a2, a3, b1, b2, b3, k_dyn = nm
    x_new = x_n + h * v_n
    r = 0.0
    for _ in range(max_iter):
        f_new, k_t = spring_trial(x_new, kind, k, k2, xb, x_n, zc)
        a_new = a1 * (x_new - x_n) - a2 * v_n - a3 * a_n
        v_new = b1 * (x_new - x_n) + b2 * v_n + b3 * a_n
        r = p_next - fric - m * a_new - c * v_new - f_new
        if abs(r) <= tol:
            return x_new, v_new, a_new, f_new, True, r
        x_new += r / (k_dyn + k_t)
    return x_new, v_n, a_n, 0.0, False, r


@njit(**_ENTRY)
def newmark_response(m, c, fc, kind, k, k2, xb, x0, v0, force, dt, nsub, tol, max_iter, out):
    """Integrate Eq. (3.38) under ``force`` (kip, every ``dt`` s), ``nsub`` steps per sample.

    Newmark-beta average acceleration (gamma = 1/2, beta = 1/4) with Newton-Raphson to the
    absolute tolerance ``tol`` (kip) within ``max_iter`` iterations; the force is interpolated
    linearly between samples.  Friction (Fig. 3.8), resolved at the integration step: at rest
    the structure stays while :func:`sticks`; sliding, a velocity that reverses within a step
    passed through rest, where it sticks if the driving force allows, else the step is
    repeated sliding the other way.  The initial offset ``x0`` (in) is reached monotonically
    from rest, with the initial velocity ``v0`` (in/s).

    ``out`` (5, n) receives displacement (in), velocity (in/s), acceleration (in/s^2), spring
    force and friction force (kip) at the samples.  Returns ``(status, sample, residual)``:
    :data:`OK`, or :data:`NOT_CONVERGED` with the position in samples (``i - 1 + j / nsub``)
    and the unbalanced force (kip) of the failing step.
    """
    n = force.size
    nm = _newmark_coefficients(m, c, dt / nsub)
    x = x0
    v = v0
    fs = spring_trial(x, kind, k, k2, xb, 0.0, 0.0)[0]
    zc = spring_commit(x, kind, xb, 0.0, 0.0)
    drive = force[0] - fs
    stuck = v == 0.0 and sticks(drive, fc)
    if stuck:
        ff, acc = drive, 0.0
    else:
        direction = math.copysign(1.0, v) if v != 0.0 else math.copysign(1.0, drive)
        ff = direction * fc
        acc = (force[0] - c * v - fs - ff) / m
    out[0, 0], out[1, 0], out[2, 0], out[3, 0], out[4, 0] = x, v, acc, fs, ff
    for i in range(1, n):
        for j in range(1, nsub + 1):
            p_next = force[i - 1] + (force[i] - force[i - 1]) * j / nsub
            if stuck:
                drive = p_next - fs
                ff = friction_force(0.0, drive, fc)
                if sticks(drive, fc):
                    acc, v = 0.0, 0.0
                    continue
                stuck = False
                xn, vn, an, fsn, ok, r = _newmark_step(
                    x, 0.0, 0.0, zc, p_next, ff, kind, k, k2, xb, m, c, nm, tol, max_iter
                )
                if not ok:
                    return NOT_CONVERGED, i - 1 + j / nsub, r
            else:
                direction = math.copysign(1.0, v) if v != 0.0 else (-1.0 if ff < 0.0 else 1.0)
                fric = direction * fc
                xn, vn, an, fsn, ok, r = _newmark_step(
                    x, v, acc, zc, p_next, fric, kind, k, k2, xb, m, c, nm, tol, max_iter
                )
                if not ok:
                    return NOT_CONVERGED, i - 1 + j / nsub, r
                if fc > 0.0 and vn * direction <= 0.0:
                    # the velocity reversed within the step: it passed through rest
                    if sticks(p_next - fsn, fc):
                        zc = spring_commit(xn, kind, xb, x, zc)
                        x, fs, v, acc, ff, stuck = xn, fsn, 0.0, 0.0, p_next - fsn, True
                        continue
                    fric = -fric
                    xn, vn, an, fsn, ok, r = _newmark_step(
                        x, v, acc, zc, p_next, fric, kind, k, k2, xb, m, c, nm, tol, max_iter
                    )
                    if not ok:
                        return NOT_CONVERGED, i - 1 + j / nsub, r
                ff = fric
            zc = spring_commit(xn, kind, xb, x, zc)
            x, v, acc, fs = xn, vn, an, fsn
        out[0, i], out[1, i], out[2, i], out[3, i], out[4, i] = x, v, acc, fs, ff
    return OK, 0.0, 0.0


# -- velocity Verlet: the free-vibration model of the damping fit ---------------------------
@njit(**_HELPER)
def _verlet_step(x, v, fs, p0, p1, fric, h, m, c, kind, k, k2, xb, xc, zc):
    """One velocity-Verlet step (Heun predictor for the viscous term); returns x, v, f_s."""
    a0 = (p0 - c * v - fs - fric) / m
    xn = x + h * v + 0.5 * h * h * a0
    fsn = spring_trial(xn, kind, k, k2, xb, xc, zc)[0]
    a1 = (p1 - c * (v + h * a0) - fsn - fric) / m
    vn = v + 0.5 * h * (a0 + a1)
    return xn, vn, fsn


@njit(**_ENTRY)
def verlet_response(m, c, fc, kind, k, k2, xb, x0, v0, force, dt, nsub, out_x, out_v):
    """Fill ``out_x`` (in) and ``out_v`` (in/s) at the samples of ``force`` (kip, every ``dt`` s).

    Velocity Verlet, ``nsub`` steps per sample, the force interpolated linearly.  Friction
    (Fig. 3.8): F_c against the motion while sliding; when the velocity reaches zero within a
    step the crossing is located by linear interpolation, and the structure sticks there if
    :func:`sticks` allows, else slides back for the rest of the step.  Returns :data:`OK`.
    """
    n = force.size
    h = dt / nsub
    x = x0
    v = v0
    fs = spring_trial(x, kind, k, k2, xb, 0.0, 0.0)[0]  # initial offset reached monotonically
    zc = spring_commit(x, kind, xb, 0.0, 0.0)
    xc = x
    stuck = False
    direction = 1.0
    if v != 0.0:
        direction = math.copysign(1.0, v)
    elif sticks(force[0] - fs, fc):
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
                if sticks(drive, fc):
                    continue
                stuck = False
                direction = math.copysign(1.0, drive)
                v = 0.0
            xn, vn, fsn = _verlet_step(
                x, v, fs, p0, p1, direction * fc, h, m, c, kind, k, k2, xb, xc, zc
            )
            if fc > 0.0 and vn * direction <= 0.0:
                theta = v / (v - vn) if v != vn else 1.0
                xs = x + theta * (xn - x)
                fss = spring_trial(xs, kind, k, k2, xb, xc, zc)[0]
                ps = p0 + theta * (p1 - p0)
                zc = spring_commit(xs, kind, xb, xc, zc)
                xc = xs
                if sticks(ps - fss, fc):
                    x, v, fs, stuck = xs, 0.0, fss, True
                    continue
                direction = -direction
                hr = (1.0 - theta) * h
                xn, vn, fsn = _verlet_step(
                    xs, 0.0, fss, ps, p1, direction * fc, hr, m, c, kind, k, k2, xb, xc, zc
                )
            zc = spring_commit(xn, kind, xb, xc, zc)
            xc = xn
            x, v, fs = xn, vn, fsn
        out_x[i] = x
        out_v[i] = v
    return OK


__all__ = [
    "BETA",
    "GAMMA",
    "HYSTERETIC",
    "LINEAR",
    "NOT_CONVERGED",
    "OK",
    "PRECOMPRESSED",
    "SPRING_CODES",
    "friction_force",
    "newmark_response",
    "spring_commit",
    "spring_path",
    "spring_trial",
    "sticks",
    "verlet_response",
]
