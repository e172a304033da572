"""What every node of the graph shares: parameter declaration from the one schema, QoS, the
executor loop, time stamps of control steps, and the start-up/shut-down frame of ``main()``.

Each node declares the schema parameters it reads (:data:`vehicle_dcc.sim.batch.NODE_PARAMETERS`, traced
from its laws; the built-in values as defaults, with descriptions and the loader's bounds as ranges), lets rclpy
apply ``--params-file``/``-p`` overrides (overrides of names a node does not declare are ignored,
as rclpy does for any node without ``allow_undeclared_parameters``), and hands the values to
:func:`vehicle_dcc.params.config_for_node`: the same loader the in-process engine uses. A change
at run time (``set_parameters``) goes through that loader too (:func:`declare_project_parameters`).
Its own parameters (a corner's ``mode``, the plant's ``timing`` ...) come from the same kind of schema,
:data:`vehicle_dcc.params.NODE_LOCAL_PARAMETERS`, declared and checked by :func:`declare_node_parameters`.
"""
from __future__ import annotations

import array
import math
import signal
import sys
import time
from types import SimpleNamespace
from typing import Callable

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ...errors import ConfigError, VehicleDccError
from ...params import (RUNTIME_PARAMETERS, ParameterSpec, ProjectConfig, config_for_node, load_config,
                       node_local_specs, parameter_specs)
from ...sim.batch import node_parameter_names
from ..env import READY_LOG_MARK

# Control traffic is reliable with a deep history: a lockstep step must never lose a sample, and
# the recorder must keep up with 250 Hz bursts without the writer overwriting unacknowledged data.
CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
# The readers inside the control loop (a corner's sensors and reference, the plant's valve answers, the
# M-PID node's IMU) are best effort: a best-effort reader matches a reliable writer, sends no
# acknowledgements and never holds back later samples to repair a lost one, which makes each delivery
# cheaper. A sample lost to such a reader is covered by the lockstep itself: a waiting plant re-sends
# the step's sensor samples (and IMU) every KEEPALIVE_S, and a repeated sample is answered from cache,
# so the run is the same, only that step is slower. The writers stay reliable with a deep history, so
# the recorder's reliable readers on the same topics still get every sample (docs/recording.md).
CONTROL_READER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                                reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
# Real time (a node's newest_sample_only parameter): the same readers keeping only the newest sample, as a
# CAN controller's receive mailbox does. A node held up (a stall, a burst of work) then answers the step now
# sampled, not every step it missed in turn: those answers come too late to be applied anyway, and working
# through them kept a loaded graph behind for good (docs/graph.md, "Real time"). Never in lockstep: there
# every sample is a step the plant waits for.
NEWEST_SAMPLE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                               reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
# The traffic meter's low-rate /bus_statistics: rclpy's default profile for a plain depth of 10.
BUS_STATISTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE)


# Parameters are declared with dynamic typing and checked by our own validation instead of rclpy's
# static types: `-p vehicle.body_mass_kg:=33000` (an integer for a double) is then taken as 33000.0,
# as the YAML loader takes it, and a string where a number belongs is a one-line error naming the
# parameter, not an InvalidParameterTypeException traceback. The same holds at run time:
# `ros2 param set ... dcc.stiffness 3500` sends an integer, which is stored as 3500.0.
def _descriptor(spec: ParameterSpec, *, read_only: bool) -> ParameterDescriptor:
    """The ROS descriptor of one schema parameter: description, the loader's bounds as a range.

    An open lower bound (``> 0``) has no ROS form: the range starts at the bound, rclpy's check lets
    the bound itself through, and the loader (the on-set callback) refuses it with its own reason.
    """
    bounds = spec.range_text()
    unit = f" [{spec.unit}]" if spec.unit and f"[{spec.unit}]" not in spec.description else ""
    descriptor = ParameterDescriptor(description=spec.description + unit + (f" ({bounds})" if bounds else ""),
                                     dynamic_typing=True, read_only=read_only)
    if spec.choices:
        descriptor.additional_constraints = bounds
    if spec.low is None and spec.high is None:
        return descriptor
    if spec.kind is float:
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if spec.low is None else float(spec.low),
            to_value=math.inf if spec.high is None else float(spec.high), step=0.0)]
    elif spec.kind is int:
        descriptor.integer_range = [IntegerRange(from_value=int(spec.low if spec.low is not None else -2**62),
                                                 to_value=int(spec.high if spec.high is not None else 2**62), step=1)]
    return descriptor


