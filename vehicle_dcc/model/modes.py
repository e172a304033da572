"""Linearised passive vehicle and its modes: what the truck's natural frequencies and damping are.

The linear model is written out here from the equations, independently of the plant's kernel, so
tests can hold one against the other. Degrees of freedom q = (Z, theta, phi, z_u1 .. z_u2N) about
static equilibrium, passive corners (k_s, b_s), tires in contact (k_t, b_t)::

    Mq q'' + C q' + K q = Bk r + Bc r'          r = road heights under the 2N wheels
    K = [[k_s T^T T, -k_s T^T], [-k_s T, (k_s + k_t) I]]     (C likewise with b_s, b_t)
    Bk = [[0], [k_t I]],  Bc = [[0], [b_t I]],  Mq = diag(M, Iy, Ix, m_u ... m_u)

with T the corner matrix [1, x_i, y_i] (corners.CornerGeometry.body_to_corner). Undamped modes solve
K phi = w^2 Mq phi; damped ones are the eigenvalues of the first-order system. Every mode is named
from where its kinetic energy sits (heave, pitch, roll, or wheel hop of an axle, in phase or in
anti-phase = tramp; now: the heave, pitch or roll pattern the wheels move in, or none, with the
body at rest). Coincident roots are one entry: their eigenvectors are an arbitrary basis of one
eigenspace. With the paper's b_s = 1e5 N s/m most suspension motions are overdamped (real
roots), and the only oscillating body modes are the body and wheels bouncing together on the tires
(1.9-3.3 Hz): the damped modes are not the undamped ones with some damping added, so both lists
are reported.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..params import ProjectConfig


@dataclass(frozen=True)
class LinearVehicle:
    """Second-order matrices of the passive vehicle about static equilibrium."""

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    road_stiffness: np.ndarray   # Bk
    road_damping: np.ndarray     # Bc
    dof_names: tuple[str, ...]

    @property
    def size(self) -> int:
        return self.mass.shape[0]

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of x = (q, q'), u = (r, r')."""
        n = self.size
        inv_m = np.linalg.inv(self.mass)
        a = np.block([[np.zeros((n, n)), np.eye(n)], [-inv_m @ self.stiffness, -inv_m @ self.damping]])
        b = np.block([[np.zeros((n, 2 * self.road_stiffness.shape[1]))],
                      [inv_m @ self.road_stiffness, inv_m @ self.road_damping]])
        return a, b


def linear_passive_vehicle(config: ProjectConfig) -> LinearVehicle:
    vehicle, passive = config.vehicle, config.passive
    geometry = vehicle.geometry
    t = geometry.body_to_corner()
    corners = geometry.count
    ks, bs = passive.spring_stiffness_n_m, passive.damping_n_s_m
    kt, bt = vehicle.tire_stiffness_n_m, vehicle.tire_damping_n_s_m

    def coupling(suspension: float, tire: float) -> np.ndarray:
        return np.block([[suspension * t.T @ t, -suspension * t.T],
                         [-suspension * t, (suspension + tire) * np.eye(corners)]])

    mass = np.diag([vehicle.body_mass_kg, vehicle.pitch_inertia_kg_m2, vehicle.roll_inertia_kg_m2]
                   + [vehicle.unsprung_mass_kg] * corners)
    road_k = np.vstack([np.zeros((3, corners)), kt * np.eye(corners)])
    road_c = np.vstack([np.zeros((3, corners)), bt * np.eye(corners)])
    names = ("heave", "pitch", "roll", *(f"wheel {cid}" for cid in geometry.ids))
    return LinearVehicle(mass=mass, damping=coupling(bs, bt), stiffness=coupling(ks, kt), road_stiffness=road_k,
                         road_damping=road_c, dof_names=names)


@dataclass(frozen=True)
class Mode:
    name: str
    undamped_hz: float
    damped_hz: float
    damping_ratio: float
    multiplicity: int = 1   # coincident roots listed as one mode (a degenerate eigenspace)

    def as_dict(self) -> dict[str, float | str | int]:
        return {"name": self.name, "undamped_hz": self.undamped_hz, "damped_hz": self.damped_hz,
                "damping_ratio": self.damping_ratio, "multiplicity": self.multiplicity}


# Roots closer than this (relative) are one repeated root: their eigenvectors are any basis of one
# eigenspace, so no single one of them is a mode of its own (numerically they split by ~1e-12).
COINCIDENT_RTOL = 1e-6
BODY_AT_REST = "with the body at rest"  # a wheel pattern no body motion follows (orthogonal to T)
WHEEL_PATTERNS = ("all wheels in phase (heave pattern)", "front against rear (pitch pattern)",
                  "left against right (roll pattern, tramp)")


def _wheel_pattern(wheels: np.ndarray, t: np.ndarray) -> str:
    """Which rigid-body pattern the wheels of a wheel-hop mode move in, or that they move in none.

    The body couples to the wheels only through T (corner height = Z + x_i theta + y_i phi), so a wheel
    motion is either (mostly) a heave, pitch or roll pattern of the corners, and then drags the body
    a little, or orthogonal to all three and leaves the body at rest. 2N - 3 wheel modes are of the
    second kind and share one frequency: that is why the old labels repeated.
    """
    coef, *_ = np.linalg.lstsq(t, wheels, rcond=None)
    contributions = np.array([np.linalg.norm(t[:, j] * coef[j]) for j in range(3)])
    if np.linalg.norm(t @ coef) ** 2 < 0.5 * float(wheels @ wheels):
        return BODY_AT_REST
    return WHEEL_PATTERNS[int(np.argmax(contributions))]


