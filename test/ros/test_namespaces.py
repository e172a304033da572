"""Two trucks on one ROS domain (issue 13 item 4): relative topic names, a namespace per truck.

The names and their checks are pure; the runs are real graphs over DDS, both at once on the test
session's domain, each compared with the in-process engine bit for bit.
"""
from __future__ import annotations

import json
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from graph_checks import assert_moves, assert_same_record, assert_same_telemetry, rough_road
from proc_guard import run_guarded

from vehicle_dcc import topics
from vehicle_dcc.errors import ConfigError
from vehicle_dcc.params import load_config

CLI = [sys.executable, "-m", "vehicle_dcc.cli"]


@pytest.mark.parametrize("good", ["/", "/truck1", "/fleet/truck_2", "/_a"])
def test_a_ros_namespace_is_taken(good):
    assert topics.validate_namespace(good) == good


@pytest.mark.parametrize("bad, why", [
    ("truck2", "must start with /"), ("/truck2/", "must not end with /"), ("/a//b", "empty token"),
    ("/2truck", "token '2truck'"), ("/truck-2", "token 'truck-2'"), ("", "absolute ROS namespace"),
])
def test_a_bad_namespace_is_refused_naming_it(bad, why):
    with pytest.raises(ConfigError, match=f"namespace {bad!r}: .*{why}"):
        topics.validate_namespace(bad)


def test_a_bad_namespace_on_the_command_line_is_one_line_and_status_2():
    out = run_guarded([*CLI, "simulate", "--engine", "ros", "--controller", "dcc", "--scenario", "convex10",
                       "--namespace", "truck 2"])
    assert out.returncode == 2
    assert "namespace 'truck 2'" in out.stderr and "Traceback" not in out.stderr


def test_names_resolve_in_a_namespace_and_back():
    for name in (topics.IMU, topics.CLOCK, topics.corner_pressure("r3"), topics.PLANT_STATE):
        assert not name.startswith("/")
        assert topics.resolve(name) == "/" + name
        assert topics.resolve(name, "/truck2") == "/truck2/" + name
        assert topics.relative(topics.resolve(name, "/truck2"), "/truck2") == name
        assert topics.relative(topics.resolve(name, "/truck1"), "/truck2") is None
    assert topics.clock_remap("/") == []
    assert topics.clock_remap("/truck2") == ["-r", "/clock:=/truck2/clock"]


def _run(namespace, config, scenario, controller, tmp_path):
    from vehicle_dcc.ros.orchestrate import run_ros

    return run_ros(config, scenario, controller, record=tmp_path / namespace.strip("/") / "bag",
                   run_dir=tmp_path / namespace.strip("/") / "run", namespace=namespace)


