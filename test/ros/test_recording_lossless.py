"""Recording that cannot lose a message: the logger is part of the lockstep's flow control, and the
orchestrator compares what was published with what the bag holds. Checked under load (three busy
loops beside the run) and with a logger starved of CPU on purpose."""
import json
import os
import subprocess
import sys
from dataclasses import replace

import pytest
from graph_checks import assert_moves, assert_same_record, rough_road

from vehicle_dcc import topics
from vehicle_dcc.commands._runner import recording_gaps
from vehicle_dcc.commands.replay import verify_controller
from vehicle_dcc.params import load_config
from vehicle_dcc.recording import BagReader
from vehicle_dcc.ros.nodes.common import period_ns
from vehicle_dcc.ros.nodes.recording import step_topics
from vehicle_dcc.ros.orchestrate import run_ros
from vehicle_dcc.sim.engine import RunResult, run_inproc


@pytest.fixture(scope="module")
def config():
    return load_config()


@pytest.fixture
def busy_loops():
    """Three processes that each want a whole core, beside the run (this machine has two)."""
    loops = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(3)]
    yield loops
    for p in loops:
        p.kill()
        p.wait()


def recorded_steps(bag, config, wanted) -> dict[str, list[int]]:
    """Per topic, the step of every message in the bag, from the decoded messages (not the logger's
    byte reader that the flow control and the orchestrator's check use)."""
    step_ns = period_ns(config)
    steps: dict[str, list[int]] = {t: [] for t in wanted}
    for msg, decoded in BagReader(bag, topics=[t for t in wanted if t in BagReader(bag).topics]).decoded():
        if hasattr(decoded, "step"):  # our messages, /plant/state (PlantState) among them
            k = int(decoded.step)
        else:
            t = decoded.clock if msg.topic == topics.resolve(topics.CLOCK) else decoded.header.stamp
            k = (t.sec * 10**9 + t.nanosec) // step_ns
        steps[msg.topic].append(k)
    return steps


def per_step_topics(config, controller: str) -> list[str]:
    """The run's per-step topics under their fully qualified names (root namespace), as the bag holds them."""
    chosen = [topics.resolve(t) for t in step_topics(config.axles)
              if not t.endswith("/stroke_reference") or controller == "mpid"]
    if controller == "hps":  # nothing answers: no valve, telemetry or reference traffic
        chosen = [t for t in chosen if not t.endswith(("/valve_current", "/telemetry"))]
    return chosen


def expected_steps(config, topic: str, steps: int) -> list[int]:
    """Every step of the run, stroke references included: those of the last L steps are never applied
    (the CAN timing, control/mpid.py), but the corners' closing handshake makes sure they were sent."""
    return list(range(steps))


def nice_logger(kind, target):
    """The logger at the lowest CPU priority: beside three busy loops it falls far behind a free-running plant."""
    return ["nice", "-n", "19"] if kind == "logger" else []


RUN_S = 1.0  # rough_road: every wheel moves from step 0
STEPS = 250


@pytest.mark.parametrize("controller", ["hps", "dcc", "mpid"])
def test_under_load_every_per_step_topic_holds_exactly_one_message_per_step(config, controller, tmp_path,
                                                                             busy_loops):
    """Beside three busy loops; the DCC run's logger is also starved on purpose (nice 19): the plant waits
    for it (at most LOGGER_WINDOW_STEPS ahead), so that run is slower, and its bag is whole too."""
    scenario = rough_road(RUN_S)
    starved = controller == "dcc"
    result = run_ros(config, scenario, controller, record=tmp_path / "bag", run_dir=tmp_path / "run",
                     process_prefix=nice_logger if starved else None)
    assert result.extra["completed"] is True and result.steps == STEPS
    assert result.extra["faults"] == []
    if starved:
        assert result.extra["lockstep"]["longest_logger_wait_s"] > 0.0  # it did hold the plant back
    check = result.extra["recording"]
    assert check["complete"] is True, check["summary"]
    wanted = per_step_topics(config, controller)
    steps = recorded_steps(tmp_path / "bag", config, wanted)
    for topic in wanted:
        assert steps[topic] == expected_steps(config, topic, STEPS), (topic, len(steps[topic]))
    # the logger threw nothing away but lockstep re-sends, and wrote what it received
    stats = json.loads((tmp_path / "run" / "logger_stats.json").read_text())
    for topic in wanted:
        s = stats[topic]
        assert s["failed"] == 0 and s["received"] == s["written"] + s["repeats"], topic
        assert s["written"] == len(expected_steps(config, topic, STEPS)), topic
    # and recording never touches control: the ride is the in-process engine's, every signal bit for bit
    inproc = run_inproc(config, scenario, controller)
    assert_moves(inproc.record, controller)
    assert_same_record(result.record, inproc.record, controller=controller)
    if controller != "hps":  # and a fresh controller fed the bag's inputs (with the CAN timing) answers the same
        verified = verify_controller(tmp_path / "bag", "l1")
        assert verified.ok and verified.compared == verified.matches == STEPS, verified


