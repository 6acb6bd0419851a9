"""Synthetic recorded tests with a known truth: the shakedown sinesweep of Appendix 3 with
deliberately wrong settings, simulated with :func:`eftcli.simulate.simulate`.

The "lab" ran the test with the system file ``cfg``, the flow table ``compensator_flow``
and the compensation settings given (what the DSP was compiled with); the "real" system
differs where the options say: its valve passes ``flow`` (the plant's flow curve), its
valve delay is the one the system file's pilot stage gives (Eq. 4.6), it leaks
``constant_leakage`` (Section 7.1.1) and its controller runs at ``p_gain``.  The record
has a quiet start of ``quiet`` seconds (from which the DSP and the analysis take the
offsets), the command, and a ``tail``; it is sampled at ``rate`` with white noise of
``noise`` x each channel's peak (added to the DSP's samples too, by the simulator).

The truth (``<stem>.truth.json`` beside the CSV) holds the real parameters in the terms
of ``eft diagnose``: ``flow_scale`` (real flow / table, the mean over the table's points
away from zero), ``servovalve_delay`` (s), ``constant_leakage`` (in^3/s), ``p_gain``, the
settings as run, and the causes the diagnosis should name.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..data import Provenance, Run, Trace
from ..errors import OptionError
from ..limits import DELAY_TOLERANCE, FLOW_SCALE_TOLERANCE

#: Channels of a synthetic recorded test (the defaults of ``eft evaluate``/``eft diagnose``).
CHANNELS = ("command", "force", "displacement", "velocity", "spool")


def _flow_scale(plant, table) -> float:
    """Mean ratio of the plant's flow to the table's at the table's points away from zero."""
    q_table = np.asarray(table.flow)
    q_plant = plant.flow_at(np.asarray(table.spool))
    sel = np.abs(np.asarray(table.spool)) > 1e-9
    return float(np.mean(q_plant[sel] / q_table[sel]))


