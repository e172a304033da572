"""The law registry: every corner law and central law by name, the built-in ones and a user's own.

A **corner law** is one corner's controller: numbers in (the step and that corner's cap pressure [Pa], rod
pressure [Pa], stroke [m] and stroke rate [m/s], plus a stroke reference when its architecture has a
central law), a valve current [A] out, and named telemetry left in its attributes (:class:`CornerLaw`).
A **central law** turns the body IMU into every corner's stroke reference (:class:`CentralLaw`).

Everything that builds a law builds it here, by name: both engines (sim/engine.py), the corner and
central nodes, replay, the servo bench and the margin tools. :func:`make_corner_law` wraps every law in
the one output guard (:class:`vehicle_dcc.control.safety.SafeCornerLaw`). Which law an architecture runs
is the architecture table's (:mod:`vehicle_dcc.architectures`), which names laws registered here.

Registering a law from a user's file (``register_corner_law("mine", factory)``) also notes that file, so
the orchestrator has every node process import it too (``architectures.user_modules_environment``): a
user's law runs on the ROS graph, each corner its own process, without a change to this package
(examples/custom_law.py, docs/laws.md).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol, Sequence

from .. import architectures
from ..errors import ConfigError
from ..params import ProjectConfig
from ..signals import MODE_DCC, MODE_SERVO, ImuSample, StrokeReferenceSample
from .safety import SafeCornerLaw


class CornerLaw(Protocol):
    """What a corner law is to the engines and the node (duck-typed).

    After each :meth:`update_values` the law's attributes hold that step's command and telemetry under
    the names of :class:`vehicle_dcc.signals.CornerCommand` (and msg_defs/msg/CornerTelemetry.msg):
    ``current_a``, ``saturated``, ``fallback``, ``faults`` (the FAULT_* bits), then ``actuator_force_n``,
    ``force_error_n``, ``stroke_reference_m``, ``stroke_reference_rate_m_s``, ``sliding_variable``,
    ``disturbance_estimate``. :class:`CornerLawBase` starts them all at zero.
    """

    def update_values(self, step: int, cap_pressure_pa: float, rod_pressure_pa: float, stroke_m: float,
                      stroke_rate_m_s: float, reference: StrokeReferenceSample | None = None) -> float:
        """One control period: this corner's samples (and its reference) -> the valve current [A]."""
        ...


class CentralLaw(Protocol):
    """What a central law is: the IMU sample of a step -> one stroke reference per corner (geometry order)."""

    def update(self, imu: ImuSample) -> Sequence[StrokeReferenceSample]:
        ...


class CornerLawBase:
    """A convenient base for a user's corner law: every telemetry attribute starts at zero, no faults."""

    current_a = 0.0
    saturated = False
    fallback = False
    faults = 0
    actuator_force_n = 0.0
    force_error_n = 0.0
    stroke_reference_m = 0.0
    stroke_reference_rate_m_s = 0.0
    sliding_variable = 0.0
    disturbance_estimate = 0.0

    def warm_up(self) -> None:
        """Called once by a node before its first step (a compiled law compiles here)."""


@dataclass(frozen=True)
class CornerLawSpec:
    """A registered corner law. ``factory(corner_id, config)`` builds it for one corner. ``takes_reference``:
    it follows a central law's stroke reference (its node subscribes to one). ``live_gains``: it takes the
    ``dcc`` impedance gains at run time (``set_impedance_gains``), so a node accepts their change."""

    name: str
    factory: Callable[[str, ProjectConfig], CornerLaw]
    takes_reference: bool = False
    live_gains: bool = False
    description: str = ""

    @property
    def mode_code(self) -> int:
        """The telemetry's ``mode`` field (CornerTelemetry.msg): servo for a reference follower, else dcc."""
        return MODE_SERVO if self.takes_reference else MODE_DCC


@dataclass(frozen=True)
class CentralLawSpec:
    """A registered central law: ``factory(config)`` builds it for the whole vehicle."""

    name: str
    factory: Callable[[ProjectConfig], CentralLaw]
    description: str = ""


_CORNER_LAWS: dict[str, CornerLawSpec] = {}
_CENTRAL_LAWS: dict[str, CentralLawSpec] = {}


def _check_name(kind: str, name: str) -> None:
    if not isinstance(name, str) or not name or not name.replace("_", "").isalnum() or not name[0].isalpha():
        raise ConfigError(f"{kind} name {name!r}: letters, digits and _, starting with a letter")


