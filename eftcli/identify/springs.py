"""The spring of the free-vibration fit (Section 4.4, Chapter 8): from the system file, the
static loading test's result and command-line values.

The cart of Section 4.4 has precompressed springs (``k`` up to the precompression,
``k_2`` beyond), the frame of Chapter 8 bilinear hysteretic columns (``k`` up to the
yield displacement, ``k_2`` after); a free vibration that goes beyond the breakpoint
must be fitted with that model, or the damping and friction come out wrong.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ..errors import FormatError, OptionError


def spring_model(
    cfg: Any = None,
    *,
    static: Mapping[str, float | None] | None = None,
    stiffness: float | None = None,
    stiffness_2: float | None = None,
    precompression: float | None = None,
    yield_displacement: float | None = None,
) -> Any:
    """The spring of the free-vibration fit: a system file's model with explicit overrides.

    Parameters
    ----------
    cfg : SystemConfig, optional
        System file; its ``[structure]`` stiffness, stiffness_2 and precompression
        (Section 4.4) or yield_displacement (Chapter 8) are the defaults.
    static : mapping, optional
        The spring identified from the static loading test (:func:`read_stiffness_result`:
        ``stiffness``, ``stiffness_2``, ``precompression``), taking precedence over the
        system file: its stiffness unless ``stiffness`` is given, and its second stiffness
        and precompression unless a breakpoint (``precompression`` or
        ``yield_displacement``) is given (a given ``stiffness_2`` beside its precompression
        still takes precedence).
    stiffness : float, optional
        Initial stiffness k, kip/in (e.g. the one just identified from the static test).
    stiffness_2 : float, optional
        Stiffness beyond the breakpoint, kip/in.
    precompression : float, optional
        Spring precompression, in: the precompressed cart spring of Section 4.4.
    yield_displacement : float, optional
        Yield displacement, in: the bilinear hysteretic frame of Chapter 8.

    Returns
    -------
    eftcli.response.SpringModel

    Raises
    ------
    OptionError
        For a non-positive value, both breakpoints, a breakpoint without a second
        stiffness or a second stiffness without a breakpoint, or no stiffness at all.
    """
    from ..response import SpringModel

    if static is not None:
        stiffness = static["stiffness"] if stiffness is None else stiffness
        if precompression is None and yield_displacement is None:
            precompression = static["precompression"]
            if stiffness_2 is None:
                stiffness_2 = static["stiffness_2"]
    given = {
        "--stiffness": stiffness,
        "--stiffness-2": stiffness_2,
        "--precompression": precompression,
        "--yield-displacement": yield_displacement,
    }
    for opt, value in given.items():
        if value is not None and not (value > 0 and math.isfinite(value)):
            unit = "kip/in" if "stiffness" in opt else "in"
            raise OptionError(f"{opt} {value!r}: must be positive ({unit})")
    if precompression is not None and yield_displacement is not None:
        raise OptionError(
            "--precompression and --yield-displacement: give one (precompressed cart spring, "
            "Section 4.4, or hysteretic frame, Chapter 8)"
        )

    def from_cfg(key: str) -> float | None:
        return None if cfg is None else cfg.optional(f"structure.{key}")

    k = stiffness if stiffness is not None else from_cfg("stiffness")
    if k is None:
        raise OptionError(
            "--stiffness: give the stiffness (kip/in) or a --config with [structure] stiffness"
        )
    if precompression is not None:
        kind, bp = "precompressed", precompression
    elif yield_displacement is not None:
        kind, bp = "hysteretic", yield_displacement
    else:
        kind = "linear" if cfg is None else cfg.spring
        key = "precompression" if kind == "precompressed" else "yield_displacement"
        bp = None if kind == "linear" else from_cfg(key)
    if kind == "linear":
        if stiffness_2 is not None:
            raise OptionError(
                "--stiffness-2 needs the breakpoint: --precompression (in) or "
                "--yield-displacement (in)"
            )
        return SpringModel("linear", float(k), float(k), math.inf)
    k2 = stiffness_2 if stiffness_2 is not None else from_cfg("stiffness_2")
    if k2 is None:
        raise OptionError(f"--stiffness-2: the {kind} spring needs the second stiffness (kip/in)")
    return SpringModel(kind, float(k), float(k2), float(bp))


def read_stiffness_result(path: Any) -> dict[str, float | None]:
    """The spring identified by ``eft identify stiffness`` from its JSON output.

    Returns ``{"stiffness": k, "stiffness_2": k_2, "precompression": d}`` (kip/in, kip/in,
    in; the last two ``None`` for a linear fit), for :func:`spring_model`.

    Raises
    ------
    FormatError
        Naming the file, for invalid JSON or a missing or non-positive ``stiffness``.
    """

    from ..config import UNIT_RANGES
    from ..errors import quoted
    from ..fileio import read_json

    data = read_json(path)
    if not isinstance(data, dict):
        raise FormatError(f"{path}: expected the JSON object written by eft identify stiffness")
    out: dict[str, float | None] = {}
    for key, unit in (("stiffness", "kip/in"), ("stiffness_2", "kip/in"), ("precompression", "in")):
        value = data.get(key)
        if value is None and key == "stiffness":
            raise FormatError(
                f"{path}: no 'stiffness' (kip/in); is it an identify stiffness result?"
            )
        if value is None:
            out[key] = None
            continue
        low, high = UNIT_RANGES[unit]
        try:
            v = (
                float(value)
                if isinstance(value, int | float) and not isinstance(value, bool)
                else None
            )
        except OverflowError:
            v = None
        if v is None or not (math.isfinite(v) and low <= v <= high):
            raise FormatError(
                f"{path}: {key!r} must be a positive number from {low:g} to {high:g} {unit}, "
                f"got {quoted(value, 40)}"
            )
        out[key] = v
    if (out["stiffness_2"] is None) != (out["precompression"] is None):
        raise FormatError(f"{path}: 'stiffness_2' and 'precompression' go together")
    return out


__all__ = ["read_stiffness_result", "spring_model"]
