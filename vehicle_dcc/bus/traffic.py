"""Message traffic of one run, classified by where it would travel in the prototype truck.

What it owns: turning per-topic counts (messages and serialized CDR payload bytes, as
``ros2 topic bw`` counts them) into rates and link-class sums, and the run entry of the
``bus-traffic`` JSON (issue 7 item 4). The link of a topic comes from
:func:`vehicle_dcc.topics.link_class`; ROS infrastructure topics (``/rosout``,
``/parameter_events``) and the simulation's ``/clock`` exist only because the truck is simulated
on a ROS graph, so they are reported as ``infrastructure`` and are in no bus sum.

Rates are per simulated second: the lockstep graph runs faster or slower than the wall clock,
while the truck's buses run in real time, so a count divided by the simulated duration is what
the vehicle would carry. Pure: no rclpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

from .. import topics
from ..architectures import BUS_SCHEMES
from ..errors import ConfigError

INFRASTRUCTURE_TOPICS = frozenset({"/rosout", "/parameter_events"})  # and the truck's clock: topics.link_class
LINKS = ("corner_local", "bus_control", "bus_monitoring", "infrastructure")


def classify(topic: str, architecture: str, namespace: str = topics.ROOT_NAMESPACE) -> str:
    """``corner_local``, ``bus_control``, ``bus_monitoring`` or ``infrastructure`` of a topic of the truck
    in ``namespace``."""
    if architecture not in BUS_SCHEMES:
        raise ConfigError(f"architecture = {architecture!r}: one of {', '.join(BUS_SCHEMES)}")
    if topic in INFRASTRUCTURE_TOPICS:
        return "infrastructure"
    return topics.link_class(topic, architecture, namespace)


@dataclass(frozen=True)
class TopicCount:
    """What a meter counted on one topic."""

    messages: int
    payload_bytes: int

    def __post_init__(self) -> None:
        if self.messages < 0 or self.payload_bytes < 0:
            raise ConfigError(f"traffic count {self}: counts cannot be negative")


def topic_traffic(counts: Mapping[str, TopicCount], architecture: str, duration_s: float,
                  topic_windows_s: Mapping[str, float] | None = None, *,
                  namespace: str = topics.ROOT_NAMESPACE) -> dict[str, dict]:
    """Per topic: link class, counts and rates over ``duration_s`` (simulated seconds).

    ``topic_windows_s`` gives a shorter window for a topic the meter joined late: its rate is its
    count over the part of the window it was subscribed for.
    """
    windows = dict(topic_windows_s or {})
    for name, window in [("traffic window", duration_s), *windows.items()]:
        if not (window > 0.0 and math.isfinite(window)):
            raise ConfigError(f"{name} = {window!r} s: must be positive and finite")
    return {
        topic: {
            "link": classify(topic, architecture, namespace),
            "messages": c.messages,
            "payload_bytes": c.payload_bytes,
            "window_s": windows.get(topic, duration_s),
            "messages_per_s": c.messages / windows.get(topic, duration_s),
            "bytes_per_s": c.payload_bytes / windows.get(topic, duration_s),
        }
        for topic, c in sorted(counts.items())
    }


def summarize(counts: Mapping[str, TopicCount], architecture: str, duration_s: float,
              topic_windows_s: Mapping[str, float] | None = None, *, namespace: str = topics.ROOT_NAMESPACE) -> dict:
    """The traffic part of one run entry: bus sums (control and monitoring) plus ``per_topic``.

    ``bus_*`` is everything on the shared vehicle bus (control + monitoring);
    ``control_bus_bytes_per_s`` is the part a control loop depends on.
    """
    per_topic = topic_traffic(counts, architecture, duration_s, topic_windows_s, namespace=namespace)

    def total(key: str, links: tuple[str, ...]) -> float:
        return sum(t[key] for t in per_topic.values() if t["link"] in links)

    bus = ("bus_control", "bus_monitoring")
    return {
        "architecture": architecture,
        "duration_s": duration_s,
        "bus_msgs_per_s": total("messages_per_s", bus),
        "bus_bytes_per_s": total("bytes_per_s", bus),
        "control_bus_msgs_per_s": total("messages_per_s", ("bus_control",)),
        "control_bus_bytes_per_s": total("bytes_per_s", ("bus_control",)),
        "monitoring_bus_bytes_per_s": total("bytes_per_s", ("bus_monitoring",)),
        "corner_local_bytes_per_s": total("bytes_per_s", ("corner_local",)),
        "infrastructure_bytes_per_s": total("bytes_per_s", ("infrastructure",)),
        "per_topic": per_topic,
    }


def counts_from_json(data: Mapping[str, Mapping[str, int]]) -> dict[str, TopicCount]:
    """Counts as a traffic meter writes them: ``{topic: {"messages": m, "payload_bytes": b}}``."""
    try:
        return {t: TopicCount(int(v["messages"]), int(v["payload_bytes"])) for t, v in data.items()}
    except (KeyError, TypeError, ValueError) as err:
        raise ConfigError(f"traffic counts: malformed entry ({err})") from err
