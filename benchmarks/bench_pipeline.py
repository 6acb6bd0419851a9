"""Benchmark: the demo chain (`eft run sdof-cart`) in one process against the same steps run
one process each (how a Makefile that calls `eft` per step runs them).

Both run every step of pipelines/sdof-cart from scratch into a temporary build directory:

* one process: ``eft run sdof-cart --build DIR`` (every command in-process);
* one process per step: each step's command line of the plan as its own ``eft`` process,
  plus an ``eft store add`` process for the steps the runner records by importing files.

The rounds are interleaved; the report gives min and median of each and their ratio.
Usage: ``.venv/bin/python benchmarks/bench_pipeline.py [--rounds 5]`` (from the repository root).
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EFT = [sys.executable, "-m", "eftcli.cli.main"]


def one_process(build: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [*EFT, "run", "sdof-cart", "--build", str(build)],
        cwd=ROOT,
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return time.perf_counter() - t0


def process_per_step(build: Path) -> float:
    sys.path.insert(0, str(ROOT))
    from eftcli.cli.run import signature
    from eftcli.pipeline import load_pipeline
    from eftcli.pipeline.plan import plan

    p = plan(
        load_pipeline(ROOT / "pipelines/sdof-cart/pipeline.toml"), signature, build=build, cwd=ROOT
    )
    t0 = time.perf_counter()
    build.mkdir(parents=True, exist_ok=True)
    for task in p.tasks:
        for out in task.outputs:
            (ROOT / out).parent.mkdir(parents=True, exist_ok=True)
        subprocess.run([*EFT, *task.args], cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
        if task.imports:
            add = [*EFT, "store", "add", p.store, task.name, *task.imports]
            add += [a for i in task.inputs for a in ("--input", i)]
            if task.step.record.max_rows:
                add += ["--max-rows", str(task.step.record.max_rows)]
            add += ["--command", shlex.join(["eft", *task.args])]
            subprocess.run(add, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    one, each = [], []
    with tempfile.TemporaryDirectory(
        dir=ROOT / "build" if (ROOT / "build").is_dir() else None
    ) as tmp:
        for i in range(args.rounds):
            for label, fn, times in (("one", one_process, one), ("each", process_per_step, each)):
                build = Path(tmp) / f"{label}{i}"
                times.append(fn(build))
                shutil.rmtree(build)
    print(f"demo chain, {args.rounds} rounds interleaved (sdof-cart, 17 steps, from scratch):")
    print(
        f"  eft run, one process      : min {min(one):6.2f} s  median {statistics.median(one):6.2f} s"
    )
    print(
        f"  one eft process per step  : min {min(each):6.2f} s  median {statistics.median(each):6.2f} s"
    )
    print(
        f"  ratio (per step / one)    : {statistics.median(each) / statistics.median(one):.2f}x (median)"
    )


if __name__ == "__main__":
    main()
