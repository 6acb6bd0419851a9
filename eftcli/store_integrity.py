"""Integrity of the campaign file: the bounded scan, ``eft store check`` and ``eft store repair``.

A campaign file whose checksum fails (:mod:`eftcli.store`) is never parsed in the
process that reads it: the HDF5 library can loop for ever on damaged bytes.  It is
scanned instead in a child process with a time limit (:func:`eftcli.bounded.bounded_stream`):
the child walks the step groups and reads each version, reporting each as it goes, so a
version on which the library hangs or crashes costs only itself - the scan starts again
past it (at most :data:`MAX_STALLS` times).  Each version is then

* ``ok`` - it reads, and its ``content_sha256`` matches what it holds;
* ``no checksum`` - it reads, and was written before versions carried one;
* ``altered`` - it reads, but its content no longer matches its ``content_sha256``;
* ``unreadable`` - the library fails, hangs or crashes on it.

The first two are *good*: :func:`repair_campaign` copies them (with their step, number,
time, command line and provenance) to a new, sealed file.  A file of the first format is
never parsed in-process either: :func:`upgrade_legacy` rebuilds it, from what the scan
read, as the bytes of a sealed file, and the reader parses those.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import DamagedFileError, FormatError, OptionError

#: How many times a scan restarts past a version the HDF5 library hangs or crashes on.
MAX_STALLS = 3
#: Time limit, s, of the quick scan that names the last good version in the error about a
#: damaged file (plus the per-megabyte allowance of :func:`eftcli.bounded.read_timeout`);
#: ``eft store check`` and ``repair`` allow the full :data:`eftcli.bounded.READ_TIMEOUT_S`.
QUICK_SCAN_S = 3.0
GOOD_STATES = ("ok", "no checksum")


@dataclass(frozen=True)
class VersionCheck:
    """The state of one version of a campaign file (see the module docstring).

    Attributes
    ----------
    step : str
        Step name.
    version : int
        Version number.
    created_utc : str
        When it was recorded (empty when unreadable).
    state : str
        ``"ok"``, ``"no checksum"``, ``"altered"`` or ``"unreadable"``.
    detail : str
        Why it is unreadable (empty otherwise).
    sequence : int
        Order of recording across all steps (0 when unknown: first format, unreadable).
    """

    step: str
    version: int
    created_utc: str
    state: str
    detail: str = ""
    sequence: int = 0

    @property
    def good(self) -> bool:
        """True for a version :func:`repair_campaign` copies."""
        return self.state in GOOD_STATES

    @property
    def name(self) -> str:
        """``"<step>/vNNN"``."""
        return f"{self.step}/v{self.version:03d}"

    def to_dict(self) -> dict[str, Any]:
        return {
            "step": self.step,
            "version": self.version,
            "created_utc": self.created_utc,
            "state": self.state,
            "detail": self.detail,
        }


@dataclass(frozen=True)
class CampaignCheck:
    """What ``eft store check`` found.

    Attributes
    ----------
    path : str
        The campaign file.
    checksum : str
        ``"ok"``, ``"none (first format)"`` or why the file's checksum fails.
    versions : tuple of VersionCheck
        Every version the scan reached, by step and number.
    complete : bool
        True when the scan read the whole file (else ``problem`` says where it stopped).
    problem : str
        Why the scan stopped early or failed; empty when complete.
    """

    path: str
    checksum: str
    versions: tuple[VersionCheck, ...]
    complete: bool
    problem: str = ""

    @property
    def ok(self) -> bool:
        """True when the checksum holds (or the file predates it), the scan is complete
        and every version is good."""
        return (
            self.checksum in ("ok", "none (first format)")
            and self.complete
            and all(v.good for v in self.versions)
        )

    @property
    def good(self) -> tuple[VersionCheck, ...]:
        """The versions :func:`repair_campaign` copies."""
        return tuple(v for v in self.versions if v.good)

    @property
    def last_good(self) -> VersionCheck | None:
        """The most recently recorded good version (``None`` when there is none)."""
        good = self.good
        return max(good, key=_recorded) if good else None

    def to_dict(self) -> dict[str, Any]:
        last = self.last_good
        return {
            "path": self.path,
            "ok": self.ok,
            "checksum": self.checksum,
            "complete": self.complete,
            "problem": self.problem,
            "last_good_version": None if last is None else last.name,
            "versions": [v.to_dict() for v in self.versions],
        }


def _recorded(v: VersionCheck) -> tuple[str, int, str, int]:
    """Sort key: the order of recording (time to the second, then the sequence number)."""
    return (v.created_utc, v.sequence, v.step, v.version)


# -- the scan (runs in the child process) ------------------------------------------------
def _scan(emit: Any, data: bytes, skip: frozenset[str], full: bool) -> None:
    from .store import FORMAT, _h5_from_bytes

    emit(("start", "/"))
    with _h5_from_bytes(data) as f:
        if f.attrs.get("format") != FORMAT:
            emit(("foreign",))
            return
        emit(
            (
                "root",
                {k: str(f.attrs[k]) for k in ("created_utc", "tool_version") if k in f.attrs},
            )
        )
        if "steps" in f:
            _walk(emit, f["steps"], skip, full, is_step=False)


def _walk(emit: Any, group: Any, skip: frozenset[str], full: bool, is_step: bool) -> None:
    import h5py

    from .store import _VERSION_RE, _digest_group, _read_version

    for name in sorted(group):
        path = f"{group.name}/{name}"
        if path in skip or (is_step and _VERSION_RE.match(name)):
            continue
        emit(("start", path))
        obj = group[name]
        if not isinstance(obj, h5py.Group):
            continue
        step_here = bool(obj.attrs.get("eft_step", False))
        if step_here:
            step = path.removeprefix("/steps/")
            emit(("step", step, str(obj.attrs.get("current", ""))))
            for vname in sorted(k for k in obj if _VERSION_RE.match(k)):
                vpath = f"{path}/{vname}"
                if vpath in skip:
                    continue
                emit(("start", vpath))
                try:
                    v = _read_version(obj, vname, step, True)
                    recorded = obj[vname].attrs.get("content_sha256")
                    if recorded is None:
                        state = "no checksum"
                    else:
                        same = _digest_group(obj[vname]) == str(recorded)
                        state = "ok" if same else "altered"
                    seq = int(obj[vname].attrs.get("sequence", 0))
                    emit(
                        ("version", step, vname, v.created_utc, state, "", seq, v if full else None)
                    )
                except Exception as exc:
                    why = f"{type(exc).__name__}: {str(exc).strip()[:100]}"
                    emit(("version", step, vname, "", "unreadable", why, 0, None))
        _walk(emit, obj, skip, full, is_step=step_here)


# -- the parent's side ---------------------------------------------------------------------
@dataclass
class _Scan:
    versions: dict[tuple[str, str], VersionCheck]
    data: dict[tuple[str, str], Any]
    currents: dict[str, str]
    root: dict[str, str]
    complete: bool
    problem: str
    foreign: bool = False


def scan(
    path: Path, data: bytes, *, full: bool = False, stalls: int = MAX_STALLS, quick: bool = False
) -> _Scan:
    """Scan the bytes of a campaign file in a child process (see the module docstring).

    Parameters
    ----------
    path : Path
        The file (for messages).
    data : bytes
        Its bytes (the child parses these, not the path).
    full : bool
        Also return each readable version's values and tables (for the repair).
    stalls : int
        How many times to restart past a version the library hangs or crashes on.
    quick : bool
        Allow :data:`QUICK_SCAN_S` instead of the full time limit (for an error message).
    """
    from .bounded import READ_TIMEOUT_S, bounded_stream, read_timeout

    timeout = read_timeout(len(data)) - (READ_TIMEOUT_S - QUICK_SCAN_S if quick else 0.0)

    found = _Scan({}, {}, {}, {}, complete=False, problem="")
    skip: set[str] = set()
    for _ in range(stalls + 1):
        items, failure = bounded_stream(
            _scan, data, frozenset(skip), full, timeout=timeout, what=str(path)
        )
        last = None
        for item in items:
            kind = item[0]
            if kind == "start":
                last = item[1]
            elif kind == "foreign":
                found.foreign = True
            elif kind == "root":
                found.root = item[1]
            elif kind == "step":
                found.currents[item[1]] = item[2]
            elif kind == "version":
                _, step, vname, created, state, detail, seq, version = item
                found.versions[(step, vname)] = VersionCheck(
                    step, int(vname[1:]), created, state, detail, seq
                )
                if version is not None:
                    found.data[(step, vname)] = version
        if failure is None:
            found.complete, found.problem = True, ""
            break
        found.problem = failure.removeprefix(f"{path}: ")
        if last is None or last == "/":
            break  # the file's root itself does not read: nothing past it can
        skip.add(last)
        step_vname = last.removeprefix("/steps/").rsplit("/", 1)
        if len(step_vname) == 2 and step_vname[1][1:].isdigit() and step_vname[1][0] == "v":
            key = (step_vname[0], step_vname[1])
            found.versions[key] = VersionCheck(
                key[0], int(key[1][1:]), "", "unreadable", found.problem
            )
    return found


def _checked(found: _Scan) -> tuple[VersionCheck, ...]:
    return tuple(found.versions[k] for k in sorted(found.versions))


def _summary(path: Path, found: _Scan) -> str:
    checks = _checked(found)
    good = [v for v in checks if v.good]
    of = f"{len(checks)} versions" if found.complete else f"{len(checks)} versions read before "
    of += "" if found.complete else "the scan stopped; eft store check reads them all"
    if not checks:
        return "no version could be read"
    if not good:
        return "no version is readable" if found.complete else f"no good version among {of}"
    last = max(good, key=_recorded)
    return f"last good version {last.name} ({len(good)} of {of} good)"


def damaged_error(path: Path, data: bytes, why: str) -> DamagedFileError:
    """The error of a campaign file whose checksum fails, naming its last good version."""
    found = scan(path, data, stalls=0, quick=True)
    return DamagedFileError(
        f"damaged campaign file {path}: {_summary(path, found)}; {why}; "
        "eft store repair copies the good versions to a new file"
    )


def check_campaign(store: str | os.PathLike[str]) -> CampaignCheck:
    """Verify a campaign file: its checksum, and that every version reads and matches its
    own ``content_sha256`` (``eft store check``).

    Raises
    ------
    InputFileError, FormatError
        When the file is missing or not a campaign file at all.
    """
    from .fileio import check_input
    from .store import _integrity, _read_bytes

    p = check_input(store)
    data = _read_bytes(p)
    state, why = _integrity(data)
    if state == "foreign":
        raise FormatError(f"{p}: not an HDF5 campaign file")
    found = scan(p, data)
    if found.foreign:
        raise FormatError(f"{p}: not an eftcli campaign file (no format='eftcli-campaign')")
    checksum = {"sealed": "ok", "legacy": "none (first format)"}.get(state, f"fails: {why}")
    return CampaignCheck(str(p), checksum, _checked(found), found.complete, found.problem)


@dataclass(frozen=True)
class RepairResult:
    """What ``eft store repair`` wrote.

    Attributes
    ----------
    path : str
        The new campaign file.
    copied : tuple of VersionCheck
        The versions copied (every good one).
    left : tuple of VersionCheck
        The versions left behind (altered or unreadable).
    complete : bool
        False when the scan of the damaged file stopped early (versions past the point
        where it stopped could not be reached).
    """

    path: str
    copied: tuple[VersionCheck, ...]
    left: tuple[VersionCheck, ...]
    complete: bool


def _write_good(f: Any, found: _Scan, good: list[VersionCheck]) -> None:
    """Write the ``good`` versions of a scan, with their provenance, into the new campaign
    file ``f`` (h5py, with the checksum block): each keeps its step, number, status, note,
    time, command line, tool version, values, units, inputs, outputs and tables; each step's
    current version is the one that was current, or its highest good version."""
    from .store import FORMAT, FORMAT_VERSION, _write_version, utc_now

    f.attrs["format"] = FORMAT
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["created_utc"] = found.root.get("created_utc", utc_now())
    f.attrs["tool_version"] = found.root.get("tool_version", "")
    for c in sorted(good, key=_recorded):  # in the order they were recorded
        v = found.data[(c.step, f"v{c.version:03d}")]
        attrs = {
            "status": v.status,
            "note": v.note,
            "created_utc": v.created_utc,
            "command_line": v.command_line,
            "tool_version": v.tool_version,
            "workdir": v.workdir,
            **({"sequence": c.sequence} if c.sequence else {}),
        }
        _write_version(
            f, c.step, c.version, attrs, v.result, v.units, v.inputs, v.outputs, v.tables, False
        )
    for step in sorted({c.step for c in good}):
        numbers = [c.version for c in good if c.step == step]
        was = found.currents.get(step, "")
        current = was if was in {f"v{n:03d}" for n in numbers} else f"v{max(numbers):03d}"
        f["steps/" + step].attrs["current"] = current


def upgrade_legacy(path: Path, data: bytes) -> bytes:
    """The bytes of a sealed campaign file holding everything of a file of the first format
    (no checksum), read by the bounded scan: the caller parses these, never the old bytes.

    Raises
    ------
    FormatError
        When it is an HDF5 file but not a campaign file.
    DamagedFileError
        When a part of it does not read (the message names the last good version).
    """
    import io

    import h5py

    from .store import USERBLOCK, seal_bytes

    found = scan(path, data, full=True, stalls=0)
    if found.foreign:
        raise FormatError(f"{path}: not an eftcli campaign file (no format='eftcli-campaign')")
    checks = _checked(found)
    bad = [v for v in checks if not v.good]
    if not found.complete or bad:
        why = (bad[0].detail or bad[0].state) if bad else found.problem
        raise DamagedFileError(
            f"damaged campaign file {path}: {_summary(path, found)}; {why}; "
            "eft store repair copies the good versions to a new file"
        )
    buf = io.BytesIO()
    with h5py.File(buf, "w", userblock_size=USERBLOCK, track_order=True) as f:
        _write_good(f, found, list(checks))
    return seal_bytes(buf.getvalue())


def repair_campaign(
    store: str | os.PathLike[str], out: str | os.PathLike[str], overwrite: bool = False
) -> RepairResult:
    """Copy every good version of a (damaged) campaign file to a new campaign file.

    Each version keeps its step, number, status, note, time, command line, tool version,
    values, units, inputs, outputs and tables; each step's current version is the one
    that was current, or its highest good version when that one is lost.

    Raises
    ------
    OptionError
        When ``out`` is the campaign file itself.
    OutputExistsError
        When ``out`` exists and ``overwrite`` is false.
    FormatError
        When ``store`` is not a campaign file, or has no good version.
    """
    import h5py

    from .fileio import atomic_path, check_input, check_output
    from .store import USERBLOCK, _read_bytes, _seal, utc_now

    p = check_input(store)
    dest = check_output(out, overwrite)
    if dest.exists() and os.path.samefile(p, dest):
        raise OptionError(f"{out}: the repaired copy must be a new file, not {store} itself")
    data = _read_bytes(p)
    found = scan(p, data, full=True)
    if found.foreign:
        raise FormatError(f"{p}: not an eftcli campaign file (no format='eftcli-campaign')")
    checks = _checked(found)
    good = [v for v in checks if v.good]
    if not good:
        raise FormatError(f"{p}: no version is readable; nothing to copy")
    with atomic_path(dest, overwrite) as tmp:
        with h5py.File(tmp, "w", userblock_size=USERBLOCK, track_order=True) as f:
            _write_good(f, found, good)
            f.attrs["repaired_from"] = str(p)
            f.attrs["repaired_utc"] = utc_now()
        _seal(tmp)
    return RepairResult(
        str(dest), tuple(good), tuple(v for v in checks if not v.good), found.complete
    )


__all__ = [
    "CampaignCheck",
    "RepairResult",
    "VersionCheck",
    "check_campaign",
    "repair_campaign",
    "upgrade_legacy",
]
