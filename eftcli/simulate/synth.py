"""Synthetic identification experiments with a known truth (Chapter 4, Appendix 3).

Each function simulates one lab experiment of the identification procedure with the
test-system model and returns a :class:`SynthRun`: the recorded channels in the layout
the identification commands read, and the true parameters used.

* :func:`valve_sweep` - actuator blocked, valve command sinesweep, spool recorded (Section 4.2.1);
* :func:`flow_run` - actuator in air, displacement control at the Eq. (A3.6) frequency,
  displacement and spool recorded (Section 4.2.5, Appendix 3);
* :func:`free_vibration` - structure released from an offset (Section 4.4);
* :func:`static_load` - force against displacement under slow loading (Fig. 4.10).

``noise`` is the RMS of white measurement noise as a fraction of each recorded channel's
peak (e.g. 0.01 = 1%), drawn from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..data import Provenance, Run, Trace
from ..errors import OptionError

#: |G_eu| of Eq. (A3.6): the DC error is 90% of the command.
ERROR_FRACTION = 0.9


@dataclass(frozen=True)
class SynthRun:
    """A synthetic experiment.

    Attributes
    ----------
    run : eftcli.data.Run
        The recorded channels (units in ``run.units``).
    truth : dict
        The true parameters used (JSON-serialisable; units in its ``"units"`` sub-dict).
    with_time : bool
        Whether the CSV layout has a ``time`` column (False for the static test).
    """

    run: Run
    truth: dict
    with_time: bool = True

    def to_dict(self) -> dict[str, Any]:
        """The truth (for JSON)."""
        return self.truth


def _check(name: str, value: float, *, positive: bool = True) -> float:
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0):
        raise OptionError(
            f"{name} must be {'positive and ' if positive else ''}finite, got {value!r}"
        )
    return v


def _add_noise(channels: dict[str, np.ndarray], noise: float, seed: int) -> dict[str, float]:
    """Add white noise of RMS ``noise`` x peak to each channel; returns the RMS used per channel."""
    if not (math.isfinite(noise) and noise >= 0):
        raise OptionError(f"noise must be a non-negative fraction, got {noise!r}")
    rng = np.random.default_rng(seed)
    used = {}
    for name in channels:
        rms = noise * float(np.max(np.abs(channels[name])))
        used[name] = rms
        if rms > 0:
            channels[name] = channels[name] + rms * rng.standard_normal(channels[name].size)
    return used


def _sweep(amplitude: float, f_max: float, duration: float, dt: float) -> np.ndarray:
    t = np.arange(int(round(duration / dt)) + 1) * dt
    return amplitude * np.sin(np.pi * (f_max / duration) * t**2)  # Section 4.6 sweep


#: Fewest samples per cycle of a flow run's sine command (below it the record aliases and
#: the velocity A x' = Q_L of Appendix 3 cannot be differenced from it), count.
MIN_POINTS_PER_CYCLE = 10


def valve_sweep(
    cfg,
    *,
    amplitude: float = 2.0,
    f_max: float = 100.0,
    duration: float = 100.0,
    rate: float = 1000.0,
    model: str = "second-order",
    noise: float = 0.0,
    seed: int = 0,
) -> SynthRun:
    """Valve frequency-response test (Section 4.2.1): actuator blocked, P gain 1, D gain 0,
    so the valve command equals the command, a sinesweep 0-``f_max`` Hz.

    Parameters
    ----------
    cfg : SystemConfig
        Needs the servovalve keys of the chosen model.
    amplitude : float
        Valve command amplitude, V.
    f_max : float
        Sweep end frequency, Hz.
    duration : float
        Sweep duration, s.
    rate : float
        Sample rate, Hz.
    model : {"second-order", "first-order", "gain"}
        Valve model (Eq. 3.7, Eq. 3.7 with tau = 0, Eq. 3.47).
    noise : float
        Measurement noise RMS, fraction of each channel's peak.
    seed : int
        Noise seed.

    Returns
    -------
    SynthRun
        Channels ``valve_command`` (V) and ``spool`` (fraction).
    """
    from .core import simulate

    for n, v in (
        ("amplitude", amplitude),
        ("f_max", f_max),
        ("duration", duration),
        ("rate", rate),
    ):
        _check(n, v)
    if f_max >= rate / 2:
        # the sampled sweep itself would alias (found in acceptance: 400 Hz at 500 Hz ran)
        raise OptionError(
            f"sweep end frequency f_max (--f-max) {f_max:g} Hz must be below half the "
            f"sample rate (--rate {rate:g} Hz: {rate / 2:g} Hz)"
        )
    dt = 1.0 / rate
    cmd = Trace(
        _sweep(amplitude, f_max, duration, dt),
        dt,
        "V",
        name="valve_command",
        provenance=Provenance("eft synth valve-sweep"),
    )
    res = simulate(cfg, cmd, control="valve", load="blocked", valve_model=model, output_dt=dt)
    ch = {
        "valve_command": res.run.channels["command"].copy(),
        "spool": res.run.channels["spool"].copy(),
    }
    used = _add_noise(ch, noise, seed)
    p = res.plant
    truth: dict[str, Any] = {"experiment": "valve-sweep", "model": model}
    if model != "gain":
        k3, kvp, av, xv = p.lvdt_gain, p.pilot_flow_gain, p.spool_area, p.max_stroke
        truth.update(
            {
                "valve_gain": 1.0 / (k3 * xv),
                "delay": av / (k3 * kvp),
                "pilot_flow_gain": kvp,
                "spool_area": av,
                "lvdt_gain": k3,
                "max_stroke": xv,
                "pilot_time_constant": p.pilot_time_constant,
            }
        )
        if model == "second-order":
            wn = math.sqrt(k3 * kvp / (p.pilot_time_constant * av))
            truth["natural_frequency"] = wn / (2 * math.pi)  # Eq. 4.6
            truth["damping_ratio"] = 0.5 * (av / (k3 * kvp)) * wn
    else:
        truth["valve_gain"] = p.valve_gain
    truth.update(
        {
            "amplitude": amplitude,
            "f_max": f_max,
            "duration": duration,
            "rate": rate,
            "noise_fraction": noise,
            "noise_rms": used,
            "seed": seed,
        }
    )
    truth["units"] = {
        "valve_gain": "1/V",
        "delay": "s",
        "pilot_flow_gain": "in^3/s/V",
        "spool_area": "in^2",
        "lvdt_gain": "V/in",
        "max_stroke": "in",
        "pilot_time_constant": "s",
        "natural_frequency": "Hz",
        "damping_ratio": "-",
        "amplitude": "V",
        "f_max": "Hz",
        "duration": "s",
        "rate": "Hz",
        "noise_rms": {"valve_command": "V", "spool": "fraction"},
    }
    run = Run(
        ch,
        dt,
        {"valve_command": "V", "spool": "fraction"},
        Provenance("eft synth valve-sweep", description=f"{model} valve model, seed {seed}"),
    )
    return SynthRun(run, truth)


def flow_test_frequency(cfg, flow_gain: float, p_gain: float | None = None) -> float:
    """Frequency of the flow-identification run, Hz, from Eq. (A3.6): |G_eu| = 0.9 with
    G_eu = A s / (A s + C G_p K_s K_v) (Eq. A3.5, C the displacement conversion factor)."""
    purpose = "the flow-test frequency (Eq. A3.6)"
    a = cfg.require("actuator.area", purpose)
    c = cfg.require("controller.displacement_conversion", purpose)
    gp = cfg.require("controller.p_gain", purpose) if p_gain is None else float(p_gain)
    ks = cfg.require("servovalve.gain", purpose)
    g = c * gp * ks * flow_gain
    r = ERROR_FRACTION
    return (r / math.sqrt(1.0 - r * r)) * g / a / (2.0 * math.pi)


def flow_run(
    cfg,
    flow=None,
    *,
    amplitude: float,
    frequency: float | None = None,
    cycles: int = 6,
    rate: float = 200.0,
    noise: float = 0.0,
    seed: int = 0,
    p_gain: float | None = None,
) -> SynthRun:
    """Flow-curve identification run (Section 4.2.5, Appendix 3): the actuator in air under
    displacement control with a sinusoidal command, the load pressure negligible.

    Parameters
    ----------
    cfg : SystemConfig
    flow : FlowCurve or None
        The true no-load flow curve; ``None``: linear K_v x_v.
    amplitude : float
        Displacement command amplitude, in.
    frequency : float or None
        Command frequency, Hz; default from Eq. (A3.6) with the curve's initial gain.
    cycles : int
        Number of command cycles.
    rate : float
        Sample rate, Hz.
    noise : float
        Measurement noise RMS, fraction of each channel's peak.
    seed : int
        Noise seed.
    p_gain : float or None
        Controller P gain for this run, - (default the system file's).

    Returns
    -------
    SynthRun
        Channels ``displacement`` (in) and ``spool`` (fraction).
    """
    from ..flowtable import FlowCurve
    from .core import simulate

    _check("amplitude", amplitude)
    _check("rate", rate)
    half_stroke = 0.5 * cfg.require("actuator.stroke", "the flow run")
    if amplitude > half_stroke:
        # found in acceptance: a 30-in amplitude on a 10-in (+-5 in) actuator ran
        raise OptionError(
            f"amplitude (--amplitude) {amplitude:g} in exceeds the actuator's half stroke "
            f"{half_stroke:g} in ([actuator] stroke / 2; Appendix 3 runs up to 90% of it)"
        )
    if int(cycles) < 1:
        raise OptionError(f"cycles must be at least 1, got {cycles!r}")
    curve = (
        flow
        if flow is not None
        else FlowCurve.linear(cfg.require("servovalve.flow_gain", "the flow run"))
    )
    f = (
        flow_test_frequency(cfg, curve.initial_gain(), p_gain)
        if frequency is None
        else _check("frequency", frequency)
    )
    if rate < MIN_POINTS_PER_CYCLE * f:
        # found in acceptance: --rate 5 for a 3.4-Hz run wrote an aliased record
        raise OptionError(
            f"sample rate (--rate) {rate:g} Hz is too low for the {f:.3g}-Hz run: "
            f"give at least {MIN_POINTS_PER_CYCLE} samples per cycle "
            f"({MIN_POINTS_PER_CYCLE * f:.3g} Hz)"
        )
    dt = 1.0 / rate
    n = int(round(cycles / f / dt))
    t = np.arange(n + 1) * dt
    cmd = Trace(
        amplitude * np.sin(2 * np.pi * f * t),
        dt,
        "in",
        name="displacement",
        provenance=Provenance("eft synth flow-run"),
    )
    res = simulate(
        cfg, cmd, flow=curve, control="displacement", load="air", p_gain=p_gain, output_dt=dt
    )
    ch = {
        "displacement": res.run.channels["displacement"].copy(),
        "spool": res.run.channels["spool"].copy(),
    }
    used = _add_noise(ch, noise, seed)
    truth = {
        "experiment": "flow-run",
        "flow_curve": {"spool": curve.spool.tolist(), "flow": curve.flow.tolist()},
        "flow_gain": float(curve.initial_gain()),
        "area": res.plant.area,
        "amplitude": amplitude,
        "frequency": f,
        "cycles": int(cycles),
        "p_gain": res.plant.p_gain,
        "displacement_conversion": res.plant.conversion,
        "rate": rate,
        "noise_fraction": noise,
        "noise_rms": used,
        "seed": seed,
        "units": {
            "flow_curve": {"spool": "fraction", "flow": "in^3/s"},
            "flow_gain": "in^3/s",
            "area": "in^2",
            "amplitude": "in",
            "frequency": "Hz",
            "p_gain": "-",
            "displacement_conversion": "V/in",
            "rate": "Hz",
            "noise_rms": {"displacement": "in", "spool": "fraction"},
        },
    }
    run = Run(
        ch,
        dt,
        {"displacement": "in", "spool": "fraction"},
        Provenance(
            "eft synth flow-run", description=f"{amplitude:g} in at {f:.4g} Hz, seed {seed}"
        ),
    )
    return SynthRun(run, truth)


def _structure_truth(cfg) -> dict[str, Any]:
    purpose = "the structure truth"
    d = {
        "mass": cfg.require("structure.mass", purpose),
        "weight": cfg.require("structure.weight", purpose),
        "stiffness": cfg.require("structure.stiffness", purpose),
        "damping": cfg.require("structure.damping", purpose),
        "damping_ratio": cfg.require("structure.damping_ratio", purpose),
        "friction": cfg.require("structure.friction", purpose),
        "natural_frequency": cfg.natural_frequency_hz(),
        "spring": cfg.spring,
    }
    if cfg.spring != "linear":
        d["stiffness_2"] = cfg.require("structure.stiffness_2", purpose)
        key = "precompression" if cfg.spring == "precompressed" else "yield_displacement"
        d[key] = cfg.require(f"structure.{key}", purpose)
    return d


_STRUCTURE_UNITS = {
    "mass": "kip*s^2/in",
    "weight": "kip",
    "stiffness": "kip/in",
    "damping": "kip*s/in",
    "damping_ratio": "-",
    "friction": "kip",
    "natural_frequency": "Hz",
    "stiffness_2": "kip/in",
    "precompression": "in",
    "yield_displacement": "in",
}


def free_vibration(
    cfg,
    *,
    offset: float,
    duration: float = 20.0,
    rate: float = 200.0,
    noise: float = 0.0,
    seed: int = 0,
) -> SynthRun:
    """Free-vibration test (Section 4.4, Fig. 4.11): the structure released at rest from
    ``offset`` (in), actuator detached; Eq. (3.38) with sticking friction.

    Returns
    -------
    SynthRun
        Channels ``displacement`` (in) and ``velocity`` (in/s).
    """
    from .core import simulate

    _check("offset", offset, positive=False)
    if offset == 0:
        raise OptionError("offset must be non-zero (in)")
    _check("duration", duration)
    _check("rate", rate)
    dt = 1.0 / rate
    cmd = Trace(
        np.zeros(int(round(duration / dt)) + 1),
        dt,
        "kip",
        name="force",
        provenance=Provenance("eft synth free-vibration"),
    )
    res = simulate(cfg, cmd, control="free", initial_displacement=offset, output_dt=dt)
    ch = {
        "displacement": res.run.channels["displacement"].copy(),
        "velocity": res.run.channels["velocity"].copy(),
    }
    used = _add_noise(ch, noise, seed)
    truth = {
        "experiment": "free-vibration",
        **_structure_truth(cfg),
        "offset": offset,
        "duration": duration,
        "rate": rate,
        "noise_fraction": noise,
        "noise_rms": used,
        "seed": seed,
        "units": {
            **_STRUCTURE_UNITS,
            "offset": "in",
            "duration": "s",
            "rate": "Hz",
            "noise_rms": {"displacement": "in", "velocity": "in/s"},
        },
    }
    run = Run(
        ch,
        dt,
        {"displacement": "in", "velocity": "in/s"},
        Provenance("eft synth free-vibration", description=f"offset {offset:g} in, seed {seed}"),
    )
    return SynthRun(run, truth)


def static_load(
    cfg, *, max_displacement: float = 3.0, npts: int = 61, noise: float = 0.0, seed: int = 0
) -> SynthRun:
    """Static loading test (Fig. 4.10): the structure pushed slowly from -``max_displacement``
    to +``max_displacement`` (in); the force is the spring force plus the friction F_c
    resisting the (positive) motion.  A hysteretic spring is first taken to -max from rest.

    Returns
    -------
    SynthRun
        Channels ``displacement`` (in) and ``force`` (kip); no time column.
    """
    from . import kernel
    from .model import PlantParams

    xmax = _check("max_displacement", max_displacement)
    if int(npts) < 3:
        raise OptionError(f"npts must be at least 3, got {npts!r}")
    plant = PlantParams.from_config(cfg, control="free")
    x = np.linspace(-xmax, xmax, int(npts))
    virgin = np.linspace(0.0, -xmax, 50)
    f = kernel.spring_series(plant.packed(), np.concatenate([virgin, x]))[virgin.size :]
    ch = {"displacement": x, "force": f + plant.friction}
    used = _add_noise(ch, noise, seed)
    truth = {
        "experiment": "static-load",
        **_structure_truth(cfg),
        "max_displacement": xmax,
        "npts": int(npts),
        "noise_fraction": noise,
        "noise_rms": used,
        "seed": seed,
        "units": {
            **_STRUCTURE_UNITS,
            "max_displacement": "in",
            "noise_rms": {"displacement": "in", "force": "kip"},
        },
    }
    run = Run(
        ch,
        1.0,
        {"displacement": "in", "force": "kip"},
        Provenance("eft synth static-load", description=f"+-{xmax:g} in, seed {seed}"),
    )
    return SynthRun(run, truth, with_time=False)


def truth_path(path: str | os.PathLike[str]) -> Path:
    """The truth file beside a synthetic CSV: ``<stem>.truth.json``."""
    p = Path(path)
    return p.with_name(p.stem + ".truth.json")


def write_synth_csv(
    synth_run: SynthRun, path: str | os.PathLike[str], overwrite: bool = False
) -> tuple[Path, Path]:
    """Write the channels as CSV (``time`` first unless the static test) and the truth JSON.

    Both outputs are checked before anything is written.

    Returns
    -------
    (csv_path, truth_path) : tuple of Path
    """
    from ..fileio import check_output, write_json, write_text

    tpath = truth_path(path)
    check_output(path, overwrite)
    check_output(tpath, overwrite)
    run = synth_run.run
    names = list(run.channels)
    cols = [run.channels[n] for n in names]
    if synth_run.with_time:
        names = ["time", *names]
        cols = [run.times(), *cols]
    data = np.column_stack(cols)
    lines = [",".join(names)]
    lines += [",".join(f"{v:.9g}" for v in row) for row in data]
    write_text(path, "\n".join(lines) + "\n", overwrite)
    write_json(tpath, synth_run.truth, overwrite)
    return Path(path), tpath
