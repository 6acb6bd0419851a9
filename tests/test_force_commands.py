"""Effective-force commands: sign and units of P_eff, interpolation, taper, the file format."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import LINE_END_VARIANTS, line_end_variant
from hypothesis import given, settings
from hypothesis import strategies as st

from eftcli.constants import G
from eftcli.data import Trace
from eftcli.errors import FormatError, LimitExceededError, OptionError, OutputExistsError
from eftcli.force_commands import (
    cosine_taper,
    format_command,
    make_command,
    make_sweep,
    read_command,
    resample,
    write_command,
)

GOLDEN = Path(__file__).parent / "golden"


def _record(values, dt=0.02, t0=0.0):
    return Trace(np.asarray(values, float) * G, dt, "in/s^2", name="ground_acceleration", t0=t0)


def test_sign_and_units_of_effective_force():
    # a_g = +0.1 g in the middle: P_eff = -m a_g = -0.04 * 0.1 * 386.1 kip.
    rec = _record([0.0, 0.1, 0.0])
    res = make_command(rec, mass=0.04, dt=0.02)
    assert res.trace.units == "kip"
    np.testing.assert_allclose(res.trace.samples, [0.0, -0.04 * 0.1 * G, 0.0])
    assert res.tapered_start is False and res.tapered_end is False


def test_interpolation_preserves_source_samples_and_is_linear_between():
    rng = np.random.default_rng(1)
    vals = np.concatenate([[0.0], rng.normal(0, 0.1, 50), [0.0]])
    rec = _record(vals, dt=0.02)
    res = make_command(rec, mass=1.0, dt=0.002)
    out = res.trace.samples
    a = rec.samples
    assert res.trace.npts == (vals.size - 1) * 10 + 1  # nine points between samples
    np.testing.assert_array_equal(out[::10], -a)  # source samples exactly on the grid
    for i in range(vals.size - 1):
        seg = out[10 * i : 10 * i + 11]
        np.testing.assert_allclose(seg, -np.linspace(a[i], a[i + 1], 11), rtol=0, atol=1e-12)


def test_grid_is_exact_multiples_of_dt():
    rec = _record(np.sin(np.linspace(0, 3, 101)) * 0.1, dt=0.01)
    t_samples, t0 = resample(rec, 0.002, 0.013, 0.5)
    assert t0 == pytest.approx(0.014)
    assert t_samples.size == int(round((0.5 - 0.014) / 0.002)) + 1


def test_non_dividing_step_interpolates_linearly():
    vals = np.zeros(21)
    vals[1:-1] = np.sin(np.arange(1, 20))  # ends at t = 0.3 s, a multiple of 0.002 s
    rec = _record(vals, dt=0.015)
    res = make_command(rec, mass=1.0, dt=0.002, taper=0.0)
    t = res.trace.times()
    expected = -np.interp(t, rec.times(), rec.samples)
    np.testing.assert_allclose(res.trace.samples, expected, atol=1e-12)


def test_taper_makes_both_ends_exactly_zero():
    vals = np.full(501, 0.2)
    rec = _record(vals, dt=0.02)
    res = make_command(rec, mass=0.04, start=1.0, end=9.0, taper=0.5)
    s = res.trace.samples
    assert s[0] == 0.0 and s[-1] == 0.0
    assert res.tapered_start and res.tapered_end
    # Beyond the taper the command is untouched; within it it rises monotonically.
    n = int(0.5 / 0.002)
    np.testing.assert_allclose(s[n:-n], -0.04 * 0.2 * G)
    assert np.all(np.diff(np.abs(s[: n + 1])) >= 0)
    # No step: the first increment is tiny compared with the level.
    assert abs(s[1]) < 1e-4 * abs(s[n])


def test_cosine_taper_shape():
    w = cosine_taper(11, 0.1, 0.5, True, False)
    np.testing.assert_allclose(w[:6], 0.5 * (1 - np.cos(np.pi * np.arange(6) / 5)))
    assert np.all(w[6:] == 1)


def test_zero_taper_with_nonzero_end_is_refused():
    with pytest.raises(OptionError, match="step"):
        make_command(_record([0.1, 0.2, 0.0]), mass=0.04, taper=0.0)


def test_pga_and_scale():
    rec = _record([0.0, 0.2, -0.4, 0.0])
    res = make_command(rec, mass=0.04, pga=0.3)
    assert res.pga == pytest.approx(0.3)
    assert res.scale == pytest.approx(0.75)
    assert np.max(np.abs(res.trace.samples)) == pytest.approx(0.04 * 0.3 * G)
    res2 = make_command(rec, mass=0.04, scale=2.0)
    assert res2.pga == pytest.approx(0.8)


@pytest.mark.parametrize(
    "kwargs,err,match",
    [
        ({"mass": 0.0}, OptionError, "mass must be positive"),
        ({"mass": -1.0}, OptionError, "mass must be positive"),
        ({"mass": 0.04, "scale": 1.0, "pga": 0.2}, OptionError, "not both"),
        ({"mass": 0.04, "dt": 0.0}, OptionError, "--dt"),
        ({"mass": 0.04, "start": 5.0}, OptionError, "outside the record"),
        ({"mass": 0.04, "end": 99.0}, OptionError, "outside the record"),
        ({"mass": 0.04, "start": 0.04, "end": 0.02}, OptionError, "after --start"),
        ({"mass": 0.04, "scale": -1.0}, OptionError, "--scale"),
        ({"mass": 0.04, "max_force": 1.0}, LimitExceededError, "exceeds --max-force"),
    ],
)
def test_bad_make_command_arguments(kwargs, err, match):
    rec = _record([0.0, 0.2, -0.4, 0.0])
    with pytest.raises(err, match=match):
        make_command(rec, **kwargs)


def test_sweep_formula_and_ends():
    res = make_sweep(0.5, 10.0, 32.0, 0.002)
    t = res.trace.times()
    np.testing.assert_allclose(
        res.trace.samples[:-1], 0.5 * np.sin(2 * np.pi * (10 / 32) * t[:-1] ** 2 / 2)
    )
    assert res.trace.samples[0] == 0.0 and res.trace.samples[-1] == 0.0
    assert not res.tapered_end
    odd = make_sweep(1.0, 10.25, 10.0, 0.002)
    assert odd.tapered_end and odd.trace.samples[-1] == 0.0


def test_golden_command_file(tmp_path):
    """The Appendix 5 layout byte for byte, values compared with a tolerance."""
    res = make_sweep(1.0, 10.0, 0.1, 0.002)
    out = write_command(tmp_path / "sweep.txt", res.trace, res.note())
    got = out.read_text().splitlines()
    want = (GOLDEN / "sweep_small.txt").read_text().splitlines()
    assert len(got) == len(want) == 10 + res.trace.npts
    assert got[0].startswith("#") and got[0] == want[0]
    assert got[1] == want[1] == "51" and float(got[2]) == float(want[2]) == 0.002
    assert all(line == "" for line in got[3:10])
    np.testing.assert_allclose(
        [float(v) for v in got[10:]], [float(v) for v in want[10:]], rtol=1e-9, atol=1e-15
    )


def test_values_keep_seven_significant_digits(tmp_path):
    tr = Trace(np.array([0.0, 1.234567891, -2.3456789e-5, 0.0]), 0.002, "kip")
    text = format_command(tr, "note")
    vals = text.splitlines()[10:]
    assert vals[0] == "0" and vals[-1] == "0"
    assert float(vals[1]) == pytest.approx(1.234567891, rel=1e-9)
    assert float(vals[2]) == pytest.approx(-2.3456789e-5, rel=1e-7)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.floats(-50, 50, allow_nan=False, allow_subnormal=False), min_size=2, max_size=60)
)
def test_write_read_round_trip(tmp_path_factory, values):
    tr = Trace(np.array(values), 0.002, "kip", name="force")
    path = tmp_path_factory.mktemp("cmd") / "c.txt"
    write_command(path, tr, "round trip # note")
    back = read_command(path)
    assert back.npts == tr.npts and back.dt == tr.dt
    np.testing.assert_allclose(back.samples, tr.samples, rtol=1e-9, atol=1e-300)
    assert back.provenance.description == "round trip # note"


def test_write_refuses_overwrite(tmp_path):
    tr = Trace(np.zeros(3), 0.002, "kip")
    p = write_command(tmp_path / "c.txt", tr, "a")
    with pytest.raises(OutputExistsError, match="--force"):
        write_command(p, tr, "b")
    write_command(p, tr, "b", overwrite=True)
    assert read_command(p).provenance.description == "b"


def _cmd(n="3", dt="0.002", blanks=7, values=("0", "1.5", "0"), first="# note"):
    return "\n".join([first, n, dt, *[""] * blanks, *values]) + "\n"


@pytest.mark.parametrize(
    "text,match",
    [
        (_cmd(first="note"), "line 1"),
        (_cmd(n="x"), "line 2"),
        (_cmd(n="1"), "at least 2"),
        (_cmd(dt="-0.002"), "line 3"),
        (_cmd(dt="abc"), "line 3"),
        (_cmd(blanks=6), "N=3 but more values|line 10"),
        (_cmd(values=("0", "abc", "0")), "line 12: not a number"),
        (_cmd(values=("0", "nan", "0")), "line 12: non-finite"),
        (_cmd(values=("0", "1")), "N=3 but the file holds 2"),
        (_cmd(values=("0", "1", "0", "5")), "more values"),
        (_cmd(values=("0", "", "1", "0")), "blank line inside"),
    ],
)
def test_reader_rejects_broken_files(tmp_path, text, match):
    p = tmp_path / "bad.txt"
    p.write_text(text)
    with pytest.raises(FormatError, match=match):
        read_command(p)


def test_reader_accepts_appendix5_example(tmp_path):
    vals = ["0", "3.92699E-06", "1.5708E-05", "-0.125329338", "0"]
    p = tmp_path / "a5.txt"
    p.write_text(_cmd(n="5", values=vals, first="# sinesweep ..."))
    tr = read_command(p)
    assert tr.npts == 5 and tr.dt == 0.002 and tr.units == "kip"
    assert tr.samples[1] == pytest.approx(3.92699e-06)


def test_elcentro_command(elcentro):
    from eftcli.records import read_record

    rec = read_record(elcentro)
    res = make_command(rec, mass=0.0399, dt=0.002)
    assert res.trace.npts == 3999 * 5 + 1
    # P_eff = -m a_g: the peak force has the opposite sign of the peak acceleration.
    a_peak, t_a = rec.peak()
    f_peak, t_f = res.trace.peak()
    assert t_f == pytest.approx(t_a)
    assert f_peak == pytest.approx(-0.0399 * a_peak, rel=1e-12)
    assert res.trace.samples[0] == 0.0 and res.trace.samples[-1] == 0.0


def test_pga_is_reached_even_when_the_taper_covers_the_peak():
    """The taper is applied before scaling: --pga is the peak of the command as played."""
    vals = np.zeros(501)
    vals[5] = 0.4  # the strongest sample lies 0.1 s into the segment, inside the 0.5 s taper
    vals[100:400] = 0.1 * np.sin(np.arange(300) / 5.0)
    res = make_command(_record(vals, dt=0.02), mass=0.04, pga=0.3)
    assert np.max(np.abs(res.trace.samples)) == pytest.approx(0.04 * 0.3 * G, rel=1e-12)
    assert res.pga == pytest.approx(0.3)
    assert res.taper_peak_loss == 0.0  # the first sample is 0: no taper needed here
    vals[0] = 0.05  # now the start must be tapered, and the taper covers the peak at 0.1 s
    res = make_command(_record(vals, dt=0.02), mass=0.04, pga=0.3)
    assert res.tapered_start and res.trace.samples[0] == 0.0
    assert np.max(np.abs(res.trace.samples)) == pytest.approx(0.04 * 0.3 * G, rel=1e-12)
    assert res.taper_peak_loss > 0.5


def test_mass_warnings_compare_the_note_with_the_system_mass(tmp_path):
    from eftcli.force_commands import mass_warnings

    res = make_command(_record([0.0, 0.1, 0.0]), mass=0.0777, dt=0.02)
    path = write_command(tmp_path / "c.txt", res.trace, res.note())
    tr = read_command(path)
    assert mass_warnings(tr, 0.0777) == []
    assert mass_warnings(tr, 0.0777 * 1.005) == []
    (msg,) = mass_warnings(tr, 0.0401)
    assert "0.0777" in msg and "0.0401" in msg
    sweep = make_sweep(0.5, 10.0, 1.0)
    path = write_command(tmp_path / "s.txt", sweep.trace, sweep.note())
    assert mass_warnings(read_command(path), 0.04) == []  # a sweep has no mass to compare


# -- the validation boundary of the reader, and the writer's last line of defence ---------------
_HEAD = "# n\n{n}\n{dt}\n\n\n\n\n\n\n\n"


@pytest.mark.parametrize(
    "text,match",
    [
        (
            _HEAD.format(n="100000000000000000000", dt=0.01) + "0\n1\n0\n",
            r"line 2: N = 1\d+ points; .*at most 2e7",
        ),
        (
            _HEAD.format(n="1e3", dt=0.01) + "0\n1\n0\n",
            r"line 2: number of points must be an integer, got '1e3'",
        ),
        (
            _HEAD.format(n=3, dt=1e308) + "0\n1\n0\n",
            r"line 3: 1e\+308 s is outside 1e-05 to 1 s \(the time step of a lab run",
        ),
        (
            _HEAD.format(n=3, dt=0.01) + "0\n1e308\n0\n",
            r"line 12: force 1e\+308 kip is beyond the physical range \+-1e\+09 kip",
        ),
        (
            _HEAD.format(n=3, dt=0.01) + "0\n" + "x" * 200_000 + "\n0\n",
            r"line 12: not a number: 'x{80}'\.\.\. \(200000 characters\)$",
        ),
        (
            "#" + "n" * 5000 + "\n3\n0.01\n\n\n\n\n\n\n\n0\n1\n0\n",
            r"line 1: the note has 5001 characters",
        ),
    ],
)
def test_reader_refuses_out_of_range_numbers(tmp_path, text, match):
    p = tmp_path / "c.txt"
    p.write_text(text)
    with pytest.raises(FormatError, match=match):
        read_command(p)


@pytest.mark.parametrize("variant", LINE_END_VARIANTS)
def test_reader_takes_a_bom_and_any_line_end(tmp_path, variant):
    data = line_end_variant((_HEAD.format(n=3, dt=0.01) + "0\n1.5\n0\n").encode(), variant)
    p = tmp_path / "c.txt"
    p.write_bytes(data)
    tr = read_command(p)
    assert tr.samples.tolist() == [0.0, 1.5, 0.0] and tr.dt == 0.01


def test_writer_refuses_non_finite_and_out_of_range_forces(tmp_path):
    from eftcli.errors import NonFiniteValueError

    out = tmp_path / "c.txt"
    with pytest.raises(
        NonFiniteValueError,
        match=r"command file .*c.txt: refusing to write a non-finite value \(nan",
    ):
        write_command(out, Trace([0.0, np.nan, 0.0], 0.01, "kip"), "n")
    with pytest.raises(OptionError, match=r"force -1.9e\+70 kip is beyond"):
        write_command(out, Trace([0.0, -1.9e70, 0.0], 0.01, "kip"), "n")
    with pytest.raises(OptionError, match="time step"):
        write_command(out, Trace([0.0, 1.0, 0.0], 5.0, "kip"), "n")
    assert not out.exists()


# -- rate of change and content (eft check's command rows), unusual inputs --------------------
def test_command_content_bernstein_bound_and_energy_share():
    from eftcli.force_commands import command_content

    t = np.arange(0, 2.0 + 1e-9, 0.002)
    for f, jumps in ((10.0, 0), (20.0, 0), (30.0, 1)):
        c = command_content(Trace(2.0 * np.sin(2 * np.pi * f * t), 0.002, "kip"))
        # sampled from a zero crossing, a sine of amplitude A at f changes by A sin(2 pi f dt)
        # in its first step and by at most 2 A sin(pi f dt) in any step
        w = 2 * np.pi * f * 0.002
        assert (
            2.0 * np.sin(w) / 0.002 <= c.max_rate <= 2 * 2.0 * np.sin(w / 2) / 0.002 * (1 + 1e-12)
        )
        assert c.rate_limit == pytest.approx(2 * np.pi * 20.0 * 2.0, rel=5e-3)  # 2 pi f_b peak
        assert (c.jumps > 0) == bool(jumps)
    # a 20 Hz square wave: energy above 20 Hz = 1 - 8/pi^2 (its odd harmonics, closed form)
    sq = np.sign(np.sin(2 * np.pi * 20 * t + 1e-9))
    c = command_content(Trace(sq, 0.002, "kip"))
    assert c.energy_above_band == pytest.approx(1 - 8 / np.pi**2, rel=0.02)
    assert "beyond the band" in c.band_warning("sq.txt") and c.jumps > 0
    s = np.zeros(101)
    s[40:60] = 3.0
    c = command_content(Trace(s, 0.002, "kip"))
    assert (
        c.jumps == 2
        and c.rate_time == pytest.approx(0.080)
        and "jumps at 0.08 s" in (c.jump_warning("x"))
    )


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"mass": 0.04, "scale": 1e5}, "--scale 100000 is beyond 100"),
        ({"mass": 0.04, "pga": 20.0}, "--pga 20 g is beyond 2 g"),
        ({"mass": 15500 / G}, "weight m g = 1.55e\\+04 kip is beyond 1000 kip"),
    ],
    ids=["scale", "pga", "weight"],
)
def test_unusual_inputs_are_refused_unless_allowed(kwargs, match):
    rec = _record([0.0, 0.2, -0.4, 0.0])
    with pytest.raises(OptionError, match=match):
        make_command(rec, **kwargs)
    assert make_command(rec, allow_unusual=True, **kwargs).trace.npts > 0


def test_peak_shortfall_of_a_record_off_the_output_grid():
    # A 0.005 s record: the 0.002 s grid meets its strongest sample (at 0.015 s) only at 0.014
    # and 0.016 s, 20% down the slope either side.
    vals = np.zeros(11)
    vals[3] = 0.3
    res = make_command(_record(vals, dt=0.005), mass=0.04, scale=1.0, taper=0.0)
    assert res.peak_shortfall == pytest.approx(0.2, abs=1e-9)
    on_grid = make_command(_record(vals, dt=0.01), mass=0.04, scale=1.0, taper=0.0)
    assert on_grid.peak_shortfall == 0.0


# the data section as the reader meets it: numbers in many spellings (mostly clean), blanks,
# junk, the line ends str.splitlines knows; N near the number of lines
_CLEAN = ["0", "1.5", "-2.5e-3", "+.5", "7.", "1e5", " 4 ", "\t3"]
_TOKENS = st.sampled_from(_CLEAN * 6 + ["1_0", "nan", "inf", "1.5 2", "x", "", "  ", "1,5"])
_ENDS = st.sampled_from(["\n"] * 8 + ["\r\n"] * 3 + ["\r", "\x0c\n", "\u2028", "\n\n"])


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(_TOKENS, _ENDS), min_size=0, max_size=8), st.sampled_from([-1, 0, 0, 1]))
def test_fast_data_section_agrees_with_the_line_by_line_reader(pairs, dn):
    """The numpy-speed path reads only what the line-by-line reader reads, and the same values;
    anything else falls back to it (so every error still names its line)."""
    from eftcli.force_commands import _plain_values, _values_line_by_line

    n = max(2, len(pairs) + dn)
    body = "".join(tok + end for tok, end in pairs)
    fast = _plain_values(body, n)
    try:
        slow = _values_line_by_line(body.splitlines(), n, Path("c.txt"))
    except FormatError:
        slow = None
    if fast is not None:
        assert slow is not None, f"fast path accepted what the reader rejects: {body!r}"
        np.testing.assert_array_equal(fast, slow)


def test_long_command_read_at_numpy_speed_with_line_numbered_errors(tmp_path):
    """A 200 000-point command reads through the fast path; a bad value deep inside still gets
    its line number from the line-by-line reader."""
    values = np.round(np.sin(np.arange(200_000) * 1e-3), 9)
    tr = Trace(values, 0.002, "kip", name="force")
    p = write_command(tmp_path / "long.txt", tr, "long")
    np.testing.assert_allclose(read_command(p).samples, values, rtol=0, atol=5e-10)
    lines = p.read_text().splitlines()
    lines[150_010] = "1.5kip"
    bad = tmp_path / "bad.txt"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match="line 150011: not a number"):
        read_command(bad)


def test_a_command_file_in_the_campaign_reads_back_with_its_samples(tmp_path: Path) -> None:
    """eft store add of a command file (the commands/ step of a pipeline) as a CommandFile."""
    from eftcli.force_commands import CommandFile, write_command
    from eftcli.store import read_version
    from eftcli.store_import import import_files

    sweep = make_sweep(1.5, 5.0, 4.0, 0.002).trace
    path = tmp_path / "sweep.txt"
    write_command(path, sweep, "a sweep")
    import_files(tmp_path / "c.h5", "commands/sweep", [path])
    back = CommandFile.from_version(read_version(tmp_path / "c.h5", "commands/sweep"))
    peak, t_peak = sweep.peak()
    assert (back.npts, back.dt, back.peak_time) == (sweep.npts, 0.002, t_peak)
    assert back.peak_force == pytest.approx(peak, abs=1e-9)  # the file's 10 digits
    assert back.rms_force == pytest.approx(sweep.rms()) and back.command_note.startswith("a sweep")
    assert np.allclose(back.trace.samples, sweep.samples, atol=1e-9)
    assert back.trace.times()[-1] == pytest.approx(sweep.duration)
