"""Reading a recorded test (eftcli.posttest.recorded, eftcli.posttest.expressions): channel
mapping with volts and polarity, sensor expressions, offsets as the DSP removes them, the
alignment to the command file, and the one-line errors of a wrong mapping."""

from __future__ import annotations

import numpy as np
import posttest_cases as pc
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eftcli.errors import ConfigError, FormatError, OptionError
from eftcli.posttest import expressions
from eftcli.posttest.recorded import (
    ChannelMap,
    ChannelSpec,
    import_test,
    load_test,
    read_test_file,
    store_test,
)

COLUMNS = ["time", "command", "force", "displacement", "velocity", "spool"]


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A correct synthetic test (our simulator, 1 % noise) and its files."""
    return pc.ours("correct", tmp_path_factory.mktemp("recorded"))


def _table(path):
    lines = path.read_text().splitlines()
    return lines[0].split(","), np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])


def _write(path, header, data):
    rows = [",".join(header)] + [",".join(f"{v:.9g}" for v in r) for r in data]
    path.write_text("\n".join(rows) + "\n")
    return path


def _read(case, path=None, **kw):
    from eftcli.force_commands import read_command

    return import_test(path or case.csv, read_command(case.command), pc.cfg(), **kw)


# -- expressions ----------------------------------------------------------------------------
@given(
    st.lists(st.floats(-5, 5, allow_nan=False), min_size=3, max_size=3),
    st.floats(-3, 3, allow_nan=False),
)
@settings(max_examples=40, deadline=None)
def test_expression_is_the_arithmetic_of_its_columns(weights, constant):
    rng = np.random.default_rng(0)
    cols = {"D_N": rng.normal(size=20), "D_M": rng.normal(size=20), "D_T": rng.normal(size=20)}
    a, b, c = weights
    text = f"({a!r})*D_N + ({b!r})*D_M - ({c!r})*D_T + ({constant!r})"
    got = expressions.evaluate(text, cols)
    np.testing.assert_allclose(got, a * cols["D_N"] + b * cols["D_M"] - c * cols["D_T"] + constant)


def test_eq_8_2_and_8_5_combinations():
    cols = {n: np.full(4, v) for n, v in (("DN", 1.0), ("DM", 2.0), ("DS", 3.0), ("DT", 0.5))}
    assert expressions.evaluate("(DN + 2*DM + DS)/4 - DT", cols)[0] == pytest.approx(1.5)  # Eq. 8.2
    assert expressions.names("(2*Da + DU + DD)/4") == ["Da", "DU", "DD"]  # Eq. 8.5


@pytest.mark.parametrize("bad", ["__import__('os')", "DN ** 2", "DN if DN else 1", "'a'", "DN[0]"])
def test_expression_refuses_anything_else(bad):
    with pytest.raises(OptionError):
        expressions.names(bad)


def test_expression_names_the_missing_column():
    with pytest.raises(OptionError, match="'DX', which is not a column; columns: DN"):
        expressions.evaluate("DN - DX", {"DN": np.zeros(3)})


# -- the test file ----------------------------------------------------------------------------
def test_test_file(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(
        '[test]\nid = "sd-1"\noperator = "JZ"\nsupply_pressure = 2.86\ndelay = 0.003\n'
        'compensation = "linear"\n[channels]\nforce = { column = "load", unit = "V", polarity = -1 }\n'
        'displacement = { expr = "(a + b)/2" }\nspool = false\n'
    )
    tf = read_test_file(p)
    assert tf.info.test_id == "sd-1" and tf.info.supply_pressure == 2.86
    assert tf.settings.delay == 0.003 and tf.settings.compensation == "linear"
    assert tf.channels.spec("force") == ChannelSpec("force", "load", "V", None, -1.0)
    assert tf.channels.spec("velocity") == ChannelSpec("velocity", "velocity")
    assert tf.channels.absent == {"spool"}


@pytest.mark.parametrize(
    "body, match",
    [
        ("[tests]\n", "unknown table"),
        ("[test]\nideas = 1\n", r"unknown key \[test\] ideas"),
        ("[test]\ndelay = 5.2\n", "delay must be in seconds"),
        ('[channels]\nforce = { column = "a", polarity = 2 }\n', "polarity must be 1 or -1"),
        ('[channels]\nforce = { column = "a", expr = "b" }\n', "one of column or expr"),
        ("[channels]\nforce = 3\n", "must be a column name"),
    ],
)
def test_test_file_errors(tmp_path, body, match):
    p = tmp_path / "t.toml"
    p.write_text(body)
    with pytest.raises(ConfigError, match=match):
        read_test_file(p)


# -- import: mapping, volts, polarity, offsets, alignment ----------------------------------------
def test_import_of_a_synthetic_test(made):
    rec = _read(made)
    assert set(rec.run.channels) == {"command", "force", "displacement", "velocity", "spool"}
    assert rec.alignment.channel == "command"
    assert rec.alignment.lag == pytest.approx(made.truth["command_start"], abs=0.1 / 200)
    assert rec.alignment.correlation > 0.99
    assert rec.run.times()[rec.window()[0]] == pytest.approx(0.0, abs=rec.run.dt)
    assert rec.test_id == "correct"


def test_volts_polarity_offsets_and_misalignment(made, tmp_path):
    """The record in volts (system-file conversions), the load cell and velocity reversed,
    offsets on every channel, the record 3 samples late: the import undoes all of it."""
    cfg = pc.cfg()
    header, data = _table(made.csv)
    ref = _read(made)
    volts = {
        "command": cfg.require("controller.force_conversion"),
        "force": -cfg.require("controller.force_conversion"),
        "displacement": cfg.require("controller.displacement_conversion"),
        "velocity": -cfg.require("compensation.velocity_sensitivity"),
        "spool": cfg.require("servovalve.lvdt_gain") * cfg.require("servovalve.max_stroke"),
    }
    offsets = {
        "command": 0.01,
        "force": 0.05,
        "displacement": -0.2,
        "velocity": 0.03,
        "spool": 0.02,
    }
    out = data.copy()
    for i, name in enumerate(header[1:], start=1):
        out[:, i] = volts[name] * data[:, i] + offsets[name]
    out = np.column_stack([data[:-3, 0], out[3:, 1:]])  # the record starts 3 samples late
    path = _write(tmp_path / "volts.csv", [header[0]] + [f"{h} [V]" for h in header[1:]], out)
    chmap = ChannelMap().updated(polarity={"force": -1.0, "velocity": -1.0})
    rec = _read(made, path, channels=chmap)
    assert rec.alignment.lag == pytest.approx(
        ref.alignment.lag - 3 * rec.run.dt, abs=0.1 * rec.run.dt
    )
    assert rec.offsets["force"] == pytest.approx(-0.05 / 0.25, abs=0.01)  # reversed, in kip
    for role in ("force", "displacement", "velocity", "spool"):
        a, b = ref.channel(role)[ref.window()], rec.channel(role)[rec.window()]
        n = min(a.size, b.size)
        assert np.max(np.abs(a[:n] - b[:n])) <= 1e-6 * np.max(np.abs(a)) + 2e-3 * np.max(np.abs(a))


def test_expressions_make_a_channel(made, tmp_path):
    """Two half-displacement sensors combined by an expression (Eq. 8.5 style)."""
    header, data = _table(made.csv)
    i = header.index("displacement")
    out = np.column_stack([data, 0.5 * data[:, i] + 0.1, 0.5 * data[:, i] - 0.1])
    path = _write(tmp_path / "expr.csv", [*header, "d_north", "d_south"], out)
    chmap = ChannelMap().updated(channels={"displacement": "d_north + d_south"})
    rec = _read(made, path, channels=chmap)
    np.testing.assert_allclose(
        rec.channel("displacement"), _read(made).channel("displacement"), atol=1e-7
    )
    assert rec.mapping["displacement"] == "(d_north + d_south)"


def test_hdf5_record(made, tmp_path):
    """The same record as HDF5 (one dataset per channel, units as attributes)."""
    import h5py

    header, data = _table(made.csv)
    path = tmp_path / "rec.h5"
    with h5py.File(path, "w") as fh:
        for i, name in enumerate(header):
            fh.create_dataset(name, data=data[:, i]).attrs["units"] = "s" if name == "time" else ""
    a, b = _read(made, path), _read(made)
    assert a.alignment.lag == pytest.approx(b.alignment.lag, abs=1e-9)
    np.testing.assert_array_equal(a.channel("force"), b.channel("force"))


def test_store_round_trip(made, tmp_path):
    from eftcli.force_commands import read_command
    from eftcli.store import read_version

    rec = _read(made)
    store = tmp_path / "campaign.h5"
    where = store_test(store, rec, inputs=[made.command])
    assert where.endswith("test/correct/v001")
    v = read_version(store, "test/correct")
    assert v.units["channels.force"] == "kip" and v.result["alignment_lag"] == rec.alignment.lag
    back = load_test(store, "correct", read_command(made.command))
    np.testing.assert_array_equal(back.channel("force"), rec.channel("force"))
    assert back.run.t0 == pytest.approx(rec.run.t0) and back.run.dt == pytest.approx(rec.run.dt)
    assert back.alignment == rec.alignment and back.settings == rec.settings


# -- a wrong mapping is caught and named ---------------------------------------------------------
def _bad(made, tmp_path, change):
    header, data = _table(made.csv)
    header, data = change(list(header), data.copy())
    return _write(tmp_path / "bad.csv", header, data)


def test_missing_channel(made, tmp_path):
    path = _bad(made, tmp_path, lambda h, d: (h[:3] + h[4:], np.delete(d, 3, axis=1)))
    with pytest.raises(
        OptionError, match=r"bad.csv: no column 'displacement' for the 'displacement' channel"
    ):
        _read(made, path)
    # declared absent, it is not required
    rec = _read(made, path, channels=ChannelMap().updated(absent=["displacement"]))
    assert not rec.has("displacement") and rec.mapping["displacement"] == "not recorded"


def test_record_shorter_than_its_command(made, tmp_path):
    path = _bad(made, tmp_path, lambda h, d: (h, d[: d.shape[0] // 2]))
    with pytest.raises(FormatError, match="bad.csv: the record .* is shorter than its command"):
        _read(made, path)


def test_record_that_misses_the_end_of_its_command(made, tmp_path):
    path = _bad(made, tmp_path, lambda h, d: (h, d[400:]))  # the first 2 s: 1 s of command
    with pytest.raises(FormatError, match="does not cover its command"):
        _read(made, path)


def test_command_file_that_does_not_match(made, tmp_path):
    from eftcli.force_commands import make_sweep

    other = make_sweep(0.5, 3.0, 12.8, 0.002).trace  # another sweep
    with pytest.raises(OptionError, match="channel 'command' does not match the command file"):
        import_test(made.csv, other, pc.cfg())
    louder = make_sweep(2.0, 4.0, 12.8, 0.002).trace  # the same sweep at another amplitude
    with pytest.raises(OptionError, match="its RMS is .* against the file's"):
        import_test(made.csv, louder, pc.cfg())


def test_nan_in_a_channel(made, tmp_path):
    def nan(h, d):
        d[100, h.index("velocity")] = np.nan
        return h, d

    path = _bad(made, tmp_path, nan)
    with pytest.raises(FormatError, match=r"bad.csv: line 102, column 'velocity': missing value"):
        _read(made, path)


def test_force_1000x_the_command(made, tmp_path):
    def lb(h, d):
        d[:, h.index("force")] *= 1000.0  # lb, not kip
        return h, d

    with pytest.raises(OptionError, match=r"channel 'force' peaks at 1[.0-9]*e\+03 x the command"):
        _read(made, _bad(made, tmp_path, lb))


@pytest.mark.parametrize("role", ["force", "command", "velocity", "displacement", "spool"])
def test_anticorrelated_polarity(made, tmp_path, role):
    def flip(h, d):
        d[:, h.index(role)] *= -1.0
        return h, d

    with pytest.raises(
        OptionError, match=rf"channel '{role}' is anti-correlated with .*polarity {role}=-1"
    ):
        _read(made, _bad(made, tmp_path, flip))


def test_unit_that_does_not_convert(made, tmp_path):
    header, data = _table(made.csv)
    header = [h if h != "force" else "force [lb]" for h in header]
    with pytest.raises(
        FormatError, match=r"channel 'force': recorded in 'lb', the analysis needs 'kip'"
    ):
        _read(made, _write(tmp_path / "lb.csv", header, data))
