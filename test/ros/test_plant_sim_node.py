"""The plant_sim node in this test process: its lockstep and real-time loops against in-process corners.

The node is built on rclpy's default context (it takes its parameters from the context's arguments,
as ``plant_sim --ros-args -p ...`` gives them), and its loops run in this process's executor beside a
node of stand-in corners that answer each stroke sample with a valve current of their choosing. So
the steps, the fallback of a silent corner, the re-sent samples, the holds for process faults and the
logger's flow-control window are seen from the outside (what the corners were sent, what the plant
recorded), with no node process and no wall-clock thresholds: every wait in these runs ends on an
event or on the plant's own timeout parameter, and the assertions are on steps and values only.
"""
from __future__ import annotations

import json
from collections import defaultdict

import numpy as np
import pytest
import yaml

from vehicle_dcc import topics
from vehicle_dcc.ros.nodes.common import CLOCK_QOS, CONTROL_QOS, period_ns, sample_step
from vehicle_dcc.ros.nodes.recording import pack_written, step_topics

STEPS = 12  # 48 ms of a 4 ms loop


def _scenario(tmp_path, steps: int = STEPS) -> str:
    path = tmp_path / "still.yaml"
    path.write_text(yaml.safe_dump({"name": "still", "speed_m_s": 0.0, "duration_s": steps * 0.004,
                                    "road": {"components": []}}))
    return str(path)


class Plant:
    """A PlantSimNode on the default context, its executor, and stand-in corners on the same executor."""

    def __init__(self, tmp_path, **parameters) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from vehicle_dcc_msgs.msg import ChamberPressures, StrokeState, ValveCommand

        from vehicle_dcc.ros.nodes.plant_sim import PlantSimNode

        self.result = tmp_path / "run"
        params = {"scenario": _scenario(tmp_path), "controller": "dcc", "result_path": str(self.result),
                  **parameters}
        args = ["plant_sim", "--ros-args"]
        for name, value in params.items():
            args += ["-p", f"{name}:={value}"]
        rclpy.init(args=args)
        self.node = PlantSimNode()
        self.period_ns = period_ns(self.node.config)
        self.executor = SingleThreadedExecutor()
        self.corners = rclpy.create_node("stand_in_corners")
        self.seen: dict[str, list[int]] = defaultdict(list)  # corner -> step of every stroke sample it got
        self.policy = lambda corner, step, times_seen: 1e-5 * step  # the current to answer, None: silent
        self._valves = {}
        for corner in self.node.corners:
            self._valves[corner] = self.corners.create_publisher(ValveCommand, topics.corner_valve_current(corner),
                                                                 CONTROL_QOS)
            self.corners.create_subscription(StrokeState, topics.corner_stroke(corner),
                                             lambda msg, c=corner: self._on_stroke(c, msg), CONTROL_QOS)
            self.corners.create_subscription(ChamberPressures, topics.corner_pressure(corner), lambda _: None,
                                             CONTROL_QOS)  # the plant's graph wait counts a reader on each
        self.executor.add_node(self.corners)

    def _on_stroke(self, corner: str, msg) -> None:
        from vehicle_dcc_msgs.msg import ValveCommand

        step = int(msg.step)
        assert sample_step(msg.header.stamp, self.period_ns) == step  # each sample carries its own step's time
        self.seen[corner].append(step)
        current = self.policy(corner, step, self.seen[corner].count(step))
        if current is not None:
            answer = ValveCommand(step=step, current=current)
            answer.header = msg.header
            self._valves[corner].publish(answer)

    def run(self) -> tuple[dict, dict]:
        self.node.run(self.executor)
        summary = json.loads(self.result.with_suffix(".json").read_text())
        with np.load(self.result.with_suffix(".npz")) as npz:
            record = {k: npz[k] for k in npz.files}
        return summary, record

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.corners.destroy_node()
        self.node.destroy_node()
        rclpy.try_shutdown()


@pytest.fixture
def plant_factory(tmp_path):
    made = []

    def make(**parameters) -> Plant:
        made.append(Plant(tmp_path, **parameters))
        return made[-1]

    yield make
    for p in made:
        p.close()


def _faults(summary, kind):
    return [(f["where"], f["step"]) for f in summary["faults"] if f["kind"] == kind]


