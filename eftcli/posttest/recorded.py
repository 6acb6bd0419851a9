"""Reading a recorded EFT test: channel mapping, offsets, alignment to the command file.

A recorded test is a lab-run file (CSV or HDF5, :func:`eftcli.runs.read_run`) with some of:
the command (kip or V), the load-cell force, the LVDT displacement, the velocity
transducer, accelerometers, the spool LVDT and the DSP's compensation output.
:func:`import_test` turns it into one :class:`RecordedTest`: a :class:`~eftcli.data.Run`
whose channels are named by their *role* (``command``, ``force``, ``displacement``,
``velocity``, ``spool``, ...) in the project's units, on a time base whose zero is the
first sample of the command file.

Channel mapping
---------------
Each role is given by a :class:`ChannelSpec`: a column name or an expression of column
names (:mod:`eftcli.posttest.expressions`, for the sensor combinations of Eqs. 8.2-8.7),
the recorded unit, a scale and a polarity.  A channel recorded in volts is converted with
the system file's own factor: ``command`` and ``force`` by ``controller.force_conversion``
(V/kip), ``displacement`` by ``controller.displacement_conversion`` (V/in), ``velocity``
by ``compensation.velocity_sensitivity`` (V/(in/s), Section 6.1.1) and ``spool`` by
``servovalve.lvdt_gain`` x ``servovalve.max_stroke`` (the LVDT's volts at full opening,
10 V for Table 4.1); other roles in volts need an explicit ``scale`` (role units per
volt).  A unit written in a CSV header (``force [V]``) counts as the recorded unit of a
plain column mapping.  The mapping comes from a test file (:func:`read_test_file`, a
``[channels]`` table) and/or command-line options; a role the lab did not record is
declared absent (``spool = false``) rather than silently missing.

Offsets and alignment
---------------------
The record is aligned to the command file by cross-correlation (of the recorded command
channel when there is one, else of the force), to a fraction of a sample by a parabola
through the correlation peak; the lag is the record time at which the command starts.
Offsets are then removed as the DSP removes them (Section 6.4, Appendix 6): the mean of
each channel over the quiet start, the samples before the command starts (or while the
command file is still exactly zero, before it first leaves :data:`eftcli.limits.MAX_END_FORCE`),
at most the DSP's 10-s averaging time (:data:`eftcli.limits.OFFSET_AVERAGING_TIME`); a record
without three such samples keeps its offsets (and says so).  This assumes the structure is at rest at
zero force and displacement before the command starts.

Checks (one-line :class:`~eftcli.errors.EftError` naming the file and the channel): a role
the analysis needs that is missing, a record shorter than its command, a command file
that does not match the record (correlation below :data:`MATCH_CORRELATION`), a channel
anti-correlated with what it must follow (a reversed polarity), and a channel whose low-
passed peak is far from what the command implies (a wrong scale: a force 1000x the
command's).  NaN in a channel is refused by the reader (naming the line and column).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..data import Provenance, Run, Trace
from ..errors import ConfigError, FormatError, OptionError
from ..fileio import check_input, read_toml, sha256_file
from ..limits import MAX_END_FORCE, OFFSET_AVERAGING_TIME
from ..results import Result, quantity
from ..testlog import TestHeader
from . import expressions

#: Units of the roles every analysis knows; other roles keep the unit their spec gives.
ROLE_UNITS: dict[str, str] = {
    "command": "kip",
    "force": "kip",
    "displacement": "in",
    "velocity": "in/s",
    "acceleration": "in/s^2",
    "spool": "fraction",
    "compensation": "V",
    "load_pressure": "ksi",
}

#: Roles that the tracking evaluation and the shakedown diagnosis read (the channels of a
#: default test file: ``time``, ``command``, ``force``, ``displacement``, ``velocity``,
#: ``spool``).  A lab that did not record one declares it absent.
TEST_ROLES = ("command", "force", "displacement", "velocity", "spool")

#: Smallest |correlation| of the recorded command channel with the command file (and
#: half of it for the force, which follows the command only as well as the actuator
#: tracks): below it the command file is taken as not the one that was played.
MATCH_CORRELATION = 0.9
#: Largest relative difference between the RMS of the recorded command channel and that of
#: the command file over the command: beyond it another command (amplitude) was played.
COMMAND_AMPLITUDE_TOLERANCE = 0.1
#: A channel whose correlation with what it must follow is below minus this is taken as
#: recorded with a reversed polarity.
POLARITY_CORRELATION = 0.5
#: Widest plausible ratio of a channel's low-passed peak to the peak its reference implies
#: (force against command, velocity against the differentiated displacement, ...): beyond
#: it (either way) the channel's scale or unit is wrong.
SCALE_RATIO = 3.0
#: Low-pass corner for the polarity and scale checks, Hz: above the command's content and
#: below the servovalve mode (55-75 Hz for the cart, Section 5.6.1).
CHECK_LOWPASS = 25.0

_ID_RE = re.compile(r"[^A-Za-z0-9_.-]")


def _volts_per_unit(role: str, cfg) -> tuple[float, str]:
    """Volts per role unit from the system file, and the key(s) used."""
    if role in ("command", "force"):
        return cfg.require("controller.force_conversion", f"the {role} channel in V"), (
            "controller.force_conversion"
        )
    if role == "displacement":
        key = "controller.displacement_conversion"
        return cfg.require(key, "the displacement channel in V"), key
    if role == "velocity":
        key = "compensation.velocity_sensitivity"
        return cfg.require(key, "the velocity channel in V"), key
    if role == "spool":
        purpose = "the spool channel in V"
        volts = cfg.require("servovalve.lvdt_gain", purpose) * cfg.require(
            "servovalve.max_stroke", purpose
        )
        return volts, "servovalve.lvdt_gain x servovalve.max_stroke"
    raise OptionError(
        f"the {role} channel is recorded in V, and the system file has no conversion for it; "
        f"give its scale ({role} units per V)"
    )


@dataclass(frozen=True)
class ChannelSpec:
    """How one role is made from the file's columns.

    Attributes
    ----------
    role : str
        ``command``, ``force``, ``displacement``, ... (see :data:`ROLE_UNITS`).
    expr : str
        A column name, or an expression of column names (Eqs. 8.2-8.7).
    unit : str or None
        Recorded unit: ``"V"`` (converted with the system file), the role's unit, or
        ``None`` (the CSV header's unit of a plain column, else the role's unit).
    scale : float or None
        Role units per recorded unit; overrides the volts conversion.
    polarity : float
        +1 or -1, applied after the scale.
    """

    role: str
    expr: str
    unit: str | None = None
    scale: float | None = None
    polarity: float = 1.0

    def __post_init__(self) -> None:
        expressions.names(self.expr, f"channel {self.role!r}")
        if self.polarity not in (1.0, -1.0):
            raise OptionError(
                f"channel {self.role!r}: polarity must be 1 or -1, got {self.polarity!r}"
            )
        if self.scale is not None and not (math.isfinite(self.scale) and self.scale != 0):
            raise OptionError(f"channel {self.role!r}: scale must be finite and non-zero")

    def describe(self) -> str:
        """One line, e.g. ``force = -(load) [V / controller.force_conversion]``."""
        text = self.expr if expressions.is_column(self.expr) else f"({self.expr})"
        parts = [("-" if self.polarity < 0 else "") + text]
        if self.scale is not None:
            parts.append(f"x {self.scale:g}")
        if self.unit:
            parts.append(f"[{self.unit}]")
        return " ".join(parts)


@dataclass(frozen=True)
class ChannelMap:
    """The role -> column mapping of a recorded test.

    Attributes
    ----------
    specs : dict
        ``{role: ChannelSpec}``; a role without a spec is read from the column of its name.
    absent : frozenset of str
        Roles the lab did not record (declared, so that a missing one is an error).
    """

    specs: Mapping[str, ChannelSpec] = field(default_factory=dict)
    absent: frozenset[str] = frozenset()

    def spec(self, role: str) -> ChannelSpec:
        """The spec of ``role`` (the column of the same name when none was given)."""
        return self.specs.get(role) or ChannelSpec(role, role)

    def updated(
        self,
        *,
        channels: Mapping[str, str] = (),  # type: ignore[assignment]
        volts: Iterable[str] = (),
        polarity: Mapping[str, float] = (),  # type: ignore[assignment]
        scale: Mapping[str, float] = (),  # type: ignore[assignment]
        absent: Iterable[str] = (),
    ) -> ChannelMap:
        """A copy with command-line options applied over the test file's table."""
        specs = dict(self.specs)
        for role, expr in dict(channels).items():
            old = specs.get(role)
            specs[role] = ChannelSpec(
                role,
                expr,
                old.unit if old else None,
                old.scale if old else None,
                old.polarity if old else 1.0,
            )
        for role in volts:
            specs[role] = replace(self.spec(role) if role not in specs else specs[role], unit="V")
        for role, pol in dict(polarity).items():
            specs[role] = replace(specs.get(role) or self.spec(role), polarity=float(pol))
        for role, fac in dict(scale).items():
            specs[role] = replace(specs.get(role) or self.spec(role), scale=float(fac))
        gone = frozenset(absent)
        both = sorted(gone & set(specs))
        if both:
            raise OptionError(f"channel {both[0]!r} is both mapped and declared not recorded")
        return ChannelMap(specs, self.absent | gone)


