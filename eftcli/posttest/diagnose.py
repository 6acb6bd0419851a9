"""Shakedown diagnosis of a recorded test (Appendix 3 "Tests with Small Amplitude Sinesweep
Input", Sections 5.6, 6.6, 7.1.1): what is wrong with the identified parameters, and by
how much, sized with the simulator.

The rules
---------
Appendix 3 reads a small sinesweep test through the force/command Fourier amplitude ratio
(:func:`eftcli.posttest.spectra.ratio_curve`):

* **P gain too high** (Sections 5.6.1, 6.6.1, 6.6.3): a lightly damped high-frequency line
  (the servovalve mode, 55-75 Hz for the cart) in the force with zero or small command.
  Reported when the line stands out of the force's spectrum near the model's servovalve
  mode (:data:`~eftcli.limits.HF_LINE_PROMINENCE`) and the gain exceeds the maximum stable
  P gain of the uncompensated model with its D gain (Eq. 5.1 with G_p + G_d s); when a
  strong line (:data:`~eftcli.limits.SUSTAINED_LINE_PROMINENCE`) sits at the frequency the
  model's servovalve mode has at a gain above that maximum (the mode's frequency rises with
  G_p, Fig. 5.19: the loop runs at a higher gain than the system file says); or when the
  line is a sustained vibration whatever the model says (Fig. 6.41).  Proposed: a gain
  of :data:`~eftcli.limits.P_GAIN_MARGIN` of that maximum (or a D gain).
* **Flow curve mis-estimated** (Section 5.6.2, Fig. 5.21): a spike of the ratio at f_n is
  over-compensation, a sharp drop under-compensation.  Direction: a flow curve that
  *under*-estimates the valve's real flow makes the inverse lookup open the spool too far
  (over-compensation, the spike); one that *over*-estimates it gives the drop.  Appendix 3
  writes "underestimates" for both cases; the second is a slip (Section 5.6.2 and Fig. 5.21
  have the direction right, and so does Section 8.5.1: "the identified flow curve slightly
  underestimated the real flow property ... over-compensation").
* **Delay** (Sections 5.6.3, 6.6.3, Figs. 5.23-5.24, 6.40): insufficient delay compensation
  puts a peak before a valley in the ratio around f_n; over-compensation a valley before
  a peak.
* **Constant leakage** (Section 7.1.1, Fig. 7.3): the force below the command across the
  whole band; offset by a command factor greater than one (the ``cmd*1.02`` of
  Appendix 6) or modelled as the constant leakage that reproduces it.

Sizing (the fit)
----------------
The simulator (:func:`eftcli.simulate.simulate`) is fitted to the test: the log of the
ratio curve (0.1-Hz bins from 0.3 Hz to 10 Hz where the command has content, weighted by
the square root of the command's content) of the simulated force is matched to the
measured one by damped Gauss-Newton (Levenberg-Marquardt) iterations over three
parameters of the real system:

* ``flow_scale``: the real valve passes ``flow_scale`` x the flow table the DSP uses
  (``eft simulate --flow`` scaled, ``--compensator-flow`` the table); it acts like a
  compensation level (``--level``) but also scales the force loop's flow gain, which
  matters close to an instability;
* the compensator's delay ``delay`` (``--delay``): the effect depends on the difference
  between the compensated delay and the valve's, so the valve's real delay is
  ``T_d,real = T_d,model + delay as run - delay fitted`` with T_d,model = A_v/(K_3 K_vp)
  the simulated valve's (Eq. 4.6);
* the constant leakage ``actuator.constant_leakage`` (Section 7.1.1).

A scan of the flow scale (its effect at f_n is the most nonlinear) starts the fit; each
iteration runs the trial point and its three finite-difference neighbours at once in a
process pool; a few flow scales around the result are tried at the end.  The fit's
simulations take one RK4 step per DSP sample (half the simulator's default step; the
ratio curve moves by less than 2e-4).  Uncertainties (95 %) come from the Jacobian
(``s^2 (J^T J)^-1``; the bins are correlated, so they are indicative).  The command
factor is the factor on the command with which the fitted system, leak included, gives
the force amplitude across the band (bins outside f_n +- 20 %) that the fitted system
without the leak gives (a secant search with the simulator); 1 when there is no leak.
Amplitude ratios are insensitive to a misaligned record, sensor offsets and white noise,
and the fit needs nothing of the simulator's integrator: the tests show the same numbers
on tests made by an independent simulator (``tests/reference_eft.py``: another
integrator, the command through the DSP, volts, offsets, polarity, misalignment).

Limitation: close to an instability at f_n (e.g. 2 % over-compensation of a 2-kip sweep)
the noise of the DSP's inputs reshapes the spike (the sign test of the load-pressure
correction, Section 6.4), which the noise-free fit cannot follow; the flow scale stays
within a few tenths of a percent, the delay within about 0.6 ms, and a note says so.

``diagnose_test`` changes nothing: :mod:`eftcli.posttest.proposal` writes the proposed
system file and flow table beside the old ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..flowtable import FlowCurve
from ..limits import (
    COMMAND_FACTOR_TOLERANCE,
    DELAY_TOLERANCE,
    FLOW_SCALE_TOLERANCE,
    HF_LINE_PROMINENCE,
    P_GAIN_MARGIN,
    SUSTAINED_LINE_PROMINENCE,
    SUSTAINED_LINE_RMS,
)
from ..results import Column, Result, detail, quantity
from .model import Job, Progress, Simulated, SimulationPool, as_run_options, plant_delay
from .recorded import RecordedTest
from .spectra import (
    HighFrequencyLine,
    RatioCurve,
    band_level,
    band_rms,
    high_frequency_line,
    ratio_curve,
)

CAUSES = (
    "p_gain_too_high",
    "overcompensation",
    "undercompensation",
    "delay_undercompensated",
    "delay_overcompensated",
    "constant_leakage",
)

#: Frequency band of the fit, Hz (a 0-10 Hz sinesweep, Section 4.6).
FIT_BAND = (0.3, 10.0)
#: Half-width of the band around f_n where the ratio's peak and valley are read, fraction.
FN_BAND = 0.3
#: Flow scales of the starting scan (the effect at f_n is the most nonlinear of the three).
FLOW_SCAN = (0.96, 0.97, 0.98, 0.99, 1.01, 1.02, 1.03, 1.04)
#: Offsets of the flow scale tried around the fit at the end: close to an instability at
#: f_n (a few % over-compensation, Section 5.6.2) the ratio's spike jumps with the flow
#: scale, and the Gauss-Newton steps can stop short of the best point.
FLOW_POLISH = (-0.004, -0.002, 0.002, 0.004)
#: Finite-difference steps: level (-), delay (s), constant leakage (in^3/s).
STEPS = (0.004, 0.0003, 0.3)
#: Bounds of the fitted parameters: level (relative to as run), delay (s), leakage (in^3/s).
BOUNDS = ((0.8, 1.08), (0.0005, 0.015), (0.0, 10.0))
#: Largest change of a parameter in one iteration.
MAX_STEP = (0.02, 0.0015, 1.5)
#: The command factor matches the force level across the band outside f_n +- this fraction.
LEVEL_EXCLUDE = 0.2
#: Half-width of the band around f_n whose misfit is compared with the rest, fraction of f_n.
NEAR_FN = 0.15
#: Close to an instability at f_n (Section 5.6.2) the simulator cannot reproduce the noise-
#: shaped spike: a log-ratio misfit near f_n beyond this and ...
UNSTABLE_MISFIT = 0.05
#: ... this many times the misfit elsewhere is reported.
UNSTABLE_RATIO = 2.0
#: Iterations of the fit at most.
MAX_ITERATIONS = 10


@dataclass(frozen=True)
class Finding(Result):
    """One thing wrong with the set-up, with its evidence and the proposed change."""

    cause: str = quantity("", "Appendix 3", "one of " + ", ".join(CAUSES))
    parameter: str = quantity("", "", "system-file key, or flow_table (a factor on its flows)")
    current: float = quantity("", "", "value as run (unit below)")
    proposed: float = quantity("", "", "proposed value")
    unit: str = quantity("", "", "unit of current and proposed")
    evidence: str = quantity("", "", "what the test shows")
    source: str = quantity("", "", "thesis rule")
    frequency: float | None = quantity("Hz", "", "frequency of the evidence", default=None)
    measured: float | None = quantity(
        "-", "", "the measured ratio (or line) at that frequency", default=None
    )
    model: float | None = quantity("-", "", "the same for the model as run", default=None)
    fitted: float | None = quantity("", "", "fitted value (unit above)", default=None)
    uncertainty: float | None = quantity("", "", "95% half-width of the fitted value", default=None)


@dataclass(frozen=True)
class Fitted(Result):
    """The simulator fitted to the test (the real system as the test shows it)."""

    flow_scale: float = quantity("-", "Section 5.6.2", "real valve flow = flow_scale x flow table")
    flow_scale_uncertainty: float = quantity("-", "", "95% half-width")
    servovalve_delay_ms: float = quantity("ms", "Eq. 4.6, Section 5.6.3", "the valve's real delay")
    servovalve_delay_uncertainty_ms: float = quantity("ms", "", "95% half-width")
    constant_leakage: float = quantity("in^3/s", "Section 7.1.1", "constant leakage")
    constant_leakage_uncertainty: float = quantity("in^3/s", "", "95% half-width")
    command_factor: float = quantity(
        "-", "Appendix 6, Section 7.1.1", "factor on the command that offsets the leak (cmd*1.02)"
    )
    delay_ms: float = quantity("ms", "Eq. 5.6", "simulator --delay that reproduces the test")
    delay_as_run_ms: float = quantity("ms", "", "delay the DSP compensated")
    plant_delay_ms: float = quantity(
        "ms", "Eq. 4.6", "delay of the simulated valve, A_v/(K_3 K_vp)"
    )
    residual: float = quantity("-", "", "RMS of the log-ratio misfit at the fit")
    residual_as_run: float = quantity("-", "", "the same for the model as run")
    iterations: int = quantity("", "", "iterations of the fit")
    simulations: int = quantity("", "", "simulations run")
    converged: bool = quantity("", "", "the last step was below the tolerances")


@dataclass(frozen=True)
class RatioSummary(Result):
    """The force/command ratio of one history: near f_n, at low frequency, extremes."""

    label: str = quantity("", "", "measured, model as run, fitted (the test), proposed")
    ratio_fn: float = quantity("-", "Fig. 5.21", "over f_n +- 10%")
    ratio_low: float = quantity("-", "Eq. 5.4", "over 0.2-0.6 Hz")
    peak_ratio: float = quantity("-", "", "largest bin ratio within f_n +- 30%")
    peak_frequency: float = quantity("Hz", "", "where")
    valley_ratio: float = quantity("-", "", "smallest bin ratio within f_n +- 30%")
    valley_frequency: float = quantity("Hz", "", "where")
    hf_rms: float | None = quantity(
        "kip", "", "RMS of force - command in the servovalve-mode band", default=None
    )

    #: Headings of the values of :meth:`row`, after the label's.
    ROW_HEADINGS = ("near f_n", "0.2-0.6 Hz", "peak", "at (Hz)", "valley", "at (Hz)")

    def row(self) -> tuple[str, float, float, float, float, float, float]:
        """The label and the values of a table row (headings :attr:`ROW_HEADINGS`)."""
        return (
            self.label,
            self.ratio_fn,
            self.ratio_low,
            self.peak_ratio,
            self.peak_frequency,
            self.valley_ratio,
            self.valley_frequency,
        )


@dataclass(frozen=True)
class DiagnosisSeries:
    """Ratio curves of the diagnosis (for the figure; not in the JSON), on the same 0.1-Hz
    bins (the command's content is the measured curve's)."""

    measured: RatioCurve
    as_run: RatioCurve | None
    fitted: RatioCurve | None
    proposed: RatioCurve | None

    #: The curves besides the measured one, by their column in the recorded table.
    MODELS = ("as_run", "fitted", "proposed")

    def tables(self) -> dict[str, dict[str, Column]]:
        """The curves as one table ``ratio`` (frequency, content, one column per curve)."""
        cols = {
            "frequency": Column(self.measured.frequency, "Hz"),
            "content": Column(self.measured.content, "-"),
            "measured": Column(self.measured.ratio, "-"),
        }
        for name in self.MODELS:
            curve = getattr(self, name)
            if curve is not None:
                cols[name] = Column(curve.ratio, "-")
        return {"ratio": cols}

    @classmethod
    def from_tables(cls, tables: Any) -> DiagnosisSeries | None:
        """The curves recorded by :meth:`tables` (``None`` when they were not recorded)."""
        if "ratio" not in tables:
            return None
        t = {k: np.asarray(v, dtype=float) for k, v in tables["ratio"].items()}
        f, c = t["frequency"], t["content"]
        curves = {n: RatioCurve(f, t[n], c) if n in t else None for n in cls.MODELS}
        return cls(RatioCurve(f, t["measured"], c), **curves)


@dataclass(frozen=True)
class Diagnosis(Result):
    """What ``eft diagnose`` finds (``findings`` empty when nothing is wrong)."""

    test_id: str = quantity("", "", "test identifier")
    findings: tuple[Finding, ...] = quantity("", "Appendix 3", "what is wrong", default=())
    fitted: Fitted | None = quantity("", "", "the simulator fitted to the test", default=None)
    high_frequency: HighFrequencyLine | None = quantity(
        "", "Section 5.6.1", "the servovalve-mode line", default=None
    )
    p_gain: float = quantity("-", "Eq. 3.1", "P gain as run", default=math.nan)
    max_p_gain: float = quantity(
        "-", "Eq. 5.1", "maximum stable P gain of the model with its D gain", default=math.nan
    )
    model_hf_frequency: float = quantity(
        "Hz", "Section 5.6.1", "servovalve mode of the model at that gain", default=math.nan
    )
    ratios: tuple[RatioSummary, ...] = quantity(
        "", "", "measured, as run, fitted, proposed", default=()
    )
    proposed_changes: dict[str, float] = quantity(
        "", "", "system-file keys to change", default_factory=dict
    )
    flow_scale_proposed: float = quantity(
        "-", "", "factor for the flow table (1: unchanged)", default=1.0
    )
    command_factor_proposed: float = quantity(
        "-", "Appendix 6", "factor on the command (1: unchanged)", default=1.0
    )
    notes: tuple[str, ...] = quantity("", "", "what the reader should know", default=())
    natural_frequency: float = quantity(
        "Hz", "Eq. 3.38", "f_n of the structure (system file)", default=math.nan
    )
    series: DiagnosisSeries | None = detail("the ratio curves of the figure")

    def tables(self) -> dict[str, dict[str, Column]]:
        """The figure's ratio curves (:meth:`DiagnosisSeries.tables`)."""
        return self.series.tables() if self.series is not None else {}

    @classmethod
    def _details(cls, tables: Any) -> dict[str, Any]:
        series = DiagnosisSeries.from_tables(tables)
        return {"series": series} if series is not None else {}


