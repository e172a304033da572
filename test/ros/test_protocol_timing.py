"""The timing modes of the plant's step routine (ros/protocol/lockstep.py, realtime_clock.py) as plain objects:
the wall time is a number each call is given, so every keep-alive, graph check, timeout and deadline is
checked at exact instants, with no DDS, no clock and no sleep."""
import math

import numpy as np
import pytest

from vehicle_dcc.ros.nodes.wire import ValveAnswer
from vehicle_dcc.ros.protocol.answers import AnswerTable
from vehicle_dcc.ros.protocol.intruders import IntruderGuard
from vehicle_dcc.ros.protocol.lockstep import Handshake, LockstepTiming
from vehicle_dcc.ros.protocol.realtime_clock import RealtimeClock
from vehicle_dcc.ros.protocol.timing import CHECK_GRAPH, LOSE, OVER, PUBLISH, RESEND, TIMED_OUT
from vehicle_dcc.signals import FAULT_FOREIGN_PUBLISHER

T0 = 100.0  # any monotonic time


def lockstep(corners=3, timeout_s=1.0, foreign=None):
    table = AnswerTable(corners, realtime=False, lost_after_steps=1)
    lookups = [lambda i=i: (foreign or {}).get(i, []) for i in range(corners)]
    return table, LockstepTiming(timeout_s, table, IntruderGuard(lookups))


def answer(step, current=0.1):
    return ValveAnswer(step, current, False, False, 0)


def test_a_lockstep_wait_resends_every_keepalive_from_the_last_resend_checks_the_graph_once_and_times_out():
    table, clock = lockstep(timeout_s=1.0)
    assert clock.begin(4, T0)
    clock.start_wait(T0)
    assert clock.poll(T0 + 0.01) == 0
    assert clock.poll(T0 + 0.06) == CHECK_GRAPH    # an answer is overdue: ask the graph, once
    assert clock.poll(T0 + 0.07) == 0
    assert clock.poll(T0 + 0.2) == RESEND          # the keep-alive
    assert clock.poll(T0 + 0.39) == 0
    assert clock.poll(T0 + 0.55) == RESEND         # a late pass: the next one is 0.2 s from this one
    assert clock.poll(T0 + 0.7) == 0 and clock.poll(T0 + 0.75) == RESEND
    assert math.isclose(clock.spin_s(T0 + 0.98), 0.02)  # never past the timeout
    assert clock.spin_s(T0 + 0.5) == 0.05
    assert clock.poll(T0 + 1.0) & (OVER | LOSE) == OVER | LOSE  # step_timeout_s: the pending are lost
    clock.end_wait(T0 + 1.0)
    assert clock.longest_wait_s == 1.0 and clock.longest_wait_step == 4


def test_a_lockstep_wait_is_over_once_every_corner_answered_or_is_lost_and_keeps_its_longest():
    table, clock = lockstep()
    clock.begin(2, T0)
    clock.start_wait(T0)
    table.accept(0, answer(2), in_progress=2)
    table.accept(1, answer(2), in_progress=2)
    assert clock.poll(T0 + 0.01) == 0
    table.lose(2)  # its controller left the graph
    assert clock.poll(T0 + 0.3) == OVER  # nothing is due once nobody is waited for, not even the keep-alive
    clock.end_wait(T0 + 0.3)
    clock.begin(3, T0 + 1)
    clock.start_wait(T0 + 1)
    table.next_step()
    for i in range(2):
        table.accept(i, answer(3), in_progress=3)
    assert clock.poll(T0 + 1.1) == OVER
    clock.end_wait(T0 + 1.1)
    assert math.isclose(clock.longest_wait_s, 0.3) and clock.longest_wait_step == 2


def test_lockstep_applies_each_answer_null_without_one_and_null_with_the_flag_while_an_intruder_is_there():
    table, clock = lockstep(foreign={1: ["/evil"]})
    table.accept(0, answer(5, 0.3), in_progress=5)
    table.accept(1, answer(5, 0.4), in_progress=5)
    commands, currents = clock.commands(5, True)
    assert np.array_equal(currents, [0.3, 0.0, 0.0])
    assert [c.faults for c in commands] == [0, FAULT_FOREIGN_PUBLISHER, 0]
    assert [c.fallback for c in commands] == [False, True, True] and clock.end(5) is False


