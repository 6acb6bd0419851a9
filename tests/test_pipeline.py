"""`eft run` on pipelines (eftcli.pipeline, eftcli.cli.run).

A third pipeline is made the way the README tells a lab to add a specimen - copy
pipelines/sdof-cart/pipeline.toml and edit values - in a temporary directory, with its lab
runs made by `eft run <pipeline> --sample-data`, and run end to end (a new specimen has no
recorded test yet: its copy leaves out the shakedown stage, which is optional).  On copies
of that built campaign:

* a second run runs nothing and says so;
* changing one input re-runs only the steps that read it (and the report);
* changing one option in pipeline.toml re-runs that step and what reads its outputs;
* a failing capacity check (exit 1) stops what is downstream of it and removes the
  outputs of earlier runs there, but the report still runs and leads with the NO-GO;
* ``-j 2`` runs independent steps at once with the same results;
* the shakedown stage added (the shipped recorded sweep) runs only its own steps, and its
  evaluation and diagnosis are in the campaign file and the report.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from eftcli import store
from eftcli.cli.main import app
from eftcli.pipeline import read_result, targets

# The campaign is built once per module; its tests share the worker that built it.
pytestmark = pytest.mark.xdist_group("pipeline")

REPO = Path(__file__).resolve().parents[1]
CART = REPO / "pipelines" / "sdof-cart"
TRUTH_ZETA = 0.030097  # damping ratio of the Table 4.1 cart (c = 0.024 kip*s/in)


def _edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new)


def without_tests(text: str) -> str:
    """A pipeline file without its shakedown stage: the shakedown command and [tests]."""
    text = re.sub(r"\n\[commands\.shakedown\]\n.*?(?=\n\[)", "\n", text, flags=re.S)
    text = re.sub(r"\n\[tests\.[^\]]+\]\n.*?(?=\n\[)", "\n", text, flags=re.S)
    text = re.sub(r"\n\[diagnose\]\n.*?(?=\n\[)", "\n", text, flags=re.S)
    assert "[tests." not in text and "[commands.shakedown]" not in text, text
    return text


def make_lab(root: Path) -> Path:
    """A new specimen's pipeline: the sdof-cart file copied, paths and a few values edited."""
    pipe = root / "pipelines" / "lab3"
    pipe.mkdir(parents=True)
    data = root / "data"
    data.mkdir()
    shutil.copy(CART / "system.toml", pipe / "system.toml")
    shutil.copy(REPO / "sample_data" / "elcentro.at2", data / "record.at2")
    shutil.copy(REPO / "sample_data" / "sdof-cart" / "table_4_2_flow.csv", data / "table.csv")
    text = without_tests((CART / "pipeline.toml").read_text())
    text = _edit(text, "../../sample_data/sdof-cart/table_4_2_flow.csv", "../../data/table.csv")
    text = _edit(text, "../../sample_data/sdof-cart/", "../../data/")
    text = _edit(text, "../../sample_data/elcentro.at2", "../../data/record.at2")
    text = _edit(text, "duration = 100\n", "duration = 12\n")  # a shorter valve sweep
    text = _edit(text, "end = 15\n", "end = 6\n")  # shorter commands
    text = _edit(text, "duration = 32\n", "duration = 5\n")
    (pipe / "pipeline.toml").write_text(text)
    return pipe


def eft(*args: str) -> tuple[int, str]:
    res = CliRunner().invoke(app, list(args))
    if res.exception is not None and not isinstance(res.exception, SystemExit):
        raise res.exception
    return res.exit_code, res.output


def ran(output: str) -> set[str]:
    """The steps a run ran: the `[step] eft ...` line each prints."""
    return set(re.findall(r"^\[([a-z0-9/_.-]+)\] eft ", output, re.M))


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory):
    """The third pipeline, its lab runs made with --sample-data and run end to end once."""
    root = tmp_path_factory.mktemp("lab")
    make_lab(root)
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(root)
        code, out = eft("run", "lab3", "--sample-data")
        assert code == 0, out
        code, out = eft("run", "lab3")
    return root, code, out


