"""The architectures a run can use, by name: what each runs at the corners, centrally, in the plant and on the bus.

An architecture is what a user picks with ``--controller``: the passive reference ``hps``, the centralized
baseline ``mpid`` and the decentralized ``dcc``, or one a user registers. This table is the one place that
spells out what such a name means; the engines, the launch code, the nodes, replay, bus traffic, the bus
impairment, the fault campaign and the plots look a name up here instead of mapping it themselves.

The laws are named, not imported: ``corner_law`` and ``central_law`` are keys of the law registry
(:mod:`vehicle_dcc.control.registry`), so this kernel module stays below everything that builds a law.

A user's own law lives in the user's own file. That file registers its law and its architecture when it
is imported; a ROS node process, which does not run the user's script, imports it again from
:data:`USER_MODULES_ENV` (set by the orchestrator for every node it starts, see :func:`user_module_files`).
"""
from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from .errors import ConfigError

SUSPENSIONS = ("passive", "active")
BUS_SCHEMES = ("dcc", "centralized")   # the bus models' names (vehicle_dcc.bus): who sends what to whom
BUS_TITLES = {"dcc": "DCC", "centralized": "centralized"}   # how reports title a scheme
USER_MODULES_ENV = "VEHICLE_DCC_LAW_MODULES"   # os.pathsep-separated files (or module names) that register laws


@dataclass(frozen=True)
class Architecture:
    """One architecture: the laws it runs where, its suspension and its bus scheme.

    ``corner_law``: the registered corner law every corner runs (None: no corner controllers, a passive
    run). ``central_law``: the registered central law (None: no central node; each corner decides alone).
    ``suspension``: the plant's struts, ``passive`` (the hydro-pneumatic strut) or ``active`` (valves).
    ``bus``: the bus scheme its messages load (:data:`BUS_SCHEMES`; None for a passive run, which sends
    nothing). ``label``: how tables and plots title it.
    """

    name: str
    label: str
    corner_law: str | None
    central_law: str | None
    suspension: str
    bus: str | None

    def __post_init__(self) -> None:
        if not self.name or not self.name.replace("_", "").isalnum() or not self.name[0].isalpha():
            raise ConfigError(f"architecture name {self.name!r}: letters, digits and _, starting with a letter")
        if self.suspension not in SUSPENSIONS:
            raise ConfigError(f"architecture {self.name!r}: suspension = {self.suspension!r}: "
                              f"one of {', '.join(SUSPENSIONS)}")
        if self.bus is not None and self.bus not in BUS_SCHEMES:
            raise ConfigError(f"architecture {self.name!r}: bus = {self.bus!r}: one of {', '.join(BUS_SCHEMES)}")
        if (self.corner_law is None) != (self.suspension == "passive"):
            raise ConfigError(f"architecture {self.name!r}: an active suspension needs a corner law, "
                              "a passive one has none")
        if self.central_law is not None and self.corner_law is None:
            raise ConfigError(f"architecture {self.name!r}: a central law needs corners that follow it")

    @property
    def active(self) -> bool:
        """Whether the corners have controllers (and the plant waits for their valve commands)."""
        return self.corner_law is not None

    @property
    def centralized(self) -> bool:
        """Whether a central node computes the corners' stroke references from the IMU."""
        return self.central_law is not None


BUILTIN = (
    Architecture("hps", "HPS", None, None, "passive", None),
    Architecture("mpid", "M-PID", "servo", "mpid", "active", "centralized"),
    Architecture("dcc", "DCC", "dcc", None, "active", "dcc"),
)
_TABLE: dict[str, Architecture] = {a.name: a for a in BUILTIN}
_LOADED_FROM_ENV: set[str] = set()


_PACKAGE_DIR = Path(__file__).resolve().parent


def caller_file() -> str | None:
    """The file outside this package whose code called into it (the user's law file), if any."""
    frame = sys._getframe(1)
    while frame is not None:
        path = frame.f_globals.get("__file__")
        if path and not Path(path).resolve().is_relative_to(_PACKAGE_DIR):
            return str(Path(path).resolve())
        frame = frame.f_back
    return None


