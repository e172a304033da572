"""Watching a running graph: which nodes and topics are up, and what to do when a node is lost.

The orchestrator's own node (:class:`GraphWatcher`) reads the ROS graph (never sleeps in place of it), follows
the plant's low-rate progress topic, and waits for restarted nodes to come back; after a plant crash it
keeps the controllers up until each has shown its safe output.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from .. import topics
from ..errors import GraphError
from .launch import ORCHESTRATOR_NODE, NodeProcess

# After a plant crash the controllers stay up at least this long, and until each corner's stats file shows
# its sensor watchdog fired (written after its null command went out), so their safe output is observable.
PLANT_LOSS_WATCH_S = 2.0
GRAPH_TIMEOUT_S = 120.0

GRAPH_READ_WINDOW_S = 10.0  # wall time the orchestrator keeps reading an incomplete graph
# A restart in a lockstep hold waits at most this long for the new process to come up; the plant's hold gives
# up after its startup_timeout_s (120 s), so the orchestrator reports a slow restart and lets the run go on first.
RESTART_WAIT_S = 60.0


@dataclass
class GraphWatcher:
    """The orchestrator's own ROS node: follows the plant's low-rate progress and reads the graph."""

    domain_id: int
    namespace: str = topics.ROOT_NAMESPACE  # the run's: the watcher lives there too and reads only its nodes
    sim_time_s: float = 0.0
    sim_time_ns: int = 0  # the same, exact: a step's stamp is a whole number of periods in ns
    progress_messages: int = 0
    # Kill faults in lockstep: the plant holds before their steps until told on FAULTS_CARRIED_OUT
    # (ros/nodes/holds.py). Only then does this node have that writer: a run without kills shows the
    # graph it always had.
    holds: bool = False
    # Kill of the central node in lockstep: one corner's reference topic (the last the node sends each step),
    # so the kill can wait until the node answered the IMU sample of the step before it (orchestrate.py).
    reference_topic: str | None = None
    reference_step: int = -1  # the newest step tag seen on reference_topic
    _carried_out: object = None
    # Called first when the watcher closes, before its own ROS teardown (orchestrate.py stops the run's nodes
    # here): a teardown that hangs or fails, or a Ctrl-C that lands in it, then cannot leave the nodes running.
    before_teardown: object = None
    context: object = None
    node: object = None
    executor: object = None
    graph: dict = field(default_factory=dict)

    def __enter__(self) -> "GraphWatcher":
        import rclpy  # noqa: PLC0415
        from rclpy.context import Context  # noqa: PLC0415
        from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
        from rclpy.qos import HistoryPolicy, QoSProfile  # noqa: PLC0415
        from rosgraph_msgs.msg import Clock  # noqa: PLC0415

        from .nodes.common import CLOCK_QOS, CONTROL_READER_QOS  # noqa: PLC0415

        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.node = rclpy.create_node(ORCHESTRATOR_NODE, context=self.context, namespace=self.namespace,
                                      enable_rosout=False, start_parameter_services=False)
        self.node.create_subscription(Clock, topics.PLANT_PROGRESS, self._on_progress, CLOCK_QOS)
        if self.holds:
            from std_msgs.msg import Int64  # noqa: PLC0415

            from .nodes.holds import HOLD_QOS  # noqa: PLC0415

            self._carried_out = self.node.create_publisher(Int64, topics.FAULTS_CARRIED_OUT, HOLD_QOS)
        if self.reference_topic is not None:
            from vehicle_dcc_msgs.msg import StrokeReference  # noqa: PLC0415

            # raw and best effort, like a corner's reader, but only the newest sample is kept: only the newest
            # step tag matters, and a queue of 200 would be a backlog of a step each to read through
            newest_only = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                                     reliability=CONTROL_READER_QOS.reliability,
                                     durability=CONTROL_READER_QOS.durability)
            self.node.create_subscription(StrokeReference, self.reference_topic, self._on_reference, newest_only,
                                          raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        return self

    def __exit__(self, *exc) -> None:
        import rclpy  # noqa: PLC0415

        try:
            if self.before_teardown is not None:
                self.before_teardown()
        finally:
            self._teardown(rclpy)

    def _teardown(self, rclpy) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def _on_progress(self, msg) -> None:
        self.sim_time_s = msg.clock.sec + msg.clock.nanosec * 1e-9
        self.sim_time_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        self.progress_messages += 1

    def _on_reference(self, data: bytes) -> None:
        import struct  # noqa: PLC0415 - only a run that watches references needs these

        from .nodes.wire import read_reference_values  # noqa: PLC0415

        try:
            step = read_reference_values(data)[0]
        except (ValueError, IndexError, struct.error):  # a bad sample is the corners' verifier's to judge
            return
        self.reference_step = max(self.reference_step, step)

    def count_samples(self, topic: str, msg_type) -> tuple[object, list[int]]:
        """A raw best-effort reader of ``topic`` (a restarted node's output) and the one-element list it counts
        the samples it got in; :meth:`drop_reader` removes it again."""
        from .nodes.common import CONTROL_READER_QOS  # noqa: PLC0415

        count = [0]

        def on_sample(_data: bytes) -> None:
            count[0] += 1

        return self.node.create_subscription(msg_type, topic, on_sample, CONTROL_READER_QOS, raw=True), count

    def drop_reader(self, reader) -> None:
        self.node.destroy_subscription(reader)

    def say_carried_out(self, step: int) -> None:
        """Tell a holding plant that every process fault up to ``step`` is carried out."""
        from std_msgs.msg import Int64  # noqa: PLC0415

        self._carried_out.publish(Int64(data=int(step)))

    def spin(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for work, then run whatever else is ready."""
        self.executor.spin_once(timeout_sec=timeout_s)
        for _ in range(100):
            before = self.progress_messages
            self.executor.spin_once(timeout_sec=0.0)
            if self.progress_messages == before:
                break

    def node_names(self) -> set[str]:
        return {name for name, ns in self.node.get_node_names_and_namespaces() if ns == self.namespace}

    def subscriptions_of(self, name: str) -> list[str]:
        try:
            return sorted(t for t, _ in self.node.get_subscriber_names_and_types_by_node(name, self.namespace))
        except Exception:  # noqa: BLE001 - the node left the graph between the two calls
            return []

    def publications_of(self, name: str) -> list[str]:
        try:
            return sorted(t for t, _ in self.node.get_publisher_names_and_types_by_node(name, self.namespace))
        except Exception:  # noqa: BLE001
            return []

    def read_graph(self, names: Sequence[str]) -> dict:
        hidden = {"/rosout", "/parameter_events"}
        graph = {}
        for name in names:
            graph[name] = {"subscriptions": [t for t in self.subscriptions_of(name) if t not in hidden],
                           "publications": [t for t in self.publications_of(name) if t not in hidden]}
        return graph


def merge_graphs(old: dict, new: dict) -> dict:
    """Per node, the union of the endpoints two reads of the graph showed."""
    merged = {}
    for name in {**old, **new}:
        a, b = old.get(name, {}), new.get(name, {})
        merged[name] = {kind: sorted(set(a.get(kind, ())) | set(b.get(kind, ())))
                        for kind in ("subscriptions", "publications")}
    return merged


def graph_shows(graph: dict, nodes: Sequence[NodeProcess]) -> bool:
    """Every node of the run is in ``graph`` with its expected subscriptions and publications."""
    return all(set(n.expected_subscriptions) <= set(graph[n.name]["subscriptions"])
               and set(n.expected_publications) <= set(graph[n.name]["publications"]) for n in nodes)


def wait_for_central_answer(watcher: GraphWatcher, step: int, timeout_s: float, node: NodeProcess) -> bool:
    """Before a central node is killed in a lockstep hold: wait until it has sent its references of ``step``
    (the step before the hold's), seen on ``watcher.reference_topic``. True once seen; False after
    ``timeout_s`` or once the node is gone (a node held up by a delay fault: the kill then goes ahead)."""
    deadline = time.monotonic() + timeout_s
    while watcher.reference_step < step:
        if time.monotonic() > deadline or not node.alive:
            return False
        watcher.spin(0.01)
    return True


def _reference_not_taken(stats_paths: Sequence[Path], step: int) -> str | None:
    """The first servo corner whose stats file does not yet show a reference of ``step`` or later accepted,
    with every writer of its reference topic named the central node in its graph (corner_controller.totals)."""
    for path in stats_paths:
        try:
            stats = json.loads(path.read_text())
        except (OSError, ValueError):
            stats = {}
        newest = stats.get("newest_reference_step")
        if newest is None or newest < step or not stats.get("reference_writers_named"):
            return path.stem.removeprefix("corner_stats_")
    return None


def wait_for_restarted(watcher: GraphWatcher, node: NodeProcess, step: int, *, answer_topic: str | None = None,
                       answer_type=None, reference_stats: Sequence[Path] = (),
                       timeout_s: float = RESTART_WAIT_S) -> str | None:
    """In a lockstep hold before ``step``: wait until the just restarted ``node`` is up (its ready line, in the
    graph with its expected subscriptions) and answering the samples the holding plant re-sends: a sample on
    ``answer_topic`` (a corner's valve current), or, for the central node, its references of ``step - 1`` on
    ``watcher.reference_topic``, and taken by every corner: each stats file of ``reference_stats`` shows a
    reference of ``step - 1`` accepted, from a writer that corner's graph names (a nameless new writer is
    held for foreign, and a reference sent before a corner's reader matched the new writer is lost to it;
    the plant's re-sent IMU sample has the node send the references of ``step - 1`` again meanwhile). So the
    corners apply the new node's references from step ``step - 1 + L`` on, at any load. None once it is;
    otherwise what it had not done when it died or ``timeout_s`` ran out (the run then goes on, and the
    event says so)."""
    reader, answers = watcher.count_samples(answer_topic, answer_type) if answer_topic is not None else (None, [1])
    deadline = time.monotonic() + timeout_s
    try:
        while True:
            missing = []
            if not node.ready:
                missing.append("its ready line")
            elif node.name not in watcher.node_names() or \
                    not set(node.expected_subscriptions) <= set(watcher.subscriptions_of(node.name)):
                missing.append("its subscriptions in the graph")
            if answers[0] == 0:
                missing.append(f"an answer on {answer_topic}")
            if node.kind == "mpid" and watcher.reference_topic is not None and watcher.reference_step < step - 1:
                missing.append(f"its references of step {step - 1}")
            if not missing and node.kind == "mpid":
                corner = _reference_not_taken(reference_stats, step - 1)
                if corner is not None:
                    missing.append(f"{corner} taking its references of step {step - 1}")
            if not missing:
                return None
            if not node.alive:
                return f"{node.name} exited (code {node.process.returncode}) before {', '.join(missing)}"
            if time.monotonic() > deadline:
                return f"{node.name} showed no {', '.join(missing)} within {timeout_s:g} s"
            watcher.spin(0.02)
    finally:
        if reader is not None:
            watcher.drop_reader(reader)


def watch_plant_loss(watcher: GraphWatcher, nodes: Sequence[NodeProcess], run_path: Path, *, killed_at: float) -> None:
    """After the plant was killed: keep the graph up until every live corner's sensor watchdog has
    commanded null since ``killed_at`` (time.monotonic, one clock for every process), at least
    PLANT_LOSS_WATCH_S and at most GRAPH_TIMEOUT_S. On a loaded machine a watchdog can take well over
    its 0.5 s; stopping at a fixed time could end a corner before its null command went out."""
    corners = [n for n in nodes if n.kind == "corner"]
    earliest = killed_at + PLANT_LOSS_WATCH_S
    deadline = killed_at + GRAPH_TIMEOUT_S
    while True:
        watcher.spin(0.05)
        now = time.monotonic()
        if now >= deadline:
            return
        if now < earliest:
            continue
        pending = []
        for n in corners:
            if not n.alive:
                continue
            try:
                trips = json.loads((run_path / f"corner_stats_{n.target}.json").read_text())["watchdog_trip_monotonic_s"]
            except (OSError, ValueError, KeyError):
                trips = []
            if not any(t >= killed_at for t in trips):
                pending.append(n)
        if not pending:
            return


def let_restarted_nodes_come_up(watcher: GraphWatcher, nodes: Sequence[NodeProcess], events: list[dict]) -> None:
    """Before the final SIGTERM: wait until every restarted node that is still starting is built.

    A run that ends while a restarted node is still importing would kill it before it has
    anything to finish (a restarted logger would leave no bag file at all). Bounded by
    GRAPH_TIMEOUT_S; a node that does not come up in that time is reported, not waited for.
    """
    starting = [n for n in nodes if n.restarts > 0 and n.alive and not n.ready]
    deadline = time.monotonic() + GRAPH_TIMEOUT_S
    while starting and time.monotonic() < deadline:
        watcher.spin(0.05)
        starting = [n for n in starting if n.alive and not n.ready]
    for n in starting:
        events.append({"kind": "restart_unfinished", "where": n.target, "time_s": watcher.sim_time_s,
                       "detail": f"{n.name} was still starting {GRAPH_TIMEOUT_S} s after the run ended"})


def wait_for_nodes(watcher: GraphWatcher, nodes: Sequence[NodeProcess]) -> None:
    """Block until every node is in the graph with its expected subscriptions, or fail naming it."""
    deadline = time.monotonic() + GRAPH_TIMEOUT_S
    waiting = list(nodes)
    while waiting:
        for n in list(waiting):
            if not n.alive:
                raise GraphError(f"{n.name} exited with code {n.process.returncode} during start-up; its log "
                                 f"({n.log_path}) ends:\n{n.log_tail()}")
            if n.name in watcher.node_names() and set(n.expected_subscriptions) <= set(watcher.subscriptions_of(n.name)):
                waiting.remove(n)
        if time.monotonic() > deadline:
            raise GraphError(f"the graph did not complete within {GRAPH_TIMEOUT_S} s: still waiting for "
                             f"{', '.join(n.name for n in waiting)}")
        watcher.spin(0.05)
