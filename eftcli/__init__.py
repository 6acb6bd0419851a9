"""eftcli: Effective Force Testing (EFT) of SDOF structures, after Zhao's dissertation
*Development of EFT for Nonlinear SDOF Systems*.

Everything the ``eft`` command does is available here for notebooks, e.g.::

    import eftcli
    cfg = eftcli.load_system("pipelines/sdof-cart/system.toml")
    rec = eftcli.read_record("elcentro.at2")
    cmd = eftcli.make_command(rec, mass=cfg.require("structure.mass"), pga=0.2)

Units throughout: kip, in, s, ksi, in^3/s; mass in kip*s^2/in; g = 386.1 in/s^2.
Heavy modules (the simulator, identification, design) are imported on first use.
"""

from ._version import __version__
from .config import SystemConfig, load_system
from .data import Provenance, Run, Trace
from .errors import EftError

__all__ = [
    "EftError",
    "Provenance",
    "Run",
    "SystemConfig",
    "Trace",
    "__version__",
    "load_system",
    "make_command",
    "make_sweep",
    "read_command",
    "read_record",
    "write_command",
]


def __getattr__(name: str):  # lazy re-exports keep `import eftcli` light
    if name in ("make_command", "make_sweep", "read_command", "write_command"):
        from . import force_commands

        return getattr(force_commands, name)
    if name == "read_record":
        from .records import read_record

        return read_record
    raise AttributeError(f"module 'eftcli' has no attribute {name!r}")
