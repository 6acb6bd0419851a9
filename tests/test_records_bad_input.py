"""The bad-input rules of the record readers: ranges, sizes, line numbers, bounded quotes."""

from __future__ import annotations

import pytest
import record_samples as rs
from typer.testing import CliRunner

from eftcli.cli.main import app
from eftcli.errors import QUOTE_LIMIT, FormatError, OptionError
from eftcli.records import read_record
from eftcli.records._parse import MAX_FILE_BYTES

HEADER = (
    "PEER\nEVENT, STATION, 180\nACCELERATION TIME HISTORY IN UNITS OF G\nNPTS=  {n}, DT= {dt} SEC\n"
)


def _at2(tmp_path, values=rs.AT2_VALUES, dt=".0100", name="r.at2", body=None):
    p = tmp_path / name
    p.write_text(
        HEADER.format(n=len(values), dt=dt)
        + (body if body is not None else rs.at2_body(values))
        + "\n"
    )
    return p


def test_value_1e308_is_refused_and_no_command_is_written(tmp_path):
    p = _at2(tmp_path, [0.0, 0.1, 1e308, -0.1, 0.0])
    with pytest.raises(FormatError, match=r"line 5: acceleration 1e\+308 g .* outside \+-10 g"):
        read_record(p)
    out = tmp_path / "cmd.txt"
    res = CliRunner().invoke(
        app, ["make-command", str(p), "--weight", "15.5", "--pga", "0.2", "--out", str(out)]
    )
    assert res.exit_code == 2 and "outside +-10 g" in res.output
    assert not out.exists()


def test_dt_1e308_names_the_line_and_the_range(tmp_path):
    with pytest.raises(FormatError, match=r"line 4: DT 1e\+308 s is outside 1e-05 to 1 s"):
        read_record(_at2(tmp_path, dt="1e308"))


def test_time_column_in_ms_is_not_an_8_hour_command(tmp_path):
    p = tmp_path / "ms.csv"
    p.write_text(
        "time_ms,acc\n" + "\n".join(f"{10 * i},{0.01 * (i % 7 - 3)}" for i in range(3000)) + "\n"
    )
    with pytest.raises(
        FormatError, match=r"line 3: time step of the time column .* 10 s is outside 1e-05 to 1 s"
    ):
        read_record(p, units="g")


def test_record_dt_option_out_of_range(tmp_path):
    p = tmp_path / "one.txt"
    p.write_text("0\n0.1\n-0.1\n0\n")
    with pytest.raises(OptionError, match=r"--record-dt 10 s is outside"):
        read_record(p, units="g", dt=10.0)


def test_200_mb_of_digits_is_refused_before_reading(tmp_path):
    p = tmp_path / "digits.at2"
    with open(p, "wb") as fh:
        fh.write(HEADER.format(n=1, dt=".01").encode())
        chunk = b"1" * 2**20
        for _ in range(200):
            fh.write(chunk)
    assert p.stat().st_size > MAX_FILE_BYTES
    with pytest.raises(FormatError, match=r"200 MB is larger than any ground-motion record"):
        read_record(p)


def test_a_long_bad_line_is_quoted_to_80_characters(tmp_path):
    p = _at2(tmp_path, body="0.1 " + "x" * 100_000)
    with pytest.raises(FormatError) as err:
        read_record(p)
    msg = str(err.value)
    assert "line 5, column 5: not a number" in msg
    assert len(msg) < len(str(p)) + QUOTE_LIMIT + 80 and "(100000 characters)" in msg


def test_npts_of_many_digits(tmp_path):
    p = tmp_path / "r.at2"
    p.write_text(HEADER.replace("{n}", "9" * 5000).format(dt=".01") + "0.1 0.2\n")
    with pytest.raises(
        FormatError, match=r"line 4: NPTS is not an integer: '9999.*\(5000 characters\)"
    ):
        read_record(p)


def test_binary_file(tmp_path):
    p = tmp_path / "r.at2"
    p.write_bytes(b"NPTS= 3, DT= .01\x00\x01\x02")
    with pytest.raises(FormatError, match="binary file"):
        read_record(p)


def test_header_units_disagree_with_units_option(tmp_path):
    with pytest.raises(OptionError, match=r"--units cm/s2 disagrees with the header's units \(g\)"):
        read_record(_at2(tmp_path), units="cm/s2")


@pytest.mark.parametrize(
    "old, new",
    [
        ("with 13 text lines", "with " + "1" * 4400 + " text lines"),  # int() refuses it
        ("follow on  10 lines", "follow on " + "9" * 4400 + " lines"),
        ("Format= (10I8)", "Format= (" + "1" * 4400 + "I8)"),
    ],
)
def test_cosmos_header_counts_of_thousands_of_digits(tmp_path, old, new):
    """Found by make fuzz: a header count of 4,400 digits raised ValueError, not FormatError."""
    text = "\n".join(rs.cosmos_channel(rs.signal(60, peak=80.0), 0.01, 1, "360 Deg")) + "\n"
    assert old in text
    p = tmp_path / "r.V2"
    p.write_text(text.replace(old, new, 1))
    with pytest.raises(FormatError, match=r"r\.V2: line \d+: .*(integer|implausible)"):
        read_record(p)


def test_dmg_data_format_of_thousands_of_digits(tmp_path):
    text = "\n".join(rs.dmg_component(rs.signal(60, peak=40.0), 0.01, 1, "90 Deg")) + "\n"
    p = tmp_path / "r.v2"
    p.write_text(text.replace("(8f10.6)", "(" + "8" * 4400 + "f10.6)", 1))
    with pytest.raises(FormatError, match=r"r\.v2: line 8: implausible Fortran format"):
        read_record(p)
