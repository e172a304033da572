"""Shared helpers of the physics tests: scenarios built in code and short plant runs."""
from __future__ import annotations

import numpy as np

from vehicle_dcc.model.plant import Plant
from vehicle_dcc.model.road import RoadSpec
from vehicle_dcc.model.scenarios import Scenario


def scenario(components=(), *, speed_m_s=0.0, duration_s=2.0, name="test") -> Scenario:
    return Scenario(name=name, description="built by a test", speed_m_s=speed_m_s, duration_s=duration_s,
                    road=RoadSpec(components=tuple(components), resolution_m=0.01))


def run(plant: Plant, currents=None, *, steps=None, controller=None) -> dict[str, np.ndarray]:
    """Step ``plant`` to the end (or ``steps``), stacking log_row() values per key."""
    rows = []
    count = 0
    while not plant.finished and (steps is None or count < steps):
        rows.append(plant.log_row())
        if controller is not None:
            command = controller(plant)
        elif currents is None:
            command = np.zeros(plant.corners)
        else:
            command = currents
        plant.advance(command)
        count += 1
    return {key: np.array([row[key] for row in rows]) for key in rows[0]}
