"""The nonlinear no-load flow curve of the servovalve (Section 4.2.5, Appendix 3, Table A3.1).

The actuator runs in air (no structure, load pressure negligible) under displacement
control with sinusoidal commands of several amplitudes.  For every run:

* piston velocity by **central differences** of the measured displacement: the thesis's
  3-point ``v_k = (d_{k+1} - d_{k-1}) / (2 dt)`` or, by default, the 5-point stencil, whose
  truncation error is O(dt^4) instead of O(dt^2) (in a 4-Hz run sampled at 200 Hz the
  3-point difference understates the flow by up to 2 % near small openings, the 5-point
  by 1 %);
  optionally after a zero-phase low-pass filter (4th-order Butterworth applied forward
  and backward, ``cutoff_hz``; keep it well above the run's harmonics, since the spool is
  not filtered);
* flow ``Q = A v`` (in^3/s); with a measured load pressure the compressibility and
  leakage terms of Eq. (3.37) are added: ``Q = A v + K_a dP_L/dt + C_l P_L``;
* spool opening from the inner-loop feedback (fraction of full opening).

Estimator at a control point
----------------------------
At each control point ``c`` in -1.0, -0.9, ..., 1.0 the run's flow is the value at ``c``
of a *hinged line* fitted by least squares to the samples with ``|x_v - c| <= h``
(``h = half_width``, default 0.05, half the point spacing):
``Q ~ a + b_- min(x_v - c, 0) + b_+ max(x_v - c, 0)``; the estimate is ``a``.

Bias: a plain mean of the window's samples would be off by ``Q'(c) (mean(x_v) - c)``,
large because a sinusoidal spool dwells unevenly across the window (near its peak the
samples bunch on one side); the line terms remove it.  The hinge (one slope on each side)
makes the estimate exact for the piecewise-linear curves of the thesis (knots at the
control points), where a single line would be off by ``(Q'_+ - Q'_-) h / 4`` at a kink.
A kink also biases the differenced velocity of the samples whose stencil straddles it
(the velocity has a corner there): in a fast large-amplitude run sampled at 200 Hz this
understates the flow at +-0.1 by about 1 % (5-point) or 2 % (3-point); it vanishes for
a smooth curve or a faster sampling.
For a smooth curve the remaining bias is ``-Q''(c) h^2 / 12`` for evenly spread samples
(a curvature like that of Table 4.2 gives about 0.35 % at 0.1 opening and less further out).  Noise on the spool signal flattens the fitted slopes a
little but leaves the value at ``c`` unbiased to first order.  A run *covers* ``c`` when at
least ``min_samples`` samples lie in the window and each outer half (``|x_v - c| > h/2``
on either side) holds at least ``max(2, min_samples // 4)``, so a run whose peak opening
stops inside the window is not used there.

Combination (Table A3.1)
------------------------
The curve at ``c`` is the mean over the runs covering it; the spread (largest minus
smallest run value) shows their agreement (Fig. 4.8).  Beyond the outermost covered
point on each side the curve is extended linearly through the last two covered points
and those points are marked ``extrapolated``; an uncovered point between covered ones is
interpolated linearly and marked the same way.

Null flow (spool 0)
-------------------
The flow curve is that of a critically centred valve, ``Q(0) = 0`` (Eq. 3.14; every
thesis table has exactly 0 there): the nonlinear compensation inverts the table
(Section 5.5.2), and a table with ``Q(0) = q_0`` would command the spool opening
``-q_0 / K_v`` when no flow is required - a standing offset hidden in the compensation.
So the curve is pinned to ``Q(0) = 0`` by default and the measured null flow (the mean
of the runs' values at 0) is *reported* instead: ``null_flow`` (in^3/s), its standard
error over the runs, and the equivalent spool offset ``q_0 / K`` (fraction).  In the runs
it is mostly noise (a few tenths of an in^3/s against about 100 in^3/s at 0.1 opening);
a null flow larger than its standard error suggests an LVDT zero offset, to be fixed
at the valve or the conditioner, not in the table.  ``keep_null_flow=True`` (``--keep-null-flow``)
keeps the measured value instead.  Either way the per-run columns keep the runs' own
values, and the finished curve must be strictly increasing.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..data import Provenance, Run
from ..errors import FormatError, OptionError
from ..flowtable import CONTROL_POINTS, FlowCurve, check_curve_columns
from ..limits import FLOW_GAIN_RATIO
from ..results import Column, Result, detail, quantity


@dataclass(frozen=True)
class RunFlowPoints:
    """One run's flow estimate at each control point.

    Attributes
    ----------
    name : str
        Run name (the file stem).
    flow : numpy.ndarray
        Flow at :data:`~eftcli.flowtable.CONTROL_POINTS`, in^3/s; NaN where not covered.
    samples : numpy.ndarray of int
        Samples used at each point (0 where not covered).
    spool_samples, flow_samples : numpy.ndarray
        The run's (spool, flow) samples, fraction and in^3/s (for the Fig. 4.8 scatter).
    """

    name: str
    flow: np.ndarray
    samples: np.ndarray
    spool_samples: np.ndarray = field(repr=False)
    flow_samples: np.ndarray = field(repr=False)

    @property
    def peak_spool(self) -> float:
        """Largest spool opening magnitude of the run (fraction)."""
        return float(np.max(np.abs(self.spool_samples)))


@dataclass(frozen=True, kw_only=True)
class FlowResult(Result):
    """The identified no-load flow curve in the layout of Table A3.1.

    The measured null flow (``null_flow``, the mean of the runs' values at spool 0, and its
    standard error ``null_flow_error``) is ``None`` when no run covers the origin (the error
    also with fewer than 2 runs); ``null_flow_kept`` says whether the curve keeps it (else
    ``Q(0) = 0``, Eq. 3.14).  The counts, the ratio to the specified K_v, the largest spread
    and the spool offset are derived by :func:`identify_flow`.
    """

    runs: tuple[str, ...] = quantity("", "Table A3.1", "the runs (file stems), one column each")
    covered_points: int = quantity("", "Table A3.1", "control points covered by a run")
    extrapolated_points: int = quantity(
        "", "Table A3.1", "control points no run covered (extended linearly)"
    )
    initial_flow_gain: float = quantity(
        "in^3/s", "Eq. 3.24", "slope of the curve at the origin, per unit opening"
    )
    spec_flow_gain: float | None = quantity(
        "in^3/s", "Eq. 4.7", "specified K_v (servovalve.flow_gain) when a system file was given"
    )
    initial_flow_gain_ratio: float | None = quantity(
        "-", "Eq. 4.7", "identified over specified initial flow gain"
    )
    max_spread_percent: float = quantity(
        "%", "Fig. 4.8", "largest run-to-run spread relative to the flow (origin excluded)"
    )
    method: str = quantity("", "Section 4.2.5", "how velocity and flow were obtained")
    null_flow: float | None = quantity("in^3/s", "Eq. 3.14", "measured flow at spool 0")
    null_flow_error: float | None = quantity(
        "in^3/s", "", "standard error of null_flow over the runs"
    )
    null_spool_offset: float | None = quantity(
        "fraction", "Eq. 3.14", "spool offset equivalent to the null flow"
    )
    null_flow_kept: bool = quantity("", "Eq. 3.14", "the curve keeps the measured null flow")
    spool: np.ndarray = quantity("fraction", "Table A3.1", "control points")
    flow: np.ndarray = quantity(
        "in^3/s", "Table A3.1", "mean flow over the runs (extrapolated too)"
    )
    extrapolated: np.ndarray = quantity("", "Table A3.1", "True where no run covered the point")
    samples: np.ndarray = detail("samples used at each point, all runs together")
    spread: np.ndarray = detail("largest minus smallest run value at each point, in^3/s")
    run_points: tuple[RunFlowPoints, ...] = detail("per-run values (NaN where a run has none)")
    curve: FlowCurve = detail("the curve as the compensation reads it")

    @property
    def gain_plausible(self) -> bool | None:
        """Whether the initial flow gain over the specified K_v is within
        :data:`eftcli.limits.FLOW_GAIN_RATIO` (``None`` without a specified K_v)."""
        if self.initial_flow_gain_ratio is None:
            return None
        return FLOW_GAIN_RATIO.contains(self.initial_flow_gain_ratio)

    def tables(self) -> dict[str, dict[str, Column]]:
        """The ``flow_curve`` table of the campaign file (Table A3.1 with the spread)."""
        cols: dict[str, Column] = {
            "spool": Column(self.spool, "fraction"),
            "flow": Column(self.flow, "in^3/s"),
            "extrapolated": Column(np.asarray(self.extrapolated, dtype=bool)),
        }
        if self.samples is not None:
            cols["samples"] = Column(self.samples)
        if self.spread is not None:
            cols["spread"] = Column(self.spread, "in^3/s")
        for r in self.run_points or ():
            cols[r.name] = Column(r.flow)
        return {"flow_curve": cols}

    @classmethod
    def from_dict(cls, data: Any, tables: Any = None) -> FlowResult:
        """The result from :meth:`to_dict`; with the recorded ``flow_curve`` table, the
        runs' values at the control points too (``run_points``, without their samples)."""
        result = super().from_dict(data, tables)
        t = (tables or {}).get("flow_curve") or {}
        names = [n for n in result.runs or () if n in t]
        if not names:
            return result
        empty = np.zeros(0)
        points = tuple(
            RunFlowPoints(
                n, np.asarray(t[n], dtype=float), np.zeros(len(t[n]), dtype=int), empty, empty
            )
            for n in names
        )
        return replace(result, run_points=points)

    @classmethod
    def _details(cls, tables: Any) -> dict[str, Any]:
        t = tables.get("flow_curve")
        if not t:
            return {}
        out = {k: np.asarray(t[k]) for k in ("samples", "spread") if k in t}
        if "spool" in t and "flow" in t:
            out["curve"] = FlowCurve(
                np.asarray(t["spool"], float),
                np.asarray(t["flow"], float),
                np.asarray(t.get("extrapolated", np.zeros(len(t["spool"]), bool)), bool),
                Provenance("campaign file", None, "identified flow curve"),
            )
        return out