def _summary(label: str, curve: RatioCurve, force, command, dt, fn, hf_band=None) -> RatioSummary:
    from ..simulate.results import BAND, band_ratio

    sel = curve.selected((1 - FN_BAND) * fn, (1 + FN_BAND) * fn)
    if np.any(sel):
        i = np.flatnonzero(sel)
        kp, kv = i[int(np.argmax(curve.ratio[i]))], i[int(np.argmin(curve.ratio[i]))]
        pr, pf = float(curve.ratio[kp]), float(curve.frequency[kp])
        vr, vf = float(curve.ratio[kv]), float(curve.frequency[kv])
    else:
        pr = pf = vr = vf = math.nan
    hf = None
    if hf_band is not None and hf_band[1] > hf_band[0]:
        hf = band_rms(force - command, dt, *hf_band)
    return RatioSummary(
        label=label,
        ratio_fn=band_ratio(force, command, dt, (1 - BAND) * fn, (1 + BAND) * fn),
        ratio_low=band_ratio(force, command, dt, 0.2, 0.6),
        peak_ratio=pr,
        peak_frequency=pf,
        valley_ratio=vr,
        valley_frequency=vf,
        hf_rms=hf,
    )


@dataclass
class _Fit:
    """State of the Levenberg-Marquardt fit."""

    theta: np.ndarray
    r: np.ndarray
    cost: float
    jac: np.ndarray | None = None
    iterations: int = 0
    converged: bool = False


