"""Benchmark of the command line's start-up: ``eft --help`` against a minimal two-command typer
app's ``--help`` (and ``python -c pass``), ``eft <command> --help`` of a few commands, and
``eft make-command`` on a 40-s record against its library call.

Every case runs as a fresh process, as a user starts it; the cases are interleaved over the
rounds and reported as min and median, with the ratios to the bare typer app (target:
``eft --help`` <= 1.0x).  Also: which heavy libraries each ``--help`` imported (none is the
target) and whether every module of eftcli has a current byte-compiled file (``make venv``
compiles them: where ``.pyc`` files cannot be written at run time, every start would compile).

Run: ``.venv/bin/python benchmarks/bench_cli.py [--rounds N]`` (default 9).
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))

import _timing as T  # noqa: E402

EFT = [sys.executable, "-m", "eftcli.cli.main"]
HEAVY = ("numpy", "scipy", "pandas", "matplotlib", "h5py", "numba")

#: The reference: the smallest typer app with two commands, as its documentation writes one.
BARE_APP = '''
import typer

app = typer.Typer()


@app.command()
def hello(name: str = typer.Option("world", help="Who to greet.")):
    """Greet someone."""
    print(f"hello {name}")


@app.command()
def bye(name: str = typer.Option("world", help="Who to leave.")):
    """Say goodbye."""
    print(f"bye {name}")


if __name__ == "__main__":
    app()
'''

_IMPORTED = """
import sys
from eftcli.cli.main import app
try:
    app({args!r}, prog_name="eft")
except SystemExit:
    pass
print(",".join(m for m in {heavy!r} if m in sys.modules), file=sys.stderr)
"""


def heavy_imports(args: list[str]) -> str:
    res = subprocess.run(
        [sys.executable, "-c", _IMPORTED.format(args=args, heavy=HEAVY)],
        capture_output=True,
        text=True,
        check=True,
    )
    return res.stderr.strip().splitlines()[-1] if res.stderr.strip() else ""


def compiled_modules() -> tuple[int, int]:
    """(modules of eftcli with a current .pyc, all modules)."""
    sources = sorted((ROOT / "eftcli").rglob("*.py"))
    current = 0
    for src in sources:
        pyc = Path(importlib.util.cache_from_source(str(src)))
        if pyc.is_file() and pyc.stat().st_mtime >= src.stat().st_mtime:
            current += 1
    return current, len(sources)


def main(rounds: int) -> None:
    print(T.machine())
    with tempfile.TemporaryDirectory() as tmp:
        bare = Path(tmp) / "bare_app.py"
        bare.write_text(BARE_APP)
        helps = {
            "python -c pass": [sys.executable, "-c", "pass"],
            "bare typer app --help": [sys.executable, str(bare), "--help"],
            "eft --help": [*EFT, "--help"],
            "eft simulate --help": [*EFT, "simulate", "--help"],
            "eft check --help": [*EFT, "check", "--help"],
            "eft identify valve --help": [*EFT, "identify", "valve", "--help"],
        }
        times = T.interleaved({k: T.process(v, cwd=ROOT) for k, v in helps.items()}, rounds)
    ref = times["bare typer app --help"]
    for name, ts in times.items():
        extra = "" if name == "bare typer app --help" else f"; {T.ratio_text(ts, ref)} the bare app"
        print(f"{T.line(name, ts)}{extra}")
    print(
        f"target: eft --help <= 1.0x the bare typer app: {T.ratio_text(times['eft --help'], ref)}"
    )
    for args in (["--help"], ["simulate", "--help"], ["check", "--help"], ["run", "--help"]):
        got = heavy_imports(args)
        print(f"eft {' '.join(args)} imported: {got or 'none'} of {', '.join(HEAVY)}")
    cur, total = compiled_modules()
    print(f"byte-compiled: {cur} of {total} eftcli modules have a current .pyc")

    from eftcli.records.at2 import write_at2
    from eftcli.records.synthetic import synthetic_record

    with tempfile.TemporaryDirectory() as tmp:
        rec = Path(tmp) / "rec40.at2"
        write_at2(
            str(rec),
            synthetic_record(duration=40.0, dt=0.005, pga=0.3),
            ("BENCH", "40 s record, dt 0.005 s"),
        )
        out = Path(tmp) / "cmd.txt"
        cmd = [*EFT, "make-command", str(rec), "--weight", "15.5", "--out", str(out), "--force"]
        ts = T.interleaved({"m": T.process(cmd, cwd=ROOT)}, max(3, rounds // 2))["m"]
        n = sum(1 for _ in out.open()) - 10
        print(f"{T.line('eft make-command (40 s record -> ' + str(n) + ' points)', ts)}")
        from eftcli.force_commands import make_command
        from eftcli.records import read_record

        r = read_record(rec)
        t0 = time.perf_counter()
        for _ in range(20):
            make_command(r, mass=0.0401)
        lib = (time.perf_counter() - t0) / 20
        print(f"make_command library call (read once, 20 runs): {lib * 1000:.2f} ms each")


if __name__ == "__main__":
    main(int(sys.argv[sys.argv.index("--rounds") + 1]) if "--rounds" in sys.argv else 9)
