"""The one data model of eftcli: a uniformly sampled :class:`Trace` and a multi-channel :class:`Run`.

A ground-motion record, an effective-force command and each channel of a lab run
are all a :class:`Trace`: samples, time step and units, plus a
:class:`Provenance` saying where the samples came from.  Sample rate, number of
points, duration and the time vector are derived from ``dt`` and the samples,
never stored twice.  Samples are read-only arrays: operations return new traces
and never modify raw data in place.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import OptionError


@dataclass(frozen=True)
class Provenance:
    """Where a trace or run came from.

    Attributes
    ----------
    source : str
        File the data was read from, or a description such as ``"eft make-sweep"``.
    sha256 : str or None
        SHA-256 of the source file's bytes; ``None`` for data generated in memory.
    description : str
        Free text from the source (e.g. the record's header lines).
    history : tuple of str
        Processing steps applied since reading, oldest first.
    header : tuple of (str, str)
        Values the source's header states, as ``(name, text)`` pairs in the order read
        (for a ground-motion record: format, station, component, event, units, dt, npts,
        the peak the header states).  ``dict(prov.header)`` looks one up.
    """

    source: str
    sha256: str | None = None
    description: str = ""
    history: tuple[str, ...] = ()
    header: tuple[tuple[str, str], ...] = ()

    def with_step(self, step: str) -> Provenance:
        """Return a copy with ``step`` appended to the history."""
        return replace(self, history=(*self.history, step))


def _frozen(samples: np.ndarray | list[float]) -> np.ndarray:
    a = np.array(samples, dtype=float, copy=True)
    if a.ndim != 1:
        raise OptionError(f"samples must be one-dimensional, got shape {a.shape}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Trace:
    """A uniformly sampled signal.

    Attributes
    ----------
    samples : numpy.ndarray
        Sample values (read-only), in ``units``.
    dt : float
        Time step, s.
    units : str
        Units of the samples, e.g. ``"in/s^2"`` or ``"kip"``.
    name : str
        Channel name, e.g. ``"acceleration"`` or ``"force"``.
    provenance : Provenance
        Source and processing history.
    t0 : float
        Time of the first sample, s.
    """

    samples: np.ndarray
    dt: float
    units: str
    name: str = ""
    provenance: Provenance = field(default_factory=lambda: Provenance("memory"))
    t0: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "samples", _frozen(self.samples))
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise OptionError(f"time step must be positive and finite, got dt={self.dt!r} s")

    def __setstate__(self, state: dict) -> None:
        # unpickled (e.g. from a worker process): numpy restores arrays writable
        self.__dict__.update(state)
        self.samples.setflags(write=False)

    @property
    def npts(self) -> int:
        """Number of samples."""
        return int(self.samples.size)

    @property
    def rate(self) -> float:
        """Sample rate, Hz."""
        return 1.0 / self.dt

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, s (``(npts - 1) * dt``)."""
        return max(self.npts - 1, 0) * self.dt

    def times(self) -> np.ndarray:
        """Sample times, s: ``t0 + k * dt`` computed from the integer index (no drift)."""
        return self.t0 + np.arange(self.npts) * self.dt

    def peak(self) -> tuple[float, float]:
        """Return ``(value, time)`` of the sample with the largest magnitude (value keeps its sign)."""
        if self.npts == 0:
            raise OptionError(f"{self.name or 'trace'} has no samples")
        k = int(np.argmax(np.abs(self.samples)))
        return float(self.samples[k]), float(self.t0 + k * self.dt)

    def rms(self) -> float:
        """Root-mean-square of the samples, in ``units``."""
        return float(np.sqrt(np.mean(self.samples**2))) if self.npts else 0.0


@dataclass(frozen=True)
class Run:
    """A recorded (or simulated) lab run: several channels on one uniform time base.

    Attributes
    ----------
    channels : Mapping[str, numpy.ndarray]
        Channel samples by name (read-only arrays of equal length).
    dt : float
        Time step, s.
    units : Mapping[str, str]
        Units of each channel.
    provenance : Provenance
        Source file, its SHA-256 and processing history.
    t0 : float
        Time of the first sample, s.
    """

    channels: Mapping[str, np.ndarray]
    dt: float
    units: Mapping[str, str]
    provenance: Provenance = field(default_factory=lambda: Provenance("memory"))
    t0: float = 0.0

    def __post_init__(self) -> None:
        frozen = {k: _frozen(v) for k, v in self.channels.items()}
        self._set_channels(frozen)

    @classmethod
    def adopt(
        cls,
        channels: Mapping[str, np.ndarray],
        dt: float,
        units: Mapping[str, str],
        provenance: Provenance | None = None,
        t0: float = 0.0,
    ) -> Run:
        """A run over float64 arrays that the caller hands over: made read-only, not copied.

        For producers of large runs (the simulator's output rows): the caller keeps no
        writable reference to the arrays or to the buffer they view, so the samples stay as
        immutable as a copied run's while the memory is paid once.  Other inputs are copied
        as :class:`Run` does.
        """
        owned = {}
        for name, v in channels.items():
            if not (isinstance(v, np.ndarray) and v.dtype == np.float64 and v.ndim == 1):
                v = _frozen(v)
            v.setflags(write=False)
            owned[name] = v
        run = object.__new__(cls)
        object.__setattr__(run, "dt", dt)
        object.__setattr__(run, "provenance", provenance or Provenance("memory"))
        object.__setattr__(run, "t0", t0)
        object.__setattr__(run, "units", units)
        run._set_channels(owned)
        return run

    def __setstate__(self, state: dict) -> None:
        # unpickled (e.g. from a worker process): numpy restores arrays writable
        self.__dict__.update(state)
        for v in self.channels.values():
            v.setflags(write=False)

    def _set_channels(self, frozen: dict[str, np.ndarray]) -> None:
        lengths = {v.size for v in frozen.values()}
        if len(lengths) > 1:
            raise OptionError(f"channels of a run must have equal length, got {sorted(lengths)}")
        object.__setattr__(self, "channels", frozen)
        object.__setattr__(self, "units", dict(self.units))
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise OptionError(f"time step must be positive and finite, got dt={self.dt!r} s")

    @property
    def npts(self) -> int:
        """Number of samples per channel."""
        return next(iter(self.channels.values())).size if self.channels else 0

    @property
    def rate(self) -> float:
        """Sample rate, Hz."""
        return 1.0 / self.dt

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, s."""
        return max(self.npts - 1, 0) * self.dt

    def times(self) -> np.ndarray:
        """Sample times, s."""
        return self.t0 + np.arange(self.npts) * self.dt

    def trace(self, name: str) -> Trace:
        """Return one channel as a :class:`Trace`.

        Raises
        ------
        OptionError
            If the channel does not exist; the message lists the channels present.
        """
        if name not in self.channels:
            raise OptionError(
                f"{self.provenance.source}: no channel {name!r}; channels: {', '.join(self.channels)}"
            )
        return Trace(
            self.channels[name],
            self.dt,
            self.units.get(name, ""),
            name=name,
            provenance=self.provenance,
            t0=self.t0,
        )
