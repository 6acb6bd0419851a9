"""Benchmark of ``eft report`` and of the demo chain, against the report as it was before its
figures were rewritten (the reference: the package at ``--reference``, default ``51e7d2c``,
taken from git into a temporary directory).

The sdof-cart pipeline (its ``[campaign]`` table left out, which the reference does not
know) is run once from scratch with each package; then, interleaved, each round:

* ``build_report`` of its campaign file in a fresh process (the call, imports excluded;
  wall and CPU time), each drawing the same nine figures: the reference, the current
  package embedding the figures the commands drew (``--plot``, unchanged since recorded),
  and the current package drawing every figure itself (``--redraw``);
* with ``--chain``: ``eft run`` of the whole pipeline from scratch, current and reference
  (the reference run once first so that its compiled kernels are cached).

Reported: min and median of each over the rounds, the ratios reference / current
(median), and the demo chain against its target (10 s).  CPU times are given beside the
wall-clock times: on a shared machine they vary less.
Run: ``.venv/bin/python benchmarks/bench_report.py [--rounds 5] [--chain] [--reference REV]``.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHAIN_TARGET = 10.0  # s, `make demo` from a built environment
FIGURES = 9  # of the sdof-cart campaign: 4 identification steps, the gain, 2 commands, 2 rehearsals
REPORT = (
    "import sys, time\n"
    "import matplotlib\n"
    "matplotlib.use('Agg')\n"
    "from eftcli.report import build_report\n"
    "kw = {'redraw': True} if sys.argv[2] == 'redraw' else {}\n"
    "t0, c0 = time.perf_counter(), time.process_time()\n"
    "rep = build_report(sys.argv[1], **kw)\n"
    "t1, c1 = time.perf_counter(), time.process_time()\n"
    "print(sum(s.figures for s in rep.sections), t1 - t0, c1 - c0)\n"
)


def reference_tree(rev: str, where: Path) -> Path | None:
    """The ``eftcli`` package at ``rev`` under ``where`` (None when git cannot give it)."""
    try:
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", rev, "eftcli"],
            check=True,
            capture_output=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    subprocess.run(["tar", "-x", "-C", str(where)], input=archive, check=True)
    return where


def pipeline_copy(where: Path) -> Path:
    """pipelines/sdof-cart with absolute sample paths and without the [campaign] table."""
    pipe = where / "pipelines" / "sdof-cart"
    pipe.mkdir(parents=True)
    shutil.copy(ROOT / "pipelines" / "sdof-cart" / "system.toml", pipe / "system.toml")
    text = (ROOT / "pipelines" / "sdof-cart" / "pipeline.toml").read_text()
    text = text.replace("../../sample_data/", f"{ROOT}/sample_data/")
    text = re.sub(r"\n\[campaign\]\n.*?\nspecimen = [^\n]*\n", "\n", text, flags=re.S)
    (pipe / "pipeline.toml").write_text(text)
    return pipe / "pipeline.toml"


def env_for(package_root: Path | None) -> dict[str, str]:
    env = dict(os.environ)
    if package_root is not None:
        env["PYTHONPATH"] = str(package_root)
    return env


def time_report(store: Path, package_root: Path | None, how: str = "") -> tuple[float, float]:
    """Wall and CPU time of ``build_report`` in a fresh process (imports excluded); it
    must draw :data:`FIGURES` figures."""
    out = subprocess.run(
        [sys.executable, "-c", REPORT, str(store), how],
        check=True,
        capture_output=True,
        text=True,
        env=env_for(package_root),
        cwd=store.parent,  # not the repository: its eftcli/ would come first on sys.path
    ).stdout.split()
    if int(out[-3]) != FIGURES:
        raise SystemExit(f"the report of {store} has {out[-3]} figures, not {FIGURES}")
    return float(out[-2]), float(out[-1])


def time_chain(pipeline: Path, build: Path, package_root: Path | None) -> tuple[float, float]:
    """Wall and CPU time (user + system) of ``eft run`` from scratch in its own process."""
    import resource

    shutil.rmtree(build, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "eftcli.cli.main", "run", str(pipeline), "--build", str(build)],
        check=True,
        stdout=subprocess.DEVNULL,
        env=env_for(package_root),
        cwd=build.parent,  # not the repository: its eftcli/ would come first on sys.path
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def _line(label: str, xs: list[float]) -> str:
    return f"  {label:38s}: min {min(xs):6.2f} s  median {statistics.median(xs):6.2f} s"


def _ratio(label: str, ref: list[float], cur: list[float]) -> str:
    return f"  {label:38s}: {statistics.median(ref) / statistics.median(cur):.2f}x (median)"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--chain", action="store_true", help="also time the whole demo chain")
    ap.add_argument("--reference", default="51e7d2c", help="git revision of the reference")
    args = ap.parse_args()
    ref = args.reference
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        (tmp_path / "old").mkdir()
        old = reference_tree(ref, tmp_path / "old")
        pipeline = pipeline_copy(tmp_path)
        # each package reports on the campaign it made (the reference's figures need its own)
        time_chain(pipeline, tmp_path / "build", None)
        store = tmp_path / "build" / "campaign.h5"
        if old is not None:
            time_chain(pipeline, tmp_path / "build-ref", old)  # also compiles its kernels
        old_store = tmp_path / "build-ref" / "campaign.h5"
        runs: dict[str, list[tuple[float, float]]] = {"new": [], "redraw": [], "old": []}
        for _ in range(args.rounds):
            runs["new"].append(time_report(store, None))
            runs["redraw"].append(time_report(store, None, "redraw"))
            if old is not None:
                runs["old"].append(time_report(old_store, old))
        wall = {k: [w for w, _ in v] for k, v in runs.items()}
        cpu = {k: [c for _, c in v] for k, v in runs.items()}
        print(
            f"build_report of the sdof-cart campaign (9 figures), {args.rounds} rounds interleaved:"
        )
        print(_line("current (the commands' figures embedded)", wall["new"]))
        print(_line("current, every figure drawn (--redraw)", wall["redraw"]))
        print(_line("  CPU, every figure drawn", cpu["redraw"]))
        if old is None:
            print(f"  (reference {ref} not available from git: no ratio)")
        else:
            print(_line(f"reference {ref}", wall["old"]))
            print(_line(f"  CPU, reference {ref}", cpu["old"]))
            print(_ratio("ratio reference / current", wall["old"], wall["new"]))
            print(_ratio("ratio reference / --redraw", wall["old"], wall["redraw"]))
            print(_ratio("ratio reference / --redraw, CPU", cpu["old"], cpu["redraw"]))
        if args.chain:
            chain: dict[str, list[tuple[float, float]]] = {"new": [], "old": []}
            for i in range(args.rounds):
                chain["new"].append(time_chain(pipeline, tmp_path / f"n{i}", None))
                if old is not None:
                    chain["old"].append(time_chain(pipeline, tmp_path / f"o{i}", old))
            wall = {k: [w for w, _ in v] for k, v in chain.items()}
            cpu = {k: [c for _, c in v] for k, v in chain.items()}
            print(f"demo chain (eft run sdof-cart from scratch), {args.rounds} rounds interleaved:")
            print(_line("current", wall["new"]))
            print(_line("  CPU, current", cpu["new"]))
            if chain["old"]:
                print(_line(f"reference {ref}", wall["old"]))
                print(_line(f"  CPU, reference {ref}", cpu["old"]))
                print(_ratio("ratio reference / current", wall["old"], wall["new"]))
                print(_ratio("ratio reference / current, CPU", cpu["old"], cpu["new"]))
            best = min(wall["new"])
            verdict = "within" if best <= CHAIN_TARGET else "beyond"
            print(f"  target {CHAIN_TARGET:g} s: best {best:.2f} s is {verdict} it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
