"""Compile the simulator's numba kernels once, at install time (``make venv`` runs this).

numba caches the compiled machine code beside the source (``cache=True``), so after
this one-off compilation every ``eft simulate`` starts in about half a second instead of
paying the first compilation (about 2 s; ``benchmarks/bench_simulate.py`` measures both).
The kernel has two specialisations, compiled only when first needed: force control of the
structure (``eft simulate``, with the DSP compensation) and the other control modes and
loads (``eft synth``); this compiles both, and the DSP routine used on its own
(:func:`eftcli.simulate.dsp.compensation_series`) and the spring of the static-load
experiment.  It also compiles the structure's own kernels (:mod:`eftcli.sdof_kernel`): the
expected response (``eft check``, ``eft simulate``), the damping fit's integrator and the
spring (:func:`warm_up_structure`).  Run: ``python -m eftcli.simulate.warmup``.
"""

from __future__ import annotations

import time


def warm_up_structure() -> float:
    """Compile the structure's kernels (expected response, damping-fit integrator, spring) by
    running each once on a tiny input; return the seconds taken.

    Each kernel has one specialisation (every spring model, and read-only inputs, run the
    same one), so one call each compiles all that a later run needs.
    """
    import numpy as np

    from ..config import from_dict
    from ..data import Trace
    from ..identify.structure import simulate_sdof
    from ..response import expected_response, spring_force

    cfg = from_dict(
        {
            "structure": {
                "mass": 0.04,
                "stiffness": 3.96,
                "damping": 0.024,
                "friction": 0.006,
                "stiffness_2": 2.0,
                "precompression": 1.0,
            }
        }
    )
    force = np.sin(np.arange(50) * 0.1)
    t0 = time.perf_counter()
    expected_response(cfg, Trace(force, 0.002, "kip", name="force"))
    spring = spring_force(cfg)
    simulate_sdof(mass=0.04, damping=0.024, friction=0.006, spring=spring, force=force, dt=0.002)
    spring.series(force)
    return time.perf_counter() - t0


def _system():
    """A small system file (the Table 4.1 cart) for the warm-up runs."""
    from ..config import from_dict

    return from_dict(
        {
            "structure": {"mass": 0.04, "stiffness": 3.96, "damping": 0.024, "friction": 0.006},
            "actuator": {"area": 12.73, "stroke": 10.0, "leakage": 5.5},
            "servovalve": {
                "flow_gain": 1003.0,
                "gain": 0.1,
                "delay": 0.005,
                "pilot_flow_gain": 0.644,
                "pilot_time_constant": 0.0014,
                "spool_area": 0.3044,
                "lvdt_gain": 90.91,
                "max_stroke": 0.11,
            },
            "hydraulics": {"supply_pressure": 2.65},
            "controller": {
                "p_gain": 0.7,
                "d_gain": 0.0002,
                "force_conversion": 0.25,
                "displacement_conversion": 2.0,
            },
            "compensation": {"velocity_sensitivity": 0.196},
        }
    )


def warm_up_simulator() -> float:
    """Compile (or load from the cache) the kernel's force-control specialisation, the one
    every rehearsal runs, with a 0.2-s nonlinear-compensation run; return the seconds taken."""
    import numpy as np

    from ..data import Trace
    from ..flowtable import FlowCurve
    from . import simulate

    t = np.arange(101) * 0.002
    command = Trace(
        0.1 * np.sin(2 * np.pi * 2 * t) * np.sin(np.pi * t / t[-1]), 0.002, "kip", name="force"
    )
    t0 = time.perf_counter()
    simulate(_system(), command, flow=FlowCurve.thesis_table_4_2(), compensation="nonlinear")
    return time.perf_counter() - t0


def warm_up() -> float:
    """Run tiny simulations (force control with compensation, an open-loop valve test), the
    DSP routine and the spring once; return the seconds taken."""
    import numpy as np

    from ..data import Trace
    from . import simulate
    from .dsp import DspParams, compensation_series
    from .kernel import spring_series
    from .model import PlantParams

    cfg = _system()
    t = np.arange(101) * 0.002
    t0 = time.perf_counter()
    warm_up_simulator()
    volts = Trace(np.sin(2 * np.pi * 5 * t), 0.002, "V", name="valve_command")
    simulate(cfg, volts, control="valve", load="blocked")
    dsp = DspParams.from_config(cfg, None, "linear")
    compensation_series(dsp, t, t, t, t)
    spring_series(PlantParams.from_config(cfg).packed(), t)  # eft synth static-load
    warm_up_structure()
    return time.perf_counter() - t0


if __name__ == "__main__":
    print(f"simulator and structure kernels compiled and cached in {warm_up():.1f} s")
