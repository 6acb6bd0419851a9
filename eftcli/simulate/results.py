"""Summary of a simulated run: force tracking, Fourier amplitude ratio near the structure's
natural frequency (Figs. 5.13, 5.16, 5.17), peak spool opening, and the simulated response
against the expected one (the structure alone under the exact effective force, Section 6.1.2).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import SystemConfig
from ..data import Trace
from ..force_commands import fourier_amplitude
from ..limits import (
    MAX_END_FORCE,
    MAX_SPOOL_OPENING,
    MAX_STARTUP_GROWTH,
)
from ..results import Result, detail, quantity
from .core import SimulationResult

#: Half-width of the band around f_n used for the Fourier amplitude ratio, fraction of f_n.
BAND = 0.1


def _band_sum_ratio(f, af, ac, f_lo: float, f_hi: float) -> float:
    sel = (f >= f_lo) & (f <= f_hi)
    den = float(np.sum(ac[sel]))
    return float(np.sum(af[sel])) / den if den > 0 else float("nan")


def _binned_ratio(f, af, ac, width: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    edges = np.arange(0.0, f[-1] + width, width)
    idx = np.digitize(f, edges) - 1
    num = np.bincount(idx, af, edges.size)
    den = np.bincount(idx, ac, edges.size)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(den > 0, num / den, np.nan)
    return edges + 0.5 * width, ratio, den


def band_ratio(
    force: np.ndarray, command: np.ndarray, dt: float, f_lo: float, f_hi: float
) -> float:
    """Ratio of the summed Fourier amplitudes of force and command over [f_lo, f_hi] Hz."""
    f, af = fourier_amplitude(force, dt, smooth_length=True)
    _, ac = fourier_amplitude(command, dt, smooth_length=True)
    return _band_sum_ratio(f, af, ac, f_lo, f_hi)


def smoothed_ratio(
    force: np.ndarray, command: np.ndarray, dt: float, width: float = 0.1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Force/command Fourier amplitude ratio over ``width`` Hz bins.

    Returns
    -------
    (centres, ratio, command_content) : arrays
        Bin centres (Hz), ratio of summed amplitudes (-), summed command amplitude (units*s).
    """
    f, af = fourier_amplitude(force, dt, smooth_length=True)
    _, ac = fourier_amplitude(command, dt, smooth_length=True)
    return _binned_ratio(f, af, ac, width)


@dataclass(frozen=True)
class ExpectedComparison(Result):
    """Simulated structural response against the expected one (Section 6.1.2)."""

    peak_displacement_expected: float = quantity("in", "Section 6.1.2", "peak |x| expected")
    peak_displacement_simulated: float = quantity("in", "", "peak |x| simulated")
    peak_velocity_expected: float = quantity("in/s", "Section 6.1.2", "peak |x'| expected")
    peak_velocity_simulated: float = quantity("in/s", "", "peak |x'| simulated")
    rms_displacement_error: float = quantity("in", "", "RMS of simulated - expected x")


