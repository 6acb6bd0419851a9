"""Reader targets of the fuzz runs: healthy seed files, mutations, and the rule they obey.

Every reader of eftcli either returns a clean result - every number it hands on finite -
or raises :class:`eftcli.errors.EftError`; it never raises anything else, never hangs and
never writes a non-finite value.  A :class:`Target` names one reader, how to make its
healthy seed files, and which numbers of its result must be finite.  :data:`TARGETS` is
the registry: ``tests/test_fuzz.py`` runs a few hundred mutated inputs per target in the
normal test run, ``fuzz/run.py`` (``make fuzz``) ten thousand or more.  A new reader is
one more :func:`register` call.

Mutations are seeded (``random.Random``), so a failure is replayed from its target name,
seed and index (:func:`mutated`).
"""

from __future__ import annotations

import io
import json
import math
import random
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data"
SYSTEM = ROOT / "pipelines" / "sdof-cart" / "system.toml"


@dataclass(frozen=True)
class Target:
    """One reader under fuzzing.

    Attributes
    ----------
    name : str
        Registry key, e.g. ``"run-csv"``.
    suffix : str
        File suffix the reader dispatches on (``".csv"``, ``".h5"``...).
    seeds : callable
        ``seeds(workdir) -> list[bytes]``: healthy inputs (the reader accepts them).
    read : callable
        ``read(path, workdir) -> result``: calls the reader (and what it feeds).
    numbers : callable
        ``numbers(result) -> iterable``: every number of the result that must be finite.
    binary : bool
        Mutate as bytes only (HDF5); text targets also get line and token mutations.
    specials : callable
        ``specials() -> list[bytes]``: hand-made inputs of the failure classes found
        before (BOM, CR line ends, 400-digit integers, ...), run before the mutations.
    """

    name: str
    suffix: str
    seeds: Callable[[Path], list[bytes]]
    read: Callable[[Path, Path], Any]
    numbers: Callable[[Any], Iterable[Any]]
    binary: bool = False
    specials: Callable[[], list[bytes]] = field(default=lambda: [])


TARGETS: dict[str, Target] = {}


def register(target: Target) -> Target:
    """Add a target to :data:`TARGETS`."""
    TARGETS[target.name] = target
    return target


# -- outcome of one input ------------------------------------------------------------------
@dataclass(frozen=True)
class Outcome:
    """What a reader did with one input: ``"clean"``, ``"refused"`` (an EftError),
    ``"crash"`` (any other exception), ``"non-finite"`` (a clean result holding NaN or
    infinity) or ``"hang"`` (set by the runner)."""

    kind: str
    detail: str = ""


def non_finite(values: Iterable[Any]) -> bool:
    """True when any number (scalar or array) in ``values`` is NaN or infinite."""
    for v in values:
        if isinstance(v, bool) or v is None or isinstance(v, str):
            continue
        if isinstance(v, int | float):
            if not math.isfinite(v):
                return True
            continue
        a = np.asarray(v)
        if a.dtype.kind in "fc" and not bool(np.all(np.isfinite(a))):
            return True
    return False


def run_one(target: Target, data: bytes, workdir: Path, index: int = 0) -> Outcome:
    """Write ``data`` to a file and feed it to the target's reader."""
    from eftcli.errors import EftError

    path = workdir / f"input{index % 7}{target.suffix}"
    path.write_bytes(data)
    try:
        result = target.read(path, workdir)
    except EftError as exc:
        return Outcome("refused", str(exc).splitlines()[0][:200] if str(exc) else "")
    except Exception as exc:  # the defect the fuzzing looks for
        import traceback

        where = traceback.extract_tb(exc.__traceback__)[-1]
        return Outcome(
            "crash",
            f"{type(exc).__name__}: {str(exc)[:150]} at {Path(where.filename).name}:{where.lineno}",
        )
    if non_finite(target.numbers(result)):
        return Outcome("non-finite", "a clean result holds NaN or infinity")
    return Outcome("clean")


# -- mutations -----------------------------------------------------------------------------
#: Tokens spliced into text inputs: the failure classes of real damaged files.
TOKENS = [
    b"1e308",
    b"-1e308",
    b"1e309",
    b"nan",
    b"inf",
    b"-inf",
    b"5e-324",
    b"0",
    b"-0",
    b"1e20",
    b"100000000000000000000",
    b"9" * 400,
    b"9" * 4400,
    b"1.2.3",
    b"0x10",
    b"1_000",
    b"",
    b"\r",
    b"\r\n",
    b"\n",
    b"\xef\xbb\xbf",
    b"\x00",
    b",",
    b'"',
    b"#",
    b"[",
    b"{",
    b"=",
    b"/",
    b"\xff\xfe",
    b"\t",
    b"-",
    b"2026-",
    b"1" * 131073,
]


