"""The shakedown diagnosis (eftcli.posttest.diagnose) on synthetic tests with a known truth.

Each deliberately wrong set-up of Appendix 3 / Sections 5.6, 6.6, 7.1.1 (flow curve 2 %
high and low, 3 and 7 ms compensated against the valve's 5.2 ms, a P gain above the
limit, a 2 in^3/s constant leakage) and a correct one, made by our simulator with 1 %
sensor noise, and again by the independent reference simulator (another integrator, the
command through the DSP, channels in volts with the recorder's polarity, offsets, a
2-sample misalignment): the right cause and direction and nothing else, the flow scale
within 0.005, the valve's delay within 0.5 ms, the command factor within 1 %.
"""

from __future__ import annotations

import numpy as np
import posttest_cases as pc
import pytest

pytestmark = pytest.mark.slow


def _check(case, diag):
    causes = [f.cause for f in diag.findings]
    assert causes == case.expected
    f = diag.fitted
    if "p_gain_too_high" in case.expected:
        return  # the vibration masks the other parameters (the note says so)
    assert f.flow_scale == pytest.approx(case.truth["flow_scale"], abs=0.005)
    assert f.servovalve_delay_ms == pytest.approx(1e3 * case.truth["servovalve_delay"], abs=0.5)
    if "constant_leakage" not in case.expected:
        assert f.command_factor == pytest.approx(1.0, abs=0.01)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("diagnose")


_OURS: dict[str, tuple] = {}


def _ours(name, folder):
    """Our simulator's case and its diagnosis, made once per process."""
    if name not in _OURS:
        case = pc.ours(name, folder / "ours")
        _OURS[name] = (case, pc.diagnose(case)[1])
    return _OURS[name]


@pytest.mark.parametrize("name", list(pc.CASES))
def test_our_simulator(name, folder):
    _check(*_ours(name, folder))


@pytest.mark.parametrize("name", list(pc.CASES))
def test_reference_simulator(name, folder):
    case = pc.reference(name, folder / "ref")
    rec, diag = pc.diagnose(case)
    # the record starts 2 samples late: the alignment finds the command's start
    assert rec.alignment.lag == pytest.approx(case.truth["command_start"], abs=0.2 / 200)
    _check(case, diag)


def _band_level(force, command, dt, fn):
    from eftcli.posttest.spectra import band_level, ratio_curve

    return band_level(ratio_curve(force, command, dt), fn)


def test_command_factor_of_the_leak(folder):
    """The command factor against a brute-force scan of the simulator's --command-gain on
    the true leaky system: the factor at which its force amplitude across the band equals
    the leak-free system's."""
    from eftcli.posttest.model import with_values
    from eftcli.simulate import simulate

    _, diag = _ours("leak_2", folder)
    cfg, cmd, fl = pc.cfg(), pc.sweep(), pc.flow()
    fn = cfg.natural_frequency_hz()
    opts = dict(flow=fl, compensation="nonlinear", output_dt=0.005)
    ref = simulate(cfg, cmd, **opts).run.channels
    target = _band_level(ref["force"], ref["command"], 0.005, fn)
    leaky = with_values(cfg, {"actuator.constant_leakage": 2.0})
    gains = np.linspace(1.15, 1.35, 5)
    levels = []
    for g in gains:
        ch = simulate(leaky, cmd, command_gain=g, **opts).run.channels
        levels.append(_band_level(ch["force"], ch["command"], 0.005, fn))
    truth = float(np.interp(target, levels, gains))
    assert diag.fitted.command_factor == pytest.approx(truth, rel=0.01)
    assert diag.fitted.constant_leakage == pytest.approx(2.0, abs=0.2)
    # the proposal: the leak in the system file, the factor on the command
    assert diag.proposed_changes["actuator.constant_leakage"] == pytest.approx(2.0, abs=0.2)
    assert diag.command_factor_proposed == pytest.approx(truth, rel=0.01)