def _max_spread_percent(spool: np.ndarray, flow: np.ndarray, spread: np.ndarray | None) -> float:
    """Largest run-to-run spread relative to the mean flow, % (origin excluded; 0 with one run)."""
    if spread is None:
        return 0.0
    spool, flow, spread = (np.asarray(a, dtype=float) for a in (spool, flow, spread))
    ok = np.isfinite(spread) & (np.abs(spool) > 1e-9)
    if not ok.any():
        return 0.0
    return float(np.max(spread[ok] / np.abs(flow[ok])) * 100.0)


#: Largest spool reading accepted, fraction of full opening (the LVDT may read a little
#: beyond 1.0; a run in % or V is far beyond it).
SPOOL_LIMIT = 1.2


def _lowpass(x: np.ndarray, cutoff_hz: float, rate: float) -> np.ndarray:
    from scipy import signal

    if not (0 < cutoff_hz < 0.5 * rate):
        raise OptionError(
            f"--cutoff {cutoff_hz:g} Hz: must be between 0 and the Nyquist frequency "
            f"{0.5 * rate:g} Hz"
        )
    sos = signal.butter(4, cutoff_hz, fs=rate, output="sos")
    return signal.sosfiltfilt(sos, x)


def flow_samples(
    run: Run,
    *,
    area: float,
    displacement: str = "displacement",
    spool: str = "spool",
    pressure: str | None = None,
    compressibility: float | None = None,
    leakage: float | None = None,
    cutoff_hz: float | None = None,
    stencil: int = 5,
) -> tuple[np.ndarray, np.ndarray]:
    """Spool opening (fraction) and flow (in^3/s) at the interior samples of a run.

    Flow is ``A v`` with ``v`` by central differences of the displacement (in; ``stencil``
    3 or 5 points, :func:`central_difference`), plus
    ``K_a dP_L/dt + C_l P_L`` (Eq. 3.37) when ``pressure`` (ksi) is given, in which case
    ``compressibility`` K_a (in^3/ksi) and ``leakage`` C_l (in^3/s/ksi) are required.
    """
    if not (area > 0 and math.isfinite(area)):
        raise OptionError(f"--area {area!r}: piston area must be positive (in^2)")
    d = np.asarray(run.trace(displacement).samples, dtype=float)
    x = np.asarray(run.trace(spool).samples, dtype=float)
    peak = float(np.max(np.abs(x))) if x.size else 0.0
    if peak > SPOOL_LIMIT:
        raise OptionError(
            f"{run.provenance.source}: {spool!r} reaches {peak:.4g}, beyond full opening "
            f"(1.0; limit {SPOOL_LIMIT:g}): is it in % or V?  Convert it to a fraction with "
            f"--scale {spool}=FACTOR (e.g. 0.1 for 10 V = full opening)"
        )
    if cutoff_hz is not None:
        d = _lowpass(d, cutoff_hz, run.rate)
    if d.size < 2 * stencil + 1:
        raise OptionError(
            f"{run.provenance.source}: too few samples for a {stencil}-point difference"
        )
    q = area * central_difference(d, run.dt, stencil)
    h = stencil // 2
    if pressure is not None:
        if compressibility is None or leakage is None:
            raise OptionError(
                "--pressure needs the compressibility K_a and leakage C_l "
                "(actuator.compressibility, actuator.leakage in --config)"
            )
        p = np.asarray(run.trace(pressure).samples, dtype=float)
        if cutoff_hz is not None:
            p = _lowpass(p, cutoff_hz, run.rate)
        q = q + compressibility * central_difference(p, run.dt, stencil) + leakage * p[h:-h]
    return x[h:-h], q


