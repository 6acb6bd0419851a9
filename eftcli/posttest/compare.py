"""EFT test against shake-table test of the same structure (Chapter 8).

Both records are read with a channel mapping (:mod:`eftcli.posttest.recorded`), whose
expressions form the relative responses of Eqs. 8.2-8.7, e.g. for the shake table
``displacement = "(D_N + 2*D_M + D_S)/4 - D_T"`` (Eq. 8.2), ``acceleration = "A_M - A_T"``
(Eq. 8.3), ``damper_force = "-(L_W - L_E)"`` (Eq. 8.4), and for the EFT test
``displacement = "(2*D_a + D_U + D_D)/4"`` (Eq. 8.5), ``acceleration = "(A_N + A_S)/2"``
(Eq. 8.6), ``damper_force = "L_W - L_E"`` (Eq. 8.7) and the actuator's ``force``.

Base shear (Section 8.1), the spring force k x of Eq. (3.38):

* shake table: the total inertial force less the damper force, ``-m (x'' + x_g'') - F_D``,
  with the absolute acceleration ``absolute_acceleration`` (A_M) or the relative one plus
  the table's ``table_acceleration``;
* EFT: the measured actuator force (which stands for ``-m x_g''``) plus the relative inertial
  force, less the damper force: ``F - m x'' - F_D``;
* from column strains, when the roles ``strain_<column>_top`` and ``strain_<column>_bottom``
  (the average strain at the four flange tips of a gauged section) are mapped: the moment
  of Eq. (8.1) at each section, the column's shear (M_top + M_bottom) / gauge distance,
  summed over the columns.

The two records are aligned by cross-correlating their relative displacements (the lag is
reported) and compared on the shake table's samples where both exist: peaks, their
times, the difference of the peaks and the RMS difference of each response.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..results import Result, quantity
from .recorded import ChannelMap, read_mapped

#: Modulus of elasticity of steel, ksi (Section 8.1).
STEEL_MODULUS = 29000.0

_STRAIN = re.compile(r"^strain_(?P<col>[A-Za-z0-9]+)_(?P<end>top|bottom)$")


def moment_eq_8_1(
    strain: np.ndarray, modulus: float, section_modulus: float, yield_strain: float
) -> np.ndarray:
    """Moment at a gauged column section from its average flange-tip strain, kip*in (Eq. 8.1).

    ``E S eps`` while ``|eps| <= eps_y``; beyond, the elastic-perfectly plastic section's
    ``E S eps [1 - (1 - eps_y/eps)^2 (1 + eps_y/(2 eps))]``.
    """
    eps = np.asarray(strain, dtype=float)
    m = modulus * section_modulus * eps
    big = np.abs(eps) > yield_strain
    if np.any(big):
        r = yield_strain / np.abs(eps[big])
        m[big] = m[big] * (1.0 - (1.0 - r) ** 2 * (1.0 + 0.5 * r))
    return m


@dataclass(frozen=True)
class PeakRow(Result):
    """One quantity in both tests."""

    name: str = quantity("", "", "quantity")
    unit: str = quantity("", "", "unit")
    peak_table: float = quantity("", "Chapter 8", "peak |shake-table test|")
    time_table: float = quantity("s", "", "when")
    peak_eft: float = quantity("", "Chapter 8", "peak |EFT test|")
    time_eft: float = quantity("s", "", "when (shake-table time)")
    difference_percent: float = quantity("%", "", "(EFT - table) / table")
    rms_difference: float = quantity("", "", "RMS of EFT - table")


@dataclass(frozen=True)
class ComparisonSeries:
    """Aligned histories for the figure (not in the JSON)."""

    time: np.ndarray
    table: Mapping[str, np.ndarray]
    eft: Mapping[str, np.ndarray]


@dataclass(frozen=True)
class Comparison(Result):
    """``eft compare``: the EFT test against the shake-table test."""

    eft_test: str = quantity("", "", "EFT record")
    table_test: str = quantity("", "", "shake-table record")
    lag: float = quantity("s", "", "EFT time at the shake-table record's zero")
    correlation: float = quantity("-", "", "of the aligned relative displacements")
    duration: float = quantity("s", "", "length compared")
    mass: float = quantity(
        "kip*s^2/in", "Section 8.1", "structural mass used for the inertial forces"
    )
    peaks: tuple[PeakRow, ...] = quantity("", "Chapter 8", "peak-difference table", default=())
    base_shear_methods: dict[str, str] = quantity(
        "", "Section 8.1", "how each base shear was formed", default_factory=dict
    )
    series: ComparisonSeries | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready result (the histories left out)."""
        d = Result.to_dict(replace(self, series=None))
        d.pop("series", None)
        return d


