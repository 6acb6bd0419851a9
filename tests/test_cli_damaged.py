"""Every command replayed on damaged inputs: exit code 2, one ``error:`` line, no file.

Each case runs one ``eft`` command in an empty directory holding only its inputs, one of
them damaged (a system file with a 400-digit weight, a command file with N = 1e20, a
flow table with CR line ends and an infinite flow, a lab run with a 131,073-character
field, a campaign file with one inserted byte, ...).  The command must exit with code 2
(never 3, an internal error, nor 1, "limit exceeded"), print exactly one line on
standard error starting with ``error:``, and leave the directory as it found it (no
output, no temporary file, no lock file).  Commands with ``--store`` are also replayed
with healthy inputs and a damaged campaign file: they must refuse before writing
their outputs.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from eftcli.cli.main import app

ROOT = Path(__file__).resolve().parents[1]
SYSTEM = ROOT / "pipelines" / "sdof-cart" / "system.toml"
SD = ROOT / "sample_data" / "sdof-cart"
runner = CliRunner()


def _head(path: Path, lines: int) -> str:
    return "\n".join(path.read_text().splitlines()[:lines]) + "\n"


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    """Healthy and damaged inputs, made once (names tell which is which)."""
    import h5py

    from eftcli.force_commands import format_command, make_sweep
    from eftcli.store import record_result

    d = tmp_path_factory.mktemp("inputs")
    files: dict[str, Path] = {}

    def put(name: str, data: str | bytes) -> None:
        p = d / name
        p.write_bytes(data.encode() if isinstance(data, str) else data)
        files[name] = p

    system = SYSTEM.read_text()
    put("system.toml", system)
    put("bad.toml", system.replace("weight = 15.5", "weight = " + "9" * 400))
    put("p0.toml", system.replace("p_gain = 0.8059", "p_gain = 0"))
    sweep = make_sweep(1.0, f_max=5.0, duration=2.0, dt=0.01)
    put("cmd.txt", format_command(sweep.trace, sweep.note()))
    put("badcmd.txt", "# n\n100000000000000000000\n0.01\n\n\n\n\n\n\n\n0\n1\n0\n")
    flow = (SD / "table_4_2_flow.csv").read_text()
    put("flow.csv", flow)
    put("badflow.csv", flow.replace("536.2", "inf").replace("\n", "\r"))
    put("valve.csv", _head(SD / "valve_sweep.csv", 3000))
    put("badrun.csv", _head(SD / "valve_sweep.csv", 5) + "1" * 131073 + ",1,1\n")
    put("fv.csv", (SD / "free_vibration.csv").read_text())
    put("badfv.csv", _head(SD / "free_vibration.csv", 122))  # 0.6 s: under 3 cycles
    put("static.csv", (SD / "static_load.csv").read_text())
    put("badstatic.csv", "displacement,force\n1e308,1\n-1e308,2\n1,1e308\n2,-1e308\n")
    put("badk.json", '{"stiffness": 1' + "0" * 400 + "}")
    with h5py.File(d / "badrun.h5", "w") as f:
        f.attrs["rate"] = 0
        f.create_dataset("valve_command", data=np.zeros(100))
        f.create_dataset("spool", data=np.array(["a"] * 100, dtype="S1"))
    files["badrun.h5"] = d / "badrun.h5"
    camp = d / "campaign.h5"
    for i in range(3):
        record_result(camp, f"step{i}", {"k": i})
    files["campaign.h5"] = camp
    raw = camp.read_bytes()
    k = raw.find(b"20", 600)
    put("badcamp.h5", raw[:k] + b"-" + raw[k:])  # one inserted byte: the HDF5 library hangs
    put("garbage.h5", b"not a campaign file" * 10)
    put("existing.png", b"an existing figure")
    put("record.at2", (ROOT / "sample_data" / "synthetic_record.at2").read_text())
    return files


@pytest.fixture(autouse=True)
def short_time_limits(monkeypatch):
    import eftcli.bounded as bounded
    import eftcli.store_integrity as integrity

    monkeypatch.setattr(bounded, "READ_TIMEOUT_S", 2.0)
    monkeypatch.setattr(integrity, "QUICK_SCAN_S", 0.5)


#: (case name, command line); "{x}" stands for the input file x, copied into the directory.
CASES = [
    ("config: 400-digit weight", "config check {bad.toml}"),
    (
        "make-command: bad system",
        "make-command {record.at2} -c {bad.toml} --out o.txt --plot o.png",
    ),
    ("make-sweep: plot exists", "make-sweep --amplitude 1 --out o.txt --plot {existing.png}"),
    ("show: N = 1e20", "show {badcmd.txt} --plot o.png"),
    (
        "identify valve: long field",
        "identify valve {badrun.csv} --out o.json --plot o.png --store c.h5",
    ),
    ("identify valve: HDF5 rate=0", "identify valve {badrun.h5} --out o.json"),
    (
        "identify flow: long field",
        "identify flow {badrun.csv} --area 12.73 --out o.csv --store c.h5",
    ),
    (
        "identify stiffness: 1e308",
        "identify stiffness {badstatic.csv} --out o.json --plot o.png --store c.h5",
    ),
    (
        "identify damping: huge k",
        "identify damping {fv.csv} --weight 15.5 --stiffness-from {badk.json} --out o.json",
    ),
    (
        "identify damping: 0.6 s run",
        "identify damping {badfv.csv} --weight 15.5 --stiffness 3.96 --out o.json --plot o.png --store c.h5",
    ),
    ("design gain: bad system", "design gain -c {bad.toml} --out o.json --plot o.png --store c.h5"),
    ("design compensation: p_gain 0", "design compensation -c {p0.toml} --out o.json"),
    ("design flow-test: bad system", "design flow-test -c {bad.toml} --out o.json"),
    ("check: N = 1e20", "check {badcmd.txt} -c {system.toml} --out o.json --store c.h5"),
    ("check: bad flow table", "check {cmd.txt} -c {system.toml} --flow {badflow.csv} --out o.json"),
    ("export header: bad flow table", "export header {badflow.csv} -c {system.toml} --out o.h"),
    ("export header: p_gain 0", "export header {flow.csv} -c {p0.toml} --out o.h"),
    (
        "export compensator: bad flow",
        "export compensator -c {system.toml} --flow {badflow.csv} --out-dir .",
    ),
    ("simulate: N = 1e20", "simulate {badcmd.txt} -c {system.toml} --out o.h5 --plot o.png"),
    ("synth: bad system", "synth free-vibration -c {bad.toml} --offset 0.5 --out o.csv"),
    ("store ls: damaged", "store ls {badcamp.h5}"),
    ("store show: damaged", "store show {badcamp.h5} step0"),
    ("store export: damaged", "store export {badcamp.h5} step0/t --out o.csv"),
    ("store add: damaged", "store add {badcamp.h5} x --set k=1"),
    ("store add: not a campaign", "store add {garbage.h5} x --set k=1"),
    ("store add: 2^64", "store add c.h5 x --set k=18446744073709551617"),
    ("store add: slash step", "store add c.h5 a/../b --set k=1"),
    ("store check: damaged", "store check {badcamp.h5}"),
    ("store repair: garbage", "store repair {garbage.h5} --out new.h5"),
    ("report: damaged", "report {badcamp.h5} --out r.html"),
    ("screen: bad system", "screen {record.at2} -c {bad.toml} --out o.csv"),
    (
        "test import: long field",
        "test import {badrun.csv} --command {cmd.txt} -c {system.toml} --store c.h5 --out o.json",
    ),
    (
        "evaluate: long field",
        "evaluate {badrun.csv} --command {cmd.txt} -c {system.toml} --out o.json",
    ),
    (
        "diagnose: long field",
        "diagnose {badrun.csv} --command {cmd.txt} -c {system.toml} --out o.json",
    ),
    ("actuator-effect: long field", "actuator-effect {badrun.csv} -c {system.toml} --out o.json"),
    ("compare: long field", "compare {badrun.csv} {badrun.csv} -c {system.toml} --out o.json"),
]

#: Commands with --store, healthy inputs, and the damaged campaign file.
STORE_CASES = [
    "identify valve {valve.csv} --out o.json --plot o.png",
    "identify flow {valve.csv} --area 12.73 --displacement valve_command --out o.csv",
    "identify stiffness {static.csv} --out o.json --plot o.png",
    "identify damping {fv.csv} --weight 15.5 --stiffness 3.96 --out o.json",
    "design gain -c {system.toml} --out o.json --plot o.png",
    "design flow-test -c {system.toml} --out o.json",
    "design compensation -c {system.toml} --out o.json",
    "check {cmd.txt} -c {system.toml} --out o.json",
    "export header {flow.csv} -c {system.toml} --out o.h",
    "export compensator -c {system.toml} --out-dir .",
    "simulate {cmd.txt} -c {system.toml} --out o.h5 --plot o.png",
    "config check {system.toml}",
    "test import {valve.csv} --command {cmd.txt} -c {system.toml} --out o.json",
    "evaluate {valve.csv} --command {cmd.txt} -c {system.toml} --out o.json",
    "diagnose {valve.csv} --command {cmd.txt} -c {system.toml} --out o.json",
    "actuator-effect {valve.csv} -c {system.toml} --out o.json",
]


_DAMAGED = ("bad", "garbage", "existing", "p0")


def _replay(
    args: str, inputs: dict[str, Path], workdir: Path, monkeypatch, named: str | None = None
) -> None:
    """Run one case; ``named`` (default: the damaged input's file name) must be in the error."""
    used = []
    line = []
    for a in args.split():
        if a.startswith("{") and a.endswith("}"):
            src = inputs[a[1:-1]]
            shutil.copy(src, workdir / src.name)
            used.append(src.name)
            line.append(src.name)
        else:
            line.append(a)
    monkeypatch.chdir(workdir)
    before = sorted(p.name for p in workdir.iterdir())
    res = runner.invoke(app, line)
    after = sorted(p.name for p in workdir.iterdir())
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert res.exit_code == 2, (line, res.exit_code, res.stderr, res.stdout[-500:])
    assert len(lines) == 1 and lines[0].startswith("error: "), (line, res.stderr)
    damaged = [u for u in used if u.startswith(_DAMAGED)]
    expected = named or (damaged[0] if damaged else None)
    if expected:  # refused for the damaged input, not for some other reason
        assert expected in lines[0], (line, expected, lines[0])
    assert "Traceback" not in res.output
    assert after == before, (line, sorted(set(after) - set(before)))


@pytest.mark.parametrize("name,args", CASES, ids=[c[0] for c in CASES])
def test_damaged_input_exit_2_one_line_no_file(name, args, inputs, tmp_path, monkeypatch):
    _replay(args, inputs, tmp_path, monkeypatch)


@pytest.mark.parametrize("args", STORE_CASES, ids=[" ".join(a.split()[:2]) for a in STORE_CASES])
def test_damaged_store_is_refused_before_any_output(args, inputs, tmp_path, monkeypatch):
    _replay(f"{args} --store {{badcamp.h5}}", inputs, tmp_path, monkeypatch, "--store badcamp.h5")
    (tmp_path / "badcamp.h5").unlink()
    _replay(f"{args} --store {{garbage.h5}}", inputs, tmp_path, monkeypatch, "--store garbage.h5")


def test_damaged_message_names_the_last_good_version(inputs, tmp_path, monkeypatch):
    camp = tmp_path / "c.h5"
    raw = inputs["campaign.h5"].read_bytes()
    camp.write_bytes(raw[:-100])  # a truncated copy
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["store", "ls", "c.h5"])
    assert res.exit_code == 2
    assert (
        res.stderr.startswith("error: damaged campaign file c.h5: ")
        and "eft store repair" in res.stderr
    )