def test_lockstep_sends_every_step_once_and_applies_each_corners_answer_to_it(plant_factory):
    plant = plant_factory()
    summary, record = plant.run()
    assert summary["completed"] and summary["steps"] == STEPS and summary["faults"] == []
    for corner in plant.node.corners:
        # in step order, each step's sample (step 0 is re-sent until every corner answered, the start
        # handshake, and a step that waited is re-sent by the keep-alive: a copy may come twice)
        assert plant.seen[corner] == sorted(plant.seen[corner]), (corner, plant.seen[corner])
        assert set(plant.seen[corner]) == set(range(STEPS)), (corner, plant.seen[corner])
    expected = 1e-5 * np.arange(STEPS)[:, None] * np.ones(len(plant.node.corners))
    assert np.array_equal(record["current_a"], expected)
    assert not record["fallback"].any()


def test_a_silent_corner_is_held_at_null_from_its_timeout_and_is_back_when_it_answers_again(plant_factory):
    """r2 is silent for steps 4-6. At step 7 it answers at once and the others only the re-sent copy, so
    the plant (which no longer waits for r2) is still in step 7 when r2's answer comes."""
    plant = plant_factory(step_timeout_s=1.0)  # > the keep-alive (0.2 s) and its copies

    def policy(corner, step, times_seen):
        if corner == "r2":
            return None if 4 <= step <= 6 else 1e-5 * step
        return None if step == 7 and times_seen == 1 else 1e-5 * step

    plant.policy = policy
    summary, record = plant.run()
    assert summary["completed"] and summary["steps"] == STEPS
    assert _faults(summary, "timeout") == [("r2", 4)]  # waited for once, then no longer
    assert _faults(summary, "recovered") == [("r2", 7)]
    r2 = plant.node.corners.index("r2")
    assert record["fallback"][:, r2].tolist() == [4 <= k <= 6 for k in range(STEPS)]
    assert np.all(record["current_a"][4:7, r2] == 0.0) and record["current_a"][7, r2] == 1e-5 * 7
    others = np.delete(record["current_a"], r2, axis=1)
    assert np.array_equal(others, 1e-5 * np.arange(STEPS)[:, None] * np.ones(others.shape[1]))
    assert not np.delete(record["fallback"], r2, axis=1).any()


def test_a_waiting_plant_resends_the_samples_and_an_answer_to_the_repeat_counts(plant_factory):
    """l3 ignores the first copy of step 5's sample: only the plant's keep-alive re-send gets its answer."""
    plant = plant_factory()
    plant.policy = lambda corner, step, times_seen: None if corner == "l3" and step == 5 and times_seen == 1 \
        else 1e-5 * step
    summary, record = plant.run()
    assert summary["faults"] == [] and summary["steps"] == STEPS
    assert plant.seen["l3"].count(5) >= 2  # re-sent while it waited
    assert plant.seen["l1"].count(5) >= 2  # the whole step's samples go again, every corner's
    assert record["current_a"][5, plant.node.corners.index("l3")] == 1e-5 * 5 and not record["fallback"].any()


def test_a_hold_keeps_the_samples_of_its_step_back_until_the_orchestrator_says_the_fault_is_carried_out(
        plant_factory):
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Int64

    from vehicle_dcc.ros.nodes.holds import HOLD_QOS

    plant = plant_factory(hold_at_steps="[3, 8]", startup_timeout_s=20.0)
    orchestrator = plant.corners  # the same in-process node plays the orchestrator
    word = orchestrator.create_publisher(Int64, topics.FAULTS_CARRIED_OUT, HOLD_QOS)
    announced: list[tuple[int, int]] = []  # (announced step, newest step any corner had been sent then)

    def on_progress(msg) -> None:
        step = sample_step(msg.clock, plant.period_ns)
        newest = max((s for seen in plant.seen.values() for s in seen), default=-1)
        announced.append((step, newest))
        if step in (3, 8) and newest == step - 1:
            word.publish(Int64(data=step))

    orchestrator.create_subscription(Clock, topics.PLANT_PROGRESS, on_progress, CLOCK_QOS)
    summary, _ = plant.run()
    assert summary["completed"] and summary["faults"] == []
    assert [h["step"] for h in summary["lockstep"]["fault_holds"]] == [3, 8]
    # each hold was announced while the corners had step K - 1's samples and not yet K's
    assert (3, 2) in announced and (8, 7) in announced