_UNITS = {
    "displacement": "in",
    "velocity": "in/s",
    "acceleration": "in/s^2",
    "force": "kip",
    "damper_force": "kip",
    "base_shear": "kip",
    "base_shear_strain": "kip",
}


def _offsets(ch: dict[str, np.ndarray], dt: float, quiet: float) -> dict[str, np.ndarray]:
    n = int(round(quiet / dt))
    if n < 1:
        return ch
    return {k: v - float(np.mean(v[:n])) for k, v in ch.items()}


def _strain_shear(ch: Mapping[str, np.ndarray], strain: Mapping[str, float]) -> np.ndarray | None:
    cols: dict[str, dict[str, np.ndarray]] = {}
    for role, x in ch.items():
        m = _STRAIN.match(role)
        if m:
            cols.setdefault(m.group("col"), {})[m.group("end")] = x
    if not cols:
        return None
    from ..errors import OptionError

    total = None
    for col, ends in cols.items():
        if set(ends) != {"top", "bottom"}:
            raise OptionError(f"column {col!r}: map both strain_{col}_top and strain_{col}_bottom")
        args = (strain["modulus"], strain["section_modulus"], strain["yield_strain"])
        shear = (moment_eq_8_1(ends["top"], *args) + moment_eq_8_1(ends["bottom"], *args)) / strain[
            "gauge_distance"
        ]
        total = shear if total is None else total + shear
    return total


def _base_shear(ch: dict[str, np.ndarray], mass: float, kind: str) -> tuple[np.ndarray | None, str]:
    fd = ch.get("damper_force")
    damper = 0.0 if fd is None else fd
    tail = " - F_D" if fd is not None else " (no damper force)"
    if kind == "eft":
        if "force" in ch and "acceleration" in ch:
            return ch["force"] - mass * ch["acceleration"] - damper, "F - m x''" + tail
        return None, "not formed: needs force and acceleration"
    if "absolute_acceleration" in ch:
        return -mass * ch["absolute_acceleration"] - damper, "-m (x'' + x_g'')" + tail
    if "acceleration" in ch and "table_acceleration" in ch:
        a = ch["acceleration"] + ch["table_acceleration"]
        return -mass * a - damper, "-m (x'' + x_g'') from relative + table acceleration" + tail
    return None, "not formed: needs absolute_acceleration, or acceleration and table_acceleration"


