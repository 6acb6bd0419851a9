"""A bracketed root finder for the gain limits (Brent's method).

The stability limits of :mod:`eftcli.design.stability` and :mod:`eftcli.design.loop` are the
P gain at which the largest real part of the closed-loop roots crosses zero: a scalar root
inside a bracket found by a grid search.  :func:`brent_root` finds it with Brent's method
(inverse quadratic interpolation and secant steps, safeguarded by bisection; R. P. Brent,
*Algorithms for Minimization without Derivatives*, 1973, ch. 4), the method of
``scipy.optimize.brentq``, written here because importing :mod:`scipy.optimize` costs about
0.35 s - a quarter of each ``eft check`` process - for this one call.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ..errors import ConvergenceError

#: Iterations before giving up (bisection alone halves a bracket of 1e4 to 1e-14 in 60).
MAX_ITERATIONS = 200


def brent_root(
    f: Callable[[float], float],
    a: float,
    b: float,
    *,
    xtol: float = 2e-12,
    rtol: float = 8.9e-16,
) -> float:
    """The root of ``f`` in the bracket ``[a, b]`` (``f(a)`` and ``f(b)`` of opposite signs).

    Parameters
    ----------
    f : callable
        ``f(x) -> float``; ``-inf`` or ``+inf`` are accepted values (the step is then a
        bisection), NaN is not.
    a, b : float
        The bracket.
    xtol, rtol : float
        The root is returned once it is known to within ``xtol + rtol * |x|`` (the meaning
        of ``scipy.optimize.brentq``'s tolerances).

    Returns
    -------
    float
        A Python float (also for numpy bracket ends).

    Raises
    ------
    ValueError
        When ``f(a)`` and ``f(b)`` have the same sign or one is NaN.
    ConvergenceError
        After :data:`MAX_ITERATIONS` iterations (not reached by a function with a root in
        the bracket: every step shrinks it at least as bisection would, every other step).
    """
    a, b = float(a), float(b)  # a numpy float in would make every comparison a numpy bool
    fa, fb = float(f(a)), float(f(b))
    if math.isnan(fa) or math.isnan(fb):
        raise ValueError(f"f is NaN at an end of the bracket [{a:g}, {b:g}]")
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if (fa > 0) == (fb > 0):
        raise ValueError(f"f({a:g}) and f({b:g}) have the same sign: no bracket")
    c, fc = a, fa  # c: the point that brackets the root with b
    d = e = b - a  # the last step and the one before
    for _ in range(MAX_ITERATIONS):
        if (fb > 0) == (fc > 0):
            c, fc = a, fa
            d = e = b - a
        if abs(fc) < abs(fb):  # b is the best estimate so far
            a, b, c = b, c, b
            fa, fb, fc = fb, fc, fb
        tol = 0.5 * (xtol + rtol * abs(b))
        m = 0.5 * (c - b)
        if abs(m) <= tol or fb == 0.0:
            return b
        step = m  # bisection unless interpolation is safe and fast enough
        finite = math.isfinite(fa) and math.isfinite(fb) and math.isfinite(fc)
        if finite and abs(e) >= tol and abs(fa) > abs(fb):
            s = fb / fa
            if a == c:  # two points: secant
                p, q = 2.0 * m * s, 1.0 - s
            else:  # three points: inverse quadratic interpolation
                qa, r = fa / fc, fb / fc
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0))
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0)
            if p > 0:
                q = -q
            else:
                p = -p
            if 2.0 * p < min(3.0 * m * q - abs(tol * q), abs(e * q)):
                e, step = d, p / q
            else:
                e = m
        else:
            e = m
        d = step
        a, fa = b, fb
        b += d if abs(d) > tol else math.copysign(tol, m)
        fb = float(f(b))
        if math.isnan(fb):
            raise ValueError(f"f is NaN at {b:g}, inside the bracket")
    raise ConvergenceError(f"no root found to {xtol:g} in {MAX_ITERATIONS} iterations")


__all__ = ["MAX_ITERATIONS", "brent_root"]
