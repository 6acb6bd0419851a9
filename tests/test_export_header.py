"""`eft_nonlinear.h` export (Appendix 6): golden file, validation, and the thesis C code compiled against it."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from eftcli.config import from_dict
from eftcli.design.compensation import lead_coefficients, lead_time
from eftcli.errors import FormatError, OutputExistsError
from eftcli.export._common import validate_table
from eftcli.export.header import export_header, render_header
from eftcli.flowtable import FlowCurve

HERE = Path(__file__).parent
APPENDIX6 = HERE / "appendix6"
sys.path.insert(0, str(APPENDIX6))
from listing import listing_from_thesis, routines_for_strict_build  # noqa: E402

GOLDEN = HERE / "golden" / "eft_nonlinear_table_4_2.h"
DATE = "2026-01-01T00:00:00Z"
GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc not available")

SYSTEM = {
    "structure": {"mass": 0.04015, "stiffness": 3.96, "damping": 0.024},
    "actuator": {"area": 12.73},
    "servovalve": {"gain": 0.1, "delay": 0.005, "flow_gain": 1003.0},
    "hydraulics": {"supply_pressure": 2.65},
    "controller": {"p_gain": 0.8059, "d_gain": 0.0002, "force_conversion": 0.25},
    "compensation": {"velocity_sensitivity": 0.195672, "alpha": 0.1, "sample_period": 0.0005},
}

_NUM = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
_VOLATILE = ("SHA-256", "system file", "flow table", "tool ", "date (UTC)")


def cfg():
    return from_dict(SYSTEM)


def _normalise(text: str):
    lines = [ln for ln in text.splitlines() if not any(v in ln for v in _VOLATILE)]
    body = "\n".join(lines)
    return _NUM.sub("#", body), [float(x) for x in _NUM.findall(body)]


def test_header_matches_golden_with_tolerance_on_numbers():
    text = render_header(FlowCurve.thesis_table_4_2(), cfg(), date=DATE)
    got_text, got_nums = _normalise(text)
    want_text, want_nums = _normalise(GOLDEN.read_text(encoding="utf-8"))
    assert got_text == want_text
    np.testing.assert_allclose(got_nums, want_nums, rtol=1e-9, atol=1e-12)


def test_header_values_and_provenance():
    text = render_header(FlowCurve.thesis_table_4_2(), cfg(), date=DATE)
    assert "#define MAXPTS 21" in text and "#define DT 0.0005" in text
    assert "#define V_SENS 0.195672" in text and "#define IO_MAX 10.0F" in text
    tl_def = float(re.search(r"#define Tl_DEF (\S+)", text).group(1))
    assert tl_def / (1 - 0.1) == pytest.approx(lead_time(cfg()), rel=1e-15)
    assert "date (UTC)   : 2026-01-01T00:00:00Z" in text and "thesis Table 4.2" in text
    assert "double Xflow[MAXPTS] = {-536.2," in text and "double Yspool[MAXPTS] = {-1.0," in text


def test_export_writes_atomically_and_refuses_overwrite(tmp_path):
    out = tmp_path / "eft_nonlinear.h"
    res = export_header(FlowCurve.thesis_table_4_2(), cfg(), out)
    assert out.is_file() and res.npts == 21
    with pytest.raises(OutputExistsError):
        export_header(FlowCurve.thesis_table_4_2(), cfg(), out)
    export_header(FlowCurve.thesis_table_4_2(), cfg(), out, overwrite=True)


@pytest.mark.parametrize(
    "spool, flow, npts, message",
    [
        ([-1, 0, 1], [-5, 0, 5], 4, "MAXPTS"),
        ([-1, 0, 1], [-5, 5, 0], None, "Xflow must be strictly increasing"),
        ([-1, 0.5, 0.2, 1], [-5, 0, 1, 5], None, "Yspool must be strictly increasing"),
        ([-0.9, 0, 1], [-5, 0, 5], None, "from -1 to 1"),
        ([-1, 0, 1], [-5, np.nan, 5], None, "not finite"),
        ([-1, 1], [-5, 5], None, "at least 3"),
    ],
)
def test_validation_refuses_bad_tables(spool, flow, npts, message):
    with pytest.raises(FormatError, match=message):
        validate_table(np.array(spool, float), np.array(flow, float), "t.csv", npts)


def _c(v) -> str:
    return repr(float(v))


def _gcc(args, cwd, check=True):
    return subprocess.run([GCC, *args], cwd=cwd, capture_output=True, text=True, check=check)


@needs_gcc
def test_header_alone_compiles_strictly(tmp_path):
    (tmp_path / "eft_nonlinear.h").write_text(
        render_header(FlowCurve.thesis_table_4_2(), cfg(), date=DATE)
    )
    (tmp_path / "unit.c").write_text(
        '#include "eft_nonlinear.h"\nint main(void) { return (int)(Xflow[0] > Xflow[MAXPTS - 1]); }\n'
    )
    _gcc(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-o", "unit", "unit.c"], tmp_path)
    assert subprocess.run([str(tmp_path / "unit")]).returncode == 0


@needs_gcc
def test_appendix6_lookup_and_lead_against_python(tmp_path, thesis):
    curve = FlowCurve.thesis_table_4_2()
    (tmp_path / "eft_nonlinear.h").write_text(render_header(curve, cfg(), date=DATE))
    (tmp_path / "appendix6_routines.c").write_text(
        routines_for_strict_build(listing_from_thesis(thesis))
    )
    _gcc(
        [
            "-std=c99",
            "-Wall",
            "-Werror",
            "-I",
            str(tmp_path),
            "-o",
            str(tmp_path / "ll"),
            str(APPENDIX6 / "lookup_lead.c"),
            "-lm",
        ],
        tmp_path,
    )
    rng = np.random.default_rng(1)
    inside = np.concatenate(
        [rng.uniform(curve.flow[0], curve.flow[-1] - 1e-6, 400), curve.flow[:-1]]
    )
    beyond = np.array([curve.flow[0] - 50.0, curve.flow[-1] + 50.0])
    u = rng.normal(0, 0.2, 300)
    stdin = "\n".join(
        [str(inside.size + 2), *map(_c, inside), *map(_c, beyond), str(u.size), *map(_c, u)]
    )
    out = subprocess.run(
        [str(tmp_path / "ll")], input=stdin, capture_output=True, text=True, check=True
    )
    vals = np.array(out.stdout.split(), float)
    spool_c, lead_c, maxpts = vals[: inside.size], vals[inside.size + 2 : -1], vals[-1]
    assert maxpts == curve.npts
    np.testing.assert_allclose(spool_c, curve.spool_for(inside), rtol=1e-12, atol=1e-14)
    # Beyond the table the thesis's lookup() extends the first segment below it but
    # returns 0 above it, dropping the compensation (the hazard the C compensator fixes).
    below, above = vals[inside.size : inside.size + 2]
    assert below == pytest.approx(
        float(curve.spool_for(beyond[0], beyond="extrapolate")), rel=1e-12
    )
    assert above == 0.0
    c_cur, c_in, c_out = lead_coefficients(lead_time(cfg()), 0.1, 0.0005)
    y, u_prev, y_prev = np.empty_like(u), 0.0, 0.0
    for k, uk in enumerate(u):
        y[k] = c_cur * uk + c_in * u_prev + c_out * y_prev
        u_prev, y_prev = uk, y[k]
    np.testing.assert_allclose(lead_c, y, rtol=1e-11, atol=1e-13)


@needs_gcc
def test_verbatim_listing_compiles_and_runs_against_header(tmp_path, thesis):
    """The printed eft_nonlinear.c (T read as Tl) with a stub brtenv.h, driven sample by sample."""
    from eftcli.simulate.dsp import DspParams, compensation_series

    curve = FlowCurve.thesis_table_4_2()
    (tmp_path / "eft_nonlinear.h").write_text(render_header(curve, cfg(), date=DATE))
    src = str(tmp_path / "eft_nonlinear.c")
    (tmp_path / "eft_nonlinear.c").write_text(listing_from_thesis(thesis))
    inc = ["-I", str(tmp_path), "-I", str(APPENDIX6)]
    strict = _gcc(
        ["-std=c99", "-Wall", "-Werror", *inc, "-c", src, "-o", "x.o"], tmp_path, check=False
    )
    # With -Wall -Werror only the listing's own "void main()" and unused "int i" in lead() fail.
    assert strict.returncode != 0
    errors = {m for m in re.findall(r"\[-Werror=([\w-]+)\]", strict.stderr)}
    assert errors == {"main", "unused-variable"}, strict.stderr
    _gcc(
        [
            "-std=c99",
            "-Wall",
            "-Werror",
            "-Wno-main",
            "-Wno-unused-variable",
            *inc,
            src,
            "-o",
            "thesis",
            "-lm",
        ],
        tmp_path,
    )

    # ADC inputs (normalized -1..1, i.e. volts / 10): 20000 offset samples, then a test signal.
    n0, n1, io = 20000, 3000, 10.0
    rng = np.random.default_rng(7)
    off = np.array([0.003, -0.002, 0.004, 0.001])
    t = np.arange(n1) * 0.0005
    cmd_kip = 2.0 * np.sin(2 * np.pi * 1.5 * t)
    vel = 20.0 * np.sin(2 * np.pi * 1.5 * t + 0.7)  # in/s, flows within the table
    spool = 0.3 * np.sin(2 * np.pi * 1.5 * t + 0.8)
    spool = np.where(np.abs(spool) < 1e-3, 1e-3, spool)
    force = 3.0 * np.sin(2 * np.pi * 1.5 * t + 0.2)
    head = off + rng.normal(0, 1e-4, (n0, 4))
    body = (
        np.column_stack([0.25 * cmd_kip / io, 0.195672 * vel / io, spool, 0.25 * force / io]) + off
    )
    adc = np.vstack([head, body])
    stdin = f"{adc.shape[0]}\n" + "\n".join(" ".join(_c(v) for v in row) for row in adc) + "\n"
    run = subprocess.run(
        [str(tmp_path / "thesis")], input=stdin, capture_output=True, text=True, cwd=tmp_path
    )
    assert run.returncode == 0, run.stderr
    dac = np.array(run.stdout.split(), float)
    assert dac.size == adc.shape[0] and np.all(dac[:n0] == 0.0)

    # Python reference with the constants hard-coded in the listing's main().
    mean = head.mean(axis=0)
    x = (body - mean) * io
    p = DspParams.from_config(cfg(), curve, "nonlinear")
    tl = lead_time(cfg())
    c = lead_coefficients(tl, 0.1, 0.0005)
    ref = DspParams(
        mode="nonlinear",
        level=1.0,
        area=12.73,
        p_gain=1.0012,
        valve_gain=0.1,
        supply_pressure=2.65,
        flow_gain=p.flow_gain,
        flow_spool=p.flow_spool,
        flow_flow=p.flow_flow,
        c_cur=c[0],
        c_in=c[1],
        c_out=c[2],
        sample_period=0.0005,
        lead_time=tl,
    )
    vc = compensation_series(
        ref, x[:, 0] / 0.25, x[:, 1] / 0.195672, x[:, 2] / io, x[:, 3] / 0.25
    ).compensation
    expected = (vc + 1.02 * x[:, 0]) / io
    np.testing.assert_allclose(dac[n0:], expected, rtol=1e-9, atol=1e-12 * np.max(np.abs(expected)))


def test_listing_extracted_from_thesis(thesis):
    listing = listing_from_thesis(thesis)
    for name in ("void main()", "void isr_t1()", "double lead()", "double lookup()"):
        assert name in listing
    assert "Tl/DT" in listing and "*T/DT" not in listing
    assert listing.count("{") == listing.count("}")


# -- tables beyond Table 4.2: Table 8.2, an identified table, 20 points; refusals -------------
# An identified table as `eft identify flow` writes it for the sdof-cart demo: asymmetric,
# a small non-zero flow at the null point, points beyond 0.6 extrapolated.
IDENTIFIED = (
    np.round(np.linspace(-1.0, 1.0, 21), 10),
    np.array(
        [-548.9913, -516.5978, -484.2043, -451.8108, -419.4172, -375.4602, -323.8477]
        + [-260.7875, -187.3728, -100.7883, 0.2738, 101.9307, 186.7986, 260.2689, 319.7296]
        + [370.9731, 411.2716, 451.5701, 491.8686, 532.1671, 572.4656]
    ),
)


def _curve(name):
    if name == "table 8.2":
        return FlowCurve.thesis_table_8_2()
    if name == "identified":
        return FlowCurve(*IDENTIFIED)
    t = FlowCurve.thesis_table_8_2()  # 20 points, none at the null position
    s = np.linspace(-1.0, 1.0, 20)
    return FlowCurve(s, t.flow_at(s))


@needs_gcc
@pytest.mark.parametrize("name", ["table 8.2", "identified", "20 points"])
def test_appendix6_lookup_on_other_tables(tmp_path, thesis, name):
    curve = _curve(name)
    text = render_header(curve, cfg(), date=DATE)
    assert f"#define MAXPTS {curve.npts}" in text
    (tmp_path / "eft_nonlinear.h").write_text(text)
    (tmp_path / "appendix6_routines.c").write_text(
        routines_for_strict_build(listing_from_thesis(thesis))
    )
    _gcc(
        ["-std=c99", "-Wall", "-Werror", "-I", str(tmp_path), "-o", "ll"]
        + [str(APPENDIX6 / "lookup_lead.c"), "-lm"],
        tmp_path,
    )
    q = np.concatenate(
        [np.random.default_rng(3).uniform(curve.flow[0], curve.flow[-1] - 1e-6, 300), [0.0]]
    )
    stdin = "\n".join([str(q.size), *map(_c, q), "0"])
    out = subprocess.run(
        [str(tmp_path / "ll")], input=stdin, capture_output=True, text=True, check=True
    )
    vals = np.array(out.stdout.split(), float)
    assert vals[-1] == curve.npts
    np.testing.assert_allclose(vals[:-1], curve.spool_for(q), rtol=1e-12, atol=1e-14)
    assert abs(vals[-2]) < 1e-3  # no spool demand at zero flow


def test_extrapolated_points_are_named_in_the_provenance():
    text = render_header(FlowCurve.thesis_table_8_2(), cfg(), date=DATE)
    assert "extrapolated (not measured) at Yspool: -1, -0.9, 0.9, 1" in text
    assert "at Yspool: none marked" in render_header(FlowCurve(*IDENTIFIED), cfg(), date=DATE)


@pytest.mark.parametrize(
    "spool, flow, message",
    [
        ([-1, -0.5, 0, 0.5, 1], [-40, -20, 30, 50, 60], "zero flow"),  # null offset: a step
        ([-1, 0, 1], [5, 10, 20], "negative at Yspool = -1"),
        ([-1, 0, 1], [-20, -10, -5], "positive at Yspool = 1"),
        ([-1, 0, 1.2], [-5, 0, 5], "from -1 to 1"),
        ([-1.0, 0, 1], [-5, 0, np.inf], "not finite"),
    ],
)
def test_validation_refuses_unsafe_tables(spool, flow, message):
    with pytest.raises(FormatError, match=message):
        validate_table(np.array(spool, float), np.array(flow, float), "t.csv")


@pytest.mark.parametrize("defect", ["reordered", "nan", "beyond 1", "short of 1", "null offset"])
def test_export_header_refuses_bad_flow_files_and_writes_nothing(tmp_path, defect):
    from eftcli.flowtable import read_flow_table

    s, q = IDENTIFIED[0].copy(), IDENTIFIED[1].copy()
    if defect == "reordered":
        q[14], q[15] = q[15], q[14]
    elif defect == "nan":
        q[4] = np.nan
    elif defect == "beyond 1":
        s = s * 1.1
    elif defect == "short of 1":
        s = s * 0.9
    else:
        q = q + 40.0
    csv = tmp_path / "flow.csv"
    csv.write_text(
        "spool,flow\n" + "".join(f"{_c(a)},{_c(b)}\n" for a, b in zip(s, q, strict=True))
    )
    out = tmp_path / "eft_nonlinear.h"
    with pytest.raises(FormatError, match="flow.csv"):
        export_header(read_flow_table(csv), cfg(), out)
    assert not out.exists() and list(tmp_path.iterdir()) == [csv]


# -- the constants main() hard-codes: defines, the patched listing, the sed script -----------
def _patched_cfg():
    data = {t: dict(v) for t, v in SYSTEM.items()}
    data["compensation"]["command_factor"] = 1.05  # not the listing's 1.02
    return from_dict(data)


def test_header_defines_what_main_hard_codes_and_the_lines_to_replace():
    text = render_header(FlowCurve.thesis_table_4_2(), _patched_cfg(), date=DATE)
    for define, value in (
        ("EFT_KS", 0.1),
        ("EFT_GP", 0.8059),
        ("EFT_A", 12.73),
        ("EFT_CF", 0.25),
        ("EFT_PS", 2.65),
        ("EFT_CMD_FACTOR", 1.05),
    ):
        m = re.search(rf"#define {define} (\S+)", text)
        assert m is not None and float(m.group(1)) == value, define
    assert "Gp = 1.0012;                   ->  Gp = EFT_GP;" in text


def test_patch_listing_replaces_exactly_the_hard_coded_constants(thesis):
    from eftcli.export.header import patch_listing

    listing = listing_from_thesis(thesis)
    patched = patch_listing(listing)
    for old in ("Gp = 1.0012;", "Ks = 0.1;", "A = 12.73;", "CF = 0.25;", "Ps = 2.65;", "cmd*1.02"):
        assert old in listing and old not in patched
    assert "Gp = EFT_GP;" in patched and "cmd*EFT_CMD_FACTOR;" in patched
    assert "Kfix = 1/Ks/Gp;" in patched  # the rest of main() is untouched
    assert len(patched.splitlines()) == len(listing.splitlines())
    with pytest.raises(FormatError, match="Gp"):
        patch_listing(listing.replace("Gp = 1.0012;", "Gp = 1.0012;\nGp = 1.0;"))


@pytest.mark.skipif(shutil.which("sed") is None, reason="sed not available")
def test_sed_script_makes_the_same_edits(tmp_path, thesis):
    from eftcli.export.header import patch_listing, sed_script

    (tmp_path / "eft.sed").write_text(sed_script())
    (tmp_path / "eft_nonlinear.c").write_text(listing_from_thesis(thesis))
    out = subprocess.run(
        ["sed", "-f", "eft.sed", "eft_nonlinear.c"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout == patch_listing(listing_from_thesis(thesis))


@needs_gcc
def test_listing_built_with_the_exported_header_uses_the_system_files_gains(tmp_path, thesis):
    """The printed listing, patched with the header's defines, compensates with the system
    file's G_p (0.8059) and command factor (1.05), not the printed 1.0012 and 1.02."""
    from eftcli.export.header import patch_listing
    from eftcli.simulate.dsp import DspParams, compensation_series

    cfg = _patched_cfg()
    curve = FlowCurve.thesis_table_4_2()
    (tmp_path / "eft_nonlinear.h").write_text(render_header(curve, cfg, date=DATE))
    (tmp_path / "eft_nonlinear.c").write_text(patch_listing(listing_from_thesis(thesis)))
    _gcc(
        ["-std=c99", "-Wall", "-Werror", "-Wno-main", "-Wno-unused-variable"]
        + ["-I", str(tmp_path), "-I", str(APPENDIX6), "eft_nonlinear.c", "-o", "patched", "-lm"],
        tmp_path,
    )
    n0, n1, io = 20000, 2000, 10.0
    t = np.arange(n1) * 0.0005
    cmd_kip = 2.0 * np.sin(2 * np.pi * 1.5 * t)
    vel = 20.0 * np.sin(2 * np.pi * 1.5 * t + 0.7)
    spool = 0.3 * np.sin(2 * np.pi * 1.5 * t + 0.8)
    spool = np.where(np.abs(spool) < 1e-3, 1e-3, spool)
    force = 3.0 * np.sin(2 * np.pi * 1.5 * t + 0.2)
    body = np.column_stack([0.25 * cmd_kip / io, 0.195672 * vel / io, spool, 0.25 * force / io])
    adc = np.vstack([np.zeros((n0, 4)), body])
    stdin = f"{adc.shape[0]}\n" + "\n".join(" ".join(_c(v) for v in row) for row in adc) + "\n"
    run = subprocess.run(
        [str(tmp_path / "patched")], input=stdin, capture_output=True, text=True, cwd=tmp_path
    )
    assert run.returncode == 0, run.stderr
    dac = np.array(run.stdout.split(), float)[n0:]

    def reference(p_gain, factor):
        p = DspParams.from_config(cfg, curve, "nonlinear")
        from dataclasses import replace

        vc = compensation_series(replace(p, p_gain=p_gain), cmd_kip, vel, spool, force)
        return (vc.compensation + factor * 0.25 * cmd_kip) / io

    expected = reference(0.8059, 1.05)
    np.testing.assert_allclose(dac, expected, rtol=1e-9, atol=1e-12 * np.max(np.abs(expected)))
    printed = reference(1.0012, 1.02)  # what the unedited listing would output
    assert np.max(np.abs(dac - printed)) > 0.05 * np.max(np.abs(printed))


def test_header_disagreements_lists_each_value(tmp_path):
    from eftcli.export.header import export_header, header_disagreements

    curve = FlowCurve.thesis_table_4_2()
    out = tmp_path / "eft_nonlinear.h"
    export_header(curve, cfg(), out)
    assert header_disagreements(out, cfg(), curve) == []
    other = {t: dict(v) for t, v in SYSTEM.items()}
    other["hydraulics"]["supply_pressure"] = 3.0
    diffs = header_disagreements(out, from_dict(other), curve.scaled(1.01))
    assert any(d.startswith("EFT_PS") for d in diffs) and any("Xflow" in d for d in diffs)
    not_header = tmp_path / "x.h"
    not_header.write_text("int x;\n")
    with pytest.raises(FormatError, match="not an eft_nonlinear.h"):
        header_disagreements(not_header, cfg())
