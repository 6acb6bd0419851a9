"""No-load flow curve: Table A3.1 from its per-run columns, synthetic runs with a known curve."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from eftcli.data import Run
from eftcli.errors import FormatError, OptionError
from eftcli.flowtable import CONTROL_POINTS, FlowCurve, read_flow_table
from eftcli.identify.flow import (
    central_difference,
    combine_flow_points,
    flow_samples,
    flow_table_csv,
    identify_flow,
    write_flow_table,
)

SYSTEM = Path(__file__).resolve().parents[1] / "pipelines" / "sdof-cart" / "system.toml"
AREA = 12.73  # in^2, Table 4.1

try:
    from eftcli.simulate import synth
except ImportError:
    synth = None

# Table A3.1 (in^3/s), typed from the thesis: spool -1.0 ... 1.0; runs 4.5, 4.0, 3.0, 2.0, 1.0 in.
_ = np.nan
A31_RUNS = np.array(
    [
        # 4.5 in   4.0 in   3.0 in   2.0 in   1.0 in
        [_, _, _, _, _],
        [_, _, _, _, _],
        [-480.23, _, _, _, _],
        [-451.58, -452.95, _, _, _],
        [-421.14, -418.66, _, _, _],
        [-377.87, -378.40, -374.90, _, _],
        [-324.33, -324.78, -323.40, _, _],
        [-258.76, -260.20, -262.71, -262.04, _],
        [-185.68, -186.82, -187.78, -192.67, _],
        [-98.81, -99.43, -100.05, -102.97, -103.62],
        [0.00, 0.00, 0.00, 0.00, 0.00],
        [100.17, 100.68, 101.20, 103.87, 105.28],
        [185.17, 185.85, 186.45, 191.19, _],
        [258.73, 260.02, 262.02, 261.00, _],
        [321.32, 322.19, 319.87, _, _],
        [372.72, 372.50, 364.29, _, _],
        [412.53, 409.88, _, _, _],
        [441.91, 440.00, _, _, _],
        [468.31, _, _, _, _],
        [_, _, _, _, _],
        [_, _, _, _, _],
    ]
).T
A31_AVERAGE = np.array(
    [
        -536.17,
        -508.20,
        -480.23,
        -452.26,
        -419.90,
        -377.05,
        -324.17,
        -260.93,
        -188.24,
        -100.98,
        0.00,
        102.24,
        187.16,
        260.44,
        321.13,
        369.83,
        411.20,
        440.96,
        468.31,
        495.67,
        523.02,
    ]
)


def test_table_a3_1_average_column_from_its_runs():
    flow, extrapolated, spread = combine_flow_points(CONTROL_POINTS, A31_RUNS)
    measured = ~extrapolated
    # Averages of 2-decimal run values agree with the printed averages to rounding.
    np.testing.assert_allclose(flow[measured], A31_AVERAGE[measured], atol=0.011)
    # Points beyond 0.8 opening were extrapolated linearly in the thesis, and here.
    np.testing.assert_array_equal(extrapolated, np.abs(CONTROL_POINTS) > 0.85)
    np.testing.assert_allclose(flow[extrapolated], A31_AVERAGE[extrapolated], atol=0.02)
    # Spread between runs (Fig. 4.8 scatter), e.g. 5.14 in^3/s at -0.1 opening.
    i = int(np.argmin(np.abs(CONTROL_POINTS + 0.1)))
    assert spread[i] == pytest.approx(-98.81 - -103.62)
    assert np.isnan(spread[2])  # a single run at -0.8
    # The thesis curve is Table 4.2, whose initial gain ~ 1016 in^3/s vs K_v = 1003 (Eq. 4.7).
    curve = FlowCurve(CONTROL_POINTS, flow, extrapolated)
    assert curve.initial_gain() == pytest.approx(0.5 * (102.24 + 100.98) / 0.1, rel=1e-3)
    np.testing.assert_allclose(flow, FlowCurve.thesis_table_4_2().flow, atol=0.05)


def analytic_run(
    curve: FlowCurve, peak_spool: float, *, frequency=3.0, rate=500.0, cycles=6, noise=0.0, seed=0
) -> Run:
    """Independent generator: sinusoidal displacement in air, spool from the inverse curve."""
    w = 2 * np.pi * frequency
    d_amp = float(curve.flow_at(peak_spool)) / AREA / w
    t = np.arange(int(cycles * rate / frequency) + 1) / rate
    d = d_amp * np.sin(w * t)
    x = curve.spool_for(AREA * d_amp * w * np.cos(w * t))
    rng = np.random.default_rng(seed)
    d = d + noise * d_amp * rng.standard_normal(t.size)
    x = x + noise * peak_spool * rng.standard_normal(t.size)
    return Run(
        {"displacement": d, "spool": x}, 1.0 / rate, {"displacement": "in", "spool": "fraction"}
    )


def _relative_errors(result, truth: FlowCurve) -> np.ndarray:
    covered = ~result.extrapolated & (np.abs(result.spool) > 1e-9)
    return np.abs(result.flow[covered] / truth.flow[covered] - 1.0)


def test_recovers_the_thesis_curve_from_analytic_runs_with_noise():
    truth = FlowCurve.thesis_table_4_2()
    peaks = [0.85, 0.75, 0.55, 0.35, 0.15]
    runs = [analytic_run(truth, p, noise=0.0005, seed=i) for i, p in enumerate(peaks)]
    r = identify_flow(runs, [f"{p:g}" for p in peaks], area=AREA, spec_flow_gain=1003.0)
    err = _relative_errors(r, truth)
    assert err.size >= 14
    assert err.max() < 0.015
    assert abs(r.flow[10]) < 0.015 * 100  # at the origin: within 1.5 % of the 0.1 flow
    assert r.initial_flow_gain == pytest.approx(truth.initial_gain(), rel=0.015)
    assert r.to_dict()["initial_flow_gain_ratio"] == pytest.approx(r.initial_flow_gain / 1003.0)
    # The smallest run covers only the points near the origin.
    assert np.isfinite(r.run_points[-1].flow).sum() == 3


@pytest.mark.skipif(synth is None, reason="eftcli.simulate.synth not available")
def test_recovers_the_curve_from_simulator_runs_with_noise():
    from eftcli.config import load_system

    cfg = load_system(SYSTEM)
    truth = FlowCurve.thesis_table_4_2()
    amplitudes = [4.5, 4.0, 3.0, 2.0, 1.0]
    runs = [
        synth.flow_run(cfg, truth, amplitude=a, rate=500.0, noise=0.0005, seed=i)
        for i, a in enumerate(amplitudes)
    ]
    r = identify_flow(
        [s.run for s in runs],
        [f"{a:g}in" for a in amplitudes],
        area=AREA,
        spec_flow_gain=cfg.require("servovalve.flow_gain"),
    )
    err = _relative_errors(r, truth)
    assert err.size >= 10
    assert err.max() < 0.015
    assert r.extrapolated[0] and r.extrapolated[-1]


@pytest.mark.skipif(synth is None, reason="eftcli.simulate.synth not available")
def test_fast_noisy_runs_need_the_zero_phase_filter():
    """1000 Hz, noise 0.1 % of each channel's peak: velocity noise swamps the unfiltered
    estimate; an 80-Hz zero-phase filter (about 20x the run frequency) recovers 1.5 %."""
    from eftcli.config import load_system

    cfg = load_system(SYSTEM)
    truth = FlowCurve.thesis_table_4_2()
    amplitudes = [4.5, 4.0, 3.0, 2.0, 1.0]
    runs = [
        synth.flow_run(cfg, truth, amplitude=a, rate=1000.0, cycles=8, noise=0.001, seed=i)
        for i, a in enumerate(amplitudes)
    ]
    names = [f"{a:g}in" for a in amplitudes]
    filtered = identify_flow([s.run for s in runs], names, area=AREA, cutoff_hz=80.0)
    raw = identify_flow([s.run for s in runs], names, area=AREA)
    assert _relative_errors(filtered, truth).max() < 0.015
    assert _relative_errors(raw, truth).max() > _relative_errors(filtered, truth).max()
    assert "80 Hz" in filtered.method


def test_central_differences_orders():
    t = np.arange(0, 1, 0.01)
    y = np.sin(2 * np.pi * 4 * t)
    exact = 2 * np.pi * 4 * np.cos(2 * np.pi * 4 * t)
    e3 = np.max(np.abs(central_difference(y, 0.01, 3) - exact[1:-1]))
    e5 = np.max(np.abs(central_difference(y, 0.01, 5) - exact[2:-2]))
    assert e5 < e3 / 5
    with pytest.raises(OptionError, match="--stencil"):
        central_difference(y, 0.01, 4)


def test_pressure_adds_compressibility_and_leakage_terms():
    n = 200
    t = np.arange(n) * 0.005
    d = 0.5 * np.sin(2 * np.pi * t)
    p = 0.2 * np.cos(2 * np.pi * t)
    run = Run({"displacement": d, "spool": np.zeros(n), "load_pressure": p}, 0.005, {})
    _, q0 = flow_samples(run, area=AREA)
    _, q1 = flow_samples(
        run, area=AREA, pressure="load_pressure", compressibility=0.3182, leakage=5.5
    )
    expected = 0.3182 * central_difference(p, 0.005, 5) + 5.5 * p[2:-2]  # Eq. (3.37)
    np.testing.assert_allclose(q1 - q0, expected, rtol=1e-12, atol=1e-12)
    with pytest.raises(OptionError, match="compressibility"):
        flow_samples(run, area=AREA, pressure="load_pressure")


def test_csv_layout_readable_by_the_flow_table_reader(tmp_path):
    truth = FlowCurve.thesis_table_4_2()
    runs = [analytic_run(truth, p, seed=i) for i, p in enumerate([0.85, 0.3])]
    r = identify_flow(runs, ["big", "small"], area=AREA)
    text = flow_table_csv(r)
    lines = text.splitlines()
    assert lines[0] == "spool,flow,extrapolated,samples,big,small"
    row_08 = lines[1 + 18].split(",")  # spool 0.8: only the big run
    assert row_08[0] == "0.8" and row_08[5] == "" and row_08[4] != ""
    path = write_flow_table(r, tmp_path / "flow.csv")
    curve = read_flow_table(path)
    np.testing.assert_allclose(curve.flow, r.flow, atol=1e-4)
    np.testing.assert_array_equal(curve.extrapolated, r.extrapolated)


def test_not_increasing_is_an_error_unless_flat_allowed():
    per_run = np.array([np.where(CONTROL_POINTS == 0.3, 187.0, 600 * CONTROL_POINTS)])
    per_run[0, np.abs(CONTROL_POINTS) > 0.55] = np.nan
    # 0.2 -> 120, 0.3 -> 187 is fine; make 0.4 smaller than 0.3
    per_run[0, 14] = 150.0
    with pytest.raises(FormatError, match="not strictly increasing between spool 0.3 and 0.4"):
        combine_flow_points(CONTROL_POINTS, per_run)
    flat = np.array([600 * CONTROL_POINTS])
    flat[0, 14] = flat[0, 13]
    with pytest.raises(FormatError, match="--allow-flat"):
        combine_flow_points(CONTROL_POINTS, flat)
    flow, _, _ = combine_flow_points(CONTROL_POINTS, flat, allow_flat=True)
    assert flow[14] == flow[13]


def test_too_little_coverage_and_bad_names():
    only_origin = np.full((1, 21), np.nan)
    only_origin[0, 10] = 0.0
    with pytest.raises(FormatError, match="too few control points"):
        combine_flow_points(CONTROL_POINTS, only_origin)
    truth = FlowCurve.thesis_table_4_2()
    run = analytic_run(truth, 0.5)
    with pytest.raises(OptionError, match="named 'a'"):
        identify_flow([run, run], ["a", "a"], area=AREA)
    with pytest.raises(OptionError, match="--area"):
        identify_flow([run], ["a"], area=-1.0)
    with pytest.raises(OptionError, match="--half-width"):
        identify_flow([run], ["a"], area=AREA, half_width=0.5)


def test_null_flow_is_pinned_to_zero_and_reported():
    """Eq. (3.14): Q(0) = 0.  The runs' own values at the origin are noise (or an LVDT
    offset); the table must not carry them into the inverse used by the compensation."""
    truth = FlowCurve.thesis_table_4_2()
    peaks = [0.85, 0.55, 0.35, 0.15]
    runs = [analytic_run(truth, p, noise=0.002, seed=10 + i) for i, p in enumerate(peaks)]
    names = [f"{p:g}" for p in peaks]
    r = identify_flow(runs, names, area=AREA)
    at_zero = np.array([run.flow[10] for run in r.run_points])
    assert np.all(np.isfinite(at_zero)) and np.any(at_zero != 0.0)
    assert r.flow[10] == 0.0
    assert r.curve.spool_for(0.0) == 0.0  # the inverse is not biased at zero flow
    assert r.null_flow == pytest.approx(at_zero.mean())
    assert r.null_flow_error == pytest.approx(at_zero.std(ddof=1) / 2.0)
    assert r.null_spool_offset == pytest.approx(r.null_flow / r.initial_flow_gain)
    d = r.to_dict()
    assert d["null_flow_kept"] is False and d["null_flow"] == pytest.approx(r.null_flow)
    assert "Q(0) = 0" in r.method
    # The per-run columns keep the runs' own values (Table A3.1 layout).
    row0 = flow_table_csv(r).splitlines()[1 + 10].split(",")
    assert row0[1] == "0.0000" and row0[4] == f"{at_zero[0]:.4f}"
    kept = identify_flow(runs, names, area=AREA, keep_null_flow=True)
    assert kept.flow[10] == pytest.approx(at_zero.mean())
    assert kept.null_flow_kept and "kept" in kept.method
    np.testing.assert_array_equal(np.delete(kept.flow, 10), np.delete(r.flow, 10))


def test_pinned_null_flow_must_still_be_increasing():
    per_run = np.array([600.0 * CONTROL_POINTS - 80.0])  # measured Q(0) = -80, Q(0.1) = -20
    per_run[0, np.abs(CONTROL_POINTS) > 0.55] = np.nan
    flow, _, _ = combine_flow_points(CONTROL_POINTS, per_run, keep_null_flow=True)
    assert flow[10] == -80.0
    with pytest.raises(FormatError, match="between spool 0 and 0.1"):
        combine_flow_points(CONTROL_POINTS, per_run)


def test_reversed_displacement_polarity_is_named():
    truth = FlowCurve.thesis_table_4_2()
    runs = [analytic_run(truth, p, seed=i) for i, p in enumerate([0.75, 0.35])]
    flipped = [
        Run({"displacement": -r.channels["displacement"], "spool": r.channels["spool"]}, r.dt, {})
        for r in runs
    ]
    with pytest.raises(FormatError, match="opposite signs"):
        identify_flow(flipped, ["a", "b"], area=AREA)


def test_spool_in_percent_is_refused_with_the_scale_hint():
    truth = FlowCurve.thesis_table_4_2()
    run = analytic_run(truth, 0.6)
    pct = Run(
        {"displacement": run.channels["displacement"], "spool": 100 * run.channels["spool"]},
        run.dt,
        {},
    )
    with pytest.raises(OptionError, match=r"'spool' reaches 60.*--scale spool="):
        identify_flow([pct], ["pct"], area=AREA)
