"""The data model: immutable traces and runs (also after pickling), Run.adopt."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from eftcli.data import Provenance, Run, Trace
from eftcli.errors import OptionError


def test_unpickled_trace_and_run_stay_read_only():
    """A Trace or Run sent to or from a worker process comes back immutable (numpy restores
    pickled arrays writable)."""
    tr = pickle.loads(pickle.dumps(Trace(np.arange(4.0), 0.1, "kip", name="force")))
    run = pickle.loads(pickle.dumps(Run({"a": np.arange(3.0)}, 0.1, {"a": "in"})))
    for a in (tr.samples, run.channels["a"]):
        with pytest.raises(ValueError):
            a[0] = 5.0
    assert tr.dt == 0.1 and tr.name == "force" and run.units == {"a": "in"}


def test_adopt_takes_float_arrays_without_copying_and_freezes_them():
    buf = np.arange(12.0).reshape(3, 4)
    run = Run.adopt({"a": buf[0], "b": buf[1]}, 0.5, {"a": "kip"}, Provenance("sim"))
    assert np.shares_memory(run.channels["a"], buf) and not run.channels["a"].flags.writeable
    assert run.npts == 4 and run.dt == 0.5 and run.provenance.source == "sim"
    # anything else is copied as Run does (a list, another dtype)
    ints = np.arange(4)
    other = Run.adopt({"a": [1.0, 2.0, 3.0, 4.0], "b": ints}, 0.5, {})
    assert other.channels["b"].dtype == np.float64 and not np.shares_memory(
        other.channels["b"], ints
    )
    with pytest.raises(OptionError, match="equal length"):
        Run.adopt({"a": buf[0], "b": buf[1, :3]}, 0.5, {})
    with pytest.raises(OptionError, match="time step"):
        Run.adopt({"a": buf[2]}, 0.0, {})
