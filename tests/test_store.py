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
from eftcli import store
from eftcli.cli.main import app
from eftcli.errors import (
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
