"""mpid_controller: the centralized attitude controller (M-PID baseline) as a ROS 2 node.

It subscribes to the body IMU and publishes one stroke reference per corner, which the corner
controllers in ``servo`` mode track with the same inner loop the DCC uses. All references cross
the shared vehicle bus, which is what the bus-traffic comparison measures. A repeated IMU sample
of a step already answered gets the same references again, so the law runs once per step.

Run alone:  mpid_controller --ros-args --params-file config/vehicle_dcc.yaml
"""
from __future__ import annotations

import sys

from rclpy.node import Node
from sensor_msgs.msg import Imu
from vehicle_dcc_msgs.msg import StrokeReference

from .. import topics
from ..control import MpidController
from .common import CONTROL_QOS, declare_project_parameters, period_ns, run_node, sample_step
from .convert import imu_from_message, reference_message


class MpidControllerNode(Node):
    def __init__(self) -> None:
        super().__init__(topics.MPID_NODE)
        self.config = declare_project_parameters(self)
        self.law = MpidController(self.config)
        self.corners = self.config.vehicle.geometry.ids
        self._period_ns = period_ns(self.config)
        self._gravity = self.config.vehicle.gravity_m_s2
        self._last_step = -1
        self._last_answer: list[StrokeReference] = []
        self._freshness = 0
        self.reference_pubs = [self.create_publisher(StrokeReference, topics.corner_stroke_reference(c), CONTROL_QOS)
                               for c in self.corners]
        self.create_subscription(Imu, topics.IMU, self._on_imu, CONTROL_QOS)

    def _on_imu(self, msg: Imu) -> None:
        step = sample_step(msg.header.stamp, self._period_ns)
        if step <= self._last_step:
            if step == self._last_step:
                for pub, ref in zip(self.reference_pubs, self._last_answer):
                    pub.publish(ref)
            return
        references = self.law.update(imu_from_message(msg, step, self._gravity))
        self._freshness += 1
        answer = [reference_message(r, corner, msg.header.stamp, self._freshness)
                  for r, corner in zip(references, self.corners)]
        for pub, ref in zip(self.reference_pubs, answer):
            pub.publish(ref)
        self._last_step = step
        self._last_answer = answer


def main(args: list[str] | None = None) -> int:
    return run_node(MpidControllerNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
