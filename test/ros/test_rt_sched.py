"""Real-time scheduling option (vehicle_dcc.ros.rt_sched): SCHED_FIFO per node kind, applied once the graph
is up, reported per node, a refusal named (never silent), and a lockstep run that stays bit-identical."""
import json
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from graph_checks import assert_moves, assert_same_record, rough_road

from vehicle_dcc import topics
from vehicle_dcc.errors import ConfigError
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.ros import rt_sched
from vehicle_dcc.ros.orchestrate import run_ros
from vehicle_dcc.sim.engine import run_inproc

# setpriv without CAP_SYS_NICE in the bounding set: the process (root here) is refused SCHED_FIFO.
NO_SYS_NICE = ["setpriv", "--bounding-set=-sys_nice"]


def _fifo_allowed() -> bool:
    probe = subprocess.run([sys.executable, "-c", "import os; os.sched_setscheduler(0, os.SCHED_FIFO, "
                            "os.sched_param(1))"], capture_output=True)
    return probe.returncode == 0


def test_affinity_and_priority_are_checked_with_clear_errors():
    assert rt_sched.parse_affinity("") == ()
    assert rt_sched.parse_affinity("1,0") == (0, 1)
    assert rt_sched.parse_affinity("0-1") == (0, 1)
    for bad in ("x", "1-0", "-1", "0,,1"):
        with pytest.raises(ConfigError, match="cpu_affinity"):
            rt_sched.parse_affinity(bad)
    for bad in (-1, 100, 1.5, True):
        with pytest.raises(ConfigError, match="rt_priority"):
            rt_sched.check_priority(bad)
    with pytest.raises(ConfigError, match="rt_sending_priority = 100"):
        rt_sched.check_priority(100, "rt_sending_priority")
    # by how soon each node's work is due: the corners inside the cycle, the central node's one cycle later;
    # the plant's sending of a step's samples, which every corner waits for, above them all
    assert rt_sched.PRIORITIES["corner"] > rt_sched.PRIORITIES["plant"] > rt_sched.PRIORITIES["mpid"] > 0
    assert rt_sched.PLANT_SENDING_PRIORITY > rt_sched.PRIORITIES["corner"]


def test_the_sending_priority_moves_the_calling_thread_only():
    """rt_sched.set_thread_priority, as the plant raises its main thread around a step's sending: the other
    threads (Fast DDS's, here one stand-in) keep the process's priority, and lowering it again works."""
    if not _fifo_allowed():
        code = "from vehicle_dcc.ros import rt_sched; print(rt_sched.set_thread_priority(70))"
        out = subprocess.run([*NO_SYS_NICE, sys.executable, "-c", code], capture_output=True, text=True, check=True)
        assert out.stdout.strip() != "None"  # refused in words, never silently
        return
    code = ("import json, os, threading, time; from vehicle_dcc.ros import rt_sched\n"
            "t = threading.Thread(target=lambda: time.sleep(2), daemon=True); t.start()\n"
            "assert rt_sched.apply(50)['applied']\n"
            "up = rt_sched.set_thread_priority(70)\n"
            "prio = {int(x): os.sched_getparam(int(x)).sched_priority for x in os.listdir('/proc/self/task')}\n"
            "down = rt_sched.set_thread_priority(50)\n"
            "print(json.dumps([up, down, prio[threading.get_native_id()], prio[t.native_id], "
            "os.sched_getparam(0).sched_priority]))")
    up, down, raised, other, lowered = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True,
                                                                 text=True, check=True).stdout)
    assert up is None and down is None
    assert (raised, other, lowered) == (70, 50, 50)


def test_apply_in_a_child_process_sets_every_thread_or_names_the_refusal():
    code = ("import json, threading, os; from vehicle_dcc.ros import rt_sched\n"
            "t = threading.Thread(target=lambda: __import__('time').sleep(2)); t.start()\n"
            "r = rt_sched.apply(1, (0,)); r['policies'] = [os.sched_getscheduler(int(x)) for x in "
            "os.listdir('/proc/self/task')]; print(json.dumps(r))")
    refused = json.loads(subprocess.run([*NO_SYS_NICE, sys.executable, "-c", code], capture_output=True, text=True,
                                        check=True).stdout)
    assert refused["applied"] is False and refused["error"].startswith("EPERM")
    assert os.SCHED_FIFO not in refused["policies"]
    if not _fifo_allowed():
        return  # the refusal above is what this machine can show; the grant is shown where it is allowed
    granted = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                        check=True).stdout)
    assert granted["applied"] is True and granted["threads"] >= 2
    assert set(granted["policies"]) == {os.SCHED_FIFO}