def declare_project_parameters(node: Node, role: str,
                               on_change: Callable[[ProjectConfig, list[str]], None] | None = None,
                               check_change: Callable[[ProjectConfig], None] | None = None) -> ProjectConfig:
    """Declare on ``node`` the schema parameters node ``role`` reads and return the validated
    configuration they resolve to.

    With ``on_change``, the names of ``RUNTIME_PARAMETERS[role]`` may be set while the node runs:
    every change (of any project parameter) is validated by the one loader before rclpy takes it and
    refused with the loader's reason otherwise; after a change was taken, ``on_change(config, names)``
    gets the new configuration. The callbacks run in the node's executor, so between two messages,
    never inside a control step. Every other project parameter is read-only. ``check_change(config)``, if
    given, may refuse a change the loader accepts by raising ConfigError (the node's own reason).
    """
    builtin = load_config().to_flat()
    specs = parameter_specs()
    names = node_parameter_names(role)
    writable = set(RUNTIME_PARAMETERS.get(role, ())) if on_change is not None else set()
    where = f"parameters of node {node.get_name()}"
    for name in names:
        try:
            node.declare_parameter(name, builtin[name], _descriptor(specs[name], read_only=name not in writable))
        except InvalidParameterValueException as err:
            # An override outside the declared range: name it with the loader's words where it has them.
            given = node._parameter_overrides.get(name)  # noqa: SLF001 - the value rclpy just refused
            if given is not None:
                config_for_node({name: given.value}, source=where)
            raise ConfigError(f"{name}: {err}") from None
    values = {name: _plain(node.get_parameter(name).value) for name in names}
    config = config_for_node(values, source=where)
    if on_change is None:
        node.add_on_set_parameters_callback(lambda params: _refuse_if_invalid(node, names, params, where))
        return config

    def applied(params) -> None:
        changed = [p.name for p in params if p.name in names]
        if changed:
            on_change(config_for_node({n: _plain(node.get_parameter(n).value) for n in names}, source=where), changed)

    node.add_pre_set_parameters_callback(lambda params: [_as_float(specs, p) for p in params])
    node.add_on_set_parameters_callback(lambda params: _refuse_if_invalid(node, names, params, where, check_change))
    node.add_post_set_parameters_callback(applied)
    return config


def _plain(value):
    """A parameter value as the loader takes it: an array from the service (array('d', ...)) is a list."""
    return value.tolist() if isinstance(value, array.array) else value


def _as_float(specs: dict[str, ParameterSpec], param):
    """An integer given for a number becomes that number, as the loader reads it (pre-set callback)."""
    from rclpy.parameter import Parameter  # noqa: PLC0415

    spec = specs.get(param.name)
    if spec is not None and spec.kind is float and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    return param


def _refuse_if_invalid(node: Node, names: tuple[str, ...], params, where: str,
                       check: Callable[[ProjectConfig], None] | None = None) -> SetParametersResult:
    """On-set callback: the candidate values (the node's, with ``params`` over them) through the loader."""
    mine = [p for p in params if p.name in names]
    if not mine:
        return SetParametersResult(successful=True)
    values = {n: _plain(node.get_parameter(n).value) for n in names}
    values.update({p.name: _plain(p.value) for p in mine})
    try:
        candidate = config_for_node(values, source=where)
        if check is not None:
            check(candidate)
    except ConfigError as err:
        # rclpy's dynamic typing has already set the stored descriptor's type to the refused value's:
        # put back the type of the value the parameter keeps.
        for p in mine:
            node.describe_parameter(p.name).type = node.get_parameter(p.name).type_.value
        return SetParametersResult(successful=False, reason=str(err))
    return SetParametersResult(successful=True)


# A reliable reader gets a lost sample again only on the writer's next heartbeat (Fast DDS: every 3 s).
DRAIN_TIMEOUT_S = 5.0


