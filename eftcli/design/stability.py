"""Stability of the force-controlled system: maximum controller P gain (Section 4.5, Appendix 3).

The linearized system with the second-order servovalve has the transfer function of
Eq. (5.1); its denominator is the 5th-order characteristic polynomial

    D(s) = [A^2 s + (K_a s + C_l)(m s^2 + c s + k)] (tau A_v s^2 + A_v s + K_3 K_vp) x_vmax
           + A K_v C_F K_vp G_p (m s^2 + c s + k),                          Eq. (5.1)

which is linear in G_p: D(s) = D_0(s) + G_p D_1(s).

The controller enters as its proportional gain only: the derivative gain G_d is left out
of D(s), as in the Appendix 3 analysis that gives Eq. (4.9), so :attr:`GainResult.max_p_gain`
is the thesis's quantity.  The limit a lab must respect is that of the loop as it runs
(PD controller, leakage, the DSP's start-up without compensation and the compensated loop:
:mod:`eftcli.design.loop`); :attr:`GainResult.loop` holds it and :attr:`GainResult.stable`
is its verdict.  Because a D gain adds phase lead at the ~60 Hz servovalve mode,
:attr:`GainResult.max_p_gain_with_d_gain` repeats the roots analysis with the PD controller
G_p + G_d s of the system file (D(s) = D_0(s) + (G_p + G_d s) D_1(s)), for information.  The maximum stable gain is where the
first column of the Routh array (Section 2.3.3) first loses its sign as G_p grows; it is
cross-checked against the roots of D(s) (the gain at which the largest real part crosses
zero).  :func:`leakage_curve` repeats this over the proportional leakage C_l (Fig. 7.2).

Units: s, in, in^2, in^3/s, ksi, kip; G_p dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..config import STEP_REQUIREMENTS, SystemConfig
from ..errors import ConvergenceError, OptionError

_PURPOSE = "the maximum controller P gain (eft design gain)"


@dataclass(frozen=True)
class LinearModel:
    """Parameters of the linearized force-controlled system of Eq. (5.1).

    Attributes (units): m kip*s^2/in, c kip*s/in, k kip/in, area in^2, compressibility
    in^3/ksi, leakage in^3/s/ksi, flow_gain in^3/s, pilot_flow_gain in^3/s/V,
    pilot_time_constant s, spool_area in^2, lvdt_gain V/in, max_stroke in,
    force_conversion V/kip, d_gain s.  ``d_gain`` is 0 (ignored, as in Appendix 3) unless
    set explicitly with :meth:`with_d_gain`.
    """

    mass: float
    damping: float
    stiffness: float
    area: float
    compressibility: float
    leakage: float
    flow_gain: float
    pilot_flow_gain: float
    pilot_time_constant: float
    spool_area: float
    lvdt_gain: float
    max_stroke: float
    force_conversion: float
    d_gain: float = 0.0

    @classmethod
    def from_config(cls, cfg: SystemConfig, leakage: float | None = None) -> LinearModel:
        """Read the model from a system file; ``leakage`` (in^3/s/ksi) overrides C_l."""
        # The keys `eft config check` lists for this step; each field is named as its key.
        vals = {
            key.split(".")[1]: cfg.require(key, _PURPOSE)
            for key in STEP_REQUIREMENTS["design gain"]
        }
        if leakage is not None:
            if not (math.isfinite(leakage) and leakage >= 0):
                raise OptionError(f"leakage must be non-negative, got {leakage!r} in^3/s/ksi")
            vals["leakage"] = float(leakage)
        return cls(**vals)

    def with_d_gain(self, d_gain: float) -> LinearModel:
        """The same model with the PD controller G_p + G_d s (``d_gain`` = G_d, s)."""
        from dataclasses import replace

        if not (math.isfinite(d_gain) and d_gain >= 0):
            raise OptionError(f"D gain must be non-negative, got {d_gain!r} s")
        return replace(self, d_gain=float(d_gain))

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """(D_0, D_1), coefficients highest power first, with D(s) = D_0(s) + G_p D_1(s)."""
        struct = np.array([self.mass, self.damping, self.stiffness])
        act = np.polyadd(
            np.polymul([self.compressibility, self.leakage], struct), [self.area**2, 0.0]
        )
        valve = self.max_stroke * np.array(
            [
                self.pilot_time_constant * self.spool_area,
                self.spool_area,
                self.lvdt_gain * self.pilot_flow_gain,
            ]
        )
        d0 = np.polymul(act, valve)
        d1 = self.area * self.flow_gain * self.force_conversion * self.pilot_flow_gain * struct
        if self.d_gain:
            # PD controller: (G_p + G_d s) D_1(s) = G_p D_1(s) + G_d s D_1(s).
            d0 = np.polyadd(d0, self.d_gain * np.polymul([1.0, 0.0], d1))
        d1 = np.concatenate([np.zeros(d0.size - d1.size), d1])
        return d0, d1


@lru_cache(maxsize=64)
def _polynomials(model: LinearModel) -> tuple[np.ndarray, np.ndarray]:
    # the scans of the maximum gain evaluate D_0 + G_p D_1 hundreds of times per model
    return model.polynomials()


def characteristic_polynomial(model: LinearModel, p_gain: float) -> np.ndarray:
    """Coefficients a_5 ... a_0 of the denominator of Eq. (5.1) at controller gain ``p_gain``."""
    d0, d1 = _polynomials(model)
    return d0 + p_gain * d1


def routh_array(coefficients: np.ndarray) -> np.ndarray:
    """Routh array of a polynomial (coefficients highest power first), Section 2.3.3.

    Row i holds the coefficients of the s^(n-i) row.  Each new element is
    (r1[0] r2[j+1] - r2[0] r1[j+1]) / r1[0], with r2 and r1 the rows two and one above.
    A zero first element is replaced by a tiny positive number (epsilon method) so the
    array can be completed.

    Returns
    -------
    numpy.ndarray
        Shape (n+1, ceil((n+1)/2)); unused trailing entries are 0.
    """
    a = np.trim_zeros(np.asarray(coefficients, dtype=float), "f")
    n = a.size - 1
    if n < 1:
        raise OptionError("the characteristic polynomial must have degree 1 or more")
    width = (n + 2) // 2
    table = np.zeros((n + 1, width + 1))
    table[0, : a[0::2].size] = a[0::2]
    table[1, : a[1::2].size] = a[1::2]
    eps = 1e-12 * float(np.max(np.abs(a)))
    for i in range(2, n + 1):
        up2, up1 = table[i - 2], table[i - 1]
        pivot = up1[0] if up1[0] != 0.0 else eps
        for j in range(width):
            table[i, j] = (pivot * up2[j + 1] - up2[0] * up1[j + 1]) / pivot
    return table[:, :width]


def routh_first_column(coefficients: np.ndarray) -> np.ndarray:
    """First column of the Routh array (see :func:`routh_array`)."""
    return routh_array(coefficients)[:, 0]


def sign_changes(column: np.ndarray) -> int:
    """Number of sign changes down the first column = number of right-half-plane roots."""
    s = np.sign(column)
    s = s[s != 0]
    return int(np.sum(s[1:] != s[:-1]))


def _routh_stable(model: LinearModel, g: float) -> bool:
    col = routh_first_column(characteristic_polynomial(model, g))
    return bool(np.all(col > 0) or np.all(col < 0))


def _max_real(model: LinearModel, g: float) -> float:
    return float(np.max(np.roots(characteristic_polynomial(model, g)).real))


def _first_crossing(pred, lo: float, hi: float, n: int = 400) -> tuple[float, float] | None:
    """Bracket of the first gain (geometric scan lo..hi) where ``pred`` turns False."""
    grid = np.geomspace(lo, hi, n)
    if not pred(grid[0]):
        return (0.0, float(grid[0]))
    for g0, g1 in zip(grid[:-1], grid[1:], strict=True):
        if not pred(g1):
            return float(g0), float(g1)
    return None


def _bisect(pred, lo: float, hi: float, rtol: float = 1e-12) -> float:
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if pred(mid):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class Pole:
    """One root of the characteristic polynomial.

    Attributes
    ----------
    real, imag : float
        rad/s.
    frequency_hz : float
        Natural frequency |s| / (2 pi), Hz.
    damping_ratio : float
        -Re(s) / |s|, -.
    """

    real: float
    imag: float
    frequency_hz: float
    damping_ratio: float


def poles(model: LinearModel, p_gain: float) -> list[Pole]:
    """Roots of Eq. (5.1)'s denominator at ``p_gain``, sorted by frequency (upper half-plane and real)."""
    out = []
    for r in np.roots(characteristic_polynomial(model, p_gain)):
        w = abs(r)
        out.append(
            Pole(
                float(r.real),
                float(r.imag),
                float(w / (2 * math.pi)),
                float(-r.real / w) if w else 1.0,
            )
        )
    out.sort(key=lambda p: (p.frequency_hz, -p.imag))
    return out


