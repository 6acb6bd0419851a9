"""Figures (eftcli.plots): the library draws without pyplot and keeps the caller's backend."""

from __future__ import annotations

import subprocess
import sys


def test_plotting_keeps_the_users_backend(tmp_path):
    """In a notebook the user has chosen a backend; drawing an eftcli figure must not switch it
    (the figures are matplotlib Figure objects, written with the Agg renderer)."""
    out = tmp_path / "sweep.png"
    code = f"""
import matplotlib
matplotlib.use("svg")  # the user's choice: any backend but Agg
import eftcli
import matplotlib.pyplot as plt
from eftcli.force_commands import make_sweep
from eftcli.plots.records import plot_command
plot_command(make_sweep(1.0, 5.0, 2.0, 0.002).trace, {str(out)!r})
print(matplotlib.get_backend(), len(plt.get_fignums()))
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.split() == ["svg", "0"]  # the backend kept, no pyplot figure left open
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_figure_has_the_axes_and_lines_drawn():
    from eftcli.plots import new_figure

    fig, (a, b) = new_figure(2, 1, sharex=True, figsize=(4.0, 3.0))
    a.plot([0, 1], [1, 2])
    assert fig.get_size_inches().tolist() == [4.0, 3.0]
    assert len(fig.axes) == 2 and len(a.lines) == 1 and b.get_shared_x_axes().joined(a, b)


def test_the_command_line_chooses_agg(tmp_path):
    import os

    env = {**os.environ, "MPLBACKEND": "TkAgg"}  # an interactive backend a shell may set
    out = tmp_path / "s.png"
    code = (
        "import sys, matplotlib\n"
        "from eftcli.cli.main import app\n"
        f"sys.argv = ['eft', 'make-sweep', '--amplitude', '1', '--duration', '2', '--out', {str(tmp_path / 's.txt')!r}, '--plot', {str(out)!r}]\n"
        "try:\n    app(prog_name='eft')\nexcept SystemExit as e:\n    assert e.code == 0, e.code\n"
        "import matplotlib.pyplot\n"
        "print(matplotlib.get_backend())\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().splitlines()[-1].lower() == "agg" and out.is_file()


def test_figures_written_in_background_are_the_same_files(tmp_path):
    """Inside figures_in_background each figure is written by a child process: the same bytes
    as written in this process, all there when the block ends; a figure that cannot be
    written is named when the block ends (one thread: the test runs in a fresh process)."""
    code = f"""
import os
from pathlib import Path
from eftcli.plots import figures_in_background, new_figure, save_figure
tmp = Path({str(tmp_path)!r})
def fig(k):
    f, ax = new_figure(1, 1, figsize=(3.0, 2.0))
    ax.plot([0, 1, 2], [0, k, 1])
    return f
for k in (1, 2):
    save_figure(fig(k), tmp / f"here{{k}}.png")
parent = os.getpid()
with figures_in_background(children=1):
    for k in (1, 2):
        save_figure(fig(k), tmp / f"bg{{k}}.png")
for k in (1, 2):
    assert (tmp / f"bg{{k}}.png").read_bytes() == (tmp / f"here{{k}}.png").read_bytes(), k
assert os.getpid() == parent
try:
    with figures_in_background(children=1):
        save_figure(fig(3), tmp / "missing" / "x.png")
except OSError as exc:
    print("raised:", exc)
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert "raised: figures not written:" in res.stdout and "missing/x.png" in res.stdout
    assert "error: figure" in res.stderr  # the child said why
