"""The ROS side of ``vehicle-dcc replay``: publish a bag's messages onto the graph, or re-run a corner's law on them.

:func:`replay` publishes every selected message's stored bytes unchanged (same topics, same types, QoS
reliability/durability as the recording's publishers offered) at the recorded log-time spacing, scaled by
``rate``; with ``clock`` it also publishes /clock from the log times, as ``ros2 bag play --clock`` does.
:func:`verify_controller` deserializes one corner's recorded inputs and feeds them, in step order, to a
fresh law from the registry, comparing each valve current with the recorded one bit for bit. Both need
rclpy and the message packages, which is why they live under ros/ (vehicle_dcc.commands.replay is the
command line around them).
"""
from __future__ import annotations

import struct
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from .. import architectures
from ..errors import BagError, ConfigError
from ..recording import BagReader, bag_topic, load_run_config

HANDOVER_TIMEOUT_S = 30.0  # how long the replay waits, at its end, for its readers' acknowledgements


def _publisher_qos(offered_yaml: str):
    import yaml  # noqa: PLC0415
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: PLC0415

    offers = yaml.safe_load(offered_yaml) if offered_yaml else []
    offers = offers or []
    reliable = all(o.get("reliability") != "best_effort" for o in offers)
    transient = bool(offers) and all(o.get("durability") == "transient_local" for o in offers)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)


def replay(args) -> int:
    """Publish the bag ``args.path`` (the replay command's arguments, already checked) onto the graph."""
    reader = BagReader(args.path, topics=args.topics)
    topics = sorted(reader.selected if reader.selected is not None else reader.topics)
    from .. import topics as names  # noqa: PLC0415

    clock_topic = bag_topic(reader, names.CLOCK)  # /clock, or the truck's (/truck2/clock) in a namespaced bag
    if args.clock and clock_topic in topics:
        topics.remove(clock_topic)  # our clock replaces the recorded one; two clock sources would fight
    import rclpy  # noqa: PLC0415
    from rclpy.duration import Duration  # noqa: PLC0415
    from rclpy.executors import ExternalShutdownException  # noqa: PLC0415
    from rosgraph_msgs.msg import Clock  # noqa: PLC0415

    from .nodes.common import CLOCK_QOS  # noqa: PLC0415
    from .nodes.recording import message_class  # noqa: PLC0415

    rclpy.init(args=["replay"])
    node = rclpy.create_node("bag_replay")
    published = 0
    try:
        publishers = {t: node.create_publisher(message_class(reader.topics[t].type_name), t,
                                               _publisher_qos(reader.topics[t].offered_qos_yaml))
                      for t in topics}
        clock_pub = node.create_publisher(Clock, clock_topic, CLOCK_QOS) if args.clock else None
        if args.wait_for_subscribers > 0:
            deadline = time.monotonic() + 30.0
            while any(p.get_subscription_count() < args.wait_for_subscribers for p in publishers.values()):
                if time.monotonic() > deadline:
                    short = [t for t, p in publishers.items() if p.get_subscription_count() < args.wait_for_subscribers]
                    raise BagError(f"--wait-for-subscribers {args.wait_for_subscribers}: after 30 s, topics "
                                   f"{', '.join(short)} still have fewer subscribers")
                time.sleep(0.02)
        time.sleep(args.delay)
        offset_ns = int(args.start_offset * 1e9)
        while True:
            start_log = None
            wall0 = 0.0
            for msg in BagReader(args.path, topics=topics).messages():
                if start_log is None:
                    start_log = msg.log_time_ns + offset_ns
                    wall0 = time.monotonic()
                if msg.log_time_ns < start_log:
                    continue
                due = wall0 + (msg.log_time_ns - start_log) / 1e9 / args.rate
                while (wait := due - time.monotonic()) > 0:
                    time.sleep(min(wait, 0.05))
                    if not rclpy.ok():
                        return 130
                if clock_pub is not None:
                    clock = Clock()
                    clock.clock.sec, clock.clock.nanosec = divmod(msg.log_time_ns, 1_000_000_000)
                    clock_pub.publish(clock)
                publishers[msg.topic].publish(msg.data)  # the stored CDR bytes, unchanged
                published += 1
            if not args.loop:
                break
        print(f"replayed {published} messages on {len(topics)} topics from {args.path}")
        # Every reliable reader has acknowledged every sample before the writers go: a writer destroyed with
        # samples still unacknowledged drops them. (A 0.2 s sleep here lost the tail on a loaded machine: a
        # listener heard 171 of 750 replayed samples.) Best-effort writers have nothing to wait for.
        for topic, pub in publishers.items():
            if not pub.wait_for_all_acked(Duration(seconds=HANDOVER_TIMEOUT_S)):
                print(f"warning: {topic}: not every sample was acknowledged within {HANDOVER_TIMEOUT_S:g} s "
                      "(a reader that stopped reading)", file=sys.stderr)
    except (KeyboardInterrupt, ExternalShutdownException):
        print(f"replay stopped after {published} messages", file=sys.stderr)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# --------------------------------------------------------------------------- controller regression

