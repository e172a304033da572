"""Recording ROS 2 topics into a bag as rosbag2 does: raw subscriptions, bytes straight to the writer.

:class:`RawTopicRecorder` is the glue the ``imu_logger`` node is a shell over: it subscribes with
``raw=True`` (the serialized CDR bytes, never deserialized), stamps each message with the node clock
at reception (rosbag2's ``recv_timestamp``), writes it into a :class:`vehicle_dcc.recording.BagWriter`, and
counts per topic what arrived and what was written. Offered QoS profiles are taken from the graph
when a topic's first message arrives, so the channel metadata says what the publishers offered.

``python -m vehicle_dcc.ros.nodes.recording OUTPUT [--topics ...] [--regex R]`` runs a standalone
recorder process (tests, bench, and anyone without ros2cli); SIGTERM and Ctrl-C finish the bag.
"""
from __future__ import annotations

import argparse
import importlib
import json
import signal
import struct
import sys
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ... import topics as topic_names
from ...corners import corner_ids
from ...errors import BagError
from ...recording import (PLANT_STATE_TOPIC, PLANT_STATE_TYPE, BagWriter, QosProfile, TopicSelection,
                          canonical_type_name, plant_state, split_type_name)

# What each recorded topic carries (the lead's topics.py names them; these are their types).
CORNER_ROLE_TYPES = {
    "pressure": "vehicle_dcc_msgs/msg/ChamberPressures",
    "stroke": "vehicle_dcc_msgs/msg/StrokeState",
    "valve_current": "vehicle_dcc_msgs/msg/ValveCommand",
    "telemetry": "vehicle_dcc_msgs/msg/CornerTelemetry",
    "stroke_reference": "vehicle_dcc_msgs/msg/StrokeReference",
}
GLOBAL_TOPIC_TYPES = {
    topic_names.IMU: "sensor_msgs/msg/Imu",
    topic_names.CLOCK: "rosgraph_msgs/msg/Clock",
    topic_names.BUS_STATISTICS: "vehicle_dcc_msgs/msg/BusStatistics",
    PLANT_STATE_TOPIC: PLANT_STATE_TYPE,  # the plant's per-step record (log row + applied commands)
}


def message_class(type_name: str) -> type:
    """The generated Python class of ``pkg/msg/Type`` (rosidl_runtime_py is not among the wheels)."""
    package, name = split_type_name(type_name)
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError) as err:
        raise BagError(f"message type {type_name!r} is not installed in this environment ({err})") from err


def default_record_topics(axles: int = 3) -> dict[str, str]:
    """The default recording: IMU, clock, bus statistics, plant state and every corner topic, with types."""
    chosen = dict(GLOBAL_TOPIC_TYPES)
    for corner in corner_ids(axles):
        for role, topic in topic_names.corner_topics(corner).items():
            chosen[topic] = CORNER_ROLE_TYPES[role]
    return chosen


def step_topics(axles: int = 3) -> list[str]:
    """The recorded topics that carry one message per control step, in the order of the logger's
    flow-control report (``topics.LOGGER_WRITTEN``): plant and logger agree on it through this function."""
    from ...recording.completeness import STEP_TYPES  # noqa: PLC0415

    return sorted(t for t, ty in default_record_topics(axles).items() if ty in STEP_TYPES)


# The logger's flow-control report (topics.LOGGER_WRITTEN, std_msgs/Int64MultiArray: no layout
# dimensions, data_offset 0, the newest step written per step topic) as CDR bytes, packed and read with
# struct: the logger sends it up to 200 times a second and the plant reads every one, and as a message
# object it cost the logger about 130 µs of CPU a report (test_recording_report.py checks the bytes
# against rclpy's serialization both ways).
_WRITTEN_HEAD = struct.Struct("<4sIII")  # encapsulation, dim count, data_offset, data count
_CDR_LE = b"\x00\x01\x00\x00"
_CLOCK_STAMP = struct.Struct("<iI")


