"""Writers of simulation results: HDF5 (one dataset per channel, units as attributes) and CSV.

Outputs are written through :mod:`eftcli.fileio` (temporary file renamed into place), so a
failure never leaves a half-written file.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .core import SimulationResult


def _columns(result: SimulationResult) -> tuple[list[str], list[np.ndarray], list[str]]:
    run = result.run
    names = ["time", *run.channels]
    cols = [run.times(), *run.channels.values()]
    units = ["s", *(run.units.get(n, "") for n in run.channels)]
    return names, cols, units


def _write_group(group, result: SimulationResult, summary: Mapping[str, Any] | None) -> None:
    names, cols, units = _columns(result)
    for name, col, unit in zip(names, cols, units, strict=True):
        ds = group.create_dataset(name, data=np.asarray(col, dtype=float))
        ds.attrs["units"] = unit
    group.attrs["settings"] = json.dumps(result.settings.to_dict())
    group.attrs["dsp"] = json.dumps(result.dsp.to_dict())
    group.attrs["plant"] = json.dumps(result.plant.to_dict())
    group.attrs["saturated"] = int(result.saturated)
    group.attrs["dt"] = float(result.run.dt)
    group.attrs["dt_units"] = "s"
    if result.convergence is not None:
        group.attrs["convergence"] = json.dumps(result.convergence.to_dict())
    if summary is not None:
        group.attrs["summary"] = json.dumps(dict(summary))


def write_hdf5(
    path: str | os.PathLike[str],
    results: Sequence[tuple[str, SimulationResult, Mapping[str, Any] | None]],
    *,
    attrs: Mapping[str, Any] | None = None,
    overwrite: bool = False,
) -> Path:
    """Write one or more simulated runs to an HDF5 file.

    A single run is written at the root (datasets ``time``, ``command``, ``force``, ...);
    several runs each to a group named by its label.  Each dataset has a ``units``
    attribute; settings, DSP constants and the summary are JSON attributes.

    Parameters
    ----------
    path : path-like
    results : sequence of (label, SimulationResult, summary dict or None)
    attrs : mapping, optional
        Extra root attributes (e.g. the command file, system file and their SHA-256).
    overwrite : bool
        Replace an existing file (``--force``).
    """
    import h5py

    from ..fileio import atomic_path

    with atomic_path(path, overwrite) as tmp:
        with h5py.File(tmp, "w") as fh:
            for key, value in (attrs or {}).items():
                fh.attrs[key] = value if isinstance(value, str | int | float) else json.dumps(value)
            if len(results) == 1:
                _write_group(fh, results[0][1], results[0][2])
            else:
                for label, result, summary in results:
                    _write_group(fh.create_group(label), result, summary)
    return Path(path)


def write_csv(
    path: str | os.PathLike[str], result: SimulationResult, overwrite: bool = False
) -> Path:
    """Write one run as CSV: a ``# units:`` comment line, a header, then one row per sample."""
    from ..fileio import write_text

    names, cols, units = _columns(result)
    data = np.column_stack(cols)
    lines = [
        "# units: " + ", ".join(f"{n} {u}" for n, u in zip(names, units, strict=True)),
        ",".join(names),
    ]
    lines += [",".join(f"{v:.9g}" for v in row) for row in data]
    return write_text(path, "\n".join(lines) + "\n", overwrite)
