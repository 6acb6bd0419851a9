"""Bounded reading of binary files that eftcli did not write (or that may be damaged).

The HDF5 library can loop for ever, or crash the process, on a damaged file: one byte
inserted into a campaign file was enough for a plain attribute read never to return.
Python cannot interrupt a call into the C library, so such a read runs in a forked child
process with a time limit: the child returns plain data (numpy arrays, strings) through a
pipe, and the parent raises :class:`~eftcli.errors.FormatError` naming the file when the
child does not finish in time, dies, or fails.  The parent never parses the file itself.

Fork copies the parent (libraries already imported), so a bounded read costs a few
milliseconds.  Where ``os.fork`` does not exist (Windows) the reader runs in-process,
unbounded.  The child writes nothing to the terminal (its standard output and error go to
``/dev/null``).
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import time
from collections.abc import Callable
from typing import Any, TypeVar

from .errors import EftError, FormatError

T = TypeVar("T")

#: Time limit of a bounded read: this many seconds, plus :data:`READ_SECONDS_PER_MB` per
#: megabyte of the file (a healthy file of a few MB reads in well under a second).
READ_TIMEOUT_S = 5.0
READ_SECONDS_PER_MB = 0.5


def read_timeout(nbytes: int) -> float:
    """Time limit, s, of a bounded read of a file of ``nbytes`` bytes."""
    return READ_TIMEOUT_S + READ_SECONDS_PER_MB * nbytes / 1e6


def _send(fd: int, obj: Any) -> None:
    """Write one length-prefixed pickle to the pipe ``fd``."""
    try:
        data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as exc:
        data = pickle.dumps(("error", FormatError(f"unreadable result ({type(exc).__name__})")))
    view = memoryview(len(data).to_bytes(8, "little") + data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _run_child(fn: Callable[..., Any], args: tuple[Any, ...], fd: int, stream: bool) -> None:
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    try:
        if stream:
            fn(lambda item: _send(fd, ("item", item)), *args)
            _send(fd, ("ok", None))
        else:
            _send(fd, ("ok", fn(*args)))
    except BaseException as exc:  # everything goes back to the parent, which decides
        _send(fd, ("error", exc))


def _frames(buf: bytearray) -> list[Any]:
    """Complete messages at the start of ``buf`` (removed from it)."""
    out = []
    while len(buf) >= 8:
        n = int.from_bytes(buf[:8], "little")
        if len(buf) < 8 + n:
            break
        out.append(pickle.loads(bytes(buf[8 : 8 + n])))
        del buf[: 8 + n]
    return out


def _run_bounded(
    fn: Callable[..., Any], args: tuple[Any, ...], timeout: float, what: str, stream: bool
) -> tuple[list[Any], tuple[str, Any] | None, str | None]:
    """Run ``fn`` in a child: ``(items, final message or None, failure text or None)``."""
    rfd, wfd = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child (coverage cannot follow os._exit)
        try:
            os.close(rfd)
            _run_child(fn, args, wfd, stream)
        finally:
            os._exit(0)
    os.close(wfd)
    buf = bytearray()
    items: list[Any] = []
    final: tuple[str, Any] | None = None
    eof = False
    try:
        deadline = time.monotonic() + timeout
        while final is None:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            ready, _, _ = select.select([rfd], [], [], remaining)
            if not ready:
                continue
            chunk = os.read(rfd, 1 << 20)
            if not chunk:
                eof = True
                break
            buf.extend(chunk)
            try:
                frames = _frames(buf)
            except Exception:
                return items, None, f"{what}: the reader of this file returned garbage"
            for kind, value in frames:
                if kind == "item":
                    items.append(value)
                else:
                    final = (kind, value)
    finally:
        os.close(rfd)
        if final is None and not eof:
            os.kill(pid, signal.SIGKILL)
        _, status = os.waitpid(pid, 0)
    if final is not None:
        return items, final, None
    if not eof:
        return (
            items,
            None,
            (
                f"{what}: not read within {timeout:.3g} s (the file is damaged, or not what it "
                "claims to be); the reader was stopped"
            ),
        )
    how = (
        f"killed by signal {os.WTERMSIG(status)}"
        if os.WIFSIGNALED(status)
        else f"exit status {os.WEXITSTATUS(status)}"
    )
    return items, None, f"{what}: the reader of this file crashed ({how}): a damaged file?"


def _as_error(what: str, exc: BaseException) -> EftError:
    if isinstance(exc, EftError):
        return exc
    text = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else ""
    return FormatError(f"{what}: unreadable ({type(exc).__name__}: {text or 'no message'})")


def bounded_call(fn: Callable[..., T], *args: Any, timeout: float, what: str) -> T:
    """Return ``fn(*args)`` computed in a child process that may take at most ``timeout`` s.

    Parameters
    ----------
    fn : callable
        A function returning picklable plain data.  An :class:`~eftcli.errors.EftError`
        it raises is raised here as it is.
    timeout : float
        Time limit, s.
    what : str
        The file (or thing) read, named at the start of every message.

    Raises
    ------
    FormatError
        When the child does not finish within ``timeout`` (it is killed), dies without an
        answer (e.g. the library crashed), or raises anything but an ``EftError`` (e.g. the
        HDF5 library's ``OSError`` on a damaged file).
    """
    if not hasattr(os, "fork"):  # pragma: no cover - Windows: in-process, unbounded
        return fn(*args)
    _, final, failure = _run_bounded(fn, args, timeout, what, stream=False)
    if final is None:
        raise FormatError(failure)
    kind, value = final
    if kind == "ok":
        return value
    raise _as_error(what, value)


def bounded_stream(
    fn: Callable[..., None], *args: Any, timeout: float, what: str
) -> tuple[list[Any], str | None]:
    """Run ``fn(emit, *args)`` in a child process; collect what it emits until it ends.

    Unlike :func:`bounded_call`, what the child emitted before it hung or died is kept:
    a scan of a damaged file reports every part it could read.

    Returns
    -------
    items : list
        Everything passed to ``emit``, in order.
    failure : str or None
        ``None`` when ``fn`` returned; else why it did not (time limit, crash, or the
        message of the exception it raised).
    """
    if not hasattr(os, "fork"):  # pragma: no cover - Windows: in-process, unbounded
        items: list[Any] = []
        try:
            fn(items.append, *args)
        except Exception as exc:
            return items, str(_as_error(what, exc))
        return items, None
    items, final, failure = _run_bounded(fn, args, timeout, what, stream=True)
    if final is not None and final[0] == "error":
        return items, str(_as_error(what, final[1]))
    return items, failure


__all__ = [
    "READ_SECONDS_PER_MB",
    "READ_TIMEOUT_S",
    "bounded_call",
    "bounded_stream",
    "read_timeout",
]
