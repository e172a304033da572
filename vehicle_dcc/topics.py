"""Topic names, node names and namespaces of the node graph: the one module that spells them.

Every topic name is relative (no leading ``/``), so ROS resolves it in the namespace of the node
that uses it: a graph started with ``__ns:=/truck2`` (``vehicle-dcc ... --namespace /truck2``)
publishes ``/truck2/corner/l1/pressure`` and never meets a truck in ``/truck1`` on the same domain.
In the root namespace the names resolve to what they always were (``/corner/l1/pressure``).

The IMU is ``imu/data``, REP 145's name for an IMU sample with orientation (``imu/data_raw`` is
the one without), which is what the plant's ``sensor_msgs/Imu`` carries: a ROS user's filters
and visualisers find it under the name they expect.

``clock`` is relative too: each truck has its own simulated time. A node with ``use_sim_time``
follows ``/clock`` (rclpy's time source spells it absolute), so the orchestrator remaps
``/clock:=clock`` for it (``clock_remap``); in the root namespace that is a no-op.
"""
from __future__ import annotations

import re

from .errors import ConfigError

CLOCK = "clock"
IMU = "imu/data"
BUS_STATISTICS = "bus_statistics"
# The simulator's per-step ground truth for reports from a bag; no prototype ECU has this topic.
PLANT_STATE = "plant/state"
# Low-rate progress of the plant (rosgraph_msgs/Clock, a few per wall second): what the orchestrator follows.
PLANT_PROGRESS = "plant/progress"
# The orchestrator's word to a plant holding before a kill fault's step (std_msgs/Int64, latched): every
# process fault up to this step has been carried out (docs/reliability.md, "Where a kill lands").
FAULTS_CARRIED_OUT = "faults/carried_out"
# The logger's flow-control report (std_msgs/Int64MultiArray): per step topic, the newest step written.
LOGGER_WRITTEN = "imu_logger/written"
# Names of the same topics in bags recorded before the names became relative (and the IMU imu/data):
# the bag readers look them up under these when the new name is absent.
LEGACY_NAMES = {IMU: "/imu"}

ROOT_NAMESPACE = "/"


def node_name_corner(corner: str) -> str:
    return f"corner_controller_{corner}"


PLANT_NODE = "plant_sim"
MPID_NODE = "mpid_controller"
LOGGER_NODE = "imu_logger"


def corner_pressure(corner: str) -> str:
    return f"corner/{corner}/pressure"


def corner_stroke(corner: str) -> str:
    return f"corner/{corner}/stroke"


def corner_valve_current(corner: str) -> str:
    return f"corner/{corner}/valve_current"


def corner_telemetry(corner: str) -> str:
    return f"corner/{corner}/telemetry"


def corner_stroke_reference(corner: str) -> str:
    return f"corner/{corner}/stroke_reference"


def corner_topics(corner: str) -> dict[str, str]:
    """Every topic of one corner, keyed by role."""
    return {
        "pressure": corner_pressure(corner),
        "stroke": corner_stroke(corner),
        "valve_current": corner_valve_current(corner),
        "telemetry": corner_telemetry(corner),
        "stroke_reference": corner_stroke_reference(corner),
    }


_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
MAX_NAMESPACE_LENGTH = 254  # rmw's limit on a namespace (RMW_NODE_NAME_MAX_NAME_LENGTH is 255 with the NUL)


def validate_namespace(namespace: str) -> str:
    """``namespace`` if it is a ROS 2 node namespace (absolute, tokens of letters, digits and ``_``
    not starting with a digit, no empty token, no trailing ``/`` but for the root), else a ConfigError
    naming it. ``truck2`` without the slash is refused, not guessed: a node's ``__ns`` must be absolute."""
    if not isinstance(namespace, str) or not namespace:
        raise ConfigError(f"namespace {namespace!r}: give an absolute ROS namespace such as /truck1 (or / for none)")
    if namespace == ROOT_NAMESPACE:
        return namespace
    problem = None
    if not namespace.startswith("/"):
        problem = "must start with /"
    elif namespace.endswith("/"):
        problem = "must not end with /"
    elif len(namespace) > MAX_NAMESPACE_LENGTH:
        problem = f"longer than {MAX_NAMESPACE_LENGTH} characters"
    else:
        for token in namespace[1:].split("/"):
            if not _TOKEN.fullmatch(token):
                problem = (f"token {token!r} is not a name (letters, digits and _, not starting with a digit)"
                           if token else "has an empty token (//)")
                break
    if problem:
        raise ConfigError(f"namespace {namespace!r}: {problem}; a ROS namespace looks like /truck1 or /fleet/truck_2")
    return namespace


def resolve(name: str, namespace: str = ROOT_NAMESPACE) -> str:
    """The fully qualified name of topic ``name`` for a node in ``namespace`` (absolute names stay)."""
    if name.startswith("/"):
        return name
    return f"{namespace.rstrip('/')}/{name}"


def relative(full_name: str, namespace: str = ROOT_NAMESPACE) -> str | None:
    """``full_name`` as this module spells it for ``namespace`` (the inverse of :func:`resolve`), or None
    for a name outside that namespace."""
    prefix = namespace.rstrip("/") + "/"
    return full_name[len(prefix):] if full_name.startswith(prefix) else None


def clock_remap(namespace: str) -> list[str]:
    """The ``--ros-args`` remapping that points a use_sim_time node's ``/clock`` at its truck's clock."""
    return [] if namespace == ROOT_NAMESPACE else ["-r", f"/clock:={resolve(CLOCK, namespace)}"]


def link_class(topic: str, architecture: str, namespace: str = ROOT_NAMESPACE) -> str:
    """Where a topic's traffic travels in the prototype.

    ``topic`` is a fully qualified name of a graph in ``namespace`` (or a name as spelt here).
    ``corner_local``: a corner's own sensors and valve, wired to its servo module.
    ``bus_control``: control-critical traffic on the shared vehicle bus (centralized references,
    and the IMU when a central controller depends on it).
    ``bus_monitoring``: traffic on the shared bus that no control loop depends on.
    ``infrastructure``: exists only because the truck is simulated on ROS (clock, ground truth).
    ``architecture`` is ``"dcc"`` or ``"centralized"``: only the centralized scheme controls from the IMU.
    """
    name = topic if not topic.startswith("/") else relative(topic, namespace)
    if name is None:
        return "bus_monitoring"  # not this truck's: nothing of its control
    if name in (IMU, LEGACY_NAMES[IMU].lstrip("/")) and architecture == "centralized":
        return "bus_control"
    if name in (PLANT_STATE, PLANT_PROGRESS, LOGGER_WRITTEN, CLOCK, FAULTS_CARRIED_OUT):
        return "infrastructure"
    if name.startswith("corner/"):
        role = name.rsplit("/", 1)[-1]
        if role in ("pressure", "stroke", "valve_current"):
            return "corner_local"
        if role == "stroke_reference":
            return "bus_control"
        return "bus_monitoring"
    return "bus_monitoring"
