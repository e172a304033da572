"""Parameters like a ROS node's (issue 13 item 3), over real DDS with real node processes.

Each node declares only the schema parameters it reads, with descriptions and the loader's bounds
as ranges; a run-time change goes through the one loader (refused with its reason, or applied), and
a read-only parameter is refused. The corner is started as a user starts it, with the project's
parameter file (whose ``/**`` section holds every node's parameters).
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest
from node_param_trace import traced_reads

from vehicle_dcc import topics
from vehicle_dcc.params import NODE_LOCAL_GROUPS, RUNTIME_PARAMETERS, load_config, node_local_specs, parameter_specs
from vehicle_dcc.sim.batch import node_parameter_names

ROOT = Path(__file__).resolve().parents[2]
PARAMS_FILE = ROOT / "config" / "vehicle_dcc.yaml"
STROKE_SERVO = ROOT / "config" / "stroke_servo_corners.yaml"
WAIT_S = 120.0  # a node's start on a loaded 2-core machine (imports, the compiled kernels of the plant)
# rclpy's own parameters on every node (not the project's)
ROS_OWN = {"use_sim_time", "start_type_description_service"}
# node-local groups a role declares only in some modes: a corner receives a shared-bus stream in servo mode only
ONLY_SOMETIMES = {"corner_controller": {"bus_impairment"}}


def check_own_parameters(client: "Client", role: str, names: set[str], overridden: dict[str, object]) -> None:
    """The node's non-project parameters are exactly params.NODE_LOCAL_PARAMETERS[role] and its groups (those
    declared only in some modes may be missing), each at its schema default unless ``overridden``."""
    from rclpy.parameter import parameter_value_to_python

    own = {n for n in names if "." not in n} - ROS_OWN
    always = {n for key in (role, *NODE_LOCAL_GROUPS[role]) if key not in ONLY_SOMETIMES.get(role, ())
              for n in node_local_specs(key)}
    every = set(node_local_specs(role, with_groups=True))
    assert always <= own <= every, (sorted(always - own), sorted(own - every))
    listed = sorted(own)
    values = client.call(lambda: client.params.get_parameters(listed)).values
    specs = node_local_specs(role, with_groups=True)
    got = {n: parameter_value_to_python(v) for n, v in zip(listed, values)}
    want = {n: overridden.get(n, specs[n].default) for n in listed}
    assert got == want


def test_each_node_declares_exactly_what_its_core_objects_read():
    """The derived NODE_PARAMETERS against a trace, by hand, of every field the plant, a corner (each mode,
    inner loop and force loop) and the M-PID law read: nothing read is undeclared, nothing declared is unread.
    (Mutation: params.traced_reads no longer varies a choice it sees read -> the corner misses the
    stroke-servo cascade's servo.* gains.)"""
    reads = traced_reads()
    for node, read in reads.items():
        declared = set(node_parameter_names(node))
        assert read - declared == set(), f"{node} reads parameters it does not declare"
        assert declared - read == set(), f"{node} declares parameters it never reads"
    assert set(node_parameter_names("imu_logger")) == set(parameter_specs())  # it records them all


def _start(module: str, *ros_args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", f"vehicle_dcc.ros.nodes.{module}", "--ros-args",
                             "--params-file", str(PARAMS_FILE), *ros_args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=dict(os.environ), text=True)


def _stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)  # the nodes turn it into a normal shutdown
    try:
        out, _ = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out


