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
from typing import Any

import numpy as np

from ..config import STEP_REQUIREMENTS, SystemConfig
from ..errors import ConvergenceError, OptionError
from ..results import Column, Result, quantity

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


@dataclass(frozen=True, kw_only=True)
class GainResult(Result):
    """Result of ``eft design gain`` at the P gain ``p_gain`` (``controller.p_gain``).

    The poles, the Routh array and ``max_p_gain`` are the P-only model of Appendix 3 (the
    system file's D gain ``d_gain`` is NOT part of it: ``d_gain_in_model`` is always False;
    ``stable_p_only`` is its verdict).  ``stable`` is the loop as run (:attr:`loop`: the PD
    controller with G_d, the leakage, the DSP's start-up without compensation and the
    compensated loop, :func:`eftcli.design.loop.assess_config`; the check ``eft check``
    makes), ``p_gain_limit``, ``p_gain_margin`` and ``p_gain_limit_loop`` its limit, margin
    and binding loop (``None`` without a loop: a zero P gain).  The poles are recorded as
    ``[real, imag]`` pairs (rad/s) with their frequencies and damping ratios;
    :meth:`pole_list` gives them as :class:`Pole` objects and :meth:`distinct_poles` each
    conjugate pair once.  A result read back from a campaign file has ``loop`` as recorded.
    """

    max_p_gain: float = quantity("-", "Appendix 3, Eq. 4.9", "largest stable G_p (Routh)")
    max_p_gain_roots: float = quantity("-", "Eq. 5.1", "the same from the roots")
    p_gain: float = quantity("-", "Section 4.5", "gain of the Routh array and poles shown")
    stable: bool = quantity("", "Section 4.5", "the loop as run is stable at p_gain")
    stable_p_only: bool = quantity(
        "", "Eq. 5.1", "every pole of the P-only model at p_gain in the left half-plane"
    )
    p_gain_limit: float | None = quantity(
        "-", "Section 4.5", "P gain limit of the loop as run (eft check)", init=False
    )
    p_gain_margin: float | None = quantity(
        "-", "", "(limit - G_p) / limit of the loop as run", init=False
    )
    p_gain_limit_loop: str | None = quantity("", "", "the loop that sets the limit", init=False)
    loop: Any = quantity("", "Sections 5.4.1, 5.6", "the loop as run (StabilityAssessment)")
    loop_text: str | None = quantity("", "", "what the loop as run needs, in words", init=False)
    leakage: float = quantity("in^3/s/ksi", "Eq. 3.37", "proportional leakage C_l used")
    crossing_frequency_hz: float = quantity(
        "Hz", "Eq. 5.1", "frequency of the pole pair crossing the axis at max_p_gain"
    )
    d_gain: float = quantity("s", "Section 4.5", "the system file's controller D gain G_d")
    d_gain_in_model: bool = quantity(
        "", "Appendix 3", "the D gain is part of the Routh model (never)", default=False, init=False
    )
    max_p_gain_with_d_gain: float = quantity(
        "-", "Section 4.5", "largest stable G_p with G_p + G_d s (roots, for information)"
    )
    coefficients: tuple[float, ...] = quantity("", "Eq. 5.1", "a_5 ... a_0 of D(s) at p_gain")
    routh_first_column: tuple[float, ...] = quantity("", "Appendix 3", "Routh first column")
    routh_array: tuple[tuple[float, ...], ...] = quantity("", "Appendix 3", "the Routh array")
    poles: tuple[tuple[float, float], ...] = quantity("rad/s", "Eq. 5.1", "roots [real, imag]")
    pole_frequency_hz: tuple[float, ...] = quantity("Hz", "", "|s| / (2 pi) of each pole")
    pole_damping_ratio: tuple[float, ...] = quantity("-", "", "-Re(s) / |s| of each pole")

    def __post_init__(self) -> None:
        loop = self.loop
        derived = {"p_gain_limit": None, "p_gain_margin": None, "p_gain_limit_loop": None}
        derived["loop_text"] = None
        if loop is not None and hasattr(loop, "advice"):
            derived = {
                "p_gain_limit": loop.limit,
                "p_gain_margin": loop.margin,
                "p_gain_limit_loop": loop.binding,
                "loop_text": loop.advice(),
            }
        for name, value in derived.items():
            object.__setattr__(self, name, value)

    @classmethod
    def _from_record(cls, values: dict[str, Any]) -> dict[str, Any]:
        if isinstance(values.get("loop"), dict):
            from .loop import StabilityAssessment

            values["loop"] = StabilityAssessment.from_dict(values["loop"])
        return values

    def pole_list(self) -> tuple[Pole, ...]:
        """The poles as :class:`Pole` objects, sorted by frequency."""
        return tuple(
            Pole(float(re), float(im), float(f), float(z))
            for (re, im), f, z in zip(
                self.poles, self.pole_frequency_hz, self.pole_damping_ratio, strict=True
            )
        )

    def distinct_poles(self) -> tuple[Pole, ...]:
        """The poles with each conjugate pair once (its member with ``imag >= 0``)."""
        seen: set[tuple[float, float]] = set()
        out = []
        for p in self.pole_list():
            key = (round(p.real, 6), round(abs(p.imag), 6))
            if key not in seen:
                seen.add(key)
                out.append(Pole(p.real, abs(p.imag), p.frequency_hz, p.damping_ratio))
        return tuple(out)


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
    from .roots import brent_root

    return brent_root(lambda g: _max_real(model, g), br[0], br[1], xtol=1e-14, rtol=1e-13)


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
        poles=tuple((p.real, p.imag) for p in pl),
        pole_frequency_hz=tuple(p.frequency_hz for p in pl),
        pole_damping_ratio=tuple(p.damping_ratio for p in pl),
        stable=loop.stable if loop is not None else stable_p_only,
        leakage=model.leakage,
        crossing_frequency_hz=float(abs(crossing) / (2 * math.pi)),
        d_gain=float(g_d),
        max_p_gain_with_d_gain=float(g_with_d),
        stable_p_only=stable_p_only,
        loop=loop,
    )