def diagnose_test(
    rec: RecordedTest,
    cfg,
    *,
    flow=None,
    workers: int | None = None,
    progress: Progress | None = None,
) -> Diagnosis:
    """Diagnose a recorded test (see the module for the rules and the fit).

    Parameters
    ----------
    rec : RecordedTest
        A small-amplitude sinesweep (Appendix 3) or any test with content near f_n.
    cfg : SystemConfig
        The system file the test was run with.
    flow : FlowCurve, optional
        The flow table the test was run with (default the linear K_v).
    workers : int, optional
        Processes for the simulations (default: the CPUs available).
    progress : callable, optional
        ``progress(done, total)`` after each simulation.

    Returns
    -------
    Diagnosis
    """
    from ..design.stability import LinearModel, max_p_gain_roots, poles

    settings = rec.settings
    idx = rec.window()
    times = rec.run.times()[idx]
    dt = rec.run.dt
    u = rec.command_at(times)
    force = rec.channel("force")[idx]
    fn = cfg.natural_frequency_hz()
    measured = ratio_curve(force, u, dt)
    sel = measured.selected(FIT_BAND[0], min(FIT_BAND[1], 0.4 / dt))
    if np.count_nonzero(sel) < 8:
        from ..errors import OptionError

        raise OptionError(
            f"{rec.source}: the command has content in {np.count_nonzero(sel)} of the 0.1-Hz "
            f"bins of {FIT_BAND[0]:g}-{FIT_BAND[1]:g} Hz; the diagnosis needs a sinesweep or a "
            "broad-band command (Appendix 3)"
        )
    weights = np.sqrt(measured.content[sel])
    log_meas = np.log(measured.ratio[sel])
    level0 = settings.level
    delay0 = settings.delay if settings.delay is not None else cfg.require("servovalve.delay")
    leak0 = cfg.require("actuator.constant_leakage")
    gain0 = settings.command_gain
    t_plant = plant_delay(cfg)
    compensated = settings.compensation != "none"
    free = [0, 1, 2] if compensated else [2]
    notes: list[str] = []

    # the servovalve mode of the model at the gain as run (Eq. 5.1 with the PD controller)
    gp = cfg.require("controller.p_gain")
    gd = cfg.require("controller.d_gain")
    lin = LinearModel.from_config(cfg).with_d_gain(gd)
    g_max = max_p_gain_roots(lin)
    hf_poles = [p for p in poles(lin, gp) if p.imag > 0 and p.frequency_hz > 5 * fn]
    f_mode = max(hf_poles, key=lambda p: -p.damping_ratio).frequency_hz if hf_poles else math.nan
    band = (0.6 * f_mode, 1.5 * f_mode) if math.isfinite(f_mode) else (40.0, 150.0)
    if math.isfinite(f_mode) and 0.45 / dt < 1.15 * f_mode:
        # the record cannot show the servovalve mode (it would alias below the band)
        hf = HighFrequencyLine(
            False, band[0], 0.45 / dt, math.nan, math.nan, math.nan, 0.0, 0.0, 0.0, math.nan
        )
    else:
        hf = high_frequency_line(force, u, dt, band)
    if not hf.assessed:
        notes.append(
            f"high-frequency line not assessed: the record's Nyquist frequency {0.5 / dt:g} Hz "
            f"is below the servovalve mode near {f_mode:.0f} Hz"
        )

    table = flow if flow is not None else FlowCurve.linear(cfg.require("servovalve.flow_gain"))

    def job(theta: np.ndarray, **extra: Any) -> Job:
        # the real valve passes theta[0] x the table; the DSP uses the table (Section 5.6.2)
        options: dict[str, Any] = {"flow": table.scaled(float(theta[0]))}
        if compensated:
            options.update(compensator_flow=table, level=level0, delay=float(theta[1]))
        changes = {"actuator.constant_leakage": float(theta[2])}
        options.update(extra.pop("options", {}))
        changes.update(extra.pop("changes", {}))
        return Job(options, changes)

    fn_bins = np.abs(measured.frequency[sel] / fn - 1.0) <= NEAR_FN

    def residual(sim: Simulated) -> np.ndarray | None:
        if sim.force is None:
            return None
        c = ratio_curve(sim.force, u, dt)
        with np.errstate(divide="ignore", invalid="ignore"):
            r = weights * (np.log(c.ratio[sel]) - log_meas)
        return r if np.all(np.isfinite(r)) else None

    lo = np.array([BOUNDS[0][0], BOUNDS[1][0], BOUNDS[2][0]])
    hi = np.array([BOUNDS[0][1], BOUNDS[1][1], BOUNDS[2][1]])
    steps = np.array(STEPS)
    theta0 = np.array([1.0, delay0, leak0])
    common = {**as_run_options(settings, flow), "command_gain": gain0}
    common.pop("level", None)
    common.pop("delay", None)
    if not compensated:
        common["compensation"] = "none"
    common["step"] = _fit_step(cfg, rec.command, common)

    def lm(pool: SimulationPool, fit: _Fit, sim: Simulated, free: list[int]):
        """Levenberg-Marquardt iterations from ``fit`` over the parameters ``free``."""
        lam = 1e-3
        eye = np.eye(3)
        for _ in range(MAX_ITERATIONS):
            fit.iterations += 1
            if fit.jac is None:
                for sign in (1.0, -1.0):  # a neighbour that diverges: step the other way
                    neigh = [fit.theta + sign * steps * eye[i] for i in free]
                    rs = [residual(x) for x in pool.run([job(th) for th in neigh])]
                    if all(r is not None for r in rs):
                        fit.jac = np.column_stack(
                            [sign * (r - fit.r) / steps[i] for r, i in zip(rs, free, strict=True)]
                        )
                        break
                if fit.jac is None:
                    notes.append("the fit stopped: simulations near the fit diverge")
                    break
            jtj = fit.jac.T @ fit.jac
            try:
                delta_free = -np.linalg.solve(
                    jtj + lam * np.diag(np.diag(jtj) + 1e-12), fit.jac.T @ fit.r
                )
            except np.linalg.LinAlgError:
                notes.append("the fit stopped: singular Jacobian")
                break
            delta = np.zeros(3)
            delta[free] = delta_free
            delta = np.clip(delta, -np.array(MAX_STEP), np.array(MAX_STEP))
            trial = np.clip(fit.theta + delta, lo, hi)
            step = trial - fit.theta
            if np.all(np.abs(step) <= 0.05 * steps):
                fit.converged = True
                break
            # the trial point and its neighbours at once (the Jacobian there if accepted)
            batch = [trial] + [trial + steps * eye[i] for i in free]
            out = pool.run([job(th) for th in batch])
            r_new = residual(out[0])
            cost_new = float(r_new @ r_new) if r_new is not None else math.inf
            if cost_new < fit.cost:
                rs = [residual(x) for x in out[1:]]
                jac = None
                if all(r is not None for r in rs):
                    jac = np.column_stack(
                        [(r - r_new) / steps[i] for r, i in zip(rs, free, strict=True)]
                    )
                small = (fit.cost - cost_new) <= 1e-6 * fit.cost
                fit = _Fit(trial, r_new, cost_new, jac, fit.iterations)
                sim = out[0]
                lam = max(lam / 3.0, 1e-6)
                if small and np.all(np.abs(step) <= 0.25 * steps):
                    fit.converged = True
                    break
            else:
                lam *= 4.0
        return fit, sim

    with SimulationPool(
        cfg, rec.command, times, common, workers=workers, progress=progress
    ) as pool:
        pool.plan(1 + len(FLOW_SCAN) + 4 * 6 + len(FLOW_POLISH) + 4)
        starts = [theta0]
        if compensated:
            starts += [theta0 * np.array([f, 1.0, 1.0]) for f in FLOW_SCAN]
        sims = pool.run([job(th) for th in starts])
        as_run_sim = sims[0]
        res = [residual(x) for x in sims]
        costs = [float(r @ r) if r is not None else math.inf for r in res]
        k = int(np.argmin(costs))
        if not math.isfinite(costs[k]):
            from ..errors import ConvergenceError

            raise ConvergenceError(
                f"{rec.source}: no simulation of the test ran to its end (the model as run "
                f"diverges: {as_run_sim.error}); check the system file and the flow table"
            )
        residual_as_run = (
            float(np.sqrt(np.mean(res[0] ** 2 / weights**2))) if res[0] is not None else math.nan
        )
        fit, best_sim = lm(pool, _Fit(starts[k].copy(), res[k], costs[k]), sims[k], free)
        if compensated:
            trials = [np.clip(fit.theta + np.array([d, 0.0, 0.0]), lo, hi) for d in FLOW_POLISH]
            for th, x in zip(trials, pool.run([job(th) for th in trials]), strict=True):
                r = residual(x)
                if r is not None and float(r @ r) < fit.cost:
                    fit = _Fit(th, r, float(r @ r), fit.jac, fit.iterations, fit.converged)
                    best_sim = x
        # close to an instability at f_n the noise of the DSP's inputs reshapes the spike
        # (the sign test of the load-pressure correction, Section 6.4): say so
        r_fn = float(np.sqrt(np.mean((fit.r / weights)[fn_bins] ** 2))) if np.any(fn_bins) else 0.0
        r_off = float(np.sqrt(np.mean((fit.r / weights)[~fn_bins] ** 2)))
        if compensated and r_fn > UNSTABLE_MISFIT and r_fn > UNSTABLE_RATIO * r_off:
            notes.append(
                f"the ratio near f_n misfits by {r_fn:.3g} (elsewhere {r_off:.3g}): the test was "
                "close to an instability at f_n, whose spike the noise of the DSP's inputs "
                "reshapes and a noise-free simulation cannot follow; the fitted delay and "
                "leakage are less certain than their intervals say"
            )
        theta = fit.theta
        # uncertainty from the Jacobian
        unc = np.zeros(3)
        if fit.jac is not None:
            n, p = fit.r.size, len(free)
            s2 = fit.cost / max(n - p, 1)
            try:
                cov = s2 * np.linalg.inv(fit.jac.T @ fit.jac)
                unc[free] = 1.96 * np.sqrt(np.clip(np.diag(cov), 0.0, None))
            except np.linalg.LinAlgError:
                unc[free] = math.nan
        # the command factor that offsets the fitted leak (secant on the band level)
        off_fn = sel & (np.abs(measured.frequency / fn - 1.0) > LEVEL_EXCLUDE)
        command_factor = 1.0
        fitted_curve = ratio_curve(best_sim.force, u, dt)

        def level_of(sim: Simulated) -> float:
            return band_level(ratio_curve(sim.force, u, dt), fn, FIT_BAND[1], LEVEL_EXCLUDE)

        if theta[2] - leak0 > 0.05 and np.any(off_fn):
            target_theta = theta.copy()
            target_theta[2] = leak0
            ref, probe = pool.run(
                [
                    job(target_theta),
                    job(theta, options={"command_gain": gain0 * math.exp(-level_of(best_sim))}),
                ]
            )
            if ref.force is not None and probe.force is not None:
                target = level_of(ref)
                c0, g0 = 1.0, level_of(best_sim) - target
                c1 = math.exp(-level_of(best_sim))
                g1 = level_of(probe) - target
                for _ in range(3):
                    if abs(g1) < 1e-4 or g1 == g0:
                        break
                    c2 = c1 - g1 * (c1 - c0) / (g1 - g0)
                    (s2_,) = pool.run([job(theta, options={"command_gain": gain0 * c2})])
                    if s2_.force is None:
                        break
                    c0, g0, c1, g1 = c1, g1, c2, level_of(s2_) - target
                command_factor = float(c1)
        flow_scale = float(theta[0])
        real_delay = t_plant + delay0 - float(theta[1]) if compensated else math.nan
        fitted = Fitted(
            flow_scale=flow_scale,
            flow_scale_uncertainty=float(unc[0]),
            servovalve_delay_ms=1e3 * real_delay,
            servovalve_delay_uncertainty_ms=1e3 * float(unc[1]),
            constant_leakage=float(theta[2]),
            constant_leakage_uncertainty=float(unc[2]),
            command_factor=command_factor,
            delay_ms=1e3 * float(theta[1]),
            delay_as_run_ms=1e3 * delay0,
            plant_delay_ms=1e3 * t_plant,
            residual=float(np.sqrt(np.mean(fit.r**2 / weights**2))),
            residual_as_run=residual_as_run,
            iterations=fit.iterations,
            simulations=pool.count,
            converged=fit.converged,
        )
        # the findings
        findings: list[Finding] = []
        hf_band = (hf.band_low, hf.band_high) if hf.assessed else None
        as_run_curve = (
            ratio_curve(as_run_sim.force, u, dt) if as_run_sim.force is not None else None
        )
        meas_sum = _summary("measured", measured, force, u, dt, fn, hf_band)
        model_sum = (
            _summary("model as run", as_run_curve, as_run_sim.force, u, dt, fn)
            if as_run_curve is not None
            else None
        )
        g_line = mode_gain(lin, hf.frequency, g_max) if hf.assessed else math.nan
        p_finding = _p_gain_finding(hf, gp, g_max, f_mode, g_line)
        masked = p_finding is not None and hf.rms_fraction >= SUSTAINED_LINE_RMS.value
        if p_finding is not None:
            findings.append(p_finding)
        if masked:
            notes.append(
                "the high-frequency vibration dominates the force: the flow, delay and leakage "
                "findings are not reported (re-run the shakedown with a lower P gain first)"
            )
        changes: dict[str, float] = {}
        flow_proposed = 1.0
        factor_proposed = 1.0
        after_theta = theta.copy()
        if not masked and compensated:
            f_flow = _flow_finding(fitted, meas_sum, model_sum, fn)
            if f_flow is not None:
                findings.append(f_flow)
                flow_proposed = flow_scale
                after_theta[0] = 1.0  # the new table is the real flow
            f_delay = _delay_finding(fitted, meas_sum, delay0, real_delay)
            if f_delay is not None:
                after_theta[1] = t_plant
                file_delay = cfg.require("servovalve.delay")
                if (
                    settings.delay is not None
                    and abs(file_delay - real_delay) <= DELAY_TOLERANCE.value
                ):
                    # the system file is right; the DSP was compiled with another delay
                    f_delay = replace(
                        f_delay,
                        evidence=f_delay.evidence
                        + f"; the system file's [servovalve] delay ({1e3 * file_delay:.3g} ms) "
                        "agrees with the valve: export the DSP header from it again "
                        "(eft export header)",
                    )
                else:
                    changes["servovalve.delay"] = real_delay
                findings.append(f_delay)
        if not masked:
            f_leak = _leak_finding(fitted, meas_sum, model_sum, leak0)
            if f_leak is not None:
                findings.append(f_leak)
                changes["actuator.constant_leakage"] = fitted.constant_leakage
                factor_proposed = command_factor
        if p_finding is not None:
            changes["controller.p_gain"] = p_finding.proposed
        # the simulated ratio after the proposed change (the fitted system, new settings)
        after_changes: dict[str, float] = {}
        if "controller.p_gain" in changes:
            after_changes["controller.p_gain"] = changes["controller.p_gain"]
        after_job = job(
            after_theta,
            options={"command_gain": gain0 * factor_proposed},
            changes=after_changes,
        )
        (after_sim,) = pool.run([after_job])
    ratios = [meas_sum]
    if model_sum is not None:
        ratios.append(replace(model_sum, hf_rms=_hf_rms(as_run_sim, u, dt, hf_band)))
    ratios.append(_summary("fitted (the test)", fitted_curve, best_sim.force, u, dt, fn, hf_band))
    after_curve = None
    if after_sim.force is not None:
        after_curve = ratio_curve(after_sim.force, u, dt)
        ratios.append(_summary("proposed", after_curve, after_sim.force, u, dt, fn, hf_band))
    else:
        notes.append(f"the simulation with the proposed change diverged: {after_sim.error}")
    if not findings:
        notes.append("nothing wrong: the test matches the model as run within the tolerances")
    if not fitted.converged:
        notes.append(f"the fit did not converge in {MAX_ITERATIONS} iterations")
    return Diagnosis(
        test_id=rec.test_id,
        findings=tuple(findings),
        fitted=replace(fitted, simulations=pool.count),
        high_frequency=hf,
        p_gain=gp,
        max_p_gain=g_max,
        model_hf_frequency=f_mode,
        ratios=tuple(ratios),
        proposed_changes=changes,
        flow_scale_proposed=flow_proposed,
        command_factor_proposed=factor_proposed,
        notes=tuple(notes),
        natural_frequency=fn,
        series=DiagnosisSeries(measured, as_run_curve, fitted_curve, after_curve),
    )