def compare_tests(
    eft_path: str | os.PathLike[str],
    table_path: str | os.PathLike[str],
    cfg,
    *,
    eft_channels: ChannelMap | None = None,
    table_channels: ChannelMap | None = None,
    mass: float | None = None,
    time: str = "time",
    quiet: float = 0.0,
    strain: Mapping[str, float] | None = None,
) -> Comparison:
    """Compare an EFT test with the shake-table test of the same structure (Chapter 8).

    Parameters
    ----------
    eft_path, table_path : path-like
        The two records (CSV or HDF5).
    cfg : SystemConfig or None
        For the mass (``structure.mass``) and volts conversions.
    eft_channels, table_channels : ChannelMap, optional
        Role mappings (see the module for the roles).
    mass : float, optional
        Structural mass, kip*s^2/in (overrides the system file).
    time : str
        Time column of both files, s.
    quiet : float
        Seconds at the start of each record whose means are removed (offsets); 0: none.
    strain : mapping, optional
        ``modulus`` (ksi), ``section_modulus`` (in^3), ``yield_strain`` (-),
        ``gauge_distance`` (in) for the strain-based base shear (Eq. 8.1).
    """
    from ..errors import OptionError

    m = mass if mass is not None else cfg.require("structure.mass", "eft compare")
    raw_e, ch_e, _ = read_mapped(
        eft_path, eft_channels or ChannelMap(), cfg, require=("displacement",), time=time
    )
    raw_t, ch_t, _ = read_mapped(
        table_path, table_channels or ChannelMap(), cfg, require=("displacement",), time=time
    )
    ch_e = _offsets(ch_e, raw_e.dt, quiet)
    ch_t = _offsets(ch_t, raw_t.dt, quiet)
    methods = {}
    for name, ch, kind in (("eft", ch_e, "eft"), ("table", ch_t, "table")):
        v, how = _base_shear(ch, m, kind)
        methods[name] = how
        if v is not None:
            ch["base_shear"] = v
        if strain is not None:
            vs = _strain_shear(ch, strain)
            if vs is not None:
                ch["base_shear_strain"] = vs
                methods[f"{name}_strain"] = (
                    "sum over the columns of (M_top + M_bottom)/gauge distance, Eq. 8.1"
                )
    # align: EFT time = table time + lag (cross-correlation of the relative displacements)
    te, tt = raw_e.times(), raw_t.times()
    xe = np.interp(tt, te, ch_e["displacement"], left=0.0, right=0.0)
    xt = ch_t["displacement"]
    n = tt.size
    size = 1 << int(math.ceil(math.log2(2 * n)))
    cc = np.fft.irfft(
        np.fft.rfft(xe - xe.mean(), size) * np.conj(np.fft.rfft(xt - xt.mean(), size)), size
    )
    lags = np.concatenate([np.arange(0, n), np.arange(-n + 1, 0)])
    vals = np.concatenate([cc[:n], cc[size - n + 1 :]])
    k = int(np.argmax(vals))
    lag = float(lags[k] * raw_t.dt)
    t_on_e = tt + lag
    inside = (t_on_e >= te[0]) & (t_on_e <= te[-1])
    if np.count_nonzero(inside) < 10:
        raise OptionError(f"{eft_path} and {table_path} do not overlap after alignment")
    t = tt[inside]
    table = {k_: v[inside] for k_, v in ch_t.items()}
    eft = {k_: np.interp(t_on_e[inside], te, v) for k_, v in ch_e.items()}
    den = math.sqrt(float(np.sum(table["displacement"] ** 2) * np.sum(eft["displacement"] ** 2)))
    rho = float(np.sum(table["displacement"] * eft["displacement"])) / den if den > 0 else 0.0
    rows = []
    for name in (
        "displacement",
        "velocity",
        "acceleration",
        "damper_force",
        "base_shear",
        "base_shear_strain",
    ):
        if name in table and name in eft:
            a, b = table[name], eft[name]
            ka, kb = int(np.argmax(np.abs(a))), int(np.argmax(np.abs(b)))
            pa, pb = float(abs(a[ka])), float(abs(b[kb]))
            rows.append(
                PeakRow(
                    name=name,
                    unit=_UNITS.get(name, ""),
                    peak_table=pa,
                    time_table=float(t[ka]),
                    peak_eft=pb,
                    time_eft=float(t[kb]),
                    difference_percent=100.0 * (pb - pa) / pa if pa > 0 else math.nan,
                    rms_difference=float(np.sqrt(np.mean((b - a) ** 2))),
                )
            )
    return Comparison(
        eft_test=str(eft_path),
        table_test=str(table_path),
        lag=lag,
        correlation=rho,
        duration=float(t[-1] - t[0]),
        mass=m,
        peaks=tuple(rows),
        base_shear_methods=methods,
        series=ComparisonSeries(t, table, eft),
    )


__all__ = [
    "Comparison",
    "ComparisonSeries",
    "PeakRow",
    "STEEL_MODULUS",
    "compare_tests",
    "moment_eq_8_1",
]