def test_before_and_after(folder):
    """The simulated ratio with the proposed change is back near the correct set-up's."""
    _, diag = _ours("flow_2pct_high", folder)
    by = {r.label: r for r in diag.ratios}
    assert by["measured"].ratio_fn < 0.9  # the drop of Fig. 5.21
    assert by["fitted (the test)"].ratio_fn == pytest.approx(by["measured"].ratio_fn, abs=0.02)
    assert by["proposed"].ratio_fn == pytest.approx(0.988, abs=0.01)  # as the correct set-up
    assert diag.flow_scale_proposed == pytest.approx(1 / 1.02, abs=0.005)


def test_p_gain_proposal_is_stable():
    """The proposed P gain is below the maximum stable gain of the model with the D gain."""
    from eftcli.design.stability import LinearModel, max_p_gain_roots
    from eftcli.posttest.diagnose import _p_gain_finding
    from eftcli.posttest.spectra import HighFrequencyLine

    cfg = pc.cfg()
    lin = LinearModel.from_config(cfg).with_d_gain(cfg.require("controller.d_gain"))
    g_max = max_p_gain_roots(lin)
    assert g_max == pytest.approx(0.874, abs=0.002)  # README: the limit with G_d = 0.2 ms
    line = HighFrequencyLine(True, 40, 90, 70.5, 0.001, 0.1, 0.2, 0.4, 5000.0, 0.1)
    f = _p_gain_finding(line, 1.0, g_max, 70.8)
    assert f is not None and f.proposed < g_max and f.current == 1.0
    # a line without the gain above the limit, and not sustained: no finding
    weak = HighFrequencyLine(True, 40, 90, 65.0, 0.01, 0.0, 0.01, 0.02, 50.0, 0.1)
    assert _p_gain_finding(weak, 0.8059, g_max, 65.7) is None
    # the line's frequency tells the gain the loop runs at (Fig. 5.19): 70.8 Hz is G_p = 1.0
    from eftcli.posttest.diagnose import mode_gain

    assert mode_gain(lin, 65.7, g_max) == pytest.approx(0.8059, abs=0.01)
    assert mode_gain(lin, 70.8, g_max) == pytest.approx(1.0, abs=0.01)
    # a strong 70-Hz line with a system file that says 0.8059: the loop runs above the limit
    g_line = mode_gain(lin, 70.5, g_max)
    f = _p_gain_finding(line, 0.8059, g_max, 65.7, g_line)
    assert f is not None and "higher gain than the system file" in f.evidence


def test_shipped_shakedown_sample():
    """sample_data/sdof-cart/shakedown.csv: the wrong delay its truth names, and its size."""
    import json

    from eftcli.force_commands import read_command
    from eftcli.posttest.diagnose import diagnose_test
    from eftcli.posttest.recorded import import_test, read_test_file

    s = pc.ROOT / "sample_data" / "sdof-cart"
    truth = json.loads((s / "shakedown.truth.json").read_text())
    tf = read_test_file(s / "shakedown.toml")
    rec = import_test(
        s / "shakedown.csv",
        read_command(s / "shakedown_sweep.txt"),
        pc.cfg(),
        channels=tf.channels,
        settings=tf.settings,
        info=tf.info,
    )
    assert rec.test_id == "shakedown-01" and rec.settings.delay == truth["as_run"]["delay"] == 0.003
    diag = diagnose_test(rec, pc.cfg(), flow=pc.flow(), workers=1)
    assert (
        [f.cause for f in diag.findings] == truth["expected_causes"] == ["delay_undercompensated"]
    )
    assert diag.fitted.servovalve_delay_ms == pytest.approx(
        1e3 * truth["servovalve_delay"], abs=0.5
    )


def test_p_gain_with_a_system_file_that_was_not_updated(folder):
    """The test ran at G_p = 1.0 but the system file still says 0.8059: the line's frequency
    (the servovalve mode of G_p = 1.0, Fig. 5.19) still names the cause."""
    from dataclasses import replace

    case, _ = _ours("p_gain_high", folder)
    _, diag = pc.diagnose(replace(case, config=pc.SYSTEM))
    (f,) = diag.findings
    assert f.cause == "p_gain_too_high" and f.current == pytest.approx(0.8059)
    assert f.fitted == pytest.approx(1.0, abs=0.05)  # the gain the line says the loop ran at
    assert f.proposed < diag.max_p_gain
