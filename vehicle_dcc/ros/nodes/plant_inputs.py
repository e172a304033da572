"""What the plant node reads: each corner's valve answer and the logger's report (nodes.plant_sim's inputs).

:class:`PlantInputs` owns the subscriptions and the graph's word on their writers: a corner whose
controller left, a foreign writer on a valve topic (``common.PublisherGuard``), the logger gone. Both
subscriptions are raw: the bytes are read with struct (``wire.read_valve_answer``,
``recording.read_written``), with no message objects, and handed to the node's ``_on_valve(i, answer)``
and ``_on_logger_report(data)``.
"""
from __future__ import annotations

import time

from std_msgs.msg import Int64MultiArray
from vehicle_dcc_msgs.msg import ValveCommand

from ... import topics
from .common import CLOCK_QOS, CONTROL_READER_QOS, PublisherGuard
from .recording import read_written
from .wire import read_valve_answer


class PlantInputs:
    """The valve subscriptions (one per corner, when answers are expected) and the logger's (when attached)."""

    def __init__(self, node, corners, *, expects_answers: bool, logger_attached: bool) -> None:
        self.logger_sub = node.create_subscription(Int64MultiArray, topics.LOGGER_WRITTEN, node._on_logger_report,
                                                   CLOCK_QOS, raw=True) if logger_attached else None
        self.valve_subs = [node.create_subscription(ValveCommand, topics.corner_valve_current(c),
                                                    lambda data, i=i: node._on_valve(i, read_valve_answer(data)),
                                                    CONTROL_READER_QOS, raw=True)
                           for i, c in enumerate(corners)] if expects_answers else []
        self.valve_guards = [PublisherGuard(node, sub, topics.corner_valve_current(c), topics.node_name_corner(c))
                             for sub, c in zip(self.valve_subs, corners)]
        self._log = node.get_logger()

    def logger_report(self, data: bytes, pacing, step: int) -> bool:
        """The logger's report, taken by ``pacing`` (protocol.logger_pacing) while ``step`` is in progress. True:
        the logger is back in the flow control. A report that is not one is logged and ignored."""
        try:
            newest = read_written(data)
        except ValueError as err:
            self._log.error(f"{topics.LOGGER_WRITTEN}: {err}: ignored", throttle_duration_sec=1.0)
            return False
        taken = pacing.report(newest, time.monotonic(), step)
        if taken is None:
            self._log.error(f"{topics.LOGGER_WRITTEN} reports {len(newest)} topics, expected "
                            f"{len(pacing.topics)}: ignored", throttle_duration_sec=1.0)
        return bool(taken)

    def foreign_publisher_queries(self) -> list:
        """Per corner, the query naming the foreign writers on its valve topic (protocol.intruders.IntruderGuard)."""
        return [g.foreign_publishers for g in self.valve_guards]

    def has_foreign_writer(self, i: int) -> bool:
        return bool(self.valve_guards[i].foreign_publishers())

    def valve_writer_left(self, i: int) -> bool:
        """Corner i's controller is no longer in the graph."""
        return self.valve_subs[i].get_publisher_count() == 0

    def logger_left(self) -> bool:
        return self.logger_sub.get_publisher_count() == 0

    def matched(self) -> bool:
        """Every valve topic and the logger's report (when attached) have a writer."""
        return all(s.get_publisher_count() > 0 for s in self.valve_subs) \
            and (self.logger_sub is None or self.logger_sub.get_publisher_count() >= 1)
