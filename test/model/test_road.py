"""ISO 8608 roads against the standard's numbers, road features, and scenario files."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.signal import coherence, welch
from scipy.special import k1

from vehicle_dcc.cli import main
from vehicle_dcc.errors import ConfigError, RoadError
from vehicle_dcc.model.road import IsoRandomRoad, Road, RoadSpec, Triangle, iso8608_gd_n0
from vehicle_dcc.model.scenarios import list_scenarios, load_scenario

N0 = 0.1


def test_iso_class_levels_are_the_geometric_means():
    # ISO 8608 Table 1 geometric means, 1e-6 m^3 (docs/paper.md §6).
    expected = {"A": 16, "B": 64, "C": 256, "D": 1024, "E": 4096, "F": 16384, "G": 65536, "H": 262144}
    for cls, value in expected.items():
        assert iso8608_gd_n0(cls) == pytest.approx(value * 1e-6)
    with pytest.raises(RoadError, match="'I'"):
        iso8608_gd_n0("I")


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_class_c_welch_psd_has_the_standard_level_and_slope(seed):
    """docs/paper.md §6: 2000 m at 0.05 m, Welch 4096/2048, log-log fit over 0.02-2.5 cycles/m."""
    road = IsoRandomRoad(iso_class="C", seed=seed, length_m=2000.0, fade_in_m=0.0)
    x, left, right = road.profile(0.05)
    assert x.size == 40_000
    for track in (left, right):
        n, psd = welch(track, fs=1 / 0.05, nperseg=4096, noverlap=2048)
        band = (n >= 0.02) & (n <= 2.5)
        slope, intercept = np.polyfit(np.log10(n[band] / N0), np.log10(psd[band]), 1)
        assert -slope == pytest.approx(2.0, abs=0.05)                  # waviness w
        assert 10 ** intercept == pytest.approx(256e-6, rel=0.10)     # G_d(n0), class C
        # RMS against the integral of the PSD over the synthesised band 0.011-2.83 cycles/m.
        rms = np.sqrt(256e-6 * N0 ** 2 * (1 / 0.011 - 1 / 2.83))
        assert np.std(track) == pytest.approx(rms, rel=0.02)


def test_iso_road_is_reproducible_and_seeded():
    a = IsoRandomRoad(iso_class="D", seed=3, length_m=500.0).profile(0.05)
    b = IsoRandomRoad(iso_class="D", seed=3, length_m=500.0).profile(0.05)
    c = IsoRandomRoad(iso_class="D", seed=4, length_m=500.0).profile(0.05)
    assert np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2])
    assert not np.allclose(a[1], c[1])
    # The realisation does not depend on the sampling step (same harmonics and phases).
    fine = IsoRandomRoad(iso_class="D", seed=3, length_m=500.0).profile(0.025)
    assert_allclose(fine[1][::2], a[1], atol=1e-12)


def test_track_relations():
    def tracks(mode):
        return IsoRandomRoad(iso_class="C", seed=11, length_m=2000.0, tracks=mode, fade_in_m=0.0).profile(0.05)[1:]

    left, right = tracks("identical")
    assert np.array_equal(left, right)
    left, right = tracks("independent")
    n, coh = coherence(left, right, fs=20.0, nperseg=4096, noverlap=2048)
    assert np.mean(coh[(n > 0.05) & (n < 2.0)]) < 0.1
    left, right = tracks("isotropic")
    n, coh = coherence(left, right, fs=20.0, nperseg=4096, noverlap=2048)
    arg = 2 * np.pi * n * 2.125
    for lo, hi in ((0.04, 0.08), (0.08, 0.15), (0.5, 2.0)):
        band = (n > lo) & (n < hi)
        expected = np.mean((arg[band] * k1(arg[band])) ** 2)   # Dodds & Robson, w = 2
        assert np.mean(coh[band]) == pytest.approx(expected, abs=0.12)


def test_triangle_obstacle_shape_and_road_is_flat_before_it():
    spec = RoadSpec(components=(Triangle(start_m=5.0, length_m=1.0, height_left_m=0.1, height_right_m=0.1),))
    road = Road(spec, x_start_m=-5.0, x_end_m=20.0)
    x = np.array([-4.0, 0.0, 4.99, 5.0, 5.25, 5.5, 5.75, 6.0, 7.0])
    assert_allclose(road.height(x, 0), [0, 0, 0, 0, 0.05, 0.1, 0.05, 0, 0], atol=1e-12)
    assert_allclose(road.height(x, 1), road.height(x, 0))
    # Rate seen at 10 km/h on the rising flank: v * slope = 2.778 * 0.2.
    assert road.height_rate(5.2, 0, 10 / 3.6) == pytest.approx(10 / 3.6 * 0.2)


def test_builtin_scenarios_exist_and_match_the_paper():
    names = list_scenarios()
    for name in ("bump10", "convex7", "convex10", "unpaved30", "block_l1"):
        assert name in names
    convex10 = load_scenario("convex10")
    assert convex10.speed_km_h == pytest.approx(10.0)
    assert convex10.duration_s >= 20.0
    (triangle,) = convex10.road.components
    assert (triangle.length_m, triangle.height_left_m, triangle.height_right_m) == (1.0, 0.1, 0.1)
    assert load_scenario("convex7").speed_km_h == pytest.approx(7.0)
    bump = load_scenario("bump10").road.components[1]
    assert (bump.height_left_m, bump.height_right_m) == (0.08, 0.11)
    assert load_scenario("unpaved30").speed_km_h == pytest.approx(30.0)


def test_scenario_file_by_path_and_its_errors(tmp_path):
    good = tmp_path / "mine.yaml"
    good.write_text("speed_km_h: 20\nduration_s: 5\nroad:\n  components:\n"
                    "    - {type: bump, start_m: 2, length_m: 1, height_m: 0.05}\n")
    scenario = load_scenario(str(good))
    assert scenario.name == "mine" and scenario.speed_m_s == pytest.approx(20 / 3.6)
    cases = {
        "speed_km_h: 20\nduration_s: 5\nroad_typo: {}\n": "road_typo",
        "speed_km_h: 20\nduration_s: 5\nroad:\n  components:\n    - {type: bump, start_m: 2, length_m: 1, "
        "height_m: 0.05, widht_m: 1}\n": "widht_m",
        "speed_km_h: 20\nduration_s: 5\nroad:\n  components:\n    - {type: pothole}\n": "pothole",
        "speed_km_h: 20\nspeed_m_s: 3\nduration_s: 5\n": "exactly one",
        "speed_km_h: 20\nduration_s: -5\n": "duration_s",
        "speed_km_h: 20\nduration_s: 5\nroad:\n  components:\n    - {type: iso8608, iso_class: Z, seed: 1}\n":
            "iso_class",
    }
    for text, word in cases.items():
        bad = tmp_path / "bad.yaml"
        bad.write_text(text)
        with pytest.raises(ConfigError, match=word):
            load_scenario(str(bad))
    with pytest.raises(ConfigError, match="no_such_scenario"):
        load_scenario("no_such_scenario")


def test_road_command_writes_the_csv(tmp_path, capsys):
    out = tmp_path / "road.csv"
    assert main(["road", "--iso-class", "C", "--length", "200", "--dx", "0.05", "--seed", "7", "--csv",
                 str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "x_m,left_m,right_m"
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert data.shape == (4000, 3)
    expected = IsoRandomRoad(iso_class="C", seed=7, length_m=200.0, fade_in_m=0.0).profile(0.05)
    assert_allclose(data[:, 1], expected[1], atol=1e-9)
    assert main(["road", "--iso-class", "X", "--csv", str(out)]) == 2
    assert "iso_class = 'X'" in capsys.readouterr().err
    assert main(["road", "--scenario", "convex10", "--csv", str(out)]) == 0
    dumped = np.loadtxt(out, delimiter=",", skiprows=1)
    assert dumped[:, 1].max() == pytest.approx(0.1)
