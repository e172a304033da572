"""Road profiles: ISO 8608 random roads, bumps, the triangular convex obstacle, blocks, and their sum.

This module owns what the wheels roll over. A road has two tracks (left and right wheel paths) and
is a sum of components, each a frozen dataclass:

* :class:`IsoRandomRoad` - ISO 8608 random profile, G_d(n) = G_d(n0) (n/n0)^-w with n0 = 0.1
  cycles/m, w = 2 and the class's geometric-mean G_d(n0) (A 16e-6 ... H 262144e-6 m^3). Synthesised
  as a sum of sinusoids with deterministic amplitudes sqrt(2 G_d(n_k) dn), dn = 1/length, and
  seeded uniform phases (docs/paper.md §6, Cebon); evaluated exactly on a grid by an inverse FFT.
  The left and right tracks are independent by default (the paper does not say; independence is the
  simplest defensible choice), ``identical`` or ``isotropic`` (Dodds & Robson coherence
  2 pi n B K1(2 pi n B) for the track width B) on request.
* :class:`Bump` - a raised-cosine bump, height per side.
* :class:`Triangle` - the experiment's convex obstacle: rises linearly to its height at mid-length
  and falls back (0.1 m high, 1.0 m long in the paper), height per side.
* :class:`Block` - a flat-topped trapezoid (a step with ramps), height per side, e.g. a plate put
  under one wheel.

Road coordinate convention: ``x_m`` is distance along the road [m]; the FRONT axle stands at x = 0
at t = 0 and every wheel i is at x = v t + (x_i - x_front), so the axles behind it are at negative
x and see every feature exactly (x_front - x_i)/v later. The road is flat (0) wherever no
component is, so a vehicle starts on flat road as long as components begin at x >= 0 (random roads
also fade in over ``fade_in_m``).

Any component can be ramped in over time (``ramp_start_s``, ``ramp_time_s``; smoothstep), which
raises a block under a standing wheel without a jump in the initial state.

:class:`Road` samples the sum of components on one uniform grid per time layer; heights between
grid points are linear, so the Python methods here and the plant's jitted kernel read the same
numbers (the kernel gets :meth:`Road.kernel_tables`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence, Union

import numpy as np

from ..errors import RoadError

ISO_CLASSES = "ABCDEFGH"
ISO_REFERENCE_WAVENUMBER_CPM = 0.1   # n0 [cycles/m]
ISO_WAVINESS = 2.0                   # w
TRACK_MODES = ("independent", "identical", "isotropic")
LEFT, RIGHT = 0, 1


def iso8608_gd_n0(iso_class: str) -> float:
    """Geometric-mean displacement PSD G_d(n0) [m^3] of an ISO 8608 class: 4^(k+1) 1e-6, k = 1 for A."""
    if not isinstance(iso_class, str) or len(iso_class) != 1 or iso_class.upper() not in ISO_CLASSES:
        raise RoadError(f"iso_class = {iso_class!r}: must be one of {', '.join(ISO_CLASSES)}")
    k = ISO_CLASSES.index(iso_class.upper()) + 1
    return 4.0 ** (k + 1) * 1e-6


def iso8608_psd(n_cpm: np.ndarray, gd_n0_m3: float) -> np.ndarray:
    """One-sided displacement PSD G_d(n) = G_d(n0) (n/n0)^-w [m^3] at wavenumbers n [cycles/m]."""
    return gd_n0_m3 * (np.asarray(n_cpm, dtype=float) / ISO_REFERENCE_WAVENUMBER_CPM) ** (-ISO_WAVINESS)


def _smoothstep(tau: np.ndarray | float) -> np.ndarray | float:
    tau = np.clip(tau, 0.0, 1.0)
    return tau * tau * (3.0 - 2.0 * tau)


def _check_finite(name: str, value: float, *, positive: bool = False, nonnegative: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RoadError(f"{name} = {value!r}: must be a finite number")
    if positive and value <= 0.0:
        raise RoadError(f"{name} = {value!r}: must be > 0")
    if nonnegative and value < 0.0:
        raise RoadError(f"{name} = {value!r}: must be >= 0")
    return float(value)


@dataclass(frozen=True)
class _Component:
    """Fields shared by every component: when it appears (time ramp)."""

    def _check_ramp(self) -> None:
        _check_finite(f"{self.kind}.ramp_start_s", self.ramp_start_s, nonnegative=True)
        _check_finite(f"{self.kind}.ramp_time_s", self.ramp_time_s, nonnegative=True)

    @property
    def ramp(self) -> tuple[float, float]:
        return (float(self.ramp_start_s), float(self.ramp_time_s))


@dataclass(frozen=True)
class IsoRandomRoad(_Component):
    """An ISO 8608 random road of one class, starting at ``start_m``, periodic with ``length_m``."""

    iso_class: str
    seed: int
    start_m: float = 0.0
    length_m: float = 2000.0
    fade_in_m: float = 5.0
    min_wavenumber_cpm: float = 0.011
    max_wavenumber_cpm: float = 2.83
    tracks: str = "independent"
    track_width_m: float = 2.125
    ramp_start_s: float = 0.0
    ramp_time_s: float = 0.0
    kind = "iso8608"

    def __post_init__(self) -> None:
        iso8608_gd_n0(self.iso_class)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise RoadError(f"iso8608.seed = {self.seed!r}: must be a whole number >= 0")
        _check_finite("iso8608.start_m", self.start_m)
        _check_finite("iso8608.length_m", self.length_m, positive=True)
        _check_finite("iso8608.fade_in_m", self.fade_in_m, nonnegative=True)
        _check_finite("iso8608.min_wavenumber_cpm", self.min_wavenumber_cpm, positive=True)
        _check_finite("iso8608.max_wavenumber_cpm", self.max_wavenumber_cpm, positive=True)
        if self.max_wavenumber_cpm <= self.min_wavenumber_cpm:
            raise RoadError(f"iso8608.max_wavenumber_cpm = {self.max_wavenumber_cpm}: must exceed "
                            f"min_wavenumber_cpm = {self.min_wavenumber_cpm}")
        if self.min_wavenumber_cpm * self.length_m < 1.0:
            raise RoadError(f"iso8608.length_m = {self.length_m}: too short to hold the lowest wavenumber "
                            f"{self.min_wavenumber_cpm} cycles/m (needs >= {1.0 / self.min_wavenumber_cpm:.0f} m)")
        if self.tracks not in TRACK_MODES:
            raise RoadError(f"iso8608.tracks = {self.tracks!r}: must be one of {', '.join(TRACK_MODES)}")
        _check_finite("iso8608.track_width_m", self.track_width_m, positive=True)
        self._check_ramp()

    @property
    def gd_n0_m3(self) -> float:
        return iso8608_gd_n0(self.iso_class)

    def spectrum(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Harmonic indices k (n_k = k/length), amplitudes, and complex unit phasors (left, right)."""
        dn = 1.0 / self.length_m
        k_lo = max(1, math.ceil(self.min_wavenumber_cpm / dn - 1e-9))
        k_hi = math.floor(self.max_wavenumber_cpm / dn + 1e-9)
        k = np.arange(k_lo, k_hi + 1)
        n = k * dn
        amplitude = np.sqrt(2.0 * iso8608_psd(n, self.gd_n0_m3) * dn)   # sqrt(2 G dn), not sqrt(4 G dn)
        rng = np.random.default_rng(self.seed)
        phase_left = rng.uniform(0.0, 2.0 * np.pi, k.size)
        phase_other = rng.uniform(0.0, 2.0 * np.pi, k.size)
        left = np.exp(1j * phase_left)
        if self.tracks == "identical":
            right = left.copy()
        elif self.tracks == "independent":
            right = np.exp(1j * phase_other)
        else:
            # Dodds & Robson isotropic surface, w = 2: cross/auto spectrum rho(n) = 2 pi n B K1(2 pi n B).
            from scipy.special import k1 as bessel_k1  # noqa: PLC0415  (only this branch needs scipy.special,
            # whose import costs every plant process ~0.25 s of CPU at start-up)

            arg = 2.0 * np.pi * n * self.track_width_m
            rho = np.clip(arg * bessel_k1(arg), 0.0, 1.0)
            right = rho * left + np.sqrt(1.0 - rho * rho) * np.exp(1j * phase_other)
        return k, amplitude, left, right

    def profile(self, dx_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, left, right) over one period from ``start_m``, exact sum of sinusoids at the grid points.

        The grid step is length_m / round(length_m / dx_m), i.e. ``dx_m`` when it divides the length.
        No fade-in: this is the stationary profile (what ``vehicle-dcc road`` writes).
        """
        _check_finite("dx_m", dx_m, positive=True)
        points = int(round(self.length_m / dx_m))
        k, amplitude, left, right = self.spectrum()
        if points < 2 * (int(k[-1]) + 1) if k.size else points < 2:
            raise RoadError(f"dx_m = {dx_m}: too coarse for max_wavenumber_cpm = {self.max_wavenumber_cpm} "
                            f"(needs dx < {0.5 / self.max_wavenumber_cpm:.4f} m)")
        tracks = []
        for phasor in (left, right):
            coeff = np.zeros(points // 2 + 1, dtype=complex)
            coeff[k] = amplitude * phasor
            # irfft gives (1/M) [c0 + 2 Re sum c_k e^{2 pi i k j / M}]: scale by M/2 for sum A_k cos(...).
            tracks.append(np.fft.irfft(coeff, n=points) * (points / 2.0))
        x = self.start_m + np.arange(points) * (self.length_m / points)
        return x, tracks[0], tracks[1]

    def sample(self, x: np.ndarray, dx_m: float) -> tuple[np.ndarray, np.ndarray]:
        grid_x, left, right = self.profile(dx_m)
        rel = x - self.start_m
        wrapped = np.mod(rel, self.length_m) + self.start_m   # the sum of sinusoids is length-periodic
        period_x = np.append(grid_x, self.start_m + self.length_m)
        fade = np.where(rel < 0.0, 0.0,
                        _smoothstep(rel / self.fade_in_m) if self.fade_in_m > 0.0 else 1.0)
        out = []
        for track in (left, right):
            values = np.interp(wrapped, period_x, np.append(track, track[0]))
            out.append(values * fade)
        return out[0], out[1]


@dataclass(frozen=True)
class _ShapedFeature(_Component):
    start_m: float
    length_m: float
    height_left_m: float
    height_right_m: float
    ramp_start_s: float = 0.0
    ramp_time_s: float = 0.0

    def __post_init__(self) -> None:
        _check_finite(f"{self.kind}.start_m", self.start_m)
        _check_finite(f"{self.kind}.length_m", self.length_m, positive=True)
        _check_finite(f"{self.kind}.height_left_m", self.height_left_m)
        _check_finite(f"{self.kind}.height_right_m", self.height_right_m)
        self._check_ramp()

    def shape(self, u: np.ndarray) -> np.ndarray:  # pragma: no cover - overridden
        raise NotImplementedError

    def sample(self, x: np.ndarray, dx_m: float) -> tuple[np.ndarray, np.ndarray]:
        u = (x - self.start_m) / self.length_m
        unit = np.where((u >= 0.0) & (u <= 1.0), self.shape(np.clip(u, 0.0, 1.0)), 0.0)
        return unit * self.height_left_m, unit * self.height_right_m


@dataclass(frozen=True)
class Bump(_ShapedFeature):
    """Raised cosine h (1 - cos(2 pi u))/2 over the length (u from 0 to 1)."""

    kind = "bump"

    def shape(self, u: np.ndarray) -> np.ndarray:
        return 0.5 * (1.0 - np.cos(2.0 * np.pi * u))


@dataclass(frozen=True)
class Triangle(_ShapedFeature):
    """Convex triangular obstacle: linear up to the height at mid-length, linear down."""

    kind = "triangle"

    def shape(self, u: np.ndarray) -> np.ndarray:
        return 1.0 - np.abs(2.0 * u - 1.0)


@dataclass(frozen=True)
class Block(_ShapedFeature):
    """Flat-topped block with linear edges of ``edge_m`` (0: a step one grid cell wide)."""

    edge_m: float = 0.0
    kind = "block"

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_finite("block.edge_m", self.edge_m, nonnegative=True)
        if 2.0 * self.edge_m > self.length_m:
            raise RoadError(f"block.edge_m = {self.edge_m}: two edges must fit in length_m = {self.length_m}")

    def shape(self, u: np.ndarray) -> np.ndarray:
        if self.edge_m == 0.0:
            return np.ones_like(u)
        e = self.edge_m / self.length_m
        return np.minimum(1.0, np.minimum(u, 1.0 - u) / e)


RoadComponent = Union[IsoRandomRoad, Bump, Triangle, Block]
COMPONENT_TYPES: dict[str, type] = {"iso8608": IsoRandomRoad, "bump": Bump, "triangle": Triangle, "block": Block}


@dataclass(frozen=True)
class RoadSpec:
    """What a scenario says about its road: the components and the sampling step [m]."""

    components: tuple[RoadComponent, ...] = ()
    resolution_m: float = 0.01

    def __post_init__(self) -> None:
        _check_finite("road.resolution_m", self.resolution_m, positive=True)


class Road:
    """The sum of a spec's components, sampled on one grid from ``x_start_m`` to ``x_end_m``.

    Components that share a time ramp share a layer; the height of track j at x and time t is
    sum_layers ramp_l(t) * h_l,j(x), linear between grid points and held constant beyond the ends.
    """

    def __init__(self, spec: RoadSpec, *, x_start_m: float, x_end_m: float):
        if not (math.isfinite(x_start_m) and math.isfinite(x_end_m)) or x_end_m <= x_start_m:
            raise RoadError(f"road extent [{x_start_m}, {x_end_m}] m: the end must lie beyond the start")
        dx = spec.resolution_m
        # Grid points on multiples of dx, so features that start on a multiple of dx are sampled exactly.
        i0 = math.floor(x_start_m / dx)
        i1 = math.ceil(x_end_m / dx)
        count = max(i1 - i0 + 1, 2)
        if count > 50_000_000:
            raise RoadError(f"road.resolution_m = {dx}: {count} grid points over [{x_start_m}, {x_end_m}] m is "
                            "too many")
        self.spec = spec
        self.dx_m = float(dx)
        self.x0_m = i0 * dx
        self.x_m = self.x0_m + np.arange(count) * dx
        layers: dict[tuple[float, float], np.ndarray] = {}
        for component in spec.components:
            left, right = component.sample(self.x_m, dx)
            table = layers.setdefault(component.ramp, np.zeros((2, count)))
            table[LEFT] += left
            table[RIGHT] += right
        if not layers:
            layers[(0.0, 0.0)] = np.zeros((2, count))
        self.ramps = np.array(list(layers.keys()), dtype=float).reshape(-1, 2)
        self.tables = np.ascontiguousarray(np.stack(list(layers.values())))   # (layers, 2, points)

    def kernel_tables(self) -> tuple[np.ndarray, np.ndarray, float, float]:
        """(tables (layers, 2, points), ramps (layers, 2) as (start_s, time_s), x0_m, dx_m)."""
        return self.tables, self.ramps, self.x0_m, self.dx_m

    def _ramp(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        weights = np.empty(len(self.ramps))
        rates = np.empty(len(self.ramps))
        for i, (start, duration) in enumerate(self.ramps):
            if duration <= 0.0:
                weights[i], rates[i] = (1.0 if t_s >= start else 0.0), 0.0
            else:
                tau = min(max((t_s - start) / duration, 0.0), 1.0)
                weights[i] = tau * tau * (3.0 - 2.0 * tau)
                rates[i] = 6.0 * tau * (1.0 - tau) / duration
        return weights, rates

    def height(self, x_m: np.ndarray | float, track: int, t_s: float = 0.0) -> np.ndarray:
        """Road height [m] of ``track`` (0 left, 1 right) at positions ``x_m`` and time ``t_s``."""
        weights, _ = self._ramp(t_s)
        x = np.asarray(x_m, dtype=float)
        return sum(w * np.interp(x, self.x_m, table[track]) for w, table in zip(weights, self.tables))

    def height_rate(self, x_m: np.ndarray | float, track: int, speed_m_s: float, t_s: float = 0.0) -> np.ndarray:
        """d/dt of the height seen by a wheel moving at ``speed_m_s`` [m/s]: v dh/dx plus the ramp term."""
        weights, rates = self._ramp(t_s)
        x = np.asarray(x_m, dtype=float)
        idx = np.clip(np.floor((x - self.x0_m) / self.dx_m).astype(int), 0, self.x_m.size - 2)
        inside = (x >= self.x_m[0]) & (x <= self.x_m[-1])
        out = np.zeros_like(x)
        for w, r, table in zip(weights, rates, self.tables):
            slope = np.where(inside, (table[track, idx + 1] - table[track, idx]) / self.dx_m, 0.0)
            out = out + w * speed_m_s * slope + r * np.interp(x, self.x_m, table[track])
        return out


def component_from_mapping(raw: dict, where: str) -> RoadComponent:
    """Build one component from a scenario file's mapping; unknown keys and types are errors."""
    from ..errors import ConfigError  # noqa: PLC0415 - scenario files report ConfigError

    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: expected a mapping with a 'type', got {raw!r}")
    kind = raw.get("type")
    if kind not in COMPONENT_TYPES:
        raise ConfigError(f"{where}.type = {kind!r}: must be one of {', '.join(COMPONENT_TYPES)}")
    cls = COMPONENT_TYPES[kind]
    values = {k: v for k, v in raw.items() if k != "type"}
    if cls is not IsoRandomRoad and "height_m" in values:
        if "height_left_m" in values or "height_right_m" in values:
            raise ConfigError(f"{where}: give either height_m (both sides) or height_left_m/height_right_m")
        h = values.pop("height_m")
        values["height_left_m"] = values["height_right_m"] = h
    known = [f for f in cls.__dataclass_fields__ if f != "kind"]
    unknown = sorted(set(values) - set(known))
    if unknown:
        extra = " (or height_m for both sides)" if cls is not IsoRandomRoad else ""
        raise ConfigError(f"{where}: unknown key(s) {', '.join(map(str, unknown))} for type {kind} "
                          f"(known: {', '.join(known)}{extra})")
    for key, value in values.items():
        if key in ("iso_class", "tracks"):
            if not isinstance(value, str):
                raise ConfigError(f"{where}.{key} = {value!r}: expected a string")
        elif key == "seed":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{where}.seed = {value!r}: expected a whole number")
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}.{key} = {value!r}: expected a number")
    try:
        return cls(**values)
    except TypeError as err:
        missing = [f for f, fd in cls.__dataclass_fields__.items()
                   if f != "kind" and f not in values and fd.default is fd.default_factory]
        raise ConfigError(f"{where}: type {kind} needs {', '.join(missing) or 'other keys'} ({err})") from err
    except RoadError as err:
        raise ConfigError(f"{where}: {err}") from err


def components_from_list(raw: Sequence, where: str) -> tuple[RoadComponent, ...]:
    from ..errors import ConfigError  # noqa: PLC0415

    if not isinstance(raw, (list, tuple)):
        raise ConfigError(f"{where} = {raw!r}: expected a list of road components")
    return tuple(component_from_mapping(item, f"{where}[{i}]") for i, item in enumerate(raw))


__all__ = [
    "Block", "Bump", "COMPONENT_TYPES", "ISO_CLASSES", "IsoRandomRoad", "LEFT", "RIGHT", "Road", "RoadSpec",
    "Triangle", "iso8608_gd_n0", "iso8608_psd",
]
