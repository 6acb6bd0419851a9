"""Expected structural response: the structure alone under the exact effective force.

"Expected responses are the results of the numerical integration of the governing
differential equation shown in Eq. (3.38) with the effective force inputs" (Section 6.1.2):

    m x'' + c x' + f_s(x) + F_f = F,                                   Eq. (3.38)

integrated with the Newmark-beta average-acceleration method (gamma = 1/2, beta = 1/4) and
Newton-Raphson iteration in each step for the nonlinear springs (Section 2.1).

* Springs (:func:`spring_force`): linear f_s = k x; precompressed nonlinear-elastic cart
  (Section 4.4: k up to the precompression, ``stiffness_2`` beyond); bilinear hysteretic
  frame (Chapter 8: elastic k, post-yield ``stiffness_2``, kinematic hardening).
* Coulomb friction F_c that sticks (Fig. 3.8): while at rest the friction takes the smaller
  of the driving force and F_c, so a driving force below F_c never starts the motion, and a
  structure whose velocity reverses within a step stops there when the driving force is
  below F_c.  Stick and slip events are resolved at the integration step.

Units: kip, in, s; mass kip*s^2/in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import SystemConfig
from .data import Trace
from .errors import ConvergenceError, OptionError

_PURPOSE = "the expected structural response"
_GAMMA = 0.5
_BETA = 0.25


@dataclass(frozen=True)
class SpringModel:
    """Restoring force f_s(x) of the structure.

    Attributes
    ----------
    kind : str
        ``"linear"``, ``"precompressed"`` (Section 4.4) or ``"hysteretic"`` (Chapter 8).
    stiffness : float
        Initial stiffness k, kip/in.
    stiffness_2 : float
        Stiffness beyond the breakpoint, kip/in (equal to ``stiffness`` for ``"linear"``).
    breakpoint : float
        Precompression (``"precompressed"``) or yield displacement (``"hysteretic"``), in;
        ``math.inf`` for ``"linear"``.
    """

    kind: str
    stiffness: float
    stiffness_2: float
    breakpoint: float

    @property
    def is_hysteretic(self) -> bool:
        """True when the force depends on the displacement history."""
        return self.kind == "hysteretic"

    def trial(
        self, x: float, x_committed: float = 0.0, f_committed: float = 0.0
    ) -> tuple[float, float]:
        """Restoring force and tangent stiffness at displacement ``x``.

        Parameters
        ----------
        x : float
            Trial displacement, in.
        x_committed, f_committed : float
            Displacement (in) and restoring force (kip) of the last committed state; used
            only by the hysteretic spring (the elastic springs ignore them).

        Returns
        -------
        (force, tangent) : tuple of float
            kip and kip/in.
        """
        k, k2, d = self.stiffness, self.stiffness_2, self.breakpoint
        if self.kind == "linear":
            return k * x, k
        if self.kind == "precompressed":
            # Section 4.4: f = k x within the precompression, k d + k2 (|x| - d) beyond.
            if abs(x) <= d:
                return k * x, k
            return math.copysign(k * d + k2 * (abs(x) - d), x), k2
        # Bilinear kinematic hardening: elastic predictor, clipped to the two bounds
        # f = k2 x +- (k - k2) x_y.
        f = f_committed + k * (x - x_committed)
        upper = k2 * x + (k - k2) * d
        lower = k2 * x - (k - k2) * d
        if f > upper:
            return upper, k2
        if f < lower:
            return lower, k2
        return f, k

    def series(self, displacement: np.ndarray) -> np.ndarray:
        """Restoring force, kip, along a displacement history (in) starting from rest."""
        x = np.asarray(displacement, dtype=float)
        out = np.empty_like(x)
        xc, fc = 0.0, 0.0
        for i, xi in enumerate(x):
            fc, _ = self.trial(float(xi), xc, fc)
            xc = float(xi)
            out[i] = fc
        return out


def spring_force(cfg: SystemConfig) -> SpringModel:
    """The spring model of a system file (``cfg.spring``), Sections 4.4 and 8.

    Raises
    ------
    MissingKeyError
        When ``structure.stiffness`` (or the second stiffness / breakpoint) is missing.
    """
    k = cfg.require("structure.stiffness", _PURPOSE)
    kind = cfg.spring
    if kind == "linear":
        return SpringModel("linear", k, k, math.inf)
    k2 = cfg.require("structure.stiffness_2", _PURPOSE)
    key = "structure.precompression" if kind == "precompressed" else "structure.yield_displacement"
    return SpringModel(kind, k, k2, cfg.require(key, _PURPOSE))


@dataclass(frozen=True)
class ExpectedResponse:
    """Expected response of the structure alone under the effective force (Section 6.1.2).

    Attributes
    ----------
    time : numpy.ndarray
        s.
    displacement : numpy.ndarray
        in.
    velocity : numpy.ndarray
        in/s.
    acceleration : numpy.ndarray
        Relative acceleration, in/s^2.
    spring_force : numpy.ndarray
        Restoring force f_s, kip.
    friction_force : numpy.ndarray
        Coulomb friction force acting with the spring (resisting), kip.
    """

    time: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    spring_force: np.ndarray
    friction_force: np.ndarray

    def peaks(self) -> dict[str, float]:
        """Peak absolute displacement (in), velocity (in/s), acceleration (in/s^2), spring force (kip)."""
        return {
            "displacement": float(np.max(np.abs(self.displacement))),
            "velocity": float(np.max(np.abs(self.velocity))),
            "acceleration": float(np.max(np.abs(self.acceleration))),
            "spring_force": float(np.max(np.abs(self.spring_force))),
        }

    def to_dict(self) -> dict[str, float]:
        """Peak values for JSON (see :meth:`peaks`)."""
        return {f"peak_{k}": v for k, v in self.peaks().items()}


def expected_response(
    cfg: SystemConfig,
    force: Trace,
    *,
    initial_displacement: float = 0.0,
    initial_velocity: float = 0.0,
    substeps: int = 1,
    tolerance: float = 1e-9,
    max_iterations: int = 50,
) -> ExpectedResponse:
    """Integrate Eq. (3.38) under ``force`` with Newmark-beta average acceleration (Section 2.1).

    Parameters
    ----------
    cfg : SystemConfig
        Uses ``structure.mass``, ``structure.damping``, ``structure.friction`` and the
        spring keys (:func:`spring_force`).
    force : Trace
        Effective force F applied to the structure, kip (e.g. the command -m a_g).
    initial_displacement, initial_velocity : float
        Initial state, in and in/s (free-vibration checks); default at rest.
    substeps : int
        Integration steps per sample of ``force`` (the force is interpolated linearly);
        results are returned at the samples of ``force``.
    tolerance : float
        Newton-Raphson tolerance on the unbalanced force, relative to the largest of |F|, F_c,
        k |x_0| (or k x 0.001 in) and c |v_0|, -.
    max_iterations : int
        Newton-Raphson iterations allowed per step.

    Returns
    -------
    ExpectedResponse

    Raises
    ------
    ConvergenceError
        When Newton-Raphson does not converge within ``max_iterations`` in a step.
    """
    if force.units and force.units != "kip":
        raise OptionError(
            f"{force.provenance.source}: effective force must be in kip, got {force.units!r}"
        )
    if substeps < 1:
        raise OptionError(f"substeps must be at least 1, got {substeps}")
    m = cfg.require("structure.mass", _PURPOSE)
    c = cfg.require("structure.damping", _PURPOSE)
    f_c = cfg.require("structure.friction", _PURPOSE)
    spring = spring_force(cfg)
    p = np.asarray(force.samples, dtype=float)
    n = p.size
    if n == 0:
        raise OptionError(f"{force.provenance.source}: effective force has no samples")
    if not np.all(np.isfinite(p)):
        raise OptionError(f"{force.provenance.source}: effective force has non-finite samples")
    h = force.dt / substeps
    a1 = 1.0 / (_BETA * h * h)
    a2 = 1.0 / (_BETA * h)
    a3 = 1.0 / (2.0 * _BETA) - 1.0
    b1 = _GAMMA / (_BETA * h)
    b2 = 1.0 - _GAMMA / _BETA
    b3 = h * (1.0 - _GAMMA / (2.0 * _BETA))
    k_dyn = m * a1 + c * b1
    scale = max(
        float(np.max(np.abs(p))),
        f_c,
        spring.stiffness * max(abs(initial_displacement), 1e-3),
        c * abs(initial_velocity),
    )
    tol = tolerance * scale

    xs, vs, accs, fss, ffs = (np.empty(n) for _ in range(5))
    x, v = float(initial_displacement), float(initial_velocity)
    fs, _ = spring.trial(x, 0.0, 0.0)  # initial offset reached monotonically from rest
    stuck = False
    if v == 0.0 and f_c > 0.0 and abs(p[0] - fs) <= f_c:
        stuck, ff, acc = True, p[0] - fs, 0.0
    else:
        direction = math.copysign(1.0, v) if v != 0.0 else math.copysign(1.0, p[0] - fs)
        ff = direction * f_c
        acc = (p[0] - c * v - fs - ff) / m
    xs[0], vs[0], accs[0], fss[0], ffs[0] = x, v, acc, fs, ff

    def slide(x_n: float, v_n: float, a_n: float, f_n: float, p_next: float, fric: float, t: float):
        """One Newmark step with a fixed friction force; returns x, v, a, f_s."""
        x_new, f_new = x_n + h * v_n, f_n
        for _ in range(max_iterations):
            f_new, k_t = spring.trial(x_new, x_n, f_n)
            a_new = a1 * (x_new - x_n) - a2 * v_n - a3 * a_n
            v_new = b1 * (x_new - x_n) + b2 * v_n + b3 * a_n
            r = p_next - fric - m * a_new - c * v_new - f_new
            if abs(r) <= tol:
                return x_new, v_new, a_new, f_new
            x_new += r / (k_dyn + k_t)
        raise ConvergenceError(
            f"{force.provenance.source}: Newton-Raphson did not converge in {max_iterations} "
            f"iterations at t = {t:.4g} s (unbalanced force {abs(r):.3g} kip)"
        )

    for i in range(1, n):
        for j in range(1, substeps + 1):
            p_next = p[i - 1] + (p[i] - p[i - 1]) * j / substeps
            t_now = force.t0 + (i - 1 + j / substeps) * force.dt
            if stuck:
                drive = p_next - fs
                if abs(drive) <= f_c:
                    ff, acc, v = drive, 0.0, 0.0
                    continue
                stuck = False
                ff = math.copysign(f_c, drive)
                x, v, acc, fs = slide(x, 0.0, 0.0, fs, p_next, ff, t_now)
                continue
            direction = math.copysign(1.0, v) if v != 0.0 else math.copysign(1.0, ff or 1.0)
            fric = direction * f_c
            xn, vn, an, fsn = slide(x, v, acc, fs, p_next, fric, t_now)
            if f_c > 0.0 and vn * direction <= 0.0:
                # The velocity reversed within the step: it passed through rest.  Stick when the
                # driving force there is below the friction (Fig. 3.8); else slide back.
                f_stop, _ = spring.trial(xn, x, fs)
                if abs(p_next - f_stop) <= f_c:
                    x, fs, v, acc, ff, stuck = xn, f_stop, 0.0, 0.0, p_next - f_stop, True
                    continue
                fric = -fric
                xn, vn, an, fsn = slide(x, v, acc, fs, p_next, fric, t_now)
            x, v, acc, fs, ff = xn, vn, an, fsn, fric
        xs[i], vs[i], accs[i], fss[i], ffs[i] = x, v, acc, fs, ff

    arrays = [xs, vs, accs, fss, ffs]
    for a in arrays:
        a.setflags(write=False)
    t = force.times()
    t.setflags(write=False)
    return ExpectedResponse(t, *arrays)


__all__ = ["ExpectedResponse", "SpringModel", "expected_response", "spring_force"]