def _number_spans(data: bytes) -> list[tuple[int, int]]:
    import re

    return [m.span() for m in re.finditer(rb"[-+]?\d+(\.\d*)?([eE][-+]?\d+)?", data[:200_000])]


def mutate(data: bytes, rng: random.Random, binary: bool) -> bytes:
    """One random mutation of ``data`` (bytes; line and token edits for text)."""
    b = bytearray(data)
    n = len(b)
    ops = ["flip", "insert", "delete", "duplicate", "truncate", "zero", "random"]
    if not binary:
        ops += ["token", "number", "number", "line-delete", "line-dup", "line-swap", "eol", "bom"]
    op = rng.choice(ops)
    at = rng.randrange(n + 1) if n else 0
    if op == "flip" and n:
        i = rng.randrange(n)
        b[i] ^= 1 << rng.randrange(8)
    elif op == "insert":
        b[at:at] = bytes([rng.randrange(256)]) * rng.choice((1, 1, 2, 8))
    elif op == "delete" and n:
        del b[at : at + rng.choice((1, 1, 4, 64, 512))]
    elif op == "duplicate" and n:
        span = b[at : at + rng.choice((1, 16, 256, 4096))]
        b[at:at] = span
    elif op == "truncate":
        del b[at:]
    elif op == "zero" and n:
        k = rng.choice((8, 64, 512))
        b[at : at + k] = bytes(len(b[at : at + k]))
    elif op == "random" and n:
        k = rng.choice((1, 4, 32))
        b[at : at + k] = bytes(rng.randrange(256) for _ in range(len(b[at : at + k])))
    elif op == "token":
        b[at:at] = rng.choice(TOKENS)
    elif op == "number":
        spans = _number_spans(bytes(b))
        if spans:
            lo, hi = rng.choice(spans)
            b[lo:hi] = rng.choice(TOKENS[:17])
    elif op.startswith("line"):
        lines = bytes(b).split(b"\n")
        if len(lines) > 1:
            i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
            if op == "line-delete":
                del lines[i]
            elif op == "line-dup":
                lines.insert(i, lines[i])
            else:
                lines[i], lines[j] = lines[j], lines[i]
        b = bytearray(b"\n".join(lines))
    elif op == "eol":
        b = bytearray(bytes(b).replace(b"\n", rng.choice((b"\r", b"\r\n"))))
    elif op == "bom":
        b[0:0] = b"\xef\xbb\xbf"
    return bytes(b)


def mutated(target: Target, seeds: list[bytes], seed: int, count: int) -> Iterator[bytes]:
    """``count`` inputs: the target's specials, then seeds with 1-3 mutations each."""
    rng = random.Random(seed)
    specials = target.specials()
    for i in range(count):
        if i < len(specials):
            yield specials[i]
            continue
        data = rng.choice(seeds)
        for _ in range(rng.choice((1, 1, 2, 3))):
            data = mutate(data, rng, target.binary)
        yield data


# -- seeds and readers ---------------------------------------------------------------------
def _reader(module: str, name: str, **kwargs: Any) -> Callable[[Path, Path], Any]:
    """A target's ``read``: ``module.name(path, **kwargs)``."""

    def read(path: Path, workdir: Path) -> Any:
        import importlib

        return getattr(importlib.import_module(module), name)(path, **kwargs)

    return read


def _csv(header: list[str], rows: Iterable[Iterable[float]]) -> bytes:
    lines = [",".join(header)] + [",".join(f"{v:.6g}" for v in r) for r in rows]
    return ("\n".join(lines) + "\n").encode()


def _head(path: Path, lines: int) -> bytes:
    return b"\n".join(path.read_bytes().splitlines()[:lines]) + b"\n"


def _run_csv_seeds(workdir: Path) -> list[bytes]:
    t = np.arange(300) * 0.005
    x = np.exp(-0.2 * t) * np.cos(2 * np.pi * 1.6 * t)
    return [
        _head(SAMPLE / "sdof-cart" / "free_vibration.csv", 300),
        _csv(
            ["time [s]", "displacement (in)", "velocity"], zip(t, x, np.gradient(x, t), strict=True)
        ),
        b"# a comment\n" + _head(SAMPLE / "sdof-cart" / "valve_sweep.csv", 200),
    ]


