"""The fault campaign on a short run, and "nothing lost": a SIGKILLed logger leaves a bag readable up
to its last finished chunk, its restart appends a new file instead of overwriting, and a plant crash
leaves every corner's last valve command at null (sensor watchdog), not at whatever it last was."""
import math
import os
import sys
import time
from dataclasses import replace

import pytest
from mcap.reader import breakup_chunk
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader

from vehicle_dcc import topics
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.recording import BagReader
from vehicle_dcc.reliability.campaign import CampaignSettings, campaign_table, run_campaign
from vehicle_dcc.ros.env import READY_LOG_MARK
from vehicle_dcc.ros.nodes.plant_sim import RECORD_BLOCK_STEPS
from vehicle_dcc.ros.orchestrate import run_ros
from vehicle_dcc.signals import FAULT_REFERENCE_LOST


def messages_in_finished_chunks(path) -> int:
    """Messages in every chunk of a (truncated) file that can be read whole, counted with mcap alone."""
    count = 0
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False, emit_chunks=True).records:
                if isinstance(record, Chunk):
                    count += sum(isinstance(r, Message) for r in breakup_chunk(record))
                elif isinstance(record, Message):
                    count += 1
        except Exception:  # noqa: BLE001 - the torn chunk at the end of a killed recording
            pass
    return count


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    config = load_config()
    scenario = replace(load_scenario("convex10"), duration_s=3.0)
    # The production lockstep timeout: neither case needs a short one, and a peer that was only slow
    # (CPU starvation on a loaded 2-core CI machine) must not count as a lost corner here.
    settings = CampaignSettings(scenario=scenario, fault_time_s=1.2, restart_after_s=0.5, step_timeout_s=5.0,
                                architectures=("dcc",), cases=("kill_logger", "kill_plant"))
    work = tmp_path_factory.mktemp("campaign")
    return config, run_campaign(config, settings, work, run_graph=run_ros), work


def case(campaign_result, name):
    return next(c for c in campaign_result["cases"] if c["case"] == name)


def test_killed_logger_leaves_its_finished_chunks_readable_and_the_restart_appends_a_file(campaign):
    config, result, work = campaign
    entry = case(result, "kill_logger")
    assert entry["finished"] is True
    recording = entry["recording"]
    first, second = recording["per_file"]
    assert (first["file"], second["file"]) == ("bag_0.mcap", "bag_1.mcap")  # appended, not overwritten
    assert first["recovered"] and not second["recovered"]
    truncated = work / "dcc_kill_logger" / "bag" / "bag_0.mcap.truncated"
    assert truncated.exists()
    # readable up to the last finished chunk: exactly the messages of the chunks mcap itself can read whole
    assert first["messages"] == messages_in_finished_chunks(truncated) > 0
    assert BagReader(work / "dcc_kill_logger" / "bag").message_count == recording["messages"]
    # the first file holds every step from 0 to where its last chunk ended, no holes; that is at most
    # a flush interval before the kill; the restarted logger picks up later steps only
    kill_step = math.ceil(next(e for e in entry["events"] if e["kind"] == "killed")["time_s"]
                          / config.simulation.control_period_s)
    lo, hi = first["plant_steps"]
    assert lo == 0 and hi < kill_step
    # (on an idle machine the short run may end before the restarted logger has subscribed: its file
    # then holds the run metadata and no step)
    assert second["plant_steps"] is None or second["plant_steps"][0] > hi
    # the orchestrator's check names what the bag lacks (the unfinished chunk of the killed logger)
    check = recording["check"]
    assert check["complete"] is False and check["missing"][topics.resolve(topics.PLANT_STATE)]["steps"][0] > hi
    # a dying recorder never touches control: the plant stops waiting for it (it is part of the lockstep's
    # flow control) and says so, no corner timed out or fell back, and the ride is the fault-free ride
    waited = entry["longest_answer_wait_s"]
    logger_events = [(e["kind"], e["where"]) for e in entry["events"] if e["where"] == "logger"]
    assert ("killed", "logger") in logger_events and ("restarted", "logger") in logger_events, logger_events
    # (never restart_unfinished: the restart lands in a lockstep hold that lasts until the new logger is up,
    # so the run cannot end while it is still starting; test_the_final_stop_waits_... checks the final wait)
    assert {k for k, _ in logger_events} <= {"killed", "restarted", "logger_timeout", "logger_lost", "recovered"}
    assert [e for e in entry["events"] if e["where"] != "logger"] == [], (entry["events"], waited)
    assert {c: v["fallback_steps"] for c, v in entry["corners"].items()} == dict.fromkeys(entry["corners"], 0), waited
    assert 0.0 < waited < result["step_timeout_s"]
    assert entry["metrics"] == case(result, "none")["metrics"]


