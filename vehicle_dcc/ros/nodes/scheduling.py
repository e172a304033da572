"""The node side of the real-time scheduling option (vehicle_dcc.ros.rt_sched, which owns the policy):
the parameters a node declares for it, applying it once the node's part of the graph is up (never at
start), its report to the run, and the plant's raised priority while it sends a step's samples."""
from __future__ import annotations

from rclpy.node import Node

from ...errors import ConfigError
from .. import rt_sched
from .common import declare_node_parameters


class RtScheduling:
    """What a node does once its part of the graph is up: freeze the garbage collector's long-lived
    objects (always) and apply its real-time scheduling option (vehicle_dcc.ros.rt_sched; never at start),
    reported in its log and report file."""

    def __init__(self, node: Node, *, sending: bool = False) -> None:
        """``sending``: the node (the plant) also declares ``rt_sending_priority``, its main thread's
        priority while it sends a step's samples (:meth:`raise_for_sending`)."""
        self.node = node
        own = declare_node_parameters(node, "rt_scheduling")   # rt_priority, cpu_affinity, rt_report_file
        self.priority = rt_sched.check_priority(own.rt_priority)
        self.sending_priority = 0
        if sending:
            self.sending_priority = rt_sched.check_priority(
                declare_node_parameters(node, "rt_sending").rt_sending_priority, "rt_sending_priority")
            if self.sending_priority and self.sending_priority <= self.priority:
                raise ConfigError(f"rt_sending_priority = {self.sending_priority}: 0 (off) or above rt_priority "
                                  f"({self.priority})")
        self._sending_active = False  # whether raise_for_sending changes anything (applied and granted)
        self.cpus = rt_sched.parse_affinity(own.cpu_affinity)
        self.report_file = own.rt_report_file
        self.requested = bool(self.priority or self.cpus)
        self.done = False

    def apply_once(self) -> None:
        if self.done:
            return
        import gc  # noqa: PLC0415
        import json  # noqa: PLC0415
        from pathlib import Path  # noqa: PLC0415

        self.done = True
        # Everything built so far (rclpy, numpy, the config) is long-lived: moved out of the collector's
        # reach, a full collection no longer walks it. In a corner process that walk took 5.4 ms here, more
        # than a 4 ms cycle; after gc.freeze() 0.002 ms. Objects made from here on are collected as before.
        gc.collect()
        gc.freeze()
        if not self.requested:
            return
        report = rt_sched.apply(self.priority, self.cpus)
        if report["applied"] and self.priority and self.sending_priority:
            # tried once here, so a refusal is reported with the rest rather than found at the first step
            error = rt_sched.set_thread_priority(self.sending_priority) or rt_sched.set_thread_priority(self.priority)
            report["sending_priority"] = self.sending_priority
            report["sending_error"] = error
            self._sending_active = error is None
        if report["applied"]:
            sending = f", {self.sending_priority} while sending" if self._sending_active else ""
            self.node.get_logger().info(f"real-time scheduling: SCHED_FIFO {self.priority}{sending}, cpus "
                                        f"{list(self.cpus) or 'unchanged'}, {report['threads']} threads")
        else:
            self.node.get_logger().error(f"real-time scheduling refused: {report['error']}")
        if report.get("sending_error"):
            self.node.get_logger().error(f"priority while sending refused: {report['sending_error']}")
        if self.report_file:
            path = Path(self.report_file)
            partial = path.with_name(path.name + ".partial")
            partial.write_text(json.dumps(report))
            partial.replace(path)

    def raise_for_sending(self) -> None:
        """The main thread to ``rt_sending_priority`` (when applied): call before a step's samples go out."""
        if self._sending_active:
            self._set_main_thread(self.sending_priority)

    def lower_after_sending(self) -> None:
        """The main thread back to ``rt_priority``: the corners the samples woke take the CPU from here on."""
        if self._sending_active:
            self._set_main_thread(self.priority)

    def _set_main_thread(self, priority: int) -> None:
        error = rt_sched.set_thread_priority(priority)
        if error is not None:  # granted when applied, so not expected; said once, and the sending stays at rt_priority
            self._sending_active = False
            rt_sched.set_thread_priority(self.priority)
            self.node.get_logger().error(f"priority while sending refused after all: {error}")