def test_lockstep_run_under_rt_scheduling_is_bit_identical_and_reports_each_node(tmp_path):
    config = load_config()
    scenario = rough_road(0.5)  # every wheel on a rough road from step 0
    inproc = run_inproc(config, scenario, "dcc")
    ros = run_ros(config, scenario, "dcc", run_dir=tmp_path, rt_scheduling=True)
    assert_moves(inproc.record, "dcc")
    assert_same_record(ros.record, inproc.record, controller="dcc")  # every signal, bit for bit
    assert json.dumps(ros.metrics, sort_keys=True) == json.dumps(inproc.metrics, sort_keys=True)
    nodes = ros.extra["scheduling"]["nodes"]
    expected = {topics.PLANT_NODE, *(topics.node_name_corner(c) for c in config.vehicle.geometry.ids)}
    assert set(nodes) == expected
    assert {n: r["priority"] for n, r in nodes.items()} == {
        n: rt_sched.PRIORITIES["plant" if n == topics.PLANT_NODE else "corner"] for n in expected}
    if _fifo_allowed():
        assert ros.extra["scheduling"]["refused"] is False
        assert all(r["applied"] for r in nodes.values())
        # the plant tried its sending priority once the graph was up, so a refusal would be named here
        plant = nodes[topics.PLANT_NODE]
        assert (plant["sending_priority"], plant["sending_error"]) == (rt_sched.PLANT_SENDING_PRIORITY, None)


def test_refused_rt_scheduling_is_reported_by_every_node_not_silently(tmp_path):
    config = load_config()
    scenario = replace(load_scenario("convex10"), duration_s=0.3)
    ros = run_ros(config, scenario, "dcc", run_dir=tmp_path, rt_scheduling=True,
                  process_prefix=lambda kind, target: NO_SYS_NICE)
    sched = ros.extra["scheduling"]
    assert sched["refused"] is True
    assert len(sched["nodes"]) == 1 + len(config.vehicle.geometry.ids)
    assert all(not r["applied"] and r["error"].startswith("EPERM") for r in sched["nodes"].values())
    assert "refused in 7 of 7 processes" in sched["summary"] and "EPERM" in sched["summary"]
    assert ros.extra["completed"] is True  # the run itself goes on with ordinary scheduling


def test_cli_rejects_an_unknown_node_kind_for_affinity():
    out = subprocess.run([sys.executable, "-m", "vehicle_dcc.cli", "simulate", "--engine", "ros", "--controller",
                          "dcc", "--scenario", "convex10", "--cpu-affinity", "logger=0"], capture_output=True,
                         text=True)
    assert out.returncode == 2
    assert "'logger'" in out.stderr and "Traceback" not in out.stderr


@pytest.fixture(scope="module")
def realtime_mpid(tmp_path_factory):
    """A real-time M-PID run under rt scheduling whose central node holds back one set of references for 0.1 s
    (delay:mpid@0.2+0.1), with the nodes' trace on (nodes.trace): (run folder, trace folder, result). The
    clock test and the held-reference test check it."""
    from vehicle_dcc.ros.nodes.trace import TRACE_ENV

    tmp = tmp_path_factory.mktemp("realtime_mpid")
    scenario = replace(load_scenario("convex10"), duration_s=0.8)
    ros = run_ros(load_config(), scenario, "mpid", run_dir=tmp / "run", timing="realtime", rt_scheduling=True,
                  faults=["delay:mpid@0.2+0.1"], process_env={TRACE_ENV: str(tmp / "trace")})
    return tmp / "run", tmp / "trace", ros


@pytest.mark.parametrize("controller", ["dcc", "mpid"])
def test_real_time_clock_starts_only_once_every_node_took_its_scheduling(tmp_path, controller, request):
    """The step-0 handshake: the plant starts its 4 ms clock only after every controller answered step 0,
    and a controller takes its scheduling just before its first answer (the M-PID node before its first
    references, which a servo corner's first answer waits for). So every node, the M-PID node included,
    was under its scheduling before the first timed step, however slow the start-up on this machine.
    (The M-PID run is the module's, whose one delayed set of references comes long after step 0.)"""
    config = load_config()
    if controller == "mpid":
        ros = request.getfixturevalue("realtime_mpid")[2]
    else:
        scenario = replace(load_scenario("convex10"), duration_s=0.4)
        ros = run_ros(config, scenario, controller, run_dir=tmp_path, timing="realtime", rt_scheduling=True)
    rt = ros.extra["realtime"]
    nodes = ros.extra["scheduling"]["nodes"]
    expected = {topics.PLANT_NODE, *(topics.node_name_corner(c) for c in config.vehicle.geometry.ids)}
    if controller == "mpid":
        expected.add(topics.MPID_NODE)
    assert set(nodes) == expected
    assert rt["clock_start_monotonic_s"] > 0.0
    for name, report in nodes.items():
        assert report["applied_monotonic_s"] < rt["clock_start_monotonic_s"], name
    assert 0 not in rt["missed_steps"]  # step 0 is the handshake: no deadline of its own
    assert len(rt["missed_steps"]) == rt["deadline_misses"]
    assert rt["stolen_s"] is None or rt["stolen_s"] >= 0.0
    if _fifo_allowed():
        assert all(r["applied"] for r in nodes.values())