def pack_written(newest) -> bytes:
    """The report of ``newest`` (steps per step topic) as the CDR rclpy sends for an Int64MultiArray."""
    n = len(newest)
    # the int64 sequence is 8-aligned from the payload start: 4 bytes of padding after its count
    return _WRITTEN_HEAD.pack(_CDR_LE, 0, 0, n) + (b"\x00" * 4 if n else b"") + struct.pack(f"<{n}q", *newest)


def read_written(data: bytes) -> list[int]:
    """The steps of a report as packed by :func:`pack_written` or serialized by rclpy (any padding bytes).

    Raises ValueError naming what is wrong with a report that is not one."""
    if len(data) < _WRITTEN_HEAD.size or data[1] != 1:
        raise ValueError(f"a report of {len(data)} bytes is not little-endian CDR")
    _, dims, _, n = _WRITTEN_HEAD.unpack_from(data, 0)
    if dims != 0:
        raise ValueError(f"a report with {dims} layout dimensions (expected none)")
    start = _WRITTEN_HEAD.size + (4 if n else 0)
    if len(data) < start + 8 * n:
        raise ValueError(f"a report of {len(data)} bytes cannot hold its {n} steps")
    return list(struct.unpack_from(f"<{n}q", data, start))


def plant_state_message(step: int, row, commands, corner_ids, stamp=(0, 0)):
    """The ``/plant/state`` message of one step as a vehicle_dcc_msgs/PlantState object, field by field
    (the field names: :mod:`vehicle_dcc.recording.plant_state`). ``plant_sim`` publishes the same message as
    bytes packed by :func:`vehicle_dcc.recording.plant_state.pack` (faster); tests check one against the other."""
    from vehicle_dcc_msgs.msg import CornerState, PlantState  # noqa: PLC0415

    msg = PlantState(step=int(step), time=float(row[plant_state.TIME_FIELD[0]]), commanded=commands is not None)
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp[0]), int(stamp[1])
    msg.header.frame_id = plant_state.FRAME_ID
    for key, name in plant_state.BODY_FIELDS:
        setattr(msg.body, name, float(row[key]))
    corners = []
    for i, corner in enumerate(corner_ids):
        c = CornerState(id=corner)
        for key, name in plant_state.CORNER_FIELDS:
            setattr(c, name, float(row[key][i]))
        if commands is not None:
            for _, attr, name in plant_state.COMMAND_FIELDS:
                value = getattr(commands[i], attr)
                setattr(c, name, bool(value) if name in ("saturated", "fallback") else
                        int(value) if name == "faults" else float(value))
        corners.append(c)
    msg.corners = corners
    return msg


def project_writer_qos(topic: str, namespace: str = topic_names.ROOT_NAMESPACE) -> QoSProfile | None:
    """The QoS this project's own nodes create the writers of ``topic`` with; None for any other topic.

    ``topic`` is a fully qualified name of a run in ``namespace`` (as the graph and the bag show it), or
    a name as vehicle_dcc.topics spells it."""
    from .common import BUS_STATISTICS_QOS, CLOCK_QOS, CONTROL_QOS  # noqa: PLC0415

    name = topic_names.relative(topic, namespace) if topic.startswith("/") else topic
    if name is None:
        return None
    if name in (topic_names.CLOCK, topic_names.PLANT_PROGRESS):
        return CLOCK_QOS
    if name == topic_names.BUS_STATISTICS:
        return BUS_STATISTICS_QOS
    if name in (topic_names.IMU, PLANT_STATE_TOPIC):
        return CONTROL_QOS
    parts = name.split("/")
    if len(parts) == 3 and parts[0] == "corner" and parts[2] in CORNER_ROLE_TYPES:
        return CONTROL_QOS
    return None


