"""A corner's sensor intake and watchdog (ros/protocol/corner_intake.py) as a plain object: samples and times
are numbers handed to it, no DDS, no clock, no sleep."""
from vehicle_dcc.ros.protocol.corner_intake import CornerIntake

PERIOD_NS = 4_000_000


def stamp(step: int) -> tuple[int, int]:
    ns = step * PERIOD_NS
    return ns // 1_000_000_000, ns % 1_000_000_000


def test_a_step_is_ready_once_both_samples_are_in_whichever_came_last():
    intake = CornerIntake(PERIOD_NS, 0.5)
    intake.stroke(3, *stamp(3), 0.01, 0.2, now=1.0)
    assert intake.inputs(3) is None
    intake.pressure(3, *stamp(3), 6e6, 2e6, now=1.1)
    assert intake.inputs(3) == (3, *stamp(3), 6e6, 2e6, 0.01, 0.2)
    assert (intake.newest_pressure_step, intake.newest_stroke_step, intake.newest_sensor_step) == (3, 3, 3)


def test_the_law_sees_the_earlier_stamp_of_the_two_so_a_frozen_sensor_stops_advancing():
    intake = CornerIntake(PERIOD_NS, 0.5)
    intake.pressure(9, *stamp(9), 6e6, 2e6, now=0.0)
    intake.stroke(9, *stamp(7), 0.0, 0.0, now=0.0)  # the stroke sensor froze at step 7
    assert intake.inputs(9)[0] == 7
    intake.stroke(10, *stamp(10), 0.0, 0.0, now=0.0)
    intake.pressure(10, *stamp(6), 6e6, 2e6, now=0.0)
    assert intake.inputs(10)[0] == 6  # and the pressure one at 6: the earlier of the two


def test_answering_a_step_drops_it_and_older_ones_but_keeps_later_ones():
    intake = CornerIntake(PERIOD_NS, 0.5)
    for k in (1, 2, 3, 4):
        intake.pressure(k, *stamp(k), 1.0, 1.0, now=0.0)
    intake.stroke(2, *stamp(2), 0.0, 0.0, now=0.0)
    intake.stroke(3, *stamp(3), 0.0, 0.0, now=0.0)
    intake.answered(3)
    assert set(intake.pressures) == {4} and intake.strokes == {}
    assert intake.newest_pressure_step == 4 and intake.newest_stroke_step == 3


def test_an_older_sample_does_not_move_the_newest_steps_back():
    intake = CornerIntake(PERIOD_NS, 0.5)
    intake.pressure(5, *stamp(5), 1.0, 1.0, now=0.0)
    intake.pressure(4, *stamp(4), 1.0, 1.0, now=0.0)
    intake.stroke(2, *stamp(2), 0.0, 0.0, now=0.0)
    assert (intake.newest_pressure_step, intake.newest_stroke_step, intake.newest_sensor_step) == (5, 2, 5)
    intake.stroke(7, *stamp(7), 0.0, 0.0, now=0.0)  # the stroke ahead: the newest sensor step is its
    assert (intake.newest_pressure_step, intake.newest_stroke_step, intake.newest_sensor_step) == (5, 7, 7)


def test_the_watchdog_is_armed_after_step_1_trips_once_per_silence_and_re_arms_on_a_sample():
    intake = CornerIntake(PERIOD_NS, 0.5)
    assert not intake.watchdog_trips(100.0, last_step=5)  # no sample yet
    intake.pressure(0, *stamp(0), 1.0, 1.0, now=10.0)
    assert not intake.watchdog_trips(20.0, last_step=0)  # before step 1: the plant may be compiling
    assert not intake.watchdog_trips(10.49, last_step=1)
    assert intake.watchdog_trips(10.5, last_step=1)  # sensor_timeout_s after the last sample
    assert not intake.watchdog_trips(11.0, last_step=1)  # once
    assert (intake.trips, intake.trip_times) == (1, [10.5])
    assert intake.stroke(2, *stamp(2), 0.0, 0.0, now=12.0)  # sensors back: the trip ended
    assert not intake.stroke(3, *stamp(3), 0.0, 0.0, now=12.1)
    assert intake.watchdog_trips(12.6, last_step=2) and intake.trips == 2


def test_silence_after_the_last_step_is_the_runs_end_not_a_fault():
    intake = CornerIntake(PERIOD_NS, 0.5, run_steps=10)
    intake.pressure(9, *stamp(9), 1.0, 1.0, now=0.0)
    assert not intake.watchdog_trips(5.0, last_step=9)
    assert intake.watchdog_trips(5.0, last_step=8)
