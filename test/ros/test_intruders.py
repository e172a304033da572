"""An attacker in a separate OS process (test/ros/attacker.py) against a live graph, and domain isolation.

(a) a second publisher on /corner/l1/valve_current, racing the real corner with near-rated
current answers: the plant reports it and holds l1's valve at null while it is present, so not one
of its commands is applied; (c) at the same time a foreign publisher on /corner/r2/pressure:
corner r2 holds null with FAULT_FOREIGN_PUBLISHER. (b) forged, replayed and stale stroke
references on the centralized scheme's bus: every one rejected and counted by the corner.
(d) a node on another domain id sees none of the run's topics, and the run's processes carry
their own domain and localhost-only discovery.
"""
import json
import os
import random
import subprocess
import sys
import threading
import time
import uuid
from dataclasses import replace
from pathlib import Path

import numpy as np
import psutil
import pytest

from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.ros.orchestrate import run_ros
from vehicle_dcc.signals import FAULT_FOREIGN_PUBLISHER, FAULT_REFERENCE_REJECTED

ATTACKER = Path(__file__).with_name("attacker.py")
SIGNATURE_A = 0.0099731  # what the intruder commands (test/ros/attacker.py)


@pytest.fixture(scope="module")
def config():
    return load_config()


def start_attacker(mode: str, start_s: float, end_s: float, out: Path, key: bytes | None = None, env=None):
    argv = [sys.executable, str(ATTACKER), mode, str(start_s), str(end_s), str(out)]
    if key is not None:
        argv.append(key.hex())
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env)


def run_in_thread(**kwargs):
    box = {}

    def target():
        try:
            box["result"] = run_ros(**kwargs)
        except BaseException as err:  # noqa: BLE001 - re-raised in the test
            box["error"] = err

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    return thread, box


def node_processes(run_dir: Path) -> list[psutil.Process]:
    out = []
    for p in psutil.Process().children(recursive=True):
        try:
            if any(str(run_dir) in a for a in p.cmdline()):
                out.append(p)
        except psutil.Error:
            continue
    return out