def _fit_step(cfg, command, common: dict[str, Any]) -> float | None:
    """Integration step of the fit's simulations: one RK4 step per DSP sample period when
    the model is stable with it (the ratio curve then moves by less than 2e-4 against the
    simulator's default step, which halves it), else the default (``None``)."""
    from ..data import Trace
    from ..errors import ConvergenceError
    from ..simulate import simulate

    period = cfg.require("compensation.sample_period")
    short = Trace(command.samples[: max(3, int(0.05 / command.dt))], command.dt, "kip")
    try:
        simulate(cfg, short, **{**common, "step": period})
    except ConvergenceError:
        return None
    return period


def _hf_rms(sim: Simulated, u, dt, band) -> float | None:
    if band is None or sim.force is None:
        return None
    return band_rms(sim.force - u, dt, *band)


def mode_gain(lin, frequency: float, g_max: float) -> float:
    """The P gain at which the model's servovalve mode (Eq. 5.1 with the PD controller) has
    ``frequency`` Hz: its frequency rises with G_p (Fig. 5.19), so a line's frequency tells
    the loop gain it runs at; NaN outside 0.2-3 x the maximum stable gain."""
    from ..design.stability import poles

    gains = np.linspace(0.2 * g_max, 3.0 * g_max, 57)
    freqs = []
    for g in gains:
        hf = [p.frequency_hz for p in poles(lin, float(g)) if p.imag > 0]
        freqs.append(max(hf) if hf else math.nan)
    f = np.asarray(freqs)
    if not (np.all(np.isfinite(f)) and np.all(np.diff(f) > 0)) or not f[0] <= frequency <= f[-1]:
        return math.nan
    return float(np.interp(frequency, f, gains))