@dataclass(frozen=True)
class GainResult:
    """Result of ``eft design gain``.

    Attributes
    ----------
    max_p_gain : float
        Largest stable controller P gain from the Routh criterion, -.
    max_p_gain_roots : float
        The same from the roots (largest real part crossing zero), -.
    p_gain : float
        The gain at which the array and poles are reported (``controller.p_gain``), -.
    coefficients : tuple of float
        a_5 ... a_0 of D(s) at ``p_gain`` (units of s^-i per term; kip, in, s).
    routh_first_column : tuple of float
        First column of the Routh array at ``p_gain``.
    routh_array : tuple of tuple of float
        The whole array at ``p_gain``.
    poles : tuple of Pole
        Roots of D(s) at ``p_gain``.
    stable : bool
        True when the loop as run is stable at ``p_gain``: the PD controller with the
        system file's G_d, the leakage, the DSP's start-up without compensation and the
        compensated loop (:attr:`loop`; the check ``eft check`` makes).  The poles and the
        Routh array above are the Appendix 3 model's; :attr:`stable_p_only` is its verdict.
    stable_p_only : bool
        True when every pole of the P-only model (Appendix 3) at ``p_gain`` has a negative
        real part.
    leakage : float
        Proportional leakage C_l used, in^3/s/ksi.
    crossing_frequency_hz : float
        Frequency of the pole pair that crosses the imaginary axis at ``max_p_gain``, Hz.
    d_gain : float
        The system file's controller D gain G_d, s.  It is NOT part of the model behind
        ``max_p_gain``, the Routh array or the poles (as in Appendix 3).
    max_p_gain_with_d_gain : float
        Maximum stable G_p with the PD controller G_p + G_d s (roots), for information, -.
    loop : eftcli.design.loop.StabilityAssessment or None
        The loop as run (:func:`eftcli.design.loop.assess_config`); its ``limit`` is the
        P gain limit ``eft check`` applies.  ``None`` when the system file lacks the
        compensation keys (the start-up loop alone is then in ``loop_startup_only``).
    """

    max_p_gain: float
    max_p_gain_roots: float
    p_gain: float
    coefficients: tuple[float, ...]
    routh_first_column: tuple[float, ...]
    routh_array: tuple[tuple[float, ...], ...]
    poles: tuple[Pole, ...]
    stable: bool
    leakage: float
    crossing_frequency_hz: float
    d_gain: float
    max_p_gain_with_d_gain: float
    stable_p_only: bool = False
    loop: object = None

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dictionary (poles as [real, imag] pairs, rad/s).  ``p_gain_limit``,
        ``p_gain_margin`` and ``stable`` are the loop as run (``eft check``); ``max_p_gain``,
        the Routh array and the poles the P-only model of Appendix 3."""
        loop = self.loop
        return {
            "max_p_gain": self.max_p_gain,
            "max_p_gain_roots": self.max_p_gain_roots,
            "p_gain": self.p_gain,
            "stable": self.stable,
            "stable_p_only": self.stable_p_only,
            "p_gain_limit": None if loop is None else loop.limit,
            "p_gain_margin": None if loop is None else loop.margin,
            "p_gain_limit_loop": None if loop is None else loop.binding,
            "loop": None if loop is None else loop.to_dict(),
            "loop_text": None if loop is None else loop.advice(),
            "leakage": self.leakage,
            "crossing_frequency_hz": self.crossing_frequency_hz,
            "d_gain": self.d_gain,
            "d_gain_in_model": False,
            "max_p_gain_with_d_gain": self.max_p_gain_with_d_gain,
            "coefficients": list(self.coefficients),
            "routh_first_column": list(self.routh_first_column),
            "routh_array": [list(r) for r in self.routh_array],
            "poles": [[p.real, p.imag] for p in self.poles],
            "pole_frequency_hz": [p.frequency_hz for p in self.poles],
            "pole_damping_ratio": [p.damping_ratio for p in self.poles],
        }


#: Units of the scalar keys of :meth:`GainResult.to_dict`.
GAIN_UNITS = {
    "p_gain_limit": "-",
    "p_gain_margin": "-",
    "max_p_gain": "-",
    "max_p_gain_roots": "-",
    "p_gain": "-",
    "leakage": "in^3/s/ksi",
    "crossing_frequency_hz": "Hz",
    "d_gain": "s",
    "max_p_gain_with_d_gain": "-",
    "poles": "rad/s",
    "pole_frequency_hz": "Hz",
    "pole_damping_ratio": "-",
}


def max_p_gain_routh(model: LinearModel, upper: float = 1e4) -> float:
    """Smallest G_p > 0 at which the Routh first column loses its sign (Appendix 3).

    Raises
    ------
    ConvergenceError
        When the system stays stable up to ``upper`` or is unstable at any gain.
    """
    br = _first_crossing(lambda g: _routh_stable(model, g), 1e-6, upper)
    if br is None:
        raise ConvergenceError(f"the system stays stable for every P gain up to {upper:g}")
    if br[0] == 0.0:
        raise ConvergenceError("the system is unstable even at a vanishing P gain")
    return _bisect(lambda g: _routh_stable(model, g), *br)


def max_p_gain_roots(model: LinearModel, upper: float = 1e4) -> float:
    """Smallest G_p > 0 at which the largest real part of the roots of D(s) reaches zero."""
    br = _first_crossing(lambda g: _max_real(model, g) < 0, 1e-6, upper)
    if br is None:
        raise ConvergenceError(
            f"the roots stay in the left half-plane for every P gain up to {upper:g}"
        )
    if br[0] == 0.0:
        raise ConvergenceError("the system is unstable even at a vanishing P gain")
    from scipy.optimize import brentq

    return float(brentq(lambda g: _max_real(model, g), br[0], br[1], xtol=1e-14, rtol=1e-13))


def _checked_max_gain(model: LinearModel) -> float:
    """Routh's maximum gain, refused when the roots put the crossing elsewhere (> 1e-6)."""
    g_routh = max_p_gain_routh(model)
    g_roots = max_p_gain_roots(model)
    if abs(g_routh - g_roots) > 1e-6 * g_roots:
        raise ConvergenceError(
            f"Routh criterion gives G_p = {g_routh:.8g} but the roots cross at {g_roots:.8g}"
        )
    return g_routh


