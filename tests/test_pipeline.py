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
    tmp_path: Path, amplitude: float = 1.0, commands: str = "big small", options: str = ""
) -> tuple[Path, list[str]]:
    pipe, data, build = tmp_path / "pipe", tmp_path / "data", tmp_path / "build"
    pipe.mkdir()
    data.mkdir()
    shutil.copy(SYSTEM, pipe / "system.toml")
    (pipe / "runs.mk").write_text(RUNS.format(d=data, amp=amplitude, commands=commands))
    _options(pipe, options)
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
        "EFT_SOURCES=",  # "missing" steps and the report do not depend on the
        "REPORT_SOURCES=",  # repository's eftcli files here
    ]
    return build, args


def _options(pipe: Path, options: str) -> None:
    """(Re)write the pipeline's step options (pipeline.mk)."""
    text = "include $(P)/runs.mk\nDAMPING_OPTS := --weight 15.5\n" + options
    (pipe / "pipeline.mk").write_text(text)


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
    assert _make(args, "-n", "header").returncode == 0  # make writes its option files
    (stamps / "flow").write_text("missing\n")  # the flow step counts as done (not run)
    _bump(stamps / "flow", tmp_path)  # newer than the system file, flow runs and options
    # Outputs of an earlier, passing run of this command must not survive looking current.
    (build / "rehearse").mkdir()
    (build / "rehearse" / "big.h5").write_text("earlier rehearsal")
    (build / "report.html").write_text("earlier report: all checks pass")
    res = _make(args, "header")
    assert res.returncode != 0, res.stdout
    assert "a capacity limit is exceeded: the chain stops here" in res.stdout
    assert (build / "commands" / "big.txt").is_file()  # upstream of the check: produced
    assert not (stamps / "check-big").exists()
    assert not (stamps / "header").exists() and not (build / "eft_nonlinear.h").exists()
    assert not (build / "rehearse").exists() or not any((build / "rehearse").iterdir())
    assert not (build / "report.html").exists()
    v = store.read_version(build / "campaign.h5", "check/big")
    assert "--flow" in v.command_line or not (build / "flow.csv").exists()
    assert v.status == "failed"
    assert v.result["verdict"] == "fail"
    assert any(
        c["name"] == "peak effective force" and c["passed"] is False for c in v.result["checks"]
    )


def test_changed_option_reruns_that_step_and_downstream_only(tmp_path: Path) -> None:
    build, args = _pipeline(tmp_path)
    pipe = tmp_path / "pipe"
    for sub in (".stamps", "commands", "rehearse", "compensator"):
        (build / sub).mkdir(parents=True)
    assert _make(args, "-t", "report").returncode == 0
    assert _make(args, "-q", "report").returncode == 0
    # the same options, spelled with other spacing: nothing to re-run, twice over
    _options(pipe, "DAMPING_OPTS :=   --weight  15.5  \n")
    assert _make(args, "-q", "report").returncode == 0
    assert _make(args, "-q", "report").returncode == 0

    _options(pipe, "DAMPING_OPTS := --weight 15.6\n")
    assert _steps(_make(args, "-n", "report").stdout) == {"identify/damping", "report"}
    assert "--weight 15.6" in (build / ".stamps" / "damping.opts").read_text()
    assert _make(args, "-t", "report").returncode == 0
    assert _make(args, "-q", "report").returncode == 0  # the option file is not rewritten

    _options(pipe, "DAMPING_OPTS := --weight 15.6\nCHECK_OPTS := --store $(STORE)\n")
    assert _steps(_make(args, "-n", "report").stdout) == {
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

    # a command's options live in runs.mk: only that command's branch re-runs
    runs = pipe / "runs.mk"
    runs.write_text(runs.read_text().replace("--f-max 2 ", "--f-max 3 "))
    rerun = _steps(_make(args, "-n", "report").stdout)
    assert {"commands/big", "check/big", "rehearse/big", "report"} <= rerun
    assert not rerun & {"commands/small", "check/small", "rehearse/small", "identify/flow"}


def test_missing_step_is_retried_when_eftcli_changes(tmp_path: Path) -> None:
    build, args = _pipeline(tmp_path)
    source = tmp_path / "cli_module.py"  # stands for eftcli/cli/*.py and pyproject.toml
    source.write_text("")
    args = [*args, f"EFT_SOURCES={source}"]
    for sub in (".stamps", "commands", "rehearse", "compensator"):
        (build / sub).mkdir(parents=True)
    assert _make(args, "-t", "report").returncode == 0
    (build / ".stamps" / "header").write_text("missing\n")
    (build / ".stamps" / "gain").write_text("ok\n")
    _bump(build / "report.html", tmp_path)  # everything done, the report last
    assert _make(args, "-q", "report").returncode == 0

    _bump(source, tmp_path)  # eftcli changed (e.g. a git pull added the command)
    rerun = _steps(_make(args, "-n", "report").stdout)
    assert rerun == {"export/header", "report"}  # the "ok" steps stay done
