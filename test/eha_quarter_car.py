"""A small, independent quarter-car with the paper's EHA (eqs. 2-3) for controller unit tests.

Written from the paper's equations (reading.md §1.3) separately from vehicle_dcc.plant so that
controller tests have a truth model that is not the code under test: one body share m_s on one
actuator, one wheel on its tire, flat road, pressures clamped to [min, supply], fixed-step RK4.
"""
from __future__ import annotations

import math

from vehicle_dcc.params import ProjectConfig
from vehicle_dcc.signals import CornerMeasurement


class EhaQuarterCar:
    def __init__(self, config: ProjectConfig, *, substeps: int = 20, body_force_n=None) -> None:
        a, v = config.actuator, config.vehicle
        self.a, self.v = a, v
        self.ms = v.corner_static_mass_kg
        self.mu = v.unsprung_mass_kg
        self.g = v.gravity_m_s2
        self.ts = config.simulation.control_period_s
        self.h = self.ts / substeps
        self.substeps = substeps
        weight = self.ms * self.g
        p1 = (weight + a.supply_pressure_pa * a.rod_area_m2) / (a.cap_area_m2 + a.rod_area_m2)
        self.state = [0.0, 0.0, 0.0, 0.0, p1, a.supply_pressure_pa - p1]  # zs, zs', zu, zu', P1, P2
        self.step = 0
        self.body_force_n = body_force_n or (lambda t: 0.0)

    def force(self, s=None) -> float:
        s = s or self.state
        return s[4] * self.a.cap_area_m2 - s[5] * self.a.rod_area_m2

    def _rhs(self, s, u, t):
        a, v = self.a, self.v
        zs, vs, zu, vu, p1, p2 = s
        p1 = min(max(p1, a.min_pressure_pa), a.supply_pressure_pa)
        p2 = min(max(p2, a.min_pressure_pa), a.supply_pressure_pa)
        dz, ddz = zs - zu, vs - vu
        kq, ps, pr = a.flow_gain_m3_s_a_sqrt_pa, a.supply_pressure_pa, a.return_pressure_pa
        if u >= 0.0:
            q1 = kq * u * math.sqrt(max(ps - p1, 0.0))
            q2 = kq * u * math.sqrt(max(p2 - pr, 0.0))
        else:
            q1 = kq * u * math.sqrt(max(p1 - pr, 0.0))
            q2 = kq * u * math.sqrt(max(ps - p2, 0.0))
        leak = a.leakage_m3_s_pa * (p1 - p2)
        dp1 = a.bulk_modulus_pa / (a.cap_volume_m3 + a.cap_area_m2 * dz) * (q1 - a.cap_area_m2 * ddz - leak)
        dp2 = a.bulk_modulus_pa / (a.rod_volume_m3 - a.rod_area_m2 * dz) * (-q2 + a.rod_area_m2 * ddz + leak)
        fu = p1 * a.cap_area_m2 - p2 * a.rod_area_m2 - self.ms * self.g
        tire = -v.tire_stiffness_n_m * zu - v.tire_damping_n_s_m * vu
        return [vs, (fu + self.body_force_n(t)) / self.ms, vu, (tire - fu) / self.mu, dp1, dp2]

    def measure(self) -> CornerMeasurement:
        s = self.state
        return CornerMeasurement(self.step, s[4], s[5], s[0] - s[2], s[1] - s[3])

    def advance(self, u: float) -> None:
        a = self.a
        h = self.h
        s = self.state
        t = self.step * self.ts
        for _ in range(self.substeps):
            k1 = self._rhs(s, u, t)
            k2 = self._rhs([x + 0.5 * h * k for x, k in zip(s, k1)], u, t + 0.5 * h)
            k3 = self._rhs([x + 0.5 * h * k for x, k in zip(s, k2)], u, t + 0.5 * h)
            k4 = self._rhs([x + h * k for x, k in zip(s, k3)], u, t + h)
            s = [x + h / 6.0 * (p + 2 * q + 2 * r + w) for x, p, q, r, w in zip(s, k1, k2, k3, k4)]
            s[4] = min(max(s[4], a.min_pressure_pa), a.supply_pressure_pa)
            s[5] = min(max(s[5], a.min_pressure_pa), a.supply_pressure_pa)
            t += h
        self.state = s
        self.step += 1
