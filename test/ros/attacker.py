"""An intruder on the vehicle bus, run as its own OS process by test_intruders.py.

It joins the run's DDS domain (from the environment), follows /clock, and between simulated
times START and END (seconds) attacks:

- ``valve``: a second publisher on /corner/l1/valve_current racing the real corner with
  near-rated current answers (SIGNATURE_A) for the step it reads from l1's pressure topic;
  also a second publisher on /corner/r2/pressure sending plausible-looking fake pressures;
- ``references``: on /corner/l1/stroke_reference, forged references (wrong MAC), replays of
  valid references captured earlier, and, with the run key (an insider), validly signed but stale
  references (old step, fresh counter);
- ``listen``: publishes nothing, records which topics and nodes it can see until the file OUT.stop
  exists (START and END unused): the test creates it once the run is over. Not a fixed number of
  wall seconds: under load the run's nodes came up after a 12 s window had closed, and the
  same-domain control saw none of them (test_intruders, two busy loops beside, load average 16).

The node is named $INTRUDER_NAME (default ``intruder``).

Writes what it did as JSON to OUT.  Usage: attacker.py MODE START END OUT [KEY_HEX]
"""
import json
import os
import sys
import time

import rclpy
from rosgraph_msgs.msg import Clock
from vehicle_dcc_msgs.msg import ChamberPressures, StrokeReference, ValveCommand

from vehicle_dcc.bus.secoc import reference_mac
from vehicle_dcc.ros.nodes.common import CONTROL_QOS
from vehicle_dcc.signals import StrokeReferenceSample

SIGNATURE_A = 0.0099731  # near +rated, and a value no law produces: a command applied from here is visible


def main() -> int:
    mode, start_s, end_s, out = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
    key = bytes.fromhex(sys.argv[5]) if len(sys.argv) > 5 else None
    rclpy.init()
    node = rclpy.create_node(os.environ.get("INTRUDER_NAME", "intruder"))
    state = {"sim_s": 0.0, "l1_step": -1, "captured": [], "sent": {}, "seen_topics": [], "attacked_at": None}

    def on_clock(msg):
        state["sim_s"] = msg.clock.sec + msg.clock.nanosec * 1e-9

    if mode != "listen":
        node.create_subscription(Clock, "/clock", on_clock, CONTROL_QOS)
    publishers = {}
    if mode == "valve":
        def on_l1_pressure(msg):
            state["l1_step"] = int(msg.step)
        node.create_subscription(ChamberPressures, "/corner/l1/pressure", on_l1_pressure, CONTROL_QOS)
    elif mode == "references":
        def on_reference(msg):
            # The node also hears its own messages once it publishes: capture only before the attack.
            state["l1_step"] = max(state["l1_step"], int(msg.step))
            if len(msg.mac) and state["attacked_at"] is None:
                state["captured"] = state["captured"][-50:] + [msg]
        node.create_subscription(StrokeReference, "/corner/l1/stroke_reference", on_reference, CONTROL_QOS)

    def count(kind):
        state["sent"][kind] = state["sent"].get(kind, 0) + 1

    # Only a guard against a listener the test left behind; a listener's normal end is the stop file.
    deadline = time.monotonic() + (600.0 if mode == "listen" else 120.0)
    stop_file = out + ".stop"
    attacked_at = None
    while rclpy.ok() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.005)
        t = state["sim_s"]
        if mode == "listen":  # until the test says the run is over: everything this domain shows
            state["seen_topics"] = sorted(set(state["seen_topics"]) |
                                          {name for name, _ in node.get_topic_names_and_types()})
            state["seen_nodes"] = sorted(set(state.get("seen_nodes", [])) | set(node.get_node_names()))
            if os.path.exists(stop_file):
                break
            continue
        if t < start_s:
            continue
        if t >= end_s:
            break
        if attacked_at is None:
            attacked_at = state["attacked_at"] = t
            if mode == "valve":
                publishers["valve"] = node.create_publisher(ValveCommand, "/corner/l1/valve_current", CONTROL_QOS)
                publishers["pressure"] = node.create_publisher(ChamberPressures, "/corner/r2/pressure", CONTROL_QOS)
            else:
                publishers["reference"] = node.create_publisher(StrokeReference, "/corner/l1/stroke_reference",
                                                                CONTROL_QOS)
        if mode == "valve" and state["l1_step"] >= 0:
            forged = ValveCommand(step=state["l1_step"], current=SIGNATURE_A, saturated=False, fallback=False, faults=0)
            forged.header.frame_id = "l1"
            publishers["valve"].publish(forged)
            count("valve_current")
            fake = ChamberPressures(step=state["l1_step"], cap_pressure=1.0e7, rod_pressure=1.0e6)
            fake.header.frame_id = "r2"
            publishers["pressure"].publish(fake)
            count("pressure")
        elif mode == "references" and len(state["captured"]) > 20:
            latest = state["captured"][-1]
            forged = StrokeReference(step=state["l1_step"], stroke=0.05, stroke_rate=0.0, stroke_acceleration=0.0,
                                     freshness=latest.freshness + 1000, mac=[0x5A] * 8)
            forged.header = latest.header
            publishers["reference"].publish(forged)
            count("forged")
            publishers["reference"].publish(state["captured"][-20])  # a valid message, captured earlier
            count("replayed")
            if key is not None:
                step = max(0, state["l1_step"] - 20)
                sample = StrokeReferenceSample(step, 0.05, 0.0, 0.0)
                freshness = 2**62 + state["sent"].get("stale", 0)
                stale = StrokeReference(step=step, stroke=0.05, stroke_rate=0.0, stroke_acceleration=0.0,
                                        freshness=freshness, mac=list(reference_mac(key, "l1", sample, freshness)))
                stale.header = latest.header
                publishers["reference"].publish(stale)
                count("stale")
        # A steady stream, not a flood: with KEEP_LAST history a flood would overwrite its own samples
        # before the receiver reads them, and the test wants every message counted.
        time.sleep(0.004 if mode == "valve" else 0.02)
    for pub in publishers.values():
        node.destroy_publisher(pub)
    with open(out, "w") as f:
        json.dump({"mode": mode, "attacked_from_sim_s": attacked_at, "left_at_sim_s": state["sim_s"],
                   "sent": state["sent"], "seen_topics": state["seen_topics"],
                   "seen_nodes": state.get("seen_nodes", []),
                   "domain": os.environ.get("ROS_DOMAIN_ID")}, f)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