def max_p_gain(
    cfg: SystemConfig, p_gain: float | None = None, leakage: float | None = None
) -> GainResult:
    """Maximum stable controller P gain of the system file (Section 4.5, Appendix 3).

    As in Appendix 3 the controller is the P gain alone: ``controller.d_gain`` is ignored by
    the Routh analysis, the roots cross-check, the array and the poles.  Only
    ``max_p_gain_with_d_gain`` includes it (roots of D_0 + (G_p + G_d s) D_1).

    Parameters
    ----------
    cfg : SystemConfig
        Needs the keys of ``STEP_REQUIREMENTS["design gain"]``.
    p_gain : float, optional
        Gain at which the Routh array and the poles are reported; default
        ``controller.p_gain`` when given, else the maximum gain found.
    leakage : float, optional
        Proportional leakage C_l, in^3/s/ksi, overriding the system file.

    Returns
    -------
    GainResult

    Raises
    ------
    ConvergenceError
        When the Routh criterion and the roots disagree by more than 1e-6 (relative): the
        roots are then right and the Routh construction wrong.
    """
    model = LinearModel.from_config(cfg, leakage)
    g_routh = _checked_max_gain(model)
    g_roots = max_p_gain_roots(model)
    if p_gain is None:
        p_gain = cfg.optional("controller.p_gain")
        if p_gain is None:
            p_gain = g_roots
    if not (math.isfinite(p_gain) and p_gain >= 0):
        raise OptionError(f"--p-gain must be non-negative, got {p_gain!r}")
    coeffs = characteristic_polynomial(model, p_gain)
    table = routh_array(coeffs)
    pl = poles(model, p_gain)
    at_limit = np.roots(characteristic_polynomial(model, g_roots))
    crossing = at_limit[np.argmax(at_limit.real)]
    g_d = cfg.require("controller.d_gain", _PURPOSE)
    g_with_d = max_p_gain_roots(model.with_d_gain(g_d)) if g_d > 0 else g_roots
    from ..errors import MissingKeyError
    from .loop import Compensator, assess, plant_model

    plant = plant_model(cfg, leakage=leakage)
    try:
        comp = Compensator.from_config(cfg)
    except MissingKeyError:
        comp = None
    loop = (
        assess(
            plant,
            float(p_gain),
            comp,
            constant_leakage=cfg.require("actuator.constant_leakage", _PURPOSE),
        )
        if p_gain > 0
        else None
    )
    stable_p_only = all(p.real < 0 for p in pl)
    return GainResult(
        max_p_gain=g_routh,
        max_p_gain_roots=g_roots,
        p_gain=float(p_gain),
        coefficients=tuple(float(c) for c in coeffs),
        routh_first_column=tuple(float(c) for c in table[:, 0]),
        routh_array=tuple(tuple(float(v) for v in row) for row in table),
        poles=tuple(pl),
        stable=loop.stable if loop is not None else stable_p_only,
        leakage=model.leakage,
        crossing_frequency_hz=float(abs(crossing) / (2 * math.pi)),
        d_gain=float(g_d),
        max_p_gain_with_d_gain=float(g_with_d),
        stable_p_only=stable_p_only,
        loop=loop,
    )


