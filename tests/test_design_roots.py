"""Brent's method (eftcli.design.roots) against scipy.optimize.brentq, the same method in
another library, and against closed-form roots."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from eftcli.design.roots import brent_root

CASES = [
    (lambda x: x**3 - 2 * x - 5, 2.0, 3.0),  # Wallis's cubic
    (lambda x: math.cos(x) - x, 0.0, 1.0),
    (lambda x: math.exp(x) - 1e3, 0.0, 20.0),
    (lambda x: (x - 0.7) ** 9, 0.0, 1.0),  # flat: interpolation is poor, bisection wins
    (lambda x: math.atan(1e4 * (x - 0.3)), -5.0, 5.0),  # a step-like function
    (lambda x: 1 / (x - 1e-3) - 10, 2e-3, 1.0),  # a pole near the bracket's end
]


@pytest.mark.parametrize("f, a, b", CASES)
def test_same_root_as_scipy_brentq(f, a, b) -> None:
    mine = brent_root(f, a, b, xtol=1e-14, rtol=1e-13)
    ref = brentq(f, a, b, xtol=1e-14, rtol=1e-13, maxiter=500)  # (x - 0.7)^9 needs > 100
    assert abs(mine - ref) <= 2 * (1e-14 + 1e-13 * abs(ref))


def test_closed_form_roots() -> None:
    assert brent_root(lambda x: x * x - 2, 0, 2, xtol=1e-15) == pytest.approx(
        math.sqrt(2), abs=2e-15
    )
    assert brent_root(lambda x: math.sin(x), 3, 4, xtol=1e-15) == pytest.approx(math.pi, abs=4e-15)


def test_an_infinite_value_at_an_end_is_bisected() -> None:
    """loop_limit's function is -inf where no fast root exists."""

    def f(x: float) -> float:
        return -math.inf if x < 0.2 else x - 0.5

    assert brent_root(f, 0.0, 1.0, xtol=1e-13) == pytest.approx(0.5, abs=1e-12)


def test_no_bracket_and_nan_are_refused() -> None:
    with pytest.raises(ValueError, match="same sign"):
        brent_root(lambda x: x * x + 1, -1, 1)
    with pytest.raises(ValueError, match="NaN"):
        brent_root(lambda x: math.nan, 0, 1)
    with pytest.raises(ValueError, match="inside the bracket"):
        brent_root(lambda x: math.nan if 0 < x < 1 else x - 0.5, 0, 1)


def test_an_exact_zero_at_an_end_is_returned() -> None:
    assert brent_root(lambda x: x - 1, 1.0, 2.0) == 1.0


def test_a_python_float_for_numpy_bracket_ends() -> None:
    """The gain grid is numpy's: a numpy float returned made the check's JSON fail."""
    lo, hi = np.geomspace(0.1, 10.0, 3)[:2]
    for a, b in ((lo, hi), (np.float64(1.0), np.float64(2.0))):
        x = brent_root(lambda x: x - 1.0, a, b)
        assert type(x) is float and type(x < 2) is bool


def test_a_sign_change_without_a_root_converges_to_the_jump() -> None:
    assert brent_root(lambda x: -1.0 if x < 0.25 else 1.0, 0, 1, xtol=1e-12) == pytest.approx(
        0.25, abs=1e-12
    )


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(-10, 10, allow_nan=False), min_size=1, max_size=5),
    st.floats(-10, 10, allow_nan=False),
)
def test_polynomial_roots_agree_with_scipy(coeffs, shift) -> None:
    """x -> (x - shift) * (1 + p(x)^2): one simple root at ``shift``."""
    p = np.polynomial.Polynomial(coeffs)

    def f(x: float) -> float:
        return (x - shift) * (1.0 + float(p(x)) ** 2)

    a, b = shift - 3.7, shift + 1.3
    mine = brent_root(f, a, b, xtol=1e-12, rtol=1e-12)
    ref = brentq(f, a, b, xtol=1e-12, rtol=1e-12)
    assert abs(mine - shift) <= 2e-12 + 4e-12 * abs(shift)
    assert abs(mine - ref) <= 4e-12 + 4e-12 * abs(shift)
