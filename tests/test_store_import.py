"""Tests of importing other commands' files into the campaign file (eftcli.store_import)."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from eftcli import store
from eftcli.errors import FormatError, InputFileError, OptionError
from eftcli.store_import import import_files

REPO = Path(__file__).resolve().parents[1]
SYSTEM = REPO / "pipelines" / "sdof-cart" / "system.toml"


@pytest.fixture()
def camp(tmp_path: Path) -> Path:
    return tmp_path / "campaign.h5"


def test_import_files(camp: Path, tmp_path: Path) -> None:
    from eftcli.force_commands import make_sweep, write_command

    js = tmp_path / "gain.json"
    js.write_text(json.dumps({"max_p_gain": 0.71, "units": {"max_p_gain": "-"}}))
    csv = tmp_path / "flow.csv"
    csv.write_text("spool,flow,extrapolated,run_1in\n0,0,false,\n0.1,102.2,true,101\n")
    h5 = tmp_path / "sim.h5"
    with h5py.File(h5, "w") as f:
        f["time"] = np.arange(1000) * 0.01
        f["force"] = np.sin(np.arange(1000) * 0.01)
        f["force"].attrs["units"] = "kip"
    cmd = tmp_path / "sweep.txt"
    write_command(cmd, make_sweep(1.0, 5.0, 4.0, 0.002).trace, "test sweep")
    import_files(camp, "step", [js, csv, h5, cmd, SYSTEM], inputs=[SYSTEM], max_rows=100)
    v = store.read_version(camp, "step")
    assert v.result["max_p_gain"] == 0.71 and v.units["max_p_gain"] == "-"
    assert v.tables["flow"]["extrapolated"].tolist() == [False, True]
    assert v.tables["sim"]["force"].size == 100 and v.result["sim_decimation"] == 10
    assert v.units["sim.force"] == "kip"
    assert v.result["npts"] == 2001 and v.units["peak_force"] == "kip"
    assert v.tables["command"]["time"].size <= 100
    assert v.result["structure.weight"] == 15.5 and v.units["structure.mass"] == "kip*s^2/in"
    assert {o.path for o in v.outputs} == {str(p) for p in (js, csv, h5, cmd, SYSTEM)}


def test_h5_root_attributes_and_summary(camp: Path, tmp_path: Path) -> None:
    h5 = tmp_path / "result.h5"
    with h5py.File(h5, "w") as f:
        f["time"] = np.arange(10) * 0.1
        f["force"] = np.ones(10)
        f.attrs["summary"] = json.dumps({"peak_spool": 0.55, "rms_tracking_error": 0.08})
        f.attrs["settings"] = json.dumps({"compensation": "nonlinear"})
        f.attrs["dt"] = 0.1
        f.attrs["dt_units"] = "s"  # the unit of the attribute dt
        f.attrs["label_units"] = "kip"  # no attribute label: not a unit of anything
    import_files(camp, "rehearse/x", [h5], units={"peak_spool": "fraction"})
    v = store.read_version(camp, "rehearse/x")
    assert v.result["peak_spool"] == 0.55 and v.units["peak_spool"] == "fraction"
    assert v.units["dt"] == "s" and "label" not in v.units
    assert v.result["settings"] == {"compensation": "nonlinear"} and v.result["dt"] == 0.1
    assert set(v.tables["result"]) == {"time", "force"}


def test_import_bad_files(camp: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2]")
    with pytest.raises(FormatError):
        import_files(camp, "s", [bad])
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    with pytest.raises(FormatError):
        import_files(camp, "s", [broken])
    with pytest.raises(InputFileError):
        import_files(camp, "s", [tmp_path / "absent.csv"])
    ok = tmp_path / "ok.json"
    ok.write_text("{}")
    with pytest.raises(OptionError):
        import_files(camp, "s", [ok], max_rows=1)
    assert not camp.exists()
