"""Counts every message of a run per topic: messages and serialized CDR payload bytes.

:class:`TrafficMeter` attaches to any node: it subscribes with ``raw=True`` (the bytes as they
crossed DDS, never deserialized; their length is what ``ros2 topic bw`` counts) to the topics it
is given at once, and to every further topic as soon as the graph shows it (checked every
``discovery_period_s``). It is the meter of ``vehicle-dcc bus-traffic``; the pure counting and
classification live in :mod:`vehicle_dcc.bus.traffic`.

``python -m vehicle_dcc.ros.nodes.traffic_meter --output counts.json [--axles N]`` runs a standalone
meter process: it pre-subscribes to the run's known topics, writes ``--ready-file`` once they are
subscribed, optionally publishes ``/bus_statistics`` every ``--statistics-period`` seconds, and
writes the counts on SIGTERM or Ctrl-C.
"""
from __future__ import annotations

import argparse
import json
import signal
import struct
import sys
import time
from collections.abc import Iterable, Mapping
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from ... import topics as topic_names
from ...bus.traffic import TopicCount, summarize
from ...errors import ConfigError
from ...params import node_local_specs
from ...recording import canonical_type_name
from .common import BUS_STATISTICS_QOS, make_executor
from .recording import default_record_topics, new_graph_topics, subscribe_raw

# The meter's own output is not part of the traffic it measures.
OWN_TOPICS = frozenset({topic_names.BUS_STATISTICS})


def leading_stamp_s(data: bytes) -> float | None:
    """The time stamp a serialized message starts with, without deserializing it.

    Every message of the graph begins with a ``builtin_interfaces/Time`` (a std_msgs/Header's
    stamp, Clock's clock, Log's stamp): int32 sec and uint32 nanosec right after the 4-byte CDR
    encapsulation header, whose second byte says the byte order (1: little endian).
    """
    if len(data) < 12:
        return None
    order = "<" if data[1] == 1 else ">"
    sec, nanosec = struct.unpack_from(f"{order}iI", data, 4)
    return sec + nanosec * 1e-9


class TrafficMeter:
    """Per-topic message and byte counts of everything ``node`` can see on the graph.

    ``window_start_s``/``window_end_s``: only messages stamped in [start, end) (simulated time) are
    counted; the others are counted apart (``warmup_messages``). A topic discovered late then still gives a full
    count over the window, and ``first_stamp_s`` shows whether it was subscribed in time.
    """

    def __init__(self, node: Node, type_names: Mapping[str, str] | None = None, *, discover: bool = True,
                 exclude: Iterable[str] = OWN_TOPICS, depth: int = 1000, discovery_period_s: float = 0.1,
                 window_start_s: float = 0.0, window_end_s: float = float("inf")) -> None:
        self.node = node
        self.depth = depth
        self.exclude = frozenset(exclude)
        self.window_start_s = window_start_s
        self.window_end_s = window_end_s
        self.messages: dict[str, int] = {}
        self.payload_bytes: dict[str, int] = {}
        self.warmup_messages: dict[str, int] = {}
        self.first_stamp_s: dict[str, float | None] = {}
        self._subscriptions: dict[str, object] = {}
        self.first_receive_s: float | None = None
        self.last_receive_s: float | None = None
        # This truck's topics only: under a namespace, another truck on the domain is not this bus's traffic.
        self.namespace = node.get_namespace()
        self.exclude = frozenset(node.resolve_topic_name(t) for t in self.exclude)
        for topic, type_name in (type_names or {}).items():
            self._subscribe(node.resolve_topic_name(topic), canonical_type_name(type_name))
        if discover:
            self._timer = node.create_timer(discovery_period_s, self.discover_topics)
            self.discover_topics()

    @property
    def subscribed_topics(self) -> list[str]:
        return sorted(self._subscriptions)

    def discover_topics(self) -> None:
        for topic, type_name in new_graph_topics(self.node, self._subscriptions):
            ours = self.namespace == topic_names.ROOT_NAMESPACE or topic_names.relative(topic, self.namespace) is not None
            if topic not in self.exclude and ours:
                self._subscribe(topic, type_name)

    def _subscribe(self, topic: str, type_name: str) -> None:
        if topic in self._subscriptions or topic in self.exclude:
            return
        self.messages[topic] = 0
        self.payload_bytes[topic] = 0
        self.warmup_messages[topic] = 0
        self.first_stamp_s[topic] = None

        def count(data: bytes) -> None:
            now = time.monotonic()
            if self.first_receive_s is None:
                self.first_receive_s = now
            self.last_receive_s = now
            stamp = leading_stamp_s(data)
            if stamp is not None:
                if self.first_stamp_s[topic] is None or stamp < self.first_stamp_s[topic]:
                    self.first_stamp_s[topic] = stamp
                if not self.window_start_s <= stamp < self.window_end_s:
                    self.warmup_messages[topic] += 1
                    return
            self.messages[topic] += 1
            self.payload_bytes[topic] += len(data)

        self._subscriptions[topic], _ = subscribe_raw(self.node, topic, type_name, count, self.depth)

    def counts(self) -> dict[str, TopicCount]:
        return {t: TopicCount(self.messages[t], self.payload_bytes[t]) for t in sorted(self._subscriptions)}

    def as_json(self) -> dict:
        return {t: {"messages": c.messages, "payload_bytes": c.payload_bytes,
                    "warmup_messages": self.warmup_messages[t], "first_stamp_s": self.first_stamp_s[t]}
                for t, c in self.counts().items()}

    def close(self) -> None:
        for sub in self._subscriptions.values():
            self.node.destroy_subscription(sub)
        self._subscriptions.clear()