@dataclass(frozen=True)
class SimulationSummary(Result):
    """The summary of ``eft simulate`` (and the rehearsal step of the campaign file).

    ``command_start``/``command_end`` beyond :data:`eftcli.limits.MAX_END_FORCE` are a step
    (at the start the actuator must follow it at once; at the end it is left when the signal
    generator returns to 0 V), described by ``step_warning``.  ``expected`` is ``None`` when
    the expected response was not computed (``expected_note`` says why); its values are
    written beside the others (``peak_displacement_expected``...).  ``startup_growth`` above
    1: the uncompensated loop is unstable during the DSP start-up (0 without a start-up).
    ``run`` (in memory only) holds the simulated channels of a rehearsal read back from the
    campaign file (its table), for the figure.
    """

    rms_tracking_error: float = quantity("kip", "Section 6.3", "RMS of force - command")
    peak_tracking_error: float = quantity("kip", "Section 6.3", "peak |force - command|")
    peak_command: float = quantity("kip", "", "peak |command|")
    peak_force: float = quantity("kip", "", "peak |force|")
    natural_frequency: float = quantity("Hz", "Eq. 3.38", "f_n of the structure (initial k)")
    fourier_ratio_fn: float = quantity(
        "-", "Figs. 5.13, 5.17", "force/command Fourier amplitude ratio over f_n +- 10%"
    )
    fourier_ratio_low: float = quantity(
        "-", "Eq. 5.4", "the same over 0.2-0.6 Hz (low-frequency tracking)"
    )
    min_ratio: float = quantity(
        "-", "Fig. 5.17", "smallest 0.1-Hz-bin ratio over 0.3-10 Hz where the command has content"
    )
    min_ratio_frequency: float = quantity("Hz", "", "where min_ratio is")
    peak_spool: float = quantity("fraction", "Appendix 3", "peak |x_v|")
    saturated: int = quantity("samples", "Section 6.4", "DSP samples beyond the flow table")
    command_start: float = quantity("kip", "", "the command's first sample")
    command_end: float = quantity("kip", "", "the command's last sample")
    step_warning: str = quantity("", "", "a step at the ends or a jump inside (empty: none)")
    expected: ExpectedComparison | None = quantity("", "Section 6.1.2", "against the expected")
    expected_note: str = quantity("", "", "why the expected response is absent")
    startup: float = quantity(
        "s", "Appendix 6", "DSP start-up before the command (no compensation)", default=0.0
    )
    startup_growth: float = quantity(
        "-",
        "Appendix 6",
        "peak |force| in the start-up's last second over the initial disturbance",
        default=0.0,
    )
    run: Any = detail("the simulated channels (eftcli.data.Run), from the campaign file's table")

    def to_dict(self) -> dict:
        """JSON-ready summary (units in :data:`SUMMARY_UNITS`): the values of ``expected``
        beside the others."""
        d = super().to_dict()
        d.pop("expected")
        if self.expected is not None:
            d.update(self.expected.to_dict())
        return d

    @classmethod
    def from_dict(cls, data: Any, tables: Any = None) -> SimulationSummary:
        """The summary from :meth:`to_dict` (or a rehearsal step of the campaign file, whose
        one table holds the channels: ``run``)."""
        names = [f.name for f in dataclasses.fields(ExpectedComparison)]
        values = dict(data)
        if all(values.get(n) is not None for n in names):
            values["expected"] = {n: values[n] for n in names}
        return super().from_dict(values, tables)

    @classmethod
    def _details(cls, tables: Any) -> dict[str, Any]:
        from ..data import Provenance, Run

        # The rehearsal step records one table: the channels of the simulated run.
        found = [t for t in tables.values() if "time" in t and "force" in t and "command" in t]
        if len(found) != 1:
            return {}
        t = found[0]
        time = np.asarray(t["time"], dtype=float)
        if time.size < 2:
            return {}
        channels = {k: np.asarray(v, dtype=float) for k, v in t.items() if k != "time"}
        run = Run(
            channels, float(time[1] - time[0]), {}, Provenance("campaign file"), float(time[0])
        )
        return {"run": run}


#: Units of the summary's values as written (those of ``expected`` beside the others).
SUMMARY_UNITS = {
    k: u for k, u in {**SimulationSummary.units(), **ExpectedComparison.units()}.items() if u
}


@dataclass(frozen=True)
class ExpectedReference:
    """The expected response of a command reduced to what :func:`expected_comparison` reads
    (computed once per command, shared by every run of a rehearsal).

    Attributes
    ----------
    time : numpy.ndarray
        Times of the command's samples, s (0 at the command's start).
    displacement : numpy.ndarray
        Expected displacement, in.
    peak_displacement, peak_velocity : float
        in, in/s.
    """

    time: np.ndarray
    displacement: np.ndarray
    peak_displacement: float
    peak_velocity: float