def _p_gain_finding(
    hf: HighFrequencyLine, gp: float, g_max: float, f_mode: float, g_line: float = math.nan
) -> Finding | None:
    """The rules of the P gain (see the module): a line near the model's mode with the gain
    as run above the maximum; a strong line whose frequency is the mode of a gain above the
    maximum (the loop runs at a higher gain than the system file says); a sustained one."""
    if not hf.assessed:
        return None
    near_mode = math.isfinite(f_mode) and abs(hf.frequency - f_mode) <= 0.15 * f_mode
    line = hf.prominence >= HF_LINE_PROMINENCE.value and near_mode
    above = gp > g_max
    strong = hf.prominence >= SUSTAINED_LINE_PROMINENCE.value
    high_line = strong and math.isfinite(g_line) and g_line > g_max
    sustained = strong and hf.rms_fraction >= SUSTAINED_LINE_RMS.value
    if not ((line and above) or high_line or sustained):
        return None
    proposed = P_GAIN_MARGIN.value * (g_max if (above or high_line) else gp)
    growth = (
        f"growing at {hf.growth_rate:.3g} 1/s"
        if hf.growth_rate > 0
        else f"decaying at {-hf.growth_rate:.3g} 1/s"
    )
    if line and above:
        why = f"G_p = {gp:.4g} exceeds the maximum stable gain {g_max:.4g} of the model with its D gain"
    elif high_line:
        why = (
            f"the line is the model's servovalve mode at G_p = {g_line:.3g}, above the maximum "
            f"stable gain {g_max:.4g}: the loop runs at a higher gain than the system file's "
            f"{gp:.4g}"
        )
    else:
        why = (
            f"the vibration is sustained although G_p = {gp:.4g} is below the model's maximum "
            f"{g_max:.4g}: the leakage is smaller than the system file says (Section 6.6.1)"
        )
    return Finding(
        cause="p_gain_too_high",
        parameter="controller.p_gain",
        current=gp,
        proposed=proposed,
        unit="-",
        evidence=(
            f"a {hf.frequency:.1f} Hz line in force minus command ({hf.prominence:.3g}x the "
            f"spectrum's median in {hf.band_low:.0f}-{hf.band_high:.0f} Hz, RMS {hf.rms:.3g} kip = "
            f"{100 * hf.rms_fraction:.2g}% of the peak command, {growth}); the model's servovalve "
            f"mode is at {f_mode:.1f} Hz; {why}: lower G_p to {proposed:.3g} "
            f"({P_GAIN_MARGIN.value:g} x the maximum) or add D gain"
        ),
        source="Sections 5.6.1, 6.6.1, 6.6.3; Appendix 3",
        frequency=hf.frequency,
        measured=hf.prominence,
        fitted=g_line if math.isfinite(g_line) else None,
    )


