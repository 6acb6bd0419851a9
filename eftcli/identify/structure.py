"""Structural properties: stiffness from a static loading test, damping and friction from a
free vibration (Section 4.4, Figs. 4.10-4.11; Section 8.2-8.3, Table 8.1).

Stiffness (Fig. 4.10)
---------------------
Least-squares line through the origin ``F = k x`` (the spring carries no force at rest,
Eq. 3.38).  With ``bilinear=True`` the precompressed cart spring of Section 4.4,
``F = k x`` for ``|x| <= d`` and ``sign(x) (k d + k_2 (|x| - d))`` beyond: for a given
breakpoint ``d`` the model is linear in ``(k, k_2)``, so ``d`` is found by a bounded
one-dimensional search of the residual sum of squares (a grid over the measured
displacements, then refined), each evaluation solving the linear problem exactly.

Damping and friction (Fig. 4.11)
--------------------------------
Eq. (3.38), ``m x'' + c x' + f_s(x) + F_f = F``, with the sticking Coulomb friction of
Fig. 3.8, is integrated from the recorded initial state and compared with the measured
displacement (or velocity); the viscous damping ``c``, the friction ``F_c`` (optionally
the mass, as in Section 8.2) and the initial displacement and velocity are adjusted by
nonlinear least squares (``scipy.optimize.least_squares``, trust-region reflective,
``c, F_c >= 0``), started from the three best points of a grid of damping ratios and frictions (the
objective has local minima where viscous and Coulomb decay trade off).
Confidence intervals (95 %) come from the Jacobian at the solution:
``cov = s^2 (J^T J)^-1`` with ``s^2`` the residual variance; those of the damping ratio
``zeta = c / (2 sqrt(k m))`` and natural frequency by first-order propagation.  The
residuals of a free vibration are correlated in time, so the intervals are indicative;
their lower ends are cut at 0 (every fitted quantity is non-negative).

Fit quality: the RMS residual is compared with the record's own noise, estimated from its
fourth difference (:func:`noise_rms`); a ratio above :data:`RESIDUAL_NOISE_WARNING` means
the model does not follow the record - typically a linear spring fitted to a motion beyond
the precompression (Section 4.4) or the yield (Chapter 8), or a stiffness that does not
match the record's period (``fit_mass`` absorbs that).  The spring: :func:`eftcli.identify.springs.spring_model`.
With ``force`` the measured actuator force is the input ``F`` (Section 7.3.1; e.g. the
table acceleration times the mass in Section 8.2); without it ``F = 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..constants import G
from ..data import Run
from ..errors import ConvergenceError, FormatError, OptionError
from ..limits import MIN_FREE_VIBRATION_CYCLES
from ..results import Column, Result, detail, quantity

# -- stiffness ---------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class StiffnessResult(Result):
    """Least-squares stiffness from a static loading test (Fig. 4.10).

    ``stiffness_2`` and ``precompression`` are ``None`` for the linear fit; ``model`` is
    ``"bilinear"`` or ``"linear"``.  ``displacement`` and ``force`` hold the data (in, kip)
    for plots.
    """

    stiffness: float = quantity("kip/in", "Eq. 3.38, Fig. 4.10", "(initial) stiffness k")
    stiffness_2: float | None = quantity(
        "kip/in", "Section 4.4", "stiffness beyond the precompression k_2"
    )
    precompression: float | None = quantity("in", "Section 4.4", "breakpoint displacement d")
    r_squared: float = quantity("-", "", "coefficient of determination of the fit")
    rms_error: float = quantity("kip", "", "RMS force residual")
    model: str = quantity("", "Section 4.4", "bilinear or linear", init=False)
    samples: int = quantity("", "", "points used")
    displacement: np.ndarray | None = detail("measured displacement, in")
    force: np.ndarray | None = detail("measured force, kip")

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", "linear" if self.stiffness_2 is None else "bilinear")

    def tables(self) -> dict[str, dict[str, Column]]:
        """The measured points as the ``static_load`` table (for the figure of the report)."""
        if self.displacement is None or self.force is None:
            return {}
        return {
            "static_load": {
                "displacement": Column(self.displacement, "in"),
                "force": Column(self.force, "kip"),
            }
        }

    @classmethod
    def _details(cls, tables: Any) -> dict[str, Any]:
        t = tables.get("static_load")
        if not t or "displacement" not in t or "force" not in t:
            return {}
        return {"displacement": np.asarray(t["displacement"]), "force": np.asarray(t["force"])}

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Fitted restoring force at displacement ``x`` (in), kip."""
        x = np.asarray(x, dtype=float)
        if self.stiffness_2 is None or self.precompression is None:
            return self.stiffness * x
        return _bilinear(x, self.stiffness, self.stiffness_2, self.precompression)