def drain_publishers(node: Node, publishers, observers: int, timeout_s: float = DRAIN_TIMEOUT_S) -> None:
    """Before a node leaves: with ``observers`` (readers outside the run, a traffic meter) wait until every
    reliable reader acknowledged every sample of ``publishers``, so a sample a starved observer lost is
    sent again before the writer is gone (a node that exits first takes it with it, and a reliable
    reader then delivers no later sample of that writer either). Without observers nothing waits: the
    logger has reported every step written before the plant leaves, and the plant's own readers are
    best effort. Bounded by ``timeout_s`` in all; a reader that never acknowledges is logged."""
    if observers <= 0:
        return
    deadline = time.monotonic() + timeout_s
    for pub in publishers:
        remaining = deadline - time.monotonic()
        if remaining <= 0.0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9))):
            node.get_logger().warning(f"{pub.topic_name}: not every reader acknowledged the last samples "
                                      f"within {timeout_s} s")
            return


def declare_node_parameters(node: Node, key: str, **defaults) -> SimpleNamespace:
    """Declare on ``node`` the node-local parameters of role or group ``key``
    (:data:`vehicle_dcc.params.NODE_LOCAL_PARAMETERS`) and return their values by name.

    Each is read-only (read once, at start), described with its unit and range, and checked by its
    spec: a value of the wrong type or out of range is one ConfigError line naming it (the node's main
    turns it into that line and exit status 2). ``defaults`` replace a spec's default for this node
    (a corner started as ``corner_controller_r2`` defaults ``corner`` to r2). Checks that need more than
    one value, or the run (a corner id of the vehicle, a registered law), stay with the node."""
    specs = node_local_specs(key)
    unknown = sorted(set(defaults) - set(specs))
    if unknown:
        raise ConfigError(f"node parameters {key!r}: no parameter(s) {', '.join(unknown)} to default")
    where = f"parameter of node {node.get_name()}"
    values = {}
    for name, spec in specs.items():
        default = defaults.get(name, spec.default)
        try:
            node.declare_parameter(name, default, _descriptor(spec, read_only=True))
        except InvalidParameterValueException as err:
            given = node._parameter_overrides.get(name)  # noqa: SLF001 - the value rclpy just refused
            if given is not None:
                spec.check(_plain(given.value), where=where)
            raise ConfigError(f"{name}: {err}") from None
        values[name] = spec.check(_plain(node.get_parameter(name).value), where=where)
    return SimpleNamespace(**values)


def declare_outside_readers(node: Node) -> tuple[int, int]:
    """(recorders, observers) of a controller node (the schema's group ``outside_readers``): the readers
    outside the control loop (the logger, a traffic meter) its writers must have matched before its first
    answer, and the observers among them (a traffic meter), for whose acknowledgements it waits on SIGTERM
    (:func:`drain_publishers`)."""
    readers = declare_node_parameters(node, "outside_readers")
    return readers.recorders, readers.observers


def declare(node: Node, name: str, default, description: str, *, read_only: bool = True):
    """Declare one parameter outside the schema and return its value, of the default's type: for a node that is
    not the package's (a user's own). The package's nodes declare theirs from the schema
    (:func:`declare_node_parameters`), which also carries unit and range; a test checks they declare nothing else.

    Read-only unless asked otherwise: the node reads it once, at start."""
    node.declare_parameter(name, default, ParameterDescriptor(description=description, dynamic_typing=True,
                                                              read_only=read_only))
    value = node.get_parameter(name).value
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if type(value) is not type(default):
        kinds = {bool: "true or false", int: "a whole number", float: "a number", str: "a string"}
        raise ConfigError(f"{name} = {value!r}: expected {kinds.get(type(default), type(default).__name__)} "
                          f"(parameter of node {node.get_name()})")
    return value


