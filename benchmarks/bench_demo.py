"""Benchmark of the demo chain as ``make demo`` runs it: ``eft run sdof-cart`` from scratch
(a fresh build directory each round) in one fresh process.

Two variants, interleaved over the rounds: as ``eft run`` decides (the step figures written
by a child process when a CPU is idle, ``eftcli.plots.figures_in_background``; on a machine
whose CPUs are busy, in process) and with the child forced (as on an idle 2-core machine).
Reported: wall time min and median (target: <= 10 s), the CPU time of the process and its
children, the ratio of the two variants, and whether both wrote the same figures (byte for
byte) and the same results.

Run: ``.venv/bin/python benchmarks/bench_demo.py [--rounds N]`` (default 5).
"""

from __future__ import annotations

import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

import _timing as T  # noqa: E402

_FORCED = """
import sys
import eftcli.parallel
eftcli.parallel.idle_cpus = lambda: 2  # as on an idle 2-core machine
from eftcli.cli.main import run
sys.argv = ["eft", "run", "sdof-cart", "--build", {build!r}]
run()
"""


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main(rounds: int) -> None:
    print(T.machine())
    py = sys.executable
    walls: dict[str, list[float]] = {"eft run (as it decides)": [], "figures in a child": []}
    cpus: dict[str, list[float]] = {k: [] for k in walls}
    with tempfile.TemporaryDirectory() as tmp:
        builds = {k: Path(tmp) / f"b{i}" for i, k in enumerate(walls)}
        for _ in range(rounds):
            for name, build in builds.items():
                shutil.rmtree(build, ignore_errors=True)
                if name.startswith("eft run"):
                    cmd = [py, "-m", "eftcli.cli.main", "run", "sdof-cart", "--build", str(build)]
                else:
                    cmd = [py, "-c", _FORCED.format(build=str(build))]
                c, t = _cpu(), time.perf_counter()
                subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
                walls[name].append(time.perf_counter() - t)
                cpus[name].append(_cpu() - c)
        a, b = builds.values()
        pngs = sorted(p.relative_to(a) for p in a.rglob("*.png"))
        same = [p for p in pngs if (a / p).read_bytes() == (b / p).read_bytes()]
        results = sorted(
            p.relative_to(a) for p in a.glob("*") if p.suffix in (".json", ".csv") and p.is_file()
        )
        same_results = [
            p
            for p in results
            if (a / p).read_text().replace(str(a), "B") == (b / p).read_text().replace(str(b), "B")
        ]
    for name in walls:
        lo, med = T.stats(walls[name])
        clo, cmed = T.stats(cpus[name])
        print(
            f"{name}: wall min {lo:.2f} s, median {med:.2f} s; CPU (process and children) "
            f"min {clo:.2f} s, median {cmed:.2f} s ({rounds} rounds; target wall <= 10 s)"
        )
    k = list(walls)
    print(f"figures in a child / as eft run decides: {T.ratio_text(walls[k[1]], walls[k[0]])}")
    print(
        f"same outputs: {len(same)} of {len(pngs)} figures byte for byte, {len(same_results)} of "
        f"{len(results)} results (JSON, CSV; the build directory's path aside)"
    )


if __name__ == "__main__":
    main(int(sys.argv[sys.argv.index("--rounds") + 1]) if "--rounds" in sys.argv else 5)
