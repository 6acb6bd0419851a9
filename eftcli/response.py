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

The spring, the friction and the integrator are compiled (:mod:`eftcli.sdof_kernel`, the
one definition of the structure that the damping fit's integrator shares); numba is
imported only when a response is computed or a spring evaluated.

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


@dataclass(frozen=True)
class SpringModel:
    """Restoring force f_s(x) of the structure, evaluated by the compiled spring
    (:func:`eftcli.sdof_kernel.spring_trial`, numba imported on the first evaluation).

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

    def packed(self) -> tuple[int, float, float, float]:
        """``(code, k, k2, breakpoint)``: the arguments of the compiled spring
        (:func:`eftcli.sdof_kernel.spring_trial`; codes :data:`eftcli.sdof_kernel.SPRING_CODES`).

        Raises
        ------
        OptionError
            For a kind other than the three models.
        """
        from .sdof_kernel import SPRING_CODES

        if self.kind not in SPRING_CODES:
            raise OptionError(f"unknown spring model {self.kind!r}")
        k, k2, xb = float(self.stiffness), float(self.stiffness_2), float(self.breakpoint)
        return SPRING_CODES[self.kind], k, k2, xb

    def _path(self, x: np.ndarray, xc: float, zc: float) -> tuple[np.ndarray, np.ndarray]:
        from .sdof_kernel import spring_path

        x = np.array(x, dtype=float)  # a writable copy: one compiled specialisation
        force, tangent = np.empty_like(x), np.empty_like(x)
        spring_path(x, *self.packed(), float(xc), float(zc), force, tangent)
        return force, tangent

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
            only by the hysteretic spring (the elastic springs ignore them), whose committed
            elastic-perfectly-plastic part is ``z_c = (f_c - k2 x_c) / (k - k2)``.

        Returns
        -------
        (force, tangent) : tuple of float
            kip and kip/in.
        """
        k, k2 = self.stiffness, self.stiffness_2
        zc = 0.0
        if self.is_hysteretic and k != k2:
            zc = (f_committed - k2 * x_committed) / (k - k2)
        force, tangent = self._path(np.array([x], dtype=float), x_committed, zc)
        return float(force[0]), float(tangent[0])

    def series(self, displacement: np.ndarray) -> np.ndarray:
        """Restoring force, kip, along a displacement history (in) starting from rest."""
        return self._path(displacement, 0.0, 0.0)[0]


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
    scale = max(
        float(np.max(np.abs(p))),
        f_c,
        spring.stiffness * max(abs(initial_displacement), 1e-3),
        c * abs(initial_velocity),
    )
    from .sdof_kernel import OK, newmark_response

    out = np.empty((5, n))
    status, where, residual = newmark_response(
        float(m),
        float(c),
        float(f_c),
        *spring.packed(),
        float(initial_displacement),
        float(initial_velocity),
        np.array(p, dtype=float),  # a writable copy: one compiled specialisation
        float(force.dt),
        int(substeps),
        tolerance * scale,
        int(max_iterations),
        out,
    )
    if status != OK:
        t = force.t0 + where * force.dt
        raise ConvergenceError(
            f"{force.provenance.source}: Newton-Raphson did not converge in {max_iterations} "
            f"iterations at t = {t:.4g} s (unbalanced force {abs(residual):.3g} kip)"
        )
    xs, vs, accs, fss, ffs = out
    arrays = [xs, vs, accs, fss, ffs]
    for a in arrays:
        a.setflags(write=False)
    t = force.times()
    t.setflags(write=False)
    return ExpectedResponse(t, *arrays)


__all__ = ["ExpectedResponse", "SpringModel", "expected_response", "spring_force"]