def shakedown_test(
    cfg,
    command: Trace,
    *,
    flow=None,
    compensator_flow=None,
    compensation: str = "nonlinear",
    level: float = 1.0,
    delay: float | None = None,
    p_gain: float | None = None,
    constant_leakage: float | None = None,
    command_gain: float = 1.0,
    rate: float = 200.0,
    noise: float = 0.0,
    seed: int = 0,
    quiet: float = 1.0,
    tail: float = 2.0,
):
    """Simulate a recorded test (see the module).

    Parameters
    ----------
    cfg : SystemConfig
        The system file as run (and of the real system, but for the options below).
    command : Trace
        The command file played, kip.
    flow : FlowCurve, optional
        The real valve's flow curve (default the linear K_v).
    compensator_flow : FlowCurve, optional
        The flow table the DSP used (default ``flow``).
    compensation, level, delay, command_gain
        The compensation as run (``delay`` in s: the delay the DSP compensated; default
        the system file's ``servovalve.delay``).
    p_gain : float, optional
        The controller's P gain (default the system file's).
    constant_leakage : float, optional
        The real actuator's constant leakage, in^3/s (default the system file's).
    rate : float
        Sample rate of the record, Hz (it must divide the DSP rate: 200, 250, 400, 500 Hz...).
    noise : float
        Sensor noise RMS, fraction of each channel's peak.
    seed : int
    quiet, tail : float
        Seconds of record before and after the command.

    Returns
    -------
    eftcli.simulate.synth.SynthRun
        ``run`` with the channels of :data:`CHANNELS`; ``truth`` as described above.
    """
    from ..simulate import SensorNoise, simulate
    from ..simulate.synth import SynthRun
    from .model import plant_delay, with_values

    for name, v in (("rate", rate), ("quiet", quiet + 1.0), ("tail", tail + 1.0)):
        if not (math.isfinite(v) and v > 0):
            raise OptionError(f"--{name} must be positive, got {v!r}")
    if not (math.isfinite(noise) and noise >= 0):
        raise OptionError(f"--noise must be a non-negative fraction, got {noise!r}")
    period = cfg.require("compensation.sample_period", "a synthetic test")
    out_dt = 1.0 / rate
    if abs(out_dt / period - round(out_dt / period)) > 1e-6 or round(out_dt / period) < 1:
        raise OptionError(
            f"--rate {rate:g} Hz must divide the DSP rate {1 / period:g} Hz (e.g. 200, 250, 500)"
        )
    dt = command.dt
    n_q, n_t = int(round(quiet / dt)), int(round(tail / dt))
    padded = np.concatenate([np.zeros(n_q), command.samples, np.zeros(n_t)])
    cmd = Trace(padded, dt, "kip", name="force", provenance=command.provenance)
    real = cfg
    if constant_leakage is not None:
        real = with_values(cfg, {"actuator.constant_leakage": constant_leakage})
    table = compensator_flow if compensator_flow is not None else flow
    # a noise-free run gives the peaks the noise is scaled to
    kwargs: dict[str, Any] = dict(
        flow=flow,
        compensator_flow=table,
        compensation=compensation,
        level=level,
        delay=delay,
        p_gain=p_gain,
        command_gain=command_gain,
        output_dt=out_dt,
    )
    clean = simulate(real, cmd, **kwargs)
    peaks = {n: float(np.max(np.abs(clean.run.channels[n]))) for n in CHANNELS}
    sensor = SensorNoise(
        force=noise * peaks["force"],
        displacement=noise * peaks["displacement"],
        velocity=noise * peaks["velocity"],
        spool=noise * peaks["spool"],
    )
    res = simulate(real, cmd, noise=sensor, seed=seed, **kwargs) if noise > 0 else clean
    channels = {n: np.asarray(res.run.channels[n]) for n in CHANNELS}
    if noise > 0:
        rng = np.random.default_rng(seed + 1)
        channels["command"] = channels["command"] + noise * peaks["command"] * rng.standard_normal(
            channels["command"].size
        )
    run = Run(
        channels,
        out_dt,
        {n: res.run.units[n] for n in CHANNELS},
        Provenance(
            "eft test synth",
            description=f"synthetic shakedown test of {command.provenance.source}",
        ),
    )
    delay_run = delay if delay is not None else cfg.require("servovalve.delay")
    real_delay = plant_delay(cfg)
    scale = 1.0 if table is None or flow is None else _flow_scale(flow, table)
    leak = real.require("actuator.constant_leakage")
    leak_run = cfg.require("actuator.constant_leakage")
    gp = p_gain if p_gain is not None else cfg.require("controller.p_gain")
    causes = []
    from ..design.stability import LinearModel, max_p_gain_roots

    g_max = max_p_gain_roots(
        LinearModel.from_config(cfg).with_d_gain(cfg.require("controller.d_gain"))
    )
    if gp > g_max:
        causes.append("p_gain_too_high")
    if compensation != "none" and abs(scale * level - level) > FLOW_SCALE_TOLERANCE.value:
        causes.append("overcompensation" if scale > 1 else "undercompensation")
    if compensation != "none" and abs(real_delay - delay_run) > DELAY_TOLERANCE.value:
        causes.append(
            "delay_undercompensated" if real_delay > delay_run else "delay_overcompensated"
        )
    if leak > leak_run:
        causes.append("constant_leakage")
    truth = {
        "experiment": "shakedown-test",
        "command": command.provenance.source,
        "command_sha256": command.provenance.sha256 or "",
        "flow_scale": scale,
        "servovalve_delay": real_delay,
        "constant_leakage": leak,
        "p_gain": gp,
        "max_p_gain_with_d_gain": g_max,
        "as_run": {
            "compensation": compensation,
            "level": level,
            "delay": delay_run,
            "command_gain": command_gain,
            "constant_leakage": leak_run,
            "flow_table": table.provenance.source if table is not None else "linear K_v",
        },
        "plant_flow": flow.provenance.source if flow is not None else "linear K_v",
        "expected_causes": causes,
        "command_start": quiet,
        "rate": rate,
        "noise_fraction": noise,
        "noise_rms": sensor.to_dict(),
        "seed": seed,
        "units": {
            "flow_scale": "-",
            "servovalve_delay": "s",
            "constant_leakage": "in^3/s",
            "p_gain": "-",
            "command_start": "s",
            "rate": "Hz",
        },
    }
    return SynthRun(run, truth)


def test_file_text(truth: dict[str, Any], test_id: str) -> str:
    """The test file (TOML) a lab would write for a synthetic test: its id and the
    compensation as run (the truth's ``as_run``), channels under their default names."""
    a = truth["as_run"]
    lines = [
        "# Test file of a synthetic recorded test (eft test synth): the settings as run.",
        "[test]",
        f'id = "{test_id}"',
        'specimen = "synthetic (eft test synth)"',
        f'compensation = "{a["compensation"]}"',
        f"level = {a['level']!r}",
        f"delay = {a['delay']!r}   # s: the servovalve delay the DSP compensated",
        f"command_gain = {a['command_gain']!r}",
        "",
    ]
    return "\n".join(lines)


__all__ = ["CHANNELS", "shakedown_test", "test_file_text"]