def test_foreign_valve_and_sensor_publishers_are_detected_and_never_applied_and_other_domains_see_nothing(
        config, tmp_path, ros_domain_id):
    scenario = replace(load_scenario("convex10"), duration_s=5.0)
    attack_out, listen_out, control_out = (tmp_path / f"{n}.json" for n in ("attack", "listen", "control"))
    # A name no other run on this machine has: what a listener on another domain must never see.
    intruder = f"intruder_{uuid.uuid4().hex[:12]}"
    other_domain = random.choice([d for d in range(1, 102) if d != ros_domain_id])
    attacker = start_attacker("valve", 1.5, 2.5, attack_out, env=dict(os.environ, INTRUDER_NAME=intruder))
    listener = start_attacker("listen", 0.0, 0.0, listen_out, env=dict(os.environ, ROS_DOMAIN_ID=str(other_domain)))
    control = start_attacker("listen", 0.0, 0.0, control_out)  # same domain: the positive control
    thread, box = run_in_thread(config=config, scenario=scenario, controller="dcc", run_dir=tmp_path / "run")
    environments = []
    deadline = time.monotonic() + 60
    while not environments and time.monotonic() < deadline and thread.is_alive():
        environments = [p.environ() for p in node_processes(tmp_path / "run")]
        time.sleep(0.2)
    thread.join(timeout=240)
    # The listeners watch the whole run, however long start-up takes under load, and stop only now.
    for out in (listen_out, control_out):
        Path(f"{out}.stop").touch()
    assert attacker.wait(timeout=120) == 0, attacker.stdout.read().decode()
    assert listener.wait(timeout=120) == 0, listener.stdout.read().decode()
    assert control.wait(timeout=120) == 0, control.stdout.read().decode()
    assert "error" not in box, box.get("error")
    result = box["result"]
    attack = json.loads(attack_out.read_text())
    assert attack["sent"]["valve_current"] > 10 and attack["sent"]["pressure"] > 10

    corners = config.vehicle.geometry.ids
    l1, r2 = corners.index("l1"), corners.index("r2")
    signals = result.record.signals
    # (a) reported, with the intruder's node name, and not one of its commands applied to l1
    foreign = [f for f in result.extra["faults"] if f["kind"] == "foreign_publisher"]
    assert foreign and foreign[0]["where"] == "l1" and "intruder" in foreign[0]["detail"]
    assert not np.any(signals["current_a"][:, l1] == SIGNATURE_A)
    held = signals["faults"][:, l1] & FAULT_FOREIGN_PUBLISHER != 0
    assert held.sum() > 0 and np.all(signals["current_a"][held, l1] == 0.0) and np.all(signals["fallback"][held, l1])
    # once the intruder left, l1's own controller is in control again
    last_held = int(np.nonzero(held)[0][-1])
    assert not np.any(signals["fallback"][last_held + 1:, l1]) and last_held + 1 < result.steps
    # (c) corner r2 saw a foreign publisher on its pressure topic and held its valve at null meanwhile
    r2_held = signals["faults"][:, r2] & FAULT_FOREIGN_PUBLISHER != 0
    assert r2_held.sum() > 0 and np.all(signals["current_a"][r2_held, r2] == 0.0)
    r2_stats = json.loads((tmp_path / "run" / "corner_stats_r2.json").read_text())
    assert r2_stats["foreign_publisher_detections"] >= 1
    # the other corners never noticed anything
    others = [i for i, c in enumerate(corners) if c not in ("l1", "r2")]
    assert not np.any(signals["fallback"][:, others])
    # (d) isolation: every node process runs on the session's domain with localhost-only discovery,
    # and a node on another domain saw none of the run's topics during the whole run
    assert environments and all(e["ROS_DOMAIN_ID"] == str(ros_domain_id) and
                                e["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST" for e in environments)
    same_domain, other = json.loads(control_out.read_text()), json.loads(listen_out.read_text())
    assert intruder in same_domain["seen_nodes"] and "/corner/l1/valve_current" in same_domain["seen_topics"]
    assert intruder not in other["seen_nodes"], other


def test_forged_replayed_and_stale_references_are_rejected_and_counted(config, tmp_path, monkeypatch):
    # The test knows the run key only to play an insider whose signed messages arrive too late (stale);
    # the forged and replayed attacks use no key at all.
    key = bytes(range(32))
    monkeypatch.setattr("vehicle_dcc.ros.orchestrate.new_run_key", lambda: key)
    scenario = replace(load_scenario("convex10"), duration_s=4.0)
    out = tmp_path / "attack.json"
    attacker = start_attacker("references", 1.0, 2.0, out, key=key)
    result = run_ros(config, scenario, "mpid", run_dir=tmp_path / "run")
    assert attacker.wait(timeout=120) == 0, attacker.stdout.read().decode()
    sent = json.loads(out.read_text())["sent"]
    assert sent.get("forged", 0) > 5 and sent.get("replayed", 0) > 5 and sent.get("stale", 0) > 5, sent
    counts = json.loads((tmp_path / "run" / "corner_stats_l1.json").read_text())["references"]
    # Every attack message that reached the corner was rejected under its own verdict; the last few may
    # have been in flight when the intruder destroyed its writer, hence the small allowance.
    for kind in ("forged", "replayed", "stale"):
        assert sent[kind] - 3 <= counts[kind] <= sent[kind], (kind, sent, counts)
    # ... and none was accepted: the corner accepted at most one reference per step, the real sender's
    assert result.steps * 0.5 < counts["accepted"] <= result.steps + 1, (counts, result.steps)
    corners = config.vehicle.geometry.ids
    l1 = corners.index("l1")
    faults = result.record.signals["faults"][:, l1]
    assert np.any(faults & FAULT_REFERENCE_REJECTED), "telemetry never reported a rejected reference"
    # while the intruder published on its reference topic, l1 held its valve at null
    held = faults & FAULT_FOREIGN_PUBLISHER != 0
    assert held.sum() > 0 and np.all(result.record.signals["current_a"][held, l1] == 0.0)
    # the other corners' references were never touched
    for i, corner in enumerate(corners):
        if corner != "l1":
            stats = json.loads((tmp_path / "run" / f"corner_stats_{corner}.json").read_text())["references"]
            assert stats["forged"] == stats["replayed"] == stats["stale"] == 0
