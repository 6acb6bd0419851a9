"""Simulator of the EFT test system (Chapter 3) with the DSP's velocity feedback compensation
(Sections 5.3-5.5, 6.3-6.4) and synthetic identification experiments.

* :func:`simulate` - one run of the servo-hydraulic model under a command.
* :func:`simulate_many` - a parameter sweep (levels, delays, ...) in parallel processes.
* :mod:`eftcli.simulate.dsp` - the DSP compensation algorithm, sample by sample.
* :mod:`eftcli.simulate.synth` - synthetic identification experiments with known truth.
* :mod:`eftcli.simulate.results` - summary of a run (tracking error, Fourier ratio, ...).
"""

from __future__ import annotations

from .core import (
    CHANNEL_UNITS,
    ConvergenceCheck,
    SensorNoise,
    SimulationResult,
    SimulationSettings,
    simulate,
    simulate_many,
    startup_disturbance,
)

__all__ = [
    "CHANNEL_UNITS",
    "ConvergenceCheck",
    "SensorNoise",
    "SimulationResult",
    "SimulationSettings",
    "simulate",
    "simulate_many",
    "startup_disturbance",
]