def central_difference(y: np.ndarray, dt: float, stencil: int = 5) -> np.ndarray:
    """Derivative at the interior samples by a central difference, units of y per s.

    ``stencil=3``: ``(y_{k+1} - y_{k-1}) / (2 dt)`` (the thesis's method, truncation error
    ``y^(3) dt^2 / 6``); ``stencil=5``: ``(-y_{k+2} + 8 y_{k+1} - 8 y_{k-1} + y_{k-2}) / (12 dt)``
    (error ``y^(5) dt^4 / 30``; 34 % more white-noise gain).  Returns ``y.size - stencil + 1``
    values, for samples ``stencil // 2`` to ``-(stencil // 2)``.
    """
    if stencil == 3:
        return (y[2:] - y[:-2]) / (2.0 * dt)
    if stencil == 5:
        return (-y[4:] + 8.0 * y[3:-1] - 8.0 * y[1:-3] + y[:-4]) / (12.0 * dt)
    raise OptionError(f"--stencil {stencil}: must be 3 or 5 (points)")


def run_flow_points(
    name: str,
    spool: np.ndarray,
    flow: np.ndarray,
    *,
    half_width: float = 0.05,
    min_samples: int = 12,
) -> RunFlowPoints:
    """One run's flow at each control point by a hinged local line (see the module notes).

    Parameters
    ----------
    name : str
        Run name.
    spool, flow : numpy.ndarray
        Samples: spool opening (fraction) and flow (in^3/s).
    half_width : float
        Half width of the window around each control point, fraction of full opening
        (0 < h <= 0.1, the point spacing).
    min_samples : int
        Fewest samples in the window for the point to count as covered (at least 6).
    """
    if not 0 < half_width <= 0.1:
        raise OptionError(f"--half-width {half_width!r}: must be in (0, 0.1] (fraction of opening)")
    if min_samples < 6:
        raise OptionError(f"--min-samples {min_samples}: must be at least 6")
    per_side = max(2, min_samples // 4)
    est = np.full(CONTROL_POINTS.size, np.nan)
    count = np.zeros(CONTROL_POINTS.size, dtype=int)
    for i, c in enumerate(CONTROL_POINTS):
        u = spool - c
        sel = np.abs(u) <= half_width
        n = int(sel.sum())
        if n < min_samples:
            continue
        us, qs = u[sel], flow[sel]
        if (us < -half_width / 2).sum() < per_side or (us > half_width / 2).sum() < per_side:
            continue
        a = np.column_stack([np.ones(n), np.minimum(us, 0.0), np.maximum(us, 0.0)])
        coef, *_ = np.linalg.lstsq(a, qs, rcond=None)
        est[i] = coef[0]
        count[i] = n
    return RunFlowPoints(name, est, count, np.asarray(spool), np.asarray(flow))


def combine_flow_points(
    spool: np.ndarray,
    per_run: np.ndarray,
    *,
    allow_flat: bool = False,
    keep_null_flow: bool = False,
    source: str = "flow runs",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over runs and linear extension beyond the covered range (Table A3.1).

    Parameters
    ----------
    spool : numpy.ndarray
        Control points (fraction), increasing, including 0.
    per_run : numpy.ndarray
        Shape (runs, points): each run's flow, in^3/s, NaN where it has no value.
    allow_flat : bool
        Accept equal neighbouring flows (a flat, non-invertible segment).
    keep_null_flow : bool
        Keep the mean measured flow at spool 0; by default it is set to 0 (Eq. 3.14,
        see the module notes), before the extension and the monotonicity check.
    source : str
        Name for error messages.

    Returns
    -------
    flow (in^3/s), extrapolated (bool), spread (in^3/s, NaN with fewer than 2 runs).

    Raises
    ------
    FormatError
        When fewer than two points on either side of the origin are covered, or the
        curve is not strictly increasing (decreasing even with ``allow_flat``).
    """
    per_run = np.atleast_2d(np.asarray(per_run, dtype=float))
    covered = np.isfinite(per_run).any(axis=0)
    mean = np.full(spool.size, np.nan)
    if covered.any():
        mean[covered] = np.nanmean(per_run[:, covered], axis=0)
    nrun = np.isfinite(per_run).sum(axis=0)
    spread = np.full(spool.size, np.nan)
    multi = nrun >= 2
    if multi.any():
        spread[multi] = np.nanmax(per_run[:, multi], axis=0) - np.nanmin(per_run[:, multi], axis=0)
    idx = np.flatnonzero(covered)
    if (spool[idx] < 0).sum() < 1 or (spool[idx] > 0).sum() < 1 or idx.size < 3:
        raise FormatError(
            f"{source}: the runs cover too few control points ({idx.size}; need at least one on "
            "each side of the origin and three in all); use larger amplitudes or more samples"
        )
    flow = mean.copy()
    lo, hi = idx[0], idx[-1]
    inside = np.arange(lo, hi + 1)
    gaps = inside[~covered[inside]]
    if gaps.size:
        flow[gaps] = np.interp(spool[gaps], spool[idx], mean[idx])
    origin = np.flatnonzero(np.abs(spool) < 1e-9)
    if not keep_null_flow and origin.size:
        flow[origin] = 0.0  # critically centred valve, Eq. (3.14)
    for i in range(hi + 1, spool.size):  # linear extension through the last two points
        flow[i] = flow[hi] + (spool[i] - spool[hi]) * (flow[hi] - flow[hi - 1]) / (
            spool[hi] - spool[hi - 1]
        )
    for i in range(lo - 1, -1, -1):
        flow[i] = flow[lo] + (spool[i] - spool[lo]) * (flow[lo + 1] - flow[lo]) / (
            spool[lo + 1] - spool[lo]
        )
    dq = np.diff(flow)
    bad = dq < 0 if allow_flat else dq <= 0
    if bad.any():
        k = int(np.argmax(bad))
        if flow[-1] < flow[0]:
            hint = (
                "; the flow falls as the spool opens: displacement and spool have opposite "
                "signs (check the polarity, e.g. --scale displacement=-1)"
            )
        else:
            hint = "" if allow_flat else " (--allow-flat accepts equal neighbours)"
        raise FormatError(
            f"{source}: identified flow is not strictly increasing between spool {spool[k]:g} and "
            f"{spool[k + 1]:g} ({flow[k]:.2f} -> {flow[k + 1]:.2f} in^3/s); its inverse would be "
            f"ambiguous{hint}"
        )
    return flow, ~covered, spread


def identify_flow(
    runs: Sequence[Run],
    names: Sequence[str],
    *,
    area: float,
    displacement: str = "displacement",
    spool: str = "spool",
    pressure: str | None = None,
    compressibility: float | None = None,
    leakage: float | None = None,
    cutoff_hz: float | None = None,
    stencil: int = 5,
    half_width: float = 0.05,
    min_samples: int = 12,
    allow_flat: bool = False,
    keep_null_flow: bool = False,
    spec_flow_gain: float | None = None,
) -> FlowResult:
    """Identify the no-load flow curve from displacement-controlled runs in air.

    Parameters
    ----------
    runs : sequence of Run
        The runs (Appendix 3: e.g. 20 % ... 90 % of full stroke at about 3 Hz, Eq. A3.6).
    names : sequence of str
        One name per run (file stems), the per-run column names; must be unique.
    area : float
        Piston area A, in^2.
    displacement, spool, pressure : str
        Channel names: displacement (in), spool (fraction), optional load pressure (ksi).
    compressibility, leakage : float, optional
        K_a (in^3/ksi) and C_l (in^3/s/ksi), needed with ``pressure`` (Eq. 3.37).
    cutoff_hz : float, optional
        Zero-phase low-pass cutoff applied to the displacement before differencing, Hz.
    stencil : int
        Points of the central difference, 3 or 5 (:func:`central_difference`).
    half_width, min_samples :
        Estimator window (fraction) and coverage threshold; see :func:`run_flow_points`.
    allow_flat : bool
        Accept a curve with equal neighbouring flows.
    keep_null_flow : bool
        Keep the measured flow at spool 0 in the curve instead of pinning ``Q(0) = 0``
        (Eq. 3.14); the measured value is reported either way.
    spec_flow_gain : float, optional
        Specified initial flow gain K_v (in^3/s) to compare with.

    Returns
    -------
    FlowResult
    """
    if not runs:
        raise OptionError("identify flow: give at least one run")
    if len(names) != len(runs):
        raise OptionError("identify flow: one name per run is needed")
    dup = sorted({n for n in names if list(names).count(n) > 1})
    if dup:
        raise OptionError(f"identify flow: two runs are named {dup[0]!r} (file stems must differ)")
    points = []
    for run, name in zip(runs, names, strict=True):
        x, q = flow_samples(
            run,
            area=area,
            displacement=displacement,
            spool=spool,
            pressure=pressure,
            compressibility=compressibility,
            leakage=leakage,
            cutoff_hz=cutoff_hz,
            stencil=stencil,
        )
        points.append(run_flow_points(name, x, q, half_width=half_width, min_samples=min_samples))
    per_run = np.array([p.flow for p in points])
    spool_pts = CONTROL_POINTS.copy()
    flow, extrapolated, spread = combine_flow_points(
        spool_pts,
        per_run,
        allow_flat=allow_flat,
        keep_null_flow=keep_null_flow,
        source=", ".join(names),
    )
    i0 = int(np.argmin(np.abs(spool_pts)))
    at_null = per_run[:, i0][np.isfinite(per_run[:, i0])]
    null_flow = float(np.mean(at_null)) if at_null.size else None
    null_error = (
        float(np.std(at_null, ddof=1) / math.sqrt(at_null.size)) if at_null.size >= 2 else None
    )
    samples = np.array([p.samples for p in points]).sum(axis=0)
    method = (
        f"velocity by {stencil}-point central differences of {displacement}"
        + (
            f" low-pass filtered (zero-phase 4th-order Butterworth, {cutoff_hz:g} Hz)"
            if cutoff_hz
            else " (unfiltered)"
        )
        + f"; flow = {area:g} in^2 x velocity"
        + (f" + K_a dP/dt + C_l P from {pressure} (Eq. 3.37)" if pressure else "")
        + f"; hinged local line within +-{half_width:g} of each control point, "
        f"at least {min_samples} samples"
        + ("; measured flow kept at spool 0" if keep_null_flow else "; Q(0) = 0 (Eq. 3.14)")
    )
    prov = Provenance(", ".join(r.provenance.source for r in runs), None, method)
    curve = FlowCurve(spool_pts, flow, extrapolated, prov, allow_flat)
    gain = float(curve.initial_gain())
    return FlowResult(
        runs=tuple(names),
        covered_points=int((~extrapolated).sum()),
        extrapolated_points=int(extrapolated.sum()),
        initial_flow_gain=gain,
        spec_flow_gain=spec_flow_gain,
        initial_flow_gain_ratio=None if spec_flow_gain is None else gain / spec_flow_gain,
        max_spread_percent=_max_spread_percent(spool_pts, flow, spread),
        method=method,
        null_flow=null_flow,
        null_flow_error=null_error,
        null_spool_offset=None if null_flow is None else null_flow / gain,
        null_flow_kept=keep_null_flow,
        spool=spool_pts,
        flow=flow,
        extrapolated=extrapolated,
        samples=samples,
        spread=spread,
        run_points=tuple(points),
        curve=curve,
    )


def _num(v: float) -> str:
    return "" if not np.isfinite(v) else f"{v:.4f}"


def flow_table_csv(result: FlowResult) -> str:
    """The Table A3.1 layout: ``spool,flow,extrapolated,samples,<run>...`` (empty = no value)."""
    check_curve_columns(result.spool, result.flow, "flow table")
    header = ["spool", "flow", "extrapolated", "samples", *(r.name for r in result.run_points)]
    lines = [",".join(header)]
    for i, s in enumerate(result.spool):
        cells = [
            f"{s:.1f}",
            _num(result.flow[i]),
            "true" if result.extrapolated[i] else "false",
            str(int(result.samples[i])),
            *(_num(r.flow[i]) for r in result.run_points),
        ]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def write_flow_table(
    result: FlowResult, path: str | os.PathLike[str], overwrite: bool = False
) -> Path:
    """Write :func:`flow_table_csv` atomically (readable by :func:`eftcli.flowtable.read_flow_table`)."""
    from ..fileio import write_text

    return write_text(path, flow_table_csv(result), overwrite)


__all__ = [
    "SPOOL_LIMIT",
    "FlowResult",
    "RunFlowPoints",
    "central_difference",
    "combine_flow_points",
    "flow_samples",
    "flow_table_csv",
    "identify_flow",
    "run_flow_points",
    "write_flow_table",
]
