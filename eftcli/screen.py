"""Screen ground-motion records for what the equipment can run (Appendix 3, "Match Test and
Equipment Capacity", for a whole folder at once).

For each record: its format, station and component, PGA, duration, Arias intensity,
significant duration D5-95, the 5 %-damped spectral acceleration and the Fourier amplitude
at the structure's natural frequency, and the **largest scale factor whose effective-force
command passes every limit of the capacity check** (:func:`eftcli.design.capacity.check_capacity`,
what ``eft check`` runs), with the limit that binds first.

The largest passing scale is found by :func:`largest_passing_scale`.  The check's demand
grows almost in proportion to the scale (the force and the voltage exactly; the velocity,
spool opening and displacement nearly, but not exactly, because of friction, the nonlinear
springs, the pressure term of Eq. (6.1) and the flow curve), so the search starts with a
linear estimate from the check at scale 1 and refines it by the secant on log(utilisation)
against log(scale), then closes the bracket: it stops when a passing and a failing scale
lie within :data:`ACCEPT` (0.2 %) of each other, so the largest passing scale is within
0.2 % of the bisection's: typically five or six checks instead of the fifteen to twenty of a
bisection.

The check is reached through one adapter, :func:`utilisation`, the only code that reads a
:class:`~eftcli.design.capacity.CapacityCheck`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from .config import SystemConfig
from .constants import G
from .data import Trace
from .errors import EftError, OptionError
from .flowtable import FlowCurve
from .results import Result, quantity

#: The search stops when a passing and a failing scale lie within this fraction of each
#: other: the largest passing scale is then within 0.2 % of the check's boundary.
ACCEPT = 0.002
#: Checks at most per record before the search falls back to bisection of its bracket.
MAX_EVALUATIONS = 12


@dataclass(frozen=True)
class Utilisation:
    """How close a command comes to the capacity limits (the adapter's result).

    Attributes
    ----------
    ratio : float
        Largest demand/limit over the limits that grow with the command ("max" rows of the
        check); > 1 fails; ``inf`` when a demand is unbounded.
    binding : str
        The check row with that ratio (the limit that binds first).
    fixed_failure : str
        A failing row that does not depend on the scale (e.g. the damping ratio), or "".
    passed : bool
        The check's own verdict.
    """

    ratio: float
    binding: str
    fixed_failure: str
    passed: bool


def utilisation(cfg: SystemConfig, force: Trace, flow: FlowCurve | None) -> Utilisation:
    """Run the capacity check on ``force`` and summarise it (the one adapter on ``check_capacity``).

    Rows with ``kind == "max"`` scale with the command; rows with ``kind == "min"`` (the
    structural damping ratio) do not: when one of them fails, no scale passes.
    """
    from .design.capacity import check_capacity

    check = check_capacity(cfg, force, flow)
    ratio, binding, fixed = 0.0, "", ""
    for item in check.items:
        if item.kind == "max":
            r = item.value / item.limit if math.isfinite(item.value) else math.inf
            if r > ratio or not binding:
                ratio, binding = r, item.name
        elif not item.passed and not fixed:
            fixed = item.name
    return Utilisation(ratio, binding, fixed, check.passed)


@dataclass(frozen=True)
class ScaleSearch(Result):
    """The largest scale factor of a command that passes the capacity check."""

    scale: float = quantity("-", "Appendix 3", "largest passing factor on the command at scale 1")
    binding_limit: str = quantity("", "Appendix 3", "the check row that binds first")
    utilisation: float = quantity("-", "", "largest demand/limit at that scale (<= 1)")
    evaluations: int = quantity("", "", "capacity checks run")


def largest_passing_scale(
    cfg: SystemConfig,
    command: Trace,
    flow: FlowCurve | None = None,
    *,
    accept: float = ACCEPT,
    max_evaluations: int = MAX_EVALUATIONS,
) -> ScaleSearch:
    """Largest factor s such that ``s * command`` passes every limit of the capacity check.

    Parameters
    ----------
    cfg : SystemConfig
        The system file (as for ``eft check``).
    command : Trace
        Effective-force command at scale 1, kip (``make_command(..., scale=1)``).
    flow : FlowCurve, optional
        Identified flow curve (``eft check --flow``); default the linear K_v x_v.
    accept : float
        Stop when a passing and a failing scale are within this fraction of each other.

    Returns
    -------
    ScaleSearch
        ``scale`` is 0 when a limit that does not depend on the scale fails (the binding
        limit names it).
    """
    if command.units != "kip":
        raise OptionError(f"the command must be a force in kip, got {command.units}")
    evaluations = 0

    def run(s: float) -> Utilisation:
        nonlocal evaluations
        evaluations += 1
        return utilisation(cfg, replace(command, samples=command.samples * s), flow)

    s, u = 1.0, run(1.0)
    if u.fixed_failure:
        return ScaleSearch(0.0, u.fixed_failure, math.inf, evaluations)
    lo: tuple[float, Utilisation] | None = None  # largest passing scale found
    hi: tuple[float, Utilisation] | None = None  # smallest failing scale found
    prev: tuple[float, float] | None = None
    kept = ""  # which end of the bracket the last step kept (Illinois)
    weight = {"lo": 1.0, "hi": 1.0}
    while True:
        moved = ""
        if u.ratio <= 1.0 and u.passed:
            if lo is None or s > lo[0]:
                lo, moved = (s, u), "lo"
        elif hi is None or s < hi[0]:
            hi, moved = (s, u), "hi"
        if lo is not None and hi is not None:
            if hi[0] / lo[0] - 1.0 <= accept:
                break
            # Illinois: an end kept twice in a row has its weight halved (no stagnation)
            other = "hi" if moved == "lo" else "lo"
            if moved:
                weight[moved] = 1.0
                weight[other] = weight[other] / 2 if kept == other else weight[other]
                kept = other
        if evaluations >= max_evaluations:
            if lo is None:
                raise EftError(
                    f"{command.provenance.source}: no passing scale found in {evaluations} checks"
                )
            break
        s_new = _next_scale(s, u.ratio, prev, lo, hi, weight, accept)
        prev = (s, u.ratio)
        s, u = s_new, run(s_new)
    assert lo is not None
    binding = hi[1].binding if hi is not None else lo[1].binding
    return ScaleSearch(lo[0], binding, lo[1].ratio, evaluations)


def _next_scale(
    s: float,
    ratio: float,
    prev: tuple[float, float] | None,
    lo: tuple[float, Utilisation] | None,
    hi: tuple[float, Utilisation] | None,
    weight: dict[str, float],
    accept: float,
) -> float:
    """The next scale to check.

    The demand is nearly a power of the scale, so the search works on log(utilisation)
    against log(scale).  Before a failing scale is known: the secant through the last two
    checks, aimed a little beyond the limit so that the next check brackets it.  With a
    bracket: regula falsi with the Illinois weights (superlinear, never stagnating on one
    end), bisection where a demand is unbounded.
    """
    if lo is not None and hi is not None:
        (a, ua), (b, ub) = (lo[0], lo[1].ratio), (hi[0], hi[1].ratio)
        if not math.isfinite(ub) or ua <= 0.0:
            return math.sqrt(a * b)
        xa, xb = math.log(a), math.log(b)
        fa, fb = weight["lo"] * math.log(ua), weight["hi"] * math.log(ub)
        x = (xa * fb - xb * fa) / (fb - fa) if fb != fa else 0.5 * (xa + xb)
        w = xb - xa
        x = min(max(x, xa + 0.25 * accept), xb - 0.25 * accept) if w > accept else 0.5 * (xa + xb)
        return math.exp(x)
    if not math.isfinite(ratio):
        return s / 2
    if ratio <= 0.0:
        return s * 10
    p = 1.0
    if prev is not None and math.isfinite(prev[1]) and prev[1] > 0 and prev[0] != s:
        slope = math.log(ratio / prev[1]) / math.log(s / prev[0])
        if 0.3 <= slope <= 3.0:
            p = slope
    target = 1.0 + accept if ratio <= 1.0 else 1.0 - accept
    return s * (target / ratio) ** (1.0 / p)


def max_passing_scale(
    cfg: SystemConfig,
    record: Trace,
    flow: FlowCurve | None = None,
    *,
    start: float | None = None,
    end: float | None = None,
    dt: float = 0.002,
    taper: float = 0.5,
) -> tuple[ScaleSearch, float]:
    """Largest passing scale of a record's command (``eft make-command --pga max``).

    The command is made as :func:`eftcli.force_commands.make_command` makes it (same segment,
    step and taper) at scale 1; returns the search and that command's PGA at scale 1, g.
    """
    from .force_commands import make_command

    cmd = make_command(
        record,
        mass=cfg.require("structure.mass", "--pga max"),
        scale=1.0,
        start=start,
        end=end,
        dt=dt,
        taper=taper,
    )
    return largest_passing_scale(cfg, cmd.trace, flow), cmd.pga


# -- screening a folder --------------------------------------------------------------------
@dataclass(frozen=True)
class ScreenOptions:
    """How each record becomes a command (as ``eft make-command`` makes it) and is screened.

    Attributes
    ----------
    dt : float
        Command time step, s.
    taper : float
        Cosine taper at an end that is not zero, s.
    units : str or None
        Acceleration units of text records.
    record_dt : float or None
        Time step of one-column text records, s.
    all_components : bool
        One row per acceleration component of a file (default: the file's governing
        component, the one with the smallest passing scale).
    damping : float
        Damping ratio of the spectral acceleration at f_n.
    """

    dt: float = 0.002
    taper: float = 0.5
    units: str | None = None
    record_dt: float | None = None
    all_components: bool = False
    damping: float = 0.05


@dataclass(frozen=True)
class ScreenRow(Result):
    """One record (component) of a screening."""

    file: str = quantity("", "", "record file")
    format: str = quantity("", "", "record format", default="")
    station: str = quantity("", "", "station (header)", default="")
    component: str = quantity("", "", "component (header)", default="")
    npts: int = quantity("", "", "samples", default=0)
    dt: float = quantity("s", "", "record time step", default=math.nan)
    duration: float = quantity("s", "", "record duration", default=math.nan)
    pga_g: float = quantity("g", "", "peak ground acceleration of the record", default=math.nan)
    arias: float = quantity("in/s", "", "Arias intensity pi/(2g) int a^2 dt", default=math.nan)
    d5_95: float = quantity("s", "", "significant duration (Arias 5-95%)", default=math.nan)
    sa_fn_g: float = quantity("g", "", "5%-damped PSA at the structure's f_n", default=math.nan)
    fas_fn: float = quantity("in/s", "", "Fourier amplitude at f_n", default=math.nan)
    max_scale: float = quantity(
        "-", "Appendix 3", "largest scale passing eft check", default=math.nan
    )
    max_pga_g: float = quantity(
        "g", "Appendix 3", "PGA of the command at that scale", default=math.nan
    )
    binding_limit: str = quantity("", "Appendix 3", "the limit that binds first", default="")
    checks: int = quantity("", "", "capacity checks run", default=0)
    error: str = quantity(
        "", "", "one-line error when the record could not be screened", default=""
    )

    def csv_row(self) -> dict[str, str]:
        """The row as text for CSV (numbers with 6 significant digits, NaN as empty)."""
        out = {}
        for k, v in self.to_dict().items():
            if isinstance(v, float):
                out[k] = "" if math.isnan(v) else f"{v:.6g}"
            elif v in ("nan", "inf", "-inf"):
                out[k] = "" if v == "nan" else v
            else:
                out[k] = str(v)
        return out


@dataclass(frozen=True)
class Screening(Result):
    """Result of :func:`screen_records`: the rows sorted by largest passing PGA (errors last)."""

    rows: tuple[ScreenRow, ...] = quantity("", "", "one row per record (component)")
    natural_frequency: float = quantity("Hz", "Section 4.4", "f_n of the structure")
    flow_curve: str = quantity("", "Eq. 6.1", "flow curve used by the check")
    files: int = quantity("", "", "files screened")
    failed: int = quantity("", "", "files that could not be read or screened", default=0)

    @property
    def errors(self) -> list[ScreenRow]:
        """The rows of records that could not be screened."""
        return [r for r in self.rows if r.error]


def find_records(paths: Iterable[str | os.PathLike[str]], text: bool = False) -> list[Path]:
    """Record files of ``paths``: a file as given; a folder searched recursively for the
    suffixes of the registered formats (:data:`eftcli.records.RECORD_SUFFIXES`), hidden
    files and folders skipped.  Plain text and CSV files (.txt .csv .dat .tsv) are taken
    from folders only with ``text`` (they need ``--units``, and folders hold other tables
    too).  Sorted, without duplicates.

    Raises
    ------
    OptionError
        For a path that does not exist.
    """
    from .records import FORMATS, RECORD_SUFFIXES

    skip = () if text else FORMATS["text"].suffixes
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            for f in sorted(p.rglob("*")):
                rel = f.relative_to(p).parts
                if (
                    f.is_file()
                    and not any(x.startswith(".") for x in rel)
                    and f.suffix.lower() in RECORD_SUFFIXES
                    and f.suffix.lower() not in skip
                ):
                    out.append(f)
        elif p.exists():
            out.append(p)
        else:
            raise OptionError(f"{p}: no such file or folder")
    seen: set[Path] = set()
    return [f for f in out if not (f.resolve() in seen or seen.add(f.resolve()))]


def screen_file(
    path: Path, cfg: SystemConfig, flow: FlowCurve | None, options: ScreenOptions
) -> list[ScreenRow]:
    """Screen one file: its row(s), or one row with the error (never raises an EftError)."""
    try:
        return _screen_file(path, cfg, flow, options)
    except EftError as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return [ScreenRow(str(path), error=msg)]


def _screen_file(
    path: Path, cfg: SystemConfig, flow: FlowCurve | None, o: ScreenOptions
) -> list[ScreenRow]:
    from .force_commands import make_command
    from .records import detect_format, read_records
    from .records._trace import component_of, quantity_of
    from .records.processing import arias_intensity, significant_duration
    from .records.spectrum import fourier_amplitude_at, response_spectrum

    fmt = detect_format(path)
    traces = read_records(path, format=fmt, units=o.units, dt=o.record_dt)
    acc = [t for t in traces if quantity_of(t) == "acceleration"]
    if not acc:
        q = quantity_of(traces[0])
        raise OptionError(
            f"{path}: a {q} record, not an acceleration (make-command needs one; --differentiate)"
        )
    mass = cfg.require("structure.mass", "eft screen")
    f_n = cfg.natural_frequency_hz()
    rows = []
    for rec in acc:
        cmd = make_command(rec, mass=mass, scale=1.0, dt=o.dt, taper=o.taper)
        search = largest_passing_scale(cfg, cmd.trace, flow)
        head = dict(rec.provenance.header)
        t5, t95 = significant_duration(rec)
        rows.append(
            ScreenRow(
                str(path),
                fmt,
                head.get("station", ""),
                component_of(rec),
                rec.npts,
                rec.dt,
                rec.duration,
                abs(rec.peak()[0]) / G,
                float(arias_intensity(rec)[-1]),
                t95 - t5,
                float(response_spectrum(rec, (1.0 / f_n,), o.damping).psa[0]),
                fourier_amplitude_at(rec, f_n),
                search.scale,
                search.scale * cmd.pga,
                search.binding_limit,
                search.evaluations,
            )
        )
    if not o.all_components:
        rows = [min(rows, key=lambda r: r.max_scale)]
    return rows


_WORKER: tuple[SystemConfig, FlowCurve | None, ScreenOptions] | None = None


def _init_worker(cfg: SystemConfig, flow: FlowCurve | None, options: ScreenOptions) -> None:
    global _WORKER
    _WORKER = (cfg, flow, options)


def _work(path: Path) -> list[ScreenRow]:
    assert _WORKER is not None
    return screen_file(path, *_WORKER)


def screen_records(
    paths: Sequence[str | os.PathLike[str]],
    cfg: SystemConfig,
    flow: FlowCurve | None = None,
    options: ScreenOptions | None = None,
    *,
    workers: int | None = None,
    on_progress: Callable[[int, int, Path], None] | None = None,
) -> Screening:
    """Screen every record of ``paths`` (files or folders, any mix of formats).

    Parameters
    ----------
    paths : sequence of path-like
        Files and folders (searched recursively, see :func:`find_records`).
    cfg : SystemConfig
        The system file.
    flow : FlowCurve, optional
        Identified flow curve for the spool-opening check.
    options : ScreenOptions, optional
        How commands are made (default :class:`ScreenOptions`).
    workers : int, optional
        Processes (default: the CPUs available, at most 8); 1 screens in this process.
    on_progress : callable, optional
        ``on_progress(done, total, path)`` after each file.

    Returns
    -------
    Screening
        One row per file (per component with ``all_components``); a file that cannot be
        read or screened has one row with its one-line error.  Bad files never stop the batch.

    Raises
    ------
    OptionError
        When ``paths`` hold no record file.
    """
    options = options or ScreenOptions()
    files = find_records(paths, text=options.units is not None)
    if not files:
        raise OptionError(
            "no record files found in "
            + ", ".join(map(str, paths))
            + " (record suffixes: .at2, .v2, .ns, ...)"
        )
    f_n = cfg.natural_frequency_hz()
    cfg.require("structure.mass", "eft screen")
    n = len(files)
    if workers is None:
        workers = min(
            len(os.sched_getaffinity(0))
            if hasattr(os, "sched_getaffinity")
            else (os.cpu_count() or 1),
            8,
        )
    workers = max(1, min(workers, n))
    results: dict[Path, list[ScreenRow]] = {}
    if workers == 1:
        for k, f in enumerate(files, start=1):
            results[f] = screen_file(f, cfg, flow, options)
            if on_progress:
                on_progress(k, n, f)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        ctx = multiprocessing.get_context("fork" if hasattr(os, "fork") else "spawn")
        with ProcessPoolExecutor(
            workers, mp_context=ctx, initializer=_init_worker, initargs=(cfg, flow, options)
        ) as pool:
            futures = {pool.submit(_work, f): f for f in files}
            for k, fut in enumerate(as_completed(futures), start=1):
                f = futures[fut]
                results[f] = fut.result()
                if on_progress:
                    on_progress(k, n, f)
    rows = [r for f in files for r in results[f]]
    rows.sort(
        key=lambda r: (
            bool(r.error),
            -(r.max_pga_g if math.isfinite(r.max_pga_g) else -1.0),
            r.file,
        )
    )
    failed = sum(1 for f in files if any(r.error for r in results[f]))
    curve = "linear K_v" if flow is None else flow.provenance.source
    return Screening(tuple(rows), f_n, curve, n, failed)


#: Columns of the CSV (and HTML) output, in order.
CSV_COLUMNS = tuple(ScreenRow.units())


def to_csv(screening: Screening) -> str:
    """The screening as CSV text, one row per record, with a header of :data:`CSV_COLUMNS`."""
    import csv
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in screening.rows:
        w.writerow(r.csv_row())
    return buf.getvalue()


def to_html(screening: Screening, title: str = "eft screen") -> str:
    """The screening as one self-contained HTML page (a sorted table; units in the header)."""
    from html import escape

    units = ScreenRow.units()
    head = "".join(
        f"<th>{escape(c)}{'<br><small>' + escape(units[c]) + '</small>' if units[c] not in ('', '-') else ''}</th>"
        for c in CSV_COLUMNS
    )
    body = "".join(
        "<tr"
        + (' class="bad"' if r.error else "")
        + ">"
        + "".join(f"<td>{escape(v)}</td>" for v in r.csv_row().values())
        + "</tr>"
        for r in screening.rows
    )
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>"
        + escape(title)
        + "</title><style>body{font-family:sans-serif}table{border-collapse:collapse;font-size:12px}"
        "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}tr.bad td{color:#a00}</style></head><body>"
        + f"<h1>{escape(title)}</h1><p>{screening.files} files, {screening.failed} could not be screened; "
        + f"f_n = {screening.natural_frequency:.4g} Hz; flow curve: {escape(screening.flow_curve)}. "
        + "max_scale is the largest factor on the record whose command passes every limit of eft check; "
        + "binding_limit is the limit reached first.</p>"
        + f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></body></html>\n"
    )


__all__ = [
    "ACCEPT",
    "CSV_COLUMNS",
    "ScaleSearch",
    "ScreenOptions",
    "ScreenRow",
    "Screening",
    "Utilisation",
    "find_records",
    "largest_passing_scale",
    "max_passing_scale",
    "screen_file",
    "screen_records",
    "to_csv",
    "to_html",
    "utilisation",
]
