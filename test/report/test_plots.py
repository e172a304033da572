"""The comparison figures: formats, the event window, flat panels and symmetric roads (looked at, and pinned)."""
from __future__ import annotations

import dataclasses

import pytest

from vehicle_dcc.errors import ConfigError
from vehicle_dcc.model.scenarios import load_scenario
from vehicle_dcc.params import ideal_actuator_config
from vehicle_dcc.report import plots
from vehicle_dcc.sim.engine import run_inproc


@pytest.fixture(scope="module")
def records():
    config = ideal_actuator_config()   # exact sensors: the symmetric road gives an exactly symmetric truck
    scenario = dataclasses.replace(load_scenario("convex10"), duration_s=12.0)
    return {c: run_inproc(config, scenario, c).record for c in ("hps", "dcc")}


def test_event_window_frames_the_obstacle(records):
    start, end = plots.event_window(records)
    # the front axle reaches the triangle at 1.8 s and the rear axle leaves it at about 3.8 s
    assert 1.0 < start < 1.8 and 3.8 < end < 7.0


@pytest.mark.parametrize("fmt", plots.FORMATS)
def test_every_format_is_written(records, tmp_path, fmt):
    paths = plots.write_comparison_plots(records, tmp_path, "convex10", fmt)
    assert len(paths) == 4 and all(p.suffix == f".{fmt}" for p in paths)
    for path in paths:
        data = path.read_bytes()
        if fmt == "png":
            _assert_both_runs_drawn(path)
        elif fmt == "svg":
            assert data.lstrip().startswith(b"<?xml") and b"<svg" in data and data.count(b"<path") > 20, path
        else:
            assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF"), path


# DCC's line is tab:red, HPS's black (plots.STYLE)
TAB_RED = (214 / 255, 39 / 255, 40 / 255)


def _assert_both_runs_drawn(path) -> None:
    """The PNG read back: a figure of DPI-sized pixels, not blank, with DCC's red line and HPS's black one."""
    import matplotlib.image as mpimg
    import numpy as np

    image = mpimg.imread(path)[..., :3]
    height, width = image.shape[:2]
    assert height >= 2.5 * plots.DPI and width >= 5 * plots.DPI, (path, image.shape)
    inked = (image < 0.9).any(axis=-1).mean()
    assert 0.01 < inked < 0.6, (path, inked)  # drawn on, and not one flood of colour
    red = (np.abs(image - np.array(TAB_RED)) < 0.08).all(axis=-1).sum()
    black = (image < 0.15).all(axis=-1).sum()
    assert red > 500 and black > 500, (path, red, black)


def test_a_bad_format_is_refused(records, tmp_path):
    with pytest.raises(ConfigError, match="'gif'"):
        plots.write_comparison_plots(records, tmp_path, "convex10", "gif")


def test_roll_is_flat_and_left_equals_right_on_a_symmetric_road(records):
    assert plots._is_flat(records, "roll_rad") and not plots._is_flat(records, "pitch_rad")
    assert plots._left_equals_right(records, "tire_force_n", 0)