def _h5(build: Callable[[Any], None]) -> bytes:
    import h5py

    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        build(f)
    return buf.getvalue()


def _run_h5_seeds(workdir: Path) -> list[bytes]:
    t = np.arange(200) * 0.005
    x = np.sin(2 * np.pi * 1.6 * t)

    def with_time(f: Any) -> None:
        f.create_dataset("time", data=t)
        f.create_dataset("displacement", data=x).attrs["units"] = "in"
        f.create_dataset("velocity", data=np.gradient(x, t).astype(np.float32))

    def with_rate(f: Any) -> None:
        f.attrs["rate"] = 200.0
        f.create_dataset("displacement", data=x)
        f.create_dataset("spool", data=(0.5 * x).astype(np.float32)).attrs["units"] = b"fraction"
        f.create_dataset("count", data=np.arange(200, dtype=np.int16))

    def with_dt(f: Any) -> None:
        f.attrs["dt"] = 0.005
        f.create_dataset("displacement", data=x, chunks=(50,), compression="gzip")
        f.create_dataset("velocity", data=x)
        f.create_group("meta").attrs["note"] = "not a channel"

    return [_h5(with_time), _h5(with_rate), _h5(with_dt)]


def _run_h5_specials() -> list[bytes]:
    n = 100
    t = np.arange(n) * 0.01
    out = []
    for ds in (
        np.array(["a"] * n, dtype="S3"),
        np.zeros(n, dtype=[("a", "f8"), ("b", "i4")]),
        np.zeros((n, 2)),
        np.full(n, 1e308),
        np.full(n, np.inf),
        np.zeros(n, dtype=complex),
    ):
        out.append(
            _h5(
                lambda f, ds=ds: (
                    f.create_dataset("time", data=t),
                    f.create_dataset("displacement", data=ds),
                )
            )
        )

    def vlen(f: Any) -> None:
        import h5py

        f.create_dataset("time", data=t)
        f.create_dataset("displacement", (n,), dtype=h5py.vlen_dtype(np.float64))

    out.append(_h5(vlen))
    for attrs in (
        {"rate": 0},
        {"rate": -5.0},
        {"dt": 1e308},
        {"dt": np.nan},
        {"rate": "x"},
        {"dt": [1, 2]},
    ):
        out.append(
            _h5(
                lambda f, a=attrs: (
                    f.attrs.update(a),
                    f.create_dataset("displacement", data=np.zeros(n)),
                )
            )
        )
    return out


def _run_numbers(run: Any) -> Iterable[Any]:
    return [run.dt, run.t0, *run.channels.values()]


def _text_specials(seed: bytes) -> list[bytes]:
    """The text failure classes: BOM, CRLF, CR only, a 131,073-character field, 1e308."""
    lines = seed.split(b"\n")
    return [
        b"\xef\xbb\xbf" + seed,
        seed.replace(b"\n", b"\r\n"),
        seed.replace(b"\n", b"\r"),
        b"\n".join([*lines[:2], b"1" * 131073 + b"," + lines[2], *lines[3:]]),
        b"\n".join([lines[0], *(b"1e308," + ln for ln in lines[1:5])]),
        b"\n".join([lines[0], *(ln + b"," for ln in lines[1:])]),
    ]


register(
    Target(
        "run-csv",
        ".csv",
        _run_csv_seeds,
        _reader("eftcli.runs", "read_run", drop_nan=True),
        _run_numbers,
        specials=lambda: _text_specials(_head(SAMPLE / "sdof-cart" / "free_vibration.csv", 100)),
    )
)
register(
    Target(
        "run-hdf5",
        ".h5",
        _run_h5_seeds,
        _reader("eftcli.runs", "read_run", drop_nan=True),
        _run_numbers,
        True,
        _run_h5_specials,
    )
)


def _read_static(path: Path, workdir: Path) -> Any:
    from eftcli.identify.structure import identify_stiffness
    from eftcli.runs import read_table

    table = read_table(path, require=["displacement", "force"])
    fit = identify_stiffness(table.column("displacement"), table.column("force"), bilinear=True)
    return table, fit