def _bilinear(x: np.ndarray, k: float, k2: float, d: float) -> np.ndarray:
    beyond = np.maximum(np.abs(x) - d, 0.0) * np.sign(x)
    return k * (x - beyond) + k2 * beyond


def _bilinear_given_d(x: np.ndarray, f: np.ndarray, d: float) -> tuple[float, float, float]:
    beyond = np.maximum(np.abs(x) - d, 0.0) * np.sign(x)
    a = np.column_stack([x - beyond, beyond])
    coef, *_ = np.linalg.lstsq(a, f, rcond=None)
    r = f - a @ coef
    return float(coef[0]), float(coef[1]), float(r @ r)


def identify_stiffness(
    displacement: np.ndarray, force: np.ndarray, *, bilinear: bool = False, source: str = "data"
) -> StiffnessResult:
    """Fit the static force-displacement relation (Fig. 4.10).

    Parameters
    ----------
    displacement : numpy.ndarray
        Measured displacement, in.
    force : numpy.ndarray
        Measured force, kip.
    bilinear : bool
        Fit initial stiffness, reduced stiffness and the precompression (Section 4.4).
    source : str
        Name for error messages.

    Raises
    ------
    OptionError
        For too few points, non-finite values or no displacement beyond the breakpoint.
    """
    x = np.asarray(displacement, dtype=float)
    f = np.asarray(force, dtype=float)
    if x.shape != f.shape or x.ndim != 1:
        raise OptionError(f"{source}: displacement and force must be 1-D of equal length")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(f))):
        raise OptionError(f"{source}: displacement and force must be finite")
    need = 6 if bilinear else 3
    if x.size < need:
        raise OptionError(f"{source}: {x.size} points; the fit needs at least {need}")
    if not np.any(x != 0):
        raise OptionError(f"{source}: all displacements are zero")
    ss_tot = float(np.sum((f - f.mean()) ** 2))
    if not bilinear:
        k = float(x @ f / (x @ x))
        r = f - k * x
        ssr = float(r @ r)
        k2 = d = None
    else:
        from scipy.optimize import minimize_scalar

        ax = np.sort(np.unique(np.abs(x)))
        if ax.size < 6:
            raise OptionError(f"{source}: too few distinct displacements for a bilinear fit")
        grid = ax[1:-2]  # at least two points beyond every candidate breakpoint
        sse = np.array([_bilinear_given_d(x, f, dd)[2] for dd in grid])
        i = int(np.argmin(sse))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        if hi > lo:
            sol = minimize_scalar(
                lambda dd: _bilinear_given_d(x, f, dd)[2],
                bounds=(lo, hi),
                method="bounded",
                options={"xatol": 1e-6 * ax[-1]},
            )
            d = float(sol.x) if sol.fun <= sse[i] else float(grid[i])
        else:
            d = float(grid[i])
        k, k2, ssr = _bilinear_given_d(x, f, d)
    return StiffnessResult(
        stiffness=k,
        stiffness_2=k2,
        precompression=d,
        r_squared=1.0 - ssr / ss_tot if ss_tot > 0 else 1.0,
        rms_error=math.sqrt(ssr / x.size),
        samples=int(x.size),
        displacement=x,
        force=f,
    )


