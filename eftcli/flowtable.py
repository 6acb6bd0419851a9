"""The servovalve's no-load flow curve Q(x_v): a piecewise-linear table of flow against
spool opening (Section 4.2.5, Tables 4.2 and A3.1), with its inverse.

The table is read from a CSV file with at least the columns ``spool`` (fraction of
full opening, -1 to 1) and ``flow`` (in^3/s); ``eft identify flow`` writes more
columns (``extrapolated``, ``samples`` and one per run), which are kept as read.

A curve must be strictly increasing in both columns: otherwise the inverse used by
the nonlinear compensation (Section 5.5.2) would be ambiguous.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from .data import Provenance
from .errors import FormatError, OptionError, quoted
from .fileio import csv_rows, read_text, refuse_non_finite, sha256_file
from .limits import MAX_FLOW_TABLE_POINTS, MIN_FLOW_STEP, MIN_SPOOL_SPACING, max_magnitude

#: Control points of the thesis's flow tables: -1.0, -0.9, ..., 1.0 (21 points).
CONTROL_POINTS = np.round(np.linspace(-1.0, 1.0, 21), 10)

# Table 4.2 (in^3/s): flow at x_v = 0.1 ... 1.0 for positive and negative openings.
_T42_POS = [102.2, 187.2, 260.4, 321.1, 369.8, 411.2, 441.0, 468.3, 495.7, 523.0]
_T42_NEG = [-101.0, -188.2, -260.9, -324.2, -377.1, -419.9, -452.3, -480.2, -508.2, -536.2]
# Table 8.2 "Average" column (in^3/s), x_v = -1.0 ... 1.0.
_T82_AVG = [
    -515.9,
    -496.2,
    -476.4,
    -452.6,
    -419.0,
    -373.9,
    -321.2,
    -258.1,
    -186.6,
    -100.5,
    0.0,
    101.6,
    185.4,
    257.5,
    317.3,
    366.9,
    408.3,
    441.6,
    464.4,
    481.5,
    498.7,
]


@dataclass(frozen=True)
class FlowCurve:
    """A piecewise-linear no-load flow curve.

    Attributes
    ----------
    spool : numpy.ndarray
        Spool openings of the control points (fraction, strictly increasing, -1 to 1).
    flow : numpy.ndarray
        No-load flow at each control point, in^3/s.
    extrapolated : numpy.ndarray of bool
        True where the point was extrapolated rather than measured.
    provenance : Provenance
        Source file and SHA-256 (or the thesis table it came from).
    """

    spool: np.ndarray
    flow: np.ndarray
    extrapolated: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    provenance: Provenance = field(default_factory=lambda: Provenance("memory"))
    allow_flat: bool = False

    def __post_init__(self) -> None:
        s = np.array(self.spool, dtype=float)
        q = np.array(self.flow, dtype=float)
        e = (
            np.array(self.extrapolated, dtype=bool)
            if np.size(self.extrapolated)
            else np.zeros(s.size, bool)
        )
        src = self.provenance.source
        if s.ndim != 1 or s.shape != q.shape or e.shape != s.shape:
            raise FormatError(f"{src}: spool, flow and extrapolated columns must have equal length")
        if s.size < 3:
            raise FormatError(f"{src}: a flow curve needs at least 3 points, got {s.size}")
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(q))):
            raise FormatError(f"{src}: flow curve values must be finite")
        if not np.all(np.diff(s) > 0):
            k = int(np.argmin(np.diff(s) > 0))
            raise FormatError(
                f"{src}: spool must be strictly increasing (point {k + 2}: {s[k + 1]:g} after {s[k]:g})"
            )
        if not (math.isclose(s[0], -1.0, abs_tol=1e-9) and math.isclose(s[-1], 1.0, abs_tol=1e-9)):
            raise FormatError(f"{src}: spool must run from -1 to 1, got {s[0]:g} to {s[-1]:g}")
        close = np.flatnonzero(np.diff(s) < MIN_SPOOL_SPACING.value * (1 - 1e-9))
        if close.size:
            k = int(close[0])
            raise FormatError(
                f"{src}: spool points {s[k]:g} and {s[k + 1]:g} are closer than "
                f"{MIN_SPOOL_SPACING.value:g} ({MIN_SPOOL_SPACING.rule})"
            )
        dq = np.diff(q)
        bad = (
            (dq < 0) | ((dq > 0) & (dq < MIN_FLOW_STEP.value))
            if self.allow_flat
            else (dq < MIN_FLOW_STEP.value)
        )
        if np.any(bad):
            k = int(np.argmax(bad))
            raise FormatError(
                f"{src}: flow is not strictly increasing between spool {s[k]:g} and {s[k + 1]:g} "
                f"({q[k]:g} -> {q[k + 1]:g} in^3/s; steps of at least {MIN_FLOW_STEP.value:g} "
                "in^3/s); its inverse would be ambiguous"
            )
        for name, arr in (("spool", s), ("flow", q), ("extrapolated", e)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def npts(self) -> int:
        """Number of control points."""
        return int(self.spool.size)

    def flow_at(self, spool: np.ndarray | float) -> np.ndarray:
        """No-load flow Q(x_v), in^3/s, by linear interpolation (x_v clipped to [-1, 1])."""
        return np.interp(np.clip(spool, -1.0, 1.0), self.spool, self.flow)

    def spool_for(self, flow: np.ndarray | float, beyond: str = "clamp") -> np.ndarray:
        """Inverse of the curve: the spool opening that passes ``flow`` (in^3/s).

        Parameters
        ----------
        flow : float or array
            Required no-load flow, in^3/s.
        beyond : {"clamp", "extrapolate"}
            Beyond the table, either hold the end opening (+-1) or extend the end
            segments linearly.  (The thesis's DSP ``lookup()`` returned 0 there,
            silently dropping the compensation; neither mode does that.)
        """
        q = np.asarray(flow, dtype=float)
        x = np.interp(q, self.flow, self.spool)
        if beyond == "clamp":
            return x
        if beyond != "extrapolate":
            raise OptionError(f"beyond must be 'clamp' or 'extrapolate', got {beyond!r}")
        lo = (q - self.flow[0]) * (self.spool[1] - self.spool[0]) / (
            self.flow[1] - self.flow[0]
        ) + self.spool[0]
        hi = (q - self.flow[-1]) * (self.spool[-1] - self.spool[-2]) / (
            self.flow[-1] - self.flow[-2]
        ) + self.spool[-1]
        return np.where(q < self.flow[0], lo, np.where(q > self.flow[-1], hi, x))

    def initial_gain(self) -> float:
        """Slope at the origin, in^3/s per unit opening (mean of the two segments around 0)."""
        i = int(np.argmin(np.abs(self.spool)))
        if i == 0 or i == self.npts - 1:
            raise FormatError(f"{self.provenance.source}: no interior control point at spool 0")
        left = (self.flow[i] - self.flow[i - 1]) / (self.spool[i] - self.spool[i - 1])
        right = (self.flow[i + 1] - self.flow[i]) / (self.spool[i + 1] - self.spool[i])
        return 0.5 * (left + right)

    def scaled(self, factor: float) -> FlowCurve:
        """The same curve with every flow multiplied by ``factor`` (over/under compensation, Fig. 5.21)."""
        if not (math.isfinite(factor) and factor > 0):
            raise OptionError(f"flow scale factor must be positive, got {factor!r}")
        return FlowCurve(
            self.spool,
            self.flow * factor,
            self.extrapolated,
            self.provenance.with_step(f"flow scaled by {factor:g}"),
            self.allow_flat,
        )

    @classmethod
    def linear(cls, flow_gain: float, npts: int = 21) -> FlowCurve:
        """The linear curve Q = K_v x_v (Eq. 3.45), ``flow_gain`` in in^3/s."""
        s = np.linspace(-1.0, 1.0, npts)
        return cls(s, flow_gain * s, provenance=Provenance(f"linear K_v = {flow_gain:g} in^3/s"))

    @classmethod
    def thesis_table_4_2(cls) -> FlowCurve:
        """The flow curve of Table 4.2 (points beyond 0.8 extrapolated in the thesis)."""
        q = np.array([*reversed(_T42_NEG), 0.0, *_T42_POS])
        ext = np.abs(CONTROL_POINTS) > 0.8 + 1e-9
        return cls(CONTROL_POINTS.copy(), q, ext, Provenance("thesis Table 4.2"))

    @classmethod
    def thesis_table_8_2(cls) -> FlowCurve:
        """The average flow curve of Table 8.2 (one-story frame, Chapter 8)."""
        ext = np.abs(CONTROL_POINTS) > 0.8 + 1e-9
        return cls(CONTROL_POINTS.copy(), np.array(_T82_AVG), ext, Provenance("thesis Table 8.2"))


def _parse_bool(text: str, where: str) -> bool:
    t = text.strip().lower()
    if t in ("true", "1", "yes"):
        return True
    if t in ("false", "0", "no", ""):
        return False
    raise FormatError(f"{where}: extrapolated must be true or false, got {quoted(text)}")


def read_flow_table(path: str | os.PathLike[str], allow_flat: bool = False) -> FlowCurve:
    """Read a flow-table CSV (columns ``spool``, ``flow`` [in^3/s], optional ``extrapolated``).

    A UTF-8 byte-order mark and LF, CRLF or CR line ends are accepted; ``#`` lines are
    comments.  Messages give the file's own line numbers.

    Raises
    ------
    FormatError
        Naming the file and line, for a missing column, a non-numeric or non-finite
        value, a flow beyond +-1e6 in^3/s, more than
        :data:`~eftcli.limits.MAX_FLOW_TABLE_POINTS` points, spool not running -1 to 1 in
        increasing order, or a flow that is not strictly increasing (unless ``allow_flat``).
    """
    rows = []
    for n, cells in csv_rows(read_text(path), path):
        rows.append((n, cells))
        if len(rows) > MAX_FLOW_TABLE_POINTS.value + 1:
            raise FormatError(
                f"{path}: more than {MAX_FLOW_TABLE_POINTS.value:g} points; {MAX_FLOW_TABLE_POINTS.rule}"
            )
    if not rows:
        raise FormatError(f"{path}: empty flow table")
    first, cells = rows[0]
    header = [h.strip().lower() for h in cells]
    for col in ("spool", "flow"):
        if col not in header:
            raise FormatError(
                f"{path}: line {first}: missing column {col!r} (have {quoted(', '.join(header))})"
            )
    i_s, i_q = header.index("spool"), header.index("flow")
    i_e = header.index("extrapolated") if "extrapolated" in header else None
    limit = max_magnitude("in^3/s")
    spool, flow, ext = [], [], []
    for n, row in rows[1:]:
        where = f"{path}: line {n}"
        try:
            s, q = float(row[i_s]), float(row[i_q])
        except (ValueError, IndexError):
            raise FormatError(
                f"{where}: spool and flow must be numbers, got {quoted(','.join(row))}"
            ) from None
        if not (math.isfinite(s) and math.isfinite(q)):
            raise FormatError(
                f"{where}: spool and flow must be finite, got {quoted(','.join(row))}"
            )
        if abs(q) > limit:
            raise FormatError(
                f"{where}: flow {q:g} in^3/s is beyond the physical range +-{limit:g} in^3/s"
            )
        spool.append(s)
        flow.append(q)
        ext.append(_parse_bool(row[i_e], where) if i_e is not None and i_e < len(row) else False)
    return FlowCurve(
        np.array(spool),
        np.array(flow),
        np.array(ext, dtype=bool),
        Provenance(str(path), sha256_file(path)),
        allow_flat,
    )


def check_curve_columns(spool: np.ndarray, flow: np.ndarray, what: str) -> None:
    """The last line of defence of a flow-table writer: spool and flow finite and in range.

    Raises
    ------
    NonFiniteValueError
        For a NaN or infinite spool or flow (the file would not read back).
    """
    refuse_non_finite(spool, f"{what}: spool column")
    refuse_non_finite(flow, f"{what}: flow column")