def test_in_real_time_servo_corners_hold_the_newest_reference_while_the_central_node_is_late(realtime_mpid):
    """The central node holds back one set of references for 0.1 s (delay:mpid@0.2+0.1): in real time the
    plant goes on, and so do the servo corners (late_reference:=hold), each answering the steps whose own
    reference has not come with the newest one it has. The run counts those steps per corner
    (realtime.late_references) apart from its deadline misses; SecOC judged every reference that came (none
    forged or replayed). With the nodes' trace on (nodes.trace), each corner noted every held step."""
    run_dir, trace, ros = realtime_mpid
    config = load_config()
    late = ros.extra["realtime"]["late_references"]
    corners = config.vehicle.geometry.ids
    assert late["complete"] is True and set(late["per_corner"]) == set(corners)
    assert all(n >= 1 for n in late["per_corner"].values()), late
    assert late["total"] == sum(late["per_corner"].values())
    assert any(step >= 50 for step in late["steps"]), late  # held from the delayed step (0.2 s) on
    for corner in corners:
        stats = json.loads((run_dir / f"corner_stats_{corner}.json").read_text())
        assert stats["late_reference"] == "hold"
        assert stats["references"]["forged"] == 0 and stats["references"]["replayed"] == 0
        events = [json.loads(line) for line in
                  (trace / f"trace_{topics.node_name_corner(corner)}.json").read_text().splitlines()]
        held = [e for e in events if e[1] == "held"]
        assert len(held) == stats["late_references"] and all(e[3] < e[2] - 1 for e in held), corner
    assert (trace / f"trace_{topics.PLANT_NODE}.json").exists()
    assert (trace / f"trace_{topics.MPID_NODE}.json").exists()


def test_only_a_real_time_run_gives_controllers_the_newest_sample_and_servo_corners_the_held_reference(tmp_path):
    """plan_nodes: in real time every corner and the M-PID node take only their newest sensor (IMU) sample
    (newest_sample_only, a KEEP_LAST 1 reader) and servo corners hold a late reference; in lockstep none
    does, so each sample is a step answered in turn and the graph stays bit-identical to the engine."""
    from vehicle_dcc.ros.launch import plan_nodes

    config = load_config()
    for timing in ("lockstep", "realtime"):
        (tmp_path / timing).mkdir()
        nodes = plan_nodes(config, "convex10", "mpid", tmp_path / timing, record=None, timing=timing,
                           step_timeout_s=5.0, sensor_faults=())
        controllers = [n for n in nodes if n.kind in ("corner", "mpid")]
        assert len(controllers) == len(config.vehicle.geometry.ids) + 1
        for n in controllers:
            assert ("newest_sample_only:=true" in n.argv) == (timing == "realtime"), (timing, n.name)
            if n.kind == "corner":
                assert ("late_reference:=hold" in n.argv) == (timing == "realtime"), (timing, n.name)


def test_a_controller_asked_for_the_newest_sample_only_keeps_one(rclpy_context):
    """The corner's sensor readers and the M-PID node's IMU reader: KEEP_LAST 1 with newest_sample_only, the
    control loop's deep best-effort history without (a lockstep plant waits for every sample)."""
    from rclpy.parameter import Parameter

    from vehicle_dcc.ros.nodes.common import CONTROL_READER_QOS
    from vehicle_dcc.ros.nodes.corner_controller import CornerControllerNode

    for newest in (False, True):
        node = CornerControllerNode("l1", context=rclpy_context, parameter_overrides=[
            Parameter("corner", value="l1"), Parameter("newest_sample_only", value=newest)])
        try:
            depths = {node.pressure_sub.qos_profile.depth, node.stroke_sub.qos_profile.depth}
            assert depths == ({1} if newest else {CONTROL_READER_QOS.depth})
        finally:
            node.destroy_node()


def test_a_sending_priority_not_above_the_nodes_own_is_refused_by_name(rclpy_context):
    """rt_sending_priority raises the plant's main thread above the corners only if it is above the plant's
    own rt_priority; anything else is a clear error naming the value (0 leaves the priority as it is)."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from vehicle_dcc.ros.nodes.scheduling import RtScheduling

    def scheduling(sending: int) -> RtScheduling:
        node = Node("plant_sim", context=rclpy_context, parameter_overrides=[
            Parameter("rt_priority", value=50), Parameter("rt_sending_priority", value=sending)])
        try:
            return RtScheduling(node, sending=True)
        finally:
            node.destroy_node()

    assert scheduling(70).sending_priority == 70
    assert scheduling(0).sending_priority == 0
    for bad in (40, 50):
        with pytest.raises(ConfigError, match=f"rt_sending_priority = {bad}: 0 \\(off\\) or above rt_priority \\(50\\)"):
            scheduling(bad)
    with pytest.raises(ConfigError, match="rt_sending_priority = 120"):
        scheduling(120)
