"""Screen ground-motion records for what the equipment can run (Appendix 3, "Match Test and
Equipment Capacity", for a whole folder at once).

For each record: its format, station and component, PGA, duration, Arias intensity,
significant duration D5-95, the 5 %-damped spectral acceleration and the Fourier amplitude
at the structure's natural frequency, and the **largest scale factor whose effective-force
command passes every row of the go/no-go** (:func:`eftcli.design.gonogo.go_no_go`, what
``eft check`` runs, with the same options: flow table or not, compensation, level, the
rehearsal with the DSP's 10 s start-up), with the row that binds first; with ``robust``
also the largest scale whose robust check passes (``eft check --robust``, verdict "pass"),
its binding row and corner.

The largest passing scale
-------------------------
:func:`largest_passing_scale` finds it in three stages, every evaluation through one
adapter, :func:`utilisation`, the only code that reads a check's result:

1. **The capacity rows** (:func:`eftcli.design.capacity.check_capacity`, the expected-response
   rows of ``eft check``, a millisecond each).  First at a vanishing scale
   (:data:`PROBE_SCALE`): a row that fails there fails at any scale (the structural damping
   ratio) and no scale passes.  Then the search: the demand is nearly a power of the scale
   (the force and the voltage exactly; the velocity, spool opening and displacement nearly,
   because of friction, the nonlinear springs, the pressure term of Eq. (6.1) and the flow
   curve), so a power-law estimate from the checks so far, then inverse quadratic
   interpolation or regula falsi (Illinois) on log(utilisation) against log(scale), each
   step placed so that it can close the bracket, until a passing and a failing scale lie
   within :data:`ACCEPT` (0.2 %).  These rows are rows of ``eft check`` computed by the
   same function with the same arguments, so the failing end fails ``eft check`` too.
2. **eft check** at the passing end: one rehearsal.  When it passes, that is the answer.
   When it fails, a row that the capacity rows do not hold binds first (a rehearsed or a
   signal row), or a row fails that does not depend on the scale (the P gain of the loop
   as run, the compensated damping, the start-up growth, the command's energy above the
   compensation band or its rate of change against its own peak): the same search on the
   rows that failed, and ``eft check`` at the vanishing scale - at once when a row of
   :data:`FIXED_GROUPS` failed, else when a row has failed at two scales with a
   utilisation that hardly changed.  Failing there, no scale passes, and the reason is the
   check's own.
3. With ``robust``: ``eft check --robust`` from the nominal answer down, the same way.

The answer passes the check it names (it was evaluated there), and a failing scale lies
within :data:`ACCEPT` above it, so it is within 0.2 % of a bisection with that check
(assuming, as a bisection does, that the verdict changes once with the scale; where a
rehearsed row is not monotonic the answer still passes and a scale just above it fails).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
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
#: The vanishing scale at which a failing row is a failure at any scale (demands that grow
#: with the command are a millionth of their value at scale 1 there).
PROBE_SCALE = 1e-6
#: Evaluations at most of each stage (capacity rows, eft check, eft check --robust).
MAX_EVALUATIONS = {"capacity": 16, "nominal": 10, "robust": 8}
#: Groups of check rows that do not involve the response to the command (the loop's
#: stability, the command's content against its own peak, the DSP header): when one of
#: them fails, the check at the vanishing scale comes next (it decides; a rehearsal saved).
FIXED_GROUPS = ("stability", "command", "DSP header")
#: Levels of :func:`utilisation`: the capacity rows, ``eft check``, ``eft check --robust``.
LEVELS = ("capacity", "nominal", "robust")


@dataclass(frozen=True)
class CheckOptions:
    """The options of ``eft check`` that the screening evaluates (as the lab's pipeline runs
    it; the flow table is passed on its own).

    Attributes
    ----------
    compensation : {"nonlinear", "linear", "none"}
        The compensation the DSP will run (``--compensation``).
    level : float
        Compensation level, fraction (``--level``).
    robust : bool
        Also find the largest scale passing ``eft check --robust`` (verdict "pass").
    leakage_range : (float, float) or None
        Leakage bounds of the robust corners, in^3/s/ksi (``--leakage-range``); default the
        system file's ``[uncertainty]``.
    """

    compensation: str = "nonlinear"
    level: float = 1.0
    robust: bool = False
    leakage_range: tuple[float, float] | None = None


@dataclass(frozen=True)
class RowUse:
    """One row of a check at one scale, as the search reads it.

    Attributes
    ----------
    name : str
        The check row.
    ratio : float
        ``1 - margin`` (:attr:`eftcli.design.capacity.CheckItem.margin`): demand/limit for a
        "max" row; > 1 fails; ``inf`` when the demand is unbounded.
    passed : bool
        The row's verdict (with ``robust``: at the nominal point and every corner).
    group : str
        The row's group (:attr:`eftcli.design.capacity.CheckItem.group`).
    corner : str
        Where the row is worst: ``""`` for the nominal check, else ``"nominal"`` or the
        robust corner's label.
    """

    name: str
    ratio: float
    passed: bool
    group: str
    corner: str = ""


@dataclass(frozen=True)
class Utilisation:
    """A check of the command at one scale (the adapter's result).

    Attributes
    ----------
    scale : float
        The factor on the command, -.
    level : str
        One of :data:`LEVELS`.
    verdict : str
        The check's own verdict: "pass", "marginal" (robust only) or "fail".
    rows : tuple of RowUse
        Every row of the check.
    reasons : tuple of str
        The rows that decide a verdict other than "pass", with value and limit (the check's
        own reasons for ``eft check``).
    """

    scale: float
    level: str
    verdict: str
    rows: tuple[RowUse, ...]
    reasons: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        """True when the verdict is "pass"."""
        return self.verdict == "pass"

    def failed(self) -> tuple[RowUse, ...]:
        """The rows beyond their limit, worst first."""
        return tuple(sorted((r for r in self.rows if not r.passed), key=lambda r: -r.ratio))

    def ratio(self, names: Iterable[str] | None = None) -> float:
        """Largest :attr:`RowUse.ratio` over the rows ``names`` (default every row), -."""
        keep = None if names is None else set(names)
        return max((r.ratio for r in self.rows if keep is None or r.name in keep), default=0.0)


def _ratio(margin: float) -> float:
    return math.inf if math.isnan(margin) else max(0.0, 1.0 - margin)


def utilisation(
    cfg: SystemConfig,
    command: Trace,
    flow: FlowCurve | None,
    scale: float = 1.0,
    *,
    level: str = "nominal",
    check: CheckOptions = CheckOptions(),
    workers: int | None = None,
) -> Utilisation:
    """Check ``scale * command`` (the one adapter on the check).

    Parameters
    ----------
    cfg, flow
        As for ``eft check`` (``flow``: the identified flow table, ``None`` for K_v x_v).
    command : Trace
        Effective-force command at scale 1, kip.
    scale : float
        Factor on the command, -.
    level : {"capacity", "nominal", "robust"}
        ``"capacity"``: the expected-response rows of the check
        (:func:`~eftcli.design.capacity.check_capacity`, no rehearsal); ``"nominal"``: every
        row of ``eft check`` (:func:`~eftcli.design.gonogo.go_no_go`); ``"robust"``: ``eft
        check --robust`` (each row at its worst over the nominal point and the corners).
    check : CheckOptions
        Compensation, level and leakage range of the check.
    workers : int or None
        Processes of the robust corners (1 inside a worker of the screening's pool).
    """
    scaled = replace(command, samples=command.samples * scale)
    if level == "capacity":
        from .design.capacity import check_capacity

        cap = check_capacity(cfg, scaled, flow)
        rows = tuple(RowUse(i.name, _ratio(i.margin), i.passed, i.group) for i in cap.items)
        reasons = tuple(
            f"{i.name}: {i.value:.4g} against {i.limit:.4g} {i.unit}".rstrip(" -")
            for i in cap.items
            if not i.passed
        )
        return Utilisation(scale, level, cap.verdict, rows, reasons)
    if level not in LEVELS:
        raise OptionError(f"level must be one of {', '.join(LEVELS)}, got {level!r}")
    from .design.gonogo import go_no_go

    robust = level == "robust"
    res = go_no_go(
        cfg,
        scaled,
        flow=flow,
        compensation=check.compensation,
        level=check.level,
        robust=robust,
        leakage_range=check.leakage_range,
        workers=workers,
    )
    out = []
    for item in res.items:
        m, corner = item.margin, ""
        worst = res.robust_row(item.name) if robust else None
        if worst is not None:
            m, corner = (
                (worst.worst_margin, worst.worst_corner)
                if worst.worst_margin < m
                else (m, "nominal")
            )
        out.append(RowUse(item.name, _ratio(m), m >= 0, item.group, corner))
    return Utilisation(scale, level, res.verdict, tuple(out), tuple(res.reasons))


# -- the search ------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Found:
    """Outcome of one stage: the passing and failing ends, or the failure at any scale."""

    lo: Utilisation | None
    hi: Utilisation | None
    evaluations: int
    anywhere: Utilisation | None = None  # the check failing at the vanishing scale


@dataclass
class _Stage:
    """One stage of the search: the evaluations of one check level and the rows it follows
    (those known to grow with the scale, and every row that has failed)."""

    run: Callable[[float], Utilisation]
    evals: list[Utilisation] = field(default_factory=list)
    growing: set[str] = field(default_factory=set)
    n: int = 0

    def followed(self) -> set[str]:
        names = set(self.growing)
        for u in self.evals:
            names.update(r.name for r in u.rows if not r.passed)
        return names

    def evaluate(self, s: float) -> Utilisation:
        self.n += 1
        u = self.run(s)
        self.evals.append(u)
        return u

    def ends(self) -> tuple[Utilisation | None, Utilisation | None]:
        """Smallest failing scale, and the largest passing one below it."""
        hi = min((u for u in self.evals if not u.passed), key=lambda u: u.scale, default=None)
        lo = max(
            (u for u in self.evals if u.passed and (hi is None or u.scale < hi.scale)),
            key=lambda u: u.scale,
            default=None,
        )
        return lo, hi


def _stage(
    run: Callable[[float], Utilisation],
    start: Sequence[Utilisation],
    *,
    accept: float,
    budget: int,
    growing: Iterable[str] = (),
    probe_first: bool = False,
    slope: float = 1.0,
) -> _Found:
    """Close a bracket [passing, failing] of relative width ``accept`` with ``run``.

    ``start`` holds evaluations already made at this level.  The check at
    :data:`PROBE_SCALE` is made first with ``probe_first``, else when none has passed and a
    row has failed at two scales with a utilisation that hardly changed; when it fails, no
    scale passes (``anywhere``).  ``slope``: the exponent of the power law assumed before two
    checks give one.  After ``budget`` checks the ends found so far are returned (the
    passing end is still a passing scale; the caller reports the bracket's width).
    """
    st = _Stage(run, list(start), set(growing))
    a = math.log1p(accept)
    probed = any(u.scale == PROBE_SCALE for u in st.evals)
    weights = {"lo": 1.0, "hi": 1.0}
    last = ""
    while True:
        lo, hi = st.ends()
        if not probed and (probe_first or (lo is None and _constant_failure(st.evals))):
            probed = True
            p = st.evaluate(PROBE_SCALE)
            if not p.passed:
                return _Found(None, None, st.n, p)
            continue
        if lo is not None and hi is not None and hi.scale / lo.scale - 1.0 <= accept:
            return _Found(lo, hi, st.n)
        if st.n >= budget:
            return _Found(lo, hi, st.n)
        names = st.followed()
        if lo is not None and hi is not None:
            x = _between(st.evals, lo, hi, names, weights, a)
        else:
            x = _beyond(st.evals, lo, hi, names, a, slope)
        u = st.evaluate(math.exp(x))
        if lo is not None and hi is not None:
            side = "lo" if u.passed else "hi"
            other = "hi" if side == "lo" else "lo"
            # Illinois: an end kept twice in a row has its weight halved (no stagnation)
            if side == last:
                weights[other] /= 2
            else:
                weights = {"lo": 1.0, "hi": 1.0}
            last = side


def _constant_failure(evals: Sequence[Utilisation]) -> bool:
    """True when a row fails at two scales with a utilisation that hardly changed between
    them (less than a twentieth of proportional growth): it may not depend on the scale."""
    bad = [u for u in evals if not u.passed and u.scale != PROBE_SCALE]
    for i, u in enumerate(bad):
        for v in bad[:i]:
            dx = abs(math.log(u.scale / v.scale))
            mine = {r.name: r.ratio for r in v.failed()}
            for r in u.failed():
                q = mine.get(r.name)
                if q is not None and (
                    not (math.isfinite(q) and math.isfinite(r.ratio))
                    or abs(math.log(r.ratio / q)) < 0.05 * dx
                ):
                    return True
    return False


def _between(
    evals: Sequence[Utilisation],
    lo: Utilisation,
    hi: Utilisation,
    names: set[str],
    weights: dict[str, float],
    a: float,
) -> float:
    """Next log(scale) inside a bracket, on g = log(utilisation) against x = log(scale).

    Inverse quadratic interpolation through the two ends and the latest other check when
    it falls inside the bracket (it follows the curvature of a demand that grows faster
    near its limit), else regula falsi with the Illinois weights; bisection where a demand
    is unbounded.  An estimate within ``a`` of an end is moved to 0.9 ``a`` from it, so that
    the step can close the bracket.
    """
    xa, xb = math.log(lo.scale), math.log(hi.scale)
    fa, fb = lo.ratio(names), hi.ratio(names)
    if not math.isfinite(fb) or fa <= 0.0 or fb <= fa:
        x = 0.5 * (xa + xb)
    else:
        ga, gb = math.log(fa), math.log(fb)
        x = math.nan
        third = [u for u in evals if u is not lo and u is not hi and u.scale != PROBE_SCALE]
        if third:
            u = third[-1]
            fc = u.ratio(names)
            if math.isfinite(fc) and fc > 0 and u.scale not in (lo.scale, hi.scale):
                x = _inverse_quadratic((xa, ga), (xb, gb), (math.log(u.scale), math.log(fc)))
        if not xa < x < xb:  # also NaN
            ga, gb = weights["lo"] * ga, weights["hi"] * gb
            x = (xa * gb - xb * ga) / (gb - ga) if gb != ga else 0.5 * (xa + xb)
    if xb - xa > a:
        if x - xa <= a:
            x = xa + 0.9 * a
        elif xb - x <= a:
            x = xb - 0.9 * a
    return min(max(x, xa + 0.05 * (xb - xa)), xb - 0.05 * (xb - xa))


def _inverse_quadratic(*points: tuple[float, float]) -> float:
    """x at g = 0 of the quadratic x(g) through three (x, g) points (NaN when two g agree)."""
    (x0, g0), (x1, g1), (x2, g2) = points
    if g0 == g1 or g1 == g2 or g0 == g2:
        return math.nan
    return (
        x0 * g1 * g2 / ((g0 - g1) * (g0 - g2))
        + x1 * g0 * g2 / ((g1 - g0) * (g1 - g2))
        + x2 * g0 * g1 / ((g2 - g0) * (g2 - g1))
    )


def _beyond(
    evals: Sequence[Utilisation],
    lo: Utilisation | None,
    hi: Utilisation | None,
    names: set[str],
    a: float,
    slope: float,
) -> float:
    """Next log(scale) before a bracket exists: the power law through the last two checks
    (or with exponent ``slope``, that of the previous stage, when they do not give one in
    0.3-3), aimed 0.45 ``a`` beyond the limit (above it from a passing scale, below it from a
    failing one)."""
    end = hi if hi is not None else lo
    assert end is not None
    x0, f0 = math.log(end.scale), end.ratio(names)
    if not math.isfinite(f0):
        return x0 - math.log(2.0)
    if f0 <= 0.0:
        return x0 + math.log(10.0)
    p = slope
    others = [u for u in evals if u is not end and u.scale != end.scale]
    if others:
        u = min(others, key=lambda u: abs(math.log(u.scale) - x0))
        f1 = u.ratio(names)
        if math.isfinite(f1) and f1 > 0 and f1 != f0:
            q = math.log(f0 / f1) / (x0 - math.log(u.scale))
            if 0.3 <= q <= 3.0:
                p = q
    x = x0 - math.log(f0) / p
    return x + 0.45 * a if end is lo else x - 0.45 * a


def _slope(lo: Utilisation, hi: Utilisation | None) -> float:
    """Exponent of the binding rows' growth across a closed bracket (1 when it gives none in
    0.3-3): the first guess of the next stage."""
    if hi is None or hi.scale == lo.scale:
        return 1.0
    names = {r.name for r in hi.failed()}
    f0, f1 = lo.ratio(names), hi.ratio(names)
    if not (f0 > 0 and math.isfinite(f1) and f1 > 0):
        return 1.0
    q = math.log(f1 / f0) / math.log(hi.scale / lo.scale)
    return q if 0.3 <= q <= 3.0 else 1.0


@dataclass(frozen=True)
class ScaleSearch(Result):
    """The largest scale factor of a command that passes ``eft check`` (and its robust check)."""

    scale: float = quantity(
        "-", "Appendix 3", "largest factor passing eft check (NaN when no scale passes)"
    )
    binding_limit: str = quantity(
        "", "Appendix 3", "the row that fails just above it, or fails at any scale"
    )
    no_scale: str = quantity("", "", "why no scale passes (empty when one does)")
    utilisation: float = quantity("-", "", "largest demand/limit of the binding rows at scale")
    resolution: float = quantity("-", "", "a failing scale lies within this fraction above")
    capacity_checks: int = quantity("", "", "capacity-row checks run (no rehearsal)")
    checks: int = quantity("", "", "eft check runs (one rehearsal each)")
    scale_robust: float = quantity(
        "-",
        "Section 5.6",
        "largest factor passing eft check --robust (NaN: not asked or none)",
        default=math.nan,
    )
    binding_limit_robust: str = quantity("", "", "the robust check's binding row", default="")
    binding_corner_robust: str = quantity("", "", "the corner at which it binds", default="")
    no_scale_robust: str = quantity("", "", "why no scale passes the robust check", default="")
    robust_checks: int = quantity(
        "", "", "eft check --robust runs (a rehearsal per corner)", default=0
    )

    @property
    def passes(self) -> bool:
        """True when some scale passes ``eft check``."""
        return not self.no_scale


def _binding(hi: Utilisation | None) -> RowUse | None:
    bad = () if hi is None else hi.failed()
    return bad[0] if bad else None


def _no_scale(u: Utilisation) -> str:
    return "no scale passes: " + ("; ".join(u.reasons) or ", ".join(r.name for r in u.failed()))


def _cause(u: Utilisation) -> RowUse:
    """The failing row that explains the others, as the check orders its reasons: causes
    first (:data:`eftcli.design.gonogo.REASON_ORDER`), then the worst."""
    from .design.gonogo import REASON_ORDER

    def rank(r: RowUse) -> int:
        return REASON_ORDER.index(r.group) if r.group in REASON_ORDER else len(REASON_ORDER)

    return min(u.failed(), key=lambda r: (rank(r), -r.ratio))


def _fixed(u: Utilisation) -> bool:
    return any(r.group in FIXED_GROUPS for r in u.failed())


def _found(lo: Utilisation, hi: Utilisation | None) -> tuple[float, str, str, float, float]:
    """Scale, binding row, its corner, utilisation and resolution of a closed stage."""
    bind = _binding(hi)
    if bind is None or hi is None:
        return lo.scale, "", "", lo.ratio(), math.inf
    names = {r.name for r in hi.failed()}
    return lo.scale, bind.name, bind.corner, lo.ratio(names), hi.scale / lo.scale - 1.0


def largest_passing_scale(
    cfg: SystemConfig,
    command: Trace,
    flow: FlowCurve | None = None,
    *,
    check: CheckOptions = CheckOptions(),
    accept: float = ACCEPT,
    workers: int | None = None,
) -> ScaleSearch:
    """Largest factor s such that ``s * command`` passes every row of ``eft check``.

    Parameters
    ----------
    cfg : SystemConfig
        The system file (as for ``eft check``).
    command : Trace
        Effective-force command at scale 1, kip (``make_command(..., scale=1)``).
    flow : FlowCurve, optional
        Identified flow table (``eft check --flow``); default the linear K_v x_v.
    check : CheckOptions
        The check's options; with ``check.robust`` also the largest scale whose robust
        check passes.
    accept : float
        Stop when a passing and a failing scale are within this fraction of each other.
    workers : int or None
        Processes of the robust corners.

    Returns
    -------
    ScaleSearch
        ``scale`` is NaN and ``no_scale`` says why when a row fails at any scale.

    Raises
    ------
    EftError
        When the command is not a force or is zero, or a stage ends without a passing scale.
    """
    if command.units != "kip":
        raise OptionError(f"the command must be a force in kip, got {command.units}")
    src = command.provenance.source
    nan = math.nan

    def at(level: str) -> Callable[[float], Utilisation]:
        return lambda s: utilisation(
            cfg, command, flow, s, level=level, check=check, workers=workers
        )

    def none_passes(u: Utilisation, n_cap: int, n_full: int) -> ScaleSearch:
        row = _cause(u)
        why = _no_scale(u)
        rob = check.robust
        return ScaleSearch(
            nan, row.name, why, math.inf, nan, n_cap, n_full,
            nan, row.name if rob else "", "", why if rob else "", 0,
        )  # fmt: skip

    # 1. the capacity rows; those that grow with the scale are those that vanish with it
    cheap = at("capacity")
    probe, one = cheap(PROBE_SCALE), cheap(1.0)
    if not probe.passed:
        return none_passes(probe, 2, 0)
    growing = {
        r.name
        for r, q in zip(one.rows, probe.rows, strict=True)
        if r.ratio > 0 and q.ratio < 0.01 * r.ratio
    }
    if not growing:
        raise OptionError(f"{src}: the command is zero: no limit grows with its scale")
    c = _stage(
        cheap, [probe, one], accept=accept, budget=MAX_EVALUATIONS["capacity"], growing=growing
    )
    n_cap = c.evaluations + 2
    if c.lo is None or c.hi is None:
        raise EftError(f"{src}: no bracket of the largest passing scale in {n_cap} capacity checks")

    # 2. eft check at the passing end; the search on its rows when it fails there
    f = _next_level(at("nominal"), c.lo.scale, accept, MAX_EVALUATIONS["nominal"], 1.0)
    n_full = f.evaluations
    if f.anywhere is not None:
        return none_passes(f.anywhere, n_cap, n_full)
    if f.lo is None:
        raise EftError(f"{src}: no scale passes eft check in {n_full} checks")
    lo, hi = f.lo, f.hi or c.hi
    scale, bind, _, util, res = _found(lo, hi)
    nominal = ScaleSearch(scale, bind, "", util, res, n_cap, n_full)
    if not check.robust:
        return nominal

    # 3. eft check --robust from the nominal answer down (above it the nominal check fails)
    g = _next_level(at("robust"), scale, accept, MAX_EVALUATIONS["robust"], _slope(lo, hi))
    if g.anywhere is not None:
        worst = _cause(g.anywhere)
        return replace(
            nominal,
            binding_limit_robust=worst.name,
            binding_corner_robust=worst.corner,
            no_scale_robust=_no_scale(g.anywhere),
            robust_checks=g.evaluations,
        )
    if g.lo is None:
        raise EftError(f"{src}: no scale passes eft check --robust in {g.evaluations} checks")
    s_r, b_r, corner, _, _ = _found(g.lo, g.hi or hi)
    return replace(
        nominal,
        scale_robust=s_r,
        binding_limit_robust=b_r,
        binding_corner_robust=corner or "nominal",
        robust_checks=g.evaluations,
    )


def _next_level(
    run: Callable[[float], Utilisation], scale: float, accept: float, budget: int, slope: float
) -> _Found:
    """The stricter check ``run`` at the previous stage's answer ``scale``, which it can only
    lower: passing there, that is its answer (``hi`` is ``None``: the previous stage's
    failing end fails this check too); failing, the search below it (:func:`_stage`; the
    check at the vanishing scale at once when a row of :data:`FIXED_GROUPS` fails)."""
    u = run(scale)
    if u.passed:
        return _Found(u, None, 1)
    f = _stage(run, [u], accept=accept, budget=budget, probe_first=_fixed(u), slope=slope)
    return replace(f, evaluations=f.evaluations + 1)


def max_passing_scale(
    cfg: SystemConfig,
    record: Trace,
    flow: FlowCurve | None = None,
    *,
    check: CheckOptions = CheckOptions(),
    start: float | None = None,
    end: float | None = None,
    dt: float = 0.002,
    taper: float = 0.5,
    workers: int | None = None,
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
    return largest_passing_scale(cfg, cmd.trace, flow, check=check, workers=workers), cmd.pga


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
    check : CheckOptions
        The options of ``eft check`` evaluated (compensation, level, robust corners).
    """

    dt: float = 0.002
    taper: float = 0.5
    units: str | None = None
    record_dt: float | None = None
    all_components: bool = False
    damping: float = 0.05
    check: CheckOptions = CheckOptions()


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
        "-", "Appendix 3", "largest scale passing eft check (empty: no scale)", default=math.nan
    )
    max_pga_g: float = quantity(
        "g", "Appendix 3", "PGA of the command at that scale", default=math.nan
    )
    binding_limit: str = quantity(
        "", "Appendix 3", "the row that binds first (or fails at any scale)", default=""
    )
    no_scale: str = quantity("", "", "why no scale passes eft check", default="")
    max_scale_robust: float = quantity(
        "-", "Section 5.6", "largest scale passing eft check --robust", default=math.nan
    )
    max_pga_g_robust: float = quantity(
        "g", "Section 5.6", "PGA of the command at that scale", default=math.nan
    )
    binding_limit_robust: str = quantity("", "", "the robust check's binding row", default="")
    binding_corner_robust: str = quantity("", "", "the corner at which it binds", default="")
    no_scale_robust: str = quantity("", "", "why no scale passes the robust check", default="")
    capacity_checks: int = quantity("", "", "capacity-row checks run", default=0)
    checks: int = quantity("", "", "eft check runs (one rehearsal each)", default=0)
    robust_checks: int = quantity("", "", "eft check --robust runs", default=0)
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
    robust: bool = quantity("", "Section 5.6", "the robust check was evaluated too", default=False)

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
    path: Path,
    cfg: SystemConfig,
    flow: FlowCurve | None,
    options: ScreenOptions,
    workers: int | None = None,
) -> list[ScreenRow]:
    """Screen one file: its row(s), or one row with the error (never raises an EftError);
    ``workers``: processes of the robust corners."""
    try:
        return _screen_file(path, cfg, flow, options, workers)
    except EftError as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return [ScreenRow(str(path), error=msg)]