class Client:
    """A node of the test's own, in its own context (its own DDS participant), with a parameter client."""

    def __init__(self, target: str, name: str = "parameter_test_client") -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter_client import AsyncParameterClient

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.params = AsyncParameterClient(self.node, target)

    def wait_for_node(self, proc: subprocess.Popen) -> None:
        deadline = time.monotonic() + WAIT_S
        while not self.params.services_are_ready():
            assert proc.poll() is None, f"the node exited: {_stop(proc)}"
            assert time.monotonic() < deadline, "the node's parameter services did not appear"
            self.executor.spin_once(timeout_sec=0.1)

    def call(self, send, timeout_s: float = 30.0, resend_s: float = 2.0):
        """Send a request (``send()`` returns its future) and wait for the answer.

        A service shows as ready once its request reader matched our request writer, which can be
        before its response writer matched our response reader; a response sent in that window is
        lost (the known DDS race of ROS 2 services: ros2/rmw_cyclonedds#74, ros2/rclcpp#1152). A fresh
        clone's suite lost one so on a quiet machine. Every request here is idempotent (list, get,
        describe, and set to the same value), so a request with no answer after ``resend_s`` is sent
        again, until ``timeout_s``.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            future = send()
            self.executor.spin_until_future_complete(
                future, timeout_sec=max(0.0, min(resend_s, deadline - time.monotonic())))
            if future.done():
                return future.result()
            assert time.monotonic() < deadline, "no answer from the parameter service"

    def get(self, name: str):
        from rclpy.parameter import parameter_value_to_python

        return parameter_value_to_python(self.call(lambda: self.params.get_parameters([name])).values[0])

    def set(self, name: str, value):
        from rclpy.parameter import Parameter

        return self.call(lambda: self.params.set_parameters([Parameter(name, value=value)])).results[0]

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture(scope="module")
def corner():
    """A DCC corner l1 process started with the project's parameter file and the stroke-servo corners (whose
    impedance rule takes live gains, RUNTIME_PARAMETERS), and a client."""
    proc = _start("corner_controller", "-r", "__node:=corner_controller_l1", "-p", "corner:=l1",
                  "--params-file", str(STROKE_SERVO))
    client = Client("/" + topics.node_name_corner("l1"))
    try:
        client.wait_for_node(proc)
        yield proc, client
    finally:
        client.close()
        _stop(proc)


def test_a_corner_lists_only_its_own_parameters(corner):
    _, client = corner
    names = set(client.call(client.params.list_parameters).result.names)
    project = {n for n in names if "." in n}
    assert project == set(node_parameter_names("corner_controller"))
    assert "mpid.kp_pitch" not in names and "passive.damping_n_s_m" not in names
    assert {"corner", "mode", "sensor_timeout_s"} <= names
    # every own parameter is the schema's (mutation: a node declaring one by hand that the schema lacks)
    check_own_parameters(client, "corner_controller", names, {"corner": "l1"})


def test_descriptors_carry_the_loaders_description_range_and_writability(corner):
    _, client = corner
    specs = parameter_specs()
    names = ["dcc.stiffness", "dcc.damping", "actuator.supply_pressure_pa", "simulation.control_period_s",
             "servo.inner_loop", "corner"]
    described = {d.name: d for d in client.call(lambda: client.params.describe_parameters(names)).descriptors}
    for name in names[:-1]:
        spec, d = specs[name], described[name]
        assert d.description.startswith(spec.description)
        assert d.read_only == (name not in RUNTIME_PARAMETERS["corner_controller"])
        if spec.kind is float and (spec.low is not None or spec.high is not None):
            (r,) = d.floating_point_range
            assert r.from_value == (spec.low if spec.low is not None else -math.inf)
            assert r.to_value == (spec.high if spec.high is not None else math.inf)
    assert described["servo.inner_loop"].additional_constraints.startswith("one of flow_linearized")
    assert described["corner"].read_only


@pytest.mark.parametrize("value, reason", [
    ("banana", "dcc.stiffness = 'banana': expected a number"),  # the loader's reason
    (-5.0, "dcc.stiffness"),  # below the declared range: rclpy's range check names parameter and range
    ([1.0, 2.0], "dcc.stiffness = [1.0, 2.0]: expected a number"),
])
def test_a_bad_value_is_refused_with_the_reason_and_the_value_stays(corner, value, reason):
    _, client = corner
    before = client.get("dcc.stiffness")
    result = client.set("dcc.stiffness", value)
    assert not result.successful
    assert reason in result.reason
    assert client.get("dcc.stiffness") == before
    (d,) = client.call(lambda: client.params.describe_parameters(["dcc.stiffness"])).descriptors
    assert d.type == 3  # still PARAMETER_DOUBLE, the type of the value it kept


def test_an_open_bound_is_the_loaders_to_refuse(corner):
    """B_d > 0: the ROS range cannot say "open", rclpy lets 0 through, the loader refuses it."""
    _, client = corner
    result = client.set("dcc.damping", 0.0)
    assert not result.successful and "dcc.damping = 0.0: must be > 0.0" in result.reason


def test_a_read_only_parameter_is_refused(corner):
    _, client = corner
    before = client.get("actuator.supply_pressure_pa")
    result = client.set("actuator.supply_pressure_pa", 2.0e7)
    assert not result.successful and "read-only" in result.reason and "actuator.supply_pressure_pa" in result.reason
    assert client.get("actuator.supply_pressure_pa") == before
    result = client.set("mode", "servo")
    assert not result.successful and "read-only" in result.reason


def test_a_good_impedance_gain_is_applied_from_the_next_step(corner):
    """The test plays the plant: step 0's sensors, then K_d tripled over DDS, then step 1's sensors.
    The corner's answer to step 1 is bit for bit the in-process law's with the gain changed between
    the two steps (and not the answer of the unchanged law)."""
    import rclpy
    from vehicle_dcc_msgs.msg import ChamberPressures, CornerTelemetry, StrokeState, ValveCommand

    from vehicle_dcc.control import CornerController
    from vehicle_dcc.ros.nodes.common import CONTROL_QOS, period_ns, step_stamp
    from vehicle_dcc.ros.nodes.convert import measurement_messages, stamp
    from vehicle_dcc.signals import CornerMeasurement

    proc, client = corner
    config = load_config(PARAMS_FILE, STROKE_SERVO)
    plant = rclpy.create_node(topics.PLANT_NODE, context=client.context)  # named as the plant the corner expects
    telemetry: dict[int, CornerTelemetry] = {}
    plant.create_subscription(CornerTelemetry, topics.corner_telemetry("l1"),
                              lambda m: telemetry.setdefault(int(m.step), m), CONTROL_QOS)
    plant.create_subscription(ValveCommand, topics.corner_valve_current("l1"), lambda _: None, CONTROL_QOS)
    pressure_pub = plant.create_publisher(ChamberPressures, topics.corner_pressure("l1"), CONTROL_QOS)
    stroke_pub = plant.create_publisher(StrokeState, topics.corner_stroke("l1"), CONTROL_QOS)
    client.executor.add_node(plant)
    samples = [CornerMeasurement(step=k, cap_pressure_pa=6.0e6, rod_pressure_pa=2.0e6, stroke_m=0.001 * k,
                                 stroke_rate_m_s=0.0) for k in range(2)]

    def answer(k: int) -> CornerTelemetry:
        pressures, stroke = measurement_messages(samples[k], "l1", stamp(step_stamp(k, period_ns(config))))
        deadline = time.monotonic() + WAIT_S
        while k not in telemetry:  # re-sent, as the plant re-sends, until the corner answered
            assert time.monotonic() < deadline and proc.poll() is None, "the corner did not answer"
            pressure_pub.publish(pressures)
            stroke_pub.publish(stroke)
            client.executor.spin_once(timeout_sec=0.1)
        return telemetry[k]

    try:
        first = answer(0)
        stiffness = 3.0 * client.get("dcc.stiffness")
        result = client.set("dcc.stiffness", int(stiffness))  # an integer, as `ros2 param set` sends 9000
        assert result.successful, result.reason
        assert client.get("dcc.stiffness") == stiffness and isinstance(client.get("dcc.stiffness"), float)
        second = answer(1)
    finally:
        client.executor.remove_node(plant)
        plant.destroy_node()
    changed, unchanged = CornerController("l1", config, "dcc"), CornerController("l1", config, "dcc")
    for law in (changed, unchanged):
        law.update(samples[0])
    assert (first.stroke_reference, first.current) == (changed.stroke_reference_m, changed.current_a)
    changed.set_impedance_gains(replace(config.dcc, stiffness=stiffness))
    changed.update(samples[1])
    unchanged.update(samples[1])
    assert (second.stroke_reference, second.current) == (changed.stroke_reference_m, changed.current_a)
    assert second.stroke_reference != unchanged.stroke_reference_m, "the gain change has no effect to observe"
    client.set("dcc.stiffness", config.dcc.stiffness)


@pytest.mark.parametrize("module, role, extra", [
    ("plant_sim", "plant_sim", ["-p", "controller:=dcc"]),  # waits for corners that never come: stays up
    ("mpid_controller", "mpid_controller", []),
    ("imu_logger", "imu_logger", ["-p", "output:={tmp}/bag"]),
])
def test_every_node_starts_with_the_whole_parameter_file_and_declares_its_own_part(module, role, extra, tmp_path):
    """config/vehicle_dcc.yaml puts every section under /**: a node without allow_undeclared_parameters
    ignores the overrides of names it does not declare, and takes those it does."""
    overlay = tmp_path / "overlay.yaml"
    name = next(n for n in node_parameter_names(role) if parameter_specs()[n].kind is float)
    value = parameter_specs()[name].default * 1.01 if parameter_specs()[name].default else 1.0e-3
    section, key = name.split(".")
    overlay.write_text(f"/**:\n  ros__parameters:\n    {section}:\n      {key}: {value!r}\n"
                       f"    mpid:\n      kp_pitch: 0.3\n")
    proc = _start(module, *[a.format(tmp=tmp_path) for a in extra], "--params-file", str(overlay))
    target = {"plant_sim": topics.PLANT_NODE, "mpid_controller": topics.MPID_NODE, "imu_logger": topics.LOGGER_NODE}
    client = Client("/" + target[module])
    try:
        client.wait_for_node(proc)
        names = set(client.call(client.params.list_parameters).result.names)
        assert {n for n in names if "." in n} == set(node_parameter_names(role))
        assert client.get(name) == value
        overridden = {"controller": "dcc", "output": f"{tmp_path}/bag"}
        check_own_parameters(client, role, names, {k: v for k, v in overridden.items() if f"{k}:=" in " ".join(extra)})
    finally:
        client.close()
        out = _stop(proc)
    assert "Traceback" not in out, out


def test_a_node_stopped_while_it_is_being_built_exits_cleanly():
    """The parameter services answer from the first line of a node's constructor, so a SIGTERM (a
    client that saw them and stops the node, an orchestrator) can land before the node is built: the
    next create_* call then fails on the shut-down context. That is a clean stop, not a traceback."""
    script = (
        "import os, signal, sys\n"
        "from std_msgs.msg import Int64MultiArray\n"
        "from rclpy.node import Node\n"
        "from vehicle_dcc.ros.nodes.common import run_node\n"
        "class Slow(Node):\n"
        "    def __init__(self):\n"
        "        super().__init__('slow_to_build')\n"
        "        os.kill(os.getpid(), signal.SIGTERM)\n"
        "        self.create_publisher(Int64MultiArray, 'after_the_signal', 1)\n"
        "sys.exit(run_node(Slow, args=['slow']))\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr and "stopped while starting" in out.stderr


def test_the_shipped_velocity_compensated_corner_refuses_live_impedance_gains():
    """Its impedance is force_loop.*, fixed for the run: a dcc.* change is refused with that reason, not
    taken and ignored (mutation: drop check_change in the corner node -> the change succeeds)."""
    proc = _start("corner_controller", "-r", "__node:=corner_controller_r2", "-p", "corner:=r2")
    client = Client("/" + topics.node_name_corner("r2"))
    try:
        client.wait_for_node(proc)
        before = client.get("dcc.stiffness")
        result = client.set("dcc.stiffness", 2.0 * before)
        assert not result.successful and "velocity-compensated" in result.reason, result.reason
        assert client.get("dcc.stiffness") == before
    finally:
        client.close()
        proc.terminate()
        proc.wait()


ROLE_OF_KIND = {"plant": "plant_sim", "corner": "corner_controller", "mpid": "mpid_controller", "logger": "imu_logger"}


@pytest.mark.parametrize("controller, timing", [("hps", "lockstep"), ("dcc", "realtime"), ("mpid", "lockstep"),
                                                ("mpid", "realtime")])
def test_every_parameter_the_launch_code_passes_is_one_its_node_declares(controller, timing, tmp_path):
    """rclpy ignores an override of a name a node does not declare, so a misspelt `-p name:=value` in the launch
    code would go unseen: every one it passes (with every option on) names a parameter of that node's schema, and
    each node-local value passes its spec. No process starts. Mutation: launch passes late_references:=hold."""
    import yaml

    from vehicle_dcc.bus.impairment import BusImpairment
    from vehicle_dcc.reliability.faults import parse_faults
    from vehicle_dcc.ros.launch import bus_params, plan_nodes

    config = load_config()
    faults = parse_faults(["nan:l1@1.0", "delay:l1@2.0", "delay:mpid@2.0"] if controller == "mpid"
                          else ["nan:l1@1.0", "delay:l1@2.0"], config.axles)
    nodes = plan_nodes(config, "convex10", controller, tmp_path, record=str(tmp_path / "bag"), timing=timing,
                       step_timeout_s=5.0, sensor_faults=[f for f in faults if f.is_sensor_fault],
                       delay_faults=[f for f in faults if f.kind == "delay"], run_steps=100,
                       bus_params=bus_params(BusImpairment(1, 1, 0.1, 3)), observers=1, rt_scheduling=True,
                       cpu_affinity={"plant": "0", "corner": "1", "mpid": "1"},
                       hold_steps=[5] if timing == "lockstep" else [],
                       corner_kills=[("l1", 5)] if timing == "lockstep" else [])
    assert {n.kind for n in nodes} >= {"plant", "logger"}
    for node in nodes:
        role = ROLE_OF_KIND[node.kind]
        local = node_local_specs(role, with_groups=True)
        known = set(local) | set(node_parameter_names(role)) | ROS_OWN
        passed = [node.argv[i + 1] for i, a in enumerate(node.argv) if a == "-p"]
        for item in passed:
            name, _, text = item.partition(":=")
            assert name in known, f"{node.name}: -p {item} names no parameter the node declares"
            if name in local:
                local[name].check(yaml.safe_load(text))