def expected_reference(cfg, command: Trace) -> ExpectedReference:
    """The structure alone under ``command`` (:func:`eftcli.response.expected_response`,
    Section 6.1.2), kept as the displacement and the two peaks."""
    from ..response import expected_response

    exp = expected_response(cfg, command)
    return ExpectedReference(
        exp.time,
        exp.displacement.copy(),  # a copy: the other four histories are freed
        float(np.max(np.abs(exp.displacement))),
        float(np.max(np.abs(exp.velocity))),
    )


def expected_comparison(
    cfg, result: SimulationResult, command: Trace, reference: ExpectedReference | None = None
) -> ExpectedComparison:
    """Expected response of the structure alone under ``command`` (eftcli.response) against
    the simulated displacement and velocity (Section 6.1.2); ``reference`` when it was
    computed already (:func:`expected_reference`)."""
    exp = reference if reference is not None else expected_reference(cfg, command)
    run = result.run
    t = run.times() - result.settings.startup  # the command starts after the DSP start-up
    xd = np.interp(t, exp.time, exp.displacement, left=0.0)
    sim_x = run.channels["displacement"]
    xd -= sim_x
    return ExpectedComparison(
        peak_displacement_expected=exp.peak_displacement,
        peak_displacement_simulated=float(np.max(np.abs(sim_x))),
        peak_velocity_expected=exp.peak_velocity,
        peak_velocity_simulated=float(np.max(np.abs(run.channels["velocity"]))),
        rms_displacement_error=float(np.sqrt(np.mean(xd**2))),
    )


def summarize(
    cfg,
    result: SimulationResult,
    command: Trace,
    *,
    expected: bool = True,
    reference: ExpectedReference | None = None,
    step_warning: str | None = None,
) -> SimulationSummary:
    """Summarize a force-controlled simulation (see :class:`SimulationSummary`).

    Parameters
    ----------
    cfg : SystemConfig
    result : SimulationResult
    command : Trace
        The command as given (kip), for the expected response.
    expected : bool
        Compute the expected response (needs :mod:`eftcli.response`).
    reference : ExpectedReference or None
        The expected response computed already (:func:`expected_reference`; a rehearsal of
        several levels computes it once); default: computed here when ``expected``.
    step_warning : str or None
        :func:`command_steps` of ``command`` when known already; default: computed here.
    """
    ch = result.run.channels
    dt = result.run.dt
    force, cmd = ch["force"], ch["command"]
    fn = cfg.natural_frequency_hz()
    # one spectrum of each, shared by the binned ratio and the two band ratios
    f, af = fourier_amplitude(force, dt, smooth_length=True)
    _, ac = fourier_amplitude(cmd, dt, smooth_length=True)
    centres, ratio, content = _binned_ratio(f, af, ac, 0.1)
    # only bins where the command has content (10% of its largest bin)
    sel = (
        (centres >= 0.3) & (centres <= 10.0) & np.isfinite(ratio) & (content >= 0.1 * content.max())
    )
    if np.any(sel):
        k = np.flatnonzero(sel)[int(np.nanargmin(ratio[sel]))]
        min_ratio, min_f = float(ratio[k]), float(centres[k])
    else:
        min_ratio, min_f = float("nan"), float("nan")
    ratio_fn = _band_sum_ratio(f, af, ac, (1 - BAND) * fn, (1 + BAND) * fn)
    ratio_low = _band_sum_ratio(f, af, ac, 0.2, 0.6)
    del f, af, ac, centres, ratio, content
    exp, note = None, ""
    if expected:
        try:
            exp = expected_comparison(cfg, result, command, reference)
        except ImportError:
            note = "expected response unavailable: eftcli.response is not installed"
    else:
        note = "expected response not requested"
    err = force - cmd
    peak_err = float(max(err.max(), -err.min()))
    rms_err = float(np.sqrt(np.mean(np.square(err, out=err))))
    return SimulationSummary(
        rms_tracking_error=rms_err,
        peak_tracking_error=peak_err,
        peak_command=float(np.max(np.abs(cmd))),
        peak_force=float(np.max(np.abs(force))),
        natural_frequency=fn,
        fourier_ratio_fn=ratio_fn,
        fourier_ratio_low=ratio_low,
        min_ratio=min_ratio,
        min_ratio_frequency=min_f,
        peak_spool=float(np.max(np.abs(ch["spool"]))),
        saturated=result.saturated,
        command_start=float(command.samples[0]),
        command_end=float(command.samples[-1]),
        step_warning=command_steps(command) if step_warning is None else step_warning,
        expected=exp,
        expected_note=note,
        startup=result.settings.startup,
        startup_growth=startup_growth(result),
    )