def register_architecture(arch: Architecture, *, origin: str | None = None, replace: bool = False) -> Architecture:
    """Add ``arch`` to the table. ``origin``: the file that registers it, by default the calling file outside
    this package (the orchestrator passes it to the node processes so they register it too); built-in names
    cannot be replaced."""
    origin = origin if origin is not None else caller_file()
    if arch.name in _TABLE and not replace:
        if _TABLE[arch.name] == arch:
            return arch    # the same module imported twice (as a script and again as a module)
        raise ConfigError(f"architecture {arch.name!r} is already registered")
    if arch.name in {a.name for a in BUILTIN}:
        raise ConfigError(f"architecture {arch.name!r} is built in and cannot be replaced")
    _TABLE[arch.name] = arch
    if origin is not None:
        note_origin(origin)
    return arch


def architecture_names() -> tuple[str, ...]:
    """Every known architecture name, the built-in ones first."""
    return tuple(_TABLE)


def builtin_names() -> tuple[str, ...]:
    return tuple(a.name for a in BUILTIN)


def architecture(name: str) -> Architecture:
    """The architecture called ``name``; a user module named in :data:`USER_MODULES_ENV` is imported first
    if the name is not known yet. An unknown name is one error line listing the known ones."""
    found = _TABLE.get(name)
    if found is None:
        load_user_modules()
        found = _TABLE.get(name)
    if found is None:
        raise ConfigError(f"controller = {name!r}: one of {', '.join(_TABLE)}")
    return found


# Runs that are not an architecture but sit beside them in tables: the ideal impedance the DCC emulates.
REFERENCE_RUNS = {"ideal": "ideal (DCC target)"}


def title(name: str) -> str:
    """How tables and plots title the run of ``name``: its architecture's label (or the name itself)."""
    if name in REFERENCE_RUNS:
        return REFERENCE_RUNS[name]
    found = _TABLE.get(name)
    return found.label if found is not None else name


def for_bus(bus: str) -> Architecture:
    """The built-in architecture whose messages the bus scheme ``bus`` ('dcc' | 'centralized') carries."""
    for arch in BUILTIN:
        if arch.bus == bus:
            return arch
    raise ConfigError(f"architecture = {bus!r}: one of {', '.join(BUS_SCHEMES)}")


def controlled_names() -> tuple[str, ...]:
    """The built-in architectures with controllers, decentralized first ('dcc', 'mpid'): what margins compare."""
    return tuple(for_bus(bus).name for bus in BUS_SCHEMES)


_LAW_ORIGINS: list[str] = []   # the user files that registered an architecture or a law, in order


def user_module_files() -> tuple[str, ...]:
    """The user files that registered architectures or laws in this process (for the node processes)."""
    return tuple(_LAW_ORIGINS)


def note_origin(path: str) -> None:
    """A user file that registered an architecture or a law (the registry's hook too): one the nodes import."""
    resolved = str(Path(path).resolve())
    if resolved not in _LAW_ORIGINS:
        _LAW_ORIGINS.append(resolved)


def user_modules_environment() -> dict[str, str]:
    """The environment a node process needs to know this process's user laws (empty when there are none)."""
    files = user_module_files()
    return {USER_MODULES_ENV: os.pathsep.join(files)} if files else {}


def load_user_modules() -> None:
    """Import each file or module named in :data:`USER_MODULES_ENV`, once per process."""
    for entry in filter(None, os.environ.get(USER_MODULES_ENV, "").split(os.pathsep)):
        if entry in _LOADED_FROM_ENV:
            continue
        _LOADED_FROM_ENV.add(entry)
        import_user_module(entry)


def import_user_module(entry: str, *, flag: str = USER_MODULES_ENV):
    """Import a user's law file (a path ending in .py) or module (a dotted name); one error line, naming
    ``flag`` (where the name came from) and the entry, if it fails."""
    if entry.endswith(".py"):
        path = Path(entry)
        if not path.is_file():
            raise ConfigError(f"{flag} {entry}: no such file")
        resolved = str(path.resolve())
        for module in list(sys.modules.values()):   # already imported here (the user's own script)
            if getattr(module, "__file__", None) and str(Path(module.__file__).resolve()) == resolved:
                return module
        name = "vehicle_dcc_user_" + "".join(c if c.isalnum() else "_" for c in path.stem)
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except ConfigError:
            raise
        except Exception as exc:  # noqa: BLE001 - a user's file: say which one failed and why, in one line
            del sys.modules[name]
            raise ConfigError(f"{flag} {entry}: {type(exc).__name__}: {exc}") from exc
        return module
    try:
        return importlib.import_module(entry)
    except ImportError as exc:
        raise ConfigError(f"{flag} {entry}: {exc}") from exc