def test_the_logger_window_holds_the_next_step_until_the_logger_has_written_up_to_eight_behind(plant_factory):
    """A logger alive but stuck at step 0: the plant sends up to step 0 + 1 + LOGGER_WINDOW_STEPS and then
    waits for it, until logger_timeout_s without progress takes it out of the flow control."""
    from std_msgs.msg import Int64MultiArray

    from vehicle_dcc.ros.nodes.plant_sim import LOGGER_WINDOW_STEPS

    plant = plant_factory(logger_attached=True, logger_timeout_s=0.3)
    node = plant.node
    node.wait_for_graph = lambda executor: None  # no recorder readers here: the flow control alone
    plant.corners.create_publisher(Int64MultiArray, topics.LOGGER_WRITTEN, CLOCK_QOS)  # the logger is there
    written = 0
    node._on_logger_report(pack_written([written] * len(step_topics(node.config.axles))))
    sent_when_given_up = []
    report = node._fault
    node._fault = lambda kind, where, detail: (
        sent_when_given_up.append({c: max(seen) for c, seen in plant.seen.items()}), report(kind, where, detail))
    summary, _ = plant.run()
    assert summary["completed"] and summary["steps"] == STEPS
    held_at = written + 2 + LOGGER_WINDOW_STEPS
    assert held_at < STEPS
    assert _faults(summary, "logger_timeout") == [("logger", held_at)] and len(summary["faults"]) == 1
    # when the plant gave the logger up, every corner had been sent step held_at - 1 and none step held_at
    assert sent_when_given_up == [{c: held_at - 1 for c in node.corners}]
    assert summary["lockstep"]["longest_logger_wait_s"] == 0.0  # the one wait ended by the timeout


def test_the_real_time_loop_applies_the_newest_answer_and_accounts_for_every_step(plant_factory):
    """The corners answer inside the plant's own send (straight into its valve callback): the in-process
    DDS round trip of these tests takes longer than a 4 ms period, and real time is about the clock, not
    the transport. The corners skip every answer to step 5, so that step is the previous current's."""
    from vehicle_dcc.ros.nodes.wire import ValveAnswer

    plant = plant_factory(timing="realtime")
    # Only the answers below: the stand-ins' own answers over DDS come a step or more late and would
    # overwrite the newest current with an older one (this test failed 1 run in 4 on a loaded machine).
    plant.policy = lambda corner, step, times_seen: None
    node = plant.node
    send = node._publish_step
    sent: list[int] = []

    def send_and_answer() -> None:
        send()
        sent.append(node.plant.step)
        if node.plant.step != 5:
            for i in range(len(node.corners)):
                node._on_valve(i, ValveAnswer(node.plant.step, 1e-5 * node.plant.step, False, False, 0))

    node._publish_step = send_and_answer
    summary, record = plant.run()
    rt = summary["realtime"]
    assert summary["completed"] and summary["steps"] == STEPS and summary["lockstep"] is None
    missed = set(rt["missed_steps"])
    assert 5 in missed and missed != set(range(1, STEPS)), missed  # all late would tell nothing
    assert rt["deadline_misses"] == len(missed) and rt["skipped_steps"] <= len(missed)
    assert sum(rt["misses_per_second"]) == len(missed)
    # a step not sent is one the clock had passed (skipped); every other one went out once
    assert len(set(range(STEPS)) - set(sent)) == rt["skipped_steps"] and sent == sorted(set(sent))
    assert rt["skipped_at_steps"] == sorted(set(range(STEPS)) - set(sent))   # which ones, as the tests replay them
    currents = record["current_a"]
    last = 0.0
    for k in range(STEPS):
        if k not in missed:  # answered in its period: that very answer is applied
            assert np.all(currents[k] == 1e-5 * k), (k, currents[k])
            last = 1e-5 * k
        else:  # otherwise the newest current the corners had sent by then
            assert np.all(currents[k] == last), (k, currents[k], last)
    assert len(rt["latency_s"]) == 4 and all(v >= 0.0 for v in rt["latency_s"].values())


