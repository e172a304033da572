"""The compiled sensor model (vehicle_dcc.model.sensors) against a straightforward numpy reference.

The reference is the model as written out in numpy, with one generator call per step; the plant's
samples must equal it bit for bit over hundreds of steps (more than one block of draws), with noise,
ADC and the IMU's drift on, so the block draws and the compiled arithmetic are only a speed change.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from physics_helpers import scenario
from vehicle_dcc.model.plant import Plant
from vehicle_dcc.model.sensors import DRAW_BLOCK_STEPS
from vehicle_dcc.params import load_config
from vehicle_dcc.signals import quaternion_from_pitch_roll


def test_one_block_of_draws_is_the_stream_of_one_call_per_step():
    m = 26
    block = np.random.Generator(np.random.PCG64(7)).standard_normal((DRAW_BLOCK_STEPS, m))
    rng = np.random.Generator(np.random.PCG64(7))
    per_step = np.array([rng.standard_normal(m) for _ in range(DRAW_BLOCK_STEPS)])
    assert block.tobytes() == per_step.tobytes()


class _Reference:
    """The sensor model in plain numpy: one standard_normal call per step."""

    def __init__(self, config, n):
        s, a = config.sensors, config.actuator
        self.s, self.a, self.n = s, a, n
        self.rng = np.random.Generator(np.random.PCG64(s.seed))
        self.p_lsb = s.pressure_full_scale_pa / 2 ** s.pressure_adc_bits if s.pressure_adc_bits else 0.0
        self.x_lsb = (a.stroke_max_m - a.stroke_min_m) / 2 ** s.stroke_adc_bits if s.stroke_adc_bits else 0.0
        period = config.simulation.control_period_s
        self.decay = math.exp(-period / s.imu_attitude_correlation_s)
        self.nyquist = math.sqrt(1.0 / (2.0 * period))
        self.attitude = None
        self.d = None

    def draw(self):
        self.d = self.rng.standard_normal(3 * self.n + 8)
        fresh = self.d[-2:] * self.s.imu_attitude_error_rad
        if self.attitude is None:
            self.attitude = fresh
        else:
            self.attitude = self.decay * self.attitude + math.sqrt(1.0 - self.decay ** 2) * fresh

    @staticmethod
    def _adc(v, low, high, lsb):
        if lsb <= 0.0:
            return v
        return low + np.clip(np.floor((v - low) / lsb + 0.5), 0.0, round((high - low) / lsb)) * lsb

    def corners(self, cap, rod, stroke):
        n, d, s, a = self.n, self.d, self.s, self.a
        cap = self._adc(cap + s.pressure_noise_pa * d[:n], 0.0, s.pressure_full_scale_pa, self.p_lsb)
        rod = self._adc(rod + s.pressure_noise_pa * d[n:2 * n], 0.0, s.pressure_full_scale_pa, self.p_lsb)
        stroke = self._adc(stroke + s.stroke_noise_m * d[2 * n:3 * n], a.stroke_min_m, a.stroke_max_m, self.x_lsb)
        return cap, rod, stroke

    def imu(self, state, heave_accel):
        n3, d, s = 3 * self.n, self.d, self.s
        pitch, roll, pitch_rate, roll_rate = state[1], state[2], state[4], state[5]
        omega = np.array([roll_rate, -pitch_rate * math.cos(roll), pitch_rate * math.sin(roll)])
        omega = omega + s.imu_gyro_noise_density * self.nyquist * d[n3 + 3:n3 + 6]
        ry = -pitch
        accel = np.array([-math.sin(ry) * heave_accel, math.cos(ry) * math.sin(roll) * heave_accel,
                          math.cos(ry) * math.cos(roll) * heave_accel])
        accel = accel + s.imu_accel_noise_density * self.nyquist * d[n3:n3 + 3]
        q = quaternion_from_pitch_roll(pitch + self.attitude[0], roll + self.attitude[1])
        return q, tuple(omega.tolist()), tuple(accel.tolist())


@pytest.mark.parametrize("sections", [{}, {"sensors": {"stroke_adc_bits": 6, "pressure_adc_bits": 4,
                                                        "pressure_noise_pa": 4.0e5, "seed": 11}}])
def test_the_plant_samples_are_the_numpy_reference_bit_for_bit(sections):
    config = load_config().replace(**sections) if sections else load_config()
    steps = DRAW_BLOCK_STEPS + 60
    plant = Plant(config, scenario(duration_s=steps * config.simulation.control_period_s), suspension="active")
    reference = _Reference(config, plant.corners)
    currents = np.zeros(plant.corners)
    for k in range(steps):
        reference.draw()
        row = plant.log_row()
        cap, rod, stroke, rate = plant.sensor_lists()
        want = reference.corners(row["cap_pressure_pa"], row["rod_pressure_pa"], row["stroke_m"])
        for got, expected in zip((cap, rod, stroke), want):
            assert np.array(got).tobytes() == expected.tobytes(), f"step {k}"
        assert rate == [0.0] * plant.corners
        imu = plant.imu_sample()
        q, omega, accel = reference.imu(plant.state, float(plant.rates()[3]))
        assert (imu.orientation_xyzw, imu.angular_velocity_rad_s, imu.linear_acceleration_m_s2) == (q, omega, accel)
        # a stroke loop that drives the corners about, so the samples are not all the static ones
        currents[:] = 0.2 * math.sin(0.05 * k) * config.actuator.rated_current_a
        plant.advance(currents)
    reference.draw()   # the plant drew the step after the last one on its last advance
    assert plant.sensors.attitude_error_rad.tolist() == reference.attitude.tolist()


@pytest.mark.parametrize("rate_output", [False, True])
def test_compiled_corner_samples_equal_the_reference_on_random_values_out_of_range_included(rate_output):
    """Random true values, a fifth of them beyond the ADC ranges (clipped at both ends), NaN kept NaN."""
    config = load_config().replace(sensors={"stroke_rate_output": rate_output, "pressure_noise_pa": 1.0e5})
    n = 6
    model = Plant(config, scenario(duration_s=0.02), suspension="active").sensors
    reference = _Reference(config, n)
    rng = np.random.default_rng(3)
    a, s = config.actuator, config.sensors
    reference.draw()   # the plant's draw of its step 0
    for _ in range(400):
        model.draw(model.drawn_step + 1)
        reference.draw()
        cap = rng.uniform(-0.2, 1.2, n) * s.pressure_full_scale_pa
        rod = rng.uniform(-0.2, 1.2, n) * s.pressure_full_scale_pa
        stroke = a.stroke_min_m + rng.uniform(-0.2, 1.2, n) * (a.stroke_max_m - a.stroke_min_m)
        rate = rng.normal(0.0, 0.1, n)
        cap[rng.integers(n)] = math.nan
        got = model.corner_samples(cap.tolist(), rod.tolist(), stroke.tolist(), rate.tolist())
        want = reference.corners(cap, rod, stroke)
        for g, w in zip(got[:3], want):
            assert np.array(g).tobytes() == w.tobytes()
        assert got[3] == (rate.tolist() if rate_output else [0.0] * n)