# -- damping and friction ---------------------------------------------------------------


def _as_spring(spring: Any) -> Any:
    """The :class:`eftcli.response.SpringModel` of ``spring`` (a model or a linear stiffness,
    kip/in)."""
    from ..response import SpringModel

    if isinstance(spring, int | float):
        k = float(spring)
        return SpringModel("linear", k, k, math.inf)
    return spring


def noise_rms(y: np.ndarray) -> float:
    """RMS of the white measurement noise of a smooth record, units of ``y``.

    From the fourth difference, which removes a slow response but keeps white noise
    (variance 70 sigma^2), with a robust (median absolute deviation) scale.
    """
    d4 = np.diff(np.asarray(y, dtype=float), 4)
    if d4.size < 5:
        return 0.0
    return 1.4826 * float(np.median(np.abs(d4 - np.median(d4)))) / math.sqrt(70.0)


#: Residual-to-noise ratio above which the fitted model is reported as not following the record.
RESIDUAL_NOISE_WARNING = 3.0
#: Smallest noise used in that ratio, as a fraction of the record's peak (about the resolution
#: of a 16-bit conversion): a noise-free synthetic record is judged against this instead.
NOISE_FLOOR_FRACTION = 1e-4


def simulate_sdof(
    *,
    mass: float,
    damping: float,
    friction: float,
    spring: Any,
    force: np.ndarray,
    dt: float,
    initial_displacement: float = 0.0,
    initial_velocity: float = 0.0,
    substeps: int = 10,
) -> tuple[np.ndarray, np.ndarray]:
    """Displacement (in) and velocity (in/s) of Eq. (3.38) with sticking friction.

    Velocity Verlet with the zero-velocity crossings located within the step
    (:func:`eftcli.sdof_kernel.verlet_response`).

    Parameters
    ----------
    mass : float
        kip*s^2/in.
    damping : float
        Viscous damping c, kip*s/in.
    friction : float
        Coulomb friction F_c, kip.
    spring : SpringModel or float
        :func:`eftcli.response.spring_force` model, or a linear stiffness in kip/in.
    force : numpy.ndarray
        Input force F at the samples, kip (zeros for a free vibration).
    dt : float
        Sample interval, s.
    initial_displacement, initial_velocity : float
        in, in/s.
    substeps : int
        Integration steps per sample.
    """
    from ..sdof_kernel import verlet_response

    p = np.array(force, dtype=float)  # a writable copy: one compiled specialisation
    xs = np.empty(p.size)
    vs = np.empty(p.size)
    verlet_response(
        float(mass),
        float(damping),
        float(friction),
        *_as_spring(spring).packed(),
        float(initial_displacement),
        float(initial_velocity),
        p,
        float(dt),
        int(substeps),
        xs,
        vs,
    )
    return xs, vs


