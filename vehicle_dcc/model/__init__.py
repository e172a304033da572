"""The vehicle and its world: the 9-DOF truck with its actuators, roads, scenarios and modes.

- :mod:`.plant`: :class:`Plant`, body, wheels, tires, electro-hydraulic actuators or the passive HPS;
- :mod:`.road`: ISO 8608 random roads, bumps, the triangular obstacle, blocks (:class:`RoadSpec`);
- :mod:`.scenarios`: a speed, a duration and a road from config/scenarios/ (:func:`load_scenario`);
- :mod:`.modes`: the linearised passive vehicle and its natural frequencies.

Pure numpy/numba; imports only the root kernel and, for the plant's ideal corner, control.ideal.
"""
from .plant import Plant
from .road import Road, RoadSpec
from .scenarios import Scenario, list_scenarios, load_scenario

__all__ = ["Plant", "Road", "RoadSpec", "Scenario", "list_scenarios", "load_scenario"]
