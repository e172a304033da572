"""Controllers: the per-corner DCC / servo cascade and the centralized M-PID (pure Python, no ROS).

:class:`CornerController` takes one corner's measurement and returns its valve command;
:class:`MpidController` takes the IMU sample and returns every corner's stroke reference. The ROS
nodes are thin wrappers over exactly these classes.
"""
from .cascade import CornerController
from .mpid import MpidController, ReferenceLatency, initial_reference

__all__ = ["CornerController", "MpidController", "ReferenceLatency", "initial_reference"]