def test_a_dropped_corner_gets_no_samples_from_its_time_on_and_is_held_at_null(plant_factory):
    plant = plant_factory(faults="['drop:l2@0.02']", step_timeout_s=1.0)  # 0.02 s: step 5
    summary, record = plant.run()
    assert max(plant.seen["l2"]) == 4 and all(max(plant.seen[c]) == STEPS - 1 for c in plant.node.corners if c != "l2")
    assert _faults(summary, "timeout") == [("l2", 5)]
    l2 = plant.node.corners.index("l2")
    assert record["fallback"][:, l2].tolist() == [k >= 5 for k in range(STEPS)]
    assert np.all(record["current_a"][5:, l2] == 0.0)


def test_a_real_time_corner_silent_for_step_timeout_s_is_held_at_null_until_it_answers_in_time_again(
        plant_factory, tmp_path):
    """l1 leaves one step unanswered (forgiven by its next answer), then lost_after + 2 in a row, then
    answers again. Until it has left lost_after_steps sent steps unanswered (step_timeout_s of simulated
    time) the plant applies its last current, without fallback; then its valve is at null with fallback,
    and no longer a deadline miss, until its answer to the step in progress comes. Only steps whose
    samples went out count: the plant stalls once in l1's silence (the clock then skips steps), and a
    loaded machine skips more. So l1's silence is counted in the steps it was sent (the n-th sample), and
    the assertions hold on the steps of the run however many the clock skipped. The corners answer inside
    the plant's send, as in the test above; a 20 ms period keeps most steps sent on a loaded machine."""
    import time

    from vehicle_dcc.ros.nodes.wire import ValveAnswer

    steps, period_s, lost_after = 80, 0.02, 5
    missed_once, silent = 2, range(4, 4 + lost_after + 2)  # in samples sent: the n-th step that went out
    scenario = tmp_path / "still_long.yaml"
    scenario.write_text(yaml.safe_dump({"name": "still", "speed_m_s": 0.0, "duration_s": steps * period_s,
                                        "road": {"components": []}}))
    plant = plant_factory(timing="realtime", step_timeout_s=lost_after * period_s, scenario=str(scenario),
                          **{"simulation.control_period_s": period_s})
    plant.policy = lambda corner, step, times_seen: None  # only the answers below (see the test above)
    node = plant.node
    assert node.lost_after_steps == lost_after
    l1 = node.corners.index("l1")
    send, advance = node._publish_step, node.plant.advance
    sent: list[int] = []
    applied: list[np.ndarray] = []  # what went into the truck, step by step

    def send_and_answer() -> None:
        send()
        n, k = len(sent), node.plant.step
        sent.append(k)
        for i in range(len(node.corners)):
            if not (i == l1 and (n == missed_once or n in silent)):
                node._on_valve(i, ValveAnswer(k, 1e-5 * (k + 1), False, False, 0))
        if n == silent.start + 1:
            time.sleep(2.5 * period_s)  # a stalled plant (the fault under test, not a wait for anything)

    node._publish_step = send_and_answer
    node.plant.advance = lambda currents: (applied.append(np.array(currents)), advance(currents))[1]
    summary, record = plant.run()
    rt = summary["realtime"]
    assert summary["completed"] and summary["steps"] == steps
    assert len(sent) > silent.stop, sent  # enough steps went out to see l1 lost and back
    assert sent[silent.start + 2] - sent[silent.start + 1] > 1  # the stall made the clock skip a step or more
    last, lost, back = sent[silent.start - 1], sent[silent.start + lost_after - 1], sent[silent.stop]
    assert _faults(summary, "timeout") == [("l1", lost)] and _faults(summary, "recovered") == [("l1", back)]
    assert len(summary["faults"]) == 2 and rt["lost_after_steps"] == lost_after
    assert record["fallback"][:, l1].tolist() == [lost <= k < back for k in range(steps)]
    assert np.all(record["current_a"][last:lost, l1] == 1e-5 * (last + 1))  # its last current, until lost
    assert np.all(record["current_a"][lost:back, l1] == 0.0) and record["current_a"][back, l1] == 1e-5 * (back + 1)
    assert np.array_equal(np.array(applied), record["current_a"])  # the record is what the truck got
    assert not np.delete(record["fallback"], l1, axis=1).any()
    # a miss: a step the clock skipped, or one without an answer the plant still counted on (l1's until lost)
    assert rt["missed_answer_steps"] == rt["skipped_steps"] + 1 + (lost_after - 1)
