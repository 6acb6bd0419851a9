"""Evaluation of a recorded EFT test (Sections 6.1.2, 6.3-6.5, 8.5): force tracking, the
response against the expected and the simulated one, spool demand, and what is left
after the command ends.

"Commands", "measurements", "expected responses" and "simulations" are used as in
Section 6.1.2: the command file, the recorded channels, Eq. (3.38) integrated under the
command (:func:`eftcli.response.expected_response`, the Newmark analysis of ``eft
check``), and the whole test system simulated under the same command with the same
compensation settings (:func:`eftcli.simulate.simulate`).

Every measure is taken over the command (0 <= t <= its duration, command time) on the
record's samples; the simulated and expected histories are interpolated there.  The
tracking measures are those of ``eft simulate`` (same bands, :data:`BAND`), so a test
and its rehearsal compare number for number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..limits import MAX_SPOOL_OPENING
from ..results import Result, quantity
from .recorded import RecordedTest
from .spectra import RatioCurve, phase_in_band, ratio_curve

#: Spool openings at or beyond this fraction count as saturated (the end stops, Eq. 3.7).
SATURATION = 0.99
#: Half-width of the band around f_n whose 0.1-Hz ratios the verdict bounds too (a spike,
#: a drop, or the peak and valley of a wrong delay, Figs. 5.21, 5.24), fraction of f_n.
NEAR_FN = 0.3
#: Low-frequency band of the tracking ratio, Hz (the band of ``eft simulate``).
LOW_BAND = (0.2, 0.6)
#: The tail after the command must last this long to judge the oscillation left, s.
MIN_TAIL = 1.0
#: The oscillation left after the command "dies down" when its envelope decays at least at
#: this fraction of the structure's own damping ratio (Section 8.5.2: an over-compensated
#: system kept a constant-amplitude oscillation at f_n until the program was shut down).
TAIL_DECAY = 0.2


@dataclass(frozen=True)
class ResponseComparison(Result):
    """One response (displacement, velocity or acceleration): measured, expected, simulated."""

    quantity_name: str = quantity("", "", "displacement, velocity or acceleration")
    unit: str = quantity("", "", "unit of the values below")
    peak_measured: float | None = quantity("", "Section 6.1.2", "peak |measured|", default=None)
    time_of_peak_measured: float | None = quantity("s", "", "when", default=None)
    peak_expected: float | None = quantity("", "Section 6.1.2", "peak |expected|", default=None)
    time_of_peak_expected: float | None = quantity("s", "", "when", default=None)
    peak_simulated: float | None = quantity("", "Section 6.1.2", "peak |simulated|", default=None)
    time_of_peak_simulated: float | None = quantity("s", "", "when", default=None)
    rms_difference_expected: float | None = quantity(
        "", "", "RMS of measured - expected", default=None
    )
    rms_difference_simulated: float | None = quantity(
        "", "", "RMS of measured - simulated", default=None
    )


@dataclass(frozen=True)
class Tail(Result):
    """The oscillation left after the command ends (Section 8.5.2)."""

    duration: float = quantity("s", "", "length of the record after the command")
    frequency: float | None = quantity(
        "Hz", "Section 8.5.2", "dominant frequency of the displacement", default=None
    )
    amplitude_start: float | None = quantity(
        "in", "", "displacement amplitude in the first second", default=None
    )
    amplitude_end: float | None = quantity(
        "in", "", "displacement amplitude in the last second", default=None
    )
    force_amplitude: float | None = quantity(
        "kip", "Section 8.5.2", "force amplitude left", default=None
    )
    damping_ratio: float | None = quantity(
        "-", "Section 8.5.2", "decay of its envelope as a damping ratio", default=None
    )
    decays: bool | None = quantity(
        "",
        "Section 8.5.2",
        "it dies down at a fifth of the structure's own damping or more",
        default=None,
    )
    note: str = quantity("", "", "why it was not assessed", default="")


@dataclass(frozen=True)
class Check(Result):
    """One verdict check of an evaluated test."""

    name: str = quantity("", "", "what is checked")
    value: float = quantity("", "", "the test's value")
    low: float | None = quantity("", "", "lowest accepted", default=None)
    high: float | None = quantity("", "", "highest accepted", default=None)
    unit: str = quantity("", "", "unit", default="-")
    ok: bool = quantity("", "", "within the limits", default=True)
    source: str = quantity("", "", "where the limit comes from", default="")


@dataclass(frozen=True)
class EvaluationSeries:
    """Time histories and spectra of an evaluation, for the figures (not in the JSON).

    All arrays on the record's samples within the command (command time, s), kip / in /
    in/s / fraction; ``expected_*`` and ``simulated_*`` are ``None`` when not computed.
    """

    time: np.ndarray
    command: np.ndarray
    force: np.ndarray
    displacement: np.ndarray | None
    velocity: np.ndarray | None
    spool: np.ndarray | None
    expected_displacement: np.ndarray | None
    simulated_displacement: np.ndarray | None
    simulated_force: np.ndarray | None
    simulated_spool: np.ndarray | None
    ratio: RatioCurve
    simulated_ratio: RatioCurve | None
    dt: float
    natural_frequency: float
    tail_time: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tail_displacement: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass(frozen=True)
class Evaluation(Result):
    """The evaluation of one recorded test (``eft evaluate``)."""

    test_id: str = quantity("", "", "test identifier")
    lag_s: float = quantity("s", "Section 6.1.2", "record time at which the command starts")
    correlation: float = quantity("-", "", "correlation of the aligned channel with the command")
    peak_command: float = quantity("kip", "", "peak |command|")
    peak_force: float = quantity("kip", "", "peak |measured force|")
    rms_tracking_error: float = quantity("kip", "Section 6.3", "RMS of force - command")
    rms_tracking_error_percent: float = quantity("%", "", "of the peak command")
    peak_tracking_error: float = quantity("kip", "Section 6.3", "peak |force - command|")
    peak_tracking_error_percent: float = quantity("%", "", "of the peak command")
    time_of_peak_tracking_error: float = quantity("s", "", "when")
    natural_frequency: float = quantity("Hz", "Eq. 3.38", "f_n of the structure (system file)")
    ratio_fn: float = quantity(
        "-", "Figs. 5.13, 5.21", "force/command Fourier ratio over f_n +- 10%"
    )
    ratio_low: float = quantity("-", "Eq. 5.4", "force/command Fourier ratio over 0.2-0.6 Hz")
    ratio_low_expected: float = quantity(
        "-", "Eq. 5.4", "1 - RF: the low-frequency ratio the model predicts"
    )
    min_ratio: float = quantity("-", "", "smallest 0.1-Hz-bin ratio where the command has content")
    min_ratio_frequency: float = quantity("Hz", "", "where")
    max_ratio: float = quantity("-", "", "largest 0.1-Hz-bin ratio where the command has content")
    max_ratio_frequency: float = quantity("Hz", "", "where")
    phase_fn: float = quantity(
        "deg", "Fig. 5.23", "phase of force against command over f_n +- 10% (negative: lag)"
    )
    phase_low: float = quantity("deg", "", "the same over 0.2-0.6 Hz")
    peak_displacement_measured: float | None = quantity(
        "in", "Section 6.1.2", "peak |measured displacement|", default=None
    )
    peak_displacement_expected: float | None = quantity(
        "in", "Section 6.1.2", "peak |expected displacement|", default=None
    )
    peak_displacement_simulated: float | None = quantity(
        "in", "Section 6.1.2", "peak |simulated displacement|", default=None
    )
    responses: tuple[ResponseComparison, ...] = quantity(
        "", "Section 6.1.2", "each response", default=()
    )
    ratio_fn_simulated: float | None = quantity("-", "", "ratio_fn of the simulation", default=None)
    rms_tracking_error_simulated: float | None = quantity(
        "kip", "", "of the simulation", default=None
    )
    peak_spool_measured: float | None = quantity(
        "fraction", "Appendix 3", "peak |spool opening|", default=None
    )
    peak_spool_simulated: float | None = quantity("fraction", "", "of the simulation", default=None)
    saturated_samples: int | None = quantity(
        "samples", "Eq. 3.7", f"samples with |spool| >= {SATURATION}", default=None
    )
    spool_above_limit: bool | None = quantity(
        "", "Appendix 3", f"peak spool above {MAX_SPOOL_OPENING.value:g}", default=None
    )
    tail: Tail | None = quantity("", "Section 8.5.2", "after the command", default=None)
    checks: tuple[Check, ...] = quantity("", "", "verdict checks", default=())
    verdict: str = quantity("", "", "pass or fail", default="pass")
    notes: tuple[str, ...] = quantity("", "", "what was not computed and why", default=())
    series: EvaluationSeries | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (the time histories of ``series`` left out)."""
        from dataclasses import replace

        d = Result.to_dict(replace(self, series=None))
        d.pop("series", None)
        return d


