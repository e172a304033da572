"""The plant's answer table (ros/protocol/answers.py) as a plain object: answers are tuples, steps are numbers,
no DDS and no clock. Lockstep and real time keep the same table; real time also keeps each corner alive and its
newest finite current, and loses a corner after lost_after_steps sent steps without an answer."""
import math

import numpy as np
import pytest

from vehicle_dcc.ros.nodes.wire import ValveAnswer
from vehicle_dcc.ros.protocol.answers import (ACCEPTED, IGNORED, LATE, RECOVERED, REJOINED, AnswerTable, Rejoin,
                                              applied_command, command_from_valve, null_command)
from vehicle_dcc.ros.protocol.realtime_clock import lost_after_steps
from vehicle_dcc.ros.protocol.timing import OVER, RESEND, TIMED_OUT
from vehicle_dcc.signals import CornerCommand


def answer(step, current=0.1, faults=0):
    return ValveAnswer(step, current, False, False, faults)


def test_the_first_answer_to_the_step_in_progress_is_kept_and_repeats_or_others_are_ignored():
    table = AnswerTable(3, realtime=False, lost_after_steps=5)
    assert table.accept(1, answer(4, 0.2), in_progress=4) == ACCEPTED
    assert table.accept(1, answer(4, 0.9), in_progress=4) == IGNORED  # a repeat answered from cache
    assert table.accept(2, answer(3), in_progress=4) == IGNORED        # lockstep: a late one counts for nothing
    assert table.answers[1].current == 0.2 and table.pending() == [0, 2] and table.late_answers == 0
    table.next_step()
    assert table.pending() == [0, 1, 2]


def test_a_lost_corner_is_not_pending_and_its_next_answer_in_time_brings_it_back():
    table = AnswerTable(3, realtime=False, lost_after_steps=5)
    assert table.lose(2) and not table.lose(2)  # lost once, reported once
    assert table.pending() == [0, 1]
    assert table.accept(2, answer(6), in_progress=7) == IGNORED and table.lost[2]
    assert table.accept(2, answer(7), in_progress=7) == RECOVERED and not table.lost[2]


def test_real_time_counts_late_answers_and_keeps_the_newest_finite_current():
    table = AnswerTable(2, realtime=True, lost_after_steps=5)
    assert table.accept(0, answer(3, 0.3), in_progress=5) == LATE and table.late_answers == 1
    assert table.accept(0, answer(0, 0.7), in_progress=5) == IGNORED     # step 0 is the handshake: not late
    assert table.accept(0, answer(4, math.nan), in_progress=5) == LATE  # a NaN is no current to apply
    assert table.latest_current[0] == 0.7 and table.late_answers == 2
    currents, commands = table.realtime_commands(5)
    assert currents[0] == 0.7 and commands[0].current_a == 0.7 and not commands[0].fallback  # silent, not lost


def test_a_real_time_corner_is_lost_after_lost_after_steps_sent_steps_without_any_answer_late_or_not():
    table = AnswerTable(2, realtime=True, lost_after_steps=3)
    lost_at = []
    for k in range(1, 10):
        table.accept(1, answer(k, 0.1 * k), in_progress=k)
        if k == 2:
            table.accept(0, answer(1), in_progress=k)  # late, but alive: the count starts again
        if k >= 6:
            table.accept(0, answer(k, 0.5), in_progress=k)
        if table.lose_silent():
            lost_at.append(k)
        currents, commands = table.realtime_commands(k)
        if k == 5:
            assert currents[0] == 0.0 and commands[0].fallback and commands[0].current_a == 0.0
        table.next_step()
    # the late answer to step 1 came during step 2: step 1 counts as answered, 2, 3 and 4 not
    assert lost_at == [4]
    assert not table.lost[0]  # back with its answer to step 6


@pytest.mark.parametrize("timeout_s, period_s, steps", [(5.0, 0.004, 1250), (0.1, 0.02, 5), (0.01, 0.004, 3),
                                                         (1e-4, 0.004, 1)])
def test_lost_after_steps_is_the_timeout_in_whole_steps_rounded_up_and_at_least_one(timeout_s, period_s, steps):
    assert lost_after_steps(timeout_s, round(period_s * 1e9)) == steps


def test_the_plant_side_commands_carry_the_answer_and_nan_for_what_the_valve_link_does_not_carry():
    a = ValveAnswer(9, 0.25, True, False, 4)
    applied, full = applied_command(a), command_from_valve(a)
    assert applied._fields == tuple(f for f in CornerCommand.__dataclass_fields__)
    for cmd in (applied, full):
        assert (cmd.step, cmd.current_a, cmd.saturated, cmd.fallback, cmd.mode, cmd.faults) == (9, 0.25, True, False,
                                                                                                   -1, 4)
        assert math.isnan(cmd.actuator_force_n) and math.isnan(cmd.disturbance_estimate)
    null = null_command(3)
    assert (null.step, null.current_a, null.fallback, null.faults) == (3, 0.0, True, 0)


def test_a_restart_hold_takes_back_only_the_lost_corners_it_heard_and_named():
    table = AnswerTable(3, realtime=False, lost_after_steps=5)
    table.lose(0)
    table.lose(1)
    nameless = {1}
    rejoin = Rejoin(table, [0, 1], lambda i: i in nameless, timeout_s=2.0, keepalive_s=0.2)
    rejoin.start_wait(10.0)
    assert rejoin.poll(10.0) == RESEND  # the samples of the step before the hold go again at once
    assert rejoin.poll(10.1) == 0 and rejoin.poll(10.2) == RESEND
    assert table.accept(0, answer(4), in_progress=5) == REJOINED  # the re-sent samples of step 4
    assert table.accept(2, answer(4), in_progress=5) == IGNORED   # not restarted here
    assert table.accept(1, answer(4), in_progress=5) == REJOINED
    assert rejoin.pending() == [1]  # heard, but its writer is not named yet: held for foreign
    nameless.clear()
    assert rejoin.poll(10.3) == OVER
    assert table.end_rejoin() == [0, 1] and table.lost == [False, False, False] and not table.rejoining


def test_a_restart_hold_ends_at_its_bound_naming_the_corner_not_heard():
    table = AnswerTable(2, realtime=False, lost_after_steps=5)
    table.lose(1)
    rejoin = Rejoin(table, [1], lambda i: False, timeout_s=1.0, keepalive_s=0.2)
    rejoin.start_wait(0.0)
    assert rejoin.poll(1.0) & TIMED_OUT == 0
    assert rejoin.poll(1.01) == TIMED_OUT | OVER and rejoin.pending() == [1]
    assert table.end_rejoin() == [] and table.lost[1]


def test_real_time_commands_apply_no_current_to_a_lost_corner_and_the_answer_to_an_answered_one():
    table = AnswerTable(3, realtime=True, lost_after_steps=2)
    table.lose_silent()  # step 1: nobody answered
    table.next_step()
    table.accept(0, answer(2, 0.4), in_progress=2)
    table.accept(2, answer(1, 0.6), in_progress=2)  # late: alive again, its current is the newest
    assert table.lose_silent() == [1]
    currents, commands = table.realtime_commands(2)
    assert np.array_equal(currents, [0.4, 0.0, 0.6])
    assert [c.fallback for c in commands] == [False, True, False] and [c.step for c in commands] == [2, 2, 2]
