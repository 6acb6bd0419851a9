"""Maximum controller P gain (Section 4.5, Appendix 3): Routh array, roots, Fig. 7.2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from eftcli.config import from_dict
from eftcli.design.stability import (
    LinearModel,
    characteristic_polynomial,
    design_gain,
    leakage_curve,
    max_p_gain,
    parse_range,
    poles,
    routh_array,
    routh_first_column,
    sign_changes,
)
from eftcli.errors import MissingKeyError, OptionError

# The "System parameters" of the Appendix 3 Mathematica listing (x_vmax = 0.11 in).
APPENDIX3 = {
    "structure": {"mass": 0.0399, "damping": 0.027, "stiffness": 3.9518},
    "actuator": {"area": 12.73, "compressibility": 0.3182, "leakage": 5.5},
    "servovalve": {
        "flow_gain": 1003.0,
        "gain": 0.1,
        "pilot_flow_gain": 0.644,
        "pilot_time_constant": 0.0014,
        "spool_area": 0.3044,
        "lvdt_gain": 90.91,
        "max_stroke": 0.11,
    },
    "controller": {"p_gain": 0.8059, "force_conversion": 0.25},
}
THESIS_PRINTED = 0.711336  # Appendix 3, Solve[d1 == 0, Gp]; Eq. (4.9): G_p <= 0.71
CART = Path(__file__).resolve().parents[1] / "pipelines" / "sdof-cart" / "system.toml"


def cfg(**servovalve):
    data = {t: dict(v) for t, v in APPENDIX3.items()}
    data["servovalve"].update(servovalve)
    return from_dict(data)


def test_characteristic_polynomial_matches_appendix3_coefficients():
    m = LinearModel.from_config(cfg())
    a5, a4, a3, a2, a1, a0 = characteristic_polynomial(m, 0.8)
    A, Av, Ka, Cl, CF, Kv, Kvp, K3, xv, tau = (
        12.73,
        0.3044,
        0.3182,
        5.5,
        0.25,
        1003,
        0.644,
        90.91,
        0.11,
        0.0014,
    )
    mm, c, k, gp = 0.0399, 0.027, 3.9518, 0.8
    # The coefficient expressions printed in the listing (xv^2 there stands for x_vmax).
    assert a5 == pytest.approx(Av * Ka * mm * xv * tau)
    assert a4 == pytest.approx(Av * Ka * mm * xv + Av * c * Ka * xv * tau + Av * Cl * mm * xv * tau)
    assert a1 == pytest.approx(
        A * c * CF * gp * Kv * Kvp
        + Av * Cl * k * xv
        + A**2 * K3 * Kvp * xv
        + c * Cl * K3 * Kvp * xv
        + k * K3 * Ka * Kvp * xv
    )
    assert a0 == pytest.approx(A * CF * gp * k * Kv * Kvp + Cl * k * K3 * Kvp * xv)


@pytest.mark.parametrize("seed", range(30))
def test_routh_sign_changes_count_right_half_plane_roots(seed):
    rng = np.random.default_rng(seed)
    roots = rng.normal(size=5) * 3 + 1j * rng.normal(size=5) * 5
    roots = np.concatenate([roots[:2], roots[:2].conj(), [roots[4].real]])
    coeffs = np.real(np.poly(roots))
    expected = int(np.sum(np.roots(coeffs).real > 0))
    assert sign_changes(routh_first_column(coeffs)) == expected


def test_routh_array_textbook_example():
    # s^3 + s^2 + 2 s + 8: first column 1, 1, -6, 8 -> two roots in the right half-plane.
    table = routh_array([1.0, 1.0, 2.0, 8.0])
    np.testing.assert_allclose(table[:, 0], [1, 1, -6, 8])
    assert sign_changes(table[:, 0]) == 2


def test_max_p_gain_routh_agrees_with_roots():
    r = max_p_gain(cfg())
    assert r.max_p_gain == pytest.approx(r.max_p_gain_roots, rel=1e-9)
    m = LinearModel.from_config(cfg())
    below = max(p.real for p in poles(m, r.max_p_gain * 0.999))
    above = max(p.real for p in poles(m, r.max_p_gain * 1.001))
    assert below < 0 < above
    # The crossing mode is the ~60 Hz servovalve mode (Section 5.1.2: 61 Hz).
    assert 58 < r.crossing_frequency_hz < 65


def test_max_p_gain_against_thesis_printed_value():
    r = max_p_gain(cfg())
    # Within 1% of the printed 0.71 (0.7177 here) ...
    assert abs(r.max_p_gain - THESIS_PRINTED) / THESIS_PRINTED < 0.01
    # ... and x_vmax = 0.11 is what the listing's "xv^2 = 0.11" means: a squared stroke
    # (0.0121) would give a ten times smaller limit.
    assert max_p_gain(cfg(max_stroke=0.11**2)).max_p_gain < 0.1


def _thesis_listing_gains():
    """The listing's own Routh steps, with G_p symbolic (polynomials in G_p)."""
    d0, d1 = LinearModel.from_config(cfg()).polynomials()
    a5, a4, a3, a2, a1, a0 = (Polynomial([d0[i], d1[i]]) for i in range(6))
    b1 = (a4 * a3 - a5 * a2) / a4.coef[0]
    b2 = (a4 * a1 - a5 * a0) / a4.coef[0]
    c1 = b1 * a2 - b2 * a4  # not divided by b1, as in the listing
    d1_listing = c1 * b2 - b1 * a0  # the listing's d1
    d1_true = c1 * b2 - b1 * b1 * a0  # numerator of the correctly scaled d1

    def pos(p):
        r = p.roots()
        return float(np.max(r.real[(abs(r.imag) < 1e-9) & (r.real > 0)]))

    return pos(b1), pos(c1), pos(d1_listing), pos(d1_true)


