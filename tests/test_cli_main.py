"""The root command: help, version, lazy imports, one place for errors."""

from __future__ import annotations

import re
import subprocess
import sys

from typer.testing import CliRunner

from eftcli import __version__
from eftcli.cli.main import app

runner = CliRunner()

# A unit stated after a comma or in parentheses, e.g. "Peak force, kip." or "(s)".
UNIT = re.compile(
    r"(,|\()\s*(kip|in|in/s|in\^2|in\^3/s|s|ms|Hz|g|V|V/kip|V/in|ksi|gpm|1/V|%|fraction|dimensionless|-)(\b|[\s.,;)*/^])"
)


def test_version():
    res = runner.invoke(app, ["--version"])
    assert res.exit_code == 0 and __version__ in res.output


def test_help_lists_commands():
    res = runner.invoke(app, ["--help"])
    assert res.exit_code == 0
    for cmd in ("make-command", "make-sweep", "show", "config"):
        assert cmd in res.output


def test_every_command_help_works_and_states_units():
    """`eft <cmd> --help` for every command and sub-command; options that take numbers state units."""
    from typer.main import get_command

    root = get_command(app)

    def walk(cmd, path):
        sub = getattr(cmd, "commands", None)
        if sub:
            for name, c in sub.items():
                yield from walk(c, [*path, name])
        else:
            yield path, cmd

    seen = set()
    for path, cmd in walk(root, []):
        res = runner.invoke(app, [*path, "--help"])
        assert res.exit_code == 0, (path, res.output)
        seen.add(" ".join(path))
        for p in cmd.params:
            if getattr(p, "type", None) is not None and p.type.name == "float":
                assert p.help and UNIT.search(p.help), (
                    f"eft {' '.join(path)} {p.opts}: help must state the unit: {p.help!r}"
                )
    assert seen == COMMANDS  # every command of the README, each walked once


#: Every ``eft`` command (the README's list): a new command must be added here.
COMMANDS = {
    "config check",
    "make-command",
    "make-sweep",
    "show",
    "screen",
    "identify valve",
    "identify flow",
    "identify stiffness",
    "identify damping",
    "design gain",
    "design flow-test",
    "design compensation",
    "check",
    "export header",
    "export compensator",
    "simulate",
    "synth valve-sweep",
    "synth flow-run",
    "synth free-vibration",
    "synth static-load",
    "store ls",
    "store show",
    "store export",
    "store add",
    "store check",
    "store repair",
    "test import",
    "test synth",
    "evaluate",
    "diagnose",
    "actuator-effect",
    "compare",
    "report",
    "run",
}


