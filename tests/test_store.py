"""Tests of the campaign file (eftcli.store) and `eft store ...`."""

from __future__ import annotations

import datetime as dt
import hashlib
import multiprocessing
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import eftcli
from eftcli import store, store_integrity
from eftcli.cli.main import app
from eftcli.errors import (
    DamagedFileError,
    FormatError,
    InputFileError,
    MissingKeyError,
    OptionError,
    OutputExistsError,
)

REPO = Path(__file__).resolve().parents[1]
SYSTEM = REPO / "pipelines" / "sdof-cart" / "system.toml"


@pytest.fixture()
def camp(tmp_path: Path) -> Path:
    return tmp_path / "campaign.h5"


def _input(tmp_path: Path, name: str = "run.csv", text: str = "time,x\n0,1\n0.1,2\n") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_versions_accumulate_and_earlier_ones_survive(camp: Path, tmp_path: Path) -> None:
    run = _input(tmp_path)
    p1 = store.record_result(
        camp,
        "identify/valve",
        {"gain": 0.1, "delay_ms": 5.2},
        units={"gain": "1/V", "delay_ms": "ms"},
        inputs=[run],
        command_line="eft a",
    )
    p2 = store.record_result(camp, "identify/valve", {"gain": 0.11}, command_line="eft b")
    assert (p1, p2) == ("/steps/identify/valve/v001", "/steps/identify/valve/v002")
    versions = store.list_versions(camp)
    assert [(v.version, v.current) for v in versions] == [(1, False), (2, True)]
    first = store.read_version(camp, "identify/valve/v001")
    assert first.result == {"gain": 0.1, "delay_ms": 5.2}
    assert first.units == {"gain": "1/V", "delay_ms": "ms"}
    assert store.read_version(camp, "identify/valve").result == {"gain": 0.11}
    assert store.current_versions(camp)["identify/valve"].version == 2