@dataclass(frozen=True, kw_only=True)
class LeakageCurve(Result):
    """Maximum stable P gain against proportional leakage (Fig. 7.2)."""

    leakage: np.ndarray = quantity("in^3/s/ksi", "Fig. 7.2", "proportional leakage C_l")
    max_p_gain: np.ndarray = quantity("-", "Fig. 7.2", "maximum stable G_p (Routh, P only)")
    max_p_gain_as_run: np.ndarray | None = quantity(
        "-",
        "Section 4.5",
        "the limit of the loop as run at each leakage (None: not computed)",
        default=None,
    )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready columns (``max_p_gain_as_run`` only when computed)."""
        d = super().to_dict()
        if self.max_p_gain_as_run is None:
            del d["max_p_gain_as_run"]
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
    return LeakageCurve(leakage=cl, max_p_gain=gains, max_p_gain_as_run=as_run)


@dataclass(frozen=True)
class GainDesign(Result):
    """What ``eft design gain`` reports: the gain result and, when asked, the Fig. 7.2 curve.

    Recorded as the :class:`GainResult` values plus ``leakage_curve`` (and its table).
    """

    result: GainResult
    curve: LeakageCurve | None = None

    def to_dict(self) -> dict[str, object]:
        """:meth:`GainResult.to_dict` plus ``leakage_curve`` when computed."""
        d = self.result.to_dict()
        if self.curve is not None:
            d["leakage_curve"] = self.curve.to_dict()
        return d

    def record_units(self) -> dict[str, str]:
        return self.result.record_units()

    def tables(self) -> dict[str, dict[str, Column]]:
        """The Fig. 7.2 curve as the ``leakage_curve`` table (when computed)."""
        if self.curve is None:
            return {}
        units = LeakageCurve.units()
        return {
            "leakage_curve": {
                name: Column(getattr(self.curve, name), units[name])
                for name in ("leakage", "max_p_gain", "max_p_gain_as_run")
                if getattr(self.curve, name) is not None
            }
        }

    @classmethod
    def from_dict(cls, data: Any, tables: Any = None) -> GainDesign:
        curve = data.get("leakage_curve")
        return cls(
            GainResult.from_dict(data),
            None if curve is None else LeakageCurve.from_dict(curve),
        )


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
