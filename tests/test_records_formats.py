"""Every record format reads a small synthetic file written in its documented layout (dt, npts,
units and peak as the header states), every AT2 header style and line ending, components."""

from __future__ import annotations

import numpy as np
import pytest
import record_samples as rs

from eftcli.constants import IN_PER_CM, G
from eftcli.errors import FormatError, OptionError
from eftcli.records import FORMATS, detect_format, read_record, read_records

MM = IN_PER_CM / 10


def _write(tmp_path, name, text, newline="\n"):
    p = tmp_path / name
    p.write_bytes(text.replace("\n", newline).encode("latin-1"))
    return p


def test_knet_scale_factor_offset_and_header_peak(tmp_path):
    rng = np.random.default_rng(1)
    counts = np.round(rng.standard_normal(1000) * 40000 + 1500)
    p = _write(tmp_path, "MYG0041103111446.NS", rs.knet(counts))
    assert detect_format(p) == "knet"
    rec = read_record(p)
    head = dict(rec.provenance.header)
    assert rec.dt == pytest.approx(0.01) and rec.npts == 1000
    assert head["station"] == "MYG004" and head["component"] == "N-S" and head["units"] == "cm/s2"
    stated = float(head["peak"].split()[0])  # Max. Acc. (gal), 3 decimals
    assert abs(rec.peak()[0]) / IN_PER_CM == pytest.approx(stated, abs=6e-4)
    # the recorder offset is removed (the counts' mean is 1500 counts = 0.95 gal)
    assert abs(rec.samples.mean()) < 1e-9
    assert any("offset removed" in h for h in rec.provenance.history)


def test_kiknet_surface_component_from_suffix(tmp_path):
    counts = np.round(rs.signal(400, peak=30000))
    rec = read_record(_write(tmp_path, "IWTH250806140843.EW2", rs.knet(counts, 200, "E-W")))
    assert rec.dt == pytest.approx(0.005)
    assert dict(rec.provenance.header)["component"] == "E-W surface"


def test_cosmos_v2_fixed_columns_that_touch(tmp_path):
    x = rs.signal(250, peak=123.4)
    text = "\n".join(rs.cosmos_channel(x, 0.005, 1, "360 Deg")) + "\n"
    assert any(len(ln) == 80 and "-" in ln[1:] for ln in text.splitlines())  # touching values
    p = _write(tmp_path, "CE24389.V2", text)
    assert detect_format(p) == "cosmos"
    rec = read_record(p)
    head = dict(rec.provenance.header)
    assert rec.dt == pytest.approx(0.005) and rec.npts == 250
    assert head["component"] == "360 Deg" and head["station"] == "CE-24389"
    np.testing.assert_allclose(rec.samples / IN_PER_CM, np.round(x, 5), atol=1e-9)
    assert abs(rec.peak()[0]) / IN_PER_CM == pytest.approx(
        abs(float(head["peak"].split()[0])), rel=1e-5
    )


def test_cosmos_v2c_several_channels_ask_for_component(tmp_path):
    chans = [(1, "360 Deg"), (2, "90 Deg"), (3, "Up")]
    xs = [rs.signal(160, peak=50 + 10 * c, seed=c) for c, _ in chans]
    text = "\n".join(
        ln for (c, d), x in zip(chans, xs, strict=True) for ln in rs.cosmos_channel(x, 0.01, c, d)
    )
    p = _write(tmp_path, "CE24389.V2c", text + "\n")
    assert len(read_records(p)) == 3
    with pytest.raises(OptionError, match=r"3 components \(360 Deg, 90 Deg, Up\).*--component"):
        read_record(p)
    rec = read_record(p, component="90 deg")
    assert abs(rec.peak()[0]) / IN_PER_CM == pytest.approx(70, rel=1e-5)
    assert read_record(p, component="3").peak() == read_record(p, component="Up").peak()


def test_dmg_v2_three_components_with_velocity_and_displacement(tmp_path):
    dirs = ["360 Deg", "Up", "90 Deg"]
    xs = [rs.signal(200, dt=0.005, peak=40 + i, seed=i) for i in range(3)]
    lines = [ln for i, x in enumerate(xs) for ln in rs.dmg_component(x, 0.005, i + 1, dirs[i])]
    p = _write(tmp_path, "24389.v2", "\n".join(lines) + "\n")
    assert detect_format(p) == "dmg"
    traces = read_records(p)
    assert [t.units for t in traces] == ["in/s^2", "in/s", "in"] * 3
    rec = read_record(p, component="Up")
    head = dict(rec.provenance.header)
    assert rec.dt == pytest.approx(0.005) and rec.npts == 200 and head["units"] == "cm/s2"
    assert abs(rec.peak()[0]) / IN_PER_CM == pytest.approx(
        abs(float(head["peak"].split()[0])), abs=6e-4
    )


def test_smc_fortran_e_columns(tmp_path):
    x = rs.signal(300, peak=-250.0)
    p = _write(tmp_path, "TST1.smc", rs.smc(x, 200.0, horizontal=270))
    rec = read_record(p)
    head = dict(rec.provenance.header)
    assert rec.dt == pytest.approx(0.005) and rec.npts == 300
    assert head["component"] == "270 Deg" and head["station"] == "TST1" and head["units"] == "cm/s2"
    np.testing.assert_allclose(rec.samples / IN_PER_CM, x, rtol=1e-3, atol=1e-6)


