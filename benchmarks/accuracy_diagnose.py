"""Accuracy of `eft diagnose` on the acceptance cases with full 32-s sweeps (the numbers of
the README); not part of `make bench` (it takes a few minutes).

Each case of tests/posttest_cases.py (flow curve 2 % high and low, 3 and 7 ms compensated
against the valve's 5.2 ms, G_p = 1.0, a 2 in^3/s constant leakage, a correct set-up), made
by our simulator and by the independent reference simulator of the tests, 0-10 Hz over 32 s
at the amplitudes given (default 0.5 and 2 kip), 1 % noise.  Prints the causes found against
those expected and the errors of the fitted flow scale, delay and (leak) command factor, the
latter against a brute-force scan of the simulator's --command-gain on the true system.

Usage: .venv/bin/python benchmarks/accuracy_diagnose.py [AMPLITUDE ...]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import posttest_cases as pc  # noqa: E402


def _band_level(force, command, dt, fn):
    from eftcli.posttest.spectra import band_level, ratio_curve

    return band_level(ratio_curve(force, command, dt), fn)


def leak_factor(amplitude: float) -> float:
    """The command gain at which the leaky system's band level equals the leak-free one."""
    from eftcli.force_commands import make_sweep
    from eftcli.posttest.model import with_values
    from eftcli.simulate import simulate

    cfg, fl = pc.cfg(), pc.flow()
    cmd = make_sweep(amplitude, 10.0, 32.0, 0.002).trace
    fn = cfg.natural_frequency_hz()
    opts = dict(flow=fl, compensation="nonlinear", output_dt=0.005)
    ref = simulate(cfg, cmd, **opts).run.channels
    target = _band_level(ref["force"], ref["command"], 0.005, fn)
    leaky = with_values(cfg, {"actuator.constant_leakage": 2.0})
    gains = np.linspace(1.0, 1.5, 26)
    levels = [
        _band_level(c["force"], c["command"], 0.005, fn)
        for c in (simulate(leaky, cmd, command_gain=g, **opts).run.channels for g in gains)
    ]
    return float(np.interp(target, levels, gains))


def main() -> None:
    amps = [float(a) for a in sys.argv[1:]] or [0.5, 2.0]
    with tempfile.TemporaryDirectory() as tmp:
        for amp in amps:
            cf_truth = leak_factor(amp)
            print(
                f"--- {amp:g}-kip sweep, 0-10 Hz over 32 s; leak command factor (scan): {cf_truth:.4f}"
            )
            print(
                f"{'case':16s} {'simulator':9s} {'ok':3s} {'flow err':>9s} {'delay err ms':>12s} {'cf err %':>8s}  found"
            )
            for name in pc.CASES:
                for who, make in (("ours", pc.ours), ("reference", pc.reference)):
                    case = make(name, Path(tmp) / f"{who}{amp:g}", sweep=(amp, 10.0, 32.0))
                    _, d = pc.diagnose(case, workers=2)
                    found = [f.cause for f in d.findings]
                    f = d.fitted
                    flow_err = f.flow_scale - case.truth["flow_scale"]
                    delay_err = f.servovalve_delay_ms - 1e3 * case.truth["servovalve_delay"]
                    cf = cf_truth if name == "leak_2" else 1.0
                    cf_err = 100 * (f.command_factor / cf - 1)
                    ok = "yes" if found == case.expected else "NO"
                    print(
                        f"{name:16s} {who:9s} {ok:3s} {flow_err:+9.4f} {delay_err:+12.3f} {cf_err:+8.2f}  {found}"
                    )


if __name__ == "__main__":
    main()
