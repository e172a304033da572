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
anti-phase = tramp). With the paper's b_s = 1e5 N s/m most suspension motions are overdamped (real
roots), and the only oscillating body modes are the body and wheels bouncing together on the tires
(1.9-3.3 Hz): the damped modes are not the undamped ones with some damping added, so both lists
are reported.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .params import ProjectConfig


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

    def as_dict(self) -> dict[str, float | str]:
        return {"name": self.name, "undamped_hz": self.undamped_hz, "damped_hz": self.damped_hz,
                "damping_ratio": self.damping_ratio}


def _mode_name(shape: np.ndarray, mass_diag: np.ndarray, ids: tuple[str, ...]) -> str:
    energy = mass_diag * shape ** 2
    energy = energy / energy.sum()
    body = energy[:3]
    if body.sum() >= 0.5:
        order = np.argsort(body)[::-1]
        labels = ("heave", "pitch", "roll")
        if body[order[1]] > 0.25 * body.sum():
            return f"{labels[order[0]]}-{labels[order[1]]}"
        return labels[order[0]]
    wheels = shape[3:]
    wheel_energy = energy[3:]
    axles = len(ids) // 2
    per_axle = wheel_energy.reshape(axles, 2).sum(axis=1)
    main = [a for a in np.argsort(per_axle)[::-1] if per_axle[a] > 0.2 * wheel_energy.sum()]
    axle_text = "+".join(str(a + 1) for a in sorted(main))
    left, right = wheels[0::2][main], wheels[1::2][main]
    in_phase = float(np.sum(left * right)) >= 0.0
    return f"wheel hop axle {axle_text} {'in phase' if in_phase else 'anti-phase (tramp)'}"


def _real_shape(vector: np.ndarray) -> np.ndarray:
    """A complex mode shape turned real: rotated so its largest component is real and positive."""
    pivot = vector[np.argmax(np.abs(vector))]
    return (vector * np.conj(pivot) / abs(pivot)).real


def undamped_modes(config: ProjectConfig) -> list[tuple[str, float]]:
    """(name, frequency Hz) of K phi = w^2 Mq phi, lowest first: the classical natural frequencies."""
    lin = linear_passive_vehicle(config)
    eigvals, shapes = scipy.linalg.eigh(lin.stiffness, lin.mass)
    mass_diag = np.diag(lin.mass)
    ids = config.vehicle.geometry.ids
    return [(_mode_name(shapes[:, m], mass_diag, ids), float(np.sqrt(max(eigvals[m], 0.0)) / (2 * np.pi)))
            for m in range(lin.size)]


def vehicle_modes(config: ProjectConfig) -> list[Mode]:
    """Modes of the damped linear passive vehicle, one per eigenvalue pair (or real root), lowest first.

    For a complex pair lambda: undamped_hz = |lambda|/2pi, damped_hz = |Im lambda|/2pi and
    damping_ratio = -Re lambda/|lambda| (the usual ``damp`` convention, so damped = undamped
    sqrt(1 - zeta^2)). A real root (an overdamped motion) is its own entry with undamped_hz =
    |lambda|/2pi, damped_hz = 0 and damping_ratio = 1. Names come from each eigenvector's kinetic
    energy distribution. :func:`undamped_modes` gives the classical K-M frequencies.
    """
    lin = linear_passive_vehicle(config)
    n = lin.size
    a, _ = lin.state_space()
    lam, vec = np.linalg.eig(a)
    mass_diag = np.diag(lin.mass)
    ids = config.vehicle.geometry.ids
    modes = []
    for j in np.argsort(np.abs(lam)):
        root = lam[j]
        if root.imag < -1e-9 * abs(root):
            continue   # the conjugate of a pair already listed
        wn = abs(root)
        shape = _real_shape(vec[:n, j])
        if root.imag > 1e-9 * wn:
            name = _mode_name(shape, mass_diag, ids)
            modes.append(Mode(name=name, undamped_hz=float(wn / (2 * np.pi)),
                              damped_hz=float(root.imag / (2 * np.pi)), damping_ratio=float(-root.real / wn)))
        else:
            name = f"{_mode_name(shape, mass_diag, ids)} (real root)"
            modes.append(Mode(name=name, undamped_hz=float(wn / (2 * np.pi)), damped_hz=0.0, damping_ratio=1.0))
    counts: dict[str, int] = {}
    named = []
    for mode in modes:
        counts[mode.name] = counts.get(mode.name, 0) + 1
        suffix = f" #{counts[mode.name]}" if counts[mode.name] > 1 else ""
        named.append(Mode(mode.name + suffix, mode.undamped_hz, mode.damped_hz, mode.damping_ratio))
    return named


def damped_eigenvalues(config: ProjectConfig) -> np.ndarray:
    """Eigenvalues of the linear passive vehicle's first-order system [1/s]."""
    a, _ = linear_passive_vehicle(config).state_space()
    return np.linalg.eigvals(a)


__all__ = ["LinearVehicle", "Mode", "damped_eigenvalues", "linear_passive_vehicle", "undamped_modes", "vehicle_modes"]