def _flow_finding(
    fitted: Fitted, meas: RatioSummary, model: RatioSummary | None, fn: float
) -> Finding | None:
    s = fitted.flow_scale
    if abs(s - 1.0) <= FLOW_SCALE_TOLERANCE.value:
        return None
    over = s > 1.0
    model_fn = model.ratio_fn if model is not None else math.nan
    if over:
        shape = f"a spike of the ratio near f_n = {fn:.3g} Hz (peak {meas.peak_ratio:.3g} at {meas.peak_frequency:.3g} Hz)"
        rule = (
            f"the flow table under-estimates the valve's flow by {100 * (s - 1):.2g}%: the inverse "
            "lookup opens the spool too far (over-compensation)"
        )
    else:
        shape = f"a drop of the ratio near f_n = {fn:.3g} Hz (valley {meas.valley_ratio:.3g} at {meas.valley_frequency:.3g} Hz)"
        rule = (
            f"the flow table over-estimates the valve's flow by {100 * (1 / s - 1):.2g}%: the "
            "spool opens too little (under-compensation; Appendix 3 writes 'underestimates' "
            "here, a slip)"
        )
    return Finding(
        cause="overcompensation" if over else "undercompensation",
        parameter="flow_table",
        current=1.0,
        proposed=s,
        unit="factor on the flows",
        evidence=(
            f"{shape}; ratio over f_n +- 10% {meas.ratio_fn:.3g} (model as run {model_fn:.3g}); "
            f"{rule}; the simulator reproduces the test with the valve passing {s:.4f} +- "
            f"{fitted.flow_scale_uncertainty:.2g} x the table's flow"
        ),
        source="Section 5.6.2, Fig. 5.21, Section 6.6.2, Appendix 3",
        frequency=fn,
        measured=meas.ratio_fn,
        model=model_fn,
        fitted=s,
        uncertainty=fitted.flow_scale_uncertainty,
    )