def _cli(capsys, *argv: str) -> tuple[int, str, str]:
    """The command line's own main in this process (as its console script calls it): (status, stdout, stderr)."""
    from vehicle_dcc.cli import main

    capsys.readouterr()
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_two_trucks_run_at_once_on_one_domain_without_cross_talk(tmp_path, ros_domain_id, capsys):
    """/truck1 runs DCC, /truck2 runs DCC with another impedance, at the same time on the session's
    domain, each with its own logger. Cross-talk of any sensor, valve or clock sample would break the
    bit-identity of each with its own in-process run (the two rides differ); each graph and each bag
    holds only its own namespace's topics; report and replay read the namespaced bags."""
    from vehicle_dcc.ros.launch import ORCHESTRATOR_NODE
    from vehicle_dcc.sim.engine import run_inproc

    scenario = rough_road(0.8)  # every wheel on a rough road from step 0
    base = load_config()
    configs = {"/truck1": base, "/truck2": base.replace(force_loop={"stiffness_n_m": 3.0 * base.force_loop.stiffness_n_m})}
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {ns: pool.submit(_run, ns, cfg, scenario, "dcc", tmp_path) for ns, cfg in configs.items()}
        results = {ns: f.result() for ns, f in futures.items()}
    inproc = {ns: run_inproc(cfg, scenario, "dcc") for ns, cfg in configs.items()}
    for ns in configs:
        assert_moves(inproc[ns].record, "dcc")
    for key in ("current_a", "body_accel_m_s2"):  # the two rides differ in the valves and in the body
        assert not np.array_equal(inproc["/truck1"].record.signals[key],
                                  inproc["/truck2"].record.signals[key]), f"the two trucks must differ in {key}"
    corners = base.vehicle.geometry.ids
    for ns, result in results.items():
        assert result.extra["namespace"] == ns and result.extra["domain_id"] == ros_domain_id
        assert result.extra["faults"] == [] and result.extra["completed"] is True
        assert result.extra["recording"]["complete"] is True, result.extra["recording"]["summary"]
        assert json.dumps(result.metrics, sort_keys=True) == json.dumps(inproc[ns].metrics, sort_keys=True)
        assert_same_record(result.record, inproc[ns].record, controller="dcc")  # every signal, bit for bit
        graph = result.extra["graph"]
        assert set(graph) == {topics.PLANT_NODE, topics.LOGGER_NODE, ORCHESTRATOR_NODE} | {
            topics.node_name_corner(c) for c in corners}
        shown = {t for node in graph.values() for kind in node.values() for t in kind}
        assert shown and all(t.startswith(ns + "/") for t in shown), sorted(t for t in shown if not t.startswith(ns))
        for corner in corners:  # each corner on its own truck's own topics only
            assert set(graph[topics.node_name_corner(corner)]["subscriptions"]) == {
                topics.resolve(topics.corner_pressure(corner), ns), topics.resolve(topics.corner_stroke(corner), ns)}
        # the logger follows its own truck's clock (/clock remapped), so it lists it among its subscriptions
        assert topics.resolve(topics.CLOCK, ns) in graph[topics.LOGGER_NODE]["subscriptions"]

        bag = tmp_path / ns.strip("/") / "bag"
        assert_same_telemetry(bag, inproc[ns].record, ns)  # the corners' own telemetry, from the bag
        code, out, err = _cli(capsys, "bag", "info", str(bag))
        assert code == 0, err
        # per topic: name, type (pkg/msg/Type), count, rate; the name is the token before the type
        listed = [tokens[tokens.index(ty) - 1] for tokens in (line.split() for line in out.splitlines())
                  for ty in tokens if "/msg/" in ty]
        assert listed and all(t.startswith(ns + "/") for t in listed), listed
        assert f'"namespace": "{ns}"' in out
        code, out, err = _cli(capsys, "report", str(bag))
        assert code == 0, err
        assert json.dumps(json.loads(out)["metrics"], sort_keys=True) == json.dumps(result.metrics, sort_keys=True)
        code, out, err = _cli(capsys, "replay", str(bag), "--verify-controller", "l2")
        assert code == 0, out + err
        assert f"{result.steps} bit-identical, 0 mismatched" in out


def test_a_bag_without_a_stored_namespace_is_read_where_its_topics_are(tmp_path):
    """A bag from another recorder (no vehicle_dcc namespace record) under /truck3: the readers find
    the plant's record there; one of the root namespace and one with the old /imu are found too."""
    from vehicle_dcc.recording import BagReader, BagWriter, bag_namespace, bag_topic

    for ns, imu in (("/truck3", topics.resolve(topics.IMU, "/truck3")), ("/", "/imu")):
        path = tmp_path / (ns.strip("/") or "root")
        with BagWriter(path) as w:
            w.add_topic(topics.resolve(topics.PLANT_STATE, ns), "std_msgs/msg/Float64MultiArray")
            w.add_topic(imu, "sensor_msgs/msg/Imu")
        reader = BagReader(path)
        assert bag_namespace(reader) == ns
        assert bag_topic(reader, topics.PLANT_STATE) == topics.resolve(topics.PLANT_STATE, ns)
        assert bag_topic(reader, topics.IMU) == imu