@dataclass
class VerifyResult:
    corner: str
    mode: str
    compared: int = 0
    matches: int = 0
    mismatches: list[dict] = field(default_factory=list)
    unanswered_steps: list[int] = field(default_factory=list)
    inconsistent_duplicates: int = 0
    # input topic -> steps the bag lacks; the law is replayed only up to the first of them, because a
    # controller with state fed a gap would differ from there on and look non-deterministic
    missing_inputs: dict[str, list[int]] = field(default_factory=dict)
    replayed_through: int = -1  # the last step the law was replayed on

    @property
    def ok(self) -> bool:
        return self.compared > 0 and not self.mismatches and not self.inconsistent_duplicates and not self.missing_inputs


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def verify_controller(path: Path | str, corner: str) -> VerifyResult:
    """Re-run ``corner``'s controller on its recorded inputs; compare valve currents bit for bit.

    The conversion from messages is the corner_controller node's own (nodes.convert and
    nodes.common.sample_step), the law a fresh one from the law registry (the corner law of the bag's
    architecture, behind the same output guard as the node's).
    """
    from rclpy.serialization import deserialize_message  # noqa: PLC0415
    from vehicle_dcc_msgs.msg import ChamberPressures, StrokeReference, StrokeState, ValveCommand  # noqa: PLC0415

    from .. import topics as names  # noqa: PLC0415
    from ..control import initial_reference  # noqa: PLC0415
    from ..control.registry import corner_law_spec, make_corner_law  # noqa: PLC0415
    from .nodes.common import period_ns, sample_step  # noqa: PLC0415
    from .nodes.convert import measurement_from_messages, reference_from_message  # noqa: PLC0415
    from ..signals import FAULT_REFERENCE_LOST  # noqa: PLC0415

    reader = BagReader(path)

    def here(name: str) -> str:  # the topic's name in this bag (the run's namespace)
        return bag_topic(reader, name)

    metadata = reader.run_metadata
    if not metadata:
        raise BagError(f"bag {path} has no vehicle_dcc run metadata: the controller's parameters are unknown")
    config = load_run_config(metadata)
    if corner not in config.vehicle.geometry.ids:
        raise BagError(f"--verify-controller {corner!r}: not a corner of this {config.axles}-axle run "
                       f"({', '.join(config.vehicle.geometry.ids)})")
    controller = metadata.get("controller", "")
    mode = metadata.get("corner_mode")
    if not mode:
        try:
            mode = architectures.architecture(controller).corner_law
        except ConfigError:
            mode = None
    if mode is None:
        raise BagError(f"the bag's run used controller {controller!r}: it has no corner controller to verify")
    follows = corner_law_spec(mode).takes_reference
    wanted = {here(names.corner_pressure(corner)): ChamberPressures, here(names.corner_stroke(corner)): StrokeState,
              here(names.corner_valve_current(corner)): ValveCommand}
    if follows:
        wanted[here(names.corner_stroke_reference(corner))] = StrokeReference
    missing = [t for t in wanted if t not in reader.topics]
    if missing:
        raise BagError(f"bag {path} lacks {', '.join(missing)}: cannot verify corner {corner}")
    by_topic: dict[str, dict[int, tuple[bytes, object]]] = {t: {} for t in wanted}
    result = VerifyResult(corner, mode)
    for msg in BagReader(path, topics=list(wanted)).messages():
        table = by_topic[msg.topic]
        decoded = deserialize_message(msg.data, wanted[msg.topic])
        step = int(decoded.step)
        if step in table:
            # The plant re-sends step 0 at start-up, a controller re-sends an answer: copies must agree.
            if table[step][0] != msg.data and msg.topic == here(names.corner_valve_current(corner)):
                result.inconsistent_duplicates += 1
            continue
        table[step] = (msg.data, decoded)
    pressures = by_topic[here(names.corner_pressure(corner))]
    strokes = by_topic[here(names.corner_stroke(corner))]
    valves = by_topic[here(names.corner_valve_current(corner))]
    references = by_topic.get(here(names.corner_stroke_reference(corner)), {})
    law = make_corner_law(mode, corner, config)
    step_ns = period_ns(config)
    last = max(max(t, default=-1) for t in by_topic.values())
    every = set(range(last + 1))
    inputs = {here(names.corner_pressure(corner)): pressures, here(names.corner_stroke(corner)): strokes}
    for topic, table in inputs.items():
        if every - set(table):
            result.missing_inputs[topic] = sorted(every - set(table))
    # The CAN timing (control/mpid.py): the answer to step k applied the reference tagged k - L, and the
    # nominal stroke at rest before step L.
    latency = config.mpid.reference_latency_steps
    if follows:  # a step k >= L answered without FAULT_REFERENCE_LOST had the reference of step k - L
        had_reference = {k - latency for k, (_, v) in valves.items()
                         if k >= latency and not int(v.faults) & FAULT_REFERENCE_LOST}
        if had_reference - set(references):
            result.missing_inputs[here(names.corner_stroke_reference(corner))] = sorted(had_reference - set(references))
    # the first answer step a gap reaches: a missing reference of step r is applied at step r + L
    first_gap = min((steps[0] + (latency if topic == here(names.corner_stroke_reference(corner)) else 0)
                     for topic, steps in result.missing_inputs.items()), default=last + 1)
    result.replayed_through = first_gap - 1
    for step in sorted(k for k in set(pressures) & set(strokes) if k < first_gap):
        p, s = pressures[step][1], strokes[step][1]
        sampled = min(sample_step(p.header.stamp, step_ns), sample_step(s.header.stamp, step_ns))
        measurement = replace(measurement_from_messages(p, s), step=sampled)
        if not follows:
            reference = None
        elif step < latency:
            reference = initial_reference(step)
        else:
            source = step - latency
            reference = reference_from_message(references[source][1]) if source in references else None
        command = law.update(measurement, reference)
        if step not in valves:
            result.unanswered_steps.append(step)
            continue
        recorded = valves[step][1]
        result.compared += 1
        same = (_bits(command.current_a) == _bits(recorded.current) and command.saturated == recorded.saturated
                and command.fallback == recorded.fallback
                and (not hasattr(recorded, "faults") or command.faults == recorded.faults))
        if same:
            result.matches += 1
        else:
            result.mismatches.append({"step": step, "recomputed_a": command.current_a, "recorded_a": recorded.current,
                                      "recomputed_flags": (command.saturated, command.fallback, command.faults),
                                      "recorded_flags": (recorded.saturated, recorded.fallback,
                                                         getattr(recorded, "faults", None))})
    return result