def _delay_finding(
    fitted: Fitted, meas: RatioSummary, delay0: float, real: float
) -> Finding | None:
    if abs(real - delay0) <= DELAY_TOLERANCE.value:
        return None
    under = real > delay0
    order = (
        "a peak before a valley"
        if meas.peak_frequency < meas.valley_frequency
        else "a valley before a peak"
    )
    expected = "a peak before a valley" if under else "a valley before a peak"
    pattern = (
        f"{order} in the ratio around f_n (peak {meas.peak_ratio:.3g} at {meas.peak_frequency:.3g} Hz, "
        f"valley {meas.valley_ratio:.3g} at {meas.valley_frequency:.3g} Hz)"
    )
    if order != expected:
        pattern += f" (the rule expects {expected}: the other findings shape it too)"
    return Finding(
        cause="delay_undercompensated" if under else "delay_overcompensated",
        parameter="servovalve.delay",
        current=delay0,
        proposed=real,
        unit="s",
        evidence=(
            f"{pattern}; the DSP compensated {1e3 * delay0:.3g} ms, the valve's delay fits as "
            f"{1e3 * real:.3g} +- {fitted.servovalve_delay_uncertainty_ms:.2g} ms "
            f"(simulator --delay {fitted.delay_ms:.3g} ms reproduces the test)"
        ),
        source="Sections 5.6.3, 6.6.3, Figs. 5.24, 6.40, Appendix 3",
        frequency=meas.peak_frequency,
        measured=meas.peak_ratio,
        fitted=real,
        uncertainty=1e-3 * fitted.servovalve_delay_uncertainty_ms,
    )