@dataclass(frozen=True, kw_only=True)
class DampingResult(Result):
    """Viscous damping, Coulomb friction (and mass) from a free vibration (Section 4.4).

    ``rms_error`` and ``noise_rms`` are in the units of the compared ``response`` (in for
    the displacement, in/s for the velocity).  ``stiffness_2`` and ``breakpoint`` (the
    precompression or yield displacement of the spring used) are ``None`` for a linear
    spring.  ``time``, ``measured`` and ``fitted`` hold the fitted part of the record (s
    and response units) for the plot.
    """

    damping_ratio: float = quantity("-", "Section 4.4", "zeta = c / (2 sqrt(k m))")
    damping_coefficient: float = quantity("kip*s/in", "Eq. 3.38", "viscous damping c")
    friction: float = quantity("kip", "Eq. 3.38, Fig. 3.8", "Coulomb friction F_c")
    mass: float = quantity("kip*s^2/in", "Eq. 3.38, Section 8.2", "m (fitted with fit_mass)")
    weight: float = quantity("kip", "Section 4.4", "W = m g", init=False)
    stiffness: float = quantity("kip/in", "Eq. 3.38", "initial stiffness k used")
    stiffness_2: float | None = quantity("kip/in", "Section 4.4, Chapter 8", "second stiffness")
    breakpoint: float | None = quantity(
        "in", "Section 4.4, Chapter 8", "precompression or yield displacement"
    )
    natural_frequency_hz: float = quantity("Hz", "Eq. 3.38", "sqrt(k/m) / (2 pi)")
    initial_displacement: float = quantity("in", "", "fitted initial displacement")
    initial_velocity: float = quantity("in/s", "", "fitted initial velocity")
    rms_error: float = quantity("in", "", "RMS residual of the compared response")
    noise_rms: float = quantity("in", "", "measurement noise of the record (fourth difference)")
    residual_to_noise: float | None = quantity(
        "-", "", "RMS residual over the record's noise (about 1 when the model follows)", init=False
    )
    confidence_95: dict[str, list[float]] = quantity(
        "", "", "{quantity: [low, high]} 95 % intervals from the Jacobian"
    )
    response: str = quantity("", "Sections 8.2, 8.3", "displacement or velocity")
    fit_mass: bool = quantity("", "Section 8.2", "the mass was fitted")
    force_input: str | None = quantity("", "Section 7.3.1", "channel of the input force")
    spring: str = quantity("", "Section 4.4, Chapter 8", "spring model")
    samples: int | None = quantity("", "", "samples fitted", init=False)
    evaluations: int = quantity("", "", "model evaluations of the final fit")
    fit_duration: float = quantity("s", "", "length of the fitted part (to the end of the motion)")
    time: np.ndarray | None = detail("time of the fitted part, s")
    measured: np.ndarray | None = detail("measured response (in or in/s)")
    fitted: np.ndarray | None = detail("fitted response (in or in/s)")

    def __post_init__(self) -> None:
        object.__setattr__(self, "weight", self.mass * G)
        object.__setattr__(self, "samples", None if self.time is None else int(self.time.size))
        ratio = None
        if self.measured is not None:
            # The noise is taken as at least NOISE_FLOOR_FRACTION of the record's peak.
            floor = NOISE_FLOOR_FRACTION * float(np.max(np.abs(self.measured), initial=0.0))
            noise = max(self.noise_rms, floor)
            ratio = self.rms_error / noise if noise > 0 else None
        object.__setattr__(self, "residual_to_noise", ratio)

    def tables(self) -> dict[str, dict[str, Column]]:
        """The fitted part of the record, measured and fitted, as the ``free_vibration``
        table (for the figure of the report)."""
        if self.time is None or self.measured is None or self.fitted is None:
            return {}
        unit = self.response_unit
        return {
            "free_vibration": {
                "time": Column(self.time, "s"),
                "measured": Column(self.measured, unit),
                "fitted": Column(self.fitted, unit),
            }
        }

    @classmethod
    def _details(cls, tables: Any) -> dict[str, Any]:
        t = tables.get("free_vibration")
        if not t or not all(k in t for k in ("time", "measured", "fitted")):
            return {}
        return {k: np.asarray(t[k], dtype=float) for k in ("time", "measured", "fitted")}

    @property
    def response_unit(self) -> str:
        """Unit of the compared response: in or in/s."""
        return "in" if self.response == "displacement" else "in/s"

    @property
    def follows_record(self) -> bool:
        """False when the residual exceeds :data:`RESIDUAL_NOISE_WARNING` x the noise."""
        ratio = self.residual_to_noise
        return ratio is None or ratio <= RESIDUAL_NOISE_WARNING

    def record_units(self) -> dict[str, str]:
        """The declared units, with the residual and noise in the compared response's unit."""
        return {
            **super().record_units(),
            "rms_error": self.response_unit,
            "noise_rms": self.response_unit,
        }