def test_provenance_sha_command_version_time(camp: Path, tmp_path: Path) -> None:
    run = _input(tmp_path)
    before = dt.datetime.now(dt.UTC).replace(microsecond=0)
    store.record_result(
        camp, "identify/flow", {"n": 3}, inputs=[run], command_line="eft identify flow x"
    )
    v = store.read_version(camp, "identify/flow")
    assert v.inputs[0].sha256 == hashlib.sha256(run.read_bytes()).hexdigest()
    assert v.command_line == "eft identify flow x"
    assert v.tool_version == eftcli.__version__
    t = dt.datetime.strptime(v.created_utc, "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=dt.UTC)
    assert before <= t <= dt.datetime.now(dt.UTC)


def test_values_and_tables_round_trip(camp: Path) -> None:
    result = {
        "b": True,
        "i": 7,
        "s": "text",
        "poles": [[-1.5, 2.0], [-1.5, -2.0]],
        "rows": [{"name": "a", "v": 1}],
        "nothing": None,
        "nested": {"k": [1, "x"]},
    }
    tables = {
        "flow": {
            "spool": np.linspace(-1, 1, 5),
            "flow": np.arange(5.0),
            "extrapolated": np.array([True, False, False, False, True]),
            "label": ["a", "b", "c", "d", "e"],
        }
    }
    store.record_result(
        camp, "x", result, tables=tables, units={"flow.flow": "in^3/s", "spool": "-"}
    )
    v = store.read_version(camp, "x")
    assert v.result == result
    cols = v.tables["flow"]
    np.testing.assert_array_equal(cols["spool"], tables["flow"]["spool"])
    assert cols["extrapolated"].dtype == bool and list(cols["label"]) == list("abcde")
    assert v.units["flow.flow"] == "in^3/s" and v.units["flow.spool"] == "-"
    t = store.read_table(camp, "x/flow")
    assert t.nrows == 5 and t.units == {"spool": "-", "flow": "in^3/s"}


def test_interrupted_write_leaves_the_old_file_intact(
    camp: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    store.record_result(camp, "a", {"v": 1})
    before = camp.read_bytes()

    def boom(*args, **kwargs):
        raise KeyboardInterrupt("killed while writing")

    monkeypatch.setattr(store, "_write_files", boom)  # dies in the middle of adding a version
    with pytest.raises(KeyboardInterrupt):
        store.record_result(camp, "a", {"v": 2})
    monkeypatch.undo()
    assert camp.read_bytes() == before
    assert [v.version for v in store.list_versions(camp)] == [1]
    assert not [p for p in camp.parent.iterdir() if p.name.endswith(".tmp")]
    store.record_result(camp, "a", {"v": 3})  # and the campaign goes on
    assert store.read_version(camp, "a").result == {"v": 3}


def test_stale_inputs_detected(camp: Path, tmp_path: Path) -> None:
    run = _input(tmp_path)
    other = _input(tmp_path, "other.csv")
    store.record_result(camp, "s", {"v": 1}, inputs=[run, other])
    v = store.read_version(camp, "s")
    assert v.stale_inputs() == []
    run.write_text("time,x\n0,1\n0.1,3\n")
    other.unlink()
    stale = {s.path: s for s in v.stale_inputs()}
    assert set(stale) == {str(run), str(other)}
    assert stale[str(other)].current == "missing"
    assert stale[str(run)].current == hashlib.sha256(run.read_bytes()).hexdigest()


def test_bad_input_errors(camp: Path, tmp_path: Path) -> None:
    with pytest.raises(OptionError):
        store.record_result(camp, "bad step!", {})
    with pytest.raises(OptionError):
        store.record_result(camp, "a/v001", {})
    with pytest.raises(OptionError):
        store.record_result(camp, "a", {}, tables={"t": {"x": [1, 2], "y": [1]}})
    with pytest.raises(OptionError):
        store.record_result(camp, "a", {}, status="maybe")
    with pytest.raises(InputFileError):
        store.record_result(camp, "a", {}, inputs=[tmp_path / "absent.csv"])
    assert not camp.exists()  # nothing written by any failed call
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = 1
    with pytest.raises(FormatError):
        store.record_result(foreign, "a", {})
    with pytest.raises(FormatError):
        store.list_versions(foreign)
    store.record_result(camp, "a", {"v": 1})
    with pytest.raises(MissingKeyError):
        store.read_version(camp, "nope")
    with pytest.raises(MissingKeyError):
        store.read_version(camp, "a/v009")
    with pytest.raises(MissingKeyError):
        store.read_table(camp, "a")  # no tables


def test_export_table_csv(camp: Path, tmp_path: Path) -> None:
    store.record_result(
        camp,
        "identify/flow",
        {},
        tables={
            "flow": {
                "spool": [-0.1, 0.0, 0.1],
                "flow": [-100.5, 0.0, float("nan")],
                "extrapolated": [False, False, True],
            }
        },
    )
    out = tmp_path / "flow.csv"
    store.export_table(camp, "identify/flow/v001/tables/flow", out)
    assert out.read_text().splitlines() == [
        "spool,flow,extrapolated",
        "-0.1,-100.5,false",
        "0.0,0.0,false",
        "0.1,,true",
    ]
    with pytest.raises(OutputExistsError):
        store.export_table(camp, "identify/flow", out)


def _writer(args: tuple[str, int]) -> None:
    path, k = args
    for i in range(4):
        store.record_result(path, f"w{k}", {"i": i})


def test_concurrent_writers_lose_nothing(camp: Path) -> None:
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(2) as pool:
        pool.map(_writer, [(str(camp), 0), (str(camp), 1)])
    versions = store.list_versions(camp)
    assert sorted((v.step, v.version) for v in versions) == [
        (f"w{k}", i) for k in (0, 1) for i in range(1, 5)
    ]


def test_cli_store_commands(camp: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    js = tmp_path / "r.json"
    js.write_text('{"stiffness": 3.96}')
    res = runner.invoke(
        app,
        [
            "store",
            "add",
            str(camp),
            "identify/stiffness",
            str(js),
            "--input",
            str(SYSTEM),
            "--unit",
            "stiffness=kip/in",
            "--set",
            "n=3",
        ],
    )
    assert res.exit_code == 0, res.output
    res = runner.invoke(
        app,
        [
            "store",
            "add",
            str(camp),
            "export/header",
            "--status",
            "missing",
            "--note",
            "not available",
        ],
    )
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["store", "ls", str(camp)])
    assert res.exit_code == 0 and "identify/stiffness" in res.output and "missing" in res.output
    res = runner.invoke(app, ["store", "show", str(camp), "identify/stiffness"])
    assert res.exit_code == 0 and "kip/in" in res.output and "3.96" in res.output
    v = store.read_version(camp, "identify/stiffness")
    assert v.result == {"stiffness": 3.96, "n": 3}
    res = runner.invoke(app, ["store", "show", str(camp), "identify/nothing"])
    assert res.exit_code == 2 and "error:" in res.output
    res = runner.invoke(app, ["store", "add", str(camp), "x", "--set", "novalue"])
    assert res.exit_code == 2
    store.record_result(camp, "t", {}, tables={"tab": {"a": [1.0, 2.0]}})
    out = tmp_path / "t.csv"
    assert (
        runner.invoke(app, ["store", "export", str(camp), "t/tab", "--out", str(out)]).exit_code
        == 0
    )
    assert out.read_text().splitlines() == ["a", "1.0", "2.0"]
    assert (
        runner.invoke(app, ["store", "export", str(camp), "t/tab", "--out", str(out)]).exit_code
        == 2
    )
    res = runner.invoke(app, ["store", "ls", str(tmp_path / "absent.h5")])
    assert res.exit_code == 2


def test_relative_inputs_resolve_against_the_recording_directory(tmp_path, monkeypatch):
    """A report made from another directory must not call relative inputs 'gone'."""
    from eftcli.store import current_versions, record_result

    work = tmp_path / "lab"
    work.mkdir()
    (work / "run.csv").write_text("time,x\n0,1\n")
    monkeypatch.chdir(work)
    record_result(work / "c.h5", "identify/x", {"a": 1.0}, inputs=["run.csv"])
    monkeypatch.chdir(tmp_path)
    v = current_versions(work / "c.h5")["identify/x"]
    assert v.stale_inputs() == []
    (work / "run.csv").write_text("time,x\n0,2\n")
    assert [s.path for s in v.stale_inputs()] == ["run.csv"]


def test_cli_store_show_prints_table_units(camp: Path) -> None:
    """Units in brackets ("[in/s^2]") are printed, not swallowed as console markup."""
    from typer.testing import CliRunner

    from eftcli.cli.main import app

    store.record_result(
        camp,
        "rehearse/x",
        {"peak": 1.0},
        tables={"run": {"time": [0.0, 0.1], "acceleration": [1.0, 2.0]}},
        units={"run.time": "s", "run.acceleration": "in/s^2"},
        note="[bold]literal[/bold]",
    )
    res = CliRunner().invoke(app, ["store", "show", str(camp), "rehearse/x"])
    assert res.exit_code == 0, res.output
    flat = " ".join(res.output.split())
    assert "time [s]" in flat and "acceleration [in/s^2]" in flat
    assert "[bold]literal[/bold]" in flat


# -- integrity: checksum, damaged files, check and repair ------------------------------------
@pytest.fixture()
def quick(monkeypatch: pytest.MonkeyPatch) -> None:
    """Bounded reads give up after a short time here (a hang costs the test little)."""
    import eftcli.bounded as bounded
    import eftcli.store_integrity as integrity

    monkeypatch.setattr(bounded, "READ_TIMEOUT_S", 2.0)
    monkeypatch.setattr(integrity, "QUICK_SCAN_S", 0.5)


def _three_steps(camp: Path) -> None:
    for i, step in enumerate(("system", "identify/valve", "design/gain")):
        store.record_result(camp, step, {"i": i}, tables={"t": {"x": np.arange(5.0) + i}})


def test_the_checksum_block_covers_every_byte(camp: Path) -> None:
    _three_steps(camp)
    raw = camp.read_bytes()
    head = raw[: store.USERBLOCK].rstrip(b"\0").decode().splitlines()
    assert head[0] == "eftcli-campaign checksum"
    assert head[1] == "sha256 " + hashlib.sha256(raw[store.USERBLOCK :]).hexdigest()
    assert head[2] == f"bytes {len(raw) - store.USERBLOCK}"
    with h5py.File(camp, "r") as f:  # an ordinary HDF5 file for any other tool
        assert f.attrs["format_version"] == 2 and "content_sha256" in f["steps/system/v001"].attrs


def test_one_inserted_byte_is_refused_at_once_naming_the_last_good_version(
    camp: Path, quick: None
) -> None:
    """The issue's hang: a '-' before the first '2026-' made every reader loop for ever."""
    _three_steps(camp)
    raw = camp.read_bytes()
    k = raw.find(b"20", store.USERBLOCK)
    camp.write_bytes(raw[:k] + b"-" + raw[k:])
    with pytest.raises(DamagedFileError, match=r"^damaged campaign file .*campaign.h5: "):
        store.list_versions(camp)
    before = sorted(p.name for p in camp.parent.iterdir())
    with pytest.raises(DamagedFileError):
        store.record_result(camp, "x", {"v": 1})
    assert sorted(p.name for p in camp.parent.iterdir()) == before  # no lock, no temp file


def test_a_flipped_value_names_the_damaged_version_and_repair_keeps_the_others(
    camp: Path, tmp_path: Path
) -> None:
    _three_steps(camp)
    with h5py.File(camp, "r") as f:  # where the identify/valve table data lies in the file
        offset = f["steps/identify/valve/v001/tables/t/x"].id.get_offset()
    raw = bytearray(camp.read_bytes())
    raw[offset + 3] ^= 0x40  # one bit of one stored value
    camp.write_bytes(bytes(raw))
    with pytest.raises(DamagedFileError, match=r"last good version design/gain/v001 \(2 of 3"):
        store.current_versions(camp)
    check = store_integrity.check_campaign(camp)
    assert not check.ok and check.checksum.startswith("fails")
    states = {v.name: v.state for v in check.versions}
    assert states == {
        "design/gain/v001": "ok",
        "identify/valve/v001": "altered",
        "system/v001": "ok",
    }
    new = tmp_path / "repaired.h5"
    r = store_integrity.repair_campaign(camp, new)
    assert [v.name for v in r.copied] == ["design/gain/v001", "system/v001"]
    assert [v.name for v in r.left] == ["identify/valve/v001"]
    assert store_integrity.check_campaign(new).ok
    v = store.read_version(new, "design/gain")
    assert v.result == {"i": 2} and v.current and v.tables["t"]["x"].tolist() == [2, 3, 4, 5, 6]
    old = store.read_version(new, "system")
    assert old.created_utc and old.command_line == ""  # provenance kept as recorded
    with pytest.raises(OutputExistsError):
        store_integrity.repair_campaign(camp, new)


@pytest.mark.parametrize(
    "damage",
    [
        lambda b: b[: len(b) // 2],  # truncated copy
        lambda b: b + b"appended",
        lambda b: b[:600] + bytes(4096) + b[600 + 4096 :],  # a zeroed block
        lambda b: b[: store.USERBLOCK] + b[store.USERBLOCK + 1 :],  # a byte deleted
        lambda b: b"x" + b[1:],  # the checksum block itself
    ],
    ids=["truncated", "appended", "zeroed", "deleted", "checksum block"],
)
def test_structural_damage_is_refused_without_a_hang(camp: Path, quick: None, damage) -> None:
    _three_steps(camp)
    camp.write_bytes(damage(camp.read_bytes()))
    with pytest.raises((DamagedFileError, FormatError)):
        store.list_versions(camp)


def test_a_file_of_the_first_format_reads_and_gains_the_checksum(
    camp: Path, tmp_path: Path
) -> None:
    _three_steps(camp)
    legacy = tmp_path / "legacy.h5"
    with h5py.File(camp, "r") as src, h5py.File(legacy, "w", track_order=True) as dst:
        for k, v in src.attrs.items():
            dst.attrs[k] = v
        dst.attrs["format_version"] = 1
        src.copy(src["steps"], dst, name="steps")
    assert not legacy.read_bytes().startswith(b"eftcli-campaign")
    assert [v.step for v in store.list_versions(legacy)] == [
        "design/gain",
        "identify/valve",
        "system",
    ]
    assert store_integrity.check_campaign(legacy).checksum == "none (first format)"
    store.record_result(legacy, "system", {"i": 9})
    assert legacy.read_bytes().startswith(b"eftcli-campaign checksum")
    assert store_integrity.check_campaign(legacy).ok
    assert [v.version for v in store.list_versions(legacy) if v.step == "system"] == [1, 2]


def test_names_hdf5_would_read_as_paths_round_trip(camp: Path) -> None:
    result = {"a/b": 1, ".": 2, "%2F": 3, "": 4, "x\0y": "nul\0inside", "plain": 5}
    store.record_result(camp, "s", result, tables={"t": {"c/d": [1.0, 2.0], "e": [3, 4]}})
    v = store.read_version(camp, "s")
    assert v.result == result
    assert list(v.tables["t"]) == ["c/d", "e"]
    with h5py.File(camp, "r") as f:
        assert set(f["steps/s/v001/result"]) >= {"a%2Fb", "%2E", "%252F", "%", "plain"}
    for bad in ("a/../b", "a/./b", "..", "a//b", "x" * 300):
        with pytest.raises(OptionError):
            store.record_result(camp, bad, {})
    with pytest.raises(OptionError):
        store.record_result(camp, "s", {}, tables={"..": {"x": [1]}})
    with pytest.raises(MissingKeyError):
        store.read_version(camp, "s/../s")


@pytest.mark.parametrize(
    "result,tables,match",
    [
        ({"a": 2**64}, None, "does not fit"),
        ({"a": [1, -(2**70)]}, None, "does not fit"),
        ({"a": float("inf")}, None, "not a finite number"),
        ({"a": {"b": [float("nan")]}}, None, "not a finite number"),
        ({}, {"t": {"x": [1.0, float("inf")]}}, "infinite values"),
        ({}, {"t": {"x": np.array([1 + 2j])}}, "cannot be stored"),
    ],
)
def test_numbers_that_do_not_fit_are_refused(camp: Path, result, tables, match) -> None:
    with pytest.raises(OptionError, match=match):
        store.record_result(camp, "s", result, tables=tables)
    assert not camp.exists() and not camp.with_name(camp.name + ".lock").exists()


def test_nan_in_a_table_is_a_missing_value(camp: Path) -> None:
    store.record_result(camp, "s", {"n": 2**63 - 1}, tables={"t": {"x": [1.0, float("nan")]}})
    v = store.read_version(camp, "s")
    assert v.result["n"] == 2**63 - 1 and np.isnan(v.tables["t"]["x"][1])


def test_a_symlinked_campaign_gets_the_version_and_its_target_the_lock(tmp_path: Path) -> None:
    real = tmp_path / "real" / "campaign.h5"
    real.parent.mkdir()
    store.record_result(real, "a", {"v": 1})
    link = tmp_path / "link.h5"
    link.symlink_to(real)
    store.record_result(link, "a", {"v": 2})
    assert link.is_symlink() and [v.version for v in store.list_versions(real)] == [1, 2]
    assert real.with_name("campaign.h5.lock").exists() and not (tmp_path / "link.h5.lock").exists()
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(2) as pool:  # one writer through the link, one to the file: nothing lost
        pool.map(_writer, [(str(link), 0), (str(real), 1)])
    steps = sorted((v.step, v.version) for v in store.list_versions(real))
    assert [s for s in steps if s[0] != "a"] == [(f"w{k}", i) for k in (0, 1) for i in range(1, 5)]


def test_no_lock_file_unless_the_write_can_proceed(tmp_path: Path) -> None:
    lock = tmp_path / "c.h5.lock"
    bad = tmp_path / "c.h5"
    bad.write_bytes(b"not a campaign")
    for call in (
        lambda: store.record_result(bad, "a", {}),
        lambda: store.record_result(tmp_path / "d.h5", "a", {"x": float("nan")}),
        lambda: store.record_result(tmp_path / "d.h5", "bad step!", {}),
    ):
        with pytest.raises((FormatError, OptionError)):
            call()
    assert not lock.exists() and not (tmp_path / "d.h5.lock").exists()


def test_kill_9_at_random_moments_loses_no_version(tmp_path: Path) -> None:
    """A small run of fuzz/kill9.py (``make fuzz`` kills 200 writers)."""
    import sys

    sys.path.insert(0, str(REPO))
    from fuzz.kill9 import kill_writers

    r = kill_writers(tmp_path / "campaign.h5", kills=12, seed=3)
    assert r.ok, r
    assert r.committed > 0 and r.temp_files_after_next_write == 0


def test_store_check_and_repair_commands(camp: Path, tmp_path: Path, quick: None) -> None:
    runner = CliRunner()
    _three_steps(camp)
    res = runner.invoke(app, ["store", "check", str(camp)])
    assert res.exit_code == 0 and "ok (3 versions)" in " ".join(res.output.split())
    camp.write_bytes(camp.read_bytes()[:-200])
    res = runner.invoke(app, ["store", "check", str(camp)])
    assert res.exit_code == 2 and res.stderr.startswith("error: damaged campaign file")
    new = tmp_path / "new.h5"
    res = runner.invoke(app, ["store", "repair", str(camp), "--out", str(new)])
    assert res.exit_code in (0, 2), res.output  # a truncated tail may leave nothing to copy
    if res.exit_code == 0:
        assert store_integrity.check_campaign(new).ok
