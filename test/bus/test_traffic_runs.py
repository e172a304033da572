"""bus-traffic's pieces without a graph: the scenario it writes for its runs, the worker's spec file and
environment, where each node runs, and the command calling the runner and writing its results.

The run on the ROS graph itself is test_traffic.py's (one namespace per ECU)."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from vehicle_dcc import topics
from vehicle_dcc.bus import netns
from vehicle_dcc.cli import main
from vehicle_dcc.corners import corner_ids
from vehicle_dcc.errors import ConfigError, GraphError
from vehicle_dcc.model.scenarios import Scenario, load_scenario, scenario_dir, source_path, with_duration
from vehicle_dcc.ros import traffic_runs
from vehicle_dcc.ros.traffic_runs import RunSpec


def test_source_path_is_the_file_a_scenario_was_loaded_from_and_none_for_a_built_one():
    loaded = load_scenario("convex10")
    assert source_path(loaded) == scenario_dir() / "convex10.yaml"
    assert source_path(Scenario(name="x", description="", speed_m_s=1.0, duration_s=1.0,
                                road=loaded.road)) is None


def test_the_runs_scenario_file_is_the_edited_scenario_named_after_its_source_file(tmp_path):
    edited = with_duration(load_scenario("unpaved30"), 0.8, 0.004)
    path = traffic_runs.scenario_file(edited, tmp_path)
    assert path == tmp_path / "unpaved30_0.8s.yaml"
    back = load_scenario(path)
    assert back.duration_s == 0.8
    assert back.name == "unpaved30" and back.speed_m_s == edited.speed_m_s and back.road == edited.road
    # a user's file whose name: differs from its stem is named after the file, as the JSON has always said
    own = tmp_path / "mine.yaml"
    own.write_text("name: other\nspeed_km_h: 10\nduration_s: 5\n")
    assert traffic_runs.scenario_file(with_duration(load_scenario(own), 2.0, 0.004), tmp_path).name == "mine_2s.yaml"


def test_a_duration_the_runs_cannot_have_is_one_error_naming_it():
    unpaved = load_scenario("unpaved30")
    with pytest.raises(ConfigError, match=r"--duration 0\.001: must be at least one control period"):
        with_duration(unpaved, 0.001, 0.004)
    with pytest.raises(ConfigError, match=r"--duration 250: .*leaves scenario unpaved30's random road"):
        with_duration(unpaved, 250.0, 0.004)


def test_the_worker_spec_survives_its_file_and_a_bad_one_is_named(tmp_path):
    spec = RunSpec(axles=3, architecture="centralized", scenario="s.yaml", timing="lockstep", run_dir="r",
                   wire=True, warmup_s=0.4, output="o.json", namespaces={"plant": "ns-1", "l1": "ns-2"})
    assert RunSpec.read(str(spec.write(tmp_path / "spec.json"))) == spec
    (tmp_path / "partial.json").write_text(json.dumps({"axles": 2}))
    for bad in ("nan", str(tmp_path / "partial.json")):
        with pytest.raises(ConfigError, match=f"--worker '{bad}': not a worker spec file"):
            RunSpec.read(bad)


def test_a_bad_worker_spec_is_one_error_line_from_the_worker_and_from_the_command(capsys):
    assert traffic_runs.main(["--worker", "nan"]) == 2
    assert main(["bus-traffic", "--worker", "nan"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2, lines
    assert lines[0].startswith("python -m vehicle_dcc.ros.traffic_runs: error: --worker 'nan'")
    assert lines[1].startswith("vehicle-dcc bus-traffic: error: --worker 'nan'")


def test_the_worker_gets_the_wire_settings_in_its_own_environment_and_this_one_is_left_alone():
    before = dict(os.environ)
    env = traffic_runs.worker_environment({"PATH": "/bin", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    assert dict(os.environ) == before
    assert env == {"PATH": "/bin", **netns.wire_environment({})}
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
    assert traffic_runs.worker_environment()["PATH"] == os.environ["PATH"]


def test_a_wire_run_outside_the_wire_environment_is_refused_before_anything_starts(tmp_path, monkeypatch):
    for key in netns.wire_environment({}):
        monkeypatch.delenv(key, raising=False)
    scenario = traffic_runs.scenario_file(with_duration(load_scenario("unpaved30"), 0.8, 0.004), tmp_path)
    spec = RunSpec(axles=2, architecture="dcc", scenario=str(scenario), timing="lockstep", run_dir=str(tmp_path / "r"),
                   wire=True, warmup_s=0.4, output=str(tmp_path / "o.json"))
    with pytest.raises(GraphError, match="wire environment"):
        traffic_runs.measure_graph(spec)
    assert not (tmp_path / "r" / "traffic_meter.log").exists()


def test_each_node_runs_in_its_ecus_namespace():
    assert traffic_runs.hosts_for(2, True) == ["plant", "central", "monitor", "l1", "r1", "l2", "r2"]
    assert traffic_runs.hosts_for(4, False) == ["host"]
    assert traffic_runs.host_of("corner", "r2") == "r2"
    assert traffic_runs.host_of("mpid", "mpid") == "central"
    assert traffic_runs.host_of("logger", "logger") == "central"
    assert traffic_runs.host_of("plant", "plant") == "plant"


def _measured(axles: int) -> dict:
    """What measure_run returns for a run whose meter counted 100 messages of each per-step topic in 0.4 s."""
    corner_topics = [t for c in corner_ids(axles)
                     for t in (topics.corner_stroke_reference(c), topics.corner_telemetry(c))]
    counts = {topics.resolve(t): {"messages": 100, "payload_bytes": 6400, "first_stamp_s": 0.4}
              for t in (*corner_topics, topics.IMU)}
    return {"graph": {"topics": counts, "window_s": 0.4, "steps": 200, "sim_time_s": 0.8, "wall_time_s": 2.0,
                      "completed": True, "ride": {}}, "wire": None}


def test_the_command_runs_each_pair_on_the_edited_scenario_and_writes_its_results(tmp_path, monkeypatch, capsys):
    from vehicle_dcc.commands import bus_traffic

    calls = []

    def measure_run(axles, architecture, scenario_path, **kwargs):
        calls.append((axles, architecture, load_scenario(scenario_path).duration_s, kwargs))
        return _measured(axles)

    monkeypatch.setattr(bus_traffic, "measure_run", measure_run)
    out = tmp_path / "out.json"
    assert main(["bus-traffic", "--no-wire", "--axles", "2", "--duration", "0.8", "--warmup", "0.4",
                 "--run-dir", str(tmp_path / "runs"), "--json", str(out), "--plots", str(tmp_path / "fig"),
                 "--format", "svg"]) == 0
    assert [c[:3] for c in calls] == [(2, "dcc", 0.8), (2, "centralized", 0.8)]
    assert calls[1][3] == {"timing": "lockstep", "wire": False, "netns_mode": False,
                           "run_dir": tmp_path / "runs" / "2axle_centralized", "warmup_s": 0.4}
    result = json.loads(out.read_text())
    assert result["scenario"] == str(tmp_path / "runs" / "unpaved30_0.8s.yaml")
    assert [(r["axles"], r["architecture"], r["bus_msgs_per_s"]) for r in result["runs"]] == [
        (2, "dcc", 2250.0), (2, "centralized", 2250.0)]
    assert result["wire_mode"] is None and result["runs"][0]["wire_bytes_per_s"] is None
    stdout = capsys.readouterr().out
    assert stdout.splitlines()[0].split()[:3] == ["axles", "arch", "bus"]
    assert f"plot: {tmp_path / 'fig' / 'bus_traffic.svg'}" in stdout
    assert (tmp_path / "fig" / "bus_traffic.svg").is_file()


@pytest.mark.parametrize("argv, named", [
    (["--axles", "7"], "--axles 7"),
    (["--scenario", "no_such_road"], "'no_such_road'"),
    (["--duration", "0.001", "--warmup", "0"], "--duration 0.001"),
    (["--warmup", "3"], "--warmup 3.0"),
    (["--can-load-limit-pct", "0"], "--can-load-limit-pct 0.0"),
])
def test_a_bad_value_is_one_error_line_naming_it_before_any_run(argv, named, tmp_path, monkeypatch, capsys):
    from vehicle_dcc.commands import bus_traffic

    monkeypatch.setattr(bus_traffic, "measure_run", lambda *a, **k: pytest.fail("a run started"))
    code = main(["bus-traffic", "--no-wire", "--run-dir", str(tmp_path / "runs"), *argv])
    assert code == 2
    err = capsys.readouterr().err
    assert named in err.strip().splitlines()[-1], err
    assert "Traceback" not in err
