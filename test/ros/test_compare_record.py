"""`compare --record DIR` over real ROS: one rosbag2 directory per controller that other readers open,
reports and bag info per run, the scenario stored by name and YAML, no run folder left behind,
QoS in metadata.yaml as the writers offer it; --duration, --run-dir and the progress line.

One short compare (0.4 s of convex10) is shared by the tests of this module: each controller's graph
still starts every node process, so the run costs most of a minute on a loaded machine. It is `make
demo`'s command (compare --engine ros --record --plots --json) on a shorter run.
"""
from __future__ import annotations

import json
import os
import pty
import subprocess
import sys
from dataclasses import replace

import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader as Rosbag2Reader
from rosbags.typesys import Stores, get_typestore

from vehicle_dcc.model.scenarios import load_scenario, scenario_from_mapping
from vehicle_dcc.ros.nodes.recording import project_writer_qos
from vehicle_dcc.sim.engine import CONTROLLERS

DURATION_S = 0.4


def cli(*argv: str, env: dict | None = None, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "vehicle_dcc.cli", *argv], capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    """The compare run, with a private TMPDIR so that only this run's temporary folders are seen there
    (other test sessions on the machine make their own /tmp/vehicle_dcc_run_*)."""
    base = tmp_path_factory.mktemp("compare_record")
    tmp = base / "tmp"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp))
    record = base / "bags"
    proc = cli("compare", "--engine", "ros", "--scenario", "convex10", "--duration", str(DURATION_S),
               "--record", str(record), "--plots", str(base / "plots"), "--json", str(base / "compare.json"), env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return base, record, tmp, proc, json.loads((base / "compare.json").read_text())


def test_one_rosbag2_directory_per_controller_that_rosbags_opens(compared):
    _, record, _, _, result = compared
    assert sorted(p.name for p in record.iterdir()) == sorted([*CONTROLLERS, "ideal.npz"])
    typestore = get_typestore(Stores.ROS2_JAZZY)
    for controller in CONTROLLERS:
        bag = record / controller
        assert (bag / "metadata.yaml").is_file()
        with Rosbag2Reader(bag) as plain:  # reads metadata.yaml, not the MCAP summary
            steps = result["results"][controller]["steps"]
            assert plain.topics["/plant/state"].msgcount == steps
            total = plain.message_count
        with AnyReader([bag], default_typestore=typestore) as reader:
            assert reader.message_count == total
            assert {c.topic for c in reader.connections} >= {"/imu/data", "/clock", "/plant/state"}


def test_the_demo_command_records_plots_and_compares_on_the_graph(compared):
    """`make demo`'s outputs: the three graph runs and the ideal impedance the DCC emulates (always in process),
    figures, the JSON and the printed table."""
    base, _, _, proc, result = compared
    assert set(result["results"]) == {*CONTROLLERS, "ideal"}, result.keys()
    assert result["results"]["ideal"]["engine"] == "inproc"
    assert all(result["results"][c]["engine"] == "ros" for c in CONTROLLERS)
    assert list((base / "plots").glob("*.png"))
    assert "body accel PTP [m/s^2]" in proc.stdout  # the printed table


def test_the_bag_stores_the_scenario_name_and_its_whole_yaml_not_a_path(compared):
    _, record, _, _, _ = compared
    custom = yaml.safe_load((record / "dcc" / "metadata.yaml").read_text())["rosbag2_bagfile_information"][
        "custom_data"]
    assert custom["scenario"] == "convex10" and custom["controller"] == "dcc"
    assert "vehicle_dcc_run_" not in json.dumps(custom)
    stored = scenario_from_mapping(yaml.safe_load(custom["scenario_yaml"]), default_name="?", where="bag")
    assert stored == replace(load_scenario("convex10"), duration_s=DURATION_S, source="bag")


def test_no_run_folder_is_left_behind(compared):
    _, _, tmp, _, result = compared
    assert not list(tmp.glob("vehicle_dcc_run_*"))
    assert all(result["results"][c]["run_dir"] is None for c in CONTROLLERS)


def test_metadata_qos_is_what_the_writers_offer(compared):
    _, record, _, _, _ = compared
    for controller in CONTROLLERS:
        info = yaml.safe_load((record / controller / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        for entry in info["topics_with_message_count"]:
            topic = entry["topic_metadata"]["name"]
            ours = project_writer_qos(topic)
            assert ours is not None, topic
            for offered in entry["topic_metadata"]["offered_qos_profiles"]:
                assert (offered["history"], offered["depth"]) == (ours.history.name.lower(), ours.depth), topic
                assert offered["reliability"] == ours.reliability.name.lower(), topic
                assert offered["durability"] == ours.durability.name.lower(), topic


def test_report_and_bag_info_take_the_directory_and_report_each_run(compared):
    base, record, _, _, result = compared
    plots = base / "figures"
    proc = cli("report", str(record), "--json", str(base / "report.json"), "--plots", str(plots), "--format", "pdf")
    assert proc.returncode == 0, proc.stderr
    runs = json.loads((base / "report.json").read_text())["runs"]
    assert [r["controller"] for r in runs] == list(CONTROLLERS)
    for r in runs:
        assert r["scenario"] == "convex10"
        assert r["metrics"] == result["results"][r["controller"]]["metrics"]
    assert sorted(p.name for p in plots.iterdir()) == sorted(
        f"convex10_{n}.pdf" for n in ("body_motion", "wheel_forces", "front_actuators", "pitch_accel"))
    proc = cli("bag", "info", str(record))
    assert proc.returncode == 0, proc.stderr
    blocks = proc.stdout.split("\nBag:")[1:]
    assert [b.split("\n")[0].strip() for b in blocks] == [str(record / c) for c in CONTROLLERS]
    for block, controller in zip(blocks, CONTROLLERS):
        assert f'"controller": "{controller}"' in block
        # the logger stamps in simulated time: the run starts at 0 and lasts the duration, less one step
        assert "Start:             0.000 s (simulated time)" in block
        duration = float(block.split("Duration:")[1].split()[0])
        assert duration == pytest.approx(DURATION_S - 0.004, abs=0.0021)
        imu = next(line for line in block.splitlines() if " /imu/data " in line).split()
        assert imu[-2] == str(result["results"][controller]["steps"]) and float(imu[-1]) == pytest.approx(250.0, rel=0.02)


def test_progress_counts_runs_and_ends_each_with_the_json_real_time_factor(compared):
    _, _, _, proc, result = compared
    lines = [line for line in proc.stderr.splitlines() if line.startswith("[")]
    finals = [line for line in lines if "of stepping" in line]
    assert [f.split("]")[0] + "]" for f in finals] == ["[1/4]", "[2/4]", "[3/4]", "[4/4]"]
    for final, name in zip(finals, [*CONTROLLERS, "ideal"]):
        assert f" {name} convex10:" in final
        assert final.endswith(f"{result['results'][name]['real_time_factor']:.2f}x real time"), final
    assert "\r" not in proc.stderr  # stderr is a pipe here: plain lines, no carriage returns


def test_progress_on_a_terminal_is_one_rewritten_line():
    """stderr on a real pseudo-terminal: each run's line is rewritten with \\r, one line per run in the end."""
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "vehicle_dcc.cli", "compare", "--scenario", "convex10",
                             "--duration", "0.2"], stdout=subprocess.DEVNULL, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    assert proc.wait(timeout=120) == 0
    text = b"".join(chunks).decode()
    assert text.count("\r") >= 8 and text.count("\x1b[K") >= 8
    finished = [seg for seg in text.split("\r") if "of stepping" in seg]
    assert [seg.split("]")[0] + "]" for seg in finished] == ["[1/4]", "[2/4]", "[3/4]", "[4/4]"]
    assert text.count("\n") == 4  # the pty turns each final \n into \r\n; nothing else ends a line


def test_run_dir_keeps_the_run_folder(tmp_path):
    run_dir = tmp_path / "run"
    proc = cli("simulate", "--engine", "ros", "--controller", "hps", "--scenario", "convex10", "--duration", "0.1",
               "--run-dir", str(run_dir), "--json", str(tmp_path / "r.json"))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (run_dir / "logs" / "plant_sim.log").is_file() and (run_dir / "scenario.yaml").is_file()
    assert json.loads((tmp_path / "r.json").read_text())["run_dir"] == str(run_dir)


@pytest.mark.parametrize("argv, needle", [
    (["simulate", "--controller", "dcc", "--scenario", "convex10", "--duration", "0"], "--duration 0: must be at least"),
    (["simulate", "--controller", "dcc", "--scenario", "convex10", "--duration", "-3"], "--duration -3: must be at least"),
    (["simulate", "--controller", "dcc", "--scenario", "convex10", "--duration", "inf"], "--duration inf: expected a finite"),
    (["compare", "--scenario", "convex10", "--duration", "5000"], "--duration 5000: at most 3600 s"),
    (["compare", "--scenario", "unpaved30", "--duration", "250"], "leaves scenario unpaved30's random road"),
    (["compare", "--scenario", "convex10", "--run-dir", "x"], "--run-dir 'x': only the ros engine"),
    (["simulate", "--engine", "ros", "--controller", "hps", "--scenario", "convex10", "--record", "/"],
     "--record '/' already exists"),
])
def test_bad_duration_and_run_dir_are_one_line_errors(argv, needle, capsys):
    """In this process (the command line's own main, as its console script calls it): a node-free check
    needs no interpreter start-up of its own; test_bad_input_properties runs the real process."""
    from vehicle_dcc.cli import main

    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    err = capsys.readouterr().err
    assert code == 2 and needle in err and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