def startup_growth(result: SimulationResult) -> float:
    """Peak |force| in the last second of a rehearsed DSP start-up over the disturbance it
    began from (:attr:`SimulationSettings.initial_force`), -; 0 without a start-up."""
    st = result.settings
    if st.startup <= 0 or st.initial_force == 0:
        return 0.0
    t = result.run.times()
    last = (t >= st.startup - 1.0) & (t < st.startup)
    if not last.any():
        return 0.0
    return float(np.max(np.abs(result.run.channels["force"][last]))) / abs(st.initial_force)


def command_steps(command: Trace) -> str:
    """Describe the steps of a force command: at its ends, or jumps anywhere inside it.

    Returns
    -------
    str
        Empty when ``|first|`` and ``|last|`` are at most
        :data:`eftcli.limits.MAX_END_FORCE` (kip) and no sample-to-sample change is faster
        than a command within the compensation band can be
        (:func:`eftcli.force_commands.command_rates`); else one line naming the file and
        the offending value(s) or time.
    """
    from ..force_commands import command_rates

    s = command.samples
    src = command.provenance.source
    parts = [
        f"{where} at {v:.6g} kip"
        for where, v in (("starts", float(s[0])), ("ends", float(s[-1])))
        if abs(v) > MAX_END_FORCE.value
    ]
    out = []
    if parts:
        out.append(
            f"{src}: the command {' and '.join(parts)}, not at zero "
            f"(limit {MAX_END_FORCE.value:g} kip): a force step (from rest at the start, back to "
            "0 V when the signal generator stops at the end) that excites the servovalve mode "
            "and slams the structure"
        )
    jump = command_rates(command).jump_warning(src)
    if jump:
        out.append(jump)
    return "; ".join(out)


@dataclass(frozen=True)
class Rehearsal:
    """One or more simulations of a command (e.g. several compensation levels) and their summaries.

    Attributes
    ----------
    labels : tuple of str
        ``"run"`` for a single run, ``"level_<level>"`` for a sweep of levels.
    results : tuple of SimulationResult
    summaries : tuple of SimulationSummary
    """

    labels: tuple[str, ...]
    results: tuple[SimulationResult, ...]
    summaries: tuple[SimulationSummary, ...]