def qos_from_rclpy(profile: QoSProfile, writer: QoSProfile | None = None) -> QosProfile:
    """rclpy's QoSProfile (as the graph reports a publisher's offer) in rosbag2's vocabulary.

    DDS discovery does not carry a writer's history kind and depth (they are local to the writer), so
    the graph reports ``history: unknown, depth: 0`` for every remote publisher, and rosbag2 stores
    just that. For the topics of this project's own nodes the writer's QoS is known (``writer``, from
    :func:`project_writer_qos`): its history and depth replace the unknown ones, so metadata.yaml says
    what the writers really offer. Everything else (reliability, durability, deadlines, liveliness)
    comes from the graph as it is.
    """
    def duration(d) -> tuple[int, int]:
        return divmod(int(d.nanoseconds), 1_000_000_000)

    history, depth = profile.history, int(profile.depth)
    if writer is not None and history in (HistoryPolicy.UNKNOWN, HistoryPolicy.SYSTEM_DEFAULT):
        history, depth = writer.history, int(writer.depth)
    return QosProfile(
        history=history.name.lower(), depth=depth,
        reliability=profile.reliability.name.lower(), durability=profile.durability.name.lower(),
        deadline=duration(profile.deadline), lifespan=duration(profile.lifespan),
        liveliness=profile.liveliness.name.lower(),
        liveliness_lease_duration=duration(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


def subscription_qos(offers: list[QoSProfile], depth: int) -> QoSProfile:
    """What to request so every offer matches (rosbag2's adapt_request_to_offers): reliable only if all
    publishers are, transient-local only if all are. With no publisher yet: reliable, volatile."""
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    transient = bool(offers) and all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)


def new_graph_topics(node: Node, known) -> list[tuple[str, str]]:
    """(topic, type) of every topic ``node``'s graph shows that is not in ``known`` (first type listed)."""
    return [(topic, canonical_type_name(types[0])) for topic, types in node.get_topic_names_and_types()
            if topic not in known and types]


def subscribe_raw(node: Node, topic: str, type_name: str, callback, depth: int):
    """A subscription to ``topic`` that hands ``callback`` the serialized bytes, with a QoS every current
    publisher's offer matches; returns it and those offers."""
    offers = [info.qos_profile for info in node.get_publishers_info_by_topic(topic)]
    subscription = node.create_subscription(message_class(type_name), topic, callback,
                                            subscription_qos(offers, depth), raw=True)
    return subscription, offers


class RawTopicRecorder:
    """Records topics of ``node``'s graph into ``writer`` without deserializing a single message.

    ``topics``: topic names to record; ``type_names`` maps topic -> type (``pkg/msg/Type``) for those
    known in advance, which are subscribed at once. Topics without a type, and, with ``discover=True``,
    every graph topic ``writer.selection`` selects, are subscribed as soon as the graph shows them
    (checked every ``discovery_period_s``). ``depth`` is the subscription history: deep, so a
    250 Hz burst never overruns the reader while the executor is busy.
    ``message_info=True`` stores the publisher's source timestamp as publish time and its sequence
    number; it needs an executor that passes message info (SingleThreadedExecutor, not EventsExecutor
    of this rclpy); without it publish time = receive time, as rosbag2 before Jazzy wrote.
    ``skip_repeats=True`` does not write a message equal to the one written just before on the same
    topic: a lockstep re-send (the plant re-sends a step until every controller answered, a
    controller re-sends its answer to it), counted per topic as ``repeats``. Equal means the same
    bytes, or ``is_repeat(topic, data, last_data)`` says so (the same fields with other CDR padding).
    ``step_of(topic, data)`` is the control step of a message (None: the topic has none); it is read
    once per message, and ``is_repeat`` is asked only about a message of the same step as the last one
    written (a message of another step is never a re-send). ``on_written(topic, data, step)`` is called
    after each message is written (imu_logger's flow control counts its step there).

    ``clock_topic`` (a ``rosgraph_msgs/Clock`` topic among those recorded): receive times are the
    simulated time of the newest message on it, read from its bytes as it is recorded, which is what
    the node clock says under ``use_sim_time``, without the time source's own /clock subscription
    (one more delivery a step, deserialized into a message object). Before the first one: 0, as
    under ``use_sim_time``.

    The per-message path is what a recorded run pays 27 times a step, so it does only that: one step
    read, one comparison, one clock read (straight from the clock's handle: ``Clock.now()`` builds a
    ``Time`` object, about 4x the cost), one write.
    """

    def __init__(self, node: Node, writer: BagWriter, topics: Iterable[str] = (),
                 type_names: Mapping[str, str] | None = None, *, depth: int = 1000, discover: bool = False,
                 discovery_period_s: float = 0.5, message_info: bool = False, skip_repeats: bool = False,
                 on_written: Callable[[str, bytes, int | None], None] | None = None,
                 is_repeat: Callable[[str, bytes, bytes], bool] | None = None,
                 step_of: Callable[[str, bytes], int | None] | None = None,
                 clock_topic: str | None = None) -> None:
        self.node = node
        self.clock_topic = node.resolve_topic_name(clock_topic) if clock_topic else None
        self._sim_now_ns = 0  # with clock_topic: the newest simulated time received
        self.skip_repeats = skip_repeats
        self.on_written = on_written
        self.is_repeat = is_repeat
        self.step_of = step_of
        self.repeats: dict[str, int] = {}
        self._last_data: dict[str, tuple[bytes, int | None]] = {}  # per topic: last written bytes, their step
        self.writer = writer
        self.depth = depth
        self.message_info = message_info
        # Fully qualified names (the node's namespace and remappings applied), as the graph shows them and
        # as rosbag2 writes them: a namespaced truck's bag holds /truck2/corner/l1/pressure.
        self.type_names = {node.resolve_topic_name(t): canonical_type_name(ty) for t, ty in (type_names or {}).items()}
        self.wanted = [node.resolve_topic_name(t) for t in topics]
        for topic in self.type_names:
            if topic not in self.wanted:
                self.wanted.append(topic)
        self.received: dict[str, int] = {}
        self.written: dict[str, int] = {}
        self.failed: dict[str, int] = {}
        self._subscriptions: dict[str, object] = {}
        # per subscription handle pointer: (take, message class, callback); what take_all drains
        self._takers: dict[int, tuple] = {}
        self._subscription_list: list = []
        self._declared: set[str] = set()
        self._discover = discover
        for topic in self.wanted:
            if topic in self.type_names:
                self._subscribe(topic, self.type_names[topic])
        if discover or any(t not in self.type_names for t in self.wanted):
            self._discover_timer = node.create_timer(discovery_period_s, self.discover_topics)
            self.discover_topics()

    @property
    def subscribed_topics(self) -> list[str]:
        return sorted(self._subscriptions)

    def discover_topics(self) -> None:
        """Subscribe to graph topics that are wanted (or selected, with discover=True) and not yet recorded."""
        for topic, type_name in new_graph_topics(self.node, self._subscriptions):
            if topic in self.wanted or (self._discover and self.writer.selection.selects(topic)):
                self._subscribe(topic, type_name)

    def _subscribe(self, topic: str, type_name: str) -> None:
        if not self.writer.selection.selects(topic):
            return
        offers: list = []  # filled by subscribe_raw below, before any message can arrive
        self.type_names[topic] = type_name
        self.received[topic] = 0
        self.written[topic] = 0
        self.failed[topic] = 0
        self.repeats[topic] = 0
        clock = self.node.get_clock()
        writer = self.writer

        def declare_once() -> None:
            if topic not in self._declared:
                ours = project_writer_qos(topic, self.node.get_namespace())
                offered = [qos_from_rclpy(info.qos_profile, ours)
                           for info in self.node.get_publishers_info_by_topic(topic)] or [
                    qos_from_rclpy(o, ours) for o in offers]
                writer.add_topic(topic, type_name, offered_qos=offered or (QosProfile(),))
                self._declared.add(topic)

        clock_handle = clock.handle
        is_clock = topic == self.clock_topic
        node_time = self.clock_topic is None
        step_of, is_repeat, on_written = self.step_of, self.is_repeat, self.on_written
        last_data, received, written, repeats = self._last_data, self.received, self.written, self.repeats

        def same_step(a: int | None, b: int | None) -> bool:
            # without step_of every message may be a re-send; with it, only one of the same readable step
            return step_of is None or (a is not None and a == b)

        def store(data: bytes, publish_ns: int | None, sequence: int) -> None:
            received[topic] += 1
            if is_clock and len(data) >= 12:
                sec, nanosec = _CLOCK_STAMP.unpack_from(data, 4)  # rosgraph_msgs/Clock: the stamp after encapsulation
                self._sim_now_ns = sec * 1_000_000_000 + nanosec
            step = step_of(topic, data) if step_of is not None else None
            if self.skip_repeats:
                last = last_data.get(topic)
                if last is not None and (last[0] == data or (is_repeat is not None and same_step(step, last[1]) and
                                                             is_repeat(topic, data, last[0]))):
                    repeats[topic] += 1
                    return
                last_data[topic] = (data, step)
            try:
                if topic not in self._declared:
                    declare_once()
                receive_ns = clock_handle.get_now().nanoseconds if node_time else self._sim_now_ns
                writer.write(topic, data, receive_ns, publish_ns, sequence)
            except BagError as err:
                self.failed[topic] += 1
                self.node.get_logger().error(f"lost a message on {topic}: {err}")
                return
            written[topic] += 1
            if on_written is not None:
                on_written(topic, data, step)

        if self.message_info:
            def callback(data: bytes, info: dict) -> None:
                store(data, info.get("source_timestamp"), info.get("publication_sequence_number") or 0)
        else:
            def callback(data: bytes) -> None:
                store(data, None, self.received[topic])

        subscription, found = subscribe_raw(self.node, topic, type_name, callback, self.depth)
        self._subscriptions[topic] = subscription
        self._subscription_list.append(subscription)
        offers.extend(found)
        handle = subscription.handle
        self._takers[handle.pointer] = (handle.take_message, subscription.msg_type, callback)

    @property
    def subscriptions(self) -> list:
        """The recorder's subscriptions, a list that grows as topics are subscribed (a wait-set loop waits
        on them, then calls :meth:`take_all`)."""
        return self._subscription_list

    def subscription(self, topic: str):
        """The subscription to the fully qualified ``topic``, or None if it is not recorded."""
        return self._subscriptions.get(topic)

    def take_all(self) -> None:
        """Take and record every sample waiting in every subscription, each reader until it is empty:
        one wake-up of a wait-set loop records everything that has arrived since the last one.

        The same per-message path as under an executor (the subscription's callback), without the
        executor's dispatch per message; an empty reader costs one take (0.4 µs). Each sample comes with
        its message info, so ``message_info`` gives publish times here too."""
        with_info = self.message_info
        for take, cls, callback in self._takers.values():
            if with_info:
                while (taken := take(cls, True)) is not None:
                    callback(*taken)
            else:
                while (taken := take(cls, True)) is not None:
                    callback(taken[0])

    def publisher_counts(self) -> dict[str, int]:
        return {t: self.node.count_publishers(t) for t in self._subscriptions}

    def stats(self) -> dict[str, dict[str, int]]:
        """Per topic: messages received by the subscription, written to the bag, lost in the writer, and
        lockstep re-sends not written (``received = written + failed + repeats``)."""
        return {t: {"received": self.received[t], "written": self.written[t], "failed": self.failed[t],
                    "repeats": self.repeats[t]}
                for t in sorted(self._subscriptions)}

    def close(self) -> None:
        """Stop receiving (destroy the subscriptions) and finish the bag."""
        self._takers.clear()
        self._subscription_list.clear()
        for sub in self._subscriptions.values():
            self.node.destroy_subscription(sub)
        self.writer.close()


# --------------------------------------------------------------------------- standalone recorder process

def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m vehicle_dcc.ros.nodes.recording", description=__doc__)
    parser.add_argument("output", type=Path, help="bag directory (a new <name>_<i>.mcap per start) or file.mcap")
    parser.add_argument("--topics", nargs="*", default=None,
                        help="topics to record (default: IMU, clock, bus statistics, every corner topic)")
    parser.add_argument("--regex", default=None, help="also record every graph topic whose name fully matches")
    parser.add_argument("--exclude-regex", default=None, help="never record topics whose name fully matches")
    parser.add_argument("--axles", type=int, default=3, help="axle count for the default topics")
    parser.add_argument("--executor", choices=("single", "events"), default="events",
                        help="events (default): rclpy EventsExecutor, zero drops at 6500 msg/s here, publish time = receive time; "
                             "single: SingleThreadedExecutor with message info (publisher source timestamps), dropped ~3 %% at full rate")
    parser.add_argument("--stats-file", type=Path, default=None,
                        help="write per-topic received/written counts as JSON here on exit")
    parser.add_argument("--metadata-json", default=None, help="run metadata (JSON object of strings)")
    parser.add_argument("--max-bag-duration", type=float, default=0.0, metavar="S",
                        help="start the bag's next file after S seconds of receive time (0: never)")
    parser.add_argument("--max-bag-size", type=int, default=0, metavar="BYTES",
                        help="start the bag's next file once the open one reaches BYTES (0: no limit)")
    parser.add_argument("--ready-file", type=Path, default=None,
                        help="created once every typed topic is subscribed (for scripts that wait on it)")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args_all = sys.argv[1:] if argv is None else argv
    ros_args = []
    if "--ros-args" in args_all:
        i = args_all.index("--ros-args")
        args_all, ros_args = args_all[:i], args_all[i:]
    args = _parse(args_all)
    rclpy.init(args=["recording", *ros_args])
    # SIGTERM ends the spin like Ctrl-C does, so the finally-block below finishes the bag.
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    node = rclpy.create_node("recorder")
    # the default topics in this node's namespace (``-r __ns:=/truck2``), fully qualified
    known = {node.resolve_topic_name(t): ty for t, ty in default_record_topics(args.axles).items()}
    if args.topics is None:
        type_names = known
        wanted = list(type_names)
    else:
        wanted = [node.resolve_topic_name(t) for t in args.topics]
        type_names = {t: known[t] for t in wanted if t in known}
    metadata = json.loads(args.metadata_json) if args.metadata_json else None
    recorder = None
    code = 0
    try:
        writer = BagWriter(args.output, run_metadata=metadata,
                           selection=TopicSelection(names=tuple(wanted) if args.regex else (),
                                                    regex=args.regex, exclude_regex=args.exclude_regex),
                           max_file_duration_s=args.max_bag_duration, max_file_bytes=args.max_bag_size)
        recorder = RawTopicRecorder(node, writer, wanted, type_names, discover=args.regex is not None,
                                    message_info=args.executor == "single")
        if args.executor == "events":
            from rclpy.experimental import EventsExecutor  # noqa: PLC0415

            executor = EventsExecutor()
        else:
            from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415

            executor = SingleThreadedExecutor()
        executor.add_node(node)
        if args.ready_file is not None:
            args.ready_file.write_text(" ".join(recorder.subscribed_topics))
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except BagError as err:
        print(f"recording: error: {err}", file=sys.stderr)
        code = 2
    finally:
        if recorder is not None:
            recorder.close()
            if args.stats_file is not None:
                args.stats_file.write_text(json.dumps({"file": str(recorder.writer.file_path),
                                                       "topics": recorder.stats()}, indent=1))
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
