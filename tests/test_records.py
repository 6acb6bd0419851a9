"""Ground-motion readers: the three AT2 header styles, units, text/CSV, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eftcli.constants import IN_PER_CM, IN_PER_M, G
from eftcli.errors import EftError, FormatError, OptionError, UnknownFormatError
from eftcli.records import read_record
from eftcli.records.at2 import write_at2
from eftcli.records.synthetic import synthetic_record

VALUES = [0.001, -0.002, 0.0035, -0.004, 0.005, -0.006, 0.007]


def _body(values, per_line=5):
    return "\n".join(
        "".join(f"{v:15.7E}" for v in values[i : i + per_line])
        for i in range(0, len(values), per_line)
    )


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


LEGACY = "PEER STRONG MOTION DATABASE RECORD\nEVENT, STATION, 180\nACCELERATION TIME HISTORY IN UNITS OF G\nNPTS=  {n}, DT= .01000 SEC\n"
NGA = "PEER NGA STRONG MOTION DATABASE RECORD\nEVENT, STATION, 090\nACCELERATION TIME SERIES IN UNITS OF G\nNPTS=  {n}, DT=   .0050 SEC,\n"
OLD = "PEER STRONG MOTION DATABASE RECORD\nEVENT, STATION\nACCELERATION TIME HISTORY IN UNITS OF G\n  {n}    0.0100    NPTS, DT\n"


@pytest.mark.parametrize("header,dt", [(LEGACY, 0.01), (NGA, 0.005), (OLD, 0.01)])
def test_three_header_styles(tmp_path, header, dt):
    p = _write(tmp_path, "r.at2", header.format(n=len(VALUES)) + _body(VALUES) + "\n")
    rec = read_record(p)
    assert rec.npts == len(VALUES)
    assert rec.dt == pytest.approx(dt)
    assert rec.units == "in/s^2"
    np.testing.assert_allclose(rec.samples, np.array(VALUES) * G, rtol=1e-7)
    assert rec.provenance.sha256 and len(rec.provenance.sha256) == 64


def test_header_units_cm(tmp_path):
    text = LEGACY.format(n=3).replace("UNITS OF G", "UNITS OF CM/SEC/SEC") + _body([1.0, -2.0, 3.0])
    rec = read_record(_write(tmp_path, "cm.at2", text))
    np.testing.assert_allclose(rec.samples, np.array([1.0, -2.0, 3.0]) * IN_PER_CM)


def test_touching_fortran_values_and_d_exponent(tmp_path):
    text = LEGACY.format(n=3) + "-.6403182E-02-.6028715E-02  .5304162D-03\n"
    rec = read_record(_write(tmp_path, "t.at2", text))
    np.testing.assert_allclose(rec.samples / G, [-0.006403182, -0.006028715, 0.0005304162])


def test_real_elcentro(elcentro):
    rec = read_record(elcentro)
    assert rec.npts == 4000 and rec.dt == pytest.approx(0.01)
    peak, t = rec.peak()
    # The 1940 El Centro 180 component: PGA about 0.31 g near 2.1 s.
    assert abs(peak) / G == pytest.approx(0.313, abs=0.005)
    assert 1.5 < t < 3.0
    assert "IMPERIAL VALLEY" in rec.provenance.description


@pytest.mark.parametrize(
    "text,match",
    [
        ("A\nB\nUNITS OF G\nnothing here\n 0.1 0.2\n", "no NPTS and DT"),
        (LEGACY.format(n=5) + _body([0.1, 0.2, 0.3]), r"NPTS=5 \(line 4\) but the file holds 3"),
        (LEGACY.format(n=3) + "0.1 abc 0.3\n", "not a number"),
        (LEGACY.format(n=3) + "0.1 nan 0.3\n", "not a number"),
        (
            LEGACY.format(n=3).replace(".01000", "0.0000") + _body([0.1, 0.2, 0.3]),
            "DT 0 s is outside 1e-05 to 1 s",
        ),
        (
            LEGACY.format(n=3).replace("UNITS OF G", "UNITS OF FURLONGS") + "0.1 0.2 0.3\n",
            "unrecognised units",
        ),
        (
            LEGACY.format(n=3).replace("IN UNITS OF G", "") + "0.1 0.2 0.3\n",
            "does not state the units",
        ),
    ],
)
def test_bad_at2(tmp_path, text, match):
    with pytest.raises(FormatError, match=match):
        read_record(_write(tmp_path, "bad.at2", text))


def test_bad_at2_names_line_and_column(tmp_path):
    p = _write(tmp_path, "bad.at2", LEGACY.format(n=4) + "0.1 0.2\n0.3 x4\n")
    with pytest.raises(FormatError, match=r"line 6, column 5"):
        read_record(p)


def test_text_one_column_needs_dt_and_units(tmp_path):
    p = _write(tmp_path, "a.txt", "0.0\n0.1\n-0.2\n0.0\n")
    with pytest.raises(OptionError, match="--units"):
        read_record(p, dt=0.02)
    with pytest.raises(OptionError, match="--record-dt"):
        read_record(p, units="g")
    rec = read_record(p, units="m/s2", dt=0.02)
    assert rec.dt == 0.02
    np.testing.assert_allclose(rec.samples, np.array([0, 0.1, -0.2, 0]) * IN_PER_M)


def test_csv_time_and_acceleration_with_header(tmp_path):
    p = _write(tmp_path, "a.csv", "time,acc\n0.00,0.0\n0.02,1.0\n0.04,-1.0\n0.06,0.0\n")
    rec = read_record(p, units="ft/s2")
    assert rec.dt == pytest.approx(0.02)
    np.testing.assert_allclose(rec.samples, [0, 12, -12, 0])


@pytest.mark.parametrize(
    "text,match",
    [
        ("0,0\n0.02,1\n0.05,2\n0.06,0\n", "not uniformly spaced"),
        ("0,0\n0.02,1\n0.02,2\n", "not increasing"),
        ("0,0\n0.02,1,3\n", "expected 2 columns"),
        ("0,0\n0.02,x\n", "not a number"),
        ("0,0\n", "at least 2 samples"),
    ],
)
def test_bad_text(tmp_path, text, match):
    with pytest.raises(FormatError, match=match):
        read_record(_write(tmp_path, "b.csv", text), units="g")


def test_missing_file_and_unknown_format(tmp_path):
    with pytest.raises(EftError, match="no such file"):
        read_record(tmp_path / "nope.at2")
    p = _write(tmp_path, "x.bin", "hello world\nthis is prose\nnot numbers\n")
    with pytest.raises(UnknownFormatError, match=r"at2 \(PEER AT2\), text"):
        read_record(p)
    with pytest.raises(UnknownFormatError, match="supported"):
        read_record(p, format="segy")


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-2.0, 2.0, allow_nan=False, allow_subnormal=False), min_size=2, max_size=40),
    st.sampled_from([0.005, 0.01, 0.02]),
)
def test_at2_round_trip(tmp_path_factory, values, dt):
    """Writing then reading an AT2 file returns the same accelerations (8 significant digits)."""
    from eftcli.data import Trace

    path = tmp_path_factory.mktemp("rt") / "r.at2"
    tr = Trace(np.array(values) * G, dt, "in/s^2")
    write_at2(str(path), tr, ("HEADER 1", "HEADER 2"))
    back = read_record(path)
    assert back.npts == len(values) and back.dt == pytest.approx(dt)
    np.testing.assert_allclose(back.samples, tr.samples, rtol=1e-7, atol=1e-12 * G)


def test_synthetic_record_properties():
    rec = synthetic_record(duration=20.0, dt=0.01, pga=0.25, seed=7)
    assert rec.samples[0] == 0.0 and rec.samples[-1] == 0.0
    assert np.max(np.abs(rec.samples)) / G == pytest.approx(0.25)
    again = synthetic_record(duration=20.0, dt=0.01, pga=0.25, seed=7)
    np.testing.assert_array_equal(rec.samples, again.samples)
    # Strong motion energy lies between 0.5 and 8 Hz.
    f = np.fft.rfftfreq(rec.npts, rec.dt)
    p = np.abs(np.fft.rfft(rec.samples)) ** 2
    assert p[(f > 0.5) & (f < 8)].sum() / p.sum() > 0.8