def rehearse(
    cfg,
    command: Trace,
    *,
    levels: tuple[float, ...] = (1.0,),
    expected: bool = True,
    workers: int | None = None,
    allow_step: bool = False,
    **options,
) -> Rehearsal:
    """Simulate ``command`` (at each compensation level, in parallel processes) and summarize.

    Parameters
    ----------
    cfg : SystemConfig
    command : Trace
        Force command, kip.
    levels : tuple of float
        Compensation levels, fraction; more than one runs :func:`simulate_many`.
    expected : bool
        Compare with the expected response (:mod:`eftcli.response`).
    workers : int or None
        Processes for a sweep.
    allow_step : bool
        Rehearse a command that does not start or end at zero (:func:`command_steps`);
        refused otherwise, as a lab would refuse to play it.  The summary's
        ``step_warning`` says so either way.
    **options
        Keyword arguments of :func:`eftcli.simulate.simulate`.
    """
    from ..errors import OptionError
    from .core import simulate, simulate_many

    warning = command_steps(command)
    if warning and not allow_step:
        raise OptionError(f"{warning}; taper it to zero, or rehearse it anyway with --allow-step")
    if not levels:
        levels = (1.0,)
    labels = [f"level_{lv:g}" for lv in levels]
    if len(set(labels)) != len(labels):
        # found in acceptance: --level 0.9,0.90 ended in an HDF5 traceback
        raise OptionError(f"compensation levels (--level) repeat: {', '.join(labels)}")
    if options.get("compensation", "none") == "none" and tuple(levels) != (1.0,):
        raise OptionError(
            f"compensation levels {', '.join(f'{lv:g}' for lv in levels)} (--level) need "
            "a compensation (--compensation linear or nonlinear)"
        )
    # the expected response depends on the command and the structure only: once, before the
    # runs (its histories are freed before the simulated channels are allocated)
    reference = None
    if expected:
        try:
            reference = expected_reference(cfg, command)
        except ImportError:
            reference = None
    if len(levels) == 1:
        results = [simulate(cfg, command, level=levels[0], **options)]
        labels = ["run"]
    else:
        results = simulate_many(
            cfg, command, [{"level": lv} for lv in levels], workers=workers, **options
        )
    summaries = [
        summarize(cfg, r, command, expected=expected, reference=reference, step_warning=warning)
        for r in results
    ]
    return Rehearsal(tuple(labels), tuple(results), tuple(summaries))


def rehearsal_warnings(cfg: SystemConfig, summary: dict, *, linear_flow: bool) -> list[str]:
    """What a lab must read before running a rehearsed command on the real system.

    Parameters
    ----------
    cfg : SystemConfig
        The system file (``actuator.stroke`` is used when given).
    summary : dict
        :meth:`SimulationSummary.to_dict` of the rehearsal.
    linear_flow : bool
        True when the plant and compensator used Q = K_v x_v (no flow table).

    Returns
    -------
    list of str
        One message per concern: linear flow model; peak spool above the 60 % of
        Appendix 3; displacement beyond half the stroke; peak tracking error above 10 %
        of the peak command.
    """
    out = []
    growth = summary.get("startup_growth") or 0.0
    if growth > MAX_STARTUP_GROWTH.value:
        out.append(
            f"the force grows {growth:.3g} times over the {summary.get('startup', 0):g} s DSP "
            "start-up (no compensation, Appendix 6): the uncompensated loop is unstable at this "
            "P gain (eft design gain, eft check)"
        )
    if linear_flow:
        out.append(
            "no --flow: the plant and the compensator used the linear Q = K_v x_v (Eq. 3.45); "
            "spool demand at large openings is understated - give the identified flow table"
        )
    spool = summary.get("peak_spool")
    if spool is not None and spool > MAX_SPOOL_OPENING.value:
        out.append(f"peak spool opening {spool:.2f} exceeds the 60% limit of Appendix 3")
    interlock = cfg.optional("limits.displacement_interlock")
    what = (
        f"the {interlock:g} in displacement interlock ([limits])"
        if cfg.given("limits.displacement_interlock") is not None
        else f"half the {cfg.optional('actuator.stroke') or 0:g} in stroke"
    )
    for key in ("peak_displacement_simulated", "peak_displacement_expected"):
        x = summary.get(key)
        if interlock is not None and x is not None and x > interlock:
            out.append(f"{key.replace('_', ' ')} {x:.3g} in exceeds {what}")
    err, peak = summary.get("peak_tracking_error"), summary.get("peak_command")
    if err is not None and peak and err > 0.1 * peak:
        out.append(
            f"peak force-tracking error {err:.3g} kip is {100 * err / peak:.0f}% of the peak command"
        )
    return out
