"""Run the test-system model: :func:`simulate` (one run) and :func:`simulate_many` (a
parameter sweep in parallel processes).

The compiled kernel (:mod:`eftcli.simulate.kernel`) is imported inside the functions, so
importing this module stays light.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..data import Provenance, Run, Trace
from ..errors import ConvergenceError, OptionError
from .dsp import DspParams
from .model import PlantParams, fastest_rate

#: Channels of a simulation result and their units (``time`` is derived from dt).
CHANNEL_UNITS = {
    "command": "kip",
    "force": "kip",
    "displacement": "in",
    "velocity": "in/s",
    "acceleration": "in/s^2",
    "spool": "fraction",
    "load_pressure": "ksi",
    "compensation": "V",
    "valve_command": "V",
}
_COLUMNS = (
    "command",
    "force",
    "displacement",
    "velocity",
    "acceleration",
    "spool",
    "load_pressure",
    "compensation",
    "valve_command",
)

#: RK4 step criterion: |lambda_max| h at most this (well inside the stability limit 2.78).
STEP_CRITERION = 0.25
#: Above this |lambda_max| h the explicit RK4 step is unstable: refused.
STABILITY_LIMIT = 2.5
#: Largest change of the force history on halving the step, fraction of its peak.
CONVERGENCE_TOLERANCE = 1e-3


@dataclass(frozen=True)
class SensorNoise:
    """RMS of white sensor noise, in the units of each sensor (0 = none).

    Noise is added to the recorded channels and to the DSP's samples (force, velocity,
    spool); the analog force feedback of the controller sees the clean signal.

    Attributes
    ----------
    force : float
        Load cell, kip.
    displacement : float
        Displacement LVDT, in.
    velocity : float
        Velocity transducer, in/s.
    spool : float
        Spool LVDT, fraction of full opening.
    offsets : tuple of float
        Constant offsets of the DSP's force (kip), velocity (in/s) and spool (fraction)
        inputs (Section 6.4: the spool signal "always contained offsets"); the DSP's start-up
        averages and removes them (Appendix 6).  Default none.
    """

    force: float = 0.0
    displacement: float = 0.0
    velocity: float = 0.0
    spool: float = 0.0
    offsets: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("force", "displacement", "velocity", "spool"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise OptionError(f"{name} noise must be non-negative and finite, got {v!r}")
        if len(self.offsets) != 3 or not all(math.isfinite(v) for v in self.offsets):
            raise OptionError(f"offsets must be three finite values, got {self.offsets!r}")

    def to_dict(self) -> dict[str, float]:
        """RMS values (kip, in, in/s, fraction) and the DSP input offsets."""
        return {
            "force_kip": self.force,
            "displacement_in": self.displacement,
            "velocity_in_per_s": self.velocity,
            "spool_fraction": self.spool,
            "offsets_force_velocity_spool": list(self.offsets),
        }


@dataclass(frozen=True)
class SimulationSettings:
    """How a simulation was run (all reported in its output).

    Attributes
    ----------
    compensation : str
        ``"none"``, ``"linear"`` or ``"nonlinear"``.
    level : float
        Compensation level, fraction.
    delay : float
        Servovalve delay the compensator assumed, s (0 without compensation).
    valve_model : str
        Valve model of the plant.
    control : str
        Control mode.
    step : float
        Integration step h, s.
    substeps : int
        Steps per DSP sample period.
    sample_period : float
        DSP sample period T, s.
    output_dt : float
        Time step of the recorded channels, s.
    seed : int
        Seed of the sensor noise.
    noise : SensorNoise
        Sensor noise RMS.
    compensator_flow : str
        Source of the compensator's flow curve.
    plant_flow : str
        Source of the plant's flow curve.
    command_gain : float
        Factor on the command passed to the controller (Appendix 6's ``cmd*1.02``), -.
    startup : float
        DSP start-up before the command (offset averaging, zero output; Appendix 6), s.
    initial_force : float
        Initial actuator force (the start-up's disturbance), kip.
    """

    compensation: str
    level: float
    delay: float
    valve_model: str
    control: str
    step: float
    substeps: int
    sample_period: float
    output_dt: float
    seed: int
    noise: SensorNoise
    compensator_flow: str
    plant_flow: str
    command_gain: float = 1.0
    startup: float = 0.0
    initial_force: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready settings (s, fraction)."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "noise"}
        d["noise"] = self.noise.to_dict()
        return d


@dataclass(frozen=True)
class ConvergenceCheck:
    """The step-halving check: the force history at h and at h/2.

    Attributes
    ----------
    step : float
        h, s.
    max_change : float
        Largest |F_h - F_h/2| over the run, kip.
    peak_force : float
        Peak |F|, kip.
    relative_change : float
        max_change / peak_force, fraction.
    """

    step: float
    max_change: float
    peak_force: float
    relative_change: float

    def to_dict(self) -> dict[str, float]:
        """JSON-ready values (s, kip, fraction)."""
        return {
            "step_s": self.step,
            "max_change_kip": self.max_change,
            "peak_force_kip": self.peak_force,
            "relative_change": self.relative_change,
        }


@dataclass(frozen=True)
class SimulationResult:
    """A simulated run.

    Attributes
    ----------
    run : eftcli.data.Run
        Channels of :data:`CHANNEL_UNITS` on one time base.
    settings : SimulationSettings
    plant : PlantParams
    dsp : DspParams
    saturated : int
        DSP samples whose required flow lay beyond the compensator's flow table.
    convergence : ConvergenceCheck or None
        The step-halving check, when requested (``check_step=True``); ``None`` otherwise.
    """

    run: Run
    settings: SimulationSettings
    plant: PlantParams
    dsp: DspParams
    saturated: int
    convergence: ConvergenceCheck | None = field(default=None)

    def trace(self, name: str) -> Trace:
        """One channel as a Trace."""
        return self.run.trace(name)


def startup_disturbance(cfg) -> float:
    """The force disturbance a rehearsed start-up begins from, kip:
    :data:`eftcli.limits.STARTUP_DISTURBANCE` or ten times the structure's Coulomb friction
    (``structure.friction``), whichever is larger (friction holds smaller oscillations)."""
    from ..limits import STARTUP_DISTURBANCE

    friction = cfg.optional("structure.friction") or 0.0
    return max(STARTUP_DISTURBANCE.value, 10.0 * friction)


def _command_trace(command: Trace, control: str) -> tuple[np.ndarray, float]:
    # a writable copy: the compiled kernel is specialised (and cached) for writable arrays only
    samples = np.array(command.samples, dtype=float)
    if samples.size < 2:
        raise OptionError(f"{command.provenance.source}: the command needs at least 2 samples")
    if not np.all(np.isfinite(samples)):
        raise OptionError(f"{command.provenance.source}: the command has non-finite samples")
    return samples, float(command.dt)


def _substeps(period: float, step: float | None, rate: float) -> int:
    if step is None:
        return max(1, math.ceil(period * rate / STEP_CRITERION))
    if not (math.isfinite(step) and step > 0):
        raise OptionError(f"step must be positive, got {step!r} s")
    n = period / step
    if abs(n - round(n)) > 1e-6 * n or round(n) < 1:
        raise OptionError(
            f"step {step:g} s must divide the DSP sample period {period:g} s "
            "([compensation] sample_period)"
        )
    n = round(n)
    if rate * period / n > STABILITY_LIMIT:
        raise ConvergenceError(
            f"step {step:g} s is too large for the fastest mode of the model "
            f"({rate:.4g} 1/s: |lambda| h = {rate * step:.3g} > {STABILITY_LIMIT}); "
            f"use at most {STABILITY_LIMIT / rate:.3g} s"
        )
    return n


def simulate(
    cfg,
    command: Trace,
    *,
    flow=None,
    compensation: str = "none",
    level: float = 1.0,
    delay: float | None = None,
    compensator_flow=None,
    valve_model: str = "second-order",
    control: str = "force",
    load: str = "structure",
    p_gain: float | None = None,
    d_gain: float | None = None,
    step: float | None = None,
    output_dt: float | None = None,
    noise: SensorNoise | None = None,
    seed: int = 0,
    initial_displacement: float = 0.0,
    check_step: bool = False,
    command_gain: float = 1.0,
    startup: float = 0.0,
    initial_force: float = 0.0,
    compensator_config=None,
) -> SimulationResult:
    """Simulate the test system under a command (Chapter 3 model, Section 6.4 compensation).

    Parameters
    ----------
    cfg : eftcli.config.SystemConfig
        The system file.
    command : eftcli.data.Trace
        Force command u, kip (force control); displacement command, in (displacement
        control); valve command, V (``control="valve"``).  Interpolated linearly.
    flow : eftcli.flowtable.FlowCurve or None
        The plant's no-load flow curve (Eq. 3.24); ``None``: linear K_v x_v.
    compensation : {"none", "linear", "nonlinear"}
        Velocity feedback compensation computed as the DSP does (Section 6.4).
    level : float
        Compensation level, fraction (e.g. 0.93, Section 8.5.2).
    delay : float or None
        Servovalve delay the compensator assumes, s (3/5/7 ms of Fig. 6.40); default the
        system file's ``servovalve.delay``.
    compensator_flow : FlowCurve or None
        The compensator's flow curve (over/under compensation, Fig. 5.21); default ``flow``.
    valve_model : {"second-order", "first-order", "gain"}
        Plant valve model (Eq. 3.7, Eq. 3.7 with tau = 0, Eq. 3.47).
    control : {"force", "displacement", "valve", "free"}
        Control mode (see :class:`~eftcli.simulate.model.PlantParams`).
    load : {"structure", "air", "blocked"}
        What the actuator drives.
    p_gain, d_gain : float or None
        Override the controller gains G_p (-) and G_d (s).
    step : float or None
        Integration step, s (must divide the DSP sample period); default from the fastest
        mode of the linearized model (|lambda| h <= 0.25).
    output_dt : float or None
        Time step of the recorded channels, s (a multiple of the step); default the
        command's dt when it is one, else the DSP sample period.
    noise : SensorNoise or None
        Sensor noise (default none).
    seed : int
        Seed of the noise generator.
    initial_displacement : float
        Initial displacement of the structure, in (free vibration).
    check_step : bool
        Also run at half the step and require the force histories to agree within 0.1% of
        the peak force.
    command_gain : float
        Factor the DSP applies to the force command it passes on to the controller, -
        (``dac_1 = spool*Kfix + cmd*1.02`` in Appendix 6: 1.02 offsets small constant
        leakages, Section 7.1.1).  The recorded ``command`` channel stays the command as
        given, so the tracking error is measured against the intended force.  Force
        control only; default 1 (the command passed unchanged).
    startup : float
        DSP start-up before the command, s (Appendix 6: 10 s, ``ii > 10/DT``; Section 6.4):
        the command is played after it (the recorded channels include it, with the command
        at 0), and for as many DSP samples the compensator only averages its inputs and
        outputs 0 V, then removes those averages (the offsets).  Force control only; must be
        a whole number of command steps.
    initial_force : float
        Initial actuator force A P_L, kip: a disturbance for the start-up loop to let decay
        (stable) or grow (unstable); e.g. :func:`startup_disturbance`.
    compensator_config : SystemConfig or None
        The system file the DSP's constants come from (area, gains, P_s, delay, alpha),
        when the plant differs from what the compensator assumes (``eft check --robust``
        corners); default ``cfg``.

    Raises
    ------
    ConvergenceError
        For a step beyond the RK4 stability limit, a run that diverges numerically, or a
        failed step-halving check.
    OptionError, MissingKeyError
        For bad options or a system file lacking a key the chosen model needs.
    """
    from . import kernel

    plant = PlantParams.from_config(
        cfg, flow, valve_model=valve_model, control=control, load=load, p_gain=p_gain, d_gain=d_gain
    )
    if compensation != "none" and control != "force":
        raise OptionError("velocity feedback compensation needs force control")
    comp_curve = compensator_flow if compensator_flow is not None else flow
    dsp_cfg = cfg if compensator_config is None else compensator_config
    dsp = DspParams.from_config(dsp_cfg, comp_curve, compensation, level=level, delay=delay)
    if compensation != "none" and p_gain is not None:
        dsp = replace(dsp, p_gain=float(p_gain))
    noise = noise or SensorNoise()
    period = dsp.sample_period
    samples, cmd_dt = _command_trace(command, control)
    pad = 0
    if startup:
        if control != "force":
            raise OptionError("a DSP start-up (--startup) applies to force control only")
        pad = int(round(startup / cmd_dt))
        if not (math.isfinite(startup) and startup > 0) or abs(pad * cmd_dt - startup) > 1e-9:
            raise OptionError(
                f"start-up (--startup) must be a positive multiple of the command step "
                f"{cmd_dt:g} s, got {startup!r} s"
            )
        if abs(period * round(startup / period) - startup) > 1e-9:
            raise OptionError(
                f"start-up {startup:g} s must be a whole number of DSP periods {period:g} s"
            )
        samples = np.concatenate([np.zeros(pad), samples])
        if compensation != "none":
            dsp = replace(dsp, startup_samples=int(round(startup / period)))
    if not (math.isfinite(command_gain) and command_gain > 0):
        raise OptionError(
            f"command gain (--command-gain) must be a positive factor, got {command_gain!r}"
        )
    if command_gain != 1.0:
        if control != "force":
            raise OptionError("a command gain (--command-gain) applies to force control only")
        samples = samples * float(command_gain)
    rate = fastest_rate(plant)
    nsub = _substeps(period, step, rate)
    h = period / nsub
    duration = (samples.size - 1) * cmd_dt
    nper = int(round(duration / period))
    if output_dt is None:
        m = cmd_dt / h
        out_every = int(round(m)) if abs(m - round(m)) < 1e-6 * m else nsub
    else:
        m = output_dt / h
        if not (math.isfinite(m) and m >= 1 and abs(m - round(m)) < 1e-6 * m):
            raise OptionError(
                f"output time step {output_dt!r} s must be a multiple of the step {h:g} s"
            )
        out_every = int(round(m))
    rng = np.random.default_rng(seed)
    # the DSP's input noise: one row per sample, or one row for all (offsets only, or no
    # noise at all; with any sensor noise the draws are made as always, so that a seed gives
    # the same channel noise whatever else is noisy)
    f0, v0, s0 = noise.offsets
    rms = (noise.force, noise.displacement, noise.velocity, noise.spool)
    noisy = compensation != "none" and any(v > 0 for v in rms)
    dsp_noise = np.array([[f0, v0, s0]], dtype=float)
    if noisy:
        dsp_noise = np.empty((nper + 1, 3))
        dsp_noise[:, 0] = f0 + noise.force * rng.standard_normal(nper + 1)
        dsp_noise[:, 1] = v0 + noise.velocity * rng.standard_normal(nper + 1)
        dsp_noise[:, 2] = s0 + noise.spool * rng.standard_normal(nper + 1)
    elif compensation == "none":
        dsp_noise[:] = 0.0
    y0 = np.zeros(5)
    y0[0] = float(initial_displacement)
    if initial_force:
        if not math.isfinite(initial_force) or control != "force":
            raise OptionError("an initial force disturbance needs force control and a finite value")
        y0[2] = float(initial_force) / plant.area
    prm = plant.packed()
    fs, fq = np.array(plant.flow_spool), np.array(plant.flow_flow)
    dpk = dsp.packed()
    cfs, cfq = dsp.curve()

    def run_at(nsub_: int, every: int) -> tuple[np.ndarray, int]:
        n_out = (nper * nsub_) // every + 1
        out = np.empty((len(_COLUMNS), n_out))
        status, nsat, got = kernel.simulate_kernel(
            prm,
            fs,
            fq,
            dpk,
            cfs,
            cfq,
            samples,
            cmd_dt,
            period,
            nsub_,
            nper,
            every,
            y0.copy(),
            dsp_noise,
            out,
            None if control == "force" else np.zeros(1),
        )
        if status != kernel.OK:
            what = "non-finite values" if status == kernel.NOT_FINITE else "a runaway response"
            raise ConvergenceError(
                f"the simulation diverged ({what}) with step {period / nsub_:g} s; "
                "give a smaller --step"
            )
        out.setflags(write=False)  # its rows become the run's channels (Run.adopt)
        return out[:, :got], int(nsat)

    out, nsat = run_at(nsub, out_every)
    check = None
    if check_step:
        fine, _ = run_at(2 * nsub, 2 * out_every)
        n = min(fine.shape[1], out.shape[1])
        change = float(np.max(np.abs(fine[1, :n] - out[1, :n])))
        del fine
        peak = float(np.max(np.abs(out[1])))
        rel = change / peak if peak > 0 else 0.0
        check = ConvergenceCheck(h, change, peak, rel)
        if rel > CONVERGENCE_TOLERANCE:
            raise ConvergenceError(
                f"step {h:g} s is not converged: halving it changes the force by "
                f"{100 * rel:.3g}% of its peak (limit {100 * CONVERGENCE_TOLERANCE:g}%); "
                "give a smaller --step"
            )
    # each channel a row of the kernel's output, handed to the Run without a copy
    channels = dict(zip(_COLUMNS, out, strict=True))
    if command_gain != 1.0:
        # the command as given (the controller received command_gain times it)
        command_row = out[0].copy()
        command_row /= float(command_gain)
        channels["command"] = command_row
    sensors = (
        ("force", noise.force),
        ("displacement", noise.displacement),
        ("velocity", noise.velocity),
        ("spool", noise.spool),
    )
    for name, rms in sensors:
        if rms > 0:
            channels[name] = channels[name] + rms * rng.standard_normal(channels[name].size)
    units = dict(CHANNEL_UNITS)
    units["command"] = {"force": "kip", "displacement": "in", "valve": "V", "free": "kip"}[control]
    src = command.provenance.source
    run = Run.adopt(
        channels,
        h * out_every,
        units,
        Provenance(
            f"eft simulate ({src})",
            description=f"{compensation} compensation",
            history=command.provenance.history + ("simulated",),
        ),
    )
    settings = SimulationSettings(
        compensation=compensation,
        level=float(level) if compensation != "none" else 0.0,
        delay=(
            float(delay)
            if delay is not None
            else dsp_cfg.require("servovalve.delay", "compensation")
        )
        if compensation != "none"
        else 0.0,
        valve_model=plant.valve_model,
        control=control,
        step=h,
        substeps=nsub,
        sample_period=period,
        output_dt=h * out_every,
        seed=int(seed),
        noise=noise,
        compensator_flow=(comp_curve.provenance.source if comp_curve is not None else "linear K_v")
        if compensation != "none"
        else "none",
        plant_flow=flow.provenance.source if flow is not None else "linear K_v",
        command_gain=float(command_gain),
        startup=pad * cmd_dt,
        initial_force=float(initial_force),
    )
    return SimulationResult(run, settings, plant, dsp, nsat, check)


def _run_one(args: tuple[Any, Trace, dict[str, Any]]) -> SimulationResult:
    cfg, command, kwargs = args
    return simulate(cfg, command, **kwargs)


#: Integration steps (all runs together) below which :func:`simulate_many` runs the variants
#: one after the other in this process: starting the worker processes and sending their
#: results back costs about as much as this many steps (``benchmarks/bench_simulate.py``).
PARALLEL_MIN_STEPS = 2_000_000


def integration_steps(cfg, command: Trace, **options: Any) -> int:
    """The RK4 steps :func:`simulate` takes for ``command`` with ``options`` (an estimate
    of its cost: the step-halving check and the DSP start-up included)."""
    plant = PlantParams.from_config(
        cfg,
        options.get("flow"),
        valve_model=options.get("valve_model", "second-order"),
        control=options.get("control", "force"),
        load=options.get("load", "structure"),
        p_gain=options.get("p_gain"),
        d_gain=options.get("d_gain"),
    )
    period = cfg.require("compensation.sample_period", "simulation")
    nsub = _substeps(period, options.get("step"), fastest_rate(plant))
    duration = command.duration + (options.get("startup") or 0.0)
    steps = round(duration / period) * nsub
    return 3 * steps if options.get("check_step") else steps


def _load_kernel() -> None:
    """Load the compiled kernel in this process (from numba's cache) before worker processes
    are forked, so that each inherits it instead of loading numba and the kernel again."""
    from .kernel import simulate_kernel

    if not simulate_kernel.signatures:
        from .warmup import warm_up_simulator

        warm_up_simulator()


def simulate_many(
    cfg,
    command: Trace,
    variants: Sequence[Mapping[str, Any]],
    *,
    workers: int | None = None,
    **common: Any,
) -> list[SimulationResult]:
    """Run several simulations that differ in a few options, in parallel processes when
    that is faster.

    Parameters
    ----------
    cfg : SystemConfig
    command : Trace
    variants : sequence of mappings
        Keyword arguments of :func:`simulate` for each run, e.g.
        ``[{"level": 0.9}, {"level": 0.95}, {"level": 1.0}]`` or ``[{"delay": 0.003}, ...]``.
    workers : int or None
        Number of processes.  Default: the idle CPUs (:func:`eftcli.parallel.idle_cpus`, at most one per
        run) when the runs together take more than :data:`PARALLEL_MIN_STEPS` integration
        steps, else one (the runs one after the other in this process, which is then
        faster).  The results are the same either way.
    **common
        Keyword arguments shared by every run.

    Returns
    -------
    list of SimulationResult
        In the order of ``variants``.

    Notes
    -----
    The workers are forked (where the platform allows) after this process has loaded the
    compiled kernel, so they start without importing numba or loading the kernel again.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    jobs = [(cfg, command, {**common, **dict(v)}) for v in variants]
    if not jobs:
        return []
    if workers is not None and workers < 1:
        raise OptionError(f"workers must be at least 1, got {workers}")
    from ..parallel import idle_cpus

    n = workers or min(len(jobs), idle_cpus())
    if workers is None and n > 1:
        steps = sum(integration_steps(c, cmd, **kw) for c, cmd, kw in jobs)
        if steps < PARALLEL_MIN_STEPS:
            n = 1
    if n == 1 or len(jobs) == 1:
        return [_run_one(j) for j in jobs]
    _load_kernel()
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork") if "fork" in methods else None
    with ProcessPoolExecutor(max_workers=n, mp_context=context) as pool:
        return list(pool.map(_run_one, jobs))
