"""Small synthetic records written in each format's documented layout (for the reader tests).

Each writer takes the samples in the file's own units and returns the file's text; the
tests then check that the reader gives back the header's dt, npts, units and peak.
"""

from __future__ import annotations

import math

import numpy as np


def signal(n: int = 250, dt: float = 0.01, peak: float = 123.4, seed: int = 3) -> np.ndarray:
    """A decaying random wave with a known peak |value| (``peak``)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    x = rng.standard_normal(n) * np.exp(-t / (n * dt / 3))
    return x * (peak / np.max(np.abs(x)))


def fortran_e(v: float, width: int, digits: int) -> str:
    """Fortran ``Ew.d``: ``-.1234E+03`` (mantissa below 1, no leading zero)."""
    if v == 0:
        mant, exp = 0.0, 0
    else:
        exp = math.floor(math.log10(abs(v))) + 1
        mant = abs(v) / 10**exp
        if round(mant, digits) >= 1.0:
            mant, exp = mant / 10, exp + 1
    s = f"{'-' if v < 0 else ''}.{round(mant * 10**digits):0{digits}d}E{exp:+03d}"
    return s.rjust(width)


def fixed(values, per_line: int, fmt) -> list[str]:
    """Lines of ``per_line`` values, each formatted by ``fmt`` (no separators added)."""
    return [
        "".join(fmt(v) for v in values[i : i + per_line]) for i in range(0, len(values), per_line)
    ]


def knet(counts: np.ndarray, freq: int = 100, direction: str = "N-S") -> str:
    """K-NET ASCII: 17 labelled header lines, then integer counts 8 to a line."""
    num, den = 3920, 6182761
    acc = (counts - counts.mean()) * num / den
    head = [
        ("Origin Time", "2011/03/11 14:46:00"),
        ("Lat.", "38.103"),
        ("Long.", "142.860"),
        ("Depth. (km)", "24"),
        ("Mag.", "9.0"),
        ("Station Code", "MYG004"),
        ("Station Lat.", "38.7294"),
        ("Station Long.", "141.0218"),
        ("Station Height(m)", "230"),
        ("Record Time", "2011/03/11 14:47:06"),
        ("Sampling Freq(Hz)", f"{freq}Hz"),
        ("Duration Time(s)", f"{len(counts) / freq:g}"),
        ("Dir.", direction),
        ("Scale Factor", f"{num}(gal)/{den}"),
        ("Max. Acc. (gal)", f"{np.max(np.abs(acc)):.3f}"),
        ("Last Correction", "2011/03/11 14:46:51"),
        ("Memo.", ""),
    ]
    lines = [f"{k:<18}{v}" for k, v in head]
    lines += fixed(counts.astype(int), 8, lambda c: f"{c:9d}")
    return "\n".join(lines) + "\n"


def cosmos_channel(
    values: np.ndarray, dt: float, chan: int, direction: str, unit: str = "cm/sec2"
) -> list[str]:
    """One COSMOS v1.20 channel: 13 text lines, 100 integers, 100 reals, comments, data."""
    text = [
        "Corrected accelerogram   (Format v01.20 with 13 text lines) Src: synthetic.v2".ljust(80),
        "Synthetic Earthquake  Jan 1, 2000 00:00:00.0 UTC",
        "Hypocenter: 34.000  -118.000 H= 10km Mw=6.0",
        "Origin: 01/01/2000, 00:00:00.0 UTC",
        "Statn No: 05- 24389  Code:CE-24389  CGS  Test Station",
        "Coords: 34.037  -118.178   Site geology: alluvium",
        "Recorder: test  s/n: 0 ( 3 Chns of  3 at Sta) Sensor: test",
        f"Chan  {chan}:  {direction}  (Rcrd Chan {chan}) Location: free field",
        f"Raw record length =  {len(values) * dt:.3f} sec, Uncor max = 0.0, at 0.0 sec.",
        "Processed: synthetic",
        "Record filtered below  0.10 Hz (periods over  10.0 secs), and above 25.0 Hz",
        "Max = 0",
        "Values used when parameter or data value is unknown/unspecified:   -999, -999.0",
    ]
    ints = np.full(100, -999)
    ints[0], ints[1], ints[2] = 2, 1, 4  # processing stage, acceleration, cm/s/s
    reals = np.full(100, -999.0)
    reals[61] = dt * 1000.0  # real 62: sampling interval, ms
    reals[62] = len(values) * dt  # real 63: series length, s
    k = int(np.argmax(np.abs(values)))
    reals[63], reals[64] = values[k], k * dt  # real 64, 65: peak and its time
    out = text
    out.append(" 100 Integer-header values follow on  10 lines, Format= (10I8)")
    out += fixed(ints, 10, lambda v: f"{v:8d}")
    out.append(" 100 Real-header values follow on  17 lines, Format= (6F13.6)")
    out += fixed(reals, 6, lambda v: f"{v:13.6f}")
    out.append('   2 Comment line(s) follow, each starting with a "|":')
    out += ["| synthetic record for the reader tests", "| values touch in 10 columns"]
    out.append(
        f"   {len(values)} acceleration pts, approx {len(values) * dt:4.0f} secs, units={unit} (04), Format=(8F10.5)"
    )
    out += fixed(values, 8, lambda v: f"{v:10.5f}")
    out.append(f"End-of-data for Chan  {chan} acceleration")
    return out


def dmg_component(acc: np.ndarray, dt: float, chan: int, direction: str) -> list[str]:
    """One CSMIP/DMG V2 component: text header, then acceleration, velocity, displacement."""
    vel = np.cumsum(acc) * dt
    dis = np.cumsum(vel) * dt
    k = int(np.argmax(np.abs(acc)))
    out = [
        "CORRECTED ACCELEROGRAM DATA            SYNTHETIC                                 ",
        "SYNTHETIC EARTHQUAKE   JAN 1, 2000 00:00 UTC",
        "CSMIP Station No. 24389  TEST STATION",
        f"Chan  {chan}:  {direction}",
        f"Peak acceleration = {acc[k]:10.3f} cm/sec/sec at {k * dt:6.2f} sec",
        f"   {len(acc)} POINTS OF INSTRUMENT- AND BASELINE-CORRECTED ACCEL DATA",
        "  (integer and real headers of the component would follow here)",
    ]
    for name, unit, x in (
        ("accel", "cm/sec2", acc),
        ("veloc", "cm/sec", vel),
        ("displ", "cm", dis),
    ):
        out.append(
            f"{len(x):7d} points of {name} data equally spaced at  {dt:.3f} sec, in {unit}. (8f10.6)"
        )
        out += fixed(x, 8, lambda v: f"{v:10.6f}")
    out.append(f"/&  ---------- End of data for channel  {chan} ----------")
    return out


def smc(values: np.ndarray, rate: float, horizontal: int = 90) -> str:
    """USGS SMC: 11 text lines, 48 integers (8I10), 50 reals (5E15.7), comments, data (8E10.4)."""
    text = [
        "2 CORRECTED ACCELEROGRAM",
        "SYNTHETIC EARTHQUAKE 2000",
        "TST1 TEST STATION",
        "",
        "",
        "STATION   TEST STATION NAME",
        "",
        "USGS",
        "",
        "",
        "*",
    ]
    ints = np.full(48, -32768)
    ints[12], ints[13] = 90, horizontal  # vertical orientation 90 = horizontal; azimuth
    ints[15], ints[16] = 2, len(values)  # comment lines, points
    reals = np.full(50, 1.7e38)
    reals[1] = rate
    out = text + fixed(ints, 8, lambda v: f"{v:10d}") + fixed(reals, 5, lambda v: f"{v:15.7E}")
    out += ["| synthetic", "| record"]
    out += fixed(values, 8, lambda v: fortran_e(v, 10, 4))
    return "\n".join(out) + "\n"


def esm(values: np.ndarray, dt: float, quantity: str = "ACCELERATION", unit: str = "cm/s^2") -> str:
    """ESM ASCII: KEY: value header lines, then one value per line."""
    k = int(np.argmax(np.abs(values)))
    head = {
        "EVENT_NAME": "SYNTHETIC",
        "EVENT_ID": "EMSC-20000101_0000000",
        "NETWORK": "IT",
        "STATION_CODE": "TST",
        "STATION_NAME": "Test",
        "STREAM": "HNE",
        "DATA_TYPE": quantity,
        "PROCESSING": "manual (Paolucci et al., 2011)",
        "UNITS": unit,
        "NDATA": str(len(values)),
        "SAMPLING_INTERVAL_S": f"{dt:.6f}",
        "PGA_CM/S^2": f"{abs(values[k]):.6f}",
        "TIME_PGA_S": f"{k * dt:.6f}",
        "USER5": "",
    }
    lines = [f"{k}: {v}" for k, v in head.items()]
    lines += [f"{v:.6e}" for v in values]
    return "\n".join(lines) + "\n"


def geonet_component(acc_mm: np.ndarray, dt: float, component: str) -> list[str]:
    """One GeoNet V2A component: 16 text lines, 10 header rows, acc/vel/disp 10F8.x."""
    vel = np.cumsum(acc_mm) * dt
    dis = np.cumsum(vel) * dt
    text = [
        "Processed accelerogram",
        "Site TSTS   -41.0000    174.0000   Test site",
        "Test Site Name",
        "Instrument CUSP3C  Serial 1",
        "Accelerograph resolution 24 bits",
        "Synthetic earthquake 2000 January 1",
        "",
        "",
        "",
        "",
        "",
        "",
        f"Component {component}",
        "",
        "",
        "",
    ]
    rows = np.zeros((10, 10))
    rows[3, 3], rows[3, 4], rows[3, 5] = len(acc_mm), len(vel), len(dis)
    rows[6, 4], rows[6, 5] = dt, dt
    hdr = [" ".join(f"{v:g}".rjust(7) for v in r) for r in rows]
    out = text + hdr
    for x, f in ((acc_mm, "{:8.2f}"), (vel, "{:8.3f}"), (dis, "{:8.4f}")):
        out += fixed(x, 10, f.format)
    return out


AT2_VALUES = [0.001, -0.002, 0.0035, -0.004, 0.005, -0.006, 0.007]


def at2_body(values=AT2_VALUES, per_line: int = 5) -> str:
    return "\n".join(
        "".join(f"{v:15.7E}" for v in values[i : i + per_line])
        for i in range(0, len(values), per_line)
    )


def format_samples() -> dict[str, tuple[str, bytes]]:
    """One small file of each format: ``{format: (file name, bytes)}`` (the fuzz seeds)."""
    x = signal(60, peak=80.0)
    return {
        "at2": (
            "r.at2",
            (
                "PEER\nEV, ST, 180\nACCELERATION IN UNITS OF G\nNPTS=  7, DT= .0100 SEC\n"
                + at2_body()
                + "\n"
            ).encode(),
        ),
        "knet": ("r.NS", knet(np.round(signal(40, peak=20000))).encode()),
        "cosmos": ("r.V2", ("\n".join(cosmos_channel(x, 0.01, 1, "360 Deg")) + "\n").encode()),
        "dmg": ("r.v2", ("\n".join(dmg_component(x / 2, 0.01, 1, "90 Deg")) + "\n").encode()),
        "smc": ("r.smc", smc(x, 100.0).encode()),
        "esm": ("r.ASC", esm(x, 0.01).encode()),
        "geonet": ("r.V2A", ("\n".join(geonet_component(x * 10, 0.01, "N90E")) + "\n").encode()),
        "text": (
            "r.csv",
            (
                "time,acc\n" + "\n".join(f"{i * 0.01:.2f},{v:.5f}" for i, v in enumerate(x / 100))
            ).encode(),
        ),
    }
