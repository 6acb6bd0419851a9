"""numba's cache keyed on every source of a kernel (eftcli.jit), in fresh processes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

from eftcli.jit import sources_stamp

HELPER = """
from eftcli.jit import njit

@njit(cache=True, no_cpython_wrapper=True)
def value(x):
    return x + {value}
"""

KERNEL = """
from eftcli.jit import key_on_sources, njit
from . import helper
from .helper import value

@njit(cache=True)
def kernel(x):
    return value(x) * 10.0

key_on_sources(globals(), (__file__, helper.__file__))
"""

RUN = """
import json
from toypkg.kernel import kernel
out = kernel(1.0)
print(json.dumps({"out": out, "hits": sum(kernel.stats.cache_hits.values()),
                  "misses": sum(kernel.stats.cache_misses.values())}))
"""


def _run(root: Path, cache: Path) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(root))
    res = subprocess.run(
        [sys.executable, "-c", RUN], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_a_changed_helper_in_another_file_recompiles_the_cached_kernel(tmp_path):
    pkg = tmp_path / "toypkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "helper.py").write_text(textwrap.dedent(HELPER.format(value=1.0)))
    (pkg / "kernel.py").write_text(textwrap.dedent(KERNEL))
    cache = tmp_path / "cache"
    first = _run(tmp_path, cache)
    assert first["out"] == 20.0 and first["misses"] == 1
    again = _run(tmp_path, cache)  # unchanged sources: the cached machine code is used
    assert again["out"] == 20.0 and again["hits"] == 1 and again["misses"] == 0
    # only the helper's file changes (the kernel's own file is untouched)
    (pkg / "helper.py").write_text(textwrap.dedent(HELPER.format(value=2.0)))
    changed = _run(tmp_path, cache)
    assert changed["out"] == 30.0, "stale machine code ran after the helper changed"
    assert changed["misses"] == 1


def test_the_simulator_kernels_are_keyed_on_their_helpers_and_limits():
    from eftcli import limits, sdof_kernel
    from eftcli.jit import compiled_functions
    from eftcli.simulate import kernel

    assert {Path(p).name for p in kernel.SOURCES} == {"kernel.py", "sdof_kernel.py", "limits.py"}
    stamp = sources_stamp(kernel.SOURCES)
    fns = compiled_functions(vars(kernel))
    names = {f.py_func.__name__ for f in fns}
    assert {"simulate_kernel", "deriv", "spring_force", "dsp_step", "interp"} <= names
    for fn in fns:
        assert fn._cache._cache_file._source_stamp == stamp, fn
    # the stamp covers each file: a different helper source gives another key
    assert sources_stamp([kernel.__file__, limits.__file__]) != stamp
    assert sdof_kernel.__file__ in kernel.SOURCES


def test_kernels_start_without_scipy_linalg_which_stays_importable():
    """numba's BLAS probe is skipped (the kernels use no BLAS): a rehearsal in a fresh
    process imports no scipy.linalg, and scipy.linalg imports normally afterwards."""
    code = (
        "import sys\n"
        "from eftcli.simulate.warmup import warm_up_simulator\n"
        "warm_up_simulator()\n"
        "print('scipy.linalg' in sys.modules)\n"
        "import scipy.linalg\n"
        "print(float(scipy.linalg.det([[2.0, 0.0], [0.0, 3.0]])))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.split() == ["False", "6.0"]
