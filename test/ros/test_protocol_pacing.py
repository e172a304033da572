"""The plant's pacing to the logger, its intruder guard, its record of what was published and its phase marks
(ros/protocol/logger_pacing.py, intruders.py, accounting.py, run_summary.py) as plain objects: steps and
times are numbers handed to them, no DDS, no clock, no sleep."""
import math

from vehicle_dcc.recording.completeness import StepLog
from vehicle_dcc.ros.protocol.accounting import PublishedSteps
from vehicle_dcc.ros.protocol.intruders import IntruderGuard
from vehicle_dcc.ros.protocol.logger_pacing import LOGGER_WINDOW_STEPS, LoggerPacing
from vehicle_dcc.ros.protocol.run_summary import PhaseMarks
from vehicle_dcc.ros.protocol.timing import CHECK_GRAPH, OVER, RESEND, TIMED_OUT
from vehicle_dcc.signals import FAULT_FOREIGN_PUBLISHER, FAULT_REFERENCE_LOST

TOPICS = ["clock", "corner/l1/telemetry", "corner/l1/valve_current"]


def pacing(published_up_to: int, **kw):
    logs = [StepLog() for _ in TOPICS]
    for log in logs:
        for k in range(published_up_to + 1):
            log.add(k)
    options = {"attached": True, "lockstep": True, "timeout_s": 1.0, **kw}
    return LoggerPacing(TOPICS, logs, **options), logs


def test_before_step_k_every_topic_must_be_written_up_to_k_minus_1_minus_the_window_telemetry_one_less():
    k = 20
    need = k - 1 - LOGGER_WINDOW_STEPS
    p, _ = pacing(30)  # published far beyond the window: the window decides
    p.report([need, need, need], now=0.0, step=k)
    assert p.lagging(k, final=False) == []
    p.report([need - 1, need, need], now=0.0, step=k)
    assert p.lagging(k, final=False) == ["clock"]
    p, _ = pacing(need)  # published up to the window's edge: a telemetry may be one behind its answer
    p.report([need, need - 1, need], now=0.0, step=k)
    assert p.lagging(k, final=False) == []
    p.report([need, need - 2, need], now=0.0, step=k)
    assert p.lagging(k, final=False) == ["corner/l1/telemetry"]
    # at the end, everything each topic carried, the telemetry's last too
    p.report([need, need - 1, need], now=0.0, step=k)
    assert p.lagging(k, final=True) == ["corner/l1/telemetry"]


def test_a_wait_spins_first_then_checks_the_graph_once_resends_and_gives_up_without_progress():
    p, _ = pacing(20, timeout_s=1.0)
    p.report([0, 0, 0], now=10.0, step=20)
    assert p.must_wait(20, final=False)
    p.start_wait(10.0)
    assert p.poll(10.0) == 0                   # lagging was just seen: spin first
    assert p.poll(10.03) == 0
    assert p.poll(10.06) == CHECK_GRAPH        # once, after 0.05 s
    assert p.poll(10.2) == RESEND and p.poll(10.3) == 0 and p.poll(10.45) == RESEND
    assert p.poll(10.99) & TIMED_OUT == 0      # no progress since 10.0, when the wait began
    assert p.poll(11.0) == TIMED_OUT | OVER and p.lagging_now == TOPICS
    p.give_up()
    assert not p.must_wait(21, final=False)


def test_a_logger_that_makes_progress_is_waited_for_past_the_timeout_and_the_wait_ends_when_it_caught_up():
    p, _ = pacing(20, timeout_s=1.0)
    p.report([0, 0, 0], now=9.0, step=20)
    p.must_wait(20, final=False)
    p.start_wait(10.0)
    p.poll(10.0)
    p.report([5, 5, 5], now=10.8, step=20)  # progress: slow, not lost
    assert p.poll(11.2) & TIMED_OUT == 0
    assert p.poll(11.79) & TIMED_OUT == 0 and p.poll(11.8) & TIMED_OUT
    p.report([11, 11, 11], now=11.85, step=20)
    assert p.poll(11.9) == OVER and math.isclose(p.longest_wait_s, 1.9)
    p.report([11, 11, 11], now=20.0, step=20)  # the same report again: no progress
    assert p.heard == 11.85
    assert p.must_wait(21, final=False)
    p.start_wait(21.0)
    p.report([12, 12, 12], now=21.0, step=21)  # caught up before the wait looked: it still spins once first
    assert p.poll(21.0) == 0 and p.poll(21.01) == OVER