register(
    Target(
        "static-csv",
        ".csv",
        lambda w: [_head(SAMPLE / "sdof-cart" / "static_load.csv", 60)],
        _read_static,
        lambda r: [*r[0].columns.values(), *(v for v in r[1].to_dict().values())],
        specials=lambda: (
            _text_specials(_head(SAMPLE / "sdof-cart" / "static_load.csv", 30))
            + [b"displacement,force\n1e308,1\n-1e308,2\n1,1e308\n2,-1e308\n3,1\n4,2\n5,3\n"]
        ),
    )
)


def _command_seeds(workdir: Path) -> list[bytes]:
    from eftcli.force_commands import format_command, make_sweep

    sweep = make_sweep(1.0, f_max=5.0, duration=2.0, dt=0.01)
    return [format_command(sweep.trace, sweep.note()).encode()]


def _command_specials() -> list[bytes]:
    head = b"# n\n%s\n0.01\n\n\n\n\n\n\n\n"
    body = b"0\n1\n0\n"
    return [
        head % b"100000000000000000000" + body,
        head % b"1000000000000" + body,
        b"\xef\xbb\xbf" + head % b"3" + body,
        (head % b"3" + body).replace(b"\n", b"\r\n"),
        (head % b"3" + body).replace(b"\n", b"\r"),
        head % b"3" + b"0\n" + b"x" * 200_000 + b"\n0\n",
        head % b"3" + b"0\n1e308\n0\n",
        head % b"9" * 1 + b"0\n" * 9,
        b"#" + b"n" * 100_000 + b"\n3\n0.01\n\n\n\n\n\n\n\n0\n1\n0\n",
    ]


register(
    Target(
        "command",
        ".txt",
        _command_seeds,
        _reader("eftcli.force_commands", "read_command"),
        lambda tr: [tr.samples, tr.dt],
        specials=_command_specials,
    )
)


def _toml_specials() -> list[bytes]:
    text = SYSTEM.read_bytes()
    return [
        text.replace(b"weight = 15.5", b"weight = " + b"9" * 400),
        text.replace(b"weight = 15.5", b"weight = " + b"9" * 4400),
        b"a = " + b"[" * 5000 + b"]" * 5000 + b"\n",
        b"a = " + b"{b=" * 3000 + b"1" + b"}" * 3000 + b"\n",
        text.replace(b"p_gain = 0.8059", b"p_gain = 0"),
        text.replace(b"weight = 15.5", b"weight = 5e-324"),
        text.replace(b"rated_pressure = 1.0", b"rated_pressure = 5e-324"),
        text.replace(b"stiffness = 3.96", b"stiffness = 0"),
        b"\xef\xbb\xbf" + text,
        text.replace(b"\n", b"\r"),
        text.replace(b"\n", b"\r\n"),
    ]


def _read_system(path: Path, workdir: Path) -> Any:
    """The system file, everything derived from it, and the design steps it says are ready
    (a system file that `eft config check` calls ready must not crash them later; the P-gain
    search of `design gain`, about a second, is left to tests/test_cli_damaged.py)."""
    from eftcli.config import STEP_REQUIREMENTS, load_system, readiness
    from eftcli.design.compensation import design_compensation
    from eftcli.design.flowtest import flow_test_plan

    cfg = load_system(path)
    values = [v for _, v, _, _ in cfg.summary()]
    ready = {step for step, missing in readiness(cfg).items() if not missing}
    for step in ready:
        values += [cfg.require(k) for k in STEP_REQUIREMENTS[step]]
    if cfg.has("structure.stiffness") and cfg.has("structure.mass"):
        values.append(cfg.natural_frequency_hz())
    if "design compensation" in ready:
        d = design_compensation(cfg)
        values += [d.compensation_gain, d.lead_time, *d.lead_coefficients]
    if "design flow-test" in ready:
        plan = flow_test_plan(cfg)
        values += [plan.frequency_initial, plan.frequency_secant]
    return values


register(
    Target(
        "system-toml",
        ".toml",
        lambda w: [
            SYSTEM.read_bytes(),
            (ROOT / "pipelines" / "one-story" / "system.toml").read_bytes(),
        ],
        _read_system,
        lambda values: values,
        specials=_toml_specials,
    )
)


def _read_flow(path: Path, workdir: Path) -> Any:
    from eftcli.flowtable import read_flow_table

    curve = read_flow_table(path)
    return curve, curve.initial_gain(), curve.spool_for(np.linspace(-600, 600, 13))