@dataclass(frozen=True)
class LeakageCurve:
    """Maximum stable P gain against proportional leakage (Fig. 7.2).

    Attributes
    ----------
    leakage : numpy.ndarray
        C_l, in^3/s/ksi.
    max_p_gain : numpy.ndarray
        Maximum stable G_p at each leakage (Routh, P only as in Fig. 7.2), -.
    max_p_gain_as_run : numpy.ndarray or None
        The limit of the loop as run at each leakage (PD controller, start-up and
        compensated loops: :mod:`eftcli.design.loop`), -; ``None`` when not computed.
    """

    leakage: np.ndarray
    max_p_gain: np.ndarray
    max_p_gain_as_run: np.ndarray | None = None

    def to_dict(self) -> dict[str, list[float]]:
        """JSON-ready columns."""
        d = {"leakage": self.leakage.tolist(), "max_p_gain": self.max_p_gain.tolist()}
        if self.max_p_gain_as_run is not None:
            d["max_p_gain_as_run"] = self.max_p_gain_as_run.tolist()
        return d


def leakage_curve(cfg: SystemConfig, leakage: np.ndarray) -> LeakageCurve:
    """Maximum P gain (Routh, checked by the roots) at each proportional leakage (Fig. 7.2)."""
    cl = np.asarray(leakage, dtype=float)
    if cl.ndim != 1 or cl.size == 0 or not np.all(np.isfinite(cl)) or np.any(cl < 0):
        raise OptionError(
            "leakage values must be a non-empty list of non-negative numbers (in^3/s/ksi)"
        )
    gains = np.array([_checked_max_gain(LinearModel.from_config(cfg, float(c))) for c in cl])
    from ..errors import MissingKeyError
    from .loop import Compensator, assess, plant_model

    as_run = None
    g_p = cfg.optional("controller.p_gain")
    if g_p:
        try:
            comp = Compensator.from_config(cfg)
        except MissingKeyError:
            comp = None
        as_run = np.array(
            [assess(plant_model(cfg, leakage=float(c)), g_p, comp, advise=False).limit for c in cl]
        )
    return LeakageCurve(cl, gains, as_run)


