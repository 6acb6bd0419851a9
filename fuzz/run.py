"""``make fuzz``: 10,000+ mutated inputs per reader, and kill -9 of campaign writers.

Usage::

    .venv/bin/python -m fuzz.run [--count 10000] [--seed 1] [--kills 200] [--jobs 2]
                                 [--target NAME ...] [--out build/fuzz/report.json]

Each target of :data:`fuzz.targets.TARGETS` runs in its own worker process, in-process
input after input (the readers' own bounded reads fork where they must).  An input whose
reader has not returned after :data:`HANG_S` seconds is a hang: a Python-level loop is
stopped by an alarm, a stuck C library by ``faulthandler`` ending the worker, which the
runner notices, counts, and restarts past that input.  The worker's address space is
limited to :data:`MEMORY_LIMIT` bytes so that an input asking for an absurd allocation
fails at once (counted apart, as "memory").

The report lists, per target, the inputs run and their outcomes (clean, refused,
crash, non-finite, hang, memory), and every distinct failure with its count and the
index that replays it (``fuzz.targets.mutated(target, seeds, seed, index + 1)``).  The
exit code is 0 when no target has a crash, hang, memory failure or non-finite output, and
the kill -9 run lost nothing.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Seconds after which an input counts as a hang.
HANG_S = 30.0
#: Address-space limit of a worker, bytes.
MEMORY_LIMIT = 6 << 30
BAD = ("crash", "non-finite", "hang", "memory")


# -- the worker ------------------------------------------------------------------------------
def _worker(name: str, count: int, seed: int, start: int, log: Path) -> None:
    import faulthandler
    import resource
    import signal

    import eftcli.bounded as bounded
    import eftcli.store_integrity as integrity
    from fuzz.targets import TARGETS, Outcome, mutated, run_one

    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    # Bounded reads give up sooner than in real use: a damaged HDF5 file costs 2 s, not 5.
    bounded.READ_TIMEOUT_S = 2.0
    integrity.QUICK_SCAN_S = 0.5
    target = TARGETS[name]

    def alarm(signum, frame):
        raise TimeoutError("hang")

    signal.signal(signal.SIGALRM, alarm)
    with tempfile.TemporaryDirectory(prefix=f"fuzz-{name}-") as tmp, open(log, "a") as out:
        work = Path(tmp)
        seeds = target.seeds(work)
        for i, data in enumerate(mutated(target, seeds, seed, count)):
            if i < start:
                continue
            out.write(json.dumps({"start": i}) + "\n")
            out.flush()
            faulthandler.dump_traceback_later(HANG_S + 10, exit=True, file=open(os.devnull, "w"))
            signal.setitimer(signal.ITIMER_REAL, HANG_S)
            try:
                outcome = run_one(target, data, work, i)
            except MemoryError:
                outcome = Outcome("memory", "MemoryError")
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
                faulthandler.cancel_dump_traceback_later()
            if outcome.kind == "crash" and outcome.detail.startswith("TimeoutError: hang"):
                outcome = Outcome("hang", f"longer than {HANG_S:g} s")
            if outcome.kind == "crash" and outcome.detail.startswith("MemoryError"):
                outcome = Outcome("memory", outcome.detail)
            record = {"i": i, "kind": outcome.kind}
            if outcome.kind in BAD:
                record["detail"] = outcome.detail
            out.write(json.dumps(record) + "\n")
            out.flush()


# -- the runner ------------------------------------------------------------------------------
def _run_target(name: str, count: int, seed: int, logdir: Path) -> dict:
    """Run one target to the end, restarting its worker past an input that killed it."""
    log = logdir / f"{name}.jsonl"
    log.unlink(missing_ok=True)
    start = 0
    t0 = time.monotonic()
    while True:
        cmd = [sys.executable, "-m", "fuzz.run", "--worker", name, "--count", str(count)]
        cmd += ["--seed", str(seed), "--start", str(start), "--log", str(log)]
        rc = subprocess.call(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        lines = [json.loads(x) for x in log.read_text().splitlines()] if log.exists() else []
        done = {r["i"] for r in lines if "kind" in r}
        started = [r["start"] for r in lines if "start" in r]
        if rc == 0 and len(done) >= count:
            break
        # The worker died on the last input it started: that input is a hang or a crash.
        last = max(started) if started else start
        if last not in done:
            kind = "hang" if rc in (1, -9) or rc > 128 else "crash"
            with open(log, "a") as out:
                out.write(
                    json.dumps({"i": last, "kind": kind, "detail": f"worker ended ({rc})"}) + "\n"
                )
        start = last + 1
        if start >= count:
            break
    records = [json.loads(x) for x in log.read_text().splitlines()]
    kinds = collections.Counter(r["kind"] for r in records if "kind" in r)
    classes: dict[str, dict] = {}
    for r in records:
        if r.get("kind") in BAD:
            c = classes.setdefault(
                f"{r['kind']}: {r['detail']}", {"count": 0, "first_index": r["i"]}
            )
            c["count"] += 1
    return {
        "inputs": sum(kinds.values()),
        "outcomes": dict(kinds),
        "failures": classes,
        "seconds": round(time.monotonic() - t0, 1),
    }


def _kill9(kills: int, seed: int) -> dict:
    from fuzz.kill9 import kill_writers

    with tempfile.TemporaryDirectory(prefix="fuzz-kill9-") as tmp:
        t0 = time.monotonic()
        r = kill_writers(Path(tmp) / "campaign.h5", kills, seed=seed)
        return {**r.__dict__, "ok": r.ok, "seconds": round(time.monotonic() - t0, 1)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=10_000, help="inputs per target")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--kills", type=int, default=200, help="writers killed (kill -9)")
    ap.add_argument("--jobs", type=int, default=2, help="targets run at the same time")
    ap.add_argument("--target", action="append", help="run only this target (repeatable)")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "fuzz" / "report.json")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--start", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--log", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    if args.worker:
        _worker(args.worker, args.count, args.seed, args.start, args.log)
        return 0

    from concurrent.futures import ThreadPoolExecutor

    from fuzz.targets import TARGETS

    names = args.target or list(TARGETS)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    logdir = args.out.parent
    report: dict = {"count": args.count, "seed": args.seed, "targets": {}}
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = {n: pool.submit(_run_target, n, args.count, args.seed, logdir) for n in names}
        for n in names:
            r = futures[n].result()
            report["targets"][n] = r
            bad = sum(r["outcomes"].get(k, 0) for k in BAD)
            o = r["outcomes"]
            print(
                f"{n:15s} {r['inputs']:6d} inputs  clean {o.get('clean', 0):6d}  refused "
                f"{o.get('refused', 0):6d}  crash {o.get('crash', 0)}  non-finite "
                f"{o.get('non-finite', 0)}  hang {o.get('hang', 0)}  memory {o.get('memory', 0)}"
                f"  ({r['seconds']:.0f} s)",
                flush=True,
            )
            for what, c in sorted(r["failures"].items(), key=lambda kv: -kv[1]["count"])[:10]:
                print(f"    {c['count']:5d} x {what[:150]} (first: input {c['first_index']})")
            if bad:
                report.setdefault("failed", []).append(n)
    if args.kills:
        k = _kill9(args.kills, args.seed)
        report["kill9"] = k
        print(
            f"kill -9: {k['kills']} writers killed, {k['committed']} versions committed, "
            f"{k['in_file']} in the file, {k['lost']} lost, {k['duplicated']} duplicated, "
            f"{k['temp_files_after_kills']} temporary file(s) after the kills, "
            f"{k['temp_files_after_next_write']} after the next write, "
            f"store check {'ok' if k['check_ok'] else 'FAILED'} ({k['seconds']:.0f} s)",
            flush=True,
        )
        if not k["ok"]:
            report.setdefault("failed", []).append("kill9")
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"report: {args.out}")
    return 1 if report.get("failed") else 0


if __name__ == "__main__":
    sys.exit(main())
