"""imu_logger: the PC104 monitor stand-in. It records the IMU, every corner topic, the clock and
the telemetry into an MCAP bag (rosbag2 layout) from raw subscriptions, as rosbag2 records.

The bag's run metadata (the scenario's name and whole YAML, controller, every parameter, project
version) lets
``vehicle-dcc report`` and ``replay --verify-controller`` rebuild the run from the bag alone.
SIGTERM and Ctrl-C finish the file; a restarted logger starts a new ``<name>_<i>.mcap`` in the
same bag directory instead of overwriting.

It is part of the lockstep's flow control: it reads the step of every message it writes from the
bytes (vehicle_dcc.recording.completeness) and publishes on ``/imu_logger/written`` the newest step written
per step topic (``recording.step_topics``), at most every ``WRITTEN_REPORT_PERIOD_S``. The plant
does not run more than a few steps ahead of it, so a slow logger slows the run instead of losing
messages. Lockstep re-sends (the same fields as the message before; CDR padding may differ) are not
written twice.

It runs no executor: a wait-set loop (:meth:`ImuLoggerNode.spin`) wakes once per control step, on the
plant's ``/plant/state``, and takes every reader's waiting samples at once.

Run alone:  imu_logger --ros-args -p output:=out/bag -p scenario:=convex10 -p controller:=dcc
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import Int64MultiArray

from ... import topics
from ...errors import ConfigError, VehicleDccError
from ...params import node_local_specs
from ...recording import BagWriter, TopicSelection, run_metadata
from ...recording.completeness import message_step, same_message
from .common import declare_node_parameters, declare_project_parameters, period_ns, run_node
from .recording import RawTopicRecorder, default_record_topics, message_class, pack_written, step_topics
from .waitset import WaitSetLoop

DEFAULT_MAX_BAG_DURATION_S = node_local_specs("imu_logger")["max_bag_duration_s"].default
WRITTEN_REPORT_PERIOD_S = 0.005
WRITTEN_REPEAT_S = 0.1  # the report also goes out this often unchanged: a first one sent before the plant matched
# The longest the logger waits for the next /plant/state before it takes whatever else has come [s]: the
# messages of a step that arrive after its /plant/state (the corners' answers) wait at most this long when
# the plant stops sending (it waits for the logger, or the run is over).
PACE_TIMEOUT_S = WRITTEN_REPORT_PERIOD_S
# The report is a state (only the newest counts), so one sample of history is enough.
WRITTEN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)


def scenario_description(scenario: str) -> tuple[str, str]:
    """(name, whole YAML) of the run's scenario, for the bag; a label that names no scenario is kept as is.

    The orchestrator hands the logger the scenario file it wrote for the plant (a temporary path): the
    bag stores the scenario's own name and its full text instead, so it describes the run by itself and
    no temporary path ends up in reports or figure titles. A label that is no scenario (a bench
    recording's "bench") is stored as the name, with no YAML.
    """
    from ...model.scenarios import load_scenario, scenario_yaml  # noqa: PLC0415

    if not scenario:
        return "", ""
    try:
        loaded = load_scenario(scenario)
    except VehicleDccError:
        return scenario, ""
    return loaded.name, scenario_yaml(loaded)


class ImuLoggerNode(Node):
    def __init__(self) -> None:
        super().__init__(topics.LOGGER_NODE)
        self.config = declare_project_parameters(self, "imu_logger")
        own = declare_node_parameters(self, "imu_logger")   # params.NODE_LOCAL_PARAMETERS["imu_logger"]
        output, scenario, controller, regex = own.output, own.scenario, own.controller, own.topic_regex
        receive_time = own.receive_time
        self.stats_path = own.stats_file
        # As ros2 bag record --max-bag-duration / --max-bag-size: a long run goes into several files, which
        # also bounds the MCAP writer's memory (it indexes every chunk until its file is finished).
        max_duration_s, max_size = own.max_bag_duration_s, own.max_bag_size_bytes
        if Path(output).suffix == ".mcap" and max_duration_s == DEFAULT_MAX_BAG_DURATION_S and max_size == 0:
            max_duration_s = 0.0  # one file was asked for: the default split applies to bag directories
        if not output:
            raise ConfigError("output = '': give the bag directory to record into (-p output:=PATH)")
        selection = TopicSelection(regex=regex) if regex else TopicSelection()
        clock_topic = self.resolve_topic_name(topics.CLOCK) if receive_time == "clock" else None
        if clock_topic is not None and not selection.selects(clock_topic):
            raise ConfigError(f"receive_time = 'clock' needs {clock_topic} recorded, and topic_regex = {regex!r} "
                              "leaves it out")
        name, text = scenario_description(scenario)
        # the namespace says where the run's topics are in the bag (bag.bag_topic)
        extra = {"namespace": self.get_namespace(), **({"scenario_yaml": text} if text else {})}
        metadata = run_metadata(scenario=name, controller=controller, parameters=self.config.to_nested(), extra=extra)
        self.writer = BagWriter(Path(output), run_metadata=metadata, selection=selection,
                                max_file_duration_s=max_duration_s, max_file_bytes=max_size)
        record_types = default_record_topics(self.config.axles)
        self._period_ns = period_ns(self.config)
        # keyed by the fully qualified names the recorder writes (the node's namespace resolved)
        self._step_index = {self.resolve_topic_name(t): i for i, t in enumerate(step_topics(self.config.axles))}
        self._step_types = {self.resolve_topic_name(t): record_types[t] for t in step_topics(self.config.axles)}
        self._newest = [-1] * len(self._step_index)
        self._report_due = False
        self._last_report = 0.0
        self._warm_up()
        self.written_pub = self.create_publisher(Int64MultiArray, topics.LOGGER_WRITTEN, WRITTEN_QOS)
        self.recorder = RawTopicRecorder(self, self.writer, type_names=record_types, skip_repeats=True,
                                         on_written=self._on_written, is_repeat=self._is_repeat,
                                         step_of=self._step_of, clock_topic=clock_topic)
        self.get_logger().info(f"recording {len(self.recorder.subscribed_topics)} topics into "
                               f"{self.writer.file_path}")

    def _warm_up(self) -> None:
        """Do the one-time work of the first message of every recorded type now, before the logger joins
        the run: the type support loads, a serialize/deserialize round trip, the step and field readers.
        A logger starved of CPU (lowest priority beside busy loops) otherwise pays it while the lockstep
        waits for its first report, long enough to look dead."""
        from rclpy.serialization import serialize_message  # noqa: PLC0415

        for type_name in sorted(set(default_record_topics(self.config.axles).values())):
            cls = message_class(type_name)
            data = serialize_message(cls())
            copy = deserialize_message(data, cls)
            same_message(copy, cls())
            if type_name in self._step_types.values():
                try:
                    message_step(type_name, data, self._period_ns)
                except VehicleDccError:
                    pass  # an empty message may carry no step; the reader's code is loaded all the same

    def _step_of(self, topic: str, data: bytes) -> int | None:
        """The control step of a message on a step topic (None: not a step topic, or unreadable)."""
        type_name = self._step_types.get(topic)
        if type_name is None:
            return None
        try:
            return message_step(type_name, data, self._period_ns)
        except VehicleDccError as err:
            self.get_logger().error(f"{topic}: {err}", throttle_duration_sec=1.0)
            return None

    def _on_written(self, topic: str, data: bytes, step: int | None) -> None:
        if step is None:
            return
        i = self._step_index[topic]
        if step > self._newest[i]:
            self._newest[i] = step
            self._report_due = True

    def _is_repeat(self, topic: str, data: bytes, last: bytes) -> bool:
        """A message of the same step as the last one written (the recorder asks only then), with the same
        fields: a re-send whose CDR padding bytes differ. Deserialized only in that rare case."""
        type_name = self._step_types.get(topic)
        if type_name is None:
            return False
        cls = message_class(type_name)
        return same_message(deserialize_message(data, cls), deserialize_message(last, cls))

    def _report_written(self, now: float) -> float:
        """Send the report if it changed and the last one is WRITTEN_REPORT_PERIOD_S old, or unchanged
        every WRITTEN_REPEAT_S; returns how long from ``now`` until the next one may be due [s]."""
        since = now - self._last_report
        if (self._report_due and since >= WRITTEN_REPORT_PERIOD_S) or since >= WRITTEN_REPEAT_S:
            self._report_due = False
            self._last_report = now
            self.written_pub.publish(pack_written(self._newest))  # packed bytes (recording.pack_written)
            since = 0.0
        return (WRITTEN_REPORT_PERIOD_S if self._report_due else WRITTEN_REPEAT_S) - since

    def spin(self) -> None:
        """Record until shutdown on a :class:`~vehicle_dcc.ros.nodes.waitset.WaitSetLoop` (what ``main``
        runs): wake once per control step, on the plant's ``/plant/state`` (the last message the plant
        sends for a step), take every sample waiting in every recorded reader, then send the report if it
        is due. Without ``/plant/state`` among the recorded topics, or when it does not come for
        PACE_TIMEOUT_S (a plant that waits, the run's end), the wake-up is any sample or that timeout.

        Why not an executor: a recorded step brings 27 samples, and rclpy's EventsExecutor dispatches them
        one by one (py-spy of a recorded 30 s DCC run: its spin_once and the ``rclpy.ok()`` around it were
        54 % of the logger's Python thread, the recording itself 22 %). Why not a wait on every reader: a
        wait costs 25-45 µs of CPU however little is ready (rmw_wait, measured on 1 and 30 readers), and
        the samples of a step arrive in a dozen bursts; an empty take costs 0.4 µs. docs/recording.md
        "What the logger pays per message"."""
        loop = WaitSetLoop(self)
        recorder = self.recorder
        pace = recorder.subscription(self.resolve_topic_name(topics.PLANT_STATE))
        waited = (pace,) if pace is not None else recorder.subscriptions  # the latter: a live list
        wait = loop.wait
        take_all = recorder.take_all
        monotonic = time.monotonic
        timeout_s = 0.0
        while not loop.stopped:
            wait(waited, max(0, int(min(timeout_s, PACE_TIMEOUT_S) * 1e9)))
            take_all()
            timeout_s = self._report_written(monotonic())

    def close(self) -> None:
        stats = self.recorder.stats()
        self.recorder.close()
        if self.stats_path:
            Path(self.stats_path).write_text(json.dumps(stats, indent=2))


def main(args: list[str] | None = None) -> int:
    return run_node(ImuLoggerNode, args=args, loop=lambda node, _: node.spin(), executor_factory=None)


if __name__ == "__main__":
    sys.exit(main())