def test_a_gap_in_the_bag_makes_the_command_fail_naming_topic_and_steps(capsys):
    """What `simulate` / `compare` return for a run whose check found a gap (the check is tested on
    real bags in test_bag.py and, for a killed logger, in test_fault_campaign.py)."""
    gap = {"complete": False, "summary": "/corner/l1/stroke lacks 1 step(s) [7]"}
    result = RunResult(controller="dcc", scenario="convex10", engine="ros", axles=3, control_period_s=0.004,
                       steps=10, wall_time_s=1.0, record=None, metrics={}, extra={"recording": gap, "record": "b"})
    assert recording_gaps([result]) == 1
    assert "the recording of dcc (b) is incomplete: /corner/l1/stroke lacks 1 step(s) [7]" in capsys.readouterr().err
    whole = replace(result, extra={"recording": {"complete": True, "summary": ""}})
    assert recording_gaps([whole]) == 0


_SLOW_TO_FINISH = """
import signal, sys, time
def finish(*_):
    time.sleep(float(sys.argv[1]))  # as a logger closing its bag on a loaded machine
    sys.exit(0)
signal.signal(signal.SIGTERM, finish)
print("up", flush=True)
while True:
    time.sleep(0.05)
"""


def _start_until_up(node) -> None:
    """Start ``node`` and wait until its SIGTERM handler is installed (it printed "up")."""
    import time

    node.start(dict(os.environ))
    deadline = time.monotonic() + 60
    while b"up" not in node.log_path.read_bytes():
        assert time.monotonic() < deadline, f"{node.name} did not start: {node.log_path.read_text()}"
        time.sleep(0.05)


def test_a_logger_slow_to_finish_its_bag_is_waited_for_and_a_killed_logger_is_named(tmp_path, monkeypatch):
    """The orchestrator stops the logger first and gives it LOGGER_STOP_GRACE_S: a logger that needs
    longer than the other nodes' STOP_GRACE_S to finish its bag is not SIGKILLed (which loses the bag's
    last chunk). A node that outlives its grace is killed; a killed logger is named in the run's events."""
    from vehicle_dcc.ros import launch  # the node processes and their stop (ros/launch.py)

    monkeypatch.setattr(launch, "STOP_GRACE_S", 0.3)
    monkeypatch.setattr(launch, "LOGGER_STOP_GRACE_S", 20.0)
    logger = launch.NodeProcess("imu_logger", "logger", "logger",
                                     [sys.executable, "-c", _SLOW_TO_FINISH, "1.0"], tmp_path / "logger.log")
    stuck = launch.NodeProcess("corner_controller_l1", "corner", "l1",
                                    [sys.executable, "-c", _SLOW_TO_FINISH, "30"], tmp_path / "corner.log")
    _start_until_up(logger)
    _start_until_up(stuck)
    events: list[dict] = []
    launch.stop_nodes([stuck, logger], events, end_time_s=2.5)
    assert logger.process.returncode == 0, "the logger was killed before it finished"
    assert stuck.process.returncode != 0
    assert events == []

    monkeypatch.setattr(launch, "LOGGER_STOP_GRACE_S", 0.3)
    stuck_logger = launch.NodeProcess("imu_logger", "logger", "logger",
                                           [sys.executable, "-c", _SLOW_TO_FINISH, "30"], tmp_path / "logger2.log")
    _start_until_up(stuck_logger)
    launch.stop_nodes([stuck_logger], events, end_time_s=2.5)
    assert [(e["kind"], e["where"], e["time_s"]) for e in events] == [("stop_killed", "logger", 2.5)]
    assert "imu_logger" in events[0]["detail"] and "0.3 s" in events[0]["detail"]