def _peak(x: np.ndarray, t: np.ndarray) -> tuple[float, float]:
    k = int(np.argmax(np.abs(x)))
    return float(np.abs(x[k])), float(t[k])


def _tail(rec: RecordedTest, structure_zeta: float) -> tuple[Tail, np.ndarray, np.ndarray]:
    t = rec.run.times()
    after = t > rec.command.duration + 1e-9
    dur = float(np.count_nonzero(after) * rec.run.dt)
    empty = np.zeros(0)
    if dur < MIN_TAIL or not rec.has("displacement"):
        why = "the record ends with the command" if dur < MIN_TAIL else "no displacement channel"
        return Tail(duration=dur, note=why), empty, empty
    x = rec.channel("displacement")[after]
    tt = t[after]
    n1 = max(int(round(1.0 / rec.run.dt)), 2)
    a0 = 0.5 * float(np.ptp(x[:n1]))
    a1 = 0.5 * float(np.ptp(x[-n1:]))
    xs = x - np.mean(x)
    spec = np.abs(np.fft.rfft(xs * np.hanning(xs.size)))
    freq = np.fft.rfftfreq(xs.size, rec.run.dt)
    k = int(np.argmax(spec[1:])) + 1 if spec.size > 1 else 0
    f_tail = float(freq[k]) if k else None
    force_amp = None
    if rec.has("force"):
        force_amp = 0.5 * float(np.ptp(rec.channel("force")[after][-n1:]))
    # decay rate of the envelope: half-range over windows of one period, log-linear fit
    zeta = None
    if f_tail:
        w = max(int(round(1.0 / (f_tail * rec.run.dt))), 2)
        nw = x.size // w
        if nw >= 2:
            amp = 0.5 * np.ptp(x[: nw * w].reshape(nw, w), axis=1)
            if np.all(amp > 0):
                sigma = -float(
                    np.polyfit((np.arange(nw) + 0.5) * w * rec.run.dt, np.log(amp), 1)[0]
                )
                zeta = sigma / (2 * math.pi * f_tail)
    return (
        Tail(
            duration=dur,
            frequency=f_tail,
            amplitude_start=a0,
            amplitude_end=a1,
            force_amplitude=force_amp,
            damping_ratio=zeta,
            decays=None if zeta is None else bool(zeta > TAIL_DECAY * structure_zeta),
        ),
        tt,
        x,
    )


