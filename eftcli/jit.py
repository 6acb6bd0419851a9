"""numba for the project's compiled kernels: a start without scipy, and a cache keyed on
every source a kernel depends on.

Import ``njit`` from here (``from eftcli.jit import njit``) in a module of compiled kernels;
this module imports numba, so it is itself imported only by those modules (``eft --help``
never loads it).

**Start-up.**  On its first compilation or cache load, numba initialises its CPU target and,
with it, checks for a BLAS by importing ``scipy.linalg`` (0.3-0.5 s), which only its
``np.dot``/``np.linalg`` support needs; the project's kernels use neither.  Importing this
module first lets numba find no scipy for that one probe (:func:`_skip_blas_probe`); a
``scipy.linalg`` the process imports before or after is unaffected.

**Cache.**  numba caches a function's machine code beside its source (``cache=True``) and
reuses it while the function's own file is unchanged: the index of each cached function
stores the SHA-256 of that one file.  A kernel that calls compiled helpers of another module
(:mod:`eftcli.simulate.kernel` calls the spring and friction of :mod:`eftcli.sdof_kernel`), or
freezes a value of another module as a constant (a limit of :mod:`eftcli.limits`), would keep
running its old machine code after such a dependency changed: silently wrong results.
:func:`key_on_sources` closes that hole: it replaces the stamp numba compares for every
compiled function of a module by one SHA-256 over all the given source files.  A change in any
of them makes numba see the cached entries as stale and compile afresh (and cache the new
code under the new stamp), exactly as for a change of the kernel's own file; nothing else
changes, and concurrent processes see one consistent key.  ``tests/test_jit.py`` shows it in
fresh processes.
"""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Iterable, Mapping
from typing import Any


class _NoScipy:
    """An import finder under which scipy.linalg cannot be imported (numba's BLAS probe)."""

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> None:
        if name == "scipy.linalg" or name.startswith("scipy.linalg."):
            raise ImportError("scipy.linalg is not imported for numba's BLAS probe")
        return None


def _skip_blas_probe() -> None:
    """Import numba's array-math registry (where the BLAS probe runs) with scipy.linalg
    hidden, unless scipy.linalg or that registry is loaded already."""
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    finder = _NoScipy()
    sys.meta_path.insert(0, finder)
    try:
        import numba.np.arraymath  # noqa: F401
    except ImportError:  # pragma: no cover - numba then probes on its own, as usual
        pass
    finally:
        sys.meta_path.remove(finder)


_skip_blas_probe()

from numba import njit  # noqa: E402

__all__ = ["compiled_functions", "key_on_sources", "njit", "sources_stamp"]


def sources_stamp(paths: Iterable[str | os.PathLike[str]]) -> bytes:
    """SHA-256 over the contents of ``paths`` (each file's name and bytes, in order)."""
    h = hashlib.sha256()
    for p in paths:
        with open(p, "rb") as fh:
            data = fh.read()
        h.update(os.path.basename(os.fspath(p)).encode())
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.digest()


def compiled_functions(namespace: Mapping[str, Any]) -> list[Any]:
    """The numba dispatchers defined in the module whose globals are ``namespace``."""
    name = namespace["__name__"]
    return [
        v
        for v in namespace.values()
        if hasattr(v, "py_func") and getattr(v.py_func, "__module__", None) == name
    ]


def key_on_sources(namespace: Mapping[str, Any], paths: Iterable[str | os.PathLike[str]]) -> bytes:
    """Key the cache of every compiled function of a module on all of ``paths``.

    Parameters
    ----------
    namespace : mapping
        The module's ``globals()``, called at the end of the module, after its functions are
        defined and before any is called (numba loads a cached entry on the first call).
    paths : iterable of path-like
        Every source the compiled code depends on, the module's own file included (its stamp
        replaces numba's, which covered that file alone).

    Returns
    -------
    bytes
        The stamp now stored with (and compared against) each function's cache index.

    Notes
    -----
    numba keeps the stamp in ``dispatcher._cache._cache_file._source_stamp`` (0.59-0.68).
    Should a numba release move it, each function's cache is flushed instead: always
    compiled afresh (slower, never stale).
    """
    stamp = sources_stamp(paths)
    for fn in compiled_functions(namespace):
        cache = getattr(fn, "_cache", None)
        index = getattr(cache, "_cache_file", None)
        if index is not None and hasattr(index, "_source_stamp"):
            index._source_stamp = stamp
        elif cache is not None and hasattr(cache, "flush"):
            cache.flush()
    return stamp
