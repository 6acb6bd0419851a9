"""Lab-run reader: CSV and HDF5 runs, checks of the time base, NaNs, scaling, provenance."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from conftest import LINE_END_VARIANTS, line_end_variant

from eftcli.errors import FormatError, InputFileError, OptionError
from eftcli.runs import parse_scale, read_run, read_table


def _write_csv(path, header, rows):
    lines = [",".join(header)] + [",".join(str(v) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _uniform(path, n=40, dt=0.005, t0=0.0):
    t = t0 + np.arange(n) * dt
    rows = [(f"{ti:.6f}", f"{np.sin(ti):.6f}", f"{2.0 * np.cos(ti):.6f}") for ti in t]
    return _write_csv(path, ["time", "displacement", "spool [V]"], rows)


def test_csv_run_channels_rate_units_and_provenance(tmp_path):
    p = _uniform(tmp_path / "run.csv", t0=1.5)
    run = read_run(p)
    assert set(run.channels) == {"displacement", "spool"}
    assert run.dt == pytest.approx(0.005, rel=1e-9)
    assert run.rate == pytest.approx(200.0)
    assert run.t0 == pytest.approx(1.5)
    assert run.npts == 40
    assert run.units["displacement"] == "in"  # default by channel name
    assert run.units["spool"] == "V"  # unit from the header
    assert run.provenance.sha256 == hashlib.sha256(p.read_bytes()).hexdigest()
    assert run.provenance.source == str(p)
    np.testing.assert_allclose(
        run.channels["displacement"], np.sin(1.5 + np.arange(40) * 0.005), atol=1e-6
    )


def test_scale_converts_volts_and_is_recorded(tmp_path):
    p = _uniform(tmp_path / "run.csv")
    raw = read_run(p)
    run = read_run(p, scale=parse_scale(["spool=0.1"]))
    np.testing.assert_allclose(run.channels["spool"], 0.1 * raw.channels["spool"])
    assert run.units["spool"] == "fraction"
    assert "spool scaled by 0.1" in run.provenance.history
    with pytest.raises(OptionError, match="no column 'valve'"):
        read_run(p, scale={"valve": 2.0})


@pytest.mark.parametrize("item", ["spool", "=2", "spool=abc", "spool=0", "spool=inf"])
def test_parse_scale_rejects_bad_items(item):
    with pytest.raises(OptionError, match="--scale"):
        parse_scale([item])


def test_parse_scale_rejects_repeated_column():
    with pytest.raises(OptionError, match="twice"):
        parse_scale(["a=1", "a=2"])


def test_missing_time_column_names_the_option(tmp_path):
    p = _write_csv(tmp_path / "r.csv", ["t", "x"], [(i * 0.01, i) for i in range(30)])
    with pytest.raises(FormatError, match="no time column 'time'"):
        read_run(p)
    assert read_run(p, time="t").dt == pytest.approx(0.01)


def test_duplicated_time_names_the_line(tmp_path):
    rows = [(i * 0.01, i) for i in range(30)]
    rows[10] = (rows[9][0], 10)
    p = _write_csv(tmp_path / "r.csv", ["time", "x"], rows)
    with pytest.raises(FormatError, match=r"line 12: duplicated time"):
        read_run(p)


def test_decreasing_time(tmp_path):
    rows = [(i * 0.01, i) for i in range(30)]
    rows[5] = (0.001, 5)
    p = _write_csv(tmp_path / "r.csv", ["time", "x"], rows)
    with pytest.raises(FormatError, match="decreasing time"):
        read_run(p)


def test_gap_in_time(tmp_path):
    rows = [(i * 0.01 + (0.05 if i >= 20 else 0.0), i) for i in range(40)]
    p = _write_csv(tmp_path / "r.csv", ["time", "x"], rows)
    with pytest.raises(FormatError, match=r"line 22: gap of 0.06 s"):
        read_run(p)


def test_irregular_sampling(tmp_path):
    rows = [(i * 0.01 + (0.003 if i % 2 else 0.0), i) for i in range(40)]
    p = _write_csv(tmp_path / "r.csv", ["time", "x"], rows)
    with pytest.raises(FormatError, match="irregular sampling"):
        read_run(p)


def test_nan_is_an_error_and_drop_nan_trims_only_the_ends(tmp_path):
    rows = [[f"{i * 0.01:.2f}", str(i)] for i in range(40)]
    rows[0][1] = "nan"
    rows[39][1] = ""
    p = _write_csv(tmp_path / "r.csv", ["time", "x"], rows)
    with pytest.raises(FormatError, match=r"line 2, column 'x': missing value"):
        read_run(p)
    run = read_run(p, drop_nan=True)
    assert run.npts == 38
    assert run.t0 == pytest.approx(0.01)
    assert any("dropped 2" in h for h in run.provenance.history)
    rows[20][1] = "NaN"
    p2 = _write_csv(tmp_path / "r2.csv", ["time", "x"], rows)
    with pytest.raises(FormatError, match=r"line 22, column 'x': missing value.*start and end"):
        read_run(p2, drop_nan=True)


def test_too_short_run(tmp_path):
    p = _write_csv(tmp_path / "r.csv", ["time", "x"], [(i * 0.01, i) for i in range(5)])
    with pytest.raises(FormatError, match="too short: 5 samples"):
        read_run(p)


def test_non_numeric_cell_and_ragged_row(tmp_path):
    rows = [(i * 0.01, i) for i in range(30)]
    p = _write_csv(tmp_path / "r.csv", ["time", "x"], rows)
    text = p.read_text().splitlines()
    text[7] = "0.06,abc"
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(FormatError, match=r"line 8, column 'x': 'abc' is not a number"):
        read_run(p)
    text[7] = "0.06,1,2"
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(FormatError, match="line 8: 3 values, header has 2"):
        read_run(p)


def test_header_required_and_file_must_exist(tmp_path):
    p = _write_csv(tmp_path / "r.csv", ["0.0", "1.0"], [(i * 0.01, i) for i in range(30)])
    with pytest.raises(FormatError, match="expected a header row"):
        read_run(p)
    with pytest.raises(InputFileError, match="no such file"):
        read_run(tmp_path / "missing.csv")
    empty = tmp_path / "empty.csv"
    empty.write_text("# only a comment\n")
    with pytest.raises(FormatError, match="empty file"):
        read_run(empty)


def test_required_channel_missing(tmp_path):
    p = _uniform(tmp_path / "run.csv")
    with pytest.raises(OptionError, match="no channel 'velocity'"):
        read_run(p, require=["velocity"])


def test_hdf5_run_with_time_dataset_and_with_rate_attribute(tmp_path):
    h5py = pytest.importorskip("h5py")
    n = 50
    t = 2.0 + np.arange(n) * 0.001
    p = tmp_path / "run.h5"
    with h5py.File(p, "w") as fh:
        fh["time"] = t
        fh["spool"] = np.linspace(0, 0.5, n)
        fh["spool"].attrs["units"] = "fraction"
        fh["valve_command"] = np.linspace(0, 5, n)
    run = read_run(p)
    assert run.dt == pytest.approx(0.001)
    assert run.t0 == pytest.approx(2.0)
    assert run.units == {"spool": "fraction", "valve_command": "V"}
    assert run.provenance.sha256 == hashlib.sha256(p.read_bytes()).hexdigest()
    p2 = tmp_path / "rate.h5"
    with h5py.File(p2, "w") as fh:
        fh.attrs["rate"] = 500.0
        fh["displacement"] = np.zeros(n)
    assert read_run(p2).dt == pytest.approx(0.002)
    p3 = tmp_path / "none.h5"
    with h5py.File(p3, "w") as fh:
        fh["displacement"] = np.zeros(n)
    with pytest.raises(FormatError, match="no 'time' dataset"):
        read_run(p3)
    bad = tmp_path / "bad.h5"
    bad.write_text("not hdf5")
    with pytest.raises(FormatError, match="not a readable HDF5"):
        read_run(bad)


def test_read_table_for_static_tests(tmp_path):
    p = _write_csv(
        tmp_path / "s.csv", ["displacement", "force"], [(x, 4 * x) for x in range(-3, 4)]
    )
    tab = read_table(p, require=["displacement", "force"])
    np.testing.assert_allclose(tab.column("force"), 4 * tab.column("displacement"))
    assert tab.units == {"displacement": "in", "force": "kip"}
    with pytest.raises(OptionError, match="no column 'load'"):
        tab.column("load")
    bad = _write_csv(tmp_path / "b.csv", ["displacement", "force"], [(1, 2), (2, ""), (3, 4)])
    with pytest.raises(FormatError, match="line 3, column 'force': missing value"):
        read_table(bad)


def test_drop_nan_says_how_many_rows_and_which_lines(tmp_path):
    rows = [[f"{i * 0.01:.2f}", str(i)] for i in range(40)]
    for i in (0, 1, 2, 39):
        rows[i][1] = ""
    p = _write_csv(tmp_path / "r.csv", ["time", "x"], rows)
    run = read_run(p, drop_nan=True)
    assert run.npts == 36
    (step,) = [h for h in run.provenance.history if "drop-nan" in h]
    assert "dropped 4 incomplete row(s) of 40" in step
    assert "3 at the start (line 2 to 4)" in step and "1 at the end (line 41)" in step
    # An interior NaN is never dropped, even with drop_nan.
    rows[1][1] = rows[2][1] = rows[0][1] = rows[39][1] = "0"
    rows[17][1] = ""
    p2 = _write_csv(tmp_path / "r2.csv", ["time", "x"], rows)
    with pytest.raises(FormatError, match=r"r2.csv: line 19, column 'x': missing value"):
        read_run(p2, drop_nan=True)


def test_declared_units_must_match_the_analysis_unless_scaled(tmp_path):
    t = np.arange(40) * 0.005
    rows = [(f"{ti:.3f}", f"{25.4 * np.sin(ti):.5f}", f"{np.cos(ti):.5f}") for ti in t]
    p = _write_csv(tmp_path / "mm.csv", ["time", "displacement [mm]", "spool [V]"], rows)
    want = {"displacement": "in", "spool": "fraction"}
    with pytest.raises(
        FormatError, match=r"mm.csv: column 'displacement' is recorded in 'mm'.*--scale"
    ):
        read_run(p, units=want)
    with pytest.raises(FormatError, match=r"column 'spool' is recorded in 'V'"):
        read_run(p, units=want, scale={"displacement": 1 / 25.4})
    run = read_run(p, units=want, scale={"displacement": 1 / 25.4, "spool": 0.1})
    assert run.units == {"displacement": "in", "spool": "fraction"}
    np.testing.assert_allclose(run.channels["displacement"], np.sin(t), atol=1e-6)
    # Other spellings of the same unit, and undeclared units, are accepted.
    q = _write_csv(tmp_path / "ok.csv", ["time (sec)", "displacement (inches)", "spool"], rows)
    assert read_run(q, units=want).units["displacement"] == "inches"
    rows_ms = [(f"{1e3 * ti:.1f}", d, v) for (_, d, v), ti in zip(rows, t, strict=True)]
    ms = _write_csv(tmp_path / "ms.csv", ["time [ms]", "displacement", "spool"], rows_ms)
    with pytest.raises(FormatError, match=r"time column 'time' is in 'ms'; it must be in s"):
        read_run(ms)
    # A time column in ms is converted with --scale time=0.001.
    run_ms = read_run(ms, scale={"time": 1e-3})
    assert run_ms.dt == pytest.approx(0.005)
    assert any("time scaled" in h for h in run_ms.provenance.history)
    static = _write_csv(tmp_path / "static.csv", ["displacement", "force [kN]"], [(1, 2)] * 4)
    with pytest.raises(FormatError, match=r"column 'force' is recorded in 'kN'"):
        read_table(static, units={"displacement": "in", "force": "kip"})


# -- the validation boundary -------------------------------------------------------------------
@pytest.mark.parametrize("variant", LINE_END_VARIANTS)
def test_bom_and_any_line_end(tmp_path, variant):
    p = _uniform(tmp_path / "run.csv")
    p.write_bytes(line_end_variant(p.read_bytes(), variant))
    run = read_run(p)
    assert set(run.channels) == {"displacement", "spool"} and run.npts == 40


def test_a_field_longer_than_the_csv_limit_is_a_number_out_of_range(tmp_path):
    p = _uniform(tmp_path / "run.csv")
    lines = p.read_text().splitlines()
    lines[3] = "1" * 131073 + ",0,0"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match=r"line 4, column 'time': infinite value"):
        read_run(p)
    lines[3] = '"' + "1" * 131073 + '",0,0'
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match=r"line 4: not a CSV row \(field larger than field limit"):
        read_run(p)


def test_values_beyond_the_physical_range_of_their_unit(tmp_path):
    rows = [(f"{0.01 * k:.2f}", "1e308" if k == 5 else "0.5", "0.1") for k in range(40)]
    p = _write_csv(tmp_path / "r.csv", ["time", "displacement", "spool"], rows)
    with pytest.raises(
        FormatError,
        match=r"line 7, column 'displacement': 1e\+308 in is beyond the physical range \+-1000 in",
    ):
        read_run(p)
    static = _write_csv(tmp_path / "s.csv", ["displacement", "force"], [(1, 2), (2, 1e308), (3, 4)])
    with pytest.raises(FormatError, match=r"line 3, column 'force': 1e\+308 kip is beyond"):
        read_table(static)
    slow = _write_csv(
        tmp_path / "t.csv", ["time", "displacement"], [(10.0 * k, 0.1) for k in range(20)]
    )
    with pytest.raises(
        FormatError, match=r"time column .time.: 10 s is outside 1e-05 to 1 s \(the time step"
    ):
        read_run(slow)


@pytest.mark.parametrize(
    "build,match",
    [
        (
            lambda f, n: f.create_dataset("displacement", data=np.array(["a"] * n, dtype="S3")),
            r"dataset 'displacement' holds \|S3 values, not numbers",
        ),
        (
            lambda f, n: f.create_dataset(
                "displacement", data=np.zeros(n, dtype=[("a", "f8"), ("b", "i4")])
            ),
            r"holds .* values, not numbers",
        ),
        (
            lambda f, n: f.create_dataset(
                "displacement", (n,), dtype=__import__("h5py").vlen_dtype(np.float64)
            ),
            r"holds object values, not numbers",
        ),
        (
            lambda f, n: f.create_dataset("displacement", data=np.zeros(n, dtype=complex)),
            r"holds complex128 values",
        ),
        (
            lambda f, n: f.attrs.update({"rate": 0}),
            r"root attribute 'rate' \(Hz\) must be a positive number",
        ),
        (lambda f, n: f.attrs.update({"dt": 1e308}), r"1e\+308 s is outside 1e-05 to 1 s"),
    ],
)
def test_hdf5_runs_with_datasets_that_are_not_channels(tmp_path, build, match):
    h5py = pytest.importorskip("h5py")
    n = 50
    p = tmp_path / "r.h5"
    with h5py.File(p, "w") as f:
        if "rate" not in match and "1e-05 to 1 s" not in match:
            f.create_dataset("time", data=np.arange(n) * 0.01)
        f.create_dataset("velocity", data=np.zeros(n))
        build(f, n)
    with pytest.raises(FormatError, match=match):
        read_run(p)


def test_a_damaged_hdf5_run_is_an_error_naming_the_file(tmp_path):
    h5py = pytest.importorskip("h5py")
    p = tmp_path / "r.h5"
    with h5py.File(p, "w") as f:
        f.attrs["rate"] = 100.0
        for name in ("displacement", "velocity"):
            f.create_dataset(name, data=np.zeros(200))
    raw = bytearray(p.read_bytes())
    raw[600:700] = b"\xff" * 100
    p.write_bytes(bytes(raw))
    with pytest.raises(FormatError, match=r"r.h5: (unreadable|not a readable HDF5 file)"):
        read_run(p)