@dataclass(frozen=True)
class GainDesign:
    """What ``eft design gain`` reports: the gain result and, when asked, the Fig. 7.2 curve."""

    result: GainResult
    curve: LeakageCurve | None

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dictionary: :meth:`GainResult.to_dict` plus ``leakage_curve`` when computed."""
        d = self.result.to_dict()
        if self.curve is not None:
            d["leakage_curve"] = self.curve.to_dict()
        return d


def design_gain(
    cfg: SystemConfig, p_gain: float | None = None, leakage_range: np.ndarray | None = None
) -> GainDesign:
    """Maximum P gain (:func:`max_p_gain`) and, with ``leakage_range`` (in^3/s/ksi), Fig. 7.2."""
    result = max_p_gain(cfg, p_gain=p_gain)
    curve = None if leakage_range is None else leakage_curve(cfg, leakage_range)
    return GainDesign(result, curve)


def parse_range(text: str, option: str = "--leakage-range") -> np.ndarray:
    """Parse ``START:STOP[:STEP]`` (inclusive; default step 1) into an array."""
    parts = text.split(":")
    try:
        nums = [float(p) for p in parts]
    except ValueError:
        raise OptionError(f"{option}: expected START:STOP[:STEP] numbers, got {text!r}") from None
    if len(nums) not in (2, 3):
        raise OptionError(f"{option}: expected START:STOP[:STEP], got {text!r}")
    start, stop = nums[0], nums[1]
    step = nums[2] if len(nums) == 3 else 1.0
    if not (step > 0 and stop >= start and all(math.isfinite(v) for v in nums)):
        raise OptionError(f"{option}: need START <= STOP and STEP > 0, got {text!r}")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 10000:
        raise OptionError(f"{option}: {n} points is too many (at most 10000)")
    return start + step * np.arange(n)


__all__ = [
    "GAIN_UNITS",
    "GainDesign",
    "GainResult",
    "LeakageCurve",
    "LinearModel",
    "Pole",
    "characteristic_polynomial",
    "design_gain",
    "leakage_curve",
    "max_p_gain",
    "max_p_gain_roots",
    "max_p_gain_routh",
    "parse_range",
    "poles",
    "routh_array",
    "routh_first_column",
    "sign_changes",
]