@dataclass(frozen=True)
class TestInfo(TestHeader):
    """What a lab writes in its test log (kept with the stored test): the test log's
    header (:class:`eftcli.testlog.TestHeader`) and the system file as compiled."""

    __test__ = False  # not a pytest test class despite its name

    system_sha256: str = quantity("", "", "SHA-256 of the system file as compiled", default="")


@dataclass(frozen=True)
class TestSettings(Result):
    """How the velocity feedback compensation ran in the test (as compiled into the DSP)."""

    compensation: str = quantity(
        "", "Sections 6.3-6.4", "none, linear or nonlinear", default="nonlinear"
    )
    level: float = quantity("-", "Section 8.5.2", "compensation level", default=1.0)
    delay: float | None = quantity(
        "s",
        "Eq. 5.6",
        "servovalve delay the DSP compensated (None: the system file's servovalve.delay)",
        default=None,
    )
    command_gain: float = quantity(
        "-", "Appendix 6", "factor on the command passed on by the DSP (cmd*1.02)", default=1.0
    )

    def __post_init__(self) -> None:
        if self.compensation not in ("none", "linear", "nonlinear"):
            raise OptionError(
                f"compensation {self.compensation!r}: choose none, linear or nonlinear"
            )
        for name in ("level", "command_gain"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise OptionError(f"{name} must be positive, got {v!r}")
        if self.delay is not None and not (math.isfinite(self.delay) and 0 < self.delay < 0.1):
            raise OptionError(f"delay must be in seconds (0 to 0.1 s), got {self.delay!r}")

    def simulate_options(self) -> dict[str, Any]:
        """Keyword arguments of :func:`eftcli.simulate.simulate` for these settings."""
        return {
            "compensation": self.compensation,
            "level": self.level,
            "delay": self.delay,
            "command_gain": self.command_gain,
        }


@dataclass(frozen=True)
class TestFile:
    """A test file (TOML): ``[test]`` metadata and settings, ``[channels]`` mapping."""

    info: TestInfo
    settings: TestSettings
    channels: ChannelMap
    time: str
    source: str
    header: str = ""


_INFO_KEYS = {
    "id",
    "date",
    "operator",
    "specimen",
    "supply_pressure",
    "system_sha256",
    "header_sha256",
    "header",
    "notes",
    "time",
}
_SETTING_KEYS = {"compensation", "level", "delay", "command_gain"}
_SPEC_KEYS = {"column", "expr", "unit", "scale", "polarity"}


def read_test_file(path: str | os.PathLike[str]) -> TestFile:
    """Read a test file.

    Format (all keys optional)::

        [test]
        id = "shakedown-01"        # the campaign step is test/<id>
        date = "2003-04-28"
        operator = "..."
        specimen = "sdof cart"
        supply_pressure = 2.86     # ksi
        header = "eft_nonlinear.h" # the DSP header as compiled (its SHA-256 is kept)
        system_sha256 = "..."      # the system file as compiled
        time = "time"              # name of the time column (s)
        compensation = "nonlinear" # as run: none | linear | nonlinear
        level = 1.0                # compensation level
        delay = 0.0052             # s: the servovalve delay the DSP compensated
        command_gain = 1.0         # the DSP's factor on the command (Appendix 6: 1.02)

        [channels]
        command = "cmd"                                   # a column
        force = { column = "load", unit = "V", polarity = -1 }
        displacement = { expr = "(2*Da + DU + DD)/4" }    # Eq. 8.5
        spool = false                                     # not recorded

    Raises
    ------
    ConfigError
        Naming the file and key: an unknown table or key, a value of the wrong type.
    """
    p = check_input(path)
    data = read_toml(p)  # a BOM, CR line ends, 4300-digit integers, deep nesting: handled
    unknown = sorted(set(data) - {"test", "channels"})
    if unknown:
        raise ConfigError(f"{p}: unknown table [{unknown[0]}]; tables: test, channels")
    test = data.get("test", {})
    bad = sorted(set(test) - _INFO_KEYS - _SETTING_KEYS)
    if bad:
        raise ConfigError(
            f"{p}: unknown key [test] {bad[0]}; keys: {', '.join(sorted(_INFO_KEYS | _SETTING_KEYS))}"
        )

    def text(key: str) -> str:
        v = test.get(key, "")
        if not isinstance(v, str):
            raise ConfigError(f"{p}: [test] {key} must be text, got {v!r}")
        return v

    def number(key: str) -> float | None:
        v = test.get(key)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ConfigError(f"{p}: [test] {key} must be a number, got {v!r}")
        return float(v)

    header_sha = text("header_sha256")
    header = text("header")
    if header:
        hp = Path(header) if Path(header).is_absolute() else p.parent / header
        header_sha = sha256_file(hp)
    try:
        settings = TestSettings(
            compensation=text("compensation") or "nonlinear",
            level=number("level") or 1.0,
            delay=number("delay"),
            command_gain=number("command_gain") or 1.0,
        )
    except OptionError as exc:
        raise ConfigError(f"{p}: [test] {exc}") from None
    info = TestInfo(
        test_id=text("id"),
        date=text("date"),
        operator=text("operator"),
        specimen=text("specimen"),
        supply_pressure=number("supply_pressure"),
        system_sha256=text("system_sha256"),
        header_sha256=header_sha,
        notes=text("notes"),
    )
    specs: dict[str, ChannelSpec] = {}
    absent: set[str] = set()
    for role, value in data.get("channels", {}).items():
        where = f"{p}: [channels] {role}"
        if value is False:
            absent.add(role)
            continue
        if isinstance(value, str):
            value = {"column": value}
        if not isinstance(value, dict):
            raise ConfigError(f"{where} must be a column name, a table or false, got {value!r}")
        extra = sorted(set(value) - _SPEC_KEYS)
        if extra:
            raise ConfigError(
                f"{where}: unknown key {extra[0]!r}; keys: {', '.join(sorted(_SPEC_KEYS))}"
            )
        if ("column" in value) == ("expr" in value):
            raise ConfigError(f"{where}: give one of column or expr")
        expr = value.get("column", value.get("expr"))
        unit = value.get("unit")
        scale = value.get("scale")
        pol = value.get("polarity", 1)
        if not isinstance(expr, str) or (unit is not None and not isinstance(unit, str)):
            raise ConfigError(f"{where}: column, expr and unit must be text")
        if scale is not None and (isinstance(scale, bool) or not isinstance(scale, int | float)):
            raise ConfigError(f"{where}: scale must be a number, got {scale!r}")
        if isinstance(pol, bool) or pol not in (1, -1):
            raise ConfigError(f"{where}: polarity must be 1 or -1, got {pol!r}")
        try:
            specs[role] = ChannelSpec(
                role, expr, unit, None if scale is None else float(scale), float(pol)
            )
        except OptionError as exc:
            raise ConfigError(f"{p}: [channels] {exc}") from None
    return TestFile(
        info, settings, ChannelMap(specs, frozenset(absent)), text("time") or "time", str(p), header
    )


@dataclass(frozen=True)
class Alignment(Result):
    """The record aligned to the command file by cross-correlation."""

    lag: float = quantity("s", "Section 6.1.2", "record time at which the command starts")
    correlation: float = quantity("-", "", "correlation of the channel with the command file")
    channel: str = quantity("", "", "channel used (the recorded command, else the force)")


@dataclass(frozen=True)
class RecordedTest:
    """A recorded test, aligned to its command file, offsets removed, in project units.

    Attributes
    ----------
    run : eftcli.data.Run
        Channels by role (kip, in, in/s, in/s^2, fraction); ``t0`` is the record's first
        sample in command time (negative when the record starts before the command).
    command : eftcli.data.Trace
        The command file (kip).
    info : TestInfo
    settings : TestSettings
    alignment : Alignment
    offsets : dict
        Offset removed from each channel, in its unit.
    quiet : tuple of float
        Start and end of the window the offsets were averaged over, s (command time).
    mapping : dict
        ``{role: description}`` of the mapping used.
    source : str
        The recorded file.
    sha256 : str
        Its SHA-256.
    warnings : tuple of str
        What the user should know (e.g. a system file other than the one compiled).
    """

    run: Run
    command: Trace
    info: TestInfo
    settings: TestSettings
    alignment: Alignment
    offsets: Mapping[str, float]
    quiet: tuple[float, float]
    mapping: Mapping[str, str]
    source: str
    sha256: str
    warnings: tuple[str, ...] = ()

    @property
    def test_id(self) -> str:
        """The test's identifier (step ``test/<id>`` of the campaign file)."""
        return self.info.test_id

    def has(self, role: str) -> bool:
        """True when the test recorded ``role``."""
        return role in self.run.channels

    def channel(self, role: str) -> np.ndarray:
        """One channel by role.

        Raises
        ------
        OptionError
            Naming the file and the role, when the test did not record it.
        """
        if role not in self.run.channels:
            raise OptionError(
                f"{self.source}: no {role!r} channel (channels: {', '.join(self.run.channels)}); "
                f"map it with --channel {role}=COLUMN or a [channels] table"
            )
        return self.run.channels[role]

    def window(self) -> np.ndarray:
        """Indices of the samples within the command, 0 <= t <= its duration."""
        t = self.run.times()
        eps = 1e-6 * self.run.dt
        return np.flatnonzero((t >= -eps) & (t <= self.command.duration + eps))

    def command_at(self, times: np.ndarray) -> np.ndarray:
        """The command file interpolated linearly at ``times`` (command time, s), kip;
        zero outside it."""
        c = self.command
        return np.interp(times, c.times(), c.samples, left=0.0, right=0.0)

    def metadata(self) -> dict[str, Any]:
        """JSON-ready record of the import (what ``eft test import`` stores)."""
        return {
            **self.info.to_dict(),
            **{f"setting_{k}": v for k, v in self.settings.to_dict().items()},
            **{f"alignment_{k}": v for k, v in self.alignment.to_dict().items()},
            "offsets": dict(self.offsets),
            "quiet_start": self.quiet[0],
            "quiet_end": self.quiet[1],
            "mapping": dict(self.mapping),
            "source": self.source,
            "source_sha256": self.sha256,
            "command_file": self.command.provenance.source,
            "command_sha256": self.command.provenance.sha256 or "",
            "sample_rate": self.run.rate,
            "samples": self.run.npts,
            "warnings": list(self.warnings),
        }


def _lowpass(x: np.ndarray, dt: float, corner: float = CHECK_LOWPASS) -> np.ndarray:
    from .spectra import band_limited

    return band_limited(x, dt, 0.0, min(corner, 0.4 / dt))


def _role_channel(
    spec: ChannelSpec, columns: Mapping[str, np.ndarray], declared: Mapping[str, str], cfg, src: str
) -> tuple[np.ndarray, str]:
    """Samples of one role in its unit, and a description of the conversion."""
    where = f"{src}: channel {spec.role!r}"
    used = expressions.names(spec.expr, where)
    for name in used:
        if name not in columns:
            raise OptionError(
                f"{src}: no column {name!r} for the {spec.role!r} channel; columns: "
                f"{', '.join(columns)} (map it with --channel {spec.role}=COLUMN)"
            )
    x = expressions.evaluate(spec.expr, columns, where)
    unit = spec.unit
    if unit is None:
        units = {declared[n] for n in used if n in declared}
        if len(units) > 1:
            raise FormatError(
                f"{where}: its columns are recorded in different units {sorted(units)}"
            )
        unit = units.pop() if units else None
    role_unit = ROLE_UNITS.get(spec.role, unit or "")
    how = spec.describe()
    if spec.scale is not None:
        x = x * spec.scale
    elif unit is not None and unit.strip().lower() in ("v", "volt", "volts"):
        try:
            per, key = _volts_per_unit(spec.role, cfg)
        except OptionError as exc:
            raise OptionError(f"{where}: {exc}") from None
        x = x / per
        how += f" / {per:g} V per {role_unit} ({key})"
    elif unit is not None and role_unit and _same_unit(unit, role_unit) is False:
        raise FormatError(
            f"{where}: recorded in {unit!r}, the analysis needs {role_unit!r}; give its unit "
            f"as V or its scale ({role_unit} per {unit})"
        )
    return spec.polarity * x, how


def _same_unit(a: str, b: str) -> bool:
    spell = {"inch": "in", "inches": "in", "kips": "kip", "in/sec": "in/s", "-": "fraction"}
    return spell.get(a.strip().lower(), a.strip().lower()) == spell.get(
        b.strip().lower(), b.strip().lower()
    )


def _align(x: np.ndarray, t0: float, dt: float, command: Trace) -> tuple[float, float]:
    """(lag, correlation): the record time of the command's first sample and the
    normalised correlation there (sign kept: negative for a reversed channel)."""
    n = x.size
    m = int(math.floor(command.duration / dt + 1e-9)) + 1
    u = np.interp(np.arange(m) * dt, command.times(), command.samples)
    xs = x - np.mean(x)
    size = 1 << int(math.ceil(math.log2(n + m)))
    spec = np.fft.rfft(xs, size) * np.conj(np.fft.rfft(u, size))
    full = np.fft.irfft(spec, size)
    # c[L] = sum_k x[k] u[k - L]: L >= 0 at full[L], L < 0 at full[size + L]
    lags = np.arange(-(m - 1), n)
    c = np.concatenate([full[size - (m - 1) :], full[:n]])
    k = int(np.argmax(np.abs(c)))
    frac = 0.0
    if 0 < k < c.size - 1:
        y0, y1, y2 = c[k - 1], c[k], c[k + 1]
        den = y0 - 2 * y1 + y2
        if den != 0:
            frac = float(np.clip(0.5 * (y0 - y2) / den, -0.5, 0.5))
    lag_samples = int(lags[k])
    lo, hi = max(lag_samples, 0), min(lag_samples + m, n)
    seg = xs[lo:hi]
    useg = u[lo - lag_samples : hi - lag_samples]
    den = math.sqrt(float(np.sum(seg**2)) * float(np.sum(useg**2)))
    rho = float(np.sum(seg * useg)) / den if den > 0 else 0.0
    return t0 + (lag_samples + frac) * dt, rho


def _check_command_amplitude(src: str, x: np.ndarray, raw: Run, lag: float, command: Trace) -> None:
    """The recorded command's RMS must be the command file's (within
    :data:`COMMAND_AMPLITUDE_TOLERANCE`): a sweep of another amplitude correlates fully."""
    t = raw.t0 + np.arange(raw.npts) * raw.dt - lag
    sel = (t >= 0) & (t <= command.duration)
    if np.count_nonzero(sel) < 3:
        return
    u = np.interp(t[sel], command.times(), command.samples)
    xs = x[sel] - np.median(x[: max(3, np.argmax(sel))]) if np.argmax(sel) > 0 else x[sel]
    ru, rx = float(np.sqrt(np.mean(u**2))), float(np.sqrt(np.mean(xs**2)))
    if ru > 0 and abs(rx / ru - 1.0) > COMMAND_AMPLITUDE_TOLERANCE:
        raise OptionError(
            f"{src}: channel 'command' does not match the command file {command.provenance.source}: "
            f"its RMS is {rx:.4g} kip against the file's {ru:.4g} kip (another amplitude was "
            "played, or the channel's scale is wrong)"
        )


def _check_scale(src: str, role: str, x: np.ndarray, ref: np.ndarray, what: str, dt: float) -> None:
    """Polarity and scale of ``x`` against the signal it must follow (low-passed)."""
    xl, rl = _lowpass(x, dt), _lowpass(ref, dt)
    px, pr = float(np.max(np.abs(xl))), float(np.max(np.abs(rl)))
    if pr <= 0:
        return
    den = math.sqrt(float(np.sum(xl**2)) * float(np.sum(rl**2)))
    rho = float(np.sum(xl * rl)) / den if den > 0 else 0.0
    if rho < -POLARITY_CORRELATION:
        raise OptionError(
            f"{src}: channel {role!r} is anti-correlated with {what} (correlation {rho:.2f}): "
            f"its polarity is reversed; give polarity -1 for it (--polarity {role}=-1)"
        )
    ratio = px / pr
    if not (1.0 / SCALE_RATIO <= ratio <= SCALE_RATIO):
        raise OptionError(
            f"{src}: channel {role!r} peaks at {ratio:.3g} x {what} ({px:.4g} against "
            f"{pr:.4g}): check its unit and scale (V or {ROLE_UNITS.get(role, '')}?)"
        )


def _check_channels(rec: RecordedTest, cfg) -> None:
    """Polarity and scale of force, displacement, velocity and spool (see the module)."""
    src = rec.source
    idx = rec.window()
    t = rec.run.times()[idx]
    dt = rec.run.dt
    cmd = rec.command_at(t)
    ch = rec.run.channels
    if "force" in ch:
        _check_scale(src, "force", ch["force"][idx], cmd, "the command", dt)
    if "displacement" in ch:
        from ..response import expected_response

        exp = expected_response(cfg, rec.command)
        x_exp = np.interp(t, exp.time, exp.displacement)
        _check_scale(
            src, "displacement", ch["displacement"][idx], x_exp, "the expected displacement", dt
        )
    if "velocity" in ch:
        if "displacement" in ch:
            ref = np.gradient(_lowpass(ch["displacement"][idx], dt), dt)
            what = "the rate of the displacement channel"
        else:
            from ..response import expected_response

            exp = expected_response(cfg, rec.command)
            ref, what = np.interp(t, exp.time, exp.velocity), "the expected velocity"
        _check_scale(src, "velocity", ch["velocity"][idx], ref, what, dt)
    if "spool" in ch and "velocity" in ch:
        # the spool opening passes the flow A x' (Section 5.3): it follows A x' / K_v
        kv = cfg.require("servovalve.flow_gain", "the spool channel check")
        a = cfg.require("actuator.area", "the spool channel check")
        _check_scale(
            src,
            "spool",
            ch["spool"][idx],
            a * ch["velocity"][idx] / kv,
            "the opening A x'/K_v the velocity needs",
            dt,
        )


def read_mapped(
    path: str | os.PathLike[str],
    channels: ChannelMap,
    cfg,
    *,
    require: Iterable[str] = (),
    time: str = "time",
) -> tuple[Run, dict[str, np.ndarray], dict[str, str]]:
    """Read a lab-run file and make its role channels (no alignment, no offsets).

    Returns
    -------
    (raw, channels, mapping)
        The run as read, ``{role: samples}`` in the roles' units, ``{role: description}``.
    """
    from ..runs import read_run

    p = check_input(path)
    raw = read_run(p, time=time)
    src = str(p)
    # the units the header declared, by column (read_run takes them as the channel units)
    declared = {n: u for n, u in raw.units.items() if u and u != _default_unit(n)}
    roles = [r for r in dict.fromkeys([*require, *channels.specs]) if r not in channels.absent]
    out: dict[str, np.ndarray] = {}
    mapping: dict[str, str] = {}
    for role in roles:
        out[role], mapping[role] = _role_channel(
            channels.spec(role), raw.channels, declared, cfg, src
        )
    for role in channels.absent:
        mapping[role] = "not recorded"
    return raw, out, mapping


def import_test(
    path: str | os.PathLike[str],
    command: Trace,
    cfg,
    *,
    channels: ChannelMap | None = None,
    info: TestInfo | None = None,
    settings: TestSettings | None = None,
    require: Iterable[str] = TEST_ROLES,
    time: str = "time",
    check: bool = True,
) -> RecordedTest:
    """Read a recorded test, map its channels, align it to the command, remove offsets.

    Parameters
    ----------
    path : path-like
        The recorded test (CSV or HDF5, :func:`eftcli.runs.read_run`).
    command : eftcli.data.Trace
        The command file that was played (kip, :func:`eftcli.force_commands.read_command`).
    cfg : eftcli.config.SystemConfig
        The system file (volts conversions; the expected response for the checks).
    channels : ChannelMap, optional
        Role mapping; default each role from the column of its name.
    info, settings : TestInfo, TestSettings, optional
        Metadata and the compensation settings as run.
    require : iterable of str
        Roles the analysis needs (unless declared absent in ``channels``).
    time : str
        Name of the time column, s.
    check : bool
        Run the polarity and scale checks (see the module).

    Returns
    -------
    RecordedTest

    Raises
    ------
    EftError
        One line naming the file and the channel (see the module's Checks).
    """
    p = check_input(path)
    chmap = channels or ChannelMap()
    info = info or TestInfo()
    settings = settings or TestSettings()
    raw, out, mapping = read_mapped(p, chmap, cfg, require=require, time=time)
    src = str(p)
    if raw.duration + 1.5 * raw.dt < command.duration:
        raise FormatError(
            f"{src}: the record ({raw.duration:g} s) is shorter than its command "
            f"{command.provenance.source} ({command.duration:g} s)"
        )
    align_role = "command" if "command" in out else "force"
    if align_role not in out:
        raise OptionError(
            f"{src}: neither a command nor a force channel to align the record with "
            f"{command.provenance.source}"
        )
    lag, rho = _align(out[align_role], raw.t0, raw.dt, command)
    need = MATCH_CORRELATION if align_role == "command" else 0.5 * MATCH_CORRELATION
    if rho < -POLARITY_CORRELATION:
        raise OptionError(
            f"{src}: channel {align_role!r} is anti-correlated with {command.provenance.source} "
            f"(correlation {rho:.2f}): its polarity is reversed; give polarity -1 for it "
            f"(--polarity {align_role}=-1)"
        )
    if abs(rho) < need:
        raise OptionError(
            f"{src}: channel {align_role!r} does not match the command file "
            f"{command.provenance.source} (correlation {rho:.2f} at the best lag, at least "
            f"{need:g} expected): another command was played, or the channel is mapped wrong"
        )
    if align_role == "command":
        _check_command_amplitude(src, out["command"], raw, lag, command)
    t_end = raw.t0 + raw.duration
    tol = 1.5 * raw.dt
    if lag < raw.t0 - tol or t_end < lag + command.duration - tol:
        short = max(raw.t0 - lag, lag + command.duration - t_end)
        raise FormatError(
            f"{src}: the record does not cover its command {command.provenance.source}: "
            f"{short:.3g} s of the {command.duration:g} s command are missing "
            f"(the command starts at {lag:.4g} s of record time)"
        )
    t = raw.t0 + np.arange(raw.npts) * raw.dt - lag  # command time
    above = np.flatnonzero(np.abs(command.samples) > MAX_END_FORCE.value)
    t_quiet = float(command.t0 + above[0] * command.dt) if above.size else 0.0
    q0 = max(float(t[0]), t_quiet - OFFSET_AVERAGING_TIME.value)
    # before the command, or where it is exactly zero (a quiet lead-in of the file)
    at_rest = (t < 0) | (np.interp(t, command.times(), np.abs(command.samples)) == 0.0)
    quiet = (t >= q0 - 1e-9) & (t < t_quiet - 1e-9) & at_rest
    offsets: dict[str, float] = {}
    warnings: list[str] = []
    if np.count_nonzero(quiet) >= 3:
        for role in out:
            if ROLE_UNITS.get(role) in ("kip", "in", "in/s", "in/s^2", "fraction"):
                offsets[role] = float(np.mean(out[role][quiet]))
                out[role] = out[role] - offsets[role]
    else:
        warnings.append(
            f"{src}: no quiet start before the command (fewer than 3 samples): offsets not removed"
        )
    if info.system_sha256 and cfg.sha256 and info.system_sha256 != cfg.sha256:
        warnings.append(
            f"{src}: the test was compiled with a system file of SHA-256 "
            f"{info.system_sha256[:12]}..., not {cfg.source} ({cfg.sha256[:12]}...)"
        )
    if not info.test_id:
        info = replace(info, test_id=_ID_RE.sub("_", p.stem) or "test")
    elif _ID_RE.search(info.test_id):
        raise OptionError(f"test id {info.test_id!r}: use letters, digits, '_', '-', '.'")
    units = {r: ROLE_UNITS.get(r, chmap.spec(r).unit or "") for r in out}
    history = (
        *raw.provenance.history,
        f"aligned to {command.provenance.source}: lag {lag:.6g} s ({align_role}, "
        f"correlation {rho:.4f})",
        "offsets removed: " + ", ".join(f"{k} {v:.4g}" for k, v in offsets.items()),
    )
    prov = Provenance(src, raw.provenance.sha256, raw.provenance.description, history)
    run = Run(out, raw.dt, units, prov, t0=float(t[0]))
    rec = RecordedTest(
        run=run,
        command=command,
        info=info,
        settings=settings,
        alignment=Alignment(lag=lag, correlation=rho, channel=align_role),
        offsets=offsets,
        quiet=(q0, t_quiet),
        mapping=mapping,
        source=src,
        sha256=raw.provenance.sha256 or "",
        warnings=tuple(warnings),
    )
    if check:
        _check_channels(rec, cfg)
    return rec


def _default_unit(name: str) -> str:
    from ..runs import DEFAULT_UNITS

    return DEFAULT_UNITS.get(name, "")


# -- the campaign file ------------------------------------------------------------------
def store_test(
    store: str | os.PathLike[str],
    rec: RecordedTest,
    *,
    inputs: Iterable[str | os.PathLike[str]] = (),
    command_line: str = "",
) -> str:
    """Record the test as step ``test/<id>`` of the campaign file (one table ``channels``:
    ``time`` in command time, s, and one column per role).  Returns the version's path."""
    from ..store import record_result

    units = {f"channels.{r}": u for r, u in rec.run.units.items()}
    units["channels.time"] = "s"
    units.update({"supply_pressure": "ksi", "alignment_lag": "s", "sample_rate": "Hz"})
    table = {"time": rec.run.times(), **{r: np.asarray(v) for r, v in rec.run.channels.items()}}
    return record_result(
        store,
        f"test/{rec.test_id}",
        rec.metadata(),
        units=units,
        inputs=[rec.source, *inputs],
        command_line=command_line,
        tables={"channels": table},
    )


def load_test(store: str | os.PathLike[str], test_id: str, command: Trace) -> RecordedTest:
    """Read a stored test (``test/<id>`` of the campaign file) back as a :class:`RecordedTest`.

    Raises
    ------
    OptionError
        When ``command`` is not the command file the test was imported with (SHA-256).
    """
    from ..store import read_version

    v = read_version(store, f"test/{test_id}")
    r = v.result
    sha = r.get("command_sha256", "")
    if sha and command.provenance.sha256 and sha != command.provenance.sha256:
        raise OptionError(
            f"{store}: test/{test_id} was imported with the command file "
            f"{r.get('command_file')} (SHA-256 {sha[:12]}...), not {command.provenance.source}"
        )
    cols = dict(v.tables["channels"])
    t = np.asarray(cols.pop("time"), dtype=float)
    dt = float((t[-1] - t[0]) / (t.size - 1))
    units = {c: v.units.get(f"channels.{c}", ROLE_UNITS.get(c, "")) for c in cols}
    info = TestInfo(**{f: r.get(f) for f in TestInfo.units() if f in r})
    settings = TestSettings(
        **{f: r[f"setting_{f}"] for f in TestSettings.units() if f"setting_{f}" in r}
    )
    prov = Provenance(f"{store}:test/{test_id}", r.get("source_sha256"), "stored test")
    run = Run(cols, dt, units, prov, t0=float(t[0]))
    return RecordedTest(
        run=run,
        command=command,
        info=info,
        settings=settings,
        alignment=Alignment(
            lag=float(r["alignment_lag"]),
            correlation=float(r["alignment_correlation"]),
            channel=str(r["alignment_channel"]),
        ),
        offsets=dict(r.get("offsets", {})),
        quiet=(float(r["quiet_start"]), float(r["quiet_end"])),
        mapping=dict(r.get("mapping", {})),
        source=str(r.get("source", "")),
        sha256=str(r.get("source_sha256", "")),
        warnings=tuple(r.get("warnings", ())),
    )


__all__ = [
    "Alignment",
    "ChannelMap",
    "ChannelSpec",
    "MATCH_CORRELATION",
    "POLARITY_CORRELATION",
    "ROLE_UNITS",
    "RecordedTest",
    "SCALE_RATIO",
    "TEST_ROLES",
    "TestFile",
    "TestInfo",
    "TestSettings",
    "import_test",
    "load_test",
    "read_mapped",
    "read_test_file",
    "store_test",
]