register(
    Target(
        "flow-table",
        ".csv",
        lambda w: [
            (SAMPLE / "sdof-cart" / "table_4_2_flow.csv").read_bytes(),
            b"spool,flow,extrapolated,samples,run1\n"
            + b"".join(
                f"{s:.1f},{100 * s:.4f},false,12,{'' if abs(s) > 0.8 else f'{100 * s:.4f}'}\n".encode()
                for s in np.round(np.linspace(-1, 1, 21), 1)
            ),
        ],
        _read_flow,
        lambda r: [r[0].spool, r[0].flow, r[1], r[2]],
        specials=lambda: _text_specials((SAMPLE / "sdof-cart" / "table_4_2_flow.csv").read_bytes()),
    )
)


def _stiffness_specials() -> list[bytes]:
    return [
        b'{"stiffness": 1' + b"0" * 400 + b"}",
        b'{"stiffness": 1' + b"0" * 5000 + b"}",
        b'{"stiffness": 1e309}',
        b"[" * 100_000,
        b'{"stiffness": true}',
        b"\xef\xbb\xbf" + b'{"stiffness": 3.9}',
    ]


register(
    Target(
        "stiffness-json",
        ".json",
        lambda w: [
            json.dumps(
                {"stiffness": 3.96, "stiffness_2": 2.0, "precompression": 1.0, "r_squared": 0.99}
            ).encode(),
            b'{"stiffness": 8.65, "stiffness_2": null, "precompression": null}',
        ],
        _reader("eftcli.identify.springs", "read_stiffness_result"),
        lambda r: list(r.values()),
        specials=_stiffness_specials,
    )
)


# -- the campaign file ---------------------------------------------------------------------
def _campaign_seeds(workdir: Path) -> list[bytes]:
    from eftcli.store import record_result

    d = workdir / "seed-campaign"
    d.mkdir(exist_ok=True)
    camp = d / "campaign.h5"
    camp.unlink(missing_ok=True)
    (d / "in.txt").write_text("input\n")
    record_result(camp, "system", {"mass": 0.04, "spring": "linear"}, units={"mass": "kip*s^2/in"})
    record_result(
        camp,
        "identify/flow",
        {"initial_flow_gain": 1003.0, "runs": [1, 2, 3], "meta": {"k": [1.5, "x"]}},
        inputs=[d / "in.txt"],
        tables={"flow_curve": {"spool": np.linspace(-1, 1, 5), "flow": np.linspace(-500, 500, 5)}},
    )
    record_result(camp, "check/record", {"verdict": "pass"}, status="failed", note="a note")
    record_result(camp, "identify/flow", {"initial_flow_gain": 1001.0, "a/b": 1})
    sealed = camp.read_bytes()
    return [sealed, _legacy(sealed, d)]


def _legacy(sealed: bytes, workdir: Path) -> bytes:
    """The same campaign in the first format (no checksum block, no content_sha256)."""
    import h5py

    out = workdir / "legacy.h5"
    with h5py.File(io.BytesIO(sealed), "r") as src, h5py.File(out, "w", track_order=True) as dst:
        for k, v in src.attrs.items():
            dst.attrs[k] = v
        dst.attrs["format_version"] = 1
        src.copy(src["steps"], dst, name="steps")

        def strip(name: str, obj: Any) -> None:
            if "content_sha256" in obj.attrs:
                del obj.attrs["content_sha256"]

        dst.visititems(strip)
    return out.read_bytes()


def _campaign_specials() -> list[bytes]:
    return [
        b"",
        b"garbage",
        b"\x89HDF\r\n\x1a\n" + bytes(600),
        b"eftcli-campaign checksum\n" + bytes(1000),
    ]


def _read_campaign(path: Path, workdir: Path) -> Any:
    from eftcli.store import current_versions, list_versions

    versions = list_versions(path, full=True)
    current_versions(path)
    return versions


def _campaign_numbers(versions: Any) -> Iterable[Any]:
    """Result values must be finite; table columns may hold NaN (a missing cell), not inf."""
    out: list[Any] = []

    def walk(v: Any) -> None:
        if isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)
        else:
            out.append(v)

    for v in versions:
        walk(v.result)
        for cols in v.tables.values():
            for a in cols.values():
                a = np.asarray(a)
                if a.dtype.kind == "f":
                    out.append(np.nan_to_num(a, nan=0.0, posinf=np.inf, neginf=-np.inf))
    return out


register(
    Target(
        "campaign",
        ".h5",
        _campaign_seeds,
        _read_campaign,
        _campaign_numbers,
        binary=True,
        specials=_campaign_specials,
    )
)