def test_esm_header_step_is_authoritative(tmp_path):
    x = rs.signal(500, dt=0.005, peak=321.0)
    p = _write(tmp_path, "IT.TST..HNE.D.20000101.000000.C.ACC.ASC", rs.esm(x, 0.005))
    rec = read_record(p)
    head = dict(rec.provenance.header)
    assert rec.dt == 0.005 and rec.npts == 500 and head["component"] == "HNE"
    assert abs(rec.peak()[0]) / IN_PER_CM == pytest.approx(float(head["peak"].split()[0]))
    with pytest.raises(
        OptionError, match=r"--record-dt 0.01 s disagrees with the header's SAMPLING_INTERVAL_S"
    ):
        read_record(p, dt=0.01)


def test_esm_velocity_is_read_as_velocity(tmp_path):
    x = rs.signal(100, peak=12.0)
    rec = read_record(_write(tmp_path, "v.ASC", rs.esm(x, 0.01, "VELOCITY", "cm/s")))
    assert rec.units == "in/s" and rec.name == "ground_velocity"


def test_geonet_v2a_three_components(tmp_path):
    comps = ["S00W", "N90E", "Up"]
    xs = [rs.signal(230, dt=0.005, peak=2000.0 + 100 * i, seed=i) for i in range(3)]
    lines = [ln for c, x in zip(comps, xs, strict=True) for ln in rs.geonet_component(x, 0.005, c)]
    p = _write(tmp_path, "20000101_000000_TSTS.V2A", "\n".join(lines) + "\n")
    traces = read_records(p)
    assert len(traces) == 9
    rec = read_record(p, component="N90E")
    assert rec.dt == pytest.approx(0.005) and rec.npts == 230
    assert dict(rec.provenance.header)["units"] == "mm/s2"
    assert abs(rec.peak()[0]) / MM == pytest.approx(2100.0, abs=0.006)


# -- AT2 header styles and line endings: excerpts of the layouts found in real files ----------
LEGACY = "PEER STRONG MOTION DATABASE RECORD\nEVENT, STATION, 180\nACCELERATION TIME HISTORY IN UNITS OF G\nNPTS=  {n}, DT= .01000 SEC\n"
# older headers: three extra lines before NPTS (on line 7), keys in the other order
LINE7 = (
    "PEER NGA STRONG MOTION DATABASE RECORD\nEVENT, 1/1/1999, STATION, 090\n"
    "ACCELERATION TIME SERIES IN UNITS OF G\nPROCESSED BY: TEST\nFILTER: HP 0.1 HZ\n"
    "COMMENT LINE\nDT= .0050 SEC, NPTS=  {n}\n"
)
UNITS_ARE = (
    "Time series from a test\nEVENT, STATION, UP\nThe units are (g)\n{n}    0.0100    NPTS, DT\n"
)


@pytest.mark.parametrize(
    "header,dt",
    [(LEGACY, 0.01), (LINE7, 0.005), (UNITS_ARE, 0.01)],
    ids=["legacy", "line7", "units-are"],
)
@pytest.mark.parametrize(
    "newline", ["\n", "\r\n", "\r", "\r\r\n"], ids=["LF", "CRLF", "CR", "CRCRLF"]
)
@pytest.mark.parametrize("bom", [False, True], ids=["", "BOM"])
def test_at2_styles_line_ends_and_bom(tmp_path, header, dt, newline, bom):
    text = header.format(n=len(rs.AT2_VALUES)) + rs.at2_body() + "\n"
    p = _write(tmp_path, "r.at2", text, newline)
    if bom:
        p.write_bytes(b"\xef\xbb\xbf" + p.read_bytes())
    rec = read_record(p)
    assert rec.npts == len(rs.AT2_VALUES) and rec.dt == pytest.approx(dt)
    np.testing.assert_allclose(rec.samples, np.array(rs.AT2_VALUES) * G, rtol=1e-7)


def test_crcrlf_line_numbers_are_the_editor_lines(tmp_path):
    p = _write(tmp_path, "r.at2", LEGACY.format(n=4) + "0.1 0.2\n0.3 x4\n", "\r\r\n")
    with pytest.raises(FormatError, match=r"line 6, column 5"):
        read_record(p)


def test_velocity_at2_is_named_as_such(tmp_path):
    text = (
        LEGACY.format(n=7)
        .replace("ACCELERATION", "VELOCITY")
        .replace("UNITS OF G", "UNITS OF CM/S")
    )
    rec = read_record(_write(tmp_path, "r.VT2", text + rs.at2_body() + "\n"))
    assert rec.units == "in/s" and rec.name == "ground_velocity"


@pytest.mark.parametrize(
    "phrase,factor",
    [
        ("IN UNITS OF CM/SEC/SEC", IN_PER_CM),
        ("IN UNITS OF M/S^2", 100 * IN_PER_CM),
        ("UNITS: in/s2", 1.0),
    ],
)
def test_at2_unit_phrases(tmp_path, phrase, factor):
    text = LEGACY.format(n=7).replace("IN UNITS OF G", phrase) + rs.at2_body() + "\n"
    rec = read_record(_write(tmp_path, "r.at2", text))
    np.testing.assert_allclose(rec.samples, np.array(rs.AT2_VALUES) * factor)


def test_registry_lists_every_format():
    assert set(FORMATS) == {"knet", "cosmos", "esm", "dmg", "geonet", "smc", "at2", "text"}
