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

#: Where each lazily re-exported name lives (imported on first use: `import eftcli`, and so
#: `eft --help`, loads neither numpy nor any other heavy library).
_LAZY = {
    "Provenance": "data",
    "Run": "data",
    "Trace": "data",
    "SystemConfig": "config",
    "load_system": "config",
    "make_command": "force_commands",
    "make_sweep": "force_commands",
    "read_command": "force_commands",
    "write_command": "force_commands",
    "read_record": "records",
}


def __getattr__(name: str):
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'eftcli' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