def _crossing_period(y: np.ndarray, dt: float) -> float | None:
    """Median interval between upward zero crossings while the response is large, s.

    Only the part before the response last exceeds 20 % of its peak is used, so that noise
    around the final rest position adds no spurious crossings; ``None`` with fewer than 3.
    """
    big = np.flatnonzero(np.abs(y) > 0.2 * float(np.max(np.abs(y))))
    u = y[: int(big[-1]) + 1] if big.size else y
    k = np.flatnonzero((u[:-1] < 0) & (u[1:] >= 0))
    if k.size < 3:
        return None
    t = (k + u[k] / (u[k] - u[k + 1])) * dt
    return float(np.median(np.diff(t)))


def motion_end(y: np.ndarray, dt: float, period: float) -> int:
    """Index just past the end of the motion of a free vibration (one period of margin).

    The noise level is estimated from the fourth difference of the samples (which removes
    a slow vibration but keeps white noise: ``sigma = MAD-std(D^4 y) / sqrt(70)``); the
    motion has ended where the range of the response (smoothed by a running mean over a
    sixth of a period) over every later window of one ``period`` (s) stays below
    ``8 sigma / sqrt(samples averaged)`` and 0.1 % of the largest value.  Once stuck,
    the response carries only the final rest position, which jumps between friction values
    (one half cycle more or less), so the fit stops there.
    """
    n = y.size
    w = max(int(round(period / dt)), 2)
    if n < 2 * w + 5:
        return n
    sigma = noise_rms(y)
    ms = max(1, w // 6)  # running mean over a sixth of a period: noise / sqrt(ms)
    smooth = np.convolve(y, np.ones(ms) / ms, mode="valid")
    threshold = max(8.0 * sigma / math.sqrt(ms), 1e-3 * float(np.max(np.abs(y))))
    from numpy.lib.stride_tricks import sliding_window_view

    win = sliding_window_view(smooth, w)
    moving = np.flatnonzero(np.ptp(win, axis=1) > threshold)
    if moving.size == 0:
        return n
    return int(min(n, moving[-1] + 2 * w))


def identify_damping(
    run: Run,
    *,
    mass: float,
    spring: Any,
    response: str = "displacement",
    velocity: str = "velocity",
    displacement: str = "displacement",
    force: str | None = None,
    fit_mass: bool = False,
    substeps: int = 10,
) -> DampingResult:
    """Fit viscous damping and Coulomb friction (and the mass) to a free vibration.

    Parameters
    ----------
    run : Run
        Free-vibration record from release (Fig. 4.11) with the ``response`` channel.
    mass : float
        Structural mass m, kip*s^2/in (the start value when ``fit_mass``).
    spring : SpringModel or float
        Spring model (:func:`eftcli.response.spring_force`) or a linear stiffness, kip/in.
    response : {"displacement", "velocity"}
        Which response to compare (Section 8.2 used velocity, Section 8.3 displacement).
    velocity, displacement : str
        Channel names of the two responses, in/s and in.
    force : str, optional
        Channel of a measured input force, kip (Section 7.3.1); default free vibration.
    fit_mass : bool
        Fit the mass as well (Section 8.2).
    substeps : int
        Integration steps per sample.

    Returns
    -------
    DampingResult

    Raises
    ------
    OptionError
        For a bad option or a missing channel.
    FormatError
        For a free vibration (no ``force``) of fewer than
        :data:`~eftcli.limits.MIN_FREE_VIBRATION_CYCLES` cycles of motion (of the period
        of ``k`` and ``mass``): too short to tell viscous damping from friction.
    ConvergenceError
        When the least-squares fit fails.
    """
    from scipy.optimize import least_squares

    if response not in ("displacement", "velocity"):
        raise OptionError(f"--response {response!r}: must be 'displacement' or 'velocity'")
    if not (mass > 0 and math.isfinite(mass)):
        raise OptionError(f"mass {mass!r}: must be positive (kip*s^2/in)")
    if substeps < 1:
        raise OptionError(f"--substeps {substeps}: must be at least 1")
    model = _as_spring(spring)
    _, k, k2, bp = model.packed()
    if not (k > 0 and math.isfinite(k)):
        raise OptionError(f"--stiffness {k!r}: must be positive (kip/in)")
    src = run.provenance.source
    channel = displacement if response == "displacement" else velocity
    y = np.asarray(run.trace(channel).samples, dtype=float)
    p = np.zeros(run.npts) if force is None else np.asarray(run.trace(force).samples, dtype=float)
    dt = run.dt
    n_all = y.size
    if n_all < 20:
        raise OptionError(f"{src}: {n_all} samples; a free-vibration fit needs at least 20")
    scale_y = float(np.max(np.abs(y)))
    if scale_y == 0:
        raise OptionError(f"{src}: the {channel} channel is zero throughout")

    # Initial state from the data: measured displacement (and velocity) at the first sample.
    if displacement in run.channels:
        d = np.asarray(run.channels[displacement], dtype=float)
        x0 = float(np.mean(d[:3]) if response == "displacement" else d[0])
    else:
        x0 = 0.0
    if velocity in run.channels:
        v0 = float(run.channels[velocity][0])
    elif displacement in run.channels:
        v0 = float((run.channels[displacement][2] - run.channels[displacement][0]) / (2 * dt))
    else:
        v0 = 0.0
    # Fit up to the end of the motion (free vibration only: a forced run moves throughout).
    period = 2.0 * math.pi / math.sqrt(k / mass)
    n = motion_end(y, dt, period) if force is None else n_all
    n = max(n, min(n_all, 20))
    cycles = (n - 1) * dt / period
    if force is None and cycles < MIN_FREE_VIBRATION_CYCLES.value:
        # Two peaks fit a viscous (exponential) and a Coulomb (linear) decay equally well:
        # a shorter record gives a meaningless split between damping and friction.
        raise FormatError(
            f"{src}: the free vibration moves for {(n - 1) * dt:.3g} s, {cycles:.2g} cycles of "
            f"the {1 / period:.3g} Hz mode of k and m; {MIN_FREE_VIBRATION_CYCLES.rule}: "
            "record longer (or check --stiffness and the mass)"
        )
    y = y[:n]
    p = p[:n]
    crit = 2.0 * math.sqrt(k * mass)
    amp = max(abs(x0), scale_y if response == "displacement" else scale_y / math.sqrt(k / mass))

    def simulate(theta: np.ndarray) -> np.ndarray:
        c, fc, xi, vi = theta[:4]
        m = theta[4] * mass if fit_mass else mass
        xs, vs = simulate_sdof(
            mass=m,
            damping=c * crit,
            friction=fc * k * amp,
            spring=spring,
            force=p,
            dt=dt,
            initial_displacement=xi * amp,
            initial_velocity=vi * amp * math.sqrt(k / mass),
            substeps=substeps,
        )
        return xs if response == "displacement" else vs

    def residual(theta: np.ndarray) -> np.ndarray:
        return (simulate(theta) - y) / scale_y

    # Parameters: zeta (vs the given mass), F_c / (k amp), x0 / amp, v0 / (amp omega) [, m / m0].
    v_scale = amp * math.sqrt(k / mass)
    start = [x0 / amp, v0 / v_scale]
    m_start = 1.0
    if fit_mass:
        measured_period = _crossing_period(y, dt)
        if measured_period is not None:  # start the mass from the measured period
            m_start = float(np.clip(k * (measured_period / (2.0 * math.pi)) ** 2 / mass, 0.25, 4.0))
    lb = [0.0, 0.0, -np.inf, -np.inf, *([0.2] if fit_mass else [])]
    ub = [np.inf, np.inf, np.inf, np.inf, *([5.0] if fit_mass else [])]
    # Grid of damping ratios x frictions (F_c / (k amp)); the objective has local minima
    # (viscous and Coulomb decay trade off), so the best few grid points each start a fit.
    grid = []
    for z in np.geomspace(0.001, 0.3, 12):
        for fr in (0.0, *np.geomspace(5e-4, 0.05, 8)):
            th = np.array([z * math.sqrt(m_start), fr, *start, *([m_start] if fit_mass else [])])
            grid.append((float(np.sum(residual(th) ** 2)), th))
    grid.sort(key=lambda item: item[0])
    sol = None
    for _, th0 in grid[:3]:
        try:
            trial = least_squares(
                residual,
                np.clip(th0, lb, ub),
                bounds=(lb, ub),
                x_scale="jac",
                diff_step=1e-4,
                max_nfev=300,
            )
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise ConvergenceError(f"{src}: damping fit failed ({exc})") from None
        if trial.status > 0 and (sol is None or trial.cost < sol.cost):
            sol = trial
    if sol is None:
        raise ConvergenceError(f"{src}: damping fit did not converge from any start")
    th = sol.x
    m = th[4] * mass if fit_mass else mass
    c = th[0] * crit
    fc = th[1] * k * amp
    zeta = c / (2.0 * math.sqrt(k * m))
    fn = math.sqrt(k / m) / (2.0 * math.pi)
    fitted = simulate(th)
    rms = float(np.sqrt(np.mean((fitted - y) ** 2)))

    # Covariance of the scaled parameters from the Jacobian (Gauss-Newton approximation).
    jac = sol.jac
    dof = max(n - th.size, 1)
    s2 = 2.0 * sol.cost / dof
    try:
        cov = s2 * np.linalg.pinv(jac.T @ jac)
    except np.linalg.LinAlgError:
        cov = np.full((th.size, th.size), np.nan)

    def interval(value: float, grad: np.ndarray) -> list[float]:
        # Every reported quantity is non-negative (the fit is bounded at 0): so is the band.
        var = float(grad @ cov @ grad)
        half = 1.96 * math.sqrt(var) if var >= 0 and math.isfinite(var) else math.nan
        return [max(value - half, 0.0) if math.isfinite(half) else math.nan, value + half]

    gz = np.zeros(th.size)
    gc = np.zeros(th.size)
    gf = np.zeros(th.size)
    gc[0] = crit
    gf[1] = k * amp
    # zeta = th0 crit / (2 sqrt(k m0 th4)) = th0 / sqrt(th4)
    if fit_mass:
        gz[0] = 1.0 / math.sqrt(th[4])
        gz[4] = -0.5 * th[0] * th[4] ** -1.5
    else:
        gz[0] = 1.0
    ci = {
        "damping_ratio": interval(zeta, gz),
        "damping_coefficient": interval(c, gc),
        "friction": interval(fc, gf),
    }
    if fit_mass:
        gm = np.zeros(th.size)
        gm[4] = mass
        gw = np.zeros(th.size)
        gw[4] = -0.5 * fn / th[4]
        ci["mass"] = interval(m, gm)
        ci["natural_frequency_hz"] = interval(fn, gw)
    ci = {key: [float(a) if math.isfinite(a) else None for a in v] for key, v in ci.items()}
    linear = model.kind == "linear"
    return DampingResult(
        damping_ratio=zeta,
        damping_coefficient=c,
        friction=fc,
        mass=m,
        stiffness=k,
        natural_frequency_hz=fn,
        initial_displacement=float(th[2] * amp),
        initial_velocity=float(th[3] * v_scale),
        rms_error=rms,
        confidence_95=ci,
        response=response,
        fit_mass=fit_mass,
        force_input=force,
        spring=model.kind,
        evaluations=int(sol.nfev),
        fit_duration=float((n - 1) * dt),
        time=run.times()[:n],
        measured=y,
        fitted=fitted,
        stiffness_2=None if linear else k2,
        breakpoint=None if linear else bp,
        noise_rms=noise_rms(y),
    )


__all__ = [
    "NOISE_FLOOR_FRACTION",
    "DampingResult",
    "StiffnessResult",
    "RESIDUAL_NOISE_WARNING",
    "identify_damping",
    "identify_stiffness",
    "noise_rms",
    "simulate_sdof",
]
