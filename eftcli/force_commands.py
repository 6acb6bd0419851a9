"""Effective-force command files (Appendix 5) and their generation.

The command file is what the lab's signal generator plays (Section 6.1.2)::

    line 1        # a note (must begin with '#')
    line 2        N, the number of data points
    line 3        the time step, s
    lines 4-10    blank
    lines 11..10+N  the values, one per line (kip)

The effective force of a ground acceleration a_g is ``P_eff = -m a_g`` (Eq. 1.2), kip
for m in kip*s^2/in and a_g in in/s^2.  Records are linearly interpolated to the
output step (0.002 s by default: nine points between the samples of a 0.02 s record,
Section 6.1.2).  Every command starts and ends at exactly zero so that the actuator
never sees a step: where the chosen segment does not, a cosine taper is applied at
that end.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .constants import COMMAND_DT, G
from .data import Provenance, Trace
from .errors import FormatError, LimitExceededError, OptionError, quoted
from .fileio import read_text_sha256, refuse_non_finite, sha256_file, write_text
from .limits import (
    COMPENSATION_BAND,
    MAX_COMMAND_FORCE,
    MAX_ENERGY_ABOVE_BAND,
    MAX_PGA,
    MAX_SAMPLES,
    MAX_SCALE,
    MAX_WEIGHT,
    TIME_STEP,
)
from .results import Result, detail, quantity

#: Lines 4-10 of a command file are blank; values start on this line (1-based).
FIRST_VALUE_LINE = 11


# -- reading and writing ---------------------------------------------------------------------
#: Longest note line (line 1) accepted and written, characters.
MAX_NOTE_CHARS = 4096
_COUNT = re.compile(r"^\+?[0-9]{1,30}$")


def _check_values(
    values: np.ndarray, where: Callable[[int], str], error: type[Exception] = FormatError
) -> None:
    """Every force finite and within :data:`~eftcli.limits.MAX_COMMAND_FORCE` (kip)."""
    limit = MAX_COMMAND_FORCE.value
    bad = np.flatnonzero(~(np.abs(values) <= limit))
    if bad.size:
        k = int(bad[0])
        raise error(
            f"{where(k)}: force {values[k]:g} kip is beyond the physical range +-{limit:g} kip"
        )


def read_command(path: str | os.PathLike[str]) -> Trace:
    """Read an Appendix 5 command file.

    A UTF-8 byte-order mark and LF, CRLF or CR line ends are accepted.

    Returns
    -------
    Trace
        ``name="force"``, ``units="kip"``; the note line is the provenance description.

    Raises
    ------
    FormatError
        Naming the file and line: a first line without ``#`` (or longer than
        :data:`MAX_NOTE_CHARS`), an N that is not an integer from 2 to
        :data:`~eftcli.limits.MAX_SAMPLES`, a time step that is not a number within
        :data:`~eftcli.limits.TIME_STEP`, a non-blank line among lines 4-10, a value that is
        not a number or beyond +-1e9 kip, or a value count that differs from N.
    """
    p = Path(path)
    text, sha256 = read_text_sha256(p)
    lines, body = _head_and_body(text)
    del text
    if not lines or not lines[0].startswith("#"):
        raise FormatError(f"{p}: line 1: a command file starts with a note beginning with '#'")
    if len(lines[0]) > MAX_NOTE_CHARS:
        raise FormatError(
            f"{p}: line 1: the note has {len(lines[0])} characters, at most {MAX_NOTE_CHARS}"
        )
    if len(lines) < 3:
        raise FormatError(f"{p}: too short: expected N on line 2 and the time step on line 3")
    n_text, dt_text = lines[1].strip(), lines[2].strip()
    if not _COUNT.match(n_text):
        raise FormatError(f"{p}: line 2: number of points must be an integer, got {quoted(n_text)}")
    n = int(n_text)
    if n < 2:
        raise FormatError(f"{p}: line 2: number of points must be at least 2, got {n}")
    if n > MAX_SAMPLES.value:
        raise FormatError(f"{p}: line 2: N = {n} points; {MAX_SAMPLES.rule}")
    try:
        dt = float(dt_text)
    except ValueError:
        raise FormatError(
            f"{p}: line 3: time step must be a number (s), got {quoted(dt_text)}"
        ) from None
    dt = TIME_STEP.check(dt, f"{p}: line 3", FormatError)
    for i in range(3, FIRST_VALUE_LINE - 1):
        if i < len(lines) and lines[i].strip():
            raise FormatError(
                f"{p}: line {i + 1}: lines 4-10 must be blank, got {quoted(lines[i].strip())}"
            )
    values = _plain_values(body, n)
    if values is None:
        values = _values_line_by_line(body.splitlines(), n, p)
    _check_values(values, lambda k: f"{p}: line {FIRST_VALUE_LINE + k}")
    prov = Provenance(str(p), sha256, lines[0][1:].strip())
    return Trace(values, dt, "kip", name="force", provenance=prov)


#: Line boundaries as ``str.splitlines`` sees them.
_LINE_END = re.compile(r"\r\n|[\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029]")
#: A blank (or blanks-only) line between two line ends.
_BLANK_LINE = re.compile(r"\n[ \t\r]*\n")


def _head_and_body(text: str) -> tuple[list[str], str]:
    """The header (lines 1 to 10, as ``splitlines`` gives them) and the rest of the text, without
    splitting the values into one string per line (a long command holds millions)."""
    for k, m in enumerate(_LINE_END.finditer(text), start=1):
        if k == FIRST_VALUE_LINE - 1:
            return text[: m.end()].splitlines(), text[m.end() :]
    return text.splitlines(), ""


def _plain_values(body: str, n: int) -> np.ndarray | None:
    """The values of a well-formed data section at numpy speed: ``n`` lines of one finite
    number each (ASCII, ``\n`` or ``\r\n`` line ends), then nothing but blank lines.

    ``None`` for anything else: :func:`_values_line_by_line` then names the first bad line.
    """
    if not body.isascii() or any(c in body for c in "\v\f\x1c\x1d\x1e"):
        return None
    if "\r" in body and body.count("\r") != body.count("\r\n"):
        return None
    data = body.rstrip()
    first = data.find("\n")
    if data.count("\n") + 1 != n or not data[: first if first >= 0 else None].strip():
        return None
    # an empty line; a line of blanks only needs a space or tab in the data
    if "\n\n" in data or "\n\r\n" in data:
        return None
    if (" " in data or "\t" in data) and _BLANK_LINE.search(data):
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy warns (not raises) on a value it cannot parse
        try:
            values = np.fromstring(data, sep="\n")
        except (ValueError, DeprecationWarning):
            return None
    if values.size != n or not np.all(np.isfinite(values)):
        return None  # e.g. two numbers on one line and none on another
    return values


def _values_line_by_line(body: list[str], n: int, p: Path) -> np.ndarray:
    """The ``n`` values of the data section, line by line, naming the first bad line."""
    values = np.empty(n)
    count = 0
    for j, raw in enumerate(body):
        text = raw.strip()
        lineno = FIRST_VALUE_LINE + j
        if count >= n:
            if text:
                raise FormatError(f"{p}: line {lineno}: line 2 says N={n} but more values follow")
            continue
        if not text:
            raise FormatError(f"{p}: line {lineno}: blank line inside the data (N={n})")
        try:
            v = float(text)
        except ValueError:
            raise FormatError(f"{p}: line {lineno}: not a number: {quoted(text)}") from None
        if not math.isfinite(v):
            raise FormatError(f"{p}: line {lineno}: non-finite value {quoted(text)}")
        values[count] = v
        count += 1
    if count != n:
        raise FormatError(f"{p}: line 2 says N={n} but the file holds {count} values")
    return values


_NOTE_MASS = re.compile(r"mass ([-+0-9.eE]+) kip\*s\^2/in")


def mass_warnings(trace: Trace, mass: float) -> list[str]:
    """Compare the mass a command was made for (from its ``eft make-command`` note) with ``mass``.

    A command scaled for another structure applies the wrong effective force (Eq. 1.2).
    Returns a warning when the two differ by more than 1 %, else an empty list (files
    without the note, e.g. sweeps, are not compared).
    """
    m = _NOTE_MASS.search(trace.provenance.description)
    if m is None:
        return []
    try:
        made_for = float(m.group(1))
    except ValueError:  # e.g. "mass 1.2.3": a damaged note is not compared
        return []
    if not math.isfinite(made_for) or abs(made_for - mass) <= 0.01 * mass:
        return []
    return [
        f"{Path(trace.provenance.source).name} was made for a mass of {made_for:.6g} kip*s^2/in, "
        f"the system file gives {mass:.6g} kip*s^2/in ({100 * (made_for / mass - 1):+.1f}%): "
        "P_eff = -m a_g is wrong for this structure"
    ]


def format_command(trace: Trace, note: str, what: str = "command file") -> str:
    """Return the Appendix 5 text of a force trace (values with 10 significant digits).

    The last line of defence before a file the signal generator plays: the trace must
    read back with :func:`read_command` - from 2 to :data:`~eftcli.limits.MAX_SAMPLES`
    finite forces within +-1e9 kip at a time step within :data:`~eftcli.limits.TIME_STEP`.

    Raises
    ------
    NonFiniteValueError
        For a NaN or infinite force.
    OptionError
        For forces not in kip, a point count, force or time step out of range.
    """
    if trace.units != "kip":
        raise OptionError(f"a command file holds forces in kip, got {trace.units}")
    refuse_non_finite(trace.samples, what)
    if not 2 <= trace.npts <= MAX_SAMPLES.value:
        raise OptionError(f"{what}: holds 2 to {MAX_SAMPLES.value:g} points, got {trace.npts}")
    TIME_STEP.check(trace.dt, what, OptionError)
    _check_values(trace.samples, lambda k: f"{what}, point {k + 1}", OptionError)
    note_line = "# " + " ".join(note.split())  # one line: newlines in the note are folded
    if len(note_line) > MAX_NOTE_CHARS:
        note_line = note_line[: MAX_NOTE_CHARS - 3] + "..."
    values = [_fmt_value(v) for v in trace.samples]
    return (
        "\n".join([note_line, str(trace.npts), repr(float(trace.dt)), *([""] * 7), *values]) + "\n"
    )


def _fmt_value(v: float) -> str:
    return "0" if v == 0 else f"{v:.10g}"


def write_command(
    path: str | os.PathLike[str], trace: Trace, note: str, overwrite: bool = False
) -> Path:
    """Write ``trace`` (kip) as an Appendix 5 command file, atomically.

    Raises
    ------
    OutputExistsError
        If ``path`` exists and ``overwrite`` is false.
    """
    return write_text(path, format_command(trace, note, f"command file {path}"), overwrite)


# -- generation ------------------------------------------------------------------------------
@dataclass(frozen=True)
class CommandResult:
    """An effective-force command and how it was made.

    Attributes
    ----------
    trace : Trace
        The command, kip, starting at t = 0 s.
    scale : float
        Factor applied to the record's accelerations.
    pga : float
        Peak ground acceleration of the command as played (scaled, tapered segment), g.
    mass : float
        Structural mass, kip*s^2/in.
    source_dt : float
        Time step of the record, s.
    start, end : float
        Segment of the record used, s (record time).
    tapered_start, tapered_end : bool
        Whether a cosine taper was applied at that end.
    taper : float
        Taper length, s.
    taper_peak_loss : float
        Fraction by which the taper lowered the segment's peak acceleration (0 when the
        strongest sample lies outside the taper windows).  With ``pga`` the scale makes up
        for it; with ``scale`` the command's peak is that much lower than the record's.
    peak_shortfall : float
        Fraction by which the command's peak acceleration falls short of the record's
        strongest sample in the segment: the taper's loss and the loss of a peak that falls
        between the output grid's points (a record step that ``dt`` does not divide).
    """

    trace: Trace
    scale: float
    pga: float
    mass: float
    source_dt: float
    start: float
    end: float
    tapered_start: bool
    tapered_end: bool
    taper: float
    taper_peak_loss: float = 0.0
    peak_shortfall: float = 0.0

    def note(self) -> str:
        """The command file's note line: source, header values (station, component, event,
        units, dt, npts, stated peak), the record's reading and processing history, scale,
        mass, source dt, segment and taper."""
        prov = self.trace.provenance
        head = dict(prov.header)
        if head:
            what = ", ".join(
                f"{k} {head[k]}" for k in ("station", "component", "event") if head.get(k)
            )
            stated = ", ".join(
                f"{k} {head[k]}" for k in ("format", "units", "dt", "npts", "peak") if head.get(k)
            )
            component = "; ".join(x for x in (what, f"header: {stated}" if stated else "") if x)
        else:
            desc = prov.description.split(" | ")
            component = desc[1] if len(desc) > 1 else (desc[0] if desc[0] else "")
        # the record's history: reading and processing (the last step is make-command's own)
        history = "; ".join(prov.history[:-1])
        taper = ", ".join(
            e for e, t in (("start", self.tapered_start), ("end", self.tapered_end)) if t
        )
        return (
            f"eft make-command: P_eff = -m*a_g (kip); record {Path(prov.source).name}"
            + (f" [{component}]" if component else "")
            + (f" [history: {history}]" if history else "")
            + f"; scale {self.scale:.6g}; PGA {self.pga:.4g} g; mass {self.mass:.6g} kip*s^2/in"
            + f"; source dt {self.source_dt:g} s; segment {self.start:g}-{self.end:g} s"
            + (f"; cosine taper {self.taper:g} s at {taper}" if taper else "")
        )

    def to_dict(self) -> dict[str, object]:
        """Summary as JSON-able values (units in the key names)."""
        peak, t_peak = self.trace.peak()
        return {
            "npts": self.trace.npts,
            "dt_s": self.trace.dt,
            "duration_s": self.trace.duration,
            "peak_force_kip": peak,
            "peak_time_s": t_peak,
            "pga_g": self.pga,
            "scale": self.scale,
            "mass_kip_s2_per_in": self.mass,
            "source_dt_s": self.source_dt,
            "segment_s": [self.start, self.end],
            "tapered_start": self.tapered_start,
            "tapered_end": self.tapered_end,
            "taper_s": self.taper,
            "taper_peak_loss": self.taper_peak_loss,
            "peak_shortfall": self.peak_shortfall,
        }


def resample(record: Trace, dt: float, start: float, end: float) -> tuple[np.ndarray, float]:
    """Linearly interpolate ``record`` onto the grid ``k * dt`` for start <= k dt <= end.

    The grid is exact integer multiples of ``dt`` (record time).  When ``dt`` divides
    the record's step and the record starts on the grid, positions are computed in
    integers, so every source sample is reproduced exactly and the points in between
    lie on the straight line between neighbours (Section 6.1.2).

    Returns
    -------
    samples : numpy.ndarray
        Interpolated values, record units.
    t_first : float
        Record time of the first output sample, s.
    """
    eps = 1e-9
    k0 = math.ceil(start / dt - eps)
    k1 = math.floor(end / dt + eps)
    if k1 - k0 < 1:
        raise OptionError(f"segment {start:g}-{end:g} s holds fewer than 2 points at dt = {dt:g} s")
    k = np.arange(k0, k1 + 1)
    a = record.samples
    ratio = record.dt / dt
    offset = record.t0 / dt
    r, o = round(ratio), round(offset)
    if (
        abs(ratio - r) < 1e-9 * max(ratio, 1)
        and abs(offset - o) < 1e-9 * max(abs(offset), 1)
        and r >= 1
    ):
        j = k - o
        i = np.minimum(j // r, a.size - 1)
        frac = (j - i * r) / r
        nxt = np.minimum(i + 1, a.size - 1)
        out = a[i] + frac * (a[nxt] - a[i])
        out[frac == 0] = a[i[frac == 0]]  # source samples reproduced bit for bit
    else:
        out = np.interp(k * dt, record.times(), a)
    return out, k0 * dt


def cosine_taper(n: int, dt: float, taper: float, at_start: bool, at_end: bool) -> np.ndarray:
    """Weights 0.5 (1 - cos(pi t / taper)) over ``taper`` seconds at the chosen ends (1 elsewhere).

    The weight is exactly 0 at the end sample and rises smoothly (zero slope at both
    ends of the taper), so a tapered command starts and ends at exactly zero.
    """
    w = np.ones(n)
    m = min(int(round(taper / dt)), n - 1)
    if m >= 1:
        ramp = 0.5 * (1.0 - np.cos(np.pi * np.arange(m + 1) / m))
        if at_start:
            w[: m + 1] = np.minimum(w[: m + 1], ramp)
        if at_end:
            w[n - m - 1 :] = np.minimum(w[n - m - 1 :], ramp[::-1])
    return w


def _apply_ends(
    samples: np.ndarray, dt: float, taper: float, what: str
) -> tuple[np.ndarray, bool, bool]:
    at_start, at_end = bool(samples[0] != 0.0), bool(samples[-1] != 0.0)
    if not (at_start or at_end):
        return samples, False, False
    if taper <= 0:
        end = "start" if at_start else "end"
        raise OptionError(
            f"--taper is 0 but the {what} does not {end} at zero "
            f"({samples[0] if at_start else samples[-1]:.6g}): the actuator would see a step"
        )
    duration = (samples.size - 1) * dt
    if taper > duration / 2:
        raise OptionError(f"--taper {taper:g} s is longer than half the command ({duration:g} s)")
    out = samples * cosine_taper(samples.size, dt, taper, at_start, at_end)
    out[0] = 0.0 if at_start else out[0]
    out[-1] = 0.0 if at_end else out[-1]
    return out, at_start, at_end


def make_command(
    record: Trace,
    *,
    mass: float,
    scale: float | None = None,
    pga: float | None = None,
    start: float | None = None,
    end: float | None = None,
    dt: float = COMMAND_DT,
    taper: float = 0.5,
    max_force: float | None = None,
    allow_unusual: bool = False,
) -> CommandResult:
    """Effective-force command ``P_eff = -m * a_g`` (Eq. 1.2) from a ground-motion record.

    Parameters
    ----------
    record : Trace
        Ground acceleration, in/s^2 (from :func:`eftcli.records.read_record`).
    mass : float
        Structural mass m, kip*s^2/in.
    scale : float, optional
        Factor on the accelerations (default 1).  Exclusive with ``pga``.
    pga : float, optional
        Target peak ground acceleration of the command as played (after the taper), g.
        Exclusive with ``scale``.
    start, end : float, optional
        Segment of the record to use, s of record time (default: all of it).
    dt : float
        Output time step, s (default 0.002 s, Section 6.1.2).
    taper : float
        Cosine taper length, s, applied at an end where the segment is not zero.
    max_force : float, optional
        Refuse a command whose peak |force| exceeds this, kip.
    allow_unusual : bool
        Accept a scale factor above :data:`eftcli.limits.MAX_SCALE`, a PGA above
        :data:`eftcli.limits.MAX_PGA` and a mass whose weight m g exceeds
        :data:`eftcli.limits.MAX_WEIGHT` (refused otherwise: a unit mistake is likelier).

    Returns
    -------
    CommandResult

    Raises
    ------
    OptionError
        Non-positive mass, scale, pga or dt; both scale and pga; a segment outside
        the record; a taper longer than half the segment; an unusual scale, PGA or mass
        without ``allow_unusual``.
    LimitExceededError
        If the peak force exceeds ``max_force``.
    """
    if record.units != "in/s^2":
        raise OptionError(f"record must be an acceleration in in/s^2, got {record.units}")
    if not (math.isfinite(mass) and mass > 0):
        raise OptionError(f"mass must be positive (kip*s^2/in), got {mass!r}")
    if not (math.isfinite(dt) and dt > 0):
        raise OptionError(f"--dt must be positive (s), got {dt!r}")
    if scale is not None and pga is not None:
        raise OptionError("give --scale or --pga, not both")
    if taper < 0 or not math.isfinite(taper):
        raise OptionError(f"--taper must be non-negative (s), got {taper!r}")
    unusual = " (give --allow-unusual to use it anyway)"
    if not allow_unusual:
        if mass * G > MAX_WEIGHT.value:
            raise OptionError(
                f"structural weight m g = {mass * G:.4g} kip is beyond {MAX_WEIGHT.value:g} kip: "
                f"a weight in lb or a mass in lb*s^2/in?{unusual}"
            )
        if pga is not None and math.isfinite(pga) and pga > MAX_PGA.value:
            raise OptionError(
                f"--pga {pga:g} g is beyond {MAX_PGA.value:g} g: an acceleration in in/s^2 or "
                f"m/s^2?{unusual}"
            )
    t_first, t_last = record.t0, record.t0 + record.duration
    seg_start = t_first if start is None else float(start)
    seg_end = t_last if end is None else float(end)
    tol = 1e-9 * max(1.0, abs(t_last))
    if seg_start < t_first - tol or seg_start >= t_last:
        raise OptionError(
            f"--start {seg_start:g} s is outside the record ({t_first:g} to {t_last:g} s)"
        )
    if seg_end > t_last + tol or seg_end <= t_first:
        raise OptionError(
            f"--end {seg_end:g} s is outside the record ({t_first:g} to {t_last:g} s)"
        )
    if seg_end <= seg_start:
        raise OptionError(f"--end {seg_end:g} s must be after --start {seg_start:g} s")
    acc, t0 = resample(record, dt, max(seg_start, t_first), min(seg_end, t_last))
    # Taper first, scale second: with --pga the command actually played then reaches the
    # target even when the record's strongest sample lies inside a taper window.
    raw_peak = float(np.max(np.abs(acc)))
    acc, tap0, tap1 = _apply_ends(acc, dt, taper, "segment")
    peak_acc = float(np.max(np.abs(acc)))
    if pga is not None:
        if not (math.isfinite(pga) and pga > 0):
            raise OptionError(f"--pga must be positive (g), got {pga!r}")
        if peak_acc == 0:
            raise OptionError("--pga cannot scale a record segment that is all zeros")
        factor = pga * G / peak_acc
    else:
        factor = 1.0 if scale is None else float(scale)
        if not (math.isfinite(factor) and factor > 0):
            raise OptionError(f"--scale must be positive, got {scale!r}")
    if not allow_unusual and factor > MAX_SCALE.value:
        what = f"--scale {factor:g}" if pga is None else f"the scale {factor:.4g} that --pga needs"
        raise OptionError(
            f"{what} is beyond {MAX_SCALE.value:g}: the record's units (--units)?{unusual}"
        )
    # the record's strongest sample in the segment, against the command's peak as played
    t_rec = record.times()
    inside = (t_rec >= max(seg_start, t_first) - tol) & (t_rec <= min(seg_end, t_last) + tol)
    rec_peak = float(np.max(np.abs(record.samples[inside]))) if inside.any() else raw_peak
    force = -mass * factor * acc  # P_eff = -m a_g, Eq. (1.2): kip
    trace = Trace(
        force,
        dt,
        "kip",
        name="force",
        provenance=record.provenance.with_step(
            f"make-command: -m*a_g, m={mass:g} kip*s^2/in, scale={factor:g}, dt={dt:g} s"
        ),
    )
    peak, _ = trace.peak()
    if max_force is not None and abs(peak) > max_force:
        raise LimitExceededError(
            f"peak effective force {abs(peak):.4g} kip exceeds --max-force {max_force:g} kip"
        )
    return CommandResult(
        trace,
        factor,
        factor * peak_acc / G,
        mass,
        record.dt,
        t0,
        t0 + trace.duration,
        tap0,
        tap1,
        taper,
        1.0 - peak_acc / raw_peak if raw_peak > 0 else 0.0,
        max(0.0, 1.0 - peak_acc / rec_peak) if rec_peak > 0 else 0.0,
    )


@dataclass(frozen=True)
class SweepResult:
    """A sinesweep command (Section 4.6) and whether its end needed a taper."""

    trace: Trace
    amplitude: float
    f_max: float
    tapered_end: bool
    taper: float

    def note(self) -> str:
        """Command-file note line."""
        return (
            f"eft make-sweep: sinesweep {self.amplitude:g} kip, 0-{self.f_max:g} Hz over "
            f"{self.trace.duration:g} s, A sin(2 pi (f_max/T) t^2/2)"
            + (f"; cosine taper {self.taper:g} s at end" if self.tapered_end else "")
        )


def make_sweep(
    amplitude: float,
    f_max: float = 10.0,
    duration: float = 32.0,
    dt: float = COMMAND_DT,
    taper: float = 0.5,
) -> SweepResult:
    """Sinesweep force command ``A sin(2 pi (f_max/T) t^2 / 2)``, 0 <= t <= T (Section 4.6).

    Parameters
    ----------
    amplitude : float
        A, kip.
    f_max : float
        Frequency reached at t = T, Hz.
    duration : float
        T, s.
    dt : float
        Time step, s.
    taper : float
        Cosine taper at the end, s, used only when sin(pi f_max T) is not zero
        (f_max T not an integer); the sweep always starts at exactly zero.
    """
    for name, v in (
        ("--amplitude", amplitude),
        ("--f-max", f_max),
        ("--duration", duration),
        ("--dt", dt),
    ):
        if not (math.isfinite(v) and v > 0):
            raise OptionError(f"{name} must be positive, got {v!r}")
    n = int(round(duration / dt))
    if abs(n * dt - duration) > 1e-9 * duration:
        raise OptionError(f"--duration {duration:g} s is not a multiple of --dt {dt:g} s")
    t = np.arange(n + 1) * dt
    x = amplitude * np.sin(np.pi * (f_max / duration) * t**2)
    tapered = False
    if abs(x[-1]) <= 1e-9 * amplitude:
        x[-1] = 0.0  # f_max * T is an integer: the sweep ends at a zero crossing
    else:
        x, _, tapered = _apply_ends(x, dt, taper, "sweep")
    trace = Trace(x, dt, "kip", name="force", provenance=Provenance("eft make-sweep"))
    return SweepResult(trace, amplitude, f_max, tapered, taper)


@dataclass(frozen=True)
class CommandRates(Result):
    """How fast a force command changes, against the fastest a band-limited command can.

    A command band-limited to f_b with peak |u| = M cannot change faster than 2 pi f_b M
    (Bernstein's inequality): a sample-to-sample rate beyond that is a step or jump the
    servo-system cannot follow (its delay is 5 ms, Eq. 4.6) and that excites the lightly
    damped servovalve mode (Section 5.1.2), wherever it lies in the command.  Earthquake
    commands and the 0-10 Hz sweeps stay near half of it (El Centro 1940: 0.47); a 3 kip
    step in one 2-ms sample reaches four times it.
    """

    peak: float = quantity("kip", "", "peak |u| of the command")
    max_rate: float = quantity("kip/s", "", "largest |u_k+1 - u_k| / dt")
    rate_time: float = quantity("s", "", "time of the sample that ends the largest change")
    rate_limit: float = quantity(
        "kip/s", "Bernstein's inequality", "2 pi f_b peak: the fastest a band-limited command moves"
    )
    jumps: int = quantity("samples", "", "sample-to-sample changes faster than rate_limit")
    band: float = quantity("Hz", COMPENSATION_BAND.source, "compensation band f_b")

    def jump_warning(self, source: str) -> str:
        """One line about the command's jumps (empty when there are none)."""
        if self.jumps == 0:
            return ""
        return (
            f"{source}: the command jumps at {self.rate_time:.6g} s ({self.max_rate:.4g} kip/s, "
            f"{self.jumps} sample(s) faster than the {self.rate_limit:.4g} kip/s a command within "
            f"0-{self.band:g} Hz can reach): a step the servo-system cannot follow"
        )


@dataclass(frozen=True)
class CommandContent(CommandRates):
    """How fast a force command changes (:class:`CommandRates`) and how much of it lies above
    the compensation band."""

    energy_above_band: float = quantity(
        "-", "", "share of the command's energy (sum |U(f)|^2) above the band"
    )

    def band_warning(self, source: str) -> str:
        """One line when more than :data:`~eftcli.limits.MAX_ENERGY_ABOVE_BAND` lies above the band."""
        if self.energy_above_band <= MAX_ENERGY_ABOVE_BAND.value:
            return ""
        return (
            f"{source}: {100 * self.energy_above_band:.3g}% of the command's energy lies above "
            f"{self.band:g} Hz, beyond the band the compensation is designed for "
            f"(limit {100 * MAX_ENERGY_ABOVE_BAND.value:g}%, {COMPENSATION_BAND.source})"
        )


def command_rates(trace: Trace, band: float = COMPENSATION_BAND.value) -> CommandRates:
    """Rate of change of a force command (kip) against ``band`` (Hz); see :class:`CommandRates`."""
    if not (math.isfinite(band) and band > 0):
        raise OptionError(f"compensation band must be positive, got {band!r} Hz")
    u = np.asarray(trace.samples, dtype=float)
    peak = float(np.max(np.abs(u))) if u.size else 0.0
    rates = np.abs(np.diff(u)) / trace.dt
    limit = 2.0 * math.pi * band * peak
    k = int(np.argmax(rates)) if rates.size else 0
    # a tolerance of a part in 10^9 of the limit keeps rounding from calling a sine a jump
    jumps = int(np.count_nonzero(rates > limit * (1 + 1e-9)))
    return CommandRates(
        peak=peak,
        max_rate=float(rates[k]) if rates.size else 0.0,
        rate_time=float((k + 1) * trace.dt),
        rate_limit=limit,
        jumps=jumps,
        band=float(band),
    )


def command_content(trace: Trace, band: float = COMPENSATION_BAND.value) -> CommandContent:
    """Rate of change and content above ``band`` (Hz) of a force command (kip); see :class:`CommandContent`."""
    rates = command_rates(trace, band)
    f, amp = fourier_amplitude(trace.samples, trace.dt)
    energy = amp**2
    total = float(np.sum(energy))
    share = float(np.sum(energy[f > band]) / total) if total > 0 else 0.0
    return CommandContent(**rates.__dict__, energy_above_band=share)


def fft_length(n: int) -> int:
    """The smallest length >= ``n`` with no prime factor above 5, where an FFT is fast.

    A record or simulation of N + 1 samples often has a prime length, whose FFT costs tens of
    times that of a smooth one; zero-padding to this length samples the same spectrum (the
    transform of the finite signal) slightly more finely.
    """
    best = 1
    while best < n:
        best *= 2
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35
            while m < n:
                m *= 2
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best


@dataclass(frozen=True)
class CommandFile(Result):
    """A command file (Appendix 5) as the campaign file records it (``commands/<name>``:
    the file imported by :func:`eftcli.store_import.import_files`, which writes these keys
    and the ``command`` table)."""

    npts: int = quantity("", "Appendix 5", "points N")
    dt: float = quantity("s", "Appendix 5", "time step")
    duration: float = quantity("s", "", "(N - 1) dt")
    peak_force: float = quantity("kip", "Eq. 1.2", "the sample of largest |P_eff| (signed)")
    peak_time: float = quantity("s", "", "time of peak_force")
    rms_force: float = quantity("kip", "", "RMS of the command")
    command_note: str = quantity("", "Appendix 5", "the note of line 1")
    trace: Trace | None = detail("the command, kip (from the recorded command table)")

    @classmethod
    def _details(cls, tables: Any) -> dict[str, Any]:
        t = tables.get("command")
        if not t or "force" not in t or "time" not in t or len(t["time"]) < 2:
            return {}
        time = np.asarray(t["time"], dtype=float)
        force = np.asarray(t["force"], dtype=float)
        prov = Provenance("campaign file", None, "recorded command")
        return {
            "trace": Trace(force, float(time[1] - time[0]), "kip", "force", prov, float(time[0]))
        }


def fourier_amplitude(
    samples: np.ndarray, dt: float, *, smooth_length: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Fourier amplitude |FFT| * dt (units*s) against frequency (Hz) (Appendix 3).

    Parameters
    ----------
    samples : ndarray
        The signal, in its units.
    dt : float
        Time step, s.
    smooth_length : bool
        Zero-pad to :func:`fft_length`: the same spectrum (the transform of the finite
        record) sampled slightly more finely than at 1/(n dt), at the speed of a smooth
        length (a prime length such as a simulation's N + 1 samples costs tens of times
        more).  The rehearsal and test summaries use it; a record's spectrum keeps the
        1/(n dt) bins.
    """
    m = fft_length(samples.size) if smooth_length else samples.size
    spec = np.abs(np.fft.rfft(samples, m)) * dt
    return np.fft.rfftfreq(m, dt), spec


__all__ = [
    "CommandContent",
    "CommandFile",
    "CommandRates",
    "CommandResult",
    "SweepResult",
    "command_content",
    "command_rates",
    "format_command",
    "fft_length",
    "fourier_amplitude",
    "make_command",
    "make_sweep",
    "mass_warnings",
    "read_command",
    "resample",
    "write_command",
    "cosine_taper",
    "sha256_file",
]