def _store_add(path: Path, workdir: Path) -> Any:
    """``eft store add`` of a result file: what reaches the campaign file."""
    from eftcli.store import list_versions
    from eftcli.store_import import import_files

    camp = workdir / "store-add.h5"
    camp.unlink(missing_ok=True)
    import_files(camp, "x", [path])
    return list_versions(camp, full=True)


register(
    Target(
        "store-add-json",
        ".json",
        lambda w: [
            json.dumps(
                {"units": {"k": "kip/in"}, "k": 3.96, "list": [1, 2.5], "nested": {"a": [1, "b"]}}
            ).encode()
        ],
        _store_add,
        _campaign_numbers,
        specials=lambda: [
            b'{"a/b": 1}',
            b'{"a": 18446744073709551617}',
            b'{"a": 1e309}',
            b'{".": 1, "%2F": 2, "": 3}',
            b'{"a": "\\u0000"}',
            b'{"a": ' + b"[" * 5000 + b"]" * 5000 + b"}",
        ],
    )
)
register(
    Target(
        "store-add-csv",
        ".csv",
        lambda w: [(SAMPLE / "sdof-cart" / "table_4_2_flow.csv").read_bytes()],
        _store_add,
        _campaign_numbers,
        specials=lambda: [b"a/b,c\n1,2\n", b"a,b\ninf,1\n", b"a\n" + b"9" * 400 + b"\n"],
    )
)


# -- ground-motion records (eftcli.records) ------------------------------------------------
def _at2_seed(lines: int = 104) -> bytes:
    """The first 100 value lines (500 samples) of the shipped AT2 record, NPTS to match."""
    return _head(SAMPLE / "synthetic_record.at2", lines).replace(
        b"NPTS=   3001", f"NPTS= {5 * (lines - 4):6d}".encode()
    )


def _at2_specials() -> list[bytes]:
    head = _at2_seed(60)
    return [
        head.replace(b"DT= 0.01000", b"DT= 1e308"),
        head.replace(b"NPTS=    280", b"NPTS= 100000000000000000000"),
        head.replace(b"3.3733496E-05", b"1e308"),
        b"\xef\xbb\xbf" + head,
        head.replace(b"\n", b"\r"),
    ]


def _record_numbers(trace: Any) -> Iterable[Any]:
    return [trace.samples, trace.dt, trace.t0]


register(
    Target(
        "record-at2",
        ".at2",
        lambda w: [_at2_seed()],
        _reader("eftcli.records", "read_record"),
        _record_numbers,
        specials=_at2_specials,
    )
)
register(
    Target(
        "record-text",
        ".csv",
        lambda w: [
            (
                "time,acceleration\n"
                + "".join(f"{0.01 * k:.2f},{0.1 * math.sin(0.07 * k):.6f}\n" for k in range(400))
            ).encode()
        ],
        _reader("eftcli.records", "read_record", units="g"),
        _record_numbers,
        specials=lambda: [
            b"time,acceleration\n"
            + b"".join(f"{0.01 * k:.2f},{1e308 if k == 9 else 0.1}\n".encode() for k in range(40))
        ],
    )
)


def _format_seed(fmt: str) -> Callable[[Path], list[bytes]]:
    """Seeds of one more record format: the file the reader tests fuzz too, written in the
    format's documented layout (``tests/record_samples.py``, :func:`format_samples`)."""

    def seeds(workdir: Path) -> list[bytes]:
        import sys

        tests = str(ROOT / "tests")
        if tests not in sys.path:
            sys.path.insert(0, tests)
        import record_samples

        return [record_samples.format_samples()[fmt][1]]

    return seeds


def _records_numbers(traces: Any) -> Iterable[Any]:
    return [v for tr in traces for v in _record_numbers(tr)]


# Every component and quantity of the file (read_records): COSMOS, DMG and GeoNet files
# hold several, and read_record would refuse them without --component.
for _fmt, _suffix in (
    ("knet", ".NS"),
    ("cosmos", ".V2"),
    ("dmg", ".v2"),
    ("smc", ".smc"),
    ("esm", ".ASC"),
    ("geonet", ".V2A"),
):
    register(
        Target(
            f"record-{_fmt}",
            _suffix,
            _format_seed(_fmt),
            _reader("eftcli.records", "read_records"),
            _records_numbers,
        )
    )


__all__ = ["TARGETS", "TOKENS", "Outcome", "Target", "mutate", "mutated", "register", "run_one"]