def test_thesis_listing_reproduced_and_its_last_step_is_mis_scaled():
    g_b1, g_c1, g_d1_listing, g_d1_true = _thesis_listing_gains()
    # The listing's three Solve results are reproduced exactly ...
    assert g_b1 == pytest.approx(0.781878, abs=2e-6)
    assert g_c1 == pytest.approx(0.717729, abs=2e-6)
    assert g_d1_listing == pytest.approx(THESIS_PRINTED, abs=2e-6)
    # ... but its d1 = c1 b2 - b1 c2 misses a factor b1 on the second term (c1 was not
    # divided by b1); the correctly scaled row crosses where the roots do.
    r = max_p_gain(cfg())
    assert g_d1_true == pytest.approx(r.max_p_gain_roots, rel=1e-7)
    assert abs(g_d1_listing - r.max_p_gain_roots) > 1e-3


def test_poles_report_the_servovalve_mode():
    r = max_p_gain(cfg(), p_gain=0.71)
    assert r.stable
    hf = [p for p in r.pole_list() if p.imag > 0 and p.frequency_hz > 40]
    assert len(hf) == 1 and 55 < hf[0].frequency_hz < 65
    assert 0 < hf[0].damping_ratio < 0.01  # lightly damped (Section 5.1.2)
    assert len(r.routh_first_column) == 6 and all(v > 0 for v in r.routh_first_column)
    d = r.to_dict()
    assert {"max_p_gain", "routh_first_column", "poles", "stable"} <= set(d)
    assert all(len(p) == 2 for p in d["poles"])


def test_default_p_gain_from_config_is_unstable_for_appendix3_leakage():
    # Section 4.5: 0.8 was used because the real leakage was larger than 5.5.
    r = max_p_gain(cfg())
    assert r.p_gain == 0.8059 and not r.stable
    assert sign_changes(np.array(r.routh_first_column)) == 2


def test_leakage_curve_increases_fig_7_2():
    c = leakage_curve(cfg(), parse_range("0:12:4"))
    np.testing.assert_allclose(c.leakage, [0, 4, 8, 12])
    assert np.all(np.diff(c.max_p_gain) > 0)
    # At the design leakage of 5.5 the curve passes through the single-point value.
    assert np.interp(5.5, c.leakage, c.max_p_gain) == pytest.approx(
        max_p_gain(cfg()).max_p_gain, rel=0.01
    )
    assert design_gain(cfg(), leakage_range=np.array([5.5])).curve.max_p_gain[0] == pytest.approx(
        max_p_gain(cfg()).max_p_gain, rel=1e-9
    )