def bus_statistics_message(meter: TrafficMeter, architecture: str, window_s: float, stamp) -> object:
    """A ``vehicle_dcc_msgs/BusStatistics`` of the counts so far over ``window_s``."""
    from vehicle_dcc_msgs.msg import BusStatistics, TopicTraffic  # noqa: PLC0415

    summary = summarize(meter.counts(), architecture, window_s, namespace=meter.namespace)
    msg = BusStatistics(window=float(window_s), bus_messages_per_second=summary["bus_msgs_per_s"],
                        bus_bytes_per_second=summary["bus_bytes_per_s"],
                        control_bus_bytes_per_second=summary["control_bus_bytes_per_s"])
    msg.header.stamp = stamp
    for topic, t in summary["per_topic"].items():
        msg.topics.append(TopicTraffic(topic=topic, link=t["link"], messages=t["messages"],
                                       payload_bytes=t["payload_bytes"], messages_per_second=t["messages_per_s"],
                                       bytes_per_second=t["bytes_per_s"]))
    return msg


def _parse(argv: list[str]) -> argparse.Namespace:
    """The options of params.NODE_LOCAL_PARAMETERS["traffic_meter"] (``window_start`` is ``--window-start``),
    each checked by its spec: a bad value is one line naming it (exit status 2)."""
    parser = argparse.ArgumentParser(prog="python -m vehicle_dcc.ros.nodes.traffic_meter", description=__doc__)
    specs = node_local_specs("traffic_meter")
    for name, spec in specs.items():
        unit = f" [{spec.unit}]" if spec.unit else ""
        bounds = f" ({spec.range_text()})" if spec.range_text() and not spec.choices else ""
        parser.add_argument("--" + name.replace("_", "-"), type=spec.kind, default=spec.default,
                            choices=spec.choices, required=name == "output", help=spec.description + unit + bounds)
    args = parser.parse_args(argv)
    try:
        for name, spec in specs.items():
            setattr(args, name, spec.check(getattr(args, name)))
    except ConfigError as err:
        parser.error(str(err))
    args.output = Path(args.output)
    args.ready_file = Path(args.ready_file) if args.ready_file else None
    return args


def main(argv: list[str] | None = None) -> int:
    args_all = sys.argv[1:] if argv is None else argv
    ros_args: list[str] = []
    if "--ros-args" in args_all:
        i = args_all.index("--ros-args")
        args_all, ros_args = args_all[:i], args_all[i:]
    args = _parse(args_all)
    rclpy.init(args=["traffic_meter", *ros_args])
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = rclpy.create_node("traffic_meter", enable_rosout=False, start_parameter_services=False)
    meter = TrafficMeter(node, default_record_topics(args.axles), window_start_s=args.window_start,
                         window_end_s=args.window_end)
    started = time.monotonic()
    if args.statistics_period > 0.0:
        from vehicle_dcc_msgs.msg import BusStatistics  # noqa: PLC0415

        pub = node.create_publisher(BusStatistics, topic_names.BUS_STATISTICS, BUS_STATISTICS_QOS)
        node.create_timer(args.statistics_period, lambda: pub.publish(bus_statistics_message(
            meter, args.architecture, max(time.monotonic() - started, 1e-9), node.get_clock().now().to_msg())))
    # A lockstep graph runs faster than real time: 25 topics at several hundred steps/s. The
    # EventsExecutor keeps up where the SingleThreadedExecutor fell behind and lost samples.
    executor = make_executor()
    executor.add_node(node)
    if args.ready_file is not None:
        args.ready_file.write_text(" ".join(meter.subscribed_topics))
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        args.output.write_text(json.dumps({
            "topics": meter.as_json(),
            "receive_span_s": (meter.last_receive_s - meter.first_receive_s) if meter.first_receive_s else 0.0,
        }, indent=1))
        meter.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
