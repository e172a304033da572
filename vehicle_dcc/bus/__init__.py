"""The vehicle bus: what crosses it, how it is framed, what can go wrong on it, and who may send.

- :mod:`.can`: the prototype-style CAN mapping (DBC frames, frame lengths, bus load per axle count);
- :mod:`.traffic`: a run's message traffic classified by where it would travel in the truck;
- :mod:`.impairment`: delay, jitter and loss of samples on one stream (:class:`BusImpairment`);
- :mod:`.secoc`: SecOC-style authentication of stroke references (:class:`ReferenceVerifier`);
- :mod:`.netns`: per-run network namespaces, the ECUs as separate hosts on one link.

No rclpy: the ROS side (ros.nodes) uses these.
"""
from .impairment import BusImpairment
from .secoc import ReferenceVerifier, reference_mac

__all__ = ["BusImpairment", "ReferenceVerifier", "reference_mac"]
