"""EFT against shake-table test (eftcli.posttest.compare, Chapter 8): the relative responses
through the sensor expressions of Eqs. 8.2-8.7, the base shear of Section 8.1 equal to the
spring force k x of a linear structure (closed form), the moments of Eq. (8.1), and the
Chapter 8 procedure's first step: a shake table's measured acceleration through
``eft make-command``."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from eftcli.cli.main import app
from eftcli.posttest.compare import compare_tests, moment_eq_8_1
from eftcli.posttest.recorded import read_test_file

G = 386.1
M, K, C = 10.1 / G, 8.65, 0.02  # the one-story frame of Section 8.2 (mass 10.1 kip, k 8.65 kip/in)


def _response(dt: float, duration: float = 12.0):
    """A linear SDOF under a table acceleration, integrated with scipy (not our code)."""
    from scipy.integrate import solve_ivp

    def ag(t):
        return (
            0.1
            * G
            * (np.sin(2 * np.pi * 2.1 * t) + 0.5 * np.sin(2 * np.pi * 3.3 * t))
            * np.exp(-0.1 * t)
        )

    def rhs(t, y):
        return [y[1], -ag(t) - (C * y[1] + K * y[0]) / M]

    t = np.arange(0.0, duration, dt)
    sol = solve_ivp(rhs, (0, t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12, max_step=dt)
    x, v = sol.y
    a = -ag(t) - (C * v + K * x) / M
    return t, x, v, a, ag(t)


def _csv(path, cols):
    names = list(cols)
    data = np.column_stack([cols[n] for n in names])
    path.write_text(
        ",".join(names) + "\n" + "\n".join(",".join(f"{v:.10g}" for v in r) for r in data) + "\n"
    )
    return path


@pytest.fixture(scope="module")
def tests(tmp_path_factory):
    d = tmp_path_factory.mktemp("compare")
    t, x, v, a, ag = _response(0.005)
    table = {
        "time": t,
        "D_N": x + 0.3 + 0.002,  # potentiometers in the global frame, the table at 0.3 in
        "D_M": x + 0.3,
        "D_S": x + 0.3 - 0.002,
        "D_T": np.full_like(t, 0.3),
        "V": v,
        "A_M": a + ag,
        "A_T": ag,
        "L_W": -0.5 * C * v,
        "L_E": 0.5 * C * v,
    }
    # the EFT record: sampled at 400 Hz, starting 0.35 s earlier (its own time base)
    lag = 0.35
    t2 = np.arange(0.0, 11.0, 0.0025)
    te = t2 - lag
    xe = np.interp(te, t, x)
    eft = {
        "time": t2,
        "D_a": xe,
        "D_U": xe + 0.001,
        "D_D": xe - 0.001,
        "V": np.interp(te, t, v),
        "A_N": np.interp(te, t, a),
        "A_S": np.interp(te, t, a),
        "F": np.interp(te, t, -M * ag),  # the actuator force: -m x_g''
        "L_W": np.interp(te, t, 0.5 * C * v),
        "L_E": np.interp(te, t, -0.5 * C * v),
    }
    # four columns, each carrying a quarter of k x, from strains 8 in from each end (Eq. 8.1)
    e_mod, s_mod, gauge = 29000.0, 1.45, 56.0
    eps = (K * xe / 4) * gauge / (2 * e_mod * s_mod)
    for col in "1234":
        eft[f"e{col}t"] = eps
        eft[f"e{col}b"] = eps
    tt = _csv(d / "table.csv", table)
    ee = _csv(d / "eft.csv", eft)
    (d / "table.toml").write_text(
        "[channels]\n"
        'displacement = { expr = "(D_N + 2*D_M + D_S)/4 - D_T" }\n'  # Eq. 8.2
        'velocity = "V"\n'
        'acceleration = { expr = "A_M - A_T" }\n'  # Eq. 8.3
        'absolute_acceleration = "A_M"\n'
        'damper_force = { expr = "-(L_W - L_E)" }\n'  # Eq. 8.4
    )
    strains = "".join(f'strain_{c}_top = "e{c}t"\nstrain_{c}_bottom = "e{c}b"\n' for c in "1234")
    (d / "eft.toml").write_text(
        "[channels]\n"
        'displacement = { expr = "(2*D_a + D_U + D_D)/4" }\n'  # Eq. 8.5
        'velocity = "V"\n'
        'acceleration = { expr = "(A_N + A_S)/2" }\n'  # Eq. 8.6
        'damper_force = { expr = "L_W - L_E" }\n'  # Eq. 8.7
        'force = "F"\n' + strains
    )
    return d, ee, tt, (t, x, v, a, ag), lag


def test_base_shear_is_the_spring_force(tests):
    d, ee, tt, (t, x, *_), lag = tests
    res = compare_tests(
        ee,
        tt,
        None,
        mass=M,
        eft_channels=read_test_file(d / "eft.toml").channels,
        table_channels=read_test_file(d / "table.toml").channels,
        strain={
            "modulus": 29000.0,
            "section_modulus": 1.45,
            "yield_strain": 1.0,
            "gauge_distance": 56.0,
        },
    )
    assert res.lag == pytest.approx(lag, abs=0.005)
    assert res.correlation > 0.999
    s = res.series
    kx = K * np.interp(s.time, t, x)
    scale = float(np.max(np.abs(kx)))
    assert np.max(np.abs(s.table["base_shear"] - kx)) < 0.01 * scale  # -m(x''+x_g'') - c x'
    assert np.max(np.abs(s.eft["base_shear"] - kx)) < 0.02 * scale  # F - m x'' - c x'
    assert np.max(np.abs(s.eft["base_shear_strain"] - kx)) < 0.02 * scale  # Eq. 8.1, elastic
    rows = {r.name: r for r in res.peaks}
    for name in ("displacement", "velocity", "acceleration", "base_shear", "damper_force"):
        assert abs(rows[name].difference_percent) < 2.0, name
    assert rows["displacement"].peak_table == pytest.approx(np.max(np.abs(x)), rel=1e-3)


def test_moment_of_eq_8_1():
    e, s, ey = 29000.0, 1.45, 0.0021
    assert moment_eq_8_1(np.array([0.001]), e, s, ey)[0] == pytest.approx(e * s * 0.001)
    # at twice the yield strain: 1 - (1/2)^2 (1 + 1/4) = 0.6875 of E S eps
    assert moment_eq_8_1(np.array([-2 * ey]), e, s, ey)[0] == pytest.approx(
        -e * s * 2 * ey * 0.6875
    )
    # far beyond yield the section approaches its plastic moment 1.5 E S eps_y
    assert moment_eq_8_1(np.array([100 * ey]), e, s, ey)[0] == pytest.approx(
        1.5 * e * s * ey, rel=0.01
    )


def test_cli_compare(tests, tmp_path):
    d, ee, tt, *_ = tests
    out = tmp_path / "cmp.json"
    r = CliRunner().invoke(
        app,
        [
            "compare",
            str(ee),
            str(tt),
            "--mass",
            str(M),
            "--eft-test-file",
            str(d / "eft.toml"),
            "--table-test-file",
            str(d / "table.toml"),
            "--out",
            str(out),
            "--plot",
            str(tmp_path / "c.png"),
        ],
    )
    assert r.exit_code == 0, r.output
    assert "base shear (eft): F - m x'' - F_D" in r.output
    assert out.is_file() and (tmp_path / "c.png").stat().st_size > 1000


def test_shake_table_acceleration_through_make_command(tests, tmp_path):
    """Chapter 8: the measured table acceleration (here in g, with a time column) times the
    structure's mass is the EFT command (eft make-command reads the text record)."""
    _, _, _, (t, x, v, a, ag), _ = tests
    rec = tmp_path / "table_acc.csv"
    rec.write_text(
        "time,acceleration\n"
        + "\n".join(f"{ti:.4f},{gi / G:.8g}" for ti, gi in zip(t, ag, strict=True))
        + "\n"
    )
    out = tmp_path / "cmd.txt"
    r = CliRunner().invoke(
        app,
        [
            "make-command",
            str(rec),
            "--units",
            "g",
            "--mass",
            str(M),
            "--out",
            str(out),
            "--taper",
            "0.5",
        ],
    )
    assert r.exit_code == 0, r.output
    from eftcli.force_commands import read_command

    cmd = read_command(out)
    assert cmd.dt == 0.002
    k = np.argmin(np.abs(t - 2.0))  # away from the tapers the command is -m a_g
    assert np.interp(t[k], cmd.times(), cmd.samples) == pytest.approx(
        -M * ag[k], rel=1e-3, abs=1e-4
    )