def _mode_name(shape: np.ndarray, mass_diag: np.ndarray, t: np.ndarray) -> str:
    energy = mass_diag * shape ** 2
    energy = energy / energy.sum()
    body = energy[:3]
    if body.sum() >= 0.5:
        order = np.argsort(body)[::-1]
        labels = ("heave", "pitch", "roll")
        if body[order[1]] > 0.25 * body.sum():
            return f"{labels[order[0]]}-{labels[order[1]]}"
        return labels[order[0]]
    pattern = _wheel_pattern(shape[3:], t)
    return f"wheel hop {pattern}" if pattern == BODY_AT_REST else f"wheel hop, {pattern}"


def _group_name(shapes: list[np.ndarray], mass_diag: np.ndarray, t: np.ndarray) -> str:
    """The name of one root or of a group of coincident ones (every shape of the group, one name)."""
    names = sorted({_mode_name(shape, mass_diag, t) for shape in shapes})
    if len(shapes) == 1:
        return names[0]
    what = " / ".join(names)  # one name unless the group mixes kinds of motion
    return f"{what}, {len(shapes)} coincident modes"


def _real_shape(vector: np.ndarray) -> np.ndarray:
    """A complex mode shape turned real: rotated so its largest component is real and positive."""
    pivot = vector[np.argmax(np.abs(vector))]
    return (vector * np.conj(pivot) / abs(pivot)).real


def _groups(values: list[complex]) -> list[list[int]]:
    """Indices of ``values`` (sorted by modulus) in runs of coincident values (COINCIDENT_RTOL)."""
    groups: list[list[int]] = []
    for i, v in enumerate(values):
        if groups and abs(v - values[groups[-1][0]]) <= COINCIDENT_RTOL * max(abs(v), 1e-12):
            groups[-1].append(i)
        else:
            groups.append([i])
    return groups


def undamped_modes(config: ProjectConfig) -> list[tuple[str, float]]:
    """(name, frequency Hz) of K phi = w^2 Mq phi, lowest first: the classical natural frequencies.

    Coincident frequencies are one entry named "..., k coincident modes" (see :func:`vehicle_modes`).
    """
    lin = linear_passive_vehicle(config)
    eigvals, shapes = scipy.linalg.eigh(lin.stiffness, lin.mass)
    mass_diag = np.diag(lin.mass)
    t = config.vehicle.geometry.body_to_corner()
    hz = [float(np.sqrt(max(v, 0.0)) / (2 * np.pi)) for v in eigvals]
    return [(_group_name([shapes[:, m] for m in group], mass_diag, t), hz[group[0]])
            for group in _groups([complex(h) for h in hz])]


def vehicle_modes(config: ProjectConfig) -> list[Mode]:
    """Modes of the damped linear passive vehicle, one per eigenvalue pair (or real root), lowest first.

    For a complex pair lambda: undamped_hz = |lambda|/2pi, damped_hz = |Im lambda|/2pi and
    damping_ratio = -Re lambda/|lambda| (the usual ``damp`` convention, so damped = undamped
    sqrt(1 - zeta^2)). A real root (an overdamped motion) is its own entry with undamped_hz =
    |lambda|/2pi, damped_hz = 0 and damping_ratio = 1. Names come from each eigenvector's kinetic
    energy distribution: a body motion, or a wheel hop named by the pattern its wheels move in
    (heave, pitch or roll pattern, or with the body at rest). Coincident roots (a repeated root: its
    eigenvectors are any basis of one eigenspace, nothing tells one from another) are ONE entry with
    ``multiplicity`` and a name saying so. :func:`undamped_modes` gives the classical K-M frequencies.
    """
    lin = linear_passive_vehicle(config)
    n = lin.size
    a, _ = lin.state_space()
    lam, vec = np.linalg.eig(a)
    mass_diag = np.diag(lin.mass)
    t = config.vehicle.geometry.body_to_corner()
    vehicle = config.vehicle
    wheel_wn = np.sqrt((config.passive.spring_stiffness_n_m + vehicle.tire_stiffness_n_m) / vehicle.unsprung_mass_kg)
    kept = [j for j in np.argsort(np.abs(lam)) if not lam[j].imag < -1e-9 * abs(lam[j])]  # one of each pair
    roots = [complex(lam[j]) for j in kept]
    modes = []
    for group in _groups(roots):
        root = roots[group[0]]
        wn = abs(root)
        name = _group_name([_real_shape(vec[:n, kept[i]]) for i in group], mass_diag, t)
        if root.imag > 1e-9 * wn:
            modes.append(Mode(name=name, undamped_hz=float(wn / (2 * np.pi)), damped_hz=float(root.imag / (2 * np.pi)),
                              damping_ratio=float(-root.real / wn), multiplicity=len(group)))
        else:
            # An overdamped motion has two real roots whose product is its undamped w_n^2: the slow one
            # (settling against the damper) lies below w_n, the fast one (the mass on the damper) above.
            # For a wheel the reference is the wheel hop's sqrt((k_s + k_t) / m_u): that is what tells the
            # 3.1 Hz wheel roots from the 33.5 Hz ones, which otherwise have the same shape.
            kind = "real root"
            if name.startswith("wheel hop"):
                kind = "slow real root" if wn < wheel_wn else "fast real root"
            modes.append(Mode(name=f"{name} ({kind})", undamped_hz=float(wn / (2 * np.pi)), damped_hz=0.0,
                              damping_ratio=1.0, multiplicity=len(group)))
    return modes


def damped_eigenvalues(config: ProjectConfig) -> np.ndarray:
    """Eigenvalues of the linear passive vehicle's first-order system [1/s]."""
    a, _ = linear_passive_vehicle(config).state_space()
    return np.linalg.eigvals(a)


__all__ = ["LinearVehicle", "Mode", "damped_eigenvalues", "linear_passive_vehicle", "undamped_modes", "vehicle_modes"]