def _screen_file(
    path: Path, cfg: SystemConfig, flow: FlowCurve | None, o: ScreenOptions, workers: int | None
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
        search = largest_passing_scale(cfg, cmd.trace, flow, check=o.check, workers=workers)
        head = dict(rec.provenance.header)
        t5, t95 = significant_duration(rec)
        rows.append(
            ScreenRow(
                file=str(path),
                format=fmt,
                station=head.get("station", ""),
                component=component_of(rec),
                npts=rec.npts,
                dt=rec.dt,
                duration=rec.duration,
                pga_g=abs(rec.peak()[0]) / G,
                arias=float(arias_intensity(rec)[-1]),
                d5_95=t95 - t5,
                sa_fn_g=float(response_spectrum(rec, (1.0 / f_n,), o.damping).psa[0]),
                fas_fn=fourier_amplitude_at(rec, f_n),
                max_scale=search.scale,
                max_pga_g=search.scale * cmd.pga,
                binding_limit=search.binding_limit,
                no_scale=search.no_scale,
                max_scale_robust=search.scale_robust,
                max_pga_g_robust=search.scale_robust * cmd.pga,
                binding_limit_robust=search.binding_limit_robust,
                binding_corner_robust=search.binding_corner_robust,
                no_scale_robust=search.no_scale_robust,
                capacity_checks=search.capacity_checks,
                checks=search.checks,
                robust_checks=search.robust_checks,
            )
        )
    if not o.all_components:
        # the governing component: the smallest passing scale; one that no scale passes first
        rows = [min(rows, key=lambda r: (not r.no_scale, r.max_scale))]
    return rows


_WORKER: tuple[SystemConfig, FlowCurve | None, ScreenOptions] | None = None


def _init_worker(cfg: SystemConfig, flow: FlowCurve | None, options: ScreenOptions) -> None:
    global _WORKER
    _WORKER = (cfg, flow, options)


def _work(path: Path) -> list[ScreenRow]:
    assert _WORKER is not None
    return screen_file(path, *_WORKER, workers=1)  # the corners in this worker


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
        Identified flow table (``eft check --flow``: the spool rows and the rehearsal; the
        caller checks it against K_v as ``eft check`` does).
    options : ScreenOptions, optional
        How commands are made and the options of the check evaluated (default
        :class:`ScreenOptions`: nominal ``eft check`` with the nonlinear compensation).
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
            r.no_scale,
            r.file,
        )
    )
    failed = sum(1 for f in files if any(r.error for r in results[f]))
    curve = "linear K_v" if flow is None else flow.provenance.source
    return Screening(tuple(rows), f_n, curve, n, failed, options.check.robust)


