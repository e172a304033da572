"""The comparison figures: formats, the event window, flat panels and symmetric roads (looked at, and pinned)."""
from __future__ import annotations

import dataclasses

import pytest

from vehicle_dcc.errors import ConfigError
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import load_config
from vehicle_dcc.report import plots
from vehicle_dcc.sim.engine import run_inproc


@pytest.fixture(scope="module")
def records():
    config = load_config()
    scenario = dataclasses.replace(load_scenario("convex10"), duration_s=12.0)
    return {c: run_inproc(config, scenario, c).record for c in ("hps", "dcc")}


def test_event_window_frames_the_obstacle(records):
    start, end = plots.event_window(records)
    # the front axle reaches the triangle at 1.8 s and the rear axle leaves it at about 3.8 s
    assert 1.0 < start < 1.8 and 3.8 < end < 7.0


@pytest.mark.parametrize("fmt", plots.FORMATS)
def test_every_format_is_written(records, tmp_path, fmt):
    paths = plots.write_comparison_plots(records, tmp_path, "convex10", fmt)
    assert len(paths) == 4 and all(p.suffix == f".{fmt}" and p.stat().st_size > 1000 for p in paths)


def test_a_bad_format_is_refused(records, tmp_path):
    with pytest.raises(ConfigError, match="'gif'"):
        plots.write_comparison_plots(records, tmp_path, "convex10", "gif")


def test_roll_is_flat_and_left_equals_right_on_a_symmetric_road(records):
    assert plots._is_flat(records, "roll_rad") and not plots._is_flat(records, "pitch_rad")
    assert plots._left_equals_right(records, "tire_force_n", 0)
