"""imu_logger: the PC104 monitor stand-in. It records the IMU, every corner topic, the clock and
the telemetry into an MCAP bag (rosbag2 layout) from raw subscriptions, as rosbag2 records.

The bag's run metadata (scenario, controller, every parameter, project version) lets
``vehicle-dcc report`` and ``replay --verify-controller`` rebuild the run from the bag alone.
SIGTERM and Ctrl-C finish the file; a restarted logger starts a new ``<name>_<i>.mcap`` in the
same bag directory instead of overwriting.

Run alone:  imu_logger --ros-args -p output:=out/bag -p scenario:=convex10 -p controller:=dcc
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from rclpy.node import Node

from .. import topics
from ..bag import BagWriter, TopicSelection, run_metadata
from ..errors import ConfigError
from .common import declare, declare_project_parameters, run_node
from .recording import RawTopicRecorder, default_record_topics


DEFAULT_MAX_BAG_DURATION_S = 600.0


class ImuLoggerNode(Node):
    def __init__(self) -> None:
        super().__init__(topics.LOGGER_NODE)
        self.config = declare_project_parameters(self)
        output = declare(self, "output", "", "bag directory (or file.mcap) to record into")
        scenario = declare(self, "scenario", "", "scenario of the run, stored in the bag's metadata")
        controller = declare(self, "controller", "", "controller of the run, stored in the bag's metadata")
        regex = declare(self, "topic_regex", "", "record only topics whose full name matches (empty: defaults)")
        self.stats_path = declare(self, "stats_file", "", "write received/written counts per topic here on exit")
        # As ros2 bag record --max-bag-duration / --max-bag-size: a long run goes into several files, which
        # also bounds the MCAP writer's memory (it indexes every chunk until its file is finished).
        max_duration_s = declare(self, "max_bag_duration_s", DEFAULT_MAX_BAG_DURATION_S,
                                 "start the bag's next file after this many seconds of receive time [s] (0: never); "
                                 "a bag directory only")
        max_size = declare(self, "max_bag_size_bytes", 0,
                           "start the bag's next file once the open one reaches this size [bytes] (0: no limit); "
                           "a bag directory only")
        if Path(output).suffix == ".mcap" and max_duration_s == DEFAULT_MAX_BAG_DURATION_S and max_size == 0:
            max_duration_s = 0.0  # one file was asked for: the default split applies to bag directories
        if not output:
            raise ConfigError("output = '': give the bag directory to record into (-p output:=PATH)")
        selection = TopicSelection(regex=regex) if regex else TopicSelection()
        metadata = run_metadata(scenario=scenario, controller=controller, parameters=self.config.to_nested())
        self.writer = BagWriter(Path(output), run_metadata=metadata, selection=selection,
                                max_file_duration_s=max_duration_s, max_file_bytes=max_size)
        self.recorder = RawTopicRecorder(self, self.writer, type_names=default_record_topics(self.config.axles))
        self.get_logger().info(f"recording {len(self.recorder.subscribed_topics)} topics into "
                               f"{self.writer.file_path}")

    def close(self) -> None:
        stats = self.recorder.stats()
        self.recorder.close()
        if self.stats_path:
            Path(self.stats_path).write_text(json.dumps(stats, indent=2))


def main(args: list[str] | None = None) -> int:
    return run_node(ImuLoggerNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