def test_the_start_handshake_publishes_at_once_and_every_resend_period_until_answered_or_timed_out():
    table = AnswerTable(2, realtime=False, lost_after_steps=1)
    shake = Handshake(table, timeout_s=10.0, resend_s=0.1)
    shake.start_wait(T0)
    assert shake.poll(T0) == PUBLISH and shake.poll(T0 + 0.05) == 0 and shake.poll(T0 + 0.1) == PUBLISH
    assert shake.poll(T0 + 10.01) == PUBLISH | TIMED_OUT | OVER
    table.accept(0, answer(0), in_progress=0)
    table.accept(1, answer(0), in_progress=0)
    assert shake.poll(T0 + 10.02) == OVER


def realtime(corners=2, period_s=0.004):
    table = AnswerTable(corners, realtime=True, lost_after_steps=2)
    return table, RealtimeClock(period_s, table)


def test_the_real_time_clock_starts_at_step_1_and_skips_a_step_begun_after_its_deadline():
    table, clock = realtime(period_s=0.01)
    assert clock.begin(0, T0) and clock.deadline == math.inf  # the handshake has no deadline
    clock.started(T0 + 5.0)                  # step 1 begins when step 0 was answered
    assert clock.clock_start_s == T0 + 5.0
    assert clock.begin(1, T0 + 5.0) and math.isclose(clock.deadline, T0 + 5.01)
    assert math.isclose(clock.spin_s(T0 + 5.004), 0.006)
    assert clock.poll(T0 + 5.004) == 0 and clock.poll(T0 + 5.01) == OVER  # the deadline ends the wait
    assert clock.end(1) is False
    assert not clock.begin(2, T0 + 5.0201)  # its period (5.01 to 5.02) is over: not sent
    assert clock.late_steps == 1 and clock.skipped_at == [2]
    assert clock.end(2) is True and clock.deadline_misses == 1 and clock.missed_steps == [2]
    assert clock.begin(3, T0 + 5.021) and clock.end(3) is False  # back on the clock


def test_a_real_time_step_without_every_answer_is_a_miss_but_a_skipped_one_makes_no_corner_silent():
    table, clock = realtime()
    clock.started(T0)
    clock.begin(1, T0)
    table.accept(0, answer(1, 0.2), in_progress=1)
    assert clock.poll(T0 + 0.001) == 0  # corner 1 still pending
    commands, currents = clock.commands(1, True)
    assert clock.newly_lost == [] and clock.end(1) is True and clock.missed_answer_steps == 1
    table.next_step()
    clock.begin(2, T0 + 1.0)  # late: skipped, nothing sent, so nothing to answer
    clock.commands(2, False)
    assert clock.newly_lost == [] and table.silent_steps[1] == 1
    table.next_step()
    assert clock.begin(3, T0 + 0.0119)  # its deadline: 0.012 s after step 1 began
    clock.commands(3, True)
    assert clock.newly_lost == [1]  # two sent steps without an answer
    table.accept(0, answer(3), in_progress=3)
    assert clock.poll(T0 + 0.012) == OVER  # the lost corner is not waited for


def test_the_real_time_summary_bins_the_misses_per_second_and_times_the_answers_from_the_samples():
    table, clock = realtime(corners=2, period_s=0.004)
    clock.started(T0)
    clock.published_at = T0 + 0.001
    clock.sample_sent = [T0 + 0.0005, T0 + 0.001]
    clock.answered(0, T0 + 0.002)
    clock.answered(1, T0 + 0.003)
    for k in (5, 260, 261):  # two of them in the second second of simulated time
        clock.begin(k, T0 + 1e3)
        clock.end(k)
    rt = clock.summary(steps=500, period_ns=4_000_000, lost_after=2, late_answers=7)
    assert rt["misses_per_second"] == [1, 2] and rt["deadline_misses"] == 3 and rt["skipped_at_steps"] == [5, 260, 261]
    assert math.isclose(rt["latency_s"]["p100"], 0.002) and math.isclose(rt["latency_s"]["p50"], 0.0015)
    assert math.isclose(rt["latency_from_own_sample_s"]["p100"], 0.002)
    assert math.isclose(rt["latency_from_own_sample_s"]["p50"], 0.00175)
    assert rt["late_answers"] == 7 and rt["lost_after_steps"] == 2
    with pytest.warns(RuntimeWarning):  # no answer timed: NaN percentiles, as numpy says
        empty = RealtimeClock(0.004, table).summary(steps=0, period_ns=4_000_000, lost_after=2, late_answers=0)
    assert math.isnan(empty["latency_s"]["p50"]) and empty["misses_per_second"] == []