def _leak_finding(
    fitted: Fitted, meas: RatioSummary, model: RatioSummary | None, leak0: float
) -> Finding | None:
    if fitted.command_factor - 1.0 <= COMMAND_FACTOR_TOLERANCE.value:
        return None
    model_low = model.ratio_low if model is not None else math.nan
    return Finding(
        cause="constant_leakage",
        parameter="actuator.constant_leakage",
        current=leak0,
        proposed=fitted.constant_leakage,
        unit="in^3/s",
        evidence=(
            f"the force is below the command across the whole band: ratio over 0.2-0.6 Hz "
            f"{meas.ratio_low:.3g} (model as run {model_low:.3g}); a constant leakage of "
            f"{fitted.constant_leakage:.3g} +- {fitted.constant_leakage_uncertainty:.2g} in^3/s "
            f"reproduces it; offset it with a command factor x{fitted.command_factor:.4g} (the "
            "x1.02 of Appendix 6), or have the servo-system repaired if it is large"
        ),
        source="Section 7.1.1, Fig. 7.3, Appendix 3, Appendix 6",
        frequency=None,
        measured=meas.ratio_low,
        model=model_low,
        fitted=fitted.constant_leakage,
        uncertainty=fitted.constant_leakage_uncertainty,
    )


__all__ = [
    "CAUSES",
    "Diagnosis",
    "DiagnosisSeries",
    "Finding",
    "Fitted",
    "RatioSummary",
    "diagnose_test",
    "mode_gain",
]