def evaluate_test(
    rec: RecordedTest,
    cfg,
    *,
    flow=None,
    simulate_test: bool = True,
) -> Evaluation:
    """Evaluate a recorded test against its command, the expected response and a simulation.

    Parameters
    ----------
    rec : RecordedTest
        From :func:`eftcli.posttest.recorded.import_test` (or a stored test).
    cfg : SystemConfig
        The system file the test was run with (its ``[evaluation]`` table sets the limits
        of the verdict).
    flow : FlowCurve, optional
        The flow table the test was run with (plant and compensator of the simulation).
    simulate_test : bool
        Also simulate the test (same command, same compensation settings, ``rec.settings``).

    Returns
    -------
    Evaluation
    """
    from ..design.compensation import tracking_error
    from ..response import expected_response
    from ..simulate.results import BAND, band_ratio

    idx = rec.window()
    t = rec.run.times()[idx]
    dt = rec.run.dt
    u = rec.command_at(t)
    f = rec.channel("force")[idx]
    fn = cfg.natural_frequency_hz()
    err = f - u
    peak_cmd = float(np.max(np.abs(u)))
    k_err = int(np.argmax(np.abs(err)))
    curve = ratio_curve(f, u, dt)
    sel = curve.selected(0.3, 10.0)
    if np.any(sel):
        kmin = np.flatnonzero(sel)[int(np.argmin(curve.ratio[sel]))]
        kmax = np.flatnonzero(sel)[int(np.argmax(curve.ratio[sel]))]
        rmin, fmin = float(curve.ratio[kmin]), float(curve.frequency[kmin])
        rmax, fmax = float(curve.ratio[kmax]), float(curve.frequency[kmax])
    else:
        rmin = fmin = rmax = fmax = math.nan
    notes: list[str] = []
    exp = expected_response(cfg, rec.command)
    sim = None
    if simulate_test:
        from ..errors import ConvergenceError
        from ..simulate import simulate

        try:
            sim = simulate(cfg, rec.command, flow=flow, **rec.settings.simulate_options())
        except ConvergenceError as exc:
            notes.append(f"simulation not available: {exc}")
    else:
        notes.append("simulation not requested")
    sim_ch: dict[str, np.ndarray] = {}
    if sim is not None:
        st = sim.run.times()
        sim_ch = {n: np.interp(t, st, v) for n, v in sim.run.channels.items()}
    exp_ch = {
        "displacement": np.interp(t, exp.time, exp.displacement),
        "velocity": np.interp(t, exp.time, exp.velocity),
        "acceleration": np.interp(t, exp.time, exp.acceleration),
    }
    responses = []
    for name, unit in (("displacement", "in"), ("velocity", "in/s"), ("acceleration", "in/s^2")):
        meas = rec.run.channels[name][idx] if rec.has(name) else None
        e = exp_ch[name]
        s = sim_ch.get(name)
        pm = _peak(meas, t) if meas is not None else (None, None)
        pe = _peak(e, t)
        ps = _peak(s, t) if s is not None else (None, None)
        responses.append(
            ResponseComparison(
                quantity_name=name,
                unit=unit,
                peak_measured=pm[0],
                time_of_peak_measured=pm[1],
                peak_expected=pe[0],
                time_of_peak_expected=pe[1],
                peak_simulated=ps[0],
                time_of_peak_simulated=ps[1],
                rms_difference_expected=float(np.sqrt(np.mean((meas - e) ** 2)))
                if meas is not None
                else None,
                rms_difference_simulated=float(np.sqrt(np.mean((meas - s) ** 2)))
                if meas is not None and s is not None
                else None,
            )
        )
    disp = responses[0]
    spool = rec.run.channels["spool"][idx] if rec.has("spool") else None
    tail, tail_t, tail_x = _tail(rec, cfg.require("structure.damping_ratio"))
    # verdict against the system file's [evaluation] limits
    lo = cfg.require("evaluation.ratio_fn_min")
    hi = cfg.require("evaluation.ratio_fn_max")
    tol = cfg.require("evaluation.displacement_tolerance")
    ratio_fn = band_ratio(f, u, dt, (1 - BAND) * fn, (1 + BAND) * fn)
    checks = [
        Check(
            name="force/command ratio near f_n",
            value=ratio_fn,
            low=lo,
            high=hi,
            unit="-",
            ok=bool(lo <= ratio_fn <= hi),
            source="[evaluation] ratio_fn_min, ratio_fn_max",
        )
    ]
    near = curve.selected((1 - NEAR_FN) * fn, (1 + NEAR_FN) * fn)
    if np.any(near):
        for name, value in (
            ("smallest 0.1-Hz ratio near f_n", float(np.min(curve.ratio[near]))),
            ("largest 0.1-Hz ratio near f_n", float(np.max(curve.ratio[near]))),
        ):
            checks.append(
                Check(
                    name=name,
                    value=value,
                    low=lo,
                    high=hi,
                    unit="-",
                    ok=bool(lo <= value <= hi),
                    source="[evaluation] ratio_fn_min, ratio_fn_max (Figs. 5.21, 5.24)",
                )
            )
    if disp.peak_measured is not None and disp.peak_expected:
        dev = disp.peak_measured / disp.peak_expected - 1.0
        checks.append(
            Check(
                name="peak displacement against the expected",
                value=dev,
                low=-tol,
                high=tol,
                unit="fraction",
                ok=bool(abs(dev) <= tol),
                source="[evaluation] displacement_tolerance",
            )
        )
    if spool is not None:
        ps = float(np.max(np.abs(spool)))
        checks.append(
            Check(
                name="peak spool opening",
                value=ps,
                high=MAX_SPOOL_OPENING.value,
                unit="fraction",
                ok=bool(ps <= MAX_SPOOL_OPENING.value),
                source=MAX_SPOOL_OPENING.source,
            )
        )
    sim_curve = ratio_curve(sim_ch["force"], u, dt) if "force" in sim_ch else None
    series = EvaluationSeries(
        time=t,
        command=u,
        force=f,
        displacement=rec.run.channels["displacement"][idx] if rec.has("displacement") else None,
        velocity=rec.run.channels["velocity"][idx] if rec.has("velocity") else None,
        spool=spool,
        expected_displacement=exp_ch["displacement"],
        simulated_displacement=sim_ch.get("displacement"),
        simulated_force=sim_ch.get("force"),
        simulated_spool=sim_ch.get("spool"),
        ratio=curve,
        simulated_ratio=sim_curve,
        dt=dt,
        natural_frequency=fn,
        tail_time=tail_t,
        tail_displacement=tail_x,
    )
    return Evaluation(
        test_id=rec.test_id,
        lag_s=rec.alignment.lag,
        correlation=rec.alignment.correlation,
        peak_command=peak_cmd,
        peak_force=float(np.max(np.abs(f))),
        rms_tracking_error=float(np.sqrt(np.mean(err**2))),
        rms_tracking_error_percent=100.0 * float(np.sqrt(np.mean(err**2))) / peak_cmd,
        peak_tracking_error=float(abs(err[k_err])),
        peak_tracking_error_percent=100.0 * float(abs(err[k_err])) / peak_cmd,
        time_of_peak_tracking_error=float(t[k_err]),
        natural_frequency=fn,
        ratio_fn=ratio_fn,
        ratio_low=band_ratio(f, u, dt, *LOW_BAND),
        ratio_low_expected=1.0 - tracking_error(cfg),
        min_ratio=rmin,
        min_ratio_frequency=fmin,
        max_ratio=rmax,
        max_ratio_frequency=fmax,
        phase_fn=phase_in_band(f, u, dt, (1 - BAND) * fn, (1 + BAND) * fn),
        phase_low=phase_in_band(f, u, dt, *LOW_BAND),
        peak_displacement_measured=disp.peak_measured,
        peak_displacement_expected=disp.peak_expected,
        peak_displacement_simulated=disp.peak_simulated,
        responses=tuple(responses),
        ratio_fn_simulated=band_ratio(sim_ch["force"], u, dt, (1 - BAND) * fn, (1 + BAND) * fn)
        if "force" in sim_ch
        else None,
        rms_tracking_error_simulated=float(np.sqrt(np.mean((sim_ch["force"] - u) ** 2)))
        if "force" in sim_ch
        else None,
        peak_spool_measured=float(np.max(np.abs(spool))) if spool is not None else None,
        peak_spool_simulated=float(np.max(np.abs(sim_ch["spool"]))) if "spool" in sim_ch else None,
        saturated_samples=int(np.count_nonzero(np.abs(spool) >= SATURATION))
        if spool is not None
        else None,
        spool_above_limit=bool(np.max(np.abs(spool)) > MAX_SPOOL_OPENING.value)
        if spool is not None
        else None,
        tail=tail,
        checks=tuple(checks),
        verdict="pass" if all(c.ok for c in checks) else "fail",
        notes=tuple(notes),
        series=series,
    )


__all__ = [
    "Check",
    "Evaluation",
    "EvaluationSeries",
    "LOW_BAND",
    "ResponseComparison",
    "SATURATION",
    "Tail",
    "evaluate_test",
]