def register_corner_law(name: str, factory: Callable[[str, ProjectConfig], CornerLaw], *,
                        takes_reference: bool = False, live_gains: bool = False, description: str = "",
                        replace: bool = False) -> CornerLawSpec:
    """Register a corner law under ``name``; returns its spec. Registering the same name again with the same
    factory is a no-op (a user's file imported twice); another factory needs ``replace``."""
    return _register(_CORNER_LAWS, "corner law",
                     CornerLawSpec(name, factory, bool(takes_reference), bool(live_gains), description), replace)


def register_central_law(name: str, factory: Callable[[ProjectConfig], CentralLaw], *, description: str = "",
                         replace: bool = False) -> CentralLawSpec:
    """Register a central law under ``name`` (as :func:`register_corner_law`)."""
    return _register(_CENTRAL_LAWS, "central law", CentralLawSpec(name, factory, description), replace)


def _register(table: dict, kind: str, spec, replace: bool):
    _check_name(kind, spec.name)
    known = table.get(spec.name)
    if known is not None and not replace:
        if known.factory is spec.factory or _same_origin(known.factory, spec.factory):
            return known
        raise ConfigError(f"{kind} {spec.name!r} is already registered")
    table[spec.name] = spec
    origin = architectures.caller_file()
    if origin is not None:
        architectures.note_origin(origin)
    return spec


def _same_origin(a, b) -> bool:
    """The same function from the same file loaded twice (as the user's script and again as a module)."""
    code_a, code_b = getattr(a, "__code__", None), getattr(b, "__code__", None)
    return (code_a is not None and code_b is not None and code_a.co_filename == code_b.co_filename
            and code_a.co_firstlineno == code_b.co_firstlineno and a.__qualname__ == b.__qualname__)


def _lookup(table: dict, kind: str, name: str):
    """``table[name]``; the user modules of the environment are imported first if the name is unknown."""
    spec = table.get(name)
    if spec is None:
        architectures.load_user_modules()
        spec = table.get(name)
    if spec is None:
        raise ConfigError(f"{kind} = {name!r}: one of {', '.join(table)}")
    return spec


def corner_law_spec(name: str) -> CornerLawSpec:
    """The registered corner law ``name``."""
    return _lookup(_CORNER_LAWS, "corner law", name)


def central_law_spec(name: str) -> CentralLawSpec:
    """The registered central law ``name``."""
    return _lookup(_CENTRAL_LAWS, "central law", name)


def corner_law_names() -> tuple[str, ...]:
    return tuple(_CORNER_LAWS)


def central_law_names() -> tuple[str, ...]:
    return tuple(_CENTRAL_LAWS)


def make_corner_law(name: str, corner: str, config: ProjectConfig) -> SafeCornerLaw:
    """Corner law ``name`` for corner ``corner``, behind the output guard."""
    spec = corner_law_spec(name)
    return SafeCornerLaw(spec.factory(corner, config), spec.mode_code)


def make_central_law(name: str, config: ProjectConfig) -> CentralLaw:
    return central_law_spec(name).factory(config)


def build_laws(config: ProjectConfig, name: str) -> tuple[CentralLaw | None, list[SafeCornerLaw] | None]:
    """(central law or None, one guarded corner law per corner or None) of architecture ``name``."""
    arch = architectures.architecture(name)
    if arch.corner_law is None:
        return None, None
    central = make_central_law(arch.central_law, config) if arch.central_law is not None else None
    return central, [make_corner_law(arch.corner_law, c, config) for c in config.vehicle.geometry.ids]


def _builtin_cascade(mode: str):
    def factory(corner: str, config: ProjectConfig):
        from .cascade import CornerController  # noqa: PLC0415 - numba kernels load on first use only

        return CornerController(corner, config, mode)

    factory.__qualname__ = f"cascade_{mode}"
    return factory


def _builtin_mpid(config: ProjectConfig):
    from .mpid import MpidController  # noqa: PLC0415

    return MpidController(config)


register_corner_law("dcc", _builtin_cascade("dcc"), live_gains=True,
                    description="decentralized compliance control: force loop + generalized impedance (paper §3)")
register_corner_law("servo", _builtin_cascade("servo"), takes_reference=True,
                    description="stroke servo of the centralized scheme: tracks the central stroke reference")
register_central_law("mpid", _builtin_mpid,
                     description="multi-loop PID on heave, pitch and roll from the body IMU (the paper's baseline)")