def test_help_does_not_import_heavy_modules():
    code = (
        "import sys\n"
        "from eftcli.cli.main import app\n"
        "from typer.testing import CliRunner\n"
        "r = CliRunner().invoke(app, ['--help'])\n"
        "assert r.exit_code == 0\n"
        "heavy = [m for m in ('scipy', 'pandas', 'matplotlib', 'h5py', 'numba', 'numpy') if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"eft --help imported {out.stdout.strip()}"


HEAVY = ("numpy", "scipy", "pandas", "matplotlib", "h5py", "numba")


def test_no_command_help_imports_heavy_modules():
    """`eft --help` and `eft <cmd> --help` of every command: none of numpy, scipy, pandas,
    matplotlib, h5py, numba (checked after each, in one process)."""
    code = (
        "import sys\n"
        "from typer.main import get_command\n"
        "from typer.testing import CliRunner\n"
        "from eftcli.cli.main import app\n"
        f"HEAVY = {HEAVY!r}\n"
        "def walk(cmd, path):\n"
        "    sub = getattr(cmd, 'commands', None)\n"
        "    if sub:\n"
        "        for name, c in sub.items():\n"
        "            yield from walk(c, [*path, name])\n"
        "    yield path\n"
        "runner = CliRunner()\n"
        "for path in [[]] + list(walk(get_command(app), [])):\n"
        "    r = runner.invoke(app, [*path, '--help'])\n"
        "    assert r.exit_code == 0, (path, r.output)\n"
        "    heavy = [m for m in HEAVY if m in sys.modules]\n"
        "    if heavy:\n"
        "        print('eft', ' '.join(path), '--help imported', ','.join(heavy))\n"
        "        break\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_a_command_imports_only_its_own_module():
    """`eft simulate --help` loads eftcli.cli.simulate and no other command module."""
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from eftcli.cli.main import COMMAND_MODULES, app\n"
        "r = CliRunner().invoke(app, ['simulate', '--help'])\n"
        "assert r.exit_code == 0 and '--compensation' in r.output\n"
        "print(sorted(m for m in COMMAND_MODULES if 'eftcli.cli.' + m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "['simulate']"


def test_command_table_names_what_each_module_registers():
    """COMMAND_MODULES lists, per module, exactly the commands its register(app) adds (the
    table decides which module `eft <command>` imports)."""
    from eftcli.cli.main import COMMAND_MODULES, module_commands

    seen: dict[str, str] = {}
    for module, names in COMMAND_MODULES.items():
        assert set(module_commands(module)) == set(names), module
        for n in names:
            assert n not in seen, f"{n} registered by {seen.get(n)} and {module}"
            seen[n] = module


def test_unknown_command_is_exit_2():
    res = runner.invoke(app, ["no-such-command"])
    assert res.exit_code == 2


def test_usage_errors_are_one_line_with_exit_2(tmp_path):
    """A bad option value from the shell: one 'error:' line naming the option, exit 2."""
    cases = [
        (["make-command", "x.at2", "--pga", "abc", "--out", "y.txt"], "'--pga'"),
        (
            ["simulate", "x.txt", "-c", "a.toml", "-o", "b.h5", "--compensation", "foo"],
            "'--compensation'",
        ),
        (["make-command"], "'record'"),
    ]
    for args, name in cases:
        res = subprocess.run(
            [sys.executable, "-m", "eftcli.cli.main", *args],
            capture_output=True,
            text=True,
            cwd=tmp_path,
        )
        assert res.returncode == 2, (args, res.stderr)
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error:") and name in lines[0], res.stderr
        assert "Traceback" not in res.stderr
    ok = subprocess.run(
        [sys.executable, "-m", "eftcli.cli.main", "--version"], capture_output=True, text=True
    )
    assert ok.returncode == 0 and "eft" in ok.stdout


def test_an_unforeseen_exception_is_an_internal_error_exit_3(monkeypatch, tmp_path):
    """A bug is not bad input (2) and never 'limit exceeded' (1): one line, exit 3."""
    import eftcli.config

    def boom(path):
        raise ZeroDivisionError("float division by zero")

    monkeypatch.setattr(eftcli.config, "load_system", boom)
    res = runner.invoke(app, ["config", "check", str(tmp_path / "s.toml")])
    assert res.exit_code == 3
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "internal error: ZeroDivisionError: float division"
    )


def test_error_lines_are_cut_and_numpy_warnings_silenced(monkeypatch, tmp_path):
    import warnings

    import numpy as np

    import eftcli.config
    from eftcli.errors import ConfigError

    def noisy(path):
        np.float64(1e308) * 10.0  # "overflow encountered in scalar multiply"
        np.log(np.zeros(1))  # "divide by zero encountered in log"
        raise ConfigError("x" * 5000 + "\nsecond line")

    monkeypatch.setattr(eftcli.config, "load_system", noisy)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        res = runner.invoke(app, ["config", "check", str(tmp_path / "s.toml")])
    assert res.exit_code == 2 and not [w for w in seen if issubclass(w.category, RuntimeWarning)]
    (line,) = res.stderr.splitlines()
    assert line.startswith("error: xxx") and line.endswith("...") and len(line) < 1100


def test_no_plotting_library_unless_a_plot_is_asked_for(tmp_path):
    """Commands that can plot import matplotlib only with --plot (a step of the chain that
    writes no figure pays nothing for it)."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    system = root / "pipelines" / "sdof-cart" / "system.toml"
    runs = root / "sample_data" / "sdof-cart"
    sweep = tmp_path / "sweep.txt"
    steps = [
        ["make-sweep", "--amplitude", "0.5", "--duration", "2", "--out", str(sweep)],
        ["simulate", str(sweep), "-c", str(system), "-o", str(tmp_path / "s.h5")],
        ["identify", "stiffness", str(runs / "static_load.csv"), "--bilinear"],
    ]
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from eftcli.cli.main import app\n"
        f"for args in {steps!r}:\n"
        "    r = CliRunner().invoke(app, args)\n"
        "    assert r.exit_code == 0, (args, r.output)\n"
        "    if 'matplotlib' in sys.modules:\n"
        "        print('eft', args[0], 'imported matplotlib without --plot')\n"
        "        break\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == ""