def test_plant_crash_leaves_every_valve_commanded_to_null_by_the_sensor_watchdog(campaign):
    config, result, _ = campaign
    entry = case(result, "kill_plant")
    assert entry["finished"] is False and "error" in entry
    assert entry["safe_stop"] == {c: True for c in config.vehicle.geometry.ids}
    # the plant's own run record survives its death: every whole block it had flushed before the kill
    kill_step = round(next(e for e in entry["events"] if e["kind"] == "killed")["time_s"]
                      / config.simulation.control_period_s)
    flushed = (kill_step // RECORD_BLOCK_STEPS) * RECORD_BLOCK_STEPS
    assert flushed > 0
    # whole blocks only; the plant may be a little ahead of the /clock the orchestrator saw at the kill
    recovered = entry["recording"]["plant_record_steps"]
    assert recovered % RECORD_BLOCK_STEPS == 0
    assert flushed <= recovered < round(3.0 / config.simulation.control_period_s)
    assert all(c["watchdog_trips"] == 1 for c in entry["corners"].values())
    # every corner's watchdog fired after the kill (no wall-clock bound: a starved corner trips late, not wrong)
    assert entry["fallback_engaged"]["wall_s"] > 0.0


def test_campaign_table_puts_every_case_in_one_row(campaign):
    _, result, _ = campaign
    table = campaign_table(result)
    rows = [line for line in table.splitlines() if line.startswith("| ")][1:]
    assert [r.split("|")[1].strip() for r in rows] == ["none", "kill_logger", "kill_plant"]
    assert "6/6 valves at null" in table
    # in words, not abbreviations to look up: the killed plant's corners each tripped their watchdog once
    plant_row = next(r for r in rows if r.split("|")[1].strip() == "kill_plant")
    assert all(f"{c}: 1 watchdog trip" in plant_row for c in case(result, "kill_plant")["corners"]), plant_row
    assert not any(word in table.replace("|", " ").split() for word in ("fb", "rej")) and "wd1" not in table


def test_restarted_central_node_is_trusted_again_because_its_freshness_counts_on(tmp_path):
    """SecOC freshness across a sender restart: the new M-PID process must count above what the
    corners accepted from the killed one (time-based freshness), or every reference is a 'replay'."""
    import json

    import numpy as np

    from vehicle_dcc.ros.orchestrate import run_ros

    config = load_config()
    # the restart is simulated time (reliability.faults.restart_step): the new process is up, has answered
    # the IMU sample the holding plant re-sends, and every corner has taken its references of step R - 1,
    # before step R, however long its start-up takes. The production step timeout: nothing here waits for
    # it to run out (the corners give up on the dead node's references after reference_timeout_s, half of
    # it, and answer), so a corner that is only starved by load never counts as lost.
    result = run_ros(config, replace(load_scenario("convex10"), duration_s=3.0), "mpid", run_dir=tmp_path,
                     faults=["kill:mpid@1.0+0.2"])
    assert result.extra["completed"] is True
    kill_step = round(1.0 / config.simulation.control_period_s)
    restart_step = round(1.2 / config.simulation.control_period_s)
    process_events = [(f["kind"], f["step"]) for f in result.extra["faults"] if f["kind"] in ("killed", "restarted")]
    assert process_events == [("killed", kill_step), ("restarted", restart_step)]
    restarted = next(f for f in result.extra["faults"] if f["kind"] == "restarted")
    assert restarted["detail"].endswith(f"up before step {restart_step}"), restarted["detail"]
    assert [f for f in result.extra["faults"] if f["kind"] in ("timeout", "corner_lost")] == []
    for corner in config.vehicle.geometry.ids:
        stats = json.loads((tmp_path / f"corner_stats_{corner}.json").read_text())
        counts = stats["references"]
        assert counts["replayed"] == 0 and counts["forged"] == 0 and counts["stale"] == 0, (corner, counts)
        # what must never happen is a valid sender taken for a replayer: every reference the old node sent
        # before the kill (steps 0 .. K - 1) and every one the new node sent from R - 1 on was accepted
        assert counts["accepted"] == kill_step + result.steps - (restart_step - 1), (corner, counts)
        assert stats["foreign_publisher_detections"] == 0, (corner, stats)
    # every corner held null exactly while the central node was gone: from the step after the last one its
    # references of step K - 1 served (K - 1 + L) to the step before the new node's references of R - 1 apply
    # (R - 1 + L), and only for want of a reference; every other step is its law's
    latency = config.mpid.reference_latency_steps
    expected = np.zeros((result.steps, config.axles * 2), dtype=bool)
    expected[kill_step + latency:restart_step - 1 + latency] = True
    signals = result.record.signals
    assert np.array_equal(signals["fallback"], expected), [
        (c, np.flatnonzero(signals["fallback"][:, i])) for i, c in enumerate(config.vehicle.geometry.ids)]
    assert np.all(signals["faults"][expected] == FAULT_REFERENCE_LOST) and not np.any(signals["faults"][~expected])
    assert np.all(signals["current_a"][expected] == 0.0)


class _IdleWatcher:
    def __init__(self):
        self.sim_time_s = 2.5

    def spin(self, timeout_s):
        time.sleep(timeout_s)


def _restarted_process(tmp_path, body: str):
    from vehicle_dcc.ros.launch import NodeProcess

    node = NodeProcess("slow_node", "logger", "logger", [sys.executable, "-c", body], tmp_path / "slow.log")
    node.log_path.write_text(f"{READY_LOG_MARK} (the killed process's line: must not count)\n")
    node.restarts = 1
    node.start(dict(os.environ))
    return node


def test_the_final_stop_waits_for_a_restarted_node_to_come_up(tmp_path):
    from vehicle_dcc.ros.watch import let_restarted_nodes_come_up

    node = _restarted_process(tmp_path, f"import time; time.sleep(1.5); print({READY_LOG_MARK!r}, flush=True); "
                                        "time.sleep(60)")
    try:
        assert not node.ready  # the earlier process's ready line is before this start's offset
        events = []
        let_restarted_nodes_come_up(_IdleWatcher(), [node], events)
        assert node.ready and node.alive and events == []
    finally:
        node.process.kill()
        node.process.wait()


def test_a_restarted_node_that_never_comes_up_is_reported_not_waited_for(tmp_path, monkeypatch):
    from vehicle_dcc.ros import watch  # the orchestrator's graph watching (ros/watch.py)

    monkeypatch.setattr(watch, "GRAPH_TIMEOUT_S", 0.5)
    node = _restarted_process(tmp_path, "import time; time.sleep(60)")
    try:
        events = []
        watch.let_restarted_nodes_come_up(_IdleWatcher(), [node], events)
        assert [(e["kind"], e["where"]) for e in events] == [("restart_unfinished", "logger")]
    finally:
        node.process.kill()
        node.process.wait()


def test_a_restarted_central_node_waits_until_every_corner_shows_its_reference_from_a_named_writer(tmp_path):
    # The check wait_for_restarted makes in the hold after a central restart, on the corners' stats files
    # (corner_controller's totals): the race it closes (a corner seeing the new writer without a name) shows
    # in the full-graph test above only when it happens, so the rule itself is checked here on files.
    import json

    from vehicle_dcc.ros.watch import _reference_not_taken

    def stats(corner, newest, named):
        path = tmp_path / f"corner_stats_{corner}.json"
        path.write_text(json.dumps({"newest_reference_step": newest, "reference_writers_named": named}))
        return path

    ready = [stats("l1", 299, True), stats("r1", 305, True)]
    assert _reference_not_taken(ready, 299) is None
    assert _reference_not_taken(ready + [stats("l2", 298, True)], 299) == "l2"     # an older reference only
    assert _reference_not_taken(ready + [stats("r2", 299, False)], 299) == "r2"    # a writer it cannot name
    assert _reference_not_taken(ready + [stats("l3", None, True)], 299) == "l3"    # none accepted yet
    assert _reference_not_taken(ready + [tmp_path / "corner_stats_r3.json"], 299) == "r3"  # not written yet