#: Columns of the CSV (and HTML) output, in order.
CSV_COLUMNS = tuple(ScreenRow.units())
#: The columns of the robust check (written only when it was evaluated).
ROBUST_COLUMNS = tuple(c for c in CSV_COLUMNS if c.endswith("_robust") or c == "robust_checks")


def columns(screening: Screening) -> tuple[str, ...]:
    """The columns of ``screening``'s outputs: :data:`CSV_COLUMNS`, without
    :data:`ROBUST_COLUMNS` when the robust check was not evaluated."""
    return (
        CSV_COLUMNS
        if screening.robust
        else tuple(c for c in CSV_COLUMNS if c not in ROBUST_COLUMNS)
    )


def to_csv(screening: Screening) -> str:
    """The screening as CSV text, one row per record, with a header of :func:`columns`."""
    import csv
    import io

    cols = columns(screening)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in screening.rows:
        w.writerow(r.csv_row())
    return buf.getvalue()


def to_html(screening: Screening, title: str = "eft screen") -> str:
    """The screening as one self-contained HTML page (a sorted table; units in the header)."""
    from html import escape

    units = ScreenRow.units()
    cols = columns(screening)
    head = "".join(
        f"<th>{escape(c)}{'<br><small>' + escape(units[c]) + '</small>' if units[c] not in ('', '-') else ''}</th>"
        for c in cols
    )
    body = "".join(
        "<tr"
        + (' class="bad"' if r.error or r.no_scale else "")
        + ">"
        + "".join(f"<td>{escape(r.csv_row()[c])}</td>" for c in cols)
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
        + "max_scale is the largest factor on the record whose command passes every row of eft check "
        + "(capacity, stability, command content, signals, interlocks and the rehearsal after the DSP's "
        + "10 s start-up); binding_limit is the row reached first; no_scale says why no scale passes "
        + "when a row fails at any scale"
        + (
            "; the _robust columns are the same for eft check --robust (every corner)"
            if screening.robust
            else ""
        )
        + ".</p>"
        + f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table></body></html>\n"
    )


__all__ = [
    "ACCEPT",
    "CSV_COLUMNS",
    "FIXED_GROUPS",
    "LEVELS",
    "PROBE_SCALE",
    "ROBUST_COLUMNS",
    "CheckOptions",
    "RowUse",
    "ScaleSearch",
    "ScreenOptions",
    "ScreenRow",
    "Screening",
    "Utilisation",
    "columns",
    "find_records",
    "largest_passing_scale",
    "max_passing_scale",
    "screen_file",
    "screen_records",
    "to_csv",
    "to_html",
    "utilisation",
]
