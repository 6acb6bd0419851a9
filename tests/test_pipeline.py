"""Make-level behaviour of the pipeline chain (root Makefile) on a tiny pipeline.

* touching one input re-runs only the steps downstream of it (``make -t`` / ``-q`` / ``-n``);
* a failing capacity check (``eft check`` exit 1) stops the chain before anything
  downstream is produced, and is recorded in the campaign as failed.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from eftcli import store

REPO = Path(__file__).resolve().parents[1]
SYSTEM = REPO / "pipelines" / "sdof-cart" / "system.toml"
EFT = REPO / ".venv" / "bin" / "eft"

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="GNU make is not installed")

RUNS = """
VALVE_RUN := {d}/valve.csv
FLOW_RUNS := {d}/flow_1in.csv {d}/flow_2in.csv
STATIC_RUN := {d}/static.csv
FREEVIB_RUN := {d}/free.csv
COMMANDS := {commands}
CMD_big := make-sweep --amplitude {amp} --f-max 2 --duration 4 --dt 0.002
CMD_big_INPUTS :=
CMD_small := make-command {d}/record.at2 --config $(SYSTEM) --pga 0.1
CMD_small_INPUTS := {d}/record.at2 $(SYSTEM)
"""


def _pipeline(
    tmp_path: Path, amplitude: float = 1.0, commands: str = "big small"
) -> tuple[Path, list[str]]:
    pipe, data, build = tmp_path / "pipe", tmp_path / "data", tmp_path / "build"
    pipe.mkdir()
    data.mkdir()
    shutil.copy(SYSTEM, pipe / "system.toml")
    (pipe / "runs.mk").write_text(RUNS.format(d=data, amp=amplitude, commands=commands))
    (pipe / "pipeline.mk").write_text("include $(P)/runs.mk\nDAMPING_OPTS := --weight 15.5\n")
    for name in (
        "valve.csv",
        "flow_1in.csv",
        "flow_2in.csv",
        "static.csv",
        "free.csv",
        "record.at2",
    ):
        (data / name).write_text("placeholder\n")
    args = [
        "make",
        "--no-print-directory",
        "-C",
        str(REPO),
        f"PIPELINE_DIR={pipe}",
        f"BUILD_DIR={build}",
        "STAMP=",
    ]
    return build, args


def _make(args: list[str], *targets: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*args, *targets], capture_output=True, text=True, timeout=120, check=False
    )


def _steps(dry_run_output: str) -> set[str]:
    """Steps a `make -n` would run: the [step] tags each recipe prints."""
    return set(re.findall(r'echo "\[([a-z/-]+)\]', dry_run_output))


def _bump(path: Path, root: Path) -> None:
    """Make ``path`` newer than every other file under ``root`` (all aged 100 s first)."""
    old = time.time() - 100
    for p in root.rglob("*"):
        os.utime(p, (old, old))
    os.utime(path, (old + 50, old + 50))


def test_touching_one_input_reruns_only_downstream(tmp_path: Path) -> None:
    build, args = _pipeline(tmp_path)
    for sub in (".stamps", "commands", "rehearse", "compensator"):
        (build / sub).mkdir(parents=True)
    everything = _steps(_make(args, "-n", "report").stdout)
    assert {
        "system",
        "identify/valve",
        "identify/flow",
        "check/big",
        "rehearse/small",
        "export/header",
        "report",
    } <= everything
    assert _make(args, "-t", "report").returncode == 0  # mark every step as done
    assert _make(args, "-q", "report").returncode == 0  # nothing left to do

    _bump(tmp_path / "data" / "free.csv", tmp_path)
    assert _make(args, "-q", "report").returncode == 1
    assert _steps(_make(args, "-n", "report").stdout) == {"identify/damping", "report"}
    assert _make(args, "-t", "report").returncode == 0

    _bump(tmp_path / "data" / "flow_2in.csv", tmp_path)
    rerun = _steps(_make(args, "-n", "report").stdout)
    assert rerun == {
        "identify/flow",
        "check/big",
        "check/small",
        "export/header",
        "export/compensator",
        "design/compensation",
        "rehearse/big",
        "rehearse/small",
        "report",
    }
    assert _make(args, "-t", "report").returncode == 0

    _bump(tmp_path / "data" / "record.at2", tmp_path)
    rerun = _steps(_make(args, "-n", "report").stdout)
    assert {"commands/small", "check/small", "rehearse/small", "report"} <= rerun
    assert not rerun & {"commands/big", "check/big", "rehearse/big", "identify/flow", "design/gain"}


@pytest.mark.skipif(not EFT.exists(), reason="the .venv with eft is not installed")
def test_failing_capacity_check_stops_the_chain(tmp_path: Path) -> None:
    # 30 kip > 50% of the 35-kip actuator: `eft check` exits 1.
    build, args = _pipeline(tmp_path, amplitude=30.0, commands="big")
    stamps = build / ".stamps"
    stamps.mkdir(parents=True)
    (stamps / "flow").write_text("missing\n")  # the flow step counts as done (not run)
    _bump(stamps / "flow", tmp_path)  # newer than the system file and the flow runs
    res = _make(args, "header")
    assert res.returncode != 0, res.stdout
    assert "a capacity limit is exceeded: the chain stops here" in res.stdout
    assert (build / "commands" / "big.txt").is_file()  # upstream of the check: produced
    assert not (stamps / "check-big").exists()
    assert not (stamps / "header").exists() and not (build / "eft_nonlinear.h").exists()
    assert not (build / "rehearse").exists() or not any((build / "rehearse").iterdir())
    v = store.read_version(build / "campaign.h5", "check/big")
    assert v.status == "failed"
    assert v.result["verdict"] == "fail"
    assert any(
        c["name"] == "peak effective force" and c["passed"] is False for c in v.result["checks"]
    )