@pytest.fixture
def lab(built, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A copy of the built campaign to change (the working directory is its root)."""
    root = tmp_path / "lab"
    shutil.copytree(built[0], root)
    monkeypatch.chdir(root)
    return root


def test_third_pipeline_runs_end_to_end_then_a_second_run_runs_nothing(built, lab) -> None:
    _, code, out = built
    assert code == 0, out
    every = {t.name for t in _plan_tasks()}
    assert ran(out) == every and len(every) == 17
    assert "report: build/lab3/report.html" in out
    camp = lab / "build" / "lab3" / "campaign.h5"
    versions = store.current_versions(camp)
    assert set(versions) == every - {"report"}
    assert all(v.status == "ok" for v in versions.values())
    # The identified damping of the simulated cart, read back by attribute.
    damping = read_result(camp, "identify/damping")
    assert damping.damping_ratio == pytest.approx(TRUTH_ZETA, rel=0.05)
    assert damping.samples == damping.to_dict()["samples"] > 0
    before = len(store.list_versions(camp))
    code, out = eft("run", "lab3")
    assert code == 0 and ran(out) == set()
    assert "nothing to run, all 17 steps are up to date" in out
    assert len(store.list_versions(camp)) == before


def _plan_tasks():
    from eftcli.cli.run import signature
    from eftcli.pipeline import load_pipeline
    from eftcli.pipeline.plan import plan

    return plan(load_pipeline("pipelines/lab3/pipeline.toml"), signature).tasks


def would_run(output: str) -> set[str]:
    """The steps a dry run lists."""
    return set(re.findall(r"^would run \[([a-z0-9/_.-]+)\]", output, re.M))


def test_changed_input_reruns_only_the_steps_that_read_it(lab: Path) -> None:
    fv = lab / "data" / "free_vibration.csv"
    fv.touch()  # a new date, the same bytes: nothing to do
    assert would_run(eft("run", "lab3", "--dry-run")[1]) == set()
    lines = fv.read_text().splitlines()
    lines[5] = lines[5][:-1] + ("1" if lines[5][-1] != "1" else "2")  # one sample's last digit
    fv.write_text("\n".join(lines) + "\n")
    code, out = eft("run", "lab3", "--dry-run")
    assert (
        code == 0 and "would run [identify/damping]: input data/free_vibration.csv changed" in out
    )
    assert would_run(out) == {"identify/damping", "report"}
    code, out = eft("run", "lab3", "structure")  # the make target: stiffness and damping
    assert code == 0, out
    assert ran(out) == {"identify/damping"}
    assert would_run(eft("run", "lab3", "--dry-run")[1]) == {"report"}


def test_changed_option_reruns_that_step_and_what_reads_its_outputs(lab: Path) -> None:
    toml = lab / "pipelines" / "lab3" / "pipeline.toml"
    text = toml.read_text()
    # the same options, spelled with other spacing and comments: no step re-runs but the
    # report, which reads the pipeline file (its [campaign] table heads the test log)
    toml.write_text(text.replace("f-max = 10\n", "f-max   =  10   # Hz\n"))
    code, out = eft("run", "lab3", "--dry-run")
    assert would_run(out) == {"report"}
    assert "would run [report]: input pipelines/lab3/pipeline.toml changed" in out
    toml.write_text(text.replace("f-max = 10\n", "f-max = 8\n"))
    code, out = eft("run", "lab3", "--dry-run")
    assert "would run [commands/sweep]: its command line changed (--f-max 10 -> 8)" in out
    branch = {"commands/sweep", "check/sweep", "rehearse/sweep"}
    assert would_run(out) == branch | {"report"}
    code, out = eft("run", "lab3", "rehearse")
    assert code == 0, out
    assert ran(out) == branch
    v = store.read_version(lab / "build/lab3/campaign.h5", "commands/sweep")
    assert "--f-max 8" in v.command_line and v.version == 2


def test_parallel_run_gives_the_results_of_a_sequential_one(lab: Path, tmp_path: Path) -> None:
    import os

    other = tmp_path / "other"
    shutil.copytree(lab, other)
    for root in (lab, other):  # the same number, new bytes: the flow branch re-runs
        p = root / "data" / "flow_2in.csv"
        p.write_text(p.read_text().replace("0.0", "0.00", 1))
    code, out = eft("run", "lab3", "check", "-j", "2")
    assert code == 0, out
    expected = {"identify/flow", "check/record", "check/sweep"}
    assert ran(out) == expected
    # each step's output is printed in one block after its command line
    block = out.split("[identify/flow] eft identify flow", 1)[1].split("\n[", 1)[0]
    assert "Flow curve from 5 run(s)" in block and "recorded in" in block
    os.chdir(other)
    code, seq = eft("run", "lab3", "check")
    assert code == 0 and ran(seq) == expected
    for name in ("flow.csv", "check-record.json", "check-sweep.json"):
        a, b = (root / "build" / "lab3" / name for root in (lab, other))
        assert a.read_text() == b.read_text(), name


def test_failing_capacity_check_stops_what_is_downstream(lab: Path) -> None:
    toml = lab / "pipelines" / "lab3" / "pipeline.toml"
    # 30 kip > 50% of the 35-kip actuator: `eft check` exits 1.
    toml.write_text(
        toml.read_text().replace("amplitude = 2.0\nf-max = 10", "amplitude = 30.0\nf-max = 10")
    )
    b = lab / "build" / "lab3"
    assert (b / "rehearse" / "sweep.h5").is_file() and (b / "report.html").is_file()
    before = (b / "report.html").stat().st_mtime_ns
    code, out = eft("run", "lab3")
    assert code == 1, out  # `make demo` exits 1
    assert (
        "[check/sweep] a capacity limit is exceeded: the steps downstream of it are not run "
        "(the report still is)" in out
    )
    assert ran(out) == {"commands/sweep", "check/sweep", "report"}
    assert (b / "commands" / "sweep.txt").is_file()  # upstream of the check: produced
    # outputs of the earlier, passing run downstream of the check are gone
    not_run = ("export/header", "design/compensation", "export/compensator", "rehearse/sweep")
    for gone in ("rehearse/sweep.h5", "rehearse/sweep.png", "eft_nonlinear.h"):
        assert not (b / gone).exists(), gone
    assert not any((b / "compensator").iterdir())
    assert (b / "rehearse" / "record.h5").is_file()  # not downstream of check/sweep
    # each step not run is recorded as such, with the failure that stopped it
    versions = store.current_versions(b / "campaign.h5")
    for step in not_run:
        assert versions[step].status == "missing", step
        assert versions[step].note == "not run: check/sweep failed (exit 1)", step
    assert versions["rehearse/record"].status == "ok"
    # the report is new, and its first screen says NO-GO for the sweep
    assert (b / "report.html").stat().st_mtime_ns > before
    page = (b / "report.html").read_text()
    first = page[: page.index("<nav>")]
    assert 'data-verdict="no-go"' in first
    assert re.search(r'data-word="NO-GO"><span class="word">NO-GO</span><a [^>]*>sweep<', first)
    for step in not_run:
        assert re.search(
            rf'data-step="{step}" data-status="not run">.*?not run</b>: not run: check/sweep '
            r"failed \(exit 1\)",
            page,
            re.S,
        ), step
    assert "report: build/lab3/report.html" in out
    v = store.read_version(b / "campaign.h5", "check/sweep")
    assert v.status == "failed" and v.result["verdict"] == "fail"
    assert "--flow build/lab3/flow.csv" in v.command_line
    assert any(
        c["name"] == "peak effective force" and c["passed"] is False for c in v.result["checks"]
    )
    assert json.loads((b / "check-sweep.json").read_text())["verdict"] == "fail"
    # the next run tries the check again (its last run failed) and stops again
    code, out = eft("run", "lab3", "check", "--dry-run")
    assert "would run [check/sweep]: its last run failed" in out
    assert eft("run", "lab3", "check")[0] == 1


SHAKEDOWN = f"""
[commands.shakedown]
amplitude = 0.5
f-max = 10
duration = 32
dt = 0.002

[tests.shakedown-01]
recorded = "{REPO}/sample_data/sdof-cart/shakedown.csv"
command = "shakedown"
test-file = "{REPO}/sample_data/sdof-cart/shakedown.toml"
diagnose = true

[diagnose]
workers = 1
"""


def test_shakedown_stage_is_evaluated_diagnosed_and_reported(lab: Path) -> None:
    """The shipped shakedown (a 0.5 kip sweep, the DSP compiled for 3 ms against the
    valve's 5.2 ms) added to the third pipeline: only its own steps run, the evaluation
    fails near f_n, the diagnosis names the delay, and both are in the report."""
    toml = lab / "pipelines" / "lab3" / "pipeline.toml"
    toml.write_text(toml.read_text() + SHAKEDOWN)
    code, out = eft("run", "lab3")
    assert code == 0, out  # a failed evaluation is a finding, not a failed step
    stage = {"test/shakedown-01", "evaluate/shakedown-01", "diagnose/shakedown-01"}
    shakedown = {"commands/shakedown", "check/shakedown", "rehearse/shakedown"}
    assert ran(out) == stage | shakedown | {"report"}
    camp = lab / "build" / "lab3" / "campaign.h5"
    ev = read_result(camp, "evaluate/shakedown-01")
    assert ev.verdict == "fail" and ev.max_ratio > 1.1 > 0.9 > ev.min_ratio  # Fig. 6.40's 3 ms
    assert [c.name for c in ev.checks if not c.ok] == [
        "smallest 0.1-Hz ratio near f_n",
        "largest 0.1-Hz ratio near f_n",
    ]
    dg = read_result(camp, "diagnose/shakedown-01")
    assert [f.cause for f in dg.findings] == ["delay_undercompensated"]
    assert dg.fitted.servovalve_delay_ms == pytest.approx(5.2, abs=0.5)  # the truth: 5.2 ms
    v = store.read_version(camp, "evaluate/shakedown-01")
    assert sorted(Path(o.path).name for o in v.outputs) == [
        "evaluation.json",
        "evaluation_force_velocity.png",
        "evaluation_response.png",
        "evaluation_tracking.png",
    ]
    page = (lab / "build" / "lab3" / "report.html").read_text()
    first = page[: page.index("<nav>")]
    assert 'data-tests="fail"' in first and "1 test(s) evaluated, 1 failed" in first
    assert re.search(
        r'data-word="FAIL"><span class="word">FAIL</span><a [^>]*>shakedown-01<', first
    )
    assert "diagnosis: delay_undercompensated (servovalve.delay 0.003 -&gt; " in first
    section = page.split('data-step="evaluate/shakedown-01"', 1)[1].split("</section>", 1)[0]
    assert (
        section.startswith(' data-status="error">') and '<span class="badge error">FAIL' in section
    )
    assert section.count("<img ") == 3
    code, out = eft("run", "lab3")
    assert code == 0 and ran(out) == set()


def test_list_shows_each_step_with_its_status(lab: Path) -> None:
    (lab / "build" / "lab3" / "gain.png").unlink()
    code, out = eft("run", "lab3", "--list")
    assert code == 0
    rows = {
        m.group(1): m.group(2)
        for m in re.finditer(r"^│ ([a-z/_.-]+) +│ [a-z-]+ +│ ([a-z ]+)", out, re.M)
    }
    assert rows["design/gain"].startswith("out of date")
    assert rows["identify/valve"].startswith("up to date")
    assert (
        "would run [design/gain]: output build/lab3/gain.png is missing"
        in eft("run", "lab3", "--dry-run")[1]
    )


# -- the shipped pipelines, planned (nothing run) ---------------------------------------------
def test_shipped_pipelines_plan_the_readme_command_lines(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO)
    code, out = eft("run", "sdof-cart", "--dry-run", "--build", "build/plan-test")
    assert code == 0, out
    assert (
        "eft identify damping sample_data/sdof-cart/free_vibration.csv --weight 15.5 --fit-mass "
        "--stiffness-from build/plan-test/stiffness.json" in out
    )
    assert (
        "eft make-command sample_data/elcentro.at2 --config pipelines/sdof-cart/system.toml "
        "--pga 0.2 --start 0 --end 15" in out
    )
    # the shakedown stage: the recorded sweep against the [commands] entry it played
    assert (
        "eft diagnose sample_data/sdof-cart/shakedown.csv --command "
        "build/plan-test/commands/shakedown.txt --config pipelines/sdof-cart/system.toml "
        "--test-file sample_data/sdof-cart/shakedown.toml --test-id shakedown-01 --flow "
        "build/plan-test/flow.csv --proposed-dir build/plan-test/tests/shakedown-01 "
        "--workers 1 --out build/plan-test/tests/shakedown-01/diagnosis.json" in out
    )
    assert "eft evaluate sample_data/sdof-cart/elcentro_test.csv --command build/plan-test/" in out
    assert "would run [diagnose/elcentro-01]" not in out  # diagnose = true: the shakedown only
    assert "25 of 25 steps would run" in out
    assert not (REPO / "build" / "plan-test").exists()
    code, out = eft("run", "one-story", "--dry-run", "--build", "build/plan-test")
    assert code == 0 and "--pga 0.29" in out and "--weight 9.61 --fit-mass" in out


def test_registry_lists_every_make_target() -> None:
    code, out = eft("run", "--list")
    assert code == 0
    for target in targets():
        assert re.search(rf"^│ {re.escape(target)} ", out, re.M), target
    # a per-entry step names the table its entries come from
    assert re.search(r"^│ check +│ check/<command>: eft check ", out, re.M)
    assert re.search(r"^│ evaluate +│ evaluate/<test>: eft evaluate ", out, re.M)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            ("cutoff = 80", "cut-off = 80"),
            r"\[identify.flow\] .*cut-off: not an option of this step",
        ),
        (("bilinear = true", "bilinear = 1"), r"bilinear is a flag: write bilinear = true"),
        (("[check]", "[chek]"), r"unknown key or table 'chek'"),
        (("[identify.valve]", "[identify.valves]"), r"unknown table \[identify.valves\]"),
        (("area = 12.73", "out = 'x.csv'"), r"out: set by the pipeline itself"),
        (("static-load = ", "static-loads = "), r"\[runs\] static-loads: unknown run"),
        (('system = "system.toml"', 'system = "none.toml"'), r"system file none.toml .* not found"),
        (
            ('command = "shakedown"', 'command = "shakedwn"'),
            r"step test/shakedown-01 needs commands/shakedwn, which this pipeline does not make",
        ),
        (
            ("\ndiagnose = true\n", "\ndiagnose = true\nrecord = 'x.csv'\n"),
            r"\[tests.shakedown-01\]: unknown key 'record'; keys: command, diagnose, recorded, "
            "test-file",
        ),
        (('test-file = "../../sample_data/sdof-cart/shakedown.toml"\n', ""), r"needs test-file"),
    ],
)
def test_pipeline_file_errors_name_the_file_and_key(tmp_path, monkeypatch, edit, message) -> None:
    pipe = tmp_path / "pipelines" / "bad"
    pipe.mkdir(parents=True)
    shutil.copy(CART / "system.toml", pipe)
    (pipe / "pipeline.toml").write_text(_edit((CART / "pipeline.toml").read_text(), *edit))
    monkeypatch.chdir(tmp_path)
    code, out = eft("run", "bad", "--dry-run")
    assert code == 2
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), out
    assert re.search(message, out), out


def test_missing_run_is_an_error_only_for_the_steps_that_need_it(tmp_path, monkeypatch) -> None:
    pipe = tmp_path / "pipelines" / "norun"
    pipe.mkdir(parents=True)
    shutil.copy(CART / "system.toml", pipe)
    text = re.sub(r"static-load = .*\n", "", (CART / "pipeline.toml").read_text())
    (pipe / "pipeline.toml").write_text(text)
    monkeypatch.chdir(tmp_path)
    code, out = eft("run", "norun", "gain", "--dry-run")
    assert code == 0 and "would run [design/gain]" in out
    code, out = eft("run", "norun", "structure", "--dry-run")
    assert code == 2 and "[runs] static-load is needed by step identify/stiffness" in out


def test_unknown_step_and_pipeline() -> None:
    code, out = eft("run", "sdof-cart", "valves", "--dry-run")
    assert code == 2 and "no step 'valves'" in out and "structure" in out
    code, out = eft("run", "no-such-pipeline")
    assert code == 2 and "pipelines: " in out and "sdof-cart" in out


# -- the Makefile is the lab's front door, and thin ----------------------------------------------
def test_makefile_step_targets_are_one_eft_run_line_each() -> None:
    text = (REPO / "Makefile").read_text()
    recipes: dict[str, list[str]] = {}
    current = None
    for line in text.splitlines():
        m = re.match(r"^([a-z][a-z-]*):", line)
        if m:
            current = m.group(1)
            recipes[current] = []
        elif line.startswith("\t") and current:
            recipes[current].append(line.strip())
        elif not line.strip():
            current = None
    for target in targets():
        assert recipes[target] == [f"$(EFT) run $(PIPELINE) {target}"], target
    assert recipes["demo"] == ["$(EFT) run $(PIPELINE)"]
    for lines in recipes.values():
        for line in lines:
            assert "$$$$" not in line and not re.search(r"\b(for|if|then)\b", line), line
    steps = re.search(r"^STEPS := (.*)$", text, re.M).group(1).split()
    assert steps == list(targets())


def test_a_new_step_is_one_declaration(lab: Path) -> None:
    """A step added to the registry (as the post-test steps will be) runs, is recorded and
    is up to date on the next run, with its options read from its own pipeline table."""
    from eftcli.pipeline import registry
    from eftcli.pipeline.registry import COMMAND_FILE, OPTIONS, Import, Out, Step

    step = registry.register(
        Step(
            "inspect/{item}",
            target="inspect",
            title="Look at each command file again",
            command=("show",),
            args=(COMMAND_FILE, OPTIONS, "--plot", Out("inspect/{item}.png"), "--force"),
            options="inspect",
            each="commands",
            record=Import((Out("inspect/{item}.png"),)),
        )
    )
    try:
        toml = lab / "pipelines" / "lab3" / "pipeline.toml"
        toml.write_text(toml.read_text() + "\n[inspect]\nno-such-option = 1\n")
        code, out = eft("run", "lab3", "inspect")
        assert code == 2 and "[inspect] (eft show): no-such-option: not an option" in out
        toml.write_text(toml.read_text().replace("[inspect]\nno-such-option = 1\n", ""))
        code, out = eft("run", "lab3", "inspect")
        assert code == 0, out
        assert ran(out) == {"inspect/record", "inspect/sweep"}  # the commands are up to date
        v = store.read_version(lab / "build/lab3/campaign.h5", "inspect/sweep")
        assert v.command_line.startswith("eft show build/lab3/commands/sweep.txt --plot")
        assert [i.path for i in v.inputs] == ["build/lab3/commands/sweep.txt"]
        assert ran(eft("run", "lab3", "inspect")[1]) == set()
    finally:
        registry.STEPS.remove(step)