def test_at_the_end_a_wait_does_not_resend_and_a_bad_report_is_refused():
    p, _ = pacing(20)
    assert p.report([1, 2], now=0.0, step=3) is None and p.newest == [-1, -1, -1]
    p.report([20, 20, 0], now=0.0, step=21)
    assert p.must_wait(21, final=True)
    p.start_wait(0.0)
    p.poll(0.0)
    assert p.poll(0.5) == CHECK_GRAPH and p.poll(0.7) == 0


def test_a_logger_given_up_is_back_in_lockstep_at_its_next_report_waited_for_only_from_then_on():
    p, _ = pacing(20)
    p.give_up()
    assert p.report([3, 3, 3], now=0.0, step=15) is True and p.in_flow and p.floor == 15
    assert p.lagging(20, final=True) == ["clock", "corner/l1/telemetry", "corner/l1/valve_current"]
    p.report([14, 14, 14], now=0.0, step=16)
    assert p.lagging(20, final=False) == []  # what it missed before step 15 is not waited for
    rt, _ = pacing(20, lockstep=False)
    rt.give_up()
    assert rt.report([3, 3, 3], now=0.0, step=15) is False and not rt.in_flow  # real time never waits again
    absent, _ = pacing(20, attached=False)
    assert not absent.must_wait(20, final=True)


def test_an_intruder_holds_the_valve_at_null_at_once_and_is_reported_once_named_or_after_the_name_wait():
    foreign = {0: [], 1: []}
    guard = IntruderGuard([lambda: foreign[0], lambda: foreign[1]], name_wait_steps=3)
    answers = [None, None]
    foreign[1] = ["/_NODE_NAME_UNKNOWN_"]
    held = []
    for step in range(6):
        commands = guard.commands(step, answers)
        held.append(commands[1].faults == FAULT_FOREIGN_PUBLISHER and commands[1].current_a == 0.0)
        if step == 1:
            foreign[0] = ["/evil"]  # named at once
        # corner 0 named at once; corner 1 nameless: reported once it was held for more than name_wait_steps
        assert list(guard.take_reports()) == {2: [(0, ["/evil"])], 3: [(1, ["/_NODE_NAME_UNKNOWN_"])]}.get(
            step, []), step
    assert all(held) and list(guard.take_reports()) == []
    foreign[0] = []
    guard.commands(6, answers)
    foreign[0] = ["/evil"]
    guard.commands(7, answers)  # gone and back: a new intrusion, reported again
    assert guard.take_reports() == [(0, ["/evil"])]


def test_what_was_published_counts_each_answer_and_for_mpid_the_reference_it_applied():
    topics = ["corner/l1/stroke_reference", "corner/l1/telemetry", "corner/l1/valve_current", "clock"]
    out = PublishedSteps(topics, ["l1"], total_steps=10, references_latency=2)
    out.sent(["clock"], 0)
    out.sent(["clock"], 1)
    for step, faults in [(1, 0), (2, 0), (3, FAULT_REFERENCE_LOST), (4, 0), (9, 0)]:
        out.answered(0, step, faults)
    runs = out.runs(lambda t: "/" + t)
    assert runs["/clock"] == [[0, 1]] and runs["/corner/l1/valve_current"] == [[1, 4], [9, 9]]
    # step 2 applied the reference of step 0, 4 that of 2, 3's was lost; the last answer proves the last L
    assert runs["/corner/l1/stroke_reference"] == [[0, 0], [2, 2], [7, 9]]
    assert runs["/corner/l1/telemetry"] == runs["/corner/l1/valve_current"]
    dcc = PublishedSteps(topics, ["l1"], total_steps=10, references_latency=None)
    dcc.answered(0, 5, 0)
    assert "/corner/l1/stroke_reference" not in dcc.runs(lambda t: "/" + t)


def test_the_phases_split_start_up_from_the_steady_steps():
    marks = PhaseMarks()
    for name, wall, cpu, step in [("start", 0.0, 0.0, 0), ("graph", 1.0, 0.5, 0), ("step1", 3.0, 1.0, 1),
                                  ("end", 5.0, 2.0, 101), ("logger_done", 5.5, 2.1, 101)]:
        marks.mark(name, wall, cpu, step)
    phases = marks.phases()
    assert phases == {"graph_wait_s": 1.0, "first_step_s": 2.0, "steady_steps": 100, "steady_wall_s": 2.0,
                      "steady_cpu_per_step_s": 0.01, "final_logger_wait_s": 0.5, "cpu_s": 2.0}