def test_parse_range_and_errors():
    assert parse_range("0:12").size == 13
    for bad in ("0-12", "5:1", "0:1:0", "a:b"):
        with pytest.raises(OptionError):
            parse_range(bad)
    with pytest.raises(OptionError):
        LinearModel.from_config(cfg(), leakage=-1.0)
    data = {t: dict(v) for t, v in APPENDIX3.items()}
    del data["servovalve"]["spool_area"]
    with pytest.raises(MissingKeyError, match="spool_area"):
        max_p_gain(from_dict(data))


def test_d_gain_is_left_out_of_the_routh_analysis_as_in_appendix3():
    data = {t: dict(v) for t, v in APPENDIX3.items()}
    data["controller"]["d_gain"] = 0.0002  # 0.2 ms, Section 4.5
    with_d = max_p_gain(from_dict(data))
    without = max_p_gain(cfg())
    # The P-only result (and its array and poles) does not move with G_d ...
    assert with_d.max_p_gain == without.max_p_gain
    assert with_d.routh_first_column == without.routh_first_column
    d = with_d.to_dict()
    assert d["d_gain"] == 0.0002 and d["d_gain_in_model"] is False
    # ... while the PD controller's phase lead at the ~60 Hz mode raises the limit: with
    # 0.2 ms the thesis's 0.8 becomes stable (Section 4.5: "0.8 was used in practice").
    assert with_d.max_p_gain_with_d_gain > 0.8 > without.max_p_gain
    assert without.max_p_gain_with_d_gain == pytest.approx(without.max_p_gain, rel=1e-9)
    # Routh and roots agree on the PD model too.
    m = LinearModel.from_config(cfg()).with_d_gain(0.0002)
    from eftcli.design.stability import max_p_gain_roots, max_p_gain_routh

    assert max_p_gain_routh(m) == pytest.approx(max_p_gain_roots(m), rel=1e-9)
    assert with_d.max_p_gain_with_d_gain == pytest.approx(max_p_gain_roots(m), rel=1e-12)
    # D(s) = D_0 + (G_p + G_d s) D_1: the G_d term is G_d s D_1.
    d0, d1 = LinearModel.from_config(cfg()).polynomials()
    np.testing.assert_allclose(
        characteristic_polynomial(m, 0.5),
        d0 + 0.5 * d1 + 0.0002 * np.append(d1[1:], 0.0),
        rtol=1e-12,
    )


def test_stable_is_the_loop_as_run_and_the_p_only_verdict_is_kept():
    """The cart's 0.8059 is beyond the P-only limit 0.718 (Appendix 3) but within the limit of
    the loop as run (PD controller with G_d = 0.2 ms: Section 4.5's "0.8 was used")."""
    from eftcli.config import load_system

    r = max_p_gain(load_system(CART))
    assert r.max_p_gain == pytest.approx(0.7183, abs=1e-4) and not r.stable_p_only
    assert r.stable and r.loop.limit == pytest.approx(r.max_p_gain_with_d_gain, rel=1e-8)
    d = r.to_dict()
    assert d["stable"] is True and d["stable_p_only"] is False
    assert d["p_gain_limit"] == pytest.approx(0.8746, abs=1e-4)
    assert d["p_gain_margin"] == pytest.approx((0.8746 - 0.8059) / 0.8746, abs=1e-3)
    assert "margin of 7.9%" in d["loop_text"]
    # Fig. 7.2 with the loop as run beside the P-only curve: both rise with the leakage
    c = leakage_curve(load_system(CART), parse_range("4:8:2"))
    assert np.all(np.diff(c.max_p_gain_as_run) > 0)
    assert np.all(c.max_p_gain_as_run > c.max_p_gain)