def step_stamp(step: int, period_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of control step ``step``, exact in integer nanoseconds."""
    total = step * period_ns
    return total // 1_000_000_000, total % 1_000_000_000


def sample_step(stamp, period_ns: int) -> int:
    """The control step a message stamp falls on (inverse of :func:`step_stamp`)."""
    return (stamp.sec * 1_000_000_000 + stamp.nanosec) // period_ns


def period_ns(config: ProjectConfig) -> int:
    return round(config.simulation.control_period_s * 1e9)


def make_executor():
    """The EventsExecutor where this rclpy has it (about 3x faster on this machine), else single-threaded.

    With these wheels the EventsExecutor's spin() without a timeout burns a core and runs no
    callbacks, so the nodes always spin with spin_once(timeout_sec=...) in a loop.
    """
    try:
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    except ImportError:
        return SingleThreadedExecutor()


def spin_until_shutdown(node: Node, executor, *, tick: Callable[[], None] | None = None,
                        period_s: float = 0.1) -> None:
    executor.add_node(node)
    while rclpy.ok():
        executor.spin_once(timeout_sec=period_s)
        if tick is not None:
            tick()


def hold_back(node: Node, seconds: float) -> bool:
    """A delay fault's wait: ``seconds`` of wall time, ended early when the node's context shuts down (SIGTERM:
    the orchestrator's stop, which a plain time.sleep would outlast until its SIGKILL grace ran out). True
    once the whole delay has passed; False when the node is stopping (nothing is sent then)."""
    deadline = time.monotonic() + seconds
    while node.context.ok():
        left = deadline - time.monotonic()
        if left <= 0.0:
            return True
        time.sleep(min(left, 0.05))  # a fault's wall-time delay, polled so that a stop ends it
    return False


def run_node(factory: Callable[[], Node], *, args: list[str] | None = None,
             loop: Callable[[Node, object], None] | None = None,
             executor_factory: Callable[[], object] | None = make_executor) -> int:
    """The frame of every node's ``main()``: init, build, spin, and a clean shutdown on any exit path.

    ``loop(node, executor)`` replaces the executor's spin; with ``executor_factory`` None it gets None
    for the executor (a loop that needs none: nodes.waitset).

    SIGTERM is turned into a normal shutdown, so an orchestrator's terminate() finishes recordings
    exactly as Ctrl-C does. A :class:`VehicleDccError` (bad parameter) is one log line and exit 2.
    """
    rclpy.init(args=sys.argv if args is None else args)
    node = None

    def on_sigterm(*_) -> None:
        # A node with readers outside the run (a traffic meter) lets them have every sample first.
        drain = getattr(node, "drain", None)
        if drain is not None:
            drain()
        rclpy.try_shutdown()

    signal.signal(signal.SIGTERM, on_sigterm)
    code = 0
    try:
        node = factory()
        node.get_logger().info(READY_LOG_MARK)
        executor = executor_factory() if executor_factory is not None else None
        if loop is None:
            spin_until_shutdown(node, executor)
        else:
            loop(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except VehicleDccError as err:
        print(f"error: {err}", file=sys.stderr)
        code = 2
    except Exception:
        # SIGTERM while the node is still being built (its parameter services are up from the first line
        # of the constructor, so a client may already have seen it): the handler above shut the context
        # down and the next create_* call fails with an RCLError. That is the stop asked for, not a fault.
        if rclpy.ok():
            raise
        print("stopped while starting (SIGTERM)", file=sys.stderr)
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


class FileWriter:
    """Writes small files (a node's stats) from a thread of its own, never from the executor's thread.

    Why: a file write can block the writing thread in the kernel (state D) for tens of milliseconds on a
    busy disk; writing a file under an existing name through a rename makes ext4 flush it first
    (auto_da_alloc). Measured in a real-time run (perf sched_switch, one busy loop, docs/graph.md): every
    corner's main thread went into D once a second, at its stats timer, and once for 35 ms, which cost
    nine deadlines in a row. Here only this thread waits: the write and the rename release the GIL while
    they block. The thread shares the process's scheduling (rt_sched.apply gives every thread the
    policy): a thread below real time that held the GIL for a moment (json is made by the caller, but
    the interpreter still runs here between two system calls) could be preempted by any ordinary task
    and hold up the real-time thread waiting for the GIL.

    Files are written in submission order, each atomically (``name.partial``, then a rename), so a reader
    never sees half a file and never an older version after a newer one."""

    def __init__(self) -> None:
        import queue  # noqa: PLC0415
        import threading  # noqa: PLC0415

        self._queue: "queue.SimpleQueue[tuple[str, str] | None]" = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, name="file_writer", daemon=True)
        self._thread.start()

    @staticmethod
    def write_now(path: str, text: str) -> None:
        from pathlib import Path  # noqa: PLC0415

        target = Path(path)
        partial = target.with_name(target.name + ".partial")
        partial.write_text(text)
        partial.replace(target)  # atomic: a reader never sees half a file

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            try:
                self.write_now(*item)
            except OSError as err:
                print(f"file_writer: {item[0]}: {err}", file=sys.stderr, flush=True)

    def submit(self, path: str, text: str) -> None:
        self._queue.put((path, text))

    def close(self, timeout_s: float = 5.0) -> None:
        """Write whatever is queued (at most ``timeout_s``), then stop the thread."""
        self._queue.put(None)
        self._thread.join(timeout_s)


def declare_bus_impairment(node: Node, stream: str):
    """The shared-bus impairment this receiver applies to ``stream``, or None on an ideal bus.

    Declared on the receiving node (the schema's group ``bus_impairment``): delay and jitter in control
    cycles, loss probability, seed.
    """
    from ...bus.impairment import BusImpairment  # noqa: PLC0415

    bus = declare_node_parameters(node, "bus_impairment")
    impairment = BusImpairment(bus.bus_delay_cycles, bus.bus_jitter_cycles, bus.bus_loss_probability, bus.bus_seed)
    return None if impairment.is_ideal else impairment.for_stream(stream)


class BusLink:
    """What a receiver makes of one shared-bus stream: every sample of step k is offered to the
    impairment in step k, and the receiver uses the newest one delivered by then (held otherwise).

    The receiver still waits in lockstep for the sample of step k to arrive over DDS before it
    answers, so an impaired run stays deterministic; only what it then *uses* is delayed or lost.
    """

    def __init__(self, impairment, held=None) -> None:
        """``held``: what the receiver uses before the first sample crosses the bus."""
        self.impairment = impairment
        self.held = held

    def use(self, step: int, sample):
        """``sample`` is what DDS delivered for ``step``; None means the sender is gone (not a bus loss)."""
        if self.impairment is None or sample is None:
            return sample
        self.impairment.send(step, sample)
        delivered = self.impairment.latest(step)
        if delivered is not None:
            self.held = delivered
        return self.held


class PublisherGuard:
    """Detects a second, foreign publisher on a control-critical topic this node subscribes to.

    The matched-publisher count is a local query, cheap enough for every step; only when it
    exceeds one does the guard ask the graph who publishes. Publishers that all carry the expected
    node name are a restart (the old writer lingers until its DDS lease expires), not an intruder.
    This rclpy does not say which publisher sent a message, so while a foreign one is present the
    receiver applies nothing from the topic (fail-safe) instead of trying to sort the samples.
    """

    def __init__(self, node: Node, subscription, topic: str, expected_node: str) -> None:
        self.node = node
        self.subscription = subscription
        self.topic = topic
        self.expected_node = expected_node
        self._checked_count = 1
        self._foreign: list[str] = []
        self.detections = 0

    def foreign_publishers(self) -> list[str]:
        # the handle's own count: Subscription.get_publisher_count() adds only a context manager, and
        # this runs for every guarded topic every step
        count = self.subscription.handle.get_publisher_count()
        if count <= 1:
            self._checked_count = count
            self._foreign = []
            return self._foreign
        if count != self._checked_count:
            self._checked_count = count
            infos = self.node.get_publishers_info_by_topic(self.topic)
            foreign = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos
                              if i.node_name != self.expected_node})
            if any(i.node_name == "_NODE_NAME_UNKNOWN_" for i in infos):
                # Discovery has not told us who this writer is yet (a restart does this for a moment):
                # hold it for foreign now, but ask again next step instead of caching the verdict.
                self._checked_count = -1
            if foreign and not self._foreign:
                self.detections += 1
                self.node.get_logger().error(f"foreign publisher(s) {', '.join(foreign)} on {self.topic}: "
                                             "not applying this topic while they are present")
            self._foreign = foreign
        return self._foreign
